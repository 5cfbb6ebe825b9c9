"""Tillage metrics of a finished run of a soil-tool part (`workbench.analysis.tillage` applied to a Simulation).

Draft. The run records, per moving body and snapshot interval, the power the body delivers to the soil
(``<body>.power`` in the time-series rows). A tool translating at a constant velocity v delivers
P = -F . v, F the soil's force on it, so the power series is the draft series exactly (draft = P / |v|): the
cumulative impulse along the travel direction is -W / |v|, W the cumulative work, and `draft_indices` takes
it over the steady window from ``analysis.transient`` to the end. The vertical force is not in the rows, so
it is not reported here. Slice thickness: ``run.thickness`` with ``mass_model: disk``, else the mean
volume-equivalent diameter (`workbench.analysis.dosing.slice_depth`).

Soil surface and disturbance, from the bed at t = 0 (the scene) and at the end: the furrow of a transverse
opener section (``opener_section``), and for every soil part the disturbed particles and their bulk area
(solid area / the bed's solid area fraction, measured as `workbench.soil_bin` measures it).

Bonds (``run.bonds``): made and broken, by cause, the broken fraction and where they broke
(`workbench.analysis.tillage_bonds`).
"""
from __future__ import annotations

import math

import numpy as np

LONGITUDINAL = ("wide_blade", "tine", "mouldboard", "shoe_opener")  # a tool translating along +x
TRANSVERSE = ("opener_section",)
TILLAGE_GENERATORS = LONGITUDINAL + TRANSVERSE
TOOL = "tool"


def tillage_metrics(sim) -> tuple[dict, list[str]]:
    """Draft (longitudinal tools), furrow (transverse openers) and disturbance of a soil-tool run."""
    from workbench.analysis.dosing import slice_depth
    from workbench.analysis.tillage import disturbance, draft_indices, furrow_indices, surface_profile
    from workbench.soil_bin import MARGIN_DIAMETERS, bin_box, solid_fraction

    design, info = sim.design, sim.info
    out: dict = {}
    notes: list[str] = []
    names = [b.name for b in info.part.bodies]
    if getattr(sim.engine, "bonds", False):  # broken bonds over time and where (workbench.analysis.tillage_bonds)
        from workbench.analysis.tillage_bonds import bond_metrics

        surface = max((p[1] for p in info.part.fill_region), default=None) if info.part.fill_region else None
        bonded, bond_notes = bond_metrics(sim, surface)
        out.update(bonded)
        notes += bond_notes
    if TOOL not in names:
        return out, notes + [f"no body named {TOOL!r}: no tillage indices"]
    tool = info.part.bodies[names.index(TOOL)]
    st = sim.engine.state()
    alive = st["alive"]
    radius = np.asarray(st["radius"], float)
    before, after = np.asarray(sim.scene.position, float), np.asarray(st["position"], float)
    v = design.part.parameters
    if design.part.generator in LONGITUDINAL and sim.sensors.rows:
        speed = math.hypot(*tool.motion.velocity)
        if design.run.mass_model == "disk":
            thickness = float(design.run.thickness)
        else:
            thickness = slice_depth(sim.scene.mass, info.seed_material.density)
        rows = sim.sensors.rows
        times = np.array([sim.sensors.rows[0]["time"] - _span(rows)] + [r["time"] for r in rows])
        work = np.concatenate([[0.0], np.cumsum([r[f"{TOOL}.power"] for r in rows] * np.diff(times))])
        travel = np.asarray(tool.motion.velocity, float) / speed
        impulse = -work[:, None] / speed * travel[None, :]
        start = design.analysis.transient if times[-1] > design.analysis.transient else None
        draft = draft_indices(times, impulse, speed=speed, depth=v["depth"], slice_thickness=thickness,
                              working_width=v["working_width"], start=start, travel=travel)
        out.update({k: draft[k] for k in ("draft_per_m", "draft_per_m_sd", "draft", "draft_sd", "specific_draft",
                                          "draft_power", "draft_power_per_m", "window_start", "window_end",
                                          "force_samples")})
        out["slice_thickness"] = thickness
    try:
        box = bin_box(design, info.part)
    except Exception:  # a part without a bin: no bed to compare
        return out, notes
    bed = np.flatnonzero(alive)
    inside = (before[bed, 0] > box.x0) & (before[bed, 0] < box.x1) & (before[bed, 1] < box.surface + radius[bed])
    bed = bed[inside]
    if len(bed) == 0:
        return out, notes
    try:
        fraction = solid_fraction(before[bed], radius[bed], (box.x0, box.floor, box.x1, box.surface),
                                  MARGIN_DIAMETERS * 2 * float(radius[bed].max()))
    except Exception:  # a bin too small for the density window
        fraction = None
    fraction = fraction if fraction and fraction > 0 else None  # no disk in the window: no bulk area
    out.update(disturbance(before[bed], after[bed], radius[bed], solid_fraction=fraction))
    if design.part.generator in TRANSVERSE:
        step = 2.0 * float(np.mean(radius[bed]))
        edges = np.arange(box.x0, box.x1 + 0.5 * step, step)
        x, level = surface_profile(before[bed], radius[bed], edges)
        _, final = surface_profile(after[bed], radius[bed], edges)
        out.update(furrow_indices(x, level, final))  # against the mean level of the bed at t = 0
    return out, notes


def _span(rows: list[dict]) -> float:
    """The snapshot interval of the rows (the first row closes the first interval after t = 0 + span)."""
    if len(rows) > 1:
        return rows[1]["time"] - rows[0]["time"]
    return rows[0]["time"]




def draft_lines(design, part, folder, metrics: dict):
    """``t -> panel lines`` of a longitudinal tool's draft up to t, from the run folder's timeseries.csv:
    the draft over the output interval ending at or before t and its mean over the steady window so far
    (from ``analysis.transient``), both for the tool's working width; None for other parts or a run
    without a draft (``metrics``: the run's metrics.json, for the slice thickness)."""
    import csv
    from pathlib import Path

    thickness = metrics.get("slice_thickness")
    names = [b.name for b in part.bodies]
    path = Path(folder) / "timeseries.csv"
    if design.part.generator not in LONGITUDINAL or not thickness or TOOL not in names or not path.is_file():
        return None
    speed = math.hypot(*part.bodies[names.index(TOOL)].motion.velocity)
    with path.open(newline="", encoding="utf-8") as handle:
        rows = [(float(r["time"]), float(r[f"{TOOL}.power"])) for r in csv.DictReader(handle)]
    if not rows or not speed:
        return None
    scale = design.part.parameters["working_width"] / (thickness * speed)  # power on the slice -> tool draft
    times = np.array([t for t, _ in rows])
    starts = np.concatenate([[times[0] - (times[1] - times[0] if len(times) > 1 else times[0])], times[:-1]])
    draft = np.array([p for _, p in rows]) * scale
    transient = design.analysis.transient

    def lines(t: float) -> dict[str, str]:
        k = int(np.searchsorted(times, t + 1e-12, side="right")) - 1
        if k < 0:
            return {"draft": "-"}
        out = {"draft": f"{draft[k]:.4g} N"}
        steady = (starts >= transient - 1e-12) & (times <= t + 1e-12)
        if np.any(steady):
            span = times[steady] - starts[steady]
            out["mean draft"] = f"{float(np.sum(draft[steady] * span) / np.sum(span)):.4g} N (from {transient:g} s)"
        else:
            out["mean draft"] = f"counted from t = {transient:g} s"
        return out

    return lines


__all__ = ["LONGITUDINAL", "TILLAGE_GENERATORS", "TRANSVERSE", "draft_lines", "tillage_metrics"]
