"""Strength indices of soil calibration tests (numpy only): the shear-stress curve of a direct shear box, its
peak and residual stress, the Mohr-Coulomb envelope over several normal stresses, and the tensile strength
of a Brazilian disc or the compressive strength of a uniaxial specimen.

Stresses of a 2D section. A section is a slice ``thickness`` deep (``run.thickness`` with ``mass_model:
disk``; with spheres the mean volume-equivalent diameter, as `workbench.analysis.dosing.slice_depth`), so a
force F of the section acting over a length L of it is the stress F / (L thickness).

Forces come from the engine's cumulative body impulses (``engine.loads()["impulse"]``, N s): the mean force
over an interval is the impulse's change over it divided by its length (`interval_forces`).
"""
from __future__ import annotations

import math

import numpy as np

from workbench.errors import UserError

UNITS = {
    "peak_shear_stress": "Pa", "residual_shear_stress": "Pa", "residual_shear_stress_sd": "Pa",
    "peak_displacement": "m", "normal_stress": "Pa", "normal_stress_target": "Pa", "normal_stress_error": "",
    "friction_angle": "deg", "friction_angle_error": "deg", "cohesion": "Pa", "cohesion_error": "Pa",
    "fit_r2": "", "tensile_strength": "Pa", "compressive_strength": "Pa", "peak_force": "N",
}
RESIDUAL_FROM = 0.7  # the residual stress is the mean over the last 30 % of the shear displacement
PEAK_SMOOTHING = 5  # samples in the running mean the peak is taken from (one noisy sample is no peak)


def interval_forces(times: np.ndarray, impulse: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean force over each interval between samples of a cumulative impulse: (mid-interval times (n-1,),
    forces (n-1, ...)) from ``times`` (n,) and ``impulse`` (n, ...)."""
    t = np.asarray(times, dtype=float).reshape(-1)
    imp = np.asarray(impulse, dtype=float)
    if len(imp) != len(t):
        raise ValueError(f"impulse has {len(imp)} samples but times has {len(t)}")
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("times must hold at least two strictly increasing samples")
    span = np.diff(t).reshape((-1,) + (1,) * (imp.ndim - 1))
    return 0.5 * (t[1:] + t[:-1]), np.diff(imp, axis=0) / span


def section_stress(force: np.ndarray | float, length: float, thickness: float) -> np.ndarray:
    """Stress (Pa) of a section force (N) acting over ``length`` of a slice ``thickness`` deep."""
    if not (length > 0 and thickness > 0):
        raise UserError(f"a stress needs a positive length and slice thickness, got {length!r} m, {thickness!r} m")
    return np.asarray(force, dtype=float) / (length * thickness)


def peak_and_residual(displacement: np.ndarray, shear_stress: np.ndarray,
                      residual_from: float = RESIDUAL_FROM) -> dict[str, float]:
    """Peak shear stress (the largest running mean of PEAK_SMOOTHING samples) and the displacement where it
    lies; residual shear stress: mean and sd over the displacements past ``residual_from`` of the last one."""
    x = np.asarray(displacement, dtype=float).reshape(-1)
    tau = np.asarray(shear_stress, dtype=float).reshape(-1)
    if len(x) != len(tau) or len(x) < PEAK_SMOOTHING:
        raise ValueError(f"need at least {PEAK_SMOOTHING} samples of equal length, got {len(x)} and {len(tau)}")
    smooth = np.convolve(tau, np.ones(PEAK_SMOOTHING) / PEAK_SMOOTHING, mode="valid")
    k = int(np.argmax(smooth))
    tail = tau[x >= residual_from * x[-1]]
    return {"peak_shear_stress": float(smooth[k]), "peak_displacement": float(x[k + PEAK_SMOOTHING // 2]),
            "residual_shear_stress": float(np.mean(tail)), "residual_shear_stress_sd": float(np.std(tail))}


def mohr_coulomb(normal_stress, shear_stress) -> dict[str, float]:
    """Least-squares Mohr-Coulomb envelope tau = c + sigma tan(phi) through (sigma, tau) points (Pa).

    Returns ``friction_angle`` phi (deg), ``cohesion`` c (Pa, the intercept; negative when the points say
    so), their standard errors ``friction_angle_error`` (deg) and ``cohesion_error`` (Pa) from the fit's
    residual variance (n - 2 degrees of freedom), ``fit_r2`` and ``points``. Three points at least (two
    give a line with no error estimate), at two or more distinct normal stresses."""
    s = np.asarray(normal_stress, dtype=float).reshape(-1)
    t = np.asarray(shear_stress, dtype=float).reshape(-1)
    if len(s) != len(t):
        raise ValueError(f"{len(s)} normal stresses but {len(t)} shear stresses")
    if len(s) < 3 or len(np.unique(s)) < 2:
        raise UserError(f"a Mohr-Coulomb fit needs at least 3 tests at 2 or more normal stresses, got {len(s)} "
                        "tests; list three or more normal_stresses")
    a = np.column_stack([s, np.ones_like(s)])
    (slope, intercept), *_ = np.linalg.lstsq(a, t, rcond=None)
    resid = t - (slope * s + intercept)
    dof = len(s) - 2
    var = float(resid @ resid) / dof if dof > 0 else 0.0
    cov = var * np.linalg.inv(a.T @ a)
    slope_err, intercept_err = math.sqrt(max(cov[0, 0], 0.0)), math.sqrt(max(cov[1, 1], 0.0))
    total = float(((t - t.mean()) ** 2).sum())
    return {"friction_angle": math.degrees(math.atan(slope)),
            "friction_angle_error": math.degrees(slope_err / (1.0 + slope**2)),  # d(atan)/d(slope)
            "cohesion": float(intercept), "cohesion_error": intercept_err,
            "fit_r2": 1.0 - float(resid @ resid) / total if total > 0 else 1.0, "points": int(len(s))}


def brazilian_tensile_strength(peak_force: float, diameter: float, thickness: float) -> float:
    """Indirect tensile strength of a disc split between two platens, sigma_t = 2 F / (pi D t) (Pa), with F
    the section's peak platen force (N) and t the slice thickness (plane strain: per unit thickness)."""
    if not (diameter > 0 and thickness > 0):
        raise UserError(f"a Brazilian test needs a positive diameter and thickness, got {diameter!r}, {thickness!r}")
    return 2.0 * float(peak_force) / (math.pi * diameter * thickness)


def uniaxial_strength(peak_force: float, width: float, thickness: float) -> float:
    """Compressive strength of a specimen ``width`` wide: the peak platen force over its section (Pa)."""
    return float(section_stress(peak_force, width, thickness))


__all__ = ["UNITS", "brazilian_tensile_strength", "interval_forces", "mohr_coulomb", "peak_and_residual",
           "section_stress", "uniaxial_strength"]
