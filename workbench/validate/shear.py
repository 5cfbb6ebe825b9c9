"""Direct shear box (workbench.lab.shear_box): the Mohr-Coulomb friction angle of a cohesionless soil is the
same over a low and a high range of normal stress, and the cohesion intercept rises with the adhesion of
the Luding law.

Soft contacts lower the friction angle as the stress rises (the stiffness number k / (sigma t) falls), so
the box's soil is stiffened to STIFFNESS here, which keeps that number above 250 over the stresses used.
Part 1: sandy loam (linear law, constant rolling resistance) sheared at three normal stresses of a low and
three of a high range; a Mohr-Coulomb line through each range's residual shear stresses (against the
normal stress measured on the shear plane). A frictional material's envelope is a straight line through
the origin, so the two ranges' angles agree (target: within 2 deg). Part 2: the same soil under the Luding
law (unloading over loading stiffness 2) at adhesion ratios kc/k1 from 0 up; the envelope's intercept (the
cohesion) rises with the ratio (target: every step up raises it). Every test starts from one settled bed.
Fast mode runs part 1 only (six tests).
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from workbench.validate.report import CaseResult, figure, save_figure

DESIGN = Path(__file__).resolve().parents[2] / "designs" / "soil" / "shear_box.yaml"
LOW, HIGH = (3e3, 4.5e3, 6e3), (9e3, 12e3, 15e3)  # Pa
COHESION_STRESSES = (5e3, 10e3, 15e3)
ADHESION = (0.0, 1.0)
STIFFNESS = 3e4  # N/m: contact stiffness number k / (sigma t) >= 250 at 15 kPa (overlaps below 0.4 % of d)
UNLOADING = 2.0
TOLERANCE_DEG = 2.0
WHICH = "residual"


def base_spec():
    import yaml

    from workbench.lab.shear_box import read_spec

    spec = read_spec(yaml.safe_load(DESIGN.read_text()), str(DESIGN))
    return replace(spec, overrides=tuple(sorted(dict(spec.overrides, stiffness=STIFFNESS).items())))


def run(out: Path, fast: bool) -> CaseResult:
    from workbench.analysis.strength import mohr_coulomb
    from workbench.lab.shear_box import shear_series

    started = time.perf_counter()
    spec = base_spec()
    fig, ax = figure("Direct shear box: Mohr-Coulomb envelopes", "normal stress (kPa)", f"{WHICH} shear stress (kPa)")
    cohesion = []
    for ratio in (() if fast else ADHESION):
        luding = replace(spec, normal="luding", normal_stresses=COHESION_STRESSES,
                         overrides=tuple(sorted(dict(spec.overrides, unloading_ratio=UNLOADING,
                                                     adhesion_ratio=ratio).items())))
        c_tests, c_fits = shear_series(luding)
        fit = c_fits[WHICH]
        cohesion.append((ratio, fit))
        s = np.array([t["indices"]["normal_stress"] for t in c_tests])
        tau = np.array([t["indices"][f"{WHICH}_shear_stress"] for t in c_tests])
        ax.plot(s / 1e3, tau / 1e3, "s", label=f"luding kc/k1 {ratio:g}: c {fit['cohesion'] / 1e3:.2f} kPa")
    tests, _ = shear_series(replace(spec, normal_stresses=LOW + HIGH))
    points = [t["indices"] for t in tests]
    fits = {name: mohr_coulomb([p["normal_stress"] for p in part], [p[f"{WHICH}_shear_stress"] for p in part])
            for name, part in (("low", points[:3]), ("high", points[3:]))}
    gap = abs(fits["low"]["friction_angle"] - fits["high"]["friction_angle"])
    rows = []
    for name, part in (("low", points[:3]), ("high", points[3:])):
        f = fits[name]
        s = np.array([p["normal_stress"] for p in part])
        tau = np.array([p[f"{WHICH}_shear_stress"] for p in part])
        ax.plot(s / 1e3, tau / 1e3, "o", label=f"{name}: phi {f['friction_angle']:.1f} deg")
        line = np.linspace(0.0, s.max(), 2)
        ax.plot(line / 1e3, (f["cohesion"] + line * np.tan(np.radians(f["friction_angle"]))) / 1e3, "--")
        for p in part:
            rows.append(f"| {name} | {p['normal_stress_target'] / 1e3:g} | {p['normal_stress'] / 1e3:.3f} "
                        f"({100 * p['normal_stress_error']:+.1f} %) | {p['peak_shear_stress'] / 1e3:.3f} | "
                        f"{p['residual_shear_stress'] / 1e3:.3f} +- {p['residual_shear_stress_sd'] / 1e3:.3f} |")
    ax.legend(fontsize=8)
    plot = save_figure(fig, out / "validation_shear.png")
    rising = all(b[1]["cohesion"] > a[1]["cohesion"] for a, b in zip(cohesion, cohesion[1:]))  # fast: not run
    passed = gap <= TOLERANCE_DEG and rising
    c_rows = [f"| {r:g} | {f['cohesion'] / 1e3:.3f} +- {f['cohesion_error'] / 1e3:.3f} | "
              f"{f['friction_angle']:.2f} +- {f['friction_angle_error']:.2f} | {f['fit_r2']:.3f} |"
              for r, f in cohesion]
    details = [
        "| range | target sigma (kPa) | held on the plane (kPa) | peak tau (kPa) | residual tau (kPa) |",
        "|---|---|---|---|---|", *rows, "",
        "| range | friction angle (deg) | cohesion intercept (kPa) | r^2 |", "|---|---|---|---|",
        *[f"| {n} | {f['friction_angle']:.2f} +- {f['friction_angle_error']:.2f} | "
          f"{f['cohesion'] / 1e3:.3f} +- {f['cohesion_error'] / 1e3:.3f} | {f['fit_r2']:.3f} |"
          for n, f in fits.items()], "",
        f"| Luding adhesion ratio kc/k1 (k2/k1 = {UNLOADING:g}) | cohesion intercept (kPa) | friction angle (deg) "
        "| r^2 |", "|---|---|---|---|", *c_rows, "",
        f"Box {spec.length * 1e3:g} mm long, halves {spec.half_height * 1e3:g} mm deep, {spec.material} disks "
        f"d = {spec.diameter * 1e3:g} +- {spec.std * 1e3:g} mm, {points[0]['particles']} of them; sheared "
        f"{spec.shear_displacement * 1e3:g} mm at {spec.shear_speed * 1e3:g} mm/s under a dead-weight cap. "
        f"Residual stress: mean over the last 30 % of the displacement (+- its sd); fit errors are standard errors. "
        f"Angle difference between the ranges {gap:.2f} deg; cohesion rising with adhesion: "
        f"{('yes' if rising else 'no') if cohesion else 'not run (fast mode: the friction ranges only)'}.",
    ]
    steps = " -> ".join(f"{f['cohesion'] / 1e3:.2f}" for _, f in cohesion)
    measured = (f"phi {fits['low']['friction_angle']:.1f} / {fits['high']['friction_angle']:.1f} deg "
                f"(low / high sigma); c {steps} kPa")
    return CaseResult("shear", "Direct shear box: friction angle and cohesion", measured,
                      f"angles within {TOLERANCE_DEG:g} deg; c rising with kc/k1", passed, plot, details,
                      time.perf_counter() - started)
