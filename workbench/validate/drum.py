"""Rotating drum: flow regime against the Froude number Fr = omega^2 R / g.

A 200 mm drum, 35 % filled with about 320 maize disks (d = 6 mm, D/d = 33), its wall roughened by 40
short lifter bars (half a seed high) so the bed cannot slip as a block; Froude numbers inside the bands
of Mellmann (2001, Powder Technology 118, Fig. 4) for slumping, rolling, cascading and cataracting.

Each Froude number runs from three random fills (``SEEDS``); a regime counts only when all three are read
right. The regime is read from state snapshots of the second half of each run (every 50 ms), by rules fixed
from the regimes' definitions before any run was judged:
- cataracting: seeds in free flight (more than half a diameter from every seed and the wall) are more
  than 3 % of the bed;
- slumping: the flow is intermittent: the kinetic energy of the seeds' motion relative to the drum's rigid
  rotation, K_rel = sum m |v - omega x r|^2 / 2, is below a tenth of its mean in more than 25 % of the
  snapshots (the bed rides up with the drum between avalanches; a rolling bed flows all the time);
- cascading: the time-averaged free surface is S-shaped: a cubic fitted to it bends more than 4 % of R
  off its chord;
- rolling: otherwise (a steady flow under a flat surface).

Known limitation (measured, rules kept as they were): the S-bend rule does not separate rolling from cascading
robustly. Over fills 1-3 the cascading bed (Fr 0.08) bends 0.049, 0.037 and 0.036 R and the rolling bed (Fr
3e-3) 0.008, 0.028 and 0.023 R: the cascading mean sits on the 0.04 R rule. The dynamic angle separates them
cleanly (33.6-35.2 against 24.8-25.7 deg). With d = 4 mm (720 seeds, D/d = 50) the rolling bed bent 0.061 R
and the cascading one 0.051 R. Averaging longer does not settle it: over 5 s instead of 2 s (10 s runs) the
cascading fills bend 0.027, 0.026 and 0.038 R and the rolling ones 0.008, 0.028 and 0.019 R, while the angles
stay apart (34.3-35.3 against 26.7-27.7 deg). The reason: the largest gap between the cubic and the chord sits
in the end columns of the surface in most windows, so the measure follows the surface's ends, which move from
window to window (0.008-0.030 R over 1-2 s windows of one steady rolling run). A better S-shape measure would
ignore the ends, e.g. the difference of the upper and lower thirds' slopes; it has to be fixed and checked on
synthetic beds before it meets new runs. The case reports the failure rather than a threshold picked after the
runs.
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
# needs ~5 s to reach its angle of repose; the faster drums reach a steady flow within a second.
CASES = [(1e-4, "slumping", 10.0), (3e-3, "rolling", 4.0), (8e-2, "cascading", 4.0), (0.6, "cataracting", 4.0)]
AIRBORNE_MIN, QUIET_MIN, BEND_MIN = 0.03, 0.25, 0.04
# Each Froude number runs from three random fills; a regime counts only if all three read right. One fill's
# verdict can be chance: the S-bend of the same case spread 0.036-0.049 R over fills (0.008-0.028 R rolling).
SEEDS = (1, 2, 3)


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
    large as the S-bend itself); the mean shape of a steady flow is what the regimes are defined by."""
    tops = np.array([column_tops(f["position"][f["alive"]], f["radius"][f["alive"]]) for f in frames])
    centers = -RADIUS + DIAMETER * (np.arange(tops.shape[1]) + 0.5)
    present = np.mean(~np.isnan(tops), axis=0) >= 0.9
    if np.count_nonzero(present) < 5:
        return np.zeros(0), np.zeros(0)
    xs, ys = centers[present], np.nanmean(tops[:, present], axis=0)
    return xs[2:-2], ys[2:-2]


def classify(frames: list[dict[str, np.ndarray]], omega: float) -> tuple[str, dict[str, float]]:
    late = frames[len(frames) // 2:]
    energy = np.asarray([relative_kinetic_energy(f, omega) for f in late])
    quiet = float(np.mean(energy < 0.1 * energy.mean())) if energy.size and energy.mean() > 0 else 1.0
    angle = bend = 0.0
    xs, ys = mean_surface(late)
    if len(xs) >= 5:
        slope, icpt = fit_line(xs, ys)
        angle = abs(math.degrees(math.atan(slope)))
        cubic = np.polyval(np.polyfit(xs, ys, 3), xs)
        bend = float(np.max(np.abs(cubic - (slope * xs + icpt)))) / RADIUS
    flight = [airborne_fraction(f["position"][f["alive"]], f["radius"][f["alive"]]) for f in late]
    stats = {"airborne": float(np.mean(flight)) if flight else 0.0, "angle": angle, "quiet": quiet, "bend": bend}
    if stats["airborne"] > AIRBORNE_MIN:
        return "cataracting", stats
    if stats["quiet"] > QUIET_MIN:
        return "slumping", stats
    if stats["bend"] > BEND_MIN:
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
                        f"{100 * s['quiet']:.0f} % | {s['bend']:.3f} | {100 * s['airborne']:.1f} % |")
            ax.plot([froude], [s["angle"]], "o" if regime == expected else "x", ms=9, color="C0")
        hits += all(r == expected for r in regimes)
        label = expected if all(r == expected for r in regimes) else "/".join(sorted(set(regimes)))
        ax.annotate(label, (froude, s["angle"]), textcoords="offset points", xytext=(5, 5))
    ax.set_xscale("log")
    plot = save_figure(fig, out / "validation_drum.png")
    details = ["| Fr | expected | fill seed | classified | mean angle (deg) | quiet snapshots | S-bend (R) | airborne |",
               "|---|---|---|---|---|---|---|---|", *rows, "",
               f"Drum {2000 * RADIUS:.0f} mm with {LIFTERS} lifters {1000 * LIFTER_HEIGHT:.0f} mm high, {COUNT} "
               f"maize disks (d = {1000 * DIAMETER:.0f} mm, 10 % spread), rolling friction preset; second half of "
               f"each run sampled every {1000 * SAMPLE_EVERY:.0f} ms; angle and bend of the time-averaged surface. Rules: airborne > {100 * AIRBORNE_MIN:.0f} % "
               f"cataracting; K_rel below a tenth of its mean in > {100 * QUIET_MIN:.0f} % of snapshots "
               f"slumping; cubic bend > {BEND_MIN:g} R cascading; else rolling. A regime counts only when "
               f"all {len(SEEDS)} fills (random seeds {', '.join(map(str, SEEDS))}) are classified as expected: "
               "one run's S-bend varies by about +-0.01 R, as much as the gap between rolling and cascading."]
    return CaseResult("drum", "Rotating drum: regime vs Froude number", f"{hits} of {len(CASES)} regimes",
                      f"{len(CASES)} of {len(CASES)}", hits == len(CASES), plot, details,
                      time.perf_counter() - started)
