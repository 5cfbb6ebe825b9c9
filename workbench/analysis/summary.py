"""All metrics of a finished (or interrupted) run, as one flat JSON-able dict."""
from __future__ import annotations

import math

import numpy as np

from workbench.analysis.dosing import DOSING_GENERATORS, DOSING_TABLE
from workbench.analysis.loads import torque_power_stats, wear_summary
from workbench.analysis.metering import (
    MeteringResult, RunningIndices, damage_rate, metering_indices, theoretical_spacing,
)
from workbench.analysis.tillage import TILLAGE_TABLE
from workbench.analysis.tillage_metrics import TILLAGE_GENERATORS


def meter_speed_rpm(part) -> float | None:
    """The nominal speed (rpm) of the part's meter wheel, or None for a part without a meter."""
    meter = getattr(part, "meter", None)
    return None if meter is None else abs(meter.omega) * 60.0 / (2 * math.pi)


def running_indices(design, part, release_times) -> RunningIndices | None:
    """`RunningIndices` of a run of ``design`` (its X_ref, forward speed, transient), or None when the part
    has no seed meter (none, a fertiliser meter), no release line or a wheel that does not turn."""
    rpm = meter_speed_rpm(part)
    if not rpm or part.release_line is None or design.part.generator in DOSING_GENERATORS:
        return None  # (a fertiliser meter's granules are dosed by mass, not spaced: see dosing_lines)
    a = design.analysis
    x_ref = theoretical_spacing(a.forward_speed, rpm, part.meter.cell_count)
    return RunningIndices(release_times, a.forward_speed, x_ref, a.transient, part.meter)


def index_metrics(res: MeteringResult) -> dict[str, float | int | str | None]:
    """The metrics.json keys added to the ISO 7256-1 ones: GB/T 6973 indices, stalls, the interval of A."""
    longest = max(res.stalls, key=lambda st: st.duration) if res.stalls else None
    return {
        "n_theoretical": res.n_theoretical, "missed_seeds": res.missed_seeds,
        "gbt_qualified_index": res.gbt_qualified_index, "gbt_multiple_index": res.gbt_multiple_index,
        "gbt_miss_index": res.gbt_miss_index,
        "qualified_ci_low": res.qualified_interval[0], "qualified_ci_high": res.qualified_interval[1],
        "stall_factor": res.stall_factor, "stalls": len(res.stalls),
        "stall_longest": longest.duration if longest else 0.0,
        "stall_longest_start": longest.start if longest else None,
        "stall_total": float(sum(st.duration for st in res.stalls)),
        "stall_intervals": "; ".join(st.text() for st in res.stalls) or None,
    }


def run_metrics(sim) -> tuple[dict[str, float | int | str | None], list[str]]:
    """Metering indices, per-cell fill, damage, drive torque/power and wear of a Simulation."""
    design, info, eng = sim.design, sim.info, sim.engine
    a = design.analysis
    st = eng.state()
    counters = eng.counters()
    warnings: list[str] = list(sim.notes)
    m: dict[str, float | int | str | None] = {
        "seeds": int(sim.scene.n_particles), "released": len(sim.sensors.releases),
        "removed": counters["removed"], "simulated_time": round(sim.time, 12), "steps": counters["step"],
        "dt": sim.dt, "collision_time": eng.collision_time,
    }
    meter = info.part.meter
    if design.part.generator in DOSING_GENERATORS:  # fertiliser meters: dosing indices, not seed spacings
        from workbench.analysis.dosing import dosing_metrics

        dosing, notes = dosing_metrics(sim)
        m.update(dosing)
        warnings += notes
    elif design.part.generator in TILLAGE_GENERATORS:  # soil tools: draft, furrow, disturbance
        from workbench.analysis.tillage_metrics import tillage_metrics

        tillage, notes = tillage_metrics(sim)
        m.update(tillage)
        warnings += notes
    elif meter is not None and info.part.release_line is not None:
        rpm = abs(meter.omega) * 60.0 / (2 * math.pi)
        x_ref = theoretical_spacing(a.forward_speed, rpm, meter.cell_count)
        res = metering_indices(sim.release_times(), a.forward_speed, x_ref, transient=a.transient,
                               min_spacings=a.min_spacings, meter=meter, t_end=sim.time)
        m.update(x_ref=x_ref, wheel_rpm=rpm, cell_count=meter.cell_count, n_spacings=res.n_spacings,
                 qualified_index=res.qualified_index, multiple_index=res.multiple_index,
                 miss_index=res.miss_index, precision=res.precision, cv_qualified=res.cv_qualified,
                 mean_spacing=res.mean_spacing)
        m.update(index_metrics(res))
        if res.per_cell:
            for key in ("empty", "single", "multiple", "cells_passed"):
                if key in res.per_cell:
                    m[f"cells_{key}" if not key.startswith("cells") else key] = res.per_cell[key]
        warnings += res.warnings
    threshold = info.seed_material.damage_force
    if math.isfinite(threshold):
        m["damage_rate"] = damage_rate(st["peak_force"], threshold)
    m["peak_contact_force"] = float(np.max(st["peak_force"])) if len(st["peak_force"]) else 0.0
    m["peak_impact_energy"] = float(np.max(st["peak_energy"])) if len(st["peak_energy"]) else 0.0
    rows = sim.sensors.rows
    if rows:
        times = np.array([r["time"] for r in rows])
        main = None
        for b in sim.moving:
            name = info.part.bodies[b].name
            torque = np.array([r[f"{name}.torque"] for r in rows])
            omega = np.array([abs(r[f"{name}.omega"]) for r in rows])
            transient = a.transient if times[-1] > a.transient else 0.0
            stats = torque_power_stats(times, torque, omega, transient=transient)
            stats["mean_power"] = float(np.mean([r[f"{name}.power"] for r in rows if r["time"] >= transient]))
            for key, value in stats.items():
                m[f"{name}.{key}"] = value
            if main is None or (meter is not None and name == meter.wheel_body):
                main = name
        if main is not None:
            for key in ("mean_torque", "peak_torque", "mean_power", "peak_power"):
                m[key] = m[f"{main}.{key}"]
    if rows:
        from workbench.analysis.regions import region_count_stats

        for sensor in a.sensors:
            stats = region_count_stats([r["time"] for r in rows], [r[f"{sensor.name}.count"] for r in rows],
                                       a.transient)
            m[f"{sensor.name}.count_mean"], m[f"{sensor.name}.count_final"] = stats["mean"], stats["final"]
    loads = eng.loads()
    wear = wear_summary(loads["wear"], sim.scene.prim_body, sim.scene.body_names)
    m["wear_total"] = wear["total"]
    for name, w in wear["bodies"].items():
        m[f"{name}.wear"] = w["total"]
    m["warnings"] = " | ".join(warnings) if warnings else None
    return m, warnings


# what the end-of-run table shows, with units and formats
TABLE = (
    ("qualified_index", "qualified index A (ISO 7256-1)", "%", "{:.1f}"),
    ("multiple_index", "multiple index D (ISO 7256-1)", "%", "{:.1f}"),
    ("miss_index", "miss index M (ISO 7256-1)", "%", "{:.1f}"),
    ("gbt_qualified_index", "qualified index (GB/T 6973, of N')", "%", "{:.1f}"),
    ("gbt_multiple_index", "multiple index (GB/T 6973, of N')", "%", "{:.1f}"),
    ("gbt_miss_index", "miss index (GB/T 6973, of N')", "%", "{:.1f}"),
    ("precision", "precision C", "%", "{:.1f}"),
    ("cv_qualified", "CV of qualified spacings", "%", "{:.1f}"),
    ("n_spacings", "spacings analysed N", "", "{:d}"),
    ("n_theoretical", "theoretical spacings N'", "", "{:d}"),
    ("missed_seeds", "missed seeds (in gaps)", "", "{:d}"),
    ("cells_empty", "cells passed empty", "", "{:d}"),
    ("stalls", "stalls (gaps > stall_factor X_ref)", "", "{:d}"),
    ("x_ref", "theoretical spacing X_ref", "mm", "{:.1f}"),
    ("released", "seeds released", "", "{:d}"),
    ("damage_rate", "damage rate", "%", "{:.2f}"),
    ("mean_torque", "mean drive torque", "N m", "{:.4g}"),
    ("peak_torque", "peak drive torque", "N m", "{:.4g}"),
    ("mean_power", "mean drive power", "W", "{:.4g}"),
    ("wear_total", "Archard wear (total)", "m^2", "{:.3g}"),
) + DOSING_TABLE + TILLAGE_TABLE


def format_table(metrics: dict, title: str = "") -> str:
    """The end-of-run table; a stall is spelled out under it (``STALLED``), with its times."""
    lines = [title] if title else []
    width = max(len(label) for _, label, _, _ in TABLE)
    for key, label, unit, fmt in TABLE:
        value = metrics.get(key)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        if unit == "mm":
            value = value * 1000.0
        text = fmt.format(int(value)) if fmt == "{:d}" else fmt.format(float(value))
        suffix = ""
        if key == "cells_empty" and metrics.get("cells_passed"):
            suffix = f" of {int(metrics['cells_passed'])} cells"
        low, high = metrics.get("qualified_ci_low"), metrics.get("qualified_ci_high")
        if key == "qualified_index" and isinstance(low, float) and not math.isnan(low):
            suffix = f"   (95 % interval {low:.0f}-{high:.0f} %)"
        lines.append(f"  {label:<{width}}  {f'{text} {unit}'.rstrip()}{suffix}")
    if metrics.get("stalls"):
        intervals = str(metrics.get("stall_intervals") or "").split("; ")
        more = f"; and {len(intervals) - 3} more" if len(intervals) > 3 else ""
        lines.append(f"  STALLED ({metrics['stalls']}): no release for {'; '.join(intervals[:3])}{more}")
    return "\n".join(lines)


def dosing_lines(design, part, release_times):
    """``t -> panel lines`` of a fertiliser meter's discharge up to t: granules discharged, and granules per
    revolution since ``analysis.transient``; None for other parts. ``release_times`` may grow while a run
    is drawn (it is read at every call)."""
    rpm = meter_speed_rpm(part)
    if design.part.generator not in DOSING_GENERATORS or not rpm:
        return None
    transient = design.analysis.transient

    def lines(t: float) -> dict[str, str]:
        times = np.sort(np.asarray(release_times, float))
        out = {"discharged": f"{int(np.searchsorted(times, t, side='right'))} granules"}
        revolutions = (t - transient) * abs(rpm) / 60.0
        if revolutions > 0:
            steady = np.searchsorted(times, t, side="right") - np.searchsorted(times, transient, side="left")
            out["per revolution"] = f"{steady / revolutions:.1f} granules/rev"
        return out

    return lines
