"""Parametric generators: geometry, validity checks, physical sense of the meter, error messages."""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st
from shapely.geometry import Point as ShapelyPoint, Polygon

from workbench.errors import UserError
from workbench.geometry.checks import closed_outline, contours, leaks
from workbench.geometry.generators import REGISTRY, generate_part, resolve_values
from workbench.geometry.generators.base import DEG, RPM
from workbench.geometry.primitives import Arc, Segment
from workbench.geometry.preview import render_preview


def radii(body):
    """Distances from the origin of every sampled boundary point of a body."""
    from workbench.geometry.checks import sample_primitive

    return [math.hypot(*p) for prim in body.primitives for p in sample_primitive(prim)]


@pytest.mark.parametrize("name", list(REGISTRY))
def test_every_generator_builds_a_sensible_part(name, tmp_path):
    part = generate_part(name)
    assert part.bodies and all(b.primitives for b in part.bodies)
    region = Polygon(part.fill_region)
    assert region.is_valid and region.area > 0
    xmin, ymin, xmax, ymax = part.domain
    assert Polygon([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]).contains(region)
    bx0, by0, bx1, by1 = part.bounds()
    assert xmin <= bx0 and xmax >= bx1 and ymax >= by1
    if part.release_line is not None:
        y, x0, x1 = part.release_line
        assert x0 < x1 and ymin < y < ymax
    assert part.annotations, "main dimensions are annotated"
    assert set(part.parameters) == {p.name for p in REGISTRY[name].parameters}
    png = render_preview(part, tmp_path / f"{name}.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_parameters_are_complete_and_consistent():
    for generator in REGISTRY.values():
        names = [p.name for p in generator.parameters]
        assert len(names) == len(set(names))
        defaults = resolve_values(generator, None)
        for p in generator.parameters:
            if p.kind == "choice":
                assert p.default in p.choices
            elif p.kind not in ("text",):
                assert p.minimum is None or p.minimum <= defaults[p.name]
                assert p.maximum is None or defaults[p.name] <= p.maximum


@pytest.mark.parametrize("shape,depth", [("round", 0.007), ("semicircular", 0.008), ("rectangular", 0.005)])
def test_cell_wheel_rim_is_one_closed_contour_with_the_cells(shape, depth):
    part = generate_part("cell_wheel", {"cell_shape": shape, "cell_depth": depth, "cell_count": 10})
    wheel = part.body("wheel")
    [outline] = closed_outline(wheel.primitives, "wheel")
    radius = 0.03
    rim_arcs = [p for p in wheel.primitives if isinstance(p, Arc) and abs(p.radius - radius) < 1e-12]
    assert len(rim_arcs) == 10
    assert max(radii(wheel)) == pytest.approx(radius, abs=1e-9)
    assert outline.exterior.distance(ShapelyPoint(0, 0)) == pytest.approx(radius - depth, abs=1e-6)
    # the cells remove area: the outline is smaller than the full disk by ten pockets
    pocket = (math.pi * radius**2 - outline.area) / 10
    assert 0.5 * 0.011 * depth < pocket < 1.2 * 0.011 * depth
    assert part.meter.cell_count == 10 and len(part.meter.cell_angles) == 10
    assert part.meter.omega == pytest.approx(-30 * RPM)
    assert part.body("wheel").motion.omega < 0, "top of the wheel moves toward the discharge side (+x)"


def test_custom_cell_profile_is_used_exactly():
    part = generate_part("cell_wheel", {"cell_shape": "custom", "cell_profile": "-5,0;-4,6;4,6;5,0"})
    wheel = part.body("wheel")
    bottoms = [p for p in wheel.primitives if isinstance(p, Segment) and abs(p.length - 0.008) < 1e-12]
    assert len(bottoms) == 12
    assert min(radii(wheel)) == pytest.approx(math.hypot(0.004, 0.024), abs=1e-12)
    with pytest.raises(UserError, match="cell_profile"):
        generate_part("cell_wheel", {"cell_shape": "custom", "cell_profile": "-5,0;oops;5,0"})
    with pytest.raises(UserError, match="depth 0"):
        generate_part("cell_wheel", {"cell_shape": "custom", "cell_profile": "-5,1;0,6;5,0"})


def test_guard_and_hopper_edges_hug_the_wheel():
    part = generate_part("cell_wheel", {"guard_clearance": 0.0015})
    guard_radius = 0.03 + 0.0015
    for arc in part.body("guard").primitives:
        assert isinstance(arc, Arc) and arc.radius == pytest.approx(guard_radius)
    # the hopper's lower edges and the tube tops sit on the guard circle: no gap between the walls
    hopper_ends = [min(math.hypot(*s.a), math.hypot(*s.b)) for s in part.body("hopper").primitives]
    assert min(hopper_ends) == pytest.approx(guard_radius)
    guard_ends = {tuple(round(c, 12) for c in p) for arc in part.body("guard").primitives for p in arc.endpoints}
    tube_tops = {tuple(round(c, 12) for c in s.a) for s in part.body("tube").primitives}
    assert tube_tops <= guard_ends
    hopper_points = {tuple(round(c, 12) for c in p) for s in part.body("hopper").primitives for p in s.endpoints}
    assert len(guard_ends & hopper_points) == 2
    # the discharge opening is centred on discharge_angle at the bottom
    y, x0, x1 = part.release_line
    assert x0 == pytest.approx(-0.01) and x1 == pytest.approx(0.01)
    assert part.meter.discharge_angle == pytest.approx(-math.pi / 2)


def test_containment_finds_a_leak_when_the_hopper_is_lifted_off_the_wheel():
    part = generate_part("cell_wheel")
    half_width = part.parameters["hopper_width"] / 2
    top = max(p[1] for p in part.fill_region)
    bottom = min(min(s.a[1], s.b[1]) for s in part.body("tube").primitives)
    lids = [Segment((-half_width, top + 1e-3), (half_width, top + 1e-3)), Segment((-0.01, bottom), (0.01, bottom))]
    disk = [ShapelyPoint(0, 0).buffer(0.03, quad_segs=64)]
    assert leaks(part, 0.005, lids, disk) == []
    hopper = part.body("hopper")
    hopper.primitives = [Segment((s.a[0], s.a[1] + 0.008), (s.b[0], s.b[1] + 0.008)) for s in hopper.primitives]
    assert leaks(part, 0.005, lids, disk), "an 8 mm gap under the hopper edges lets seeds fall past the wheel"


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    diameter=st.floats(0.04, 0.12), count=st.integers(4, 20), length=st.floats(0.006, 0.014),
    depth=st.floats(0.004, 0.01), clearance=st.floats(0.0003, 0.002), discharge=st.floats(-100, -80),
)
def test_valid_cell_wheels_contain_the_seeds(diameter, count, length, depth, clearance, discharge):
    values = {"wheel_diameter": diameter, "cell_count": count, "cell_length": length, "cell_depth": depth,
              "guard_clearance": clearance, "discharge_angle": discharge * DEG}
    try:
        part = generate_part("cell_wheel", values)  # generate_part itself runs the containment check
    except UserError:
        assume(False)
    walls = [p for b in part.bodies if b.name != "wheel" for p in b.primitives]
    assert all(c.closed or len(c.ends) == 2 for c in contours(walls, 1e-9))
    assert Polygon(part.fill_region).distance(ShapelyPoint(0, 0)) > diameter / 2


@pytest.mark.parametrize("values,names", [
    ({"cell_count": 24, "cell_length": 0.014}, ["24 cells of 14 mm do not fit on a 60 mm wheel", "cell_count",
                                                "cell_length", "wheel diameter"]),
    ({"hopper_outlet_width": 0.07}, ["hopper_outlet_width", "wheel_diameter"]),
    ({"cell_depth": 0.02}, ["cell_depth", "wheel_diameter"]),
    ({"hopper_height": 0.02}, ["hopper_height", "hopper_wall_angle"]),
    ({"scraper_angle": 20 * DEG}, ["scraper_angle", "inside the hopper outlet"]),
    ({"discharge_angle": -46 * DEG, "seed_tube_width": 0.03}, ["seed_tube_width", "discharge_angle"]),
    ({"cell_shape": "rectangular", "cell_depth": 0.009}, ["cells 0 and 1", "cell_depth"]),
    ({"cell_shape": "semicircular", "cell_depth": 0.004}, ["semicircular", "cell_depth"]),
    ({"hopper_width": 0.03}, ["hopper_width", "hopper_outlet_width"]),
])
def test_cell_wheel_impossible_parameters_are_named(values, names):
    with pytest.raises(UserError) as error:
        generate_part("cell_wheel", values)
    for name in names:
        assert name in str(error.value)


def test_bad_values_are_all_reported_at_once():
    with pytest.raises(UserError) as error:
        generate_part("cell_wheel", {"wheel_diameter": 0.01, "cell_shape": "oval", "bogus": 1, "cell_count": 2.5})
    text = str(error.value)
    for piece in ["bogus: cell_wheel has no parameter 'bogus'", "wheel_diameter: must be at least 20 mm, got 10 mm",
                  "cell_shape: 'oval' is not one of", "cell_count: must be a whole number"]:
        assert piece in text
    with pytest.raises(UserError, match="unknown generator 'wheel'"):
        generate_part("wheel")


def test_inner_cell_ring_holds_cells_and_chute_inside():
    part = generate_part("inner_cell", {"cell_count": 12})
    ring = part.body("ring")
    outer = [p for p in ring.primitives if isinstance(p, Arc) and p.is_full_circle]
    assert len(outer) == 1 and outer[0].radius == pytest.approx(0.072)
    inner = [p for p in ring.primitives if p is not outer[0]]
    [surface] = closed_outline(inner, "ring")
    assert max(radii(ring)) == pytest.approx(0.072) and min(radii(ring)) == pytest.approx(0.06, abs=1e-9)
    inner = max(math.hypot(*p) for p in surface.exterior.coords if math.hypot(*p) < 0.071)
    assert inner == pytest.approx(0.067, abs=1e-6)
    assert ring.motion.omega > 0 and part.meter.wheel_body == "ring" and part.meter.cell_count == 12
    for seg in part.body("chute").primitives:
        assert max(math.hypot(*seg.a), math.hypot(*seg.b)) < 0.06 - 0.005
    region = Polygon(part.fill_region)
    assert region.bounds[2] - region.bounds[0] == pytest.approx(0.04, abs=1e-3)  # filling hole width
    assert region.bounds[3] < part.release_line[0]
    with pytest.raises(UserError, match="ring_thickness"):
        generate_part("inner_cell", {"cell_depth": 0.0115})
    with pytest.raises(UserError, match="cell_count or cell_length"):
        generate_part("inner_cell", {"cell_count": 40})
    with pytest.raises(UserError, match="tube_length"):
        generate_part("inner_cell", {"tube_length": 0.09})


def test_hopper_funnel_and_flat_bottom():
    flat = generate_part("hopper")
    assert all(s.a[1] == 0.0 or s.b[1] == 0.0 or s.a[0] == s.b[0] for s in flat.body("silo").primitives)
    wedge = generate_part("hopper", {"wall_angle": 30 * DEG})
    funnel = [s for s in wedge.body("silo").primitives if s.a[1] == 0.0]
    for s in funnel:
        angle = math.atan2(abs(s.b[0] - s.a[0]), s.b[1] - s.a[1])
        assert angle == pytest.approx(30 * DEG)
    assert Polygon(flat.fill_region).area == pytest.approx(0.1 * 0.15)
    assert flat.release_line[0] < 0.0
    with pytest.raises(UserError, match="orifice_width"):
        generate_part("hopper", {"orifice_width": 0.2})
    with pytest.raises(UserError, match="fill_height"):
        generate_part("hopper", {"fill_height": 0.3})
    with pytest.raises(UserError, match="wall_angle"):
        generate_part("hopper", {"wall_angle": 10 * DEG})


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.7])
def test_drum_fill_region_holds_the_fill_fraction(fraction):
    part = generate_part("drum", {"fill_fraction": fraction, "diameter": 0.2})
    drum_area = math.pi * 0.0995**2  # the region is inset 0.5 mm from the wall
    assert Polygon(part.fill_region).area / drum_area == pytest.approx(fraction, rel=0.02)
    [circle] = part.body("drum").primitives
    assert circle.is_full_circle and part.body("drum").motion.omega == 1.0


def test_drum_lifters_and_box():
    part = generate_part("drum", {"lifter_count": 6, "lifter_height": 0.01})
    lifters = [p for p in part.body("drum").primitives if isinstance(p, Segment)]
    assert len(lifters) == 6 and all(s.length == pytest.approx(0.01) for s in lifters)
    with pytest.raises(UserError, match="lifter_height"):
        generate_part("drum", {"lifter_count": 2, "lifter_height": 0.03})
    box = generate_part("box", {"width": 0.2, "height": 0.05})
    assert sum(s.length for s in box.body("box").primitives) == pytest.approx(0.3)
    assert [c.closed for c in contours(box.body("box").primitives)] == [False]
