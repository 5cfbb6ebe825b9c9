"""Soil-engaging tool generators: rake angle and working depth measured on the generated contour, closed
sections, motions, the soil bin, bad parameters named, DXF round trip, and the generators' documentation."""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from shapely.geometry import Point as ShapelyPoint, Polygon

from workbench.cad import LayerSpec, export_dxf, import_dxf
from workbench.config.checks import resolve_generator_parameters
from workbench.errors import UserError
from workbench.geometry.checks import contours, sample_primitive
from workbench.geometry.generators import REGISTRY, generate_part
from workbench.geometry.generators.base import DEG
from workbench.geometry.primitives import Arc, Motion, Segment

LONGITUDINAL = ("wide_blade", "tine", "mouldboard", "shoe_opener")
ROOT = Path(__file__).resolve().parent.parent


def outline(part) -> Polygon:
    [contour] = contours(part.body("tool").primitives)
    assert contour.closed and not contour.ends
    polygon = contour.polygon()
    assert polygon.is_valid and polygon.area > 0
    return polygon


def lowest(part) -> float:
    return min(p[1] for prim in part.body("tool").primitives for p in sample_primitive(prim, math.pi / 7200))


def rising(segment: Segment) -> float:
    """The angle (deg) of a segment from the horizontal, measured from the travel direction's back side:
    atan2(rise, run backward) from its lower end to its upper end, in (0, 180)."""
    (x0, y0), (x1, y1) = sorted([segment.a, segment.b], key=lambda p: p[1])
    return math.degrees(math.atan2(y1 - y0, x0 - x1))


def faces_forward(polygon: Polygon, face: Segment) -> bool:
    """Whether the tool's material lies behind the face: a point just ahead of the face's middle (along its
    normal toward the travel side) lies outside the section, one just behind it inside."""
    (x0, y0), (x1, y1) = sorted([face.a, face.b], key=lambda p: p[1])
    mid, length = ((x0 + x1) / 2, (y0 + y1) / 2), math.dist((x0, y0), (x1, y1))
    normal = ((y1 - y0) / length, (x0 - x1) / length)  # the up-direction turned clockwise: the soil side
    ahead = ShapelyPoint(mid[0] + 1e-4 * normal[0], mid[1] + 1e-4 * normal[1])
    behind = ShapelyPoint(mid[0] - 1e-4 * normal[0], mid[1] - 1e-4 * normal[1])
    return not polygon.contains(ahead) and polygon.contains(behind)


def working_face(part, length: float) -> Segment:
    """The one segment of ``length`` with the soil ahead of it (a plate's back face has the same length)."""
    polygon = outline(part)
    faces = [p for p in part.body("tool").primitives if isinstance(p, Segment) and abs(p.length - length) < 1e-12
             and faces_forward(polygon, p)]
    assert len(faces) == 1
    return faces[0]


@pytest.mark.parametrize("shape", ["bevel", "square", "round"])
@pytest.mark.parametrize("rake", [20.0, 45.0, 90.0, 120.0, 160.0])
def test_wide_blade_rake_angle_and_depth_are_the_contour_s(shape, rake):
    values = {"rake_angle": rake * DEG, "depth": 0.08, "tip_shape": shape, "thickness": 0.012,
              "blade_length": 0.4}
    part = generate_part("wide_blade", values)
    face = working_face(part, 0.4)
    assert rising(face) == pytest.approx(rake, abs=1e-9)
    assert lowest(part) == pytest.approx(-0.08, abs=1e-9)
    tip = min([face.a, face.b], key=lambda p: p[1])
    back = [p for p in part.body("tool").primitives if isinstance(p, Segment) and p is not face
            and abs(rising(p) - rake) < 1e-9]
    assert len(back) == 1, "the back of the plate is parallel to the face"
    (ax, ay), (bx, by) = back[0].a, back[0].b
    gap = abs((bx - ax) * (tip[1] - ay) - (by - ay) * (tip[0] - ax)) / back[0].length
    assert gap == pytest.approx(0.012, abs=1e-12), "thickness normal to the face"
    if shape == "bevel":  # the sharp edge is the face's lower end, on the flat sole at working depth
        assert tip[1] == pytest.approx(-0.08, abs=1e-12)
        [sole] = [p for p in part.body("tool").primitives if isinstance(p, Segment) and p is not face
                  and tip in (p.a, p.b)]
        heel = sole.a if sole.b == tip else sole.b
        assert heel[1] == tip[1] and heel[0] < tip[0], "a flat sole behind the edge"
        # the edge's included angle, between the face and the sole, is the rake angle
        top = max([face.a, face.b], key=lambda p: p[1])
        up, along_sole = math.atan2(top[1] - tip[1], top[0] - tip[0]), math.atan2(0.0, heel[0] - tip[0])
        assert math.degrees(along_sole - up) == pytest.approx(rake, abs=1e-9)
    assert any(isinstance(p, Arc) for p in part.body("tool").primitives) == (shape == "round")
    # the blade's thickness: the area of the section is thickness x face length, less or more at the end
    assert outline(part).area == pytest.approx(0.012 * 0.4, rel=0.2)


@pytest.mark.parametrize("rake", [15.0, 60.0, 90.0, 110.0])
def test_tine_chisel_rake_depth_and_shank(rake):
    part = generate_part("tine", {"rake_angle": rake * DEG, "depth": 0.1, "tip_length": 0.05, "shank_width": 0.03})
    chisel = working_face(part, 0.05)
    assert rising(chisel) == pytest.approx(rake, abs=1e-9)
    assert lowest(part) == pytest.approx(-0.1, abs=1e-12)
    polygon = outline(part)
    top = polygon.bounds[3]
    assert top == pytest.approx(part.parameters["shank_height"], abs=1e-12)
    across = polygon.intersection(Polygon([(-5, top - 0.01), (5, top - 0.01), (5, top), (-5, top)]))
    assert across.bounds[2] - across.bounds[0] == pytest.approx(0.03, abs=1e-12), "shank width at its top"


def test_mouldboard_share_angle_curvature_and_turn():
    values = {"share_angle": 30 * DEG, "curvature_radius": 0.25, "length": 0.45, "share_length": 0.1,
              "thickness": 0.01, "depth": 0.12}
    part = generate_part("mouldboard", values)
    share = working_face(part, 0.1)
    assert rising(share) == pytest.approx(30.0, abs=1e-9)
    assert lowest(part) == pytest.approx(-0.12, abs=1e-12)
    arcs = sorted((p for p in part.body("tool").primitives if isinstance(p, Arc)), key=lambda a: a.radius)
    assert [a.radius for a in arcs] == pytest.approx([0.25, 0.26])
    front = arcs[0]
    assert abs(front.sweep) * front.radius == pytest.approx(0.45 - 0.1)  # developed length of the board
    # the face is tangent to the share where they meet, and the board turns the face by (L - s) / R
    joint = max([share.a, share.b], key=lambda p: p[1])
    assert min(math.dist(joint, e) for e in front.endpoints) < 1e-12
    assert math.dist(front.center, joint) == pytest.approx(0.25)
    assert math.degrees(abs(front.sweep)) == pytest.approx(math.degrees(0.35 / 0.25))
    # the centre lies on the soil side (the board is concave toward the soil)
    assert not outline(part).contains(ShapelyPoint(front.center))
    assert front.center[0] > joint[0] and front.center[1] > joint[1]


def test_shoe_opener_sole_and_curved_front():
    part = generate_part("shoe_opener", {"front_radius": 0.06, "depth": 0.05, "length": 0.2, "shank_height": 0.1})
    [arc] = [p for p in part.body("tool").primitives if isinstance(p, Arc)]
    assert arc.radius == 0.06
    polygon = outline(part)
    xmin, ymin, xmax, ymax = polygon.bounds
    assert ymin == pytest.approx(-0.05) and ymax == pytest.approx(0.1)
    assert xmax - xmin == pytest.approx(0.2, abs=1e-4) and xmax == pytest.approx(-part.parameters["start_gap"])
    assert arc.center[1] == pytest.approx(-0.05 + 0.06), "the front curve is tangent to the sole"
    # a front radius taller than the runner: the curve runs to its top, no upright front
    tall = generate_part("shoe_opener", {"front_radius": 0.3, "depth": 0.05, "length": 0.4})
    [arc] = [p for p in tall.body("tool").primitives if isinstance(p, Arc)]
    assert max(arc.endpoints, key=lambda p: p[1])[1] == pytest.approx(0.1)


@pytest.mark.parametrize("name", LONGITUDINAL)
def test_longitudinal_tools_translate_from_outside_the_bin(name):
    part = generate_part(name, {"speed": 2.0, "start_gap": 0.03})
    tool, soil_bin = part.body("tool"), part.body("bin")
    assert tool.motion == Motion(velocity=(2.0, 0.0)) and soil_bin.motion.is_fixed
    assert max(p[0] for prim in tool.primitives for p in sample_primitive(prim, math.pi / 7200)) == \
        pytest.approx(-0.03, abs=1e-7)
    v = part.parameters
    walls = {(round(s.a[0], 12), round(s.a[1], 12), round(s.b[0], 12), round(s.b[1], 12)) for s in soil_bin.primitives}
    floor, top = -v["bin_depth"], v["wall_height"]
    assert walls == {(0.0, top, 0.0, floor), (0.0, floor, v["bin_length"], floor),
                     (v["bin_length"], floor, v["bin_length"], top)}
    region = Polygon(part.fill_region)
    assert region.bounds[3] == 0.0 and region.area == pytest.approx(v["bin_length"] * v["bin_depth"], rel=0.02)
    assert not region.intersects(outline(part)), "the tool starts clear of the soil"


@pytest.mark.parametrize("profile, angle", [("wedge", 40.0), ("wedge", 90.0), ("disc", 0.0), ("disc", 30.0)])
def test_opener_section_profile_and_sink_motion(profile, angle):
    values = {"profile": profile, "included_angle": angle * DEG, "disc_radius": 0.015, "depth": 0.06,
              "start_height": 0.01, "sink_time": 0.4, "profile_height": 0.12}
    part = generate_part("opener_section", values)
    polygon = outline(part)
    tool = part.body("tool")
    sides = [p for p in tool.primitives if isinstance(p, Segment) and abs(p.a[1] - p.b[1]) > 1e-9]
    assert len(sides) == 2
    directions = [math.atan2(abs(s.b[0] - s.a[0]), abs(s.b[1] - s.a[1])) for s in sides]
    assert math.degrees(sum(directions)) == pytest.approx(angle, abs=1e-9), "included angle between the sides"
    assert lowest(part) == pytest.approx(0.01, abs=1e-9), "the tip starts start_height above the surface"
    if profile == "disc":
        [arc] = [p for p in tool.primitives if isinstance(p, Arc)]
        assert arc.radius == 0.015
    motion = tool.motion
    tip = (0.0, 0.01)
    assert motion.transform(tip, 0.0)[1] == pytest.approx(0.01)
    assert motion.transform(tip, 0.4)[1] == pytest.approx(-0.06), "at depth at sink_time"
    assert motion.transform(tip, 0.8)[1] == pytest.approx(0.01), "out again after twice sink_time"
    depths = [motion.transform(tip, 0.8 * k / 400)[1] for k in range(401)]
    assert min(depths) == pytest.approx(-0.06, abs=1e-12), "never deeper than depth"
    assert all(abs(motion.transform(tip, t)[0]) < 1e-15 for t in (0.1, 0.3))
    speed = (motion.transform(tip, 0.4 + 1e-6)[1] - motion.transform(tip, 0.4 - 1e-6)[1]) / 2e-6
    assert abs(speed) < 1e-6, "at rest at depth"
    assert part.body("bin").primitives[1].a[0] == pytest.approx(-0.2) and polygon.bounds[3] < part.domain[3]


def test_speed_and_angles_take_units_from_a_design():
    problems: list = []
    v = resolve_generator_parameters("wide_blade", {"speed": "7.2 km/h", "rake_angle": "30 deg",
                                                    "depth": "60 mm"}, problems)
    assert not problems and v["speed"] == pytest.approx(2.0) and v["rake_angle"] == pytest.approx(math.pi / 6)
    resolve_generator_parameters("tine", {"speed": "3 rpm"}, problems)
    assert [p.path[-1] for p in problems] == ["speed"]


@pytest.mark.parametrize("name, values, named", [
    ("wide_blade", {"depth": 0.3, "bin_depth": 0.25}, ("depth", "bin_depth")),
    ("wide_blade", {"rake_angle": 0.0}, ("rake_angle",)),
    ("wide_blade", {"rake_angle": 180 * DEG}, ("rake_angle",)),
    ("wide_blade", {"rake_angle": 10 * DEG, "blade_length": 0.2, "depth": 0.1}, ("blade_length", "depth")),
    ("wide_blade", {"rake_angle": 5 * DEG, "thickness": 0.05, "blade_length": 0.5}, ("blade_length", "thickness")),
    ("tine", {"depth": 0.2, "bin_depth": 0.2}, ("depth", "bin_depth")),
    ("tine", {"rake_angle": 150 * DEG, "tip_length": 0.08, "shank_width": 0.02}, ("tip_length", "shank_width")),
    ("tine", {"tip_length": 0.5, "shank_height": 0.05}, ("tip_length", "shank_height")),
    ("mouldboard", {"length": 1.0, "curvature_radius": 0.2}, ("length", "curvature_radius")),
    ("mouldboard", {"share_length": 0.6, "length": 0.5}, ("share_length", "length")),
    ("mouldboard", {"share_angle": 90 * DEG}, ("share_angle",)),
    ("shoe_opener", {"front_radius": 0.3, "length": 0.2}, ("length", "front_radius")),
    ("shoe_opener", {"depth": 0.5}, ("depth", "bin_depth")),
    ("opener_section", {"depth": 0.15, "bin_depth": 0.15}, ("depth", "bin_depth")),
    ("opener_section", {"profile_height": 0.04, "depth": 0.05}, ("profile_height", "depth")),
    ("opener_section", {"included_angle": 0.0}, ("included_angle",)),
    ("opener_section", {"included_angle": 160 * DEG, "bin_length": 0.3}, ("bin_length", "included_angle")),
    ("opener_section", {"profile": "disc", "disc_radius": 0.2, "profile_height": 0.1, "depth": 0.05,
                        "bin_depth": 0.3, "bin_length": 1.0}, ("profile_height", "disc_radius")),
])
def test_impossible_tools_name_their_parameters(name, values, named):
    with pytest.raises(UserError) as error:
        generate_part(name, values)
    for parameter in named:
        assert parameter in error.value.message


def test_out_of_range_values_are_reported_by_name():
    with pytest.raises(UserError) as error:
        generate_part("wide_blade", {"rake_angle": 190 * DEG, "speed": 0.0, "tip_shape": "spade"})
    text = " ".join(error.value.problems)
    assert "rake_angle: must be at most 180 deg" in text and "speed: must be at least 0.01 m/s" in text
    assert "tip_shape" in text


@pytest.mark.parametrize("name", [*LONGITUDINAL, "opener_section"])
def test_dxf_round_trip_gives_the_tool_and_bin_bodies(name, tmp_path):
    part = generate_part(name, {"depth": 0.07} if name != "mouldboard" else {})
    path = export_dxf(part, tmp_path / f"{name}.dxf", units="mm", polylines=True)
    moving = Motion(velocity=(1.2, 0.0))
    bodies, report = import_dxf(path, {"tool": LayerSpec(motion=moving, body="tool"), "bin": LayerSpec(body="bin")})
    by_name = {b.name: b for b in bodies}
    assert set(by_name) == {"tool", "bin"} and by_name["tool"].motion == moving and by_name["bin"].motion.is_fixed
    for body in part.bodies:
        got = by_name[body.name].primitives
        assert len(got) == len(body.primitives)
        theirs = sorted(p for prim in got for e in prim.endpoints for p in e)
        mine = sorted(p for prim in body.primitives for e in prim.endpoints for p in e)
        assert theirs == pytest.approx(mine, abs=1e-9)
    [contour] = contours(by_name["tool"].primitives, 1e-9)
    assert contour.closed


def test_every_generator_is_documented_with_all_its_parameters():
    text = (ROOT / "docs" / "generators.md").read_text(encoding="utf-8")
    sections = re.split(r"^## ", text, flags=re.M)
    for name, generator in REGISTRY.items():
        mine = [s for s in sections if s.startswith(f"`{name}`")]
        assert len(mine) == 1, f"docs/generators.md has no section ## `{name}`"
        rows = set(re.findall(r"^\| `(\w+)` \|", mine[0], flags=re.M))
        assert rows == {p.name for p in generator.parameters}, name
        assert f"img/{name}.png" in mine[0] and (ROOT / "docs" / "img" / f"{name}.png").exists()


def test_a_drawn_tool_in_a_design_becomes_a_translating_body(tmp_path):
    """A DXF of a tool (here the generated one) in a design: its layers map to bodies, the tool layer with a
    translation at the forward speed."""
    from workbench.config import load_design

    export_dxf(generate_part("tine"), tmp_path / "tine.dxf", units="mm")
    (tmp_path / "tine.yaml").write_text("""
name: drawn_tine
part:
  dxf: tine.dxf
  layers:
    tool: {motion: translation, velocity: [7.2 km/h, 0 m/s]}
    bin: {motion: fixed}
  fill_region: [[1 mm, -199 mm], [999 mm, -199 mm], [999 mm, 0 mm], [1 mm, 0 mm]]
granular: {material: maize, shape: disk, size: {diameter: 6 mm}, count: 10}
run: {duration: 0.5 s}
analysis: {transient: 0.1 s}
""")
    design = load_design(tmp_path / "tine.yaml")
    layers = {name: LayerSpec(motion=spec.to_motion(), body=name) for name, spec in design.part.layers.items()}
    bodies, _ = import_dxf(tmp_path / "tine.dxf", layers)
    by_name = {b.name: b for b in bodies}
    assert by_name["tool"].motion == Motion(velocity=(2.0, 0.0)) and by_name["bin"].motion.is_fixed
    [contour] = contours(by_name["tool"].primitives, 1e-9)
    assert contour.closed
