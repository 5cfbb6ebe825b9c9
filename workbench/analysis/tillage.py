"""Tillage indices of a soil-engaging tool (numpy only): draft and vertical force, specific draft and draft
power; the soil surface and the furrow it leaves; soil disturbance and the velocity field; bond breakage.

Every function returns a plain dict of SI values (``UNITS`` names each key's unit; ``TILLAGE_TABLE`` gives
the end-of-run table's rows, as `workbench.analysis.dosing.DOSING_TABLE` does for the fertiliser meter).

How a run feeds them. The engine accumulates, per body, the impulse the particles exert on it
(``engine.loads()["impulse"][b]``, N s, cumulative since the start). The run samples the tool body's impulse
at its output times; `draft_indices` differentiates it (force = d impulse / dt over each interval) and
averages over a steady window that skips the tool's entry into the bin and stops before the end wall. The
section is plane strain and ``slice_thickness`` deep (``run.thickness`` with ``mass_model: disk``; with
spheres the mean volume-equivalent diameter, `workbench.analysis.dosing.slice_depth`), so the section's force
over ``slice_thickness`` is the force per metre of tool width, and times ``working_width`` the tool's.
`surface_profile` takes the live particles' centres and radii at the start of the tool's motion (the settled
bed) and at the end; `furrow_indices` compares the two. `disturbance` takes the same two snapshots,
`velocity_field` one snapshot in a box around the tool's position (its `Motion.transform` at that time), and
`bond_breakage` the bond counts the kernels report.

Sign conventions: ``draft`` is the soil's resistance along the travel direction (positive when it opposes
the motion); ``vertical_force`` is positive upward (the soil lifts the tool) and negative when the soil pulls
the tool in (suction of a low-rake tine).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from workbench.errors import UserError

UNITS = {
    "draft_per_m": "N/m", "draft_per_m_sd": "N/m", "vertical_per_m": "N/m", "vertical_per_m_sd": "N/m",
    "draft": "N", "draft_sd": "N", "vertical_force": "N", "vertical_force_sd": "N", "specific_draft": "Pa",
    "draft_power": "W", "draft_power_per_m": "W/m", "window_start": "s", "window_end": "s", "force_samples": "",
    "surface_level": "m", "furrow_depth": "m", "furrow_left": "m", "furrow_right": "m", "furrow_centre": "m",
    "top_width": "m", "furrow_area": "m^2", "ridge_height": "m", "ridge_crest": "m", "throw_distance": "m",
    "particle_throw": "m", "disturbed_particles": "", "disturbed_fraction": "", "disturbed_solid_area": "m^2",
    "disturbed_area": "m^2", "max_displacement": "m", "threshold": "m", "bonds_made": "", "bonds_broken": "",
    "broken_bond_fraction": "", "bond_breaks_kept": "", "bond_events_lost": "", "bond_break_first": "s",
    "bond_break_x_mean": "m", "bond_break_depth_mean": "m", "bonds_broken_tension": "", "bonds_broken_shear": "",
    "bonds_broken_separation": "",
}


def force_series(times: np.ndarray, impulse: np.ndarray,
                 travel: Sequence[float] = (1.0, 0.0)) -> dict[str, np.ndarray]:
    """Draft and vertical force of the section (N) over each interval between samples of the cumulative
    impulse the soil exerts on the tool (``impulse``, (n, 2) N s, at ``times``, s): ``start``, ``end`` and
    ``time`` (mid-interval) of each interval, ``draft`` = -F . travel (travel a unit vector, the tool's
    direction of motion) and ``vertical`` = F_y, with F = (I_{k+1} - I_k) / (t_{k+1} - t_k)."""
    t = np.asarray(times, dtype=float).reshape(-1)
    imp = np.asarray(impulse, dtype=float).reshape(-1, 2)
    if len(imp) != len(t):
        raise ValueError(f"impulse has {len(imp)} samples but times has {len(t)}")
    if len(t) < 2:
        raise UserError("the draft needs at least two samples of the tool's impulse; record more output times")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise ValueError("times must increase strictly")
    d = np.asarray(travel, dtype=float)
    norm = float(np.hypot(*d))
    if not norm > 0:
        raise ValueError("travel must be a non-zero direction")
    force = np.diff(imp, axis=0) / dt[:, None]
    return {"start": t[:-1], "end": t[1:], "time": 0.5 * (t[:-1] + t[1:]),
            "draft": -(force @ (d / norm)), "vertical": force[:, 1]}


def _weighted(values: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """Weighted mean and (population) standard deviation."""
    mean = float(np.sum(values * weights) / np.sum(weights))
    return mean, float(math.sqrt(max(np.sum(weights * (values - mean) ** 2) / np.sum(weights), 0.0)))


def draft_indices(times: np.ndarray, impulse: np.ndarray, *, speed: float, depth: float, slice_thickness: float,
                  working_width: float, start: float | None = None, stop: float | None = None,
                  travel: Sequence[float] = (1.0, 0.0)) -> dict[str, float | int]:
    """Draft and vertical force statistics over the steady window [``start``, ``stop``] (s; default the whole
    record): the intervals lying wholly inside it, weighted by their length (so the mean is the impulse
    change over the window divided by its length, the sd the time-weighted spread of the interval forces).

    Per metre of tool width: the section's force / ``slice_thickness`` (N/m); the tool's: that times
    ``working_width`` (N). ``specific_draft`` = draft / (working_width depth) (Pa); ``draft_power`` = draft
    speed (W), ``draft_power_per_m`` per metre of width (W/m).
    """
    for name, value in (("speed", speed), ("depth", depth), ("slice_thickness", slice_thickness),
                        ("working_width", working_width)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    series = force_series(times, impulse, travel)
    lo = series["start"][0] if start is None else start
    hi = series["end"][-1] if stop is None else stop
    keep = (series["start"] >= lo - 1e-12) & (series["end"] <= hi + 1e-12)
    if not keep.any():
        raise UserError(f"no whole output interval lies in the steady window {lo:g} s to {hi:g} s; widen the "
                        "window (analysis.transient) or record output more often")
    weights = (series["end"] - series["start"])[keep]
    draft, draft_sd = _weighted(series["draft"][keep], weights)
    vertical, vertical_sd = _weighted(series["vertical"][keep], weights)
    per_m = 1.0 / slice_thickness
    tool = per_m * working_width
    return {
        "draft_per_m": draft * per_m, "draft_per_m_sd": draft_sd * per_m,
        "vertical_per_m": vertical * per_m, "vertical_per_m_sd": vertical_sd * per_m,
        "draft": draft * tool, "draft_sd": draft_sd * tool,
        "vertical_force": vertical * tool, "vertical_force_sd": vertical_sd * tool,
        "specific_draft": draft * per_m / depth,
        "draft_power": draft * tool * speed, "draft_power_per_m": draft * per_m * speed,
        "window_start": float(series["start"][keep][0]), "window_end": float(series["end"][keep][-1]),
        "force_samples": int(np.count_nonzero(keep)),
    }


def surface_profile(position: np.ndarray, radius: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The soil surface height over x: in each bin [edges[k], edges[k+1]] the highest point of any disk over
    that interval (the binned upper envelope of the disks). Returns the bin centres and heights (m); NaN in
    a bin no disk reaches."""
    p = np.asarray(position, dtype=float).reshape(-1, 2)
    r = np.asarray(radius, dtype=float).reshape(-1)
    e = np.asarray(edges, dtype=float).reshape(-1)
    if len(r) != len(p):
        raise ValueError(f"radius has {len(r)} values but position has {len(p)}")
    if len(e) < 2 or np.any(np.diff(e) <= 0):
        raise ValueError("edges must be at least two increasing x values")
    height = np.full(len(e) - 1, -np.inf)
    first = np.clip(np.searchsorted(e, p[:, 0] - r, side="right") - 1, 0, len(e) - 2)
    last = np.clip(np.searchsorted(e, p[:, 0] + r, side="left") - 1, 0, len(e) - 2)
    inside = (p[:, 0] + r > e[0]) & (p[:, 0] - r < e[-1])
    span = int(np.max(last - first)) + 1 if inside.any() else 0
    for k in range(span):
        b = first + k
        use = inside & (b <= last)
        bins = b[use]
        # the nearest x of the bin to the disk's centre, and the disk's top there
        near = np.clip(p[use, 0], e[bins], e[bins + 1])
        dx = near - p[use, 0]
        top = p[use, 1] + np.sqrt(np.maximum(r[use] ** 2 - dx ** 2, 0.0))
        np.maximum.at(height, bins, top)
    height[np.isinf(height)] = np.nan
    return 0.5 * (e[:-1] + e[1:]), height


def _crossing(x0: float, d0: float, x1: float, d1: float) -> float:
    """Where the drop, linear between (x0, d0 > 0) and (x1, d1 <= 0), reaches zero."""
    return x0 + (x1 - x0) * d0 / (d0 - d1)


def furrow_indices(x: np.ndarray, before: np.ndarray, after: np.ndarray,
                   level: float | None = None) -> dict[str, float]:
    """The furrow in the final surface ``after`` (heights at ``x``, from `surface_profile`) against the
    original level (``level``, m; default the mean of ``before``). The drop is level - after.

    ``furrow_depth``: the deepest drop; ``furrow_left``/``furrow_right``: where the surface, walking out from
    the deepest point, comes back up to the level (linear between points; the profile's end if it never
    does); ``top_width`` their distance and ``furrow_centre`` their middle; ``furrow_area``: the integral of
    the drop between them (the surface linear between points); ``ridge_height``: the highest rise above the
    level anywhere (0 for none), ``ridge_crest`` its x and ``throw_distance`` its distance from the centre.
    With no drop at all the furrow keys are 0 and NaN (its position).
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    before = np.asarray(before, dtype=float).reshape(-1)
    after = np.asarray(after, dtype=float).reshape(-1)
    if not len(x) == len(before) == len(after) or len(x) < 2:
        raise ValueError("x, before and after must be profiles of the same length (at least 2 points)")
    if np.any(np.diff(x) <= 0):
        raise ValueError("x must increase strictly")
    ref = float(np.nanmean(before)) if level is None else float(level)
    known = ~np.isnan(after)
    if not known.any() or not math.isfinite(ref):
        raise UserError("the soil surface has no points (no particles under the profile); check the bin and "
                        "the profile's x range")
    x, drop = x[known], ref - after[known]
    rise = -drop
    crest = int(np.argmax(rise))
    out = {"surface_level": ref, "ridge_height": max(float(rise[crest]), 0.0),
           "ridge_crest": float(x[crest]) if rise[crest] > 0 else float("nan")}
    deepest = int(np.argmax(drop))
    if drop[deepest] <= 0:
        out.update(furrow_depth=0.0, top_width=0.0, furrow_area=0.0, furrow_left=float("nan"),
                   furrow_right=float("nan"), furrow_centre=float("nan"), throw_distance=float("nan"))
        return out
    i = deepest
    while i > 0 and drop[i - 1] > 0:
        i -= 1
    j = deepest
    while j < len(x) - 1 and drop[j + 1] > 0:
        j += 1
    left = _crossing(x[i], drop[i], x[i - 1], drop[i - 1]) if i > 0 else float(x[0])
    right = _crossing(x[j], drop[j], x[j + 1], drop[j + 1]) if j < len(x) - 1 else float(x[-1])
    xs = np.concatenate([[left], x[i:j + 1], [right]])
    ds = np.concatenate([[0.0 if i > 0 else drop[0]], drop[i:j + 1], [0.0 if j < len(x) - 1 else drop[-1]]])
    area = float(np.sum(0.5 * (ds[1:] + ds[:-1]) * np.diff(xs)))
    centre = float(0.5 * (left + right))
    out.update(furrow_depth=float(drop[deepest]), furrow_left=float(left), furrow_right=float(right),
               top_width=float(right - left), furrow_centre=centre, furrow_area=area,
               throw_distance=float(abs(out["ridge_crest"] - centre)) if rise[crest] > 0 else float("nan"))
    return out


def _displacements(before: np.ndarray, after: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p0 = np.asarray(before, dtype=float).reshape(-1, 2)
    p1 = np.asarray(after, dtype=float).reshape(-1, 2)
    if p0.shape != p1.shape:
        raise ValueError(f"before has {len(p0)} particles but after has {len(p1)}; give the same particles")
    return p0, p1, np.hypot(*(p1 - p0).T)


def particle_throw(before: np.ndarray, after: np.ndarray, centre: float, threshold: float) -> float:
    """The farthest |x - centre| (m) reached by a particle that moved more than ``threshold`` (m) between
    the two snapshots (the same particles, in the same order); NaN when none did."""
    _, p1, moved = _displacements(before, after)
    far = moved > threshold
    return float(np.max(np.abs(p1[far, 0] - centre))) if far.any() else float("nan")


def disturbance(before: np.ndarray, after: np.ndarray, radius: np.ndarray, threshold: float | None = None,
                solid_fraction: float | None = None) -> dict[str, float | int]:
    """Soil disturbed between two snapshots of the same particles: those displaced more than ``threshold``
    (m; default half the mean diameter). ``disturbed_solid_area``: their disks' area (m^2);
    ``disturbed_area``: the bulk area they occupied, solid area / ``solid_fraction`` (the bed's area
    fraction; NaN when not given); ``disturbed_fraction``: their share of the particles."""
    _, _, moved = _displacements(before, after)
    r = np.asarray(radius, dtype=float).reshape(-1)
    if len(r) != len(moved):
        raise ValueError(f"radius has {len(r)} values but the snapshots have {len(moved)} particles")
    if len(r) == 0:
        raise UserError("no particles to measure the disturbance on")
    limit = float(np.mean(r)) if threshold is None else float(threshold)  # 0.5 d = the mean radius
    if solid_fraction is not None and not 0 < solid_fraction <= 1:
        raise ValueError(f"solid_fraction must lie in (0, 1], got {solid_fraction!r}")
    far = moved > limit
    solid = float(np.sum(math.pi * r[far] ** 2))
    return {"disturbed_particles": int(np.count_nonzero(far)), "disturbed_fraction": float(np.mean(far)),
            "disturbed_solid_area": solid,
            "disturbed_area": solid / solid_fraction if solid_fraction else float("nan"),
            "max_displacement": float(np.max(moved)), "threshold": limit}


def velocity_field(position: np.ndarray, velocity: np.ndarray, box: Sequence[float],
                   cells: tuple[int, int]) -> dict[str, np.ndarray]:
    """Mean particle velocity on a grid of ``cells`` = (nx, ny) over ``box`` = [xmin, ymin, xmax, ymax] (m):
    ``x_edges``, ``y_edges``, ``count`` (ny, nx) and the mean ``vx``, ``vy`` (m/s, NaN in empty cells) of
    the particles whose centre lies in each cell (edges: a cell holds its lower edges, the last its upper)."""
    p = np.asarray(position, dtype=float).reshape(-1, 2)
    v = np.asarray(velocity, dtype=float).reshape(-1, 2)
    if len(v) != len(p):
        raise ValueError(f"velocity has {len(v)} rows but position has {len(p)}")
    xmin, ymin, xmax, ymax = (float(b) for b in box)
    nx, ny = int(cells[0]), int(cells[1])
    if not (xmax > xmin and ymax > ymin and nx > 0 and ny > 0):
        raise ValueError("box must have xmax > xmin, ymax > ymin and cells two positive counts")
    xe, ye = np.linspace(xmin, xmax, nx + 1), np.linspace(ymin, ymax, ny + 1)
    count, _, _ = np.histogram2d(p[:, 1], p[:, 0], bins=(ye, xe))
    sx, _, _ = np.histogram2d(p[:, 1], p[:, 0], bins=(ye, xe), weights=v[:, 0])
    sy, _, _ = np.histogram2d(p[:, 1], p[:, 0], bins=(ye, xe), weights=v[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        vx, vy = np.where(count > 0, sx / count, np.nan), np.where(count > 0, sy / count, np.nan)
    return {"x_edges": xe, "y_edges": ye, "count": count.astype(int), "vx": vx, "vy": vy}


def bond_breakage(made: int, broken: int | np.ndarray) -> dict[str, float | int | np.ndarray]:
    """The broken-bond fraction: ``broken`` / ``made`` bonds (a count, or counts over time for a series)."""
    if isinstance(made, bool) or not isinstance(made, (int, np.integer)) or made < 0:
        raise ValueError(f"made must be a whole number of bonds, got {made!r}")
    counts = np.asarray(broken)
    if counts.size and (np.any(counts < 0) or np.any(counts > made) or np.any(counts != np.round(counts))):
        raise ValueError(f"broken bonds must be whole numbers between 0 and the {made} made")
    fraction = counts / made if made else np.zeros_like(counts, dtype=float)
    scalar = counts.ndim == 0
    return {"bonds_made": int(made), "bonds_broken": int(counts) if scalar else counts.astype(int),
            "broken_bond_fraction": float(fraction) if scalar else fraction}


# rows for the end-of-run table (key, label, unit, format), shown when present (values SI; "mm" is scaled)
TILLAGE_TABLE = (
    ("draft", "draft (tool)", "N", "{:.4g}"),
    ("draft_sd", "  sd", "N", "{:.3g}"),
    ("draft_per_m", "draft per metre of width", "N/m", "{:.4g}"),
    ("vertical_force", "vertical force (up +)", "N", "{:.4g}"),
    ("specific_draft", "specific draft", "Pa", "{:.4g}"),
    ("draft_power", "draft power", "W", "{:.4g}"),
    ("furrow_depth", "furrow depth", "mm", "{:.1f}"),
    ("top_width", "furrow top width", "mm", "{:.1f}"),
    ("furrow_area", "furrow cross-section area", "m^2", "{:.3g}"),
    ("ridge_height", "ridge height", "mm", "{:.1f}"),
    ("throw_distance", "throw distance (centre to crest)", "mm", "{:.1f}"),
    ("disturbed_area", "disturbed soil area", "m^2", "{:.3g}"),
    ("bonds_broken", "bonds broken", "", "{:.0f}"),
    ("broken_bond_fraction", "broken bond fraction", "", "{:.3f}"),
    ("bond_break_depth_mean", "mean depth of the breaks", "mm", "{:.1f}"),
    ("bond_events_lost", "break positions not kept (buffer full)", "", "{:.0f}"),
)

__all__ = ["TILLAGE_TABLE", "UNITS", "bond_breakage", "disturbance", "draft_indices", "force_series",
           "furrow_indices", "particle_throw", "surface_profile", "velocity_field"]
