"""Angle of repose of the maize preset: a fixed-base heap poured from a point source; slope fitted to its flanks.

Seeds are fed one by one just above the apex of the growing heap on a finite steel plate; once the heap
reaches the plate's edges the surplus rolls off (and leaves the domain), so the heap that remains stands at
the angle of repose (the fixed-base method). The feed point follows the apex, so drop heights stay small.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from kernels.scene import disk_scene
from workbench.validate.common import fit_line, library_pair, polydisperse, small_engine
from workbench.validate.report import CaseResult, figure, save_figure

TARGET_DEG, TOLERANCE_DEG = 27.8, 3.0
DIAMETER = 0.008
PLATE_HALF = 0.09
FEED_RATE = 60.0  # seeds/s
SWEEP = (0.0, 0.15, 0.5)  # rolling friction values of the trend sweep (seed-seed and seed-wall)
POURS, SWEEP_POURS = (3, 11, 19, 27, 35), (3, 11, 19)  # random seeds of the repeated pours
COUNT = 250


def heap_scene(rolling_friction: float | None, count: int, seed: int = 3, material: str = "maize"):
    """``count`` dormant disks of ``material`` (8 mm +- 10 %) above a steel plate; ``rolling_friction`` None
    keeps the library preset."""
    maize, steel, pairs = library_pair(material, "steel")
    if rolling_friction is not None:  # documented override of this case's sweep, not a library change
        pairs = {key: replace(p, rolling_friction=rolling_friction) for key, p in pairs.items()}
    rng = np.random.default_rng(seed)
    parked = np.tile([-0.14, 0.4], (count, 1))  # dormant seeds do not interact; activate() places them
    radii = polydisperse(rng, count, DIAMETER / 2, 0.1)
    scene = disk_scene(parked, radii, maize, segments=[(-PLATE_HALF, 0.0, PLATE_HALF, 0.0)], arcs=base_bumps(),
                       wall_material=steel, domain=(-0.15, -0.05, 0.15, 0.45))
    return replace(scene, pairs=pairs, alive=np.zeros(count, bool))


def base_bumps() -> list[tuple[float, float, float, float, float]]:
    """Half-disk bumps (one seed radius, 1.1 d apart) across the plate: a glued-seed rough base."""
    pitch = 1.1 * DIAMETER
    xs = np.arange(-PLATE_HALF + DIAMETER / 2, PLATE_HALF - DIAMETER / 2 + 1e-9, pitch)
    xs += (PLATE_HALF - DIAMETER / 2 - xs[-1]) / 2  # centred on the plate
    return [(float(x), 0.0, DIAMETER / 2, 0.0, math.pi) for x in xs]


def heap_angle(position: np.ndarray, radius: np.ndarray) -> tuple[float, list[tuple[np.ndarray, np.ndarray]]]:
    """Mean flank angle (deg) of the heap on the plate, from lines fitted to the top of each column bin."""
    on_plate = (position[:, 1] > 0) & (position[:, 1] < 0.095) & (np.abs(position[:, 0]) < PLATE_HALF)
    x, top = position[on_plate, 0], position[on_plate, 1] + radius[on_plate]
    angles, flanks = [], []
    for side in (-1, 1):
        edges = np.arange(0.15 * PLATE_HALF, 0.9 * PLATE_HALF, DIAMETER)
        bx, by = [], []
        for lo in edges:
            sel = (side * x >= lo) & (side * x < lo + DIAMETER)
            if np.any(sel):
                bx.append(side * (lo + DIAMETER / 2))
                by.append(float(top[sel].max()))
        if len(bx) >= 3:
            slope, _ = fit_line(np.array(bx), np.array(by))
            angles.append(math.degrees(math.atan(abs(slope))))
            flanks.append((np.array(bx), np.array(by)))
    return (float(np.mean(angles)) if angles else float("nan")), flanks


def pour(rolling_friction: float | None, count: int, seed: int = 3,
         material: str = "maize") -> tuple[float, np.ndarray, np.ndarray]:
    """Pour ``count`` seeds at FEED_RATE onto the plate, let the heap come to rest; (angle, positions, radii)."""
    engine = small_engine("linear", "constant", particles=512)
    engine.load(heap_scene(rolling_friction, count, seed, material))
    rng = np.random.default_rng(seed + 1)
    per_feed = max(1, int(round(1.0 / (FEED_RATE * engine.dt))))
    for i in range(count):
        st = engine.state()
        alive = st["alive"]
        near_axis = alive & (np.abs(st["position"][:, 0]) < 2 * DIAMETER)
        apex = float((st["position"][near_axis, 1] + st["radius"][near_axis]).max()) if near_axis.any() else 0.0
        x = rng.uniform(-0.25, 0.25) * DIAMETER
        engine.activate(np.array([i]), np.array([[x, apex + 1.5 * DIAMETER]]), np.array([[0.0, -0.3]]))
        engine.step(per_feed)
    for _ in range(30):  # until the heap is at rest (or 3 s)
        engine.step(int(0.1 / engine.dt))
        st = engine.state()
        speeds = np.linalg.norm(st["velocity"][st["alive"]], axis=1)
        if not len(speeds) or speeds.max() < 0.01:
            break
    st = engine.state()
    alive = st["alive"]
    position, radius = st["position"][alive], st["radius"][alive]
    return heap_angle(position, radius)[0], position, radius


def mean_angle(rolling_friction: float | None, seeds: tuple[int, ...]) -> tuple[float, float, list]:
    """Mean and standard deviation of the heap angle over pours with different random seeds, and the pours."""
    pours = [pour(rolling_friction, COUNT, s) for s in seeds]
    angles = [p[0] for p in pours]
    return float(np.mean(angles)), float(np.std(angles)), pours


def run(out: Path, fast: bool) -> CaseResult:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from workbench.materials import pair_spec

    started = time.perf_counter()
    preset_rf = float(pair_spec("maize", "maize").rolling_friction)
    angle, spread, pours = mean_angle(None, POURS[:2] if fast else POURS)
    sweep = [] if fast else [(rf, *mean_angle(rf, SWEEP_POURS)[:2]) for rf in SWEEP]
    points = sorted([(preset_rf, angle, spread), *sweep])
    rising = bool(fast or (fit_line([p[0] for p in points], [p[1] for p in points])[0] > 0
                           and points[-1][1] > points[0][1] + 3.0))
    passed = abs(angle - TARGET_DEG) <= TOLERANCE_DEG and rising
    figure("", "", "")  # selects the headless backend
    plt.close("all")
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.0, 6.5), dpi=100, gridspec_kw={"height_ratios": [1.2, 1]})
    _, pos, rad = pours[0]
    for (x, y), r in zip(pos, rad):
        ax.add_patch(Circle((x, y), r, fc="goldenrod", ec="k", lw=0.3))
    for bx, by in heap_angle(pos, rad)[1]:
        slope, icpt = fit_line(bx, by)
        ax.plot(bx, slope * bx + icpt, "r-", lw=2)
    ax.set_xlim(-0.1, 0.1)
    ax.set_ylim(-0.01, 0.08)
    ax.set_aspect("equal")
    ax.set_title(f"Maize heap (preset, first pour): {pours[0][0]:.1f} deg")
    ax2.errorbar([p[0] for p in points], [p[1] for p in points], yerr=[p[2] for p in points], fmt="o-",
                 capsize=3, label="measured (mean +- sd of pours)")
    ax2.axhspan(TARGET_DEG - TOLERANCE_DEG, TARGET_DEG + TOLERANCE_DEG, color="g", alpha=0.15, label="target")
    ax2.set_xlabel("rolling friction mu_r")
    ax2.set_ylabel("angle of repose (deg)")
    ax2.grid(alpha=0.3)
    ax2.legend()
    plot = save_figure(fig, out / "validation_repose.png")
    details = ["| rolling friction mu_r (seed-seed, seed-plate) | pours | angle of repose (deg), mean +- sd |",
               "|---|---|---|",
               f"| {preset_rf:g} seed-seed (library preset) | {len(pours)} | {angle:.1f} +- {spread:.1f} |"]
    details += [f"| {rf:g} (override) | {len(SWEEP_POURS)} | {a:.1f} +- {s:.1f} |" for rf, a, s in sweep]
    details += ["", f"Fixed-base heap: {COUNT} maize disks (d = 8 mm +- 10 %) fed one by one at {FEED_RATE:g}/s "
                "just above the apex onto a 180 mm steel plate roughened by half-disk bumps (a glued seed "
                "layer); the surplus rolls off the edges. The flank angle is the mean of lines fitted to the "
                "highest seed in each 8 mm column of both flanks (15-90 % of the plate half-width); single pours "
                "scatter by a few degrees, so the figure is the mean over pours with different random seeds. "
                "The sweep overrides rolling friction for seed-seed and seed-plate contacts in this case only.",
                "" if fast else f"Angle rises with rolling friction (positive slope and at least 3 deg from the "
                f"lowest to the highest mu_r): {'yes' if rising else 'no'}."]
    return CaseResult("repose", "Angle of repose, maize preset", f"{angle:.1f} +- {spread:.1f} deg",
                      f"{TARGET_DEG} +- {TOLERANCE_DEG} deg" + ("" if fast else ", rising with rolling friction"),
                      passed, plot, details, time.perf_counter() - started)
