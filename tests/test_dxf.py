"""DXF export and import: export, round trip, entity types, blocks, units (workbench.cad)."""
from __future__ import annotations

import math

import ezdxf
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from dxf_helpers import assert_same_bodies, new_doc, same, save
from workbench.cad import LayerSpec, export_dxf, import_dxf
from workbench.cad.curves import distance_to
from workbench.errors import UserError
from workbench.geometry.generators import REGISTRY, generate_part
from workbench.geometry.generators.base import DEG
from workbench.geometry.primitives import Arc, Motion, Segment


# ---------------------------------------------------------------- export
@pytest.mark.parametrize("name", list(REGISTRY))
@pytest.mark.parametrize("polylines", [False, True])
def test_export_is_audit_clean_with_layers_and_units(name, polylines, tmp_path):
    part = generate_part(name)
    path = export_dxf(part, tmp_path / f"{name}.dxf", units="mm", polylines=polylines)
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors and not auditor.fixes
    assert doc.header["$INSUNITS"] == 4
    assert {b.name for b in part.bodies} <= {layer.dxf.name for layer in doc.layers}
    kinds = {e.dxftype() for e in doc.modelspace()}
    assert kinds <= ({"LWPOLYLINE", "CIRCLE", "DIMENSION"} if polylines else {"LINE", "ARC", "CIRCLE", "DIMENSION"})
    # the main dimensions as DIMENSION entities, with the preview's texts, on their own layer
    dims = [e for e in doc.modelspace() if e.dxftype() == "DIMENSION"]
    assert sorted(e.dxf.text for e in dims) == sorted(note.label for note in part.annotations) and dims
    assert {e.dxf.layer for e in dims} == {"DIMENSIONS"}
    if name == "drum":
        assert "CIRCLE" in kinds


def test_export_scales_to_the_unit(tmp_path):
    part = generate_part("box", {"width": 0.254, "height": 0.1})
    doc = ezdxf.readfile(export_dxf(part, tmp_path / "box.dxf", units="in"))
    assert doc.header["$INSUNITS"] == 1
    xs = sorted(x for e in doc.modelspace().query("LINE") for x in (e.dxf.start.x, e.dxf.end.x))
    assert xs[0] == pytest.approx(-5.0) and xs[-1] == pytest.approx(5.0)
    # dimension texts 2.5 mm high in inches too
    dim = doc.modelspace().query("DIMENSION")[0]
    assert dim.override().get("dimtxt") == pytest.approx(2.5 / 25.4)
    with pytest.raises(UserError, match="unknown drawing unit"):
        export_dxf(part, tmp_path / "x.dxf", units="furlong")


# ---------------------------------------------------------------- round trip
PARAMS = {
    "cell_wheel": dict(wheel_diameter=st.floats(0.04, 0.12), cell_count=st.integers(3, 18),
                       cell_length=st.floats(0.006, 0.014), cell_depth=st.floats(0.004, 0.009),
                       cell_shape=st.sampled_from(["round", "semicircular", "rectangular"]),
                       guard_clearance=st.floats(0.0003, 0.002), discharge_angle=st.floats(-100 * DEG, -80 * DEG)),
    "inner_cell": dict(inner_diameter=st.floats(0.08, 0.2), cell_count=st.integers(3, 24),
                       cell_length=st.floats(0.006, 0.014), cell_depth=st.floats(0.003, 0.008),
                       cell_shape=st.sampled_from(["round", "semicircular", "rectangular"])),
    "hopper": dict(width=st.floats(0.05, 0.3), orifice_width=st.floats(0.005, 0.04),
                   wall_angle=st.floats(30 * DEG, 90 * DEG), height=st.floats(0.2, 0.5)),
    "drum": dict(diameter=st.floats(0.05, 0.5), lifter_count=st.integers(0, 8), lifter_height=st.floats(0.002, 0.02)),
    "box": dict(width=st.floats(0.01, 1.0), height=st.floats(0.01, 1.0)),
    "fluted_roller": dict(roller_diameter=st.floats(0.03, 0.08), flute_count=st.integers(4, 16),
                          flute_profile=st.sampled_from(["semicircular", "rectangular", "rounded"]),
                          flute_width=st.floats(0.004, 0.012), flute_depth=st.floats(0.002, 0.008),
                          tongue_gap=st.floats(0.003, 0.01)),
    "wide_blade": dict(rake_angle=st.floats(10 * DEG, 170 * DEG), depth=st.floats(0.02, 0.15),
                       tip_shape=st.sampled_from(["bevel", "square", "round"]), thickness=st.floats(0.003, 0.02)),
    "tine": dict(rake_angle=st.floats(10 * DEG, 120 * DEG), depth=st.floats(0.02, 0.15),
                 shank_width=st.floats(0.01, 0.05), tip_length=st.floats(0.01, 0.08)),
    "mouldboard": dict(share_angle=st.floats(10 * DEG, 45 * DEG), curvature_radius=st.floats(0.15, 0.6),
                       depth=st.floats(0.05, 0.25)),
    "shoe_opener": dict(front_radius=st.floats(0.01, 0.2), depth=st.floats(0.01, 0.12)),
    "opener_section": dict(profile=st.sampled_from(["wedge", "disc"]), included_angle=st.floats(5 * DEG, 90 * DEG),
                           disc_radius=st.floats(0.005, 0.04), depth=st.floats(0.01, 0.1)),
}


@pytest.mark.parametrize("name", list(REGISTRY))
def test_round_trip_returns_the_same_primitives(name, tmp_path_factory):
    folder = tmp_path_factory.mktemp(name)

    @settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
    @given(values=st.fixed_dictionaries(PARAMS[name]), polylines=st.booleans(),
           units=st.sampled_from(["mm", "m", "in"]))
    def check(values, polylines, units):
        try:
            part = generate_part(name, values)
        except UserError:
            assume(False)
        path = export_dxf(part, folder / "part.dxf", units=units, polylines=polylines)
        bodies, report = import_dxf(path)
        assert_same_bodies(part.bodies, bodies)
        assert not report.healed
        # only the dimensions are skipped, and they make no body
        assert [s.kind for s in report.ignored] == ["DIMENSION"] * len(part.annotations)
        assert {b.name for b in bodies} == {b.name for b in part.bodies}

    check()


def test_layer_map_gives_motion_material_and_names(tmp_path):
    part = generate_part("cell_wheel")
    path = export_dxf(part, tmp_path / "w.dxf")
    spin = Motion(center=(0.0, 0.0), omega=-3.0)
    bodies, report = import_dxf(path, {"WHEEL": (spin, "steel"), "hopper": LayerSpec(material="pla", body="bin")})
    assert [b.name for b in bodies] == ["wheel", "bin"]
    assert bodies[0].motion == spin and bodies[1].material == "pla" and bodies[1].motion.is_fixed
    assert {s.layer for s in report.ignored} == {"guard", "scraper", "tube", "DIMENSIONS"}
    assert all(s.reason == "layer not mapped in the design" for s in report.ignored)
    with pytest.raises(UserError, match="layer 'ROTOR'.*wheel"):
        import_dxf(path, {"ROTOR": spin})


# ---------------------------------------------------------------- entity types
def test_lines_arcs_circles_and_bulged_polylines(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    msp.add_line((0, 0), (10, 0), dxfattribs={"layer": "A"})
    msp.add_arc((0, 0), 5, 0, 90, dxfattribs={"layer": "A"})
    msp.add_circle((1, 2), 3, dxfattribs={"layer": "A"})
    # closed polyline: a 20 x 10 slot with two half-circle ends (bulge 1 = 180 deg CCW)
    msp.add_lwpolyline([(0, 0, 0), (20, 0, 1), (20, 10, 0), (0, 10, 1)], format="xyb", close=True,
                       dxfattribs={"layer": "SLOT"})
    poly = msp.add_polyline2d([(0, 0), (10, 0), (10, 10)], dxfattribs={"layer": "P2D"})
    poly.vertices[1].dxf.bulge = -1.0  # clockwise half circle from (10,0) to (10,10)
    bodies, report = import_dxf(save(doc, tmp_path))
    by = {b.name: b for b in bodies}
    a = by["A"].primitives
    assert same(a[0], Segment((0, 0), (0.01, 0)))
    assert same(a[1], Arc((0, 0), 0.005, 0, math.pi / 2))
    assert a[2].is_full_circle and a[2].center == pytest.approx((0.001, 0.002)) and a[2].radius == pytest.approx(0.003)
    slot = by["SLOT"].primitives
    arcs = [p for p in slot if isinstance(p, Arc)]
    assert len(slot) == 4 and len(arcs) == 2
    assert sorted(round(p.center[0], 12) for p in arcs) == [0.0, 0.02]
    assert all(p.radius == pytest.approx(0.005) and p.sweep == pytest.approx(math.pi) for p in arcs)
    right = next(p for p in arcs if p.center[0] > 0.01)
    assert right.point_at(right.start + right.sweep / 2) == pytest.approx((0.025, 0.005))  # bulges outward
    assert not [c for c in report.open_contours if c.layer == "SLOT"]
    p2d = [p for p in by["P2D"].primitives if isinstance(p, Arc)][0]
    assert p2d.center == pytest.approx((0.01, 0.005)) and p2d.sweep == pytest.approx(math.pi)
    assert p2d.point_at(p2d.start + p2d.sweep / 2) == pytest.approx((0.005, 0.005))  # CW: bulges to the left
    assert report.entities["SLOT"]["LWPOLYLINE"] == 1 and report.entities["P2D"]["POLYLINE"] == 1


def test_spline_and_ellipse_are_approximated_within_tolerance(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    fit = [(0, 0), (10, 8), (25, -4), (40, 6), (50, 0)]
    spline = msp.add_spline(fit, dxfattribs={"layer": "S"})
    ellipse = msp.add_ellipse((0, 0), major_axis=(30, 10), ratio=0.4, start_param=0.3, end_param=4.0,
                              dxfattribs={"layer": "E"})
    path = save(doc, tmp_path)
    for tolerance in (1e-4, 1e-6):
        bodies, report = import_dxf(path, curve_tolerance=tolerance)
        assert len(report.approximations) == 2
        for approx in report.approximations:
            assert 0 < approx.max_deviation <= tolerance
        by = {b.name: b.primitives for b in bodies}
        assert any(isinstance(p, Arc) for p in by["S"] + by["E"])
        curve = ezdxf.readfile(path).modelspace()
        tool = [e for e in curve if e.dxftype() == "SPLINE"][0].construction_tool()
        for k in range(101):  # independent check of the deviation on points the fitter never saw
            x, y = tool.point(tool.max_t * (k + 0.37) / 101.37).vec2
            assert min(distance_to(p, (x / 1000, y / 1000)) for p in by["S"]) <= 2 * tolerance
        construction = [e for e in curve if e.dxftype() == "ELLIPSE"][0].construction_tool()
        for v in construction.vertices([0.3 + 3.7 * (k + 0.5) / 100 for k in range(100)]):
            assert min(distance_to(p, (v.x / 1000, v.y / 1000)) for p in by["E"]) <= 2 * tolerance
    fine = len(import_dxf(path, curve_tolerance=1e-6)[1].approximations[0:1][0].__dict__)
    assert fine
    coarse_pieces = import_dxf(path, curve_tolerance=1e-4)[1].approximations[0].pieces
    fine_pieces = import_dxf(path, curve_tolerance=1e-6)[1].approximations[0].pieces
    assert fine_pieces > coarse_pieces
    assert spline.dxf.handle in {a.handle for a in report.approximations}
    assert ellipse.dxf.handle in {a.handle for a in report.approximations}
    assert "max deviation" in report.summary()


def cell_block(doc, name="CELL"):
    """A block with a half-circle pocket of radius 5 at (30, 0) and a line, all on layer 0."""
    block = doc.blocks.new(name)
    block.add_arc((30, 0), 5, 90, 270)
    block.add_line((30, 5), (40, 5))
    return block


def test_inserts_rotated_scaled_and_nested(tmp_path):
    doc = new_doc()
    cell_block(doc)
    outer = doc.blocks.new("PAIR")
    outer.add_blockref("CELL", (0, 0), dxfattribs={"rotation": 90})
    msp = doc.modelspace()
    msp.add_blockref("CELL", (100, 0), dxfattribs={"layer": "R", "rotation": 90, "xscale": 2, "yscale": 2})
    msp.add_blockref("PAIR", (0, 0), dxfattribs={"layer": "N", "rotation": 90})  # 90 + 90 = 180 deg
    bodies, report = import_dxf(save(doc, tmp_path))
    by = {b.name: b.primitives for b in bodies}
    arc = next(p for p in by["R"] if isinstance(p, Arc))
    # rotate (30, 0) by 90 deg, scale 2, move by (100, 0): centre (100, 60), radius 10
    assert arc.center == pytest.approx((0.1, 0.06)) and arc.radius == pytest.approx(0.01)
    assert arc.sweep == pytest.approx(math.pi)
    line = next(p for p in by["R"] if isinstance(p, Segment))
    assert same(line, Segment((0.09, 0.06), (0.09, 0.08)), 1e-12)
    nested = next(p for p in by["N"] if isinstance(p, Arc))
    assert nested.center == pytest.approx((-0.03, 0.0)) and nested.radius == pytest.approx(0.005)
    assert report.entities["R"]["ARC"] == 1 and report.entities["N"]["LINE"] == 1


def test_non_uniform_scale_turns_arcs_into_approximated_ellipses(tmp_path):
    doc = new_doc()
    block = doc.blocks.new("RING")
    block.add_circle((0, 0), 10)
    doc.modelspace().add_blockref("RING", (0, 0), dxfattribs={"layer": "OVAL", "xscale": 2, "yscale": 1})
    bodies, report = import_dxf(save(doc, tmp_path), curve_tolerance=1e-6)
    [body] = bodies
    assert report.approximations and report.max_deviation <= 1e-6
    for k in range(50):
        t = 2 * math.pi * (k + 0.3) / 50
        assert min(distance_to(p, (0.02 * math.cos(t), 0.01 * math.sin(t))) for p in body.primitives) < 2e-6
    assert not report.open_contours


def test_mirrored_insert_keeps_geometry(tmp_path):
    doc = new_doc()
    cell_block(doc)
    doc.modelspace().add_blockref("CELL", (0, 0), dxfattribs={"layer": "M", "xscale": -1})
    [body], _ = import_dxf(save(doc, tmp_path))
    arc = next(p for p in body.primitives if isinstance(p, Arc))
    assert arc.center == pytest.approx((-0.03, 0.0))
    # the pocket opens toward +x after the mirror: its middle is at (-25, 0)
    assert arc.point_at(arc.start + arc.sweep / 2) == pytest.approx((-0.025, 0.0), abs=1e-12)


# ---------------------------------------------------------------- units
def test_inch_drawing_is_read_in_metres(tmp_path):
    doc = new_doc(units=1)
    doc.modelspace().add_line((0, 0), (2, 0), dxfattribs={"layer": "W"})
    [body], report = import_dxf(save(doc, tmp_path))
    assert body.primitives[0].length == pytest.approx(0.0508)
    assert "in" in report.units and report.scale == 0.0254
    [body], _ = import_dxf(save(doc, tmp_path), units="mm")  # an explicit unit wins
    assert body.primitives[0].length == pytest.approx(0.002)


def test_unitless_drawing_needs_the_override(tmp_path):
    doc = new_doc(units=0)
    doc.modelspace().add_line((0, 0), (2, 0), dxfattribs={"layer": "W"})
    path = save(doc, tmp_path, "plain.dxf")
    with pytest.raises(UserError, match=r"plain\.dxf.*unitless.*part\.units"):
        import_dxf(path)
    [body], _ = import_dxf(path, units="cm")
    assert body.primitives[0].length == pytest.approx(0.02)
