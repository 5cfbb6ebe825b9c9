"""Drive loads and wear of a meter's bodies: torque and power statistics, wear per body."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from workbench.errors import UserError


def _time_average(times: np.ndarray, values: np.ndarray) -> float:
    """Trapezoidal time average (uneven sampling allowed); the plain value for a single sample."""
    if len(times) == 1:
        return float(values[0])
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(times)) / (times[-1] - times[0]))


def torque_power_stats(times: np.ndarray, torque: np.ndarray, omega: float | np.ndarray,
                       transient: float = 0.0) -> dict[str, float]:
    """Time-averaged and peak torque (N m) and power (W) from samples at or after ``transient``.

    power = torque * omega (omega in rad/s, a constant or one value per sample). Means and RMS are time
    averages (trapezoidal rule), peaks are the largest magnitudes.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    torque = np.asarray(torque, dtype=float).reshape(-1)
    omega = np.broadcast_to(np.asarray(omega, dtype=float), times.shape)
    if torque.shape != times.shape:
        raise ValueError(f"torque has {torque.size} samples but times has {times.size}")
    keep = times >= transient
    if not keep.any():
        raise UserError(f"no torque samples after the transient ({transient:g} s); shorten "
                        "analysis.transient or run longer")
    times, torque, omega = times[keep], torque[keep], omega[keep]
    power = torque * omega
    return {
        "mean_torque": _time_average(times, torque),
        "peak_torque": float(np.max(np.abs(torque))),
        "rms_torque": float(np.sqrt(_time_average(times, torque**2))),
        "mean_power": _time_average(times, power),
        "peak_power": float(np.max(np.abs(power))),
    }


def wear_summary(wear_per_primitive: np.ndarray, prim_body: np.ndarray, body_names: Sequence[str]) -> dict:
    """Archard wear per body: {"total", "bodies": {name: {"total", "share" (%), "max", "hotspot"}}, "hotspot"}.

    ``hotspot`` is the index (into the scene's primitive arrays) of the most-worn primitive; the top-level
    hotspot names its body too.
    """
    wear = np.asarray(wear_per_primitive, dtype=float).reshape(-1)
    owner = np.asarray(prim_body, dtype=int).reshape(-1)
    if wear.shape != owner.shape:
        raise ValueError(f"wear has {wear.size} primitives but prim_body has {owner.size}")
    if len(owner) and (owner.min() < 0 or owner.max() >= len(body_names)):
        raise ValueError(f"prim_body refers to body {owner.max()} but only {len(body_names)} names were given")
    total = float(wear.sum())
    bodies = {}
    for index, name in enumerate(body_names):
        mine = np.flatnonzero(owner == index)
        body_total = float(wear[mine].sum()) if len(mine) else 0.0
        hotspot = int(mine[np.argmax(wear[mine])]) if len(mine) else None
        bodies[name] = {
            "total": body_total,
            "share": 100.0 * body_total / total if total > 0 else 0.0,
            "max": float(wear[hotspot]) if hotspot is not None else 0.0,
            "hotspot": hotspot,
        }
    top = int(np.argmax(wear)) if len(wear) else None
    return {
        "total": total,
        "bodies": bodies,
        "hotspot": (None if top is None
                    else {"body": body_names[owner[top]], "primitive": top, "wear": float(wear[top])}),
    }


__all__ = ["torque_power_stats", "wear_summary"]
