"""Clump templates: exact union area/moment, centroid, named shapes, outline fitting, mass, sizes."""
import math

import numpy as np
import pytest
import shapely

from workbench.errors import UserError
from workbench.seeds import (
    DEFAULT_PEBBLES, SHAPES, clump_from_outline, make_template, mass_properties, polygon_moments,
    sample_sizes, template_from_pebbles,
)


def grid_moments(offsets, radii, cells=1500):
    """Area, centroid and polar moment about the centroid of the union of disks, by midpoint rasterising."""
    extent = float(np.max(np.abs(offsets)) + radii.max())
    h = 2 * extent / cells
    axis = -extent + h * (np.arange(cells) + 0.5)
    x, y = np.meshgrid(axis, axis)
    inside = np.zeros_like(x, dtype=bool)
    for (cx, cy), r in zip(offsets, radii):
        inside |= (x - cx) ** 2 + (y - cy) ** 2 <= r * r
    area = inside.sum() * h * h
    cx, cy = x[inside].mean(), y[inside].mean()
    polar = (((x - cx) ** 2 + (y - cy) ** 2)[inside]).sum() * h * h
    return area, (cx, cy), polar, h


ASYMMETRIC = ([(0.0, 0.0), (0.003, 0.001), (0.0005, 0.0035), (0.005, 0.0035)], [0.003, 0.002, 0.0025, 0.0015])


def test_single_disk_is_exact_for_both_mass_models():
    r, rho, t = 0.004, 1200.0, 0.006
    disk = make_template("disk", 2 * r)
    assert disk.area == pytest.approx(math.pi * r * r, rel=1e-13)
    assert disk.second_moment == pytest.approx(math.pi * r**4 / 2, rel=1e-13)
    m, inertia = mass_properties(disk, rho, "disk", t)
    assert m == pytest.approx(rho * t * math.pi * r * r, rel=1e-13)
    assert inertia == pytest.approx(m * r * r / 2, rel=1e-13)
    m, inertia = mass_properties(disk, rho, "sphere")
    assert m == pytest.approx(rho * 4 / 3 * math.pi * r**3, rel=1e-13)
    assert inertia == pytest.approx(0.4 * m * r * r, rel=1e-13)


def test_sphere_model_is_exact_for_equal_separate_pebbles():
    r, d, rho = 0.002, 0.003, 1000.0  # pebbles at +-d, not touching
    clump = template_from_pebbles("pair", [(-d, 0.0), (d, 0.0)], [r, r])
    m, inertia = mass_properties(clump, rho, "sphere")
    m_one = rho * 4 / 3 * math.pi * r**3
    assert m == pytest.approx(2 * m_one, rel=1e-12)
    assert inertia == pytest.approx(2 * (0.4 * m_one * r * r + m_one * d * d), rel=1e-12)


def test_asymmetric_clump_is_centred_on_its_union_centroid():
    clump = template_from_pebbles("lump", *ASYMMETRIC)
    area, centroid, _, h = grid_moments(clump.offsets, clump.radii)
    assert abs(centroid[0]) < h and abs(centroid[1]) < h
    # the raw pebble centres' plain mean is far from the union centroid: the re-centring is not trivial
    outline = np.asarray(ASYMMETRIC[0])
    assert np.linalg.norm(np.mean(outline, axis=0) - (outline - clump.offsets)[0]) > 1e-4


def test_overlapping_pebbles_count_overlap_once():
    clump = template_from_pebbles("lump", *ASYMMETRIC)
    area, _, polar, _ = grid_moments(clump.offsets, clump.radii)
    assert clump.area == pytest.approx(area, rel=2e-3)
    assert clump.second_moment == pytest.approx(polar, rel=3e-3)
    naive = float(np.sum(math.pi * clump.radii**2))
    assert clump.area < 0.95 * naive
    union = shapely.unary_union([shapely.Point(c).buffer(r, quad_segs=256) for c, r in zip(*ASYMMETRIC)])
    assert clump.area == pytest.approx(union.area, rel=1e-4)


def test_hidden_and_duplicate_pebbles_add_nothing():
    single = template_from_pebbles("one", [(0, 0)], [0.003])
    padded = template_from_pebbles("padded", [(0, 0), (0.001, 0), (0, 0)], [0.003, 0.001, 0.003])
    assert len(padded.radii) == 1
    assert padded.area == pytest.approx(single.area, rel=1e-13)
    assert padded.second_moment == pytest.approx(single.second_moment, rel=1e-13)


def test_ring_of_pebbles_with_a_hole():
    # 12 pebbles on a ring that overlap their neighbours only: the union has a hole in the middle
    angles = 2 * math.pi * np.arange(12) / 12
    centres = 0.01 * np.column_stack([np.cos(angles), np.sin(angles)])
    clump = template_from_pebbles("ring", centres, np.full(12, 0.003))
    area, _, polar, _ = grid_moments(clump.offsets, clump.radii, cells=2000)
    assert clump.area == pytest.approx(area, rel=2e-3)
    assert clump.second_moment == pytest.approx(polar, rel=2e-3)


@pytest.mark.parametrize("name", [s for s in SHAPES if s != "disk"])
def test_named_shapes_have_the_requested_size(name):
    length, width = 0.012, 0.006 if name in ("wheat", "rice") else 0.008
    clump = make_template(name, length, width)
    assert len(clump.radii) == DEFAULT_PEBBLES[name]
    x_extent = np.max(clump.offsets[:, 0] + clump.radii) - np.min(clump.offsets[:, 0] - clump.radii)
    y_extent = np.max(clump.offsets[:, 1] + clump.radii) - np.min(clump.offsets[:, 1] - clump.radii)
    assert x_extent == pytest.approx(length, rel=0.01)
    assert 0.8 * width <= y_extent <= width * 1.001
    area, centroid, _, h = grid_moments(clump.offsets, clump.radii, cells=800)
    assert abs(centroid[0]) < h and abs(centroid[1]) < h
    assert clump.bounding_radius <= 0.5 * length * 1.1


def test_maize_flat_tapers_from_crown_to_tip():
    clump = make_template("maize_flat", 0.012, 0.008)
    order = np.argsort(clump.offsets[:, 0])
    assert np.all(np.diff(clump.radii[order]) > 0)


def test_pebble_count_override():
    assert len(make_template("rice", 0.007, 0.002, pebbles=7).radii) == 7


@pytest.mark.parametrize("args, fragment", [(("pebble", 0.01, 0.005), "unknown seed shape"),
                                            (("wheat", 0.004, 0.006), "at most the length"),
                                            (("disk", 0.008, 0.006), "one size"),
                                            (("soybean", -0.01, 0.005), "positive")])
def test_make_template_rejects_bad_input(args, fragment):
    with pytest.raises(UserError, match=fragment):
        make_template(*args)


KERNEL = [(0.0, 0.0), (0.010, 0.0), (0.012, 0.004), (0.006, 0.007), (0.0, 0.004)]


def test_outline_fit_errors_shrink_with_more_disks():
    reports = [clump_from_outline(KERNEL, n)[1] for n in (1, 2, 4, 8)]
    area_errors = [r["area_error"] for r in reports]
    assert all(e >= 0 for e in area_errors)
    assert area_errors == sorted(area_errors, reverse=True) and area_errors[-1] < 0.5 * area_errors[1]
    assert reports[-1]["inertia_error"] < 0.15 < reports[0]["inertia_error"]
    assert reports[-1]["centroid_shift"] < 0.02


def test_outline_fit_report_matches_an_independent_check():
    clump, report = clump_from_outline(KERNEL, 5)
    polygon = shapely.Polygon(KERNEL)
    assert report["area_error"] == pytest.approx(1 - clump.area / polygon.area, rel=1e-9)
    for offset, r in zip(clump.offsets, clump.radii):  # every disk lies inside the outline
        centre = np.asarray(report["centroid"]) + offset
        assert polygon.buffer(1e-9).contains(shapely.Point(centre).buffer(r * (1 - 1e-6)))


def test_polygon_moments_of_a_rectangle():
    a, b = 0.004, 0.002
    area, centroid, polar = polygon_moments([(1, 1), (1 + a, 1), (1 + a, 1 + b), (1, 1 + b)][::-1])
    assert area == pytest.approx(a * b) and centroid == pytest.approx((1 + a / 2, 1 + b / 2))
    assert polar == pytest.approx(a * b * (a * a + b * b) / 12)


def test_outline_must_be_a_simple_polygon():
    with pytest.raises(UserError, match="self-intersections"):
        clump_from_outline([(0, 0), (1, 1), (1, 0), (0, 1)], 3)
    with pytest.raises(UserError, match="at least 1"):
        clump_from_outline(KERNEL, 0)


def test_mass_model_errors():
    clump = make_template("disk", 0.008)
    with pytest.raises(UserError, match="thickness"):
        mass_properties(clump, 1200, "disk", None)
    with pytest.raises(UserError, match="unknown mass model"):
        mass_properties(clump, 1200, "cube")
    with pytest.raises(UserError, match="density"):
        mass_properties(clump, 0.0, "sphere")


@pytest.mark.parametrize("distribution", ["normal", "uniform"])
def test_sample_sizes_are_truncated_and_have_the_requested_spread(distribution):
    rng = np.random.default_rng(3)
    sizes = sample_sizes(rng, 20000, 0.008, 0.001, distribution)
    assert sizes.shape == (20000,)
    assert sizes.min() >= 0.004 and sizes.max() <= 0.012
    assert sizes.mean() == pytest.approx(0.008, rel=0.01)
    assert sizes.std() == pytest.approx(0.001, rel=0.05)
    wide = sample_sizes(rng, 5000, 0.008, 0.004, distribution)
    assert wide.min() >= 0.004 and wide.max() <= 0.012 and wide.std() < 0.004


def test_sample_sizes_per_axis_and_reproducible():
    a = sample_sizes(np.random.default_rng(7), 1000, (0.010, 0.009), (0.001, 0.001), "normal")
    b = sample_sizes(np.random.default_rng(7), 1000, (0.010, 0.009), (0.001, 0.001), "normal")
    assert a.shape == (1000, 2) and np.array_equal(a, b)
    assert np.all(a[:, 1] <= a[:, 0])
    assert np.all(sample_sizes(np.random.default_rng(0), 5, 0.008, 0.0) == 0.008)
    with pytest.raises(UserError, match="distribution"):
        sample_sizes(np.random.default_rng(0), 5, 0.008, 0.001, "lognormal")
