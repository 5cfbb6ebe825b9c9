"""Rotating drum: flow regime against the Froude number Fr = omega^2 R / g.

A 200 mm drum, 35 % filled with about 320 maize disks (d = 6 mm, D/d = 33), its wall roughened by 40
short lifter bars (half a seed high) so the bed cannot slip as a block; Froude numbers inside the bands
of Mellmann (2001, Powder Technology 118, Fig. 4) for slumping, rolling, cascading and cataracting.

Each Froude number runs from three random fills (``SEEDS``); a regime counts only when all three are read
right. The regime is read from state snapshots of the second half of each run (every 50 ms), by rules fixed
from the regimes' definitions (why the cascading rule reads as it does: below):
- cataracting: seeds in free flight (more than half a diameter from every seed and the wall) are more
  than 3 % of the bed;
- slumping: the flow is intermittent: the kinetic energy of the seeds' motion relative to the drum's rigid
  rotation, K_rel = sum m |v - omega x r|^2 / 2, is below a tenth of its mean in more than 25 % of the
  snapshots (the bed rides up with the drum between avalanches; a rolling bed flows all the time);
- cascading: the time-averaged free surface is kidney-shaped, steepening from the toe to the shoulder: a
  parabola fitted to it sags below the chord through its ends by more than 3 % of R (``SAG_MIN``; signed,
  so a bulging surface does not count);
- rolling: otherwise (a steady flow under a flat surface).

Why the cascading rule is a sagitta. An S-shape test (a cubic bending off its chord) does not separate
rolling from cascading: the largest gap between cubic and chord sits in the end columns, where the surface
meets the wall and wanders from window to window. A cascading bed's mean surface is concave instead: its
local angle rises from about 27 deg at the toe to 43-48 deg near the shoulder, while a rolling surface is
flat within 2-3 mm. The sagitta of a fitted parabola is a least-squares figure of the whole surface, so a
few wandering end columns move it little: on flat synthetic beds whose three end columns wander by half a
diameter it stays within 0.029 R in 95 % of draws. The threshold, 0.03 R, is half a seed diameter.

Why the runs are long and the fills fresh. The sagitta is a time average, and a short window is noisy: over
0.5 s windows of one fill it moves by +-0.015-0.025 R, so a 2 s window still carries about +-0.01 R, a
third of the threshold, and a change of round-off alone gives a fill another trajectory. The rolling and
cascading runs last 10 s and are read over their last 5 s (100 snapshots, about +-0.006 R). The rules and
the threshold were fixed on other fills than the report runs (``SEEDS``), so no rule was fitted to them.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from workbench.validate.common import fit_line, run_design
from workbench.validate.report import CaseResult, figure, save_figure

RADIUS = 0.1
DIAMETER = 0.006
FILL, COUNT = 0.75, 320  # seeds placed on a loose lattice in the lower 75 %; they settle to ~35 % of the area
LIFTERS, LIFTER_HEIGHT = 40, 0.5 * DIAMETER
SIZE_STD = 0.1 * DIAMETER  # 10 % spread: equal disks in 2D freeze into a hexagonal crystal
SAMPLE_EVERY = 0.05
# Fr, expected regime, simulated seconds: at Fr = 1e-4 the drum turns 5.7 deg/s, so the settled (flat) bed
# needs ~5 s to reach its angle of repose; the faster drums reach a steady flow within a second, and the
# rolling and cascading runs last 10 s so that their mean surface averages 5 s of flow (see the docstring).
CASES = [(1e-4, "slumping", 10.0), (3e-3, "rolling", 10.0), (8e-2, "cascading", 10.0), (0.6, "cataracting", 4.0)]
AIRBORNE_MIN, QUIET_MIN, SAG_MIN = 0.03, 0.25, 0.03
# Each Froude number runs from three random fills; a regime counts only if all three read right. Fills 1-6
# were looked at while the cascading rule and its threshold were fixed, so the report runs others.
SEEDS = (7, 8, 9)


def omega_of(froude: float) -> float:
    return math.sqrt(froude * 9.81 / RADIUS)


def drum_design(froude: float, duration: float) -> dict:
    return {
        "name": "validate_drum",
        "part": {"generator": "drum", "parameters": {
            "diameter": 2 * RADIUS, "speed": f"{omega_of(froude)} rad/s", "fill_fraction": FILL,
            "lifter_count": LIFTERS, "lifter_height": LIFTER_HEIGHT}},
        "granular": {"material": "maize", "size": {"diameter": DIAMETER, "std": SIZE_STD}, "count": COUNT},
        "run": {"duration": duration, "contact": {"normal": "linear", "rolling": "constant"}},
        "output": {"video": False},
    }


def airborne_fraction(position: np.ndarray, radius: np.ndarray) -> float:
    """Share of seeds in free flight: more than half a diameter away from every other seed and from the
    wall (lifters included). Seeds hopping inside the flowing layer of a cascading bed lose contact for a
    moment too, but stay within a fraction of a diameter of their neighbours."""
    gap = np.linalg.norm(position[:, None, :] - position[None, :, :], axis=2) - (radius[:, None] + radius[None, :])
    np.fill_diagonal(gap, np.inf)
    wall_gap = RADIUS - LIFTER_HEIGHT - np.linalg.norm(position, axis=1) - radius
    free = (gap.min(axis=1) > 0.5 * DIAMETER) & (wall_gap > 0.5 * DIAMETER)
    return float(np.mean(free))


def relative_kinetic_energy(frame: dict[str, np.ndarray], omega: float) -> float:
    """Kinetic energy of the seeds' motion relative to the drum's rigid rotation about the origin."""
    alive = frame["alive"]
    pos, vel, mass = frame["position"][alive], frame["velocity"][alive], frame["mass"][alive]
    rigid = omega * np.column_stack([-pos[:, 1], pos[:, 0]])
    return float(0.5 * np.sum(mass * np.sum((vel - rigid) ** 2, axis=1)))


def column_tops(position: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The highest seed top in each seed-wide column across the drum (NaN where fewer than two seeds:
    a lone seed in flight is not the bed surface)."""
    edges = np.arange(-RADIUS, RADIUS + 1e-12, DIAMETER)
    column = np.digitize(position[:, 0], edges) - 1
    top = position[:, 1] + radius
    tops = np.full(len(edges) - 1, np.nan)
    for k in range(len(tops)):
        sel = column == k
        if np.count_nonzero(sel) >= 2:
            tops[k] = top[sel].max()
    return tops


def mean_surface(frames: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """The time-averaged free surface: columns present in 90 % of the snapshots, less the two at each end
    (where the surface meets the wall).

    Averaging over snapshots removes the seed-scale roughness of any one snapshot (about a diameter, as
    large as the sagitta itself); the mean shape of a steady flow is what the regimes are defined by."""
    tops = np.array([column_tops(f["position"][f["alive"]], f["radius"][f["alive"]]) for f in frames])
    centers = -RADIUS + DIAMETER * (np.arange(tops.shape[1]) + 0.5)
    present = np.mean(~np.isnan(tops), axis=0) >= 0.9
    if np.count_nonzero(present) < 5:
        return np.zeros(0), np.zeros(0)
    xs, ys = centers[present], np.nanmean(tops[:, present], axis=0)
    return xs[2:-2], ys[2:-2]


def sagitta(xs: np.ndarray, ys: np.ndarray) -> float:
    """How far the middle of a surface sags below the chord through its ends, from a least-squares parabola
    over the whole surface (signed: > 0 concave, i.e. steepening towards the higher end whichever way the
    drum turns; < 0 bulging). Least squares over all columns, so a few wandering end columns move it little,
    unlike the largest gap to a fitted curve."""
    half = (xs[-1] - xs[0]) / 2
    u = (xs - (xs[0] + xs[-1]) / 2) / half
    return float(np.polyfit(u, ys, 2)[0])


def classify(frames: list[dict[str, np.ndarray]], omega: float) -> tuple[str, dict[str, float]]:
    late = frames[len(frames) // 2:]
    energy = np.asarray([relative_kinetic_energy(f, omega) for f in late])
    quiet = float(np.mean(energy < 0.1 * energy.mean())) if energy.size and energy.mean() > 0 else 1.0
    angle = sag = 0.0
    xs, ys = mean_surface(late)
    if len(xs) >= 5:
        slope, icpt = fit_line(xs, ys)
        angle = abs(math.degrees(math.atan(slope)))
        sag = sagitta(xs, ys) / RADIUS
    flight = [airborne_fraction(f["position"][f["alive"]], f["radius"][f["alive"]]) for f in late]
    stats = {"airborne": float(np.mean(flight)) if flight else 0.0, "angle": angle, "quiet": quiet, "sagitta": sag}
    if stats["airborne"] > AIRBORNE_MIN:
        return "cataracting", stats
    if stats["quiet"] > QUIET_MIN:
        return "slumping", stats
    if stats["sagitta"] > SAG_MIN:
        return "cascading", stats
    return "rolling", stats


def run(out: Path, fast: bool) -> CaseResult:
    started = time.perf_counter()
    rows, hits = [], 0
    fig, ax = figure("Rotating drum regimes", "Froude number", "dynamic angle (deg)")
    for froude, expected, duration in CASES:
        regimes = []
        for seed in SEEDS:
            design = drum_design(froude, duration)
            design["run"]["random_seed"] = seed
            _, frames = run_design(design, every=SAMPLE_EVERY)
            regime, s = classify(frames, omega_of(froude))
            regimes.append(regime)
            rows.append(f"| {froude:g} | {expected} | {seed} | {regime} | {s['angle']:.1f} | "
                        f"{100 * s['quiet']:.0f} % | {s['sagitta']:+.3f} | {100 * s['airborne']:.1f} % |")
            ax.plot([froude], [s["angle"]], "o" if regime == expected else "x", ms=9, color="C0")
        hits += all(r == expected for r in regimes)
        label = expected if all(r == expected for r in regimes) else "/".join(sorted(set(regimes)))
        ax.annotate(label, (froude, s["angle"]), textcoords="offset points", xytext=(5, 5))
    ax.set_xscale("log")
    plot = save_figure(fig, out / "validation_drum.png")
    details = ["| Fr | expected | fill seed | classified | mean angle (deg) | quiet snapshots | sagitta (R) "
               "| airborne |",
               "|---|---|---|---|---|---|---|---|", *rows, "",
               f"Drum {2000 * RADIUS:.0f} mm with {LIFTERS} lifters {1000 * LIFTER_HEIGHT:.0f} mm high, {COUNT} "
               f"maize disks (d = {1000 * DIAMETER:.0f} mm, 10 % spread), rolling friction preset; second half of "
               f"each run sampled every {1000 * SAMPLE_EVERY:.0f} ms; angle and sagitta of the time-averaged "
               f"surface. Rules: airborne > {100 * AIRBORNE_MIN:.0f} % cataracting; K_rel below a tenth of its "
               f"mean in > {100 * QUIET_MIN:.0f} % of snapshots slumping; surface sagging below its chord by > "
               f"{SAG_MIN:g} R (a fitted parabola) cascading; else rolling. A regime counts only when all "
               f"{len(SEEDS)} fills (random seeds {', '.join(map(str, SEEDS))}) are classified as expected: "
               "fills 1-6 were looked at while the cascading rule was designed and revised, so these are fresh ones."]
    return CaseResult("drum", "Rotating drum: regime vs Froude number", f"{hits} of {len(CASES)} regimes",
                      f"{len(CASES)} of {len(CASES)}", hits == len(CASES), plot, details,
                      time.perf_counter() - started)
