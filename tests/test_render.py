"""Offscreen renderer: frames and the rasteriser's kernels (workbench.render, workbench.render.raster)."""
from __future__ import annotations

import math
import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from render_helpers import MM, RESOLUTION, close_to, floor_and_ring, pixel, renderer  # noqa: E402
from workbench.errors import UserError  # noqa: E402
from workbench.geometry.primitives import Body, Motion, Segment, posed_primitive  # noqa: E402
from workbench.render import FrameRenderer  # noqa: E402
from workbench.render.colors import BACKGROUND, FIXED_BODY, MATERIAL_PALETTE, MOVING_BODY  # noqa: E402
from workbench.snapshot import Snapshot, disks_snapshot  # noqa: E402


@pytest.mark.parametrize("supersample", [1, 2])
def test_known_scene_places_disks_and_boundaries_where_expected(supersample):
    frame = renderer(supersample=supersample)
    snap = disks_snapshot([(0.0, 8 * MM)], 3 * MM, bodies=floor_and_ring(), metrics={})
    image = frame.render(snap)
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    # world -> pixel: 4 px per mm, y up is up in the image
    assert frame.world_to_pixel(0.0, 8 * MM) == pytest.approx((160.0, 88.0))
    assert close_to(pixel(image, frame, 0.0, 8 * MM), MATERIAL_PALETTE[0], 2)
    assert close_to(pixel(image, frame, 0.0, -8 * MM), BACKGROUND, 2)  # mirror point: empty
    assert close_to(pixel(image, frame, -34 * MM, 5 * MM), BACKGROUND, 0)  # far pixel
    # the floor segment, fixed, grey; just beside it, background again
    assert close_to(pixel(image, frame, 10 * MM, -20 * MM), FIXED_BODY, 20)
    assert close_to(pixel(image, frame, 10 * MM, -23 * MM), BACKGROUND, 2)
    # the full-circle arc honours its colour hint all the way round
    for angle in np.linspace(0.0, 2 * math.pi, 9)[:-1]:
        point = (15 * MM * math.cos(angle), 15 * MM * math.sin(angle))
        assert close_to(pixel(image, frame, *point), (20, 160, 40), 30), angle
    assert close_to(pixel(image, frame, 0.0, -12 * MM), BACKGROUND, 2)  # inside the ring, off the disk


@pytest.mark.parametrize("supersample", [1, 2])
def test_lines_are_antialiased_and_at_least_two_pixels_wide(supersample):
    frame = renderer(supersample=supersample)
    image = frame.render(disks_snapshot(np.zeros((0, 2)), 1 * MM, bodies=floor_and_ring()))
    column = int(frame.world_to_pixel(10 * MM, 0.0)[0])
    profile = image[190:210, column].astype(int)
    darkness = BACKGROUND[0] - profile[:, 0]
    assert (darkness > 0.8 * (BACKGROUND[0] - FIXED_BODY[0])).sum() >= 2
    partial = (darkness > 5) & (darkness < 0.8 * (BACKGROUND[0] - FIXED_BODY[0]))
    assert partial.any()  # soft edge pixels: anti-aliased


def test_moving_body_is_drawn_at_its_pose_in_its_own_colour():
    arm = Body("arm", [Segment((0.0, 0.0), (20 * MM, 0.0))], Motion(omega=math.pi / 2))  # quarter turn per s
    frame = renderer()
    image = frame.render(disks_snapshot(np.zeros((0, 2)), 1 * MM, bodies=[arm], time=1.0))
    posed = posed_primitive(arm.primitives[0], arm.motion, 1.0)
    tip_x, tip_y = 0.75 * posed.b[0], 0.75 * posed.b[1]  # (0, 15 mm): the arm now points up
    assert close_to(pixel(image, frame, tip_x, tip_y), MOVING_BODY, 25)
    assert close_to(pixel(image, frame, 15 * MM, 0.0), BACKGROUND, 2)  # where it was drawn at t = 0
    assert not close_to(MOVING_BODY, FIXED_BODY, 40)


def test_color_by_speed_differs_from_material_and_shows_a_color_bar():
    rng = np.random.default_rng(3)
    positions = np.column_stack([np.linspace(-25, 25, 12) * MM, np.zeros(12)])
    velocity = np.column_stack([np.linspace(0.0, 2.0, 12), np.zeros(12)])
    snap = disks_snapshot(positions, 1.5 * MM, velocity=velocity, material=rng.integers(0, 1, 12))
    by_material = renderer(color_by="material").render(snap)
    speed_frame = renderer(color_by="speed")
    by_speed = speed_frame.render(snap)
    slow = pixel(by_speed, speed_frame, *positions[0])
    fast = pixel(by_speed, speed_frame, *positions[-1])
    assert not close_to(slow, fast, 30)  # the colour map spans the speeds
    assert not close_to(pixel(by_material, speed_frame, *positions[-1]), fast, 10)
    right_edge = by_speed[60:180, 250:].astype(int)
    assert (np.abs(right_edge - np.asarray(BACKGROUND)).sum(axis=2) > 60).sum() > 200  # the colour bar


@pytest.mark.parametrize("supersample", [1, 2])
def test_clump_is_one_filled_union_with_outline_and_dead_particles_are_hidden(supersample):
    offsets = np.array([(-3 * MM, 0.0), (3 * MM, 0.0)])
    snap = Snapshot(
        time=0.0, step=0,
        pebble_position=np.vstack([offsets, [(0.0, 15 * MM)]]), pebble_radius=np.array([4 * MM, 4 * MM, 4 * MM]),
        pebble_owner=np.array([0, 0, 1]), particle_position=np.array([(0.0, 0.0), (0.0, 15 * MM)]),
        particle_velocity=np.zeros((2, 2)), particle_angle=np.zeros(2), particle_material=np.array([1, 0]),
        particle_peak_force=np.zeros(2), alive=np.array([True, False]), bodies=[], metrics={},
    )
    frame = renderer(supersample=supersample)
    image = frame.render(snap)
    fill = MATERIAL_PALETTE[1]
    # the pebbles overlap around x = 0: inside the union there is no outline, only fill
    for x in (-3 * MM, 0.0, 0.9 * MM, 3 * MM):
        assert close_to(pixel(image, frame, x, 0.0), fill, 2), x
    edge = pixel(image, frame, -6.9 * MM, 0.0)  # on the union's outline: darker than the fill
    assert edge.sum() < fill.astype(int).sum() - 60
    assert close_to(pixel(image, frame, 0.0, 15 * MM), BACKGROUND, 0)  # particle 1 has left: not drawn


def test_overlay_shows_title_time_and_metrics():
    plain = renderer(title="").render(disks_snapshot(np.zeros((0, 2)), MM, time=0.0))
    titled_frame = renderer(title="cell wheel 50 mm")
    titled = titled_frame.render(disks_snapshot(np.zeros((0, 2)), MM, time=0.512, metrics={"released": "41"}))
    later = titled_frame.render(disks_snapshot(np.zeros((0, 2)), MM, time=0.9, metrics={"released": "41"}))
    top_left = (slice(0, 60), slice(0, 150))
    top_right = (slice(0, 25), slice(200, 320))
    assert np.abs(titled[top_left].astype(int) - plain[top_left]).sum() > 1000
    assert np.abs(titled[top_right].astype(int) - later[top_right]).sum() > 100  # the time stamp changes
    assert np.array_equal(titled[100:200, 100:220], later[100:200, 100:220])  # the scene itself does not


def test_auto_view_fits_bodies_and_stays_fixed():
    frame = FrameRenderer(resolution=RESOLUTION)
    frame.render(disks_snapshot(np.zeros((0, 2)), MM, bodies=floor_and_ring()))
    xmin, ymin, xmax, ymax = frame.view
    assert xmin < -30 * MM and xmax > 30 * MM and ymin < -20 * MM and ymax > 15 * MM
    assert (xmax - xmin) / (ymax - ymin) == pytest.approx(320 / 240)
    view = frame.view
    frame.render(disks_snapshot(np.zeros((0, 2)), MM, bodies=[Body("far", [Segment((1.0, 1.0), (2.0, 2.0))])]))
    assert frame.view == view
    with pytest.raises(UserError, match="view"):
        FrameRenderer(resolution=RESOLUTION).render(disks_snapshot(np.zeros((0, 2)), MM))


def test_new_scene_and_size_do_not_recompile_kernels():
    from workbench.render import raster

    kernels = (raster.bucket_pebbles, raster.rasterise_disk_sprites, raster.rasterise_boundaries,
               raster.resolve_aa)
    renderer().render(disks_snapshot([(0.0, 0.0)], MM, bodies=floor_and_ring()))
    before = [len(k._primal.compiled_kernels) for k in kernels]
    rng = np.random.default_rng(1)
    other = disks_snapshot(rng.uniform(-0.02, 0.02, (500, 2)), 0.7 * MM, bodies=floor_and_ring()[::-1], time=0.3)
    renderer(resolution=(200, 120)).render(other)
    assert [len(k._primal.compiled_kernels) for k in kernels] == before


def test_analytic_edges_cover_each_disk_by_its_area_and_keep_the_top_particle():
    from workbench.render import raster

    width = height = 40
    center = np.array([[12.3, 14.6], [21.0, 14.6]], dtype=np.float32)  # overlapping, particle 1 on top
    radius = np.array([6.2, 4.0], dtype=np.float32)
    owner = np.array([0, 1], dtype=np.int32)
    key = np.zeros(width * height, dtype=np.int32)
    args = (np.array([0], np.int32), np.array([2], np.int32), height, 0.8, width, height, raster.lanes(), key)
    raster.rasterise_disks(center[:1], radius[:1], owner[:1], np.array([0], np.int32), np.array([1], np.int32),
                           *args[2:], True)
    cover = (key & 15) / 15.0
    assert cover.sum() == pytest.approx(math.pi * 6.2**2, rel=0.02)  # coverage integrates to the area
    assert np.any((cover > 0.1) & (cover < 0.9))  # a soft rim, not a hard edge
    ys, xs = np.divmod(np.arange(width * height), width)
    distance = np.hypot(xs + 0.5 - 12.3, ys + 0.5 - 14.6)
    inside = (key & raster.AA_INSIDE) != 0
    assert np.array_equal(inside, distance <= 6.2)
    fill = ((key >> 4) & 15)[distance < 6.2 - 0.8 - 0.5]
    assert np.all(fill == 15)  # interior: all fill; the outline band lies at the rim
    key[:] = 0
    raster.rasterise_disks(center, radius, owner, *args, True)
    who = ((key >> 8) & raster.AA_OWNER_MASK) - 1
    both = (distance <= 6.2) & (np.hypot(xs + 0.5 - 21.0, ys + 0.5 - 14.6) <= 4.0)
    assert both.any() and np.all(who[both] == 1)  # where both cover the pixel centre, the higher index wins


def test_disk_sprites_match_the_analytic_edges_to_a_sixteenth_of_a_pixel():
    from workbench.render import raster

    width, height, strip_rows = 96, 64, 16
    rng = np.random.default_rng(3)
    n = 60  # radii across the sprites' range and beyond it (the analytic fallback), some off the frame
    center = np.column_stack([rng.uniform(-4, width + 4, n), rng.uniform(-4, height + 4, n)]).astype(np.float32)
    radius = rng.uniform(0.5, 11.0, n).astype(np.float32)
    order = np.argsort(np.floor((center[:, 1] - radius - 1) / strip_rows).clip(0, height // strip_rows - 1),
                       kind="stable")
    center, radius = center[order], radius[order]
    owner = np.arange(n, dtype=np.int32)
    first = np.zeros(height // strip_rows, np.int32)  # every strip draws every disk: the kernels clip rows
    last = np.full(height // strip_rows, n, np.int32)
    analytic = np.zeros(width * height, np.int32)
    raster.rasterise_disks(center, radius, owner, first, last, strip_rows, 0.8, width, height, raster.lanes(),
                           analytic, True)
    sprites = raster.DiskSprites(0.8)
    drawn = np.zeros_like(analytic)
    raster.rasterise_disk_sprites(center, radius, owner, first, last, strip_rows, 0.8, width, height,
                                  raster.lanes(), sprites.half, sprites.table, sprites.span, sprites.table_base,
                                  sprites.span_base, drawn)
    cover_a, cover_s = analytic & 15, drawn & 15
    assert cover_s.sum() == pytest.approx(cover_a.sum(), rel=0.01)
    same = (analytic >> 8) == (drawn >> 8)  # owners differ only where two rims meet
    assert np.mean(same) > 0.97
    # centre and radius each off by at most 1/16 px: coverage by at most 1/8 px, i.e. 2 levels, + rounding
    assert np.abs(cover_a - cover_s)[same].max() <= 3
    alone = np.zeros_like(analytic)  # one disk: inside bits agree but for pixels on its very edge
    raster.rasterise_disk_sprites(np.array([[40.3, 30.7]], np.float32), np.array([5.6], np.float32),
                                  owner[:1], first, np.ones_like(last), strip_rows, 0.8, width, height,
                                  raster.lanes(), sprites.half, sprites.table, sprites.span, sprites.table_base,
                                  sprites.span_base, alone)
    ys, xs = np.divmod(np.arange(width * height), width)
    distance = np.hypot(xs + 0.5 - 40.3, ys + 0.5 - 30.7)
    inside = (alone & raster.AA_INSIDE) != 0
    assert np.all(inside[distance < 5.6 - 0.125]) and not np.any(inside[distance > 5.6 + 0.125])
    assert np.all(alone[distance > 6.1 + 0.125] == 0)


def test_pebbles_are_bucketed_into_every_strip_they_reach():
    from workbench.render import raster

    rng = np.random.default_rng(5)
    n, rows, strip_rows, scale = 400, 96, 16, 100.0  # samples per metre
    position = np.column_stack([rng.uniform(0.0, 1.2, n), rng.uniform(-0.2, 1.2, n)])  # some off-frame
    radius = rng.uniform(0.001, 0.03, n)
    owner = np.arange(n, dtype=np.int32)
    live = np.flatnonzero(rng.random(n) < 0.9).astype(np.int32)
    strips = rows // strip_rows
    reach = radius.max() * scale + 1.0
    span = int(math.ceil(2 * reach / strip_rows)) + 1
    center = np.empty((live.size, 2), np.float32)
    out_radius = np.empty(live.size, np.float32)
    out_owner = np.empty(live.size, np.int32)
    first, last = np.empty(strips, np.int32), np.empty(strips, np.int32)
    raster.bucket_pebbles(live, position, radius, owner, 0.0, 0.96, scale, 0.5, strip_rows, span,
                          np.empty(strips + 1, np.int32), center, out_radius, out_owner, first, last)
    assert sorted(out_owner) == sorted(live)  # each live pebble once, nothing else
    sample_y = (0.96 - position[:, 1]) * scale
    for j in range(strips):
        drawn = set(out_owner[first[j]:last[j]])
        lo, hi = j * strip_rows, (j + 1) * strip_rows
        reaching = {p for p in live
                    if sample_y[p] + radius[p] * scale + 1 > lo and sample_y[p] - radius[p] * scale - 1 < hi}
        assert reaching <= drawn, j
    k = np.searchsorted(live, out_owner)
    assert np.allclose(center[:, 1], sample_y[live][k], atol=1e-3)


@pytest.mark.parametrize("width", [320, 322])  # rows a multiple of 4 bytes or not
def test_fused_yuv420_equals_converting_the_rgb_frame(width):
    from workbench.render import raster

    frame = renderer(resolution=(width, 240))
    assert frame.writes_yuv420 and not renderer(supersample=2).writes_yuv420
    snap = disks_snapshot(np.random.default_rng(2).uniform(-0.03, 0.03, (300, 2)), 1.2 * MM,
                          bodies=floor_and_ring(), metrics={"released": "3"})
    fused = np.zeros(width * 240 * 3 // 2, dtype=np.uint8)
    image = frame.render(snap, yuv420=fused)
    separate = np.zeros_like(fused)
    raster.rgb_to_yuv420(image.reshape(-1), width, 240, raster.lanes(), separate)
    assert np.array_equal(fused, separate)
    assert np.array_equal(image, frame.render(snap))  # and the RGB frame is the same either way
    with pytest.raises(UserError, match="yuv420p"):
        renderer(supersample=2).render(snap, yuv420=fused)


def test_bad_options_are_reported():
    with pytest.raises(UserError, match="color_by"):
        FrameRenderer(color_by="temperature")
    with pytest.raises(UserError, match="supersample"):
        FrameRenderer(supersample=0)
