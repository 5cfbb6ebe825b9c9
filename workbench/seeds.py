"""Seed shapes as multi-disk clump templates (rigid unions of overlapping disks), and their mass properties.

A template stores pebble offsets relative to the clump centroid and the exact area and polar second
moment of the union of its pebbles (overlaps counted once). Those are computed by Green's theorem along
the uncovered boundary arcs of each pebble, so they are exact up to quadrature round-off — no rasterising.
Outlines (e.g. a seed photo traced in CAD) are turned into clumps by greedy largest inscribed circles.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely

from workbench.errors import UserError

SHAPES = ("disk", "soybean", "maize_flat", "wheat", "rice")
DEFAULT_PEBBLES = {"disk": 1, "soybean": 3, "maize_flat": 5, "wheat": 4, "rice": 5}
MASS_MODELS = ("sphere", "disk")
DISTRIBUTIONS = ("normal", "uniform")
SIZE_RANGE = (0.5, 1.5)  # sampled sizes are truncated to [0.5, 1.5] x the mean size

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(32)


@dataclass(frozen=True)
class ClumpTemplate:
    name: str
    offsets: np.ndarray  # (n,2) pebble centres relative to the clump centroid (area-weighted, overlaps once)
    radii: np.ndarray  # (n,)
    area: float  # area of the union of pebbles (m^2)
    second_moment: float  # polar second moment of area of the union about the centroid (m^4)

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest centroid-centred circle containing every pebble."""
        return float(np.max(np.hypot(self.offsets[:, 0], self.offsets[:, 1]) + self.radii))


# --------------------------------------------------------------------------- union of disks, exactly
def _uncovered_arcs(centers: np.ndarray, radii: np.ndarray, i: int) -> list[tuple[float, float]]:
    """Angular intervals of pebble i's circle that lie outside every other pebble (CCW, radians)."""
    ci, ri = centers[i], radii[i]
    covered: list[tuple[float, float]] = []
    for j in range(len(radii)):
        if j == i:
            continue
        d = float(np.hypot(*(centers[j] - ci)))
        rj = radii[j]
        if d < 1e-15 * ri and abs(rj - ri) < 1e-12 * ri:
            if j < i:  # identical pebbles: the lower index owns the boundary
                return []
            continue
        if d + ri <= rj:
            return []
        if d >= ri + rj or d + rj <= ri:
            continue
        phi = math.atan2(centers[j][1] - ci[1], centers[j][0] - ci[0])
        alpha = math.acos(max(-1.0, min(1.0, (d * d + ri * ri - rj * rj) / (2.0 * d * ri))))
        start = (phi - alpha) % (2 * math.pi)
        end = start + 2 * alpha
        if end > 2 * math.pi:
            covered += [(start, 2 * math.pi), (0.0, end - 2 * math.pi)]
        else:
            covered.append((start, end))
    covered.sort()
    free, cursor = [], 0.0
    for start, end in covered:
        if start > cursor:
            free.append((cursor, start))
        cursor = max(cursor, end)
    if cursor < 2 * math.pi:
        free.append((cursor, 2 * math.pi))
    return free


def _union_moments(centers: np.ndarray, radii: np.ndarray) -> tuple[float, float, float, float]:
    """Area, first moments (Sx, Sy) and polar second moment about the origin of the union of disks.

    Green's theorem on the union boundary (each uncovered arc traversed CCW about its own centre):
    A = 1/2 ∮ x dy - y dx, Sx = ∮ x²/2 dy, Sy = -∮ y²/2 dx, J = 1/3 ∮ x³ dy - y³ dx.
    """
    area = sx = sy = polar = 0.0
    for i in range(len(radii)):
        r = radii[i]
        for t0, t1 in _uncovered_arcs(centers, radii, i):
            theta = 0.5 * (t1 - t0) * _GAUSS_NODES + 0.5 * (t1 + t0)
            w = 0.5 * (t1 - t0) * _GAUSS_WEIGHTS
            x = centers[i][0] + r * np.cos(theta)
            y = centers[i][1] + r * np.sin(theta)
            dx, dy = -r * np.sin(theta), r * np.cos(theta)
            area += 0.5 * float(np.sum(w * (x * dy - y * dx)))
            sx += 0.5 * float(np.sum(w * x * x * dy))
            sy -= 0.5 * float(np.sum(w * y * y * dx))
            polar += float(np.sum(w * (x**3 * dy - y**3 * dx))) / 3.0
    return area, sx, sy, polar


def template_from_pebbles(name: str, centers: Sequence[Sequence[float]], radii: Sequence[float]) -> ClumpTemplate:
    """Clump template from pebble centres (any frame) and radii: re-centred on the union's centroid.

    Pebbles lying entirely inside another pebble add nothing to the shape and are dropped.
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) == 0 or len(radii) != len(centers):
        raise UserError(f"seed shape {name!r}: needs one radius per pebble centre and at least one pebble")
    if not np.all(radii > 0):
        raise UserError(f"seed shape {name!r}: pebble radii must be positive, got {radii.tolist()}")
    keep = [i for i in range(len(radii)) if _uncovered_arcs(centers, radii, i)]
    centers, radii = centers[keep], radii[keep]
    area, sx, sy, _ = _union_moments(centers, radii)
    offsets = centers - np.array([sx / area, sy / area])
    area, _, _, polar = _union_moments(offsets, radii)
    offsets.setflags(write=False)
    radii.setflags(write=False)
    return ClumpTemplate(name=name, offsets=offsets, radii=radii, area=area, second_moment=polar)


# --------------------------------------------------------------------------- polygons
def polygon_moments(outline: Sequence[Sequence[float]]) -> tuple[float, tuple[float, float], float]:
    """Area, centroid and polar second moment about the centroid of a simple polygon (either winding)."""
    p = np.asarray(outline, dtype=float)
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    cx = ((x + xn) * cross).sum() / (6.0 * area)
    cy = ((y + yn) * cross).sum() / (6.0 * area)
    polar = ((x * x + x * xn + xn * xn + y * y + y * yn + yn * yn) * cross).sum() / 12.0
    polar_c = polar - area * (cx * cx + cy * cy)
    return abs(area), (float(cx), float(cy)), abs(float(polar_c))


def _outline(name: str, length: float, width: float) -> shapely.Polygon:
    """Outline of a named seed shape, long axis along x, centred near the origin."""
    a, b = 0.5 * length, 0.5 * width
    if name == "maize_flat":
        # flat dent kernel: wide crown (+x), tapering to a narrower tip (-x), rounded corners
        corner = 0.25 * width
        body = shapely.Polygon([(-a, -0.3 * width), (a, -b), (a, b), (-a, 0.3 * width)])
        return body.buffer(-corner, quad_segs=32).buffer(corner, quad_segs=32)
    t = np.linspace(0.0, 2 * math.pi, 720, endpoint=False)
    return shapely.Polygon(np.column_stack([a * np.cos(t), b * np.sin(t)]))


def _axis_pebbles(outline: shapely.Polygon, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n pebbles centred on the x axis, each the largest circle inscribed at its centre; the two end
    pebbles are the largest that still reach the outline's tips."""
    xmin, _, xmax, _ = outline.bounds
    xs = np.linspace(xmin, xmax, 2001)[1:-1]
    inside = shapely.contains_xy(outline, xs, np.zeros_like(xs))
    xs = xs[inside]
    r = shapely.distance(shapely.points(np.column_stack([xs, np.zeros_like(xs)])), outline.exterior)
    tol = 1e-4 * (xmax - xmin)
    left_reach, right_reach = xs - r, xs + r
    left = np.flatnonzero(left_reach <= left_reach.min() + tol)
    right = np.flatnonzero(right_reach >= right_reach.max() - tol)
    x_left, x_right = xs[left[np.argmax(r[left])]], xs[right[np.argmax(r[right])]]
    centers_x = np.linspace(x_left, x_right, n) if n > 1 else np.array([xs[np.argmax(r)]])
    radii = shapely.distance(shapely.points(np.column_stack([centers_x, np.zeros(n)])), outline.exterior)
    return np.column_stack([centers_x, np.zeros(n)]), np.asarray(radii, dtype=float)


def make_template(name: str, length: float, width: float | None = None, pebbles: int | None = None) -> ClumpTemplate:
    """Clump template of a named seed shape with overall ``length`` (long axis, along x) and ``width`` (m).

    Shapes: "disk" (diameter = length; width omitted or equal), "soybean" (ellipse-like, 3 pebbles),
    "maize_flat" (flat tapered kernel, 5), "wheat" (elongated, 4), "rice" (slender, 5). ``pebbles``
    overrides the pebble count.
    """
    if name not in SHAPES:
        raise UserError(f"unknown seed shape {name!r}; choose one of {', '.join(SHAPES)} "
                        "or trace an outline and use clump_from_outline")
    if not (length > 0 and math.isfinite(length)):
        raise UserError(f"seed shape {name!r}: length must be a positive number of metres, got {length!r}")
    if name == "disk":
        if width is not None and not math.isclose(width, length, rel_tol=1e-9):
            raise UserError(f"seed shape 'disk' has one size: give width = length (got {width} and {length}) "
                            "or choose an elongated shape such as 'soybean'")
        return template_from_pebbles("disk", [(0.0, 0.0)], [0.5 * length])
    if width is None or not (0 < width <= length):
        raise UserError(f"seed shape {name!r}: width must be positive and at most the length "
                        f"(got width {width!r}, length {length!r}); swap them if they are reversed")
    n = DEFAULT_PEBBLES[name] if pebbles is None else int(pebbles)
    if n < 1:
        raise UserError(f"seed shape {name!r}: pebbles must be at least 1, got {pebbles}")
    centers, radii = _axis_pebbles(_outline(name, length, width), n)
    return template_from_pebbles(name, centers, radii)


def clump_from_outline(outline: Sequence[Sequence[float]], n: int, name: str = "outline") -> tuple[ClumpTemplate, dict]:
    """Fit ``n`` disks inside a polygon outline by greedy largest inscribed circles.

    Each step adds the inscribed circle (centred on a sample point, radius = its distance to the
    outline) that covers most of the still-uncovered area. The report holds the relative errors of the
    clump against the polygon: 'area_error' (A_poly - A_clump)/A_poly >= 0, 'inertia_error'
    |J_clump - J_poly|/J_poly (polar moments about the respective centroids), 'centroid_shift'
    (distance between centroids / sqrt(A_poly)), and 'centroid', the clump centroid in outline coordinates.
    """
    if n < 1:
        raise UserError(f"clump_from_outline: number of disks n must be at least 1, got {n}")
    polygon = shapely.Polygon(outline) if len(outline) >= 3 else None
    if polygon is None or not polygon.is_valid or polygon.area <= 0:
        raise UserError("seed outline must be a simple closed polygon with at least 3 corners and no "
                        "self-intersections; redraw it as one closed polyline")
    area_poly, centroid_poly, polar_poly = polygon_moments(np.asarray(polygon.exterior.coords)[:-1])
    xmin, ymin, xmax, ymax = polygon.bounds
    h = math.sqrt(area_poly / 2500.0)
    gx, gy = np.meshgrid(np.arange(xmin + h / 2, xmax, h), np.arange(ymin + h / 2, ymax, h))
    gx, gy = gx.ravel(), gy.ravel()
    inside = shapely.contains_xy(polygon, gx, gy)
    samples = np.column_stack([gx[inside], gy[inside]])
    reach = shapely.distance(shapely.points(samples), polygon.exterior)
    candidates = np.arange(0, len(samples), max(1, len(samples) // 1000))
    dist = np.hypot(samples[candidates, None, 0] - samples[None, :, 0],
                    samples[candidates, None, 1] - samples[None, :, 1])
    covers = (dist <= reach[candidates, None]).astype(np.float32)
    uncovered = np.ones(len(samples), dtype=np.float32)
    chosen: list[int] = []
    for _ in range(n):
        gain = covers @ uncovered
        gain[chosen] = -1.0
        best = int(np.argmax(gain))
        chosen.append(best)
        uncovered *= 1.0 - covers[best]
    centers = samples[candidates[chosen]]
    radii = reach[candidates[chosen]]
    template = template_from_pebbles(name, centers, radii)
    area, sx, sy, _ = _union_moments(centers, radii)
    centroid = (sx / area, sy / area)
    report = {
        "area_error": (area_poly - template.area) / area_poly,
        "inertia_error": abs(template.second_moment - polar_poly) / polar_poly,
        "centroid_shift": (math.hypot(centroid[0] - centroid_poly[0], centroid[1] - centroid_poly[1])
                           / math.sqrt(area_poly)),
        "centroid": centroid,
    }
    return template, report


# --------------------------------------------------------------------------- mass and sizes
def mass_properties(t: ClumpTemplate, density: float, mass_model: str = "sphere",
                    thickness: float | None = None) -> tuple[float, float]:
    """Mass (kg) and out-of-plane moment of inertia about the centroid (kg m^2) of one clump.

    "disk": the clump is a plate of ``thickness``: m = rho t A, I = rho t J (J = polar second moment).
    "sphere": the 2D clump stands for a 3D body of spheres on the pebbles. Its volume is the planar union
    area times the sphere-equivalent depth (4/3) r_eq, r_eq the area-weighted mean pebble radius, and
    I = m (J/A - <r^2>/10), <r^2> the area-weighted mean squared radius: J/A is the planar radius of
    gyration squared, and a sphere's own 2/5 r^2 is 1/10 r^2 less than a disk's 1/2 r^2. Both are exact
    for one pebble (4/3 pi r^3 rho, 2/5 m r^2) and for equal non-overlapping pebbles; for overlapping
    pebbles the overlap is counted once in the area (and so in m and I).
    """
    if not density > 0:
        raise UserError(f"seed density must be positive (kg/m^3), got {density!r}")
    if mass_model == "disk":
        if thickness is None or not thickness > 0:
            raise UserError("mass model 'disk' needs a positive thickness (m) of the 2D slice; "
                            "set it, or use mass model 'sphere'")
        return density * thickness * t.area, density * thickness * t.second_moment
    if mass_model != "sphere":
        raise UserError(f"unknown mass model {mass_model!r}; choose 'sphere' or 'disk'")
    pebble_areas = math.pi * t.radii**2
    r_eq = float(np.sum(pebble_areas * t.radii) / np.sum(pebble_areas))
    r2_eq = float(np.sum(pebble_areas * t.radii**2) / np.sum(pebble_areas))
    mass = density * t.area * (4.0 / 3.0) * r_eq
    return mass, mass * (t.second_moment / t.area - 0.1 * r2_eq)


def sample_sizes(rng: np.random.Generator, n: int, mean: float | Sequence[float], std: float | Sequence[float],
                 distribution: str = "normal") -> np.ndarray:
    """n seed sizes drawn per axis, truncated to SIZE_RANGE x mean ([0.5 mean, 1.5 mean]) by redrawing (no
    pile-up at the bounds).

    ``mean``/``std`` scalar -> shape (n,); pairs (length, width) -> shape (n, 2) with each width capped at its
    length. "uniform" spans mean ± sqrt(3) std so that std is the distribution's standard deviation.
    """
    if distribution not in DISTRIBUTIONS:
        raise UserError(f"unknown size distribution {distribution!r}; choose 'normal' or 'uniform'")
    means = np.atleast_1d(np.asarray(mean, dtype=float))
    stds = np.broadcast_to(np.atleast_1d(np.asarray(std, dtype=float)), means.shape)
    if not (np.all(means > 0) and np.all(stds >= 0)):
        raise UserError(f"seed size mean must be positive and std non-negative, got mean {mean!r}, std {std!r}")
    out = np.empty((int(n), len(means)))
    for axis, (m, s) in enumerate(zip(means, stds)):
        values = np.full(int(n), m)
        redraw = np.ones(int(n), dtype=bool) if s > 0 else np.zeros(int(n), dtype=bool)
        while redraw.any():
            k = int(redraw.sum())
            if distribution == "normal":
                values[redraw] = rng.normal(m, s, k)
            else:
                values[redraw] = rng.uniform(m - math.sqrt(3) * s, m + math.sqrt(3) * s, k)
            redraw = (values < SIZE_RANGE[0] * m) | (values > SIZE_RANGE[1] * m)
        out[:, axis] = values
    if np.ndim(mean) == 0:
        return out[:, 0]
    if out.shape[1] == 2:
        out[:, 1] = np.minimum(out[:, 1], out[:, 0])
    return out


__all__ = [
    "ClumpTemplate", "MASS_MODELS", "SHAPES", "SIZE_RANGE", "clump_from_outline", "make_template", "mass_properties",
    "polygon_moments", "sample_sizes", "template_from_pebbles",
]
