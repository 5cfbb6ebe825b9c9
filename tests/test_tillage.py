"""Tillage indices on synthetic inputs with answers known in closed form: draft from a cumulative impulse,
the surface envelope of disks, furrow geometry, disturbance, the velocity field and bond breakage."""
from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.analysis.tillage import (
    TILLAGE_TABLE, UNITS, bond_breakage, disturbance, draft_indices, force_series, furrow_indices,
    particle_throw, surface_profile, velocity_field,
)
from workbench.errors import UserError


def sinusoidal_impulse(times, mean_draft, amplitude, frequency, vertical):
    """The impulse of F_x = -(D + a sin 2 pi f t), F_y = V (integrated exactly), with a start-up transient
    of ten times the draft before t = 0.5 s."""
    w = 2 * math.pi * frequency
    ix = -(mean_draft * times + amplitude * (1 - np.cos(w * times)) / w)
    ix -= 9 * mean_draft * np.minimum(times, 0.5)
    return np.column_stack([ix, vertical * times])


def test_draft_statistics_of_a_pulsing_force_after_the_transient():
    dt, f, a = 0.01, 5.0, 4.0  # 20 samples per period
    times = np.arange(0.0, 2.5 + dt / 2, dt)
    impulse = sinusoidal_impulse(times, 30.0, a, f, -6.0)
    m = draft_indices(times, impulse, speed=2.0, depth=0.1, slice_thickness=0.01, working_width=0.3,
                      start=0.5, stop=2.5)
    assert m["force_samples"] == 200 and m["window_start"] == pytest.approx(0.5) and m["window_end"] == 2.5
    assert m["draft_per_m"] == pytest.approx(3000.0, rel=1e-9)  # 30 N on a 10 mm slice
    assert m["draft"] == pytest.approx(900.0, rel=1e-9)  # over 0.3 m of width
    # interval means of a sine are the sine at mid-interval times sinc(pi f dt); over whole periods their
    # population sd is amplitude / sqrt(2)
    sinc = math.sin(math.pi * f * dt) / (math.pi * f * dt)
    assert m["draft_sd"] == pytest.approx(a * sinc / math.sqrt(2) * 30.0, rel=1e-9)
    assert m["vertical_per_m"] == pytest.approx(-600.0) and m["vertical_force_sd"] == pytest.approx(0.0, abs=1e-6)
    assert m["vertical_force"] == pytest.approx(-180.0)
    assert m["specific_draft"] == pytest.approx(900.0 / (0.3 * 0.1))  # Pa
    assert m["draft_power"] == pytest.approx(1800.0) and m["draft_power_per_m"] == pytest.approx(6000.0)
    # the transient counted in: a window from 0 takes in ten times the draft for its first 0.5 s
    whole = draft_indices(times, impulse, speed=2.0, depth=0.1, slice_thickness=0.01, working_width=0.3, stop=2.0)
    assert whole["draft_per_m"] == pytest.approx(3000.0 * (0.5 * 10 + 1.5) / 2.0, rel=1e-9)
    assert set(m) <= set(UNITS)


def test_force_series_follows_the_travel_direction_and_uneven_sampling():
    times = np.array([0.0, 0.1, 0.3, 0.35])
    impulse = np.column_stack([5.0 * times, 2.0 * times ** 2])  # F_x = 5, F_y = 4 t
    s = force_series(times, impulse, travel=(-1.0, 0.0))  # the tool moves toward -x: +x force resists it
    assert s["draft"] == pytest.approx([5.0, 5.0, 5.0])
    assert s["vertical"] == pytest.approx(4.0 * s["time"])  # exact for a linear force at mid-interval
    assert s["time"] == pytest.approx([0.05, 0.2, 0.325])
    with pytest.raises(UserError, match="steady window"):
        draft_indices(times, impulse, speed=1, depth=0.1, slice_thickness=0.01, working_width=1, start=0.31,
                      stop=0.34)
    with pytest.raises(ValueError, match="depth"):
        draft_indices(times, impulse, speed=1, depth=0.0, slice_thickness=0.01, working_width=1)
    with pytest.raises(UserError, match="two samples"):
        force_series(times[:1], impulse[:1])


def brute_envelope(position, radius, edges, per_bin=2001):
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        xs = np.linspace(lo, hi, per_bin)
        dx = xs[None, :] - position[:, :1]
        tops = np.where(np.abs(dx) <= radius[:, None],
                        position[:, 1:2] + np.sqrt(np.maximum(radius[:, None] ** 2 - dx ** 2, 0)), -np.inf)
        best = tops.max()
        out.append(best if np.isfinite(best) else np.nan)
    return np.array(out)


def test_surface_profile_is_the_upper_envelope_of_the_disks():
    x, h = surface_profile(np.array([[0.0, 0.0]]), np.array([1.0]), np.array([-2.0, -0.5, 0.5, 0.6, 2.0, 3.0]))
    assert x == pytest.approx([-1.25, 0.0, 0.55, 1.3, 2.5])
    assert h[:4] == pytest.approx([math.sqrt(0.75), 1.0, math.sqrt(0.75), math.sqrt(1 - 0.36)])
    assert math.isnan(h[4]), "no disk reaches the last bin"
    rng = np.random.default_rng(3)
    position = np.column_stack([rng.uniform(-0.1, 0.1, 300), rng.uniform(-0.05, 0.0, 300)])
    radius = rng.uniform(0.002, 0.006, 300)
    edges = np.linspace(-0.1, 0.1, 41)
    _, h = surface_profile(position, radius, edges)
    assert h == pytest.approx(brute_envelope(position, radius, edges), abs=1e-8)


def furrow_profile(x, depth, half_width, ridge, ridge_half_base):
    """A V furrow of ``depth`` and top width 2 half_width with a triangular ridge each side, its crest at
    half_width + ridge_half_base from the centre."""
    s = np.abs(x)
    v = np.where(s < half_width, -depth * (1 - s / half_width), 0.0)
    crest = half_width + ridge_half_base
    v += np.where((s > half_width) & (s < crest + ridge_half_base),
                  ridge * (1 - np.abs(s - crest) / ridge_half_base), 0.0)
    return v


def test_furrow_depth_width_area_ridge_and_throw_of_a_v_furrow():
    x = np.linspace(-0.2, 0.2, 401)  # 1 mm steps: the furrow's corners lie on points
    before = 0.003 * np.where(np.arange(401) % 2, 1.0, -1.0)
    before[-1] = 0.0  # an odd count: the mean is 0 exactly
    after = furrow_profile(x, 0.05, 0.04, 0.02, 0.03)
    m = furrow_indices(x, before, after)
    assert m["surface_level"] == pytest.approx(0.0, abs=1e-15)
    assert m["furrow_depth"] == pytest.approx(0.05)
    assert m["furrow_left"] == pytest.approx(-0.04) and m["furrow_right"] == pytest.approx(0.04)
    assert m["top_width"] == pytest.approx(0.08) and m["furrow_centre"] == pytest.approx(0.0, abs=1e-12)
    assert m["furrow_area"] == pytest.approx(0.5 * 0.08 * 0.05, rel=1e-9)
    assert m["ridge_height"] == pytest.approx(0.02) and m["throw_distance"] == pytest.approx(0.07)
    assert all(type(value) is float for value in m.values()), "plain floats for metrics.json"
    # off the grid and off centre: a V bank rising on through the level to a plateau 10 mm above it, so
    # the surface is linear where it crosses the level and the crossing is interpolated exactly
    c = 0.0123
    bank = np.minimum(-0.03 + 0.03 * np.abs(x - c) / 0.0255, 0.01) + 0.01
    m = furrow_indices(x, before, bank, level=0.01)
    assert m["furrow_left"] == pytest.approx(c - 0.0255, abs=1e-12)
    assert m["top_width"] == pytest.approx(0.051, abs=1e-12) and m["furrow_centre"] == pytest.approx(c)
    assert m["furrow_area"] == pytest.approx(0.5 * 0.051 * 0.03, rel=1e-3)  # the apex lies between points
    assert m["ridge_height"] == pytest.approx(0.01)
    one_sided = furrow_indices(x, before, np.where(x > 0.15, 0.0, -0.02 * (0.15 - x) / 0.35))
    assert one_sided["furrow_left"] == -0.2 and one_sided["furrow_right"] == pytest.approx(0.15)
    assert one_sided["furrow_depth"] == pytest.approx(0.02) and math.isnan(one_sided["throw_distance"])
    flat = furrow_indices(x, before, np.zeros_like(x))
    assert flat["furrow_depth"] == 0.0 and flat["top_width"] == 0.0 and math.isnan(flat["furrow_centre"])


def test_a_furrow_cut_in_a_bed_of_disks_is_found_within_a_grain():
    r, depth, half = 0.002, 0.03, 0.025
    gx, gy = np.meshgrid(np.arange(-0.1 + r, 0.1, 2 * r), np.arange(-0.06 + r, 0.0, 2 * r))
    bed = np.column_stack([gx.ravel(), gy.ravel()])
    assert bed[:, 1].max() + r == pytest.approx(0.0)
    cut = np.abs(bed[:, 0]) < half * (1 + bed[:, 1] / depth)  # inside the V
    edges = np.linspace(-0.1, 0.1, 101)
    x, before = surface_profile(bed, np.full(len(bed), r), edges)
    _, after = surface_profile(bed[~cut], np.full(np.count_nonzero(~cut), r), edges)
    m = furrow_indices(x, before, after)
    assert m["surface_level"] == pytest.approx(0.0)
    assert abs(m["furrow_depth"] - depth) < 2 * r and abs(m["top_width"] - 2 * half) < 4 * r
    assert m["furrow_area"] == pytest.approx(depth * half, rel=0.15)


def lattice(n=10, r=0.01):
    gx, gy = np.meshgrid(np.arange(n) * 2 * r, np.arange(n) * 2 * r)
    return np.column_stack([gx.ravel(), gy.ravel()]), np.full(n * n, r)


def test_disturbance_counts_the_particles_moved_more_than_half_a_diameter():
    before, radius = lattice()
    after = before.copy()
    moved = before[:, 0] < 0.05  # the three left columns
    after[moved] += [0.012, 0.009]  # 15 mm: more than 0.5 d = 10 mm
    after[~moved] += [0.0, 0.008]  # 8 mm: less
    m = disturbance(before, after, radius)
    assert m["threshold"] == pytest.approx(0.01) and m["disturbed_particles"] == 30
    assert m["disturbed_fraction"] == pytest.approx(0.3)
    assert m["disturbed_solid_area"] == pytest.approx(30 * math.pi * 1e-4)
    assert math.isnan(m["disturbed_area"])
    m = disturbance(before, after, radius, solid_fraction=math.pi / 4)  # a square lattice's fraction
    assert m["disturbed_area"] == pytest.approx(30 * 0.02 ** 2), "the lattice cells of the moved particles"
    assert m["max_displacement"] == pytest.approx(0.015)
    assert disturbance(before, after, radius, threshold=0.02)["disturbed_particles"] == 0
    assert particle_throw(before, after, centre=0.1, threshold=0.01) == pytest.approx(0.1 - 0.012)
    with pytest.raises(ValueError, match="same particles"):
        disturbance(before, after[:-1], radius)


def test_velocity_field_means_per_cell():
    xs, ys = (np.arange(4) + 0.5) * 0.01, (np.arange(3) + 0.5) * 0.01
    gx, gy = np.meshgrid(xs, ys)
    position = np.column_stack([gx.ravel(), gy.ravel()])
    velocity = np.column_stack([position[:, 0], -position[:, 1]])  # v = (x, -y)
    keep = ~((np.abs(position[:, 0] - 0.015) < 1e-9) & (np.abs(position[:, 1] - 0.025) < 1e-9))
    position, velocity = position[keep], velocity[keep]  # cell (row 2, column 1) empty
    position = np.vstack([position, [[0.001, 0.001]]])
    velocity = np.vstack([velocity, [[1.0, 2.0]]])  # a second particle in cell (0, 0)
    f = velocity_field(position, velocity, (0.0, 0.0, 0.04, 0.03), (4, 3))
    assert f["count"].shape == (3, 4) and f["count"][0, 0] == 2 and f["count"][2, 1] == 0
    assert f["vx"][0, 0] == pytest.approx((0.005 + 1.0) / 2) and f["vy"][0, 0] == pytest.approx((-0.005 + 2.0) / 2)
    assert math.isnan(f["vx"][2, 1]) and math.isnan(f["vy"][2, 1])
    assert f["vx"][1, 3] == pytest.approx(0.035) and f["vy"][2, 3] == pytest.approx(-0.025)
    assert f["x_edges"] == pytest.approx(np.linspace(0, 0.04, 5))


def test_broken_bond_fraction_from_counts():
    assert bond_breakage(200, 50) == {"bonds_made": 200, "bonds_broken": 50, "broken_bond_fraction": 0.25}
    series = bond_breakage(8, np.array([0, 2, 6, 8]))
    assert series["broken_bond_fraction"] == pytest.approx([0.0, 0.25, 0.75, 1.0])
    assert bond_breakage(0, 0)["broken_bond_fraction"] == 0.0
    for made, broken in ((10, 11), (10, -1), (10, 2.5), (-3, 0)):
        with pytest.raises(ValueError):
            bond_breakage(made, broken)


def test_table_rows_have_units():
    for key, _, unit, fmt in TILLAGE_TABLE:
        assert key in UNITS and fmt.format(1.0)
        assert unit == UNITS[key] or (unit == "mm" and UNITS[key] == "m")
