"""A bonded bar's elastic modulus against its bond stiffness (parallel bonds, kernels/bonds.py).

A free chain of disks, bonded to its neighbours across a small gap (their contacts never close), is set
ringing in its first axial free-free mode; the period T = 2 L / c with c = sqrt(E / rho) gives E. The bar's
density is one disk's mass per spacing over the bond's section (2 lambda r wide, 2 r deep: the 2D bond's
default square section), so the theory is E = k_n s (s the disk spacing: each bond is a spring k_n A over a
length s), whatever the radius multiplier lambda.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from kernels.scene import MaterialSpec, disk_scene
from workbench.validate.report import CaseResult, figure, save_figure

R = 0.002  # m, every disk
DISKS = 20
GAP = 2e-5  # m
DENSITY = 2000.0
TOLERANCE = 0.05  # relative, on the modulus
FULL = ((1e9, 1.0), (1e9, 0.5), (2.5e8, 1.0), (2.5e8, 0.5))  # (k_n in Pa/m, radius multiplier)
FAST = ((1e9, 1.0), (2.5e8, 0.5))


def _period(signal: np.ndarray, dt: float) -> float:
    y = signal - signal.mean()
    crossings = np.nonzero(np.diff(np.sign(y)) != 0)[0]
    return 2 * dt * float(np.mean(np.diff(crossings)))


def bar_modulus(kn: float, lam: float) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Measured and theoretical modulus (Pa) of the bonded bar, and its length over time (t, L - L0)."""
    from kernels.bonds import BondSpec
    from kernels.config import EngineConfig
    from kernels.engine import StepOptions, shared_engine

    spacing = 2 * R + GAP
    x = (np.arange(DISKS) - (DISKS - 1) / 2) * spacing
    mode = np.cos(math.pi * (x / (DISKS * spacing) + 0.5))  # the first free-free mode, antisymmetric
    mat = MaterialSpec("bar", density=DENSITY, stiffness=1e4, restitution=0.5, friction=0.5,
                       youngs_modulus=1e7, poisson_ratio=0.3)
    scene = disk_scene(np.column_stack([x, np.zeros(DISKS)]), R, mat,
                       velocities=np.column_stack([2e-4 * mode, np.zeros(DISKS)]), gravity=(0.0, 0.0),
                       domain=(-0.5, -0.5, 0.5, 0.5))
    scene.bonds = BondSpec(at=2e-6, normal_stiffness=kn, shear_stiffness=kn / 3, tensile_strength=5e4,
                           shear_strength=5e4, radius_multiplier=lam, gap=3e-5)
    engine = shared_engine(EngineConfig(particles=512, primitives=64, bodies=4, cells=1 << 15, serial=True,
                                        bonds=True, clumps=False))
    engine.load(scene, StepOptions(dt_fraction=0.01))
    # 20 samples per expected period: some 75 periods in 1500 samples, 150 zero crossings to time them by
    mass = 4 / 3 * math.pi * R**3 * DENSITY
    rho = mass / (spacing * 2 * lam * R * 2 * R)  # one disk per spacing over the bond's section
    expected = 2 * DISKS * spacing / math.sqrt(kn * spacing / rho)
    every = max(1, int(expected / 20 / engine.dt))
    times, lengths = [], []
    for _ in range(1500):
        engine.step(every)
        st = engine.state()
        times.append(engine.time)
        lengths.append(st["position"][-1, 0] - st["position"][0, 0])
    if engine.counters()["bonds_made"] != DISKS - 1:
        raise RuntimeError(f"the bar made {engine.counters()['bonds_made']} bonds, not {DISKS - 1}")
    period = _period(np.array(lengths[10:]), every * engine.dt)
    length = np.array(lengths)
    return rho * (2 * DISKS * spacing / period) ** 2, kn * spacing, np.array(times), length - length.mean()


def run(out: Path, fast: bool) -> CaseResult:
    started = time.perf_counter()
    rows, worst = [], 0.0
    fig, ax = figure("Bonded bar: first axial mode", "time (ms)", "bar length - mean (um)")
    for kn, lam in (FAST if fast else FULL):
        measured, theory, t, stretch = bar_modulus(kn, lam)
        error = (measured - theory) / theory
        worst = max(worst, abs(error))
        rows.append(f"| {kn:.3g} | {lam:g} | {theory / 1e6:.4f} | {measured / 1e6:.4f} | {100 * error:+.2f} % |")
        ax.plot(1e3 * t[:100], 1e6 * stretch[:100], label=f"k_n {kn:.2g} Pa/m, lambda {lam:g}")
    ax.legend()
    plot = save_figure(fig, out / "validation_bonded.png")
    details = ["| k_n (Pa/m) | radius multiplier | theory E = k_n s (MPa) | measured E (MPa) | error |",
               "|---|---|---|---|---|", *rows, "",
               f"A free chain of {DISKS} disks (r = {R * 1e3:g} mm, {GAP * 1e6:g} um apart, so only the bonds act) "
               "rings in its first axial mode; E = rho (2 L / T)^2 from the period T of its length, rho = disk "
               "mass / (spacing x bond section 2 lambda r x 2 r)."]
    return CaseResult("bonded", "Bonded bar modulus vs bond stiffness", f"max error {100 * worst:.2f} %",
                      f"<= {100 * TOLERANCE:.0f} % of E = k_n s", worst <= TOLERANCE, plot, details,
                      time.perf_counter() - started)
