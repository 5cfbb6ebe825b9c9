"""Outer fluted roller meter: discharge per revolution against roller speed, working length and flute depth;
the flow spectrum's peak at the flute passing frequency z n / 60; staggered flutes lowering the pulsation.

Runs designs/fluted_roller_meter.yaml (NPK granules) with documented overrides. The calibration of a fluted
meter rests on a linear regime: at low speed the flutes fill completely and the discharge per revolution is
constant; faster, the flutes have less time to fill and it falls. Working length and stagger enter the 2D
model through the analysis only (`workbench.analysis.dosing`), so the same run is analysed with the
changed values: that checks the rate bookkeeping, not the physics of end effects along the roller.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from workbench.validate.report import CaseResult, figure, save_figure

DESIGN = Path(__file__).resolve().parents[2] / "designs" / "fluted_roller_meter.yaml"
LINEAR_TOLERANCE = 0.10  # discharge per revolution within 10 % over the low-speed range
LOW_SPEEDS = (10.0, 20.0, 40.0)  # rpm: a 4x range
HIGH_SPEEDS = (80.0, 160.0)
TURNS = 2.0  # revolutions analysed per speed (after a 1 s start-up)
DEPTH_RPM = 40.0  # flute depths compared at the top of the low-speed range (the shortest runs in it)
DEPTHS = (0.003, 0.005, 0.007)  # m, at most half the 14 mm flute width (semicircular flutes, no undercut)
DEPTH_TURNS = TURNS  # revolutions per depth (so the design's depth reuses its DEPTH_RPM speed run)
RISE_SE = 2.0  # a rise with flute depth counts when it exceeds this many standard errors of the difference


def meter_design(rpm: float, revolutions: float, transient: float = 1.0, overrides: tuple[str, ...] = ()):
    """The design at ``rpm`` for ``transient`` plus ``revolutions`` turns, headless, hopper kept full."""
    from workbench.config import load_design

    duration = transient + revolutions * 60.0 / rpm
    return load_design(DESIGN, [f"part.parameters.speed={rpm} rpm", f"run.duration={duration} s",
                                f"analysis.transient={transient} s", "output.video=false",
                                # the inlet feeds faster than the roller takes (240 granules a turn),
                                # so the hopper stays full at every speed
                                f"granular.inlet.rate={max(40.0, 4.0 * rpm)} Hz", *overrides])


def meter_run(rpm: float, revolutions: float, transient: float = 1.0, overrides: tuple[str, ...] = ()):
    """A headless run of `meter_design`; the Simulation."""
    from workbench.simulation import Simulation

    design = meter_design(rpm, revolutions, transient, overrides)
    duration = design.run.duration
    sim = Simulation(design)
    t = 0.0
    while t < duration - 1e-9:
        t = min(t + 0.5, duration)
        sim.advance(t)
    return sim


def analysed(sim, **parameters) -> dict:
    """Dosing metrics of ``sim`` with part parameters (working_length, stagger) replaced for the analysis."""
    from workbench.analysis.dosing import dosing_metrics

    saved = dict(sim.info.part.parameters)
    sim.info.part.parameters.update(parameters)
    try:
        return dosing_metrics(sim)[0]
    finally:
        sim.info.part.parameters.clear()
        sim.info.part.parameters.update(saved)


def measured_at(rpm: float, revolutions: float, label: str, overrides: tuple[str, ...] = ()) -> dict:
    """`analysed` of a `meter_run`, its discharge logged as it comes (the full mode runs for many minutes)."""
    from workbench.log import log

    s = analysed(meter_run(rpm, revolutions, overrides=overrides))
    log(f"validation: fluted: {label}: {s['discharge_per_rev']:.2f} +- {s['discharge_per_rev_se']:.2f} g/rev, "
        f"line at {s['pulsation_peak']:.2f} Hz (z n/60 {s['flute_frequency']:.2f}) prominence "
        f"{s['pulsation_prominence']:.1f} / {s['pulsation_line_threshold']:.1f}")
    return s


def run(out: Path, fast: bool) -> CaseResult:
    started = time.perf_counter()
    details: list[str] = []
    checks: list[tuple[str, bool]] = []
    base = meter_run(30.0, 1.0 if fast else 4.0, transient=0.6 if fast else 1.0)
    m = analysed(base)
    if not fast:
        from workbench.log import log

        log(f"validation: fluted: 30 rpm, 4 turns: {m['discharge_per_rev']:.2f} +- {m['discharge_per_rev_se']:.2f} "
            f"g/rev, line at {m['pulsation_peak']:.2f} Hz prominence {m['pulsation_prominence']:.1f} / "
            f"{m['pulsation_line_threshold']:.1f}")
    double = analysed(base, working_length=2 * base.info.part.parameters["working_length"])
    stag = analysed(base, stagger=0.5)
    linear_length = abs(double["discharge_per_rev"] / m["discharge_per_rev"] - 2.0) < 1e-9
    checks.append(("discharge doubles with the working length", linear_length))
    # splitting each release into two half-mass ones lowers a windowed CV by counting alone, so the staggered
    # roller is compared with the same split in phase (straight flutes on two rows; workbench.analysis.dosing)
    lower = stag["pulsation_cv"] < stag["pulsation_cv_in_phase"]
    if not fast:  # judged on the full mode's longer record only; the fast subset reports the values
        checks.append(("stagger 0.5 lowers the pulsation CV below straight flutes'", lower))
    checks.append(("the roller discharges granules at 30 rpm", m["granules_discharged"] > 0))
    details += ["| check | values |", "|---|---|",
                f"| discharge per rev, working length 30 / 60 mm | {m['discharge_per_rev']:.2f} / "
                f"{double['discharge_per_rev']:.2f} g/rev |",
                f"| pulsation CV over quarter flute periods, two rows straight (in phase) / staggered by half "
                f"a pitch | {stag['pulsation_cv_in_phase']:.1f} / {stag['pulsation_cv']:.1f} % (one row "
                f"{m['pulsation_cv']:.1f} %) |",
                f"| discharge per rev and its standard error (30 rpm) | {m['discharge_per_rev']:.2f} +- "
                f"{m['discharge_per_rev_se']:.2f} g/rev |",
                f"| granules discharged (30 rpm) | {m['granules_discharged']} in {m['revolutions']:.1f} turns |",
                f"| flow CV over {m['flow_window']:g} s windows (30 rpm) | {m['flow_cv']:.1f} % |"]
    speeds: list[tuple[float, dict]] = []
    depths: list[tuple[float, dict]] = []
    plot = None
    if not fast:
        design_depth = base.info.part.parameters["flute_depth"]
        depths = [(d, measured_at(DEPTH_RPM, DEPTH_TURNS, f"flute depth {d * 1000:g} mm at {DEPTH_RPM:g} rpm",
                                  (f"part.parameters.flute_depth={d * 1000:g} mm",))) for d in DEPTHS]
        by_speed = dict((DEPTH_RPM, s) for d, s in depths if abs(d - design_depth) < 1e-9 and DEPTH_TURNS == TURNS)
        for rpm in sorted(LOW_SPEEDS + HIGH_SPEEDS, reverse=True):  # the shorter runs first
            if rpm not in by_speed:
                by_speed[rpm] = measured_at(rpm, TURNS, f"{rpm:g} rpm")
        speeds = [(rpm, by_speed[rpm]) for rpm in LOW_SPEEDS + HIGH_SPEEDS]
        low = [s["discharge_per_rev"] for rpm, s in speeds if rpm in LOW_SPEEDS]
        high = [s["discharge_per_rev"] for rpm, s in speeds if rpm in HIGH_SPEEDS]
        spread = (max(low) - min(low)) / np.mean(low)
        checks.append((f"discharge per rev within {100 * LINEAR_TOLERANCE:.0f} % over "
                       f"{LOW_SPEEDS[0]:g}-{LOW_SPEEDS[-1]:g} rpm", spread <= LINEAR_TOLERANCE))
        checks.append(("discharge per rev falls above the low-speed range", high[-1] < min(low)))
        per_depth = [s["discharge_per_rev"] for _, s in depths]
        se_depth = [s["discharge_per_rev_se"] for _, s in depths]
        rises = [(b - a) / np.hypot(sa, sb) for a, b, sa, sb in zip(per_depth, per_depth[1:], se_depth, se_depth[1:])]
        checks.append((f"discharge per rev rises with flute depth (each step by more than {RISE_SE:g} standard "
                       "errors)", all(r > RISE_SE for r in rises)))
        spectrum = m  # the 30 rpm run, 4 turns: 8 s of record, resolution 1/8 Hz
        resolution = 1.0 / (spectrum["revolutions"] * 60.0 / spectrum["roller_rpm"])  # 1 / record length
        at_flutes = abs(spectrum["pulsation_peak"] - spectrum["flute_frequency"]) <= 1.5 * resolution
        line = spectrum["pulsation_prominence"] > spectrum["pulsation_line_threshold"]
        checks.append(("flow spectrum peaks at z n / 60 (a line above the noise threshold)", at_flutes and line))
        details += [f"| flow spectrum near z n/60 at 30 rpm ({spectrum['revolutions']:.0f} turns, "
                    f"{spectrum['granules_discharged']} granules) | peak {spectrum['pulsation_peak']:.2f} Hz "
                    f"(z n/60 = {spectrum['flute_frequency']:.2f} Hz, resolution {resolution:.3f} Hz), prominence "
                    f"{spectrum['pulsation_prominence']:.1f} (threshold {spectrum['pulsation_line_threshold']:.1f})"
                    " |"]
        details += ["", "| roller speed (rpm) | discharge (g/rev) | flow (g/s) | flow CV (%) | flute fill |",
                    "|---|---|---|---|---|"]
        details += [f"| {rpm:g} | {s['discharge_per_rev']:.2f} +- {s['discharge_per_rev_se']:.2f} | "
                    f"{s['mean_flow_rate']:.2f} | {s['flow_cv']:.1f} | {s['flute_fill_ratio']:.2f} |"
                    for rpm, s in speeds]
        details += ["", f"| flute depth (mm) | discharge at {DEPTH_RPM:g} rpm (g/rev) |", "|---|---|"]
        details += [f"| {1000 * d:g} | {s['discharge_per_rev']:.2f} +- {s['discharge_per_rev_se']:.2f} |"
                    for d, s in depths]
        details += ["", "Discharge per revolution +- its standard error (batch means over flute periods, "
                    "workbench.analysis.dosing)."]
        details += ["", f"Low-speed spread of the discharge per revolution: {100 * spread:.1f} %."]
        falling = [rpm for rpm, s in speeds if rpm in HIGH_SPEEDS and s["discharge_per_rev"] < (1 - LINEAR_TOLERANCE)
                   * np.mean(low)]
        details += [f"Discharge per revolution below the low-speed mean by more than {100 * LINEAR_TOLERANCE:.0f} % "
                    f"from: {', '.join(f'{r:g} rpm' for r in falling) or 'none of the speeds run'}."]
        fig, ax = figure("Fluted roller, NPK 3.5 mm, 10 flutes 14 x 7 mm", "roller speed (rpm)", "discharge (g/rev)")
        ax.plot([r for r, _ in speeds], [s["discharge_per_rev"] for _, s in speeds], "o-")
        ax.set_xscale("log")
        plot = save_figure(fig, out / "validation_fluted.png")
    if fast:  # the staggered pulsation against the same two-row split in phase
        fig, ax = figure("Fluted roller, 30 rpm: pulsation CV over quarter flute periods", "flutes",
                         "pulsation CV (%)")
        names = ["one row", "two rows in phase", "staggered by half a pitch"]
        ax.bar(np.arange(3), [m["pulsation_cv"], stag["pulsation_cv_in_phase"], stag["pulsation_cv"]], 0.6)
        ax.set_xticks(np.arange(3), names)
        plot = save_figure(fig, out / "validation_fluted.png")
    details += ["", f"designs/fluted_roller_meter.yaml with speed and duration overridden; {TURNS:g} turns after a "
                f"1 s start-up per speed, {DEPTH_TURNS:g} per flute depth, 4 at 30 rpm (1 turn after 0.6 s in the "
                "fast subset). Working length and stagger change the analysis of one run (see "
                "workbench.analysis.dosing)."]
    details += [f"- {name}: {'yes' if ok else 'no'}" for name, ok in checks]
    passed = all(ok for _, ok in checks)
    measured = f"{sum(ok for _, ok in checks)} of {len(checks)} checks"
    if speeds:
        measured += f"; {speeds[0][1]['discharge_per_rev']:.1f} -> {speeds[-1][1]['discharge_per_rev']:.1f} g/rev " \
                    f"({speeds[0][0]:g} -> {speeds[-1][0]:g} rpm)"
    return CaseResult("fluted", "Fluted roller fertiliser meter: discharge, pulsation", measured,
                      "all checks (linear regime within 10 %, length, depth, z n/60 peak, stagger)", passed, plot,
                      details, time.perf_counter() - started)
