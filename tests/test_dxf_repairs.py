"""DXF import of imperfect drawings: healed gaps, damaged and unreadable files, open contours, the sample
drawings in designs/cad, and large drawings (workbench.cad)."""
from __future__ import annotations

import math

import ezdxf
import pytest

from dxf_helpers import assert_same_bodies, new_doc, save
from workbench.cad import import_dxf
from workbench.errors import UserError
from workbench.geometry.generators import generate_part
from workbench.geometry.primitives import Motion


# ---------------------------------------------------------------- repairs and reports
def test_gaps_healed_open_contours_zero_length_and_ignored(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    msp.add_line((0, 0), (10, 0), dxfattribs={"layer": "W"})
    msp.add_line((10.0004, 0), (10, 10), dxfattribs={"layer": "W"})  # 0.4 um gap: healed
    msp.add_line((10, 10), (0, 10.01), dxfattribs={"layer": "W"})  # 10 um gap: stays open
    msp.add_line((0, 10.01), (0, 10.01), dxfattribs={"layer": "W"})  # zero length
    msp.add_text("label", dxfattribs={"layer": "W"})
    hatch = msp.add_hatch(dxfattribs={"layer": "W"})
    hatch.paths.add_polyline_path([(0, 0), (1, 0), (1, 1)])
    msp.add_linear_dim(base=(0, -5), p1=(0, 0), p2=(10, 0), dxfattribs={"layer": "DIM"}).render()
    bodies, report = import_dxf(save(doc, tmp_path), {"W": Motion()})
    [body] = bodies
    assert len(body.primitives) == 3
    assert [round(h.gap * 1e9) for h in report.healed] == [400]
    ends = body.primitives[0].b, body.primitives[1].a
    assert ends[0] == ends[1]
    assert len(report.open_contours) == 1
    assert {round(report.open_contours[0].start[1], 6), round(report.open_contours[0].end[1], 6)} == {0.0, 0.01001}
    assert len(report.dropped) == 1
    kinds = {s.kind: s.reason for s in report.ignored}
    assert "text" in kinds["TEXT"] and "outline" in kinds["HATCH"]
    assert kinds["DIMENSION"] == "layer not mapped in the design"
    text = report.summary()
    assert "1 endpoint gaps closed" in text and "open contour on layer W" in text and "ignored" in text


def test_damaged_file_is_recovered_and_reported(tmp_path):
    doc = new_doc()
    doc.modelspace().add_line((0, 0), (10, 0), dxfattribs={"layer": "W"})
    text = save(doc, tmp_path, "ok.dxf").read_text()
    entities = text.index("ENTITIES")
    endsec = text.index("ENDSEC", entities)
    damaged = tmp_path / "damaged.dxf"
    damaged.write_text(text[: endsec - 4] + text[endsec + 7:])  # ENTITIES section lost its ENDSEC
    with pytest.raises(ezdxf.DXFStructureError):
        ezdxf.readfile(damaged)
    [body], report = import_dxf(damaged)
    assert body.primitives[0].length == pytest.approx(0.01)
    assert report.recovered and report.fixes and "recover mode" in report.summary()


@pytest.mark.parametrize("content,expected", [
    (b"", "empty"),
    (bytes(range(256)) * 20, "not a readable DXF"),
    (b"hello, this is a text file\nnot a drawing\n", "not a readable DXF"),
])
def test_unreadable_files_raise_user_errors_naming_the_file(tmp_path, content, expected):
    path = tmp_path / "broken.dxf"
    path.write_bytes(content)
    with pytest.raises(UserError, match=expected) as error:
        import_dxf(path)
    assert "broken.dxf" in str(error.value)
    with pytest.raises(UserError, match="not found"):
        import_dxf(tmp_path / "missing.dxf")


def test_huge_coordinates_name_the_entity(tmp_path):
    doc = new_doc(units=6)  # metres
    line = doc.modelspace().add_line((0, 0), (250, 0), dxfattribs={"layer": "W"})
    with pytest.raises(UserError) as error:
        import_dxf(save(doc, tmp_path, "far.dxf"))
    message = str(error.value)
    assert "far.dxf" in message and line.dxf.handle in message and "layer W" in message and "units" in message


def test_mapped_layer_without_geometry_is_an_error(tmp_path):
    doc = new_doc()
    doc.layers.add("WHEEL")
    doc.modelspace().add_text("only text", dxfattribs={"layer": "WHEEL"})
    doc.modelspace().add_line((0, 0), (1, 0), dxfattribs={"layer": "HOPPER"})
    with pytest.raises(UserError, match="'WHEEL'.*no usable geometry.*HOPPER"):
        import_dxf(save(doc, tmp_path), {"WHEEL": Motion(omega=1.0), "HOPPER": Motion()})


# ---------------------------------------------------------------- sample drawings in designs/cad
SAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "designs"


@pytest.mark.parametrize("name,values,kind", [
    ("wheel_polyline", {"cell_depth": 0.008}, "LWPOLYLINE"),
    ("wheel_block", {"wheel_diameter": 0.064, "cell_count": 10, "cell_depth": 0.008}, "INSERT"),
    ("wheel_inches", {"wheel_diameter": 2.5 * 0.0254, "cell_count": 10, "cell_length": 0.0115,
                      "cell_depth": 0.008, "hopper_width": 3.5 * 0.0254}, "ARC"),
])
def test_sample_drawings_are_the_generated_meters(name, values, kind):
    import yaml

    design = yaml.safe_load((SAMPLES / f"{name}.yaml").read_text())
    path = SAMPLES / design["part"]["dxf"]
    doc = ezdxf.readfile(path)
    assert kind in {e.dxftype() for e in doc.modelspace().query("*[layer=='WHEEL']")}
    bodies, report = import_dxf(path, {layer: Motion() for layer in design["part"]["layers"]})
    part = generate_part("cell_wheel", values)
    wheel = next(b for b in bodies if b.name == "WHEEL")
    assert_same_bodies([type(part.bodies[0])("WHEEL", part.body("wheel").primitives)], [wheel])
    assert not [c for c in report.open_contours if c.layer == "WHEEL"]
    hopper = next(b for b in bodies if b.name == "HOPPER")
    assert len(hopper.primitives) == len(part.body("hopper").primitives) + 1  # with the scraper
    if name == "wheel_inches":
        assert doc.header["$INSUNITS"] == 1


# ---------------------------------------------------------------- open contours (gaps)
def test_open_contour_names_the_layer_and_the_gap(tmp_path):
    """A box drawn as one polyline with a 10 mm gap in its floor: warned in the report and, through the
    scene, in the run log, with the layer, the place and the size of the gap."""
    from workbench.config import validate_design
    from workbench.scene import build_scene

    doc = new_doc()
    doc.modelspace().add_lwpolyline([(5, 0), (20, 0), (20, 40), (-20, 40), (-20, 0), (-5, 0)],
                                    dxfattribs={"layer": "BOX"})
    path = save(doc, tmp_path, "gap.dxf")
    _, report = import_dxf(path)
    [contour] = report.open_contours
    assert contour.layer == "BOX" and contour.gap == pytest.approx(0.010)
    text = report.summary()
    assert "open contour on layer BOX" in text and "a 10 mm gap at (0.000, 0.000) mm" in text
    design = validate_design({
        "name": "gap", "part": {"dxf": "gap.dxf", "layers": {"BOX": {"motion": "fixed"}},
                                "fill_region": [["-15 mm", "5 mm"], ["15 mm", "5 mm"], ["15 mm", "35 mm"],
                                                ["-15 mm", "35 mm"]]},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"}, "count": 5}},
        source_path=tmp_path / "gap.yaml")
    _, info = build_scene(design)
    [warning] = info.import_warnings
    assert "gap.dxf" in warning and "layer BOX" in warning and "10 mm gap at (0.000, 0.000) mm" in warning


def test_gap_between_two_layers_is_measured_across_them(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    msp.add_lwpolyline([(-6, 0), (-20, 0), (-20, 40)], dxfattribs={"layer": "LEFT"})
    msp.add_lwpolyline([(6, 0), (20, 0), (20, 40)], dxfattribs={"layer": "RIGHT"})
    _, report = import_dxf(save(doc, tmp_path))
    assert sorted(c.layer for c in report.open_contours) == ["LEFT", "RIGHT"]
    assert [round(c.gap * 1000, 6) for c in report.open_contours] == [12.0, 12.0]


@pytest.mark.parametrize("at_joints", [True, False])
def test_closed_shell_split_by_lifters_is_not_open(tmp_path, at_joints):
    """A drum drawn as an ELLIPSE with four LINE lifters touching it (at the joints of its approximation,
    or along its pieces): one closed shell, lifters hanging from it, no open contour."""
    doc = new_doc()
    msp = doc.modelspace()
    msp.add_ellipse((0, 0), major_axis=(60, 0), ratio=0.8, dxfattribs={"layer": "DRUM"})
    for k in range(4):
        t = k * math.pi / 2 + (0.0 if at_joints else 0.3)  # the ellipse's parameter at the lifter
        x, y = 60 * math.cos(t), 48 * math.sin(t)
        msp.add_line((x, y), (0.8 * x, 0.8 * y), dxfattribs={"layer": "DRUM"})
    _, report = import_dxf(save(doc, tmp_path))
    assert report.open_contours == []
    assert "open contour" not in report.summary()


def test_sample_meters_have_no_open_contours():
    """Their layers meet each other (the hopper on the guard, the tube under it): no gap is reported."""
    from pathlib import Path

    for name in ("wheel_block", "wheel_polyline"):
        _, report = import_dxf(Path(__file__).resolve().parents[1] / "designs" / "cad" / f"{name}.dxf", units="mm")
        assert report.open_contours == [], name


def test_a_20k_segment_polyline_reaches_the_scene_in_bounded_time(tmp_path):
    """The DXF -> scene path stays near-linear in the number of segments (no pair-by-pair step)."""
    import time

    import numpy as np

    from workbench.config import validate_design
    from workbench.scene import build_scene, engine_config

    n = 20000
    doc = new_doc()
    angle = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    doc.modelspace().add_lwpolyline([(60 * math.cos(a), 60 * math.sin(a)) for a in angle], close=True,
                                    dxfattribs={"layer": "DRUM"})
    save(doc, tmp_path, "drum.dxf")
    design = validate_design({
        "name": "drum", "part": {"dxf": "drum.dxf", "layers": {"DRUM": {"motion": "fixed"}},
                                 "fill_region": [["-20 mm", "-20 mm"], ["20 mm", "-20 mm"], ["20 mm", "0 mm"],
                                                 ["-20 mm", "0 mm"]]},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "6 mm"}, "count": 10}},
        source_path=tmp_path / "drum.yaml")
    started = time.perf_counter()
    scene, info = build_scene(design)
    config = engine_config(design, scene)
    assert time.perf_counter() - started < 60.0
    assert scene.n_primitives == n and info.import_warnings == []
    # a point on the wall has every segment within a seed radius + skin of it in reach: ~ 2 * 4.8 mm / 19 um
    assert config.wall_neighbors >= 2 * 0.0048 / (2 * math.pi * 0.06 / n)


def test_bulk_endpoint_clusters_are_the_sequential_ones():
    """EndpointIndex.add_many gives the clusters of adding each point in turn: the same founders, the same
    nearest founder for every joiner, equal distances resolved alike."""
    import numpy as np

    from workbench.geometry.checks import EndpointIndex

    tol = 2.0 ** -10
    rng = np.random.default_rng(5)
    centres = rng.uniform(-0.2, 0.2, (300, 2))
    points = [tuple((c + rng.uniform(-1.2 * tol, 1.2 * tol, 2)).tolist()) for c in centres for _ in range(4)]
    points += [tuple(c.tolist()) for c in centres[:50]] * 2  # exact duplicates
    # two founders 1.5 tol apart and points exactly halfway between them (equal distances), across cell edges
    for x, y in [(0.3, 0.3), (0.3 + tol / 2, -0.3), (-0.3 - tol / 3, 0.3 + tol)]:
        points += [(x - 0.75 * tol, y), (x + 0.75 * tol, y), (x, y - 0.75 * tol), (x, y), (x, y + 0.75 * tol)]
    points += [(0.5, 0.5), (0.5 + tol, 0.5), (0.5 + 2 * tol, 0.5)]  # exactly at the tolerance
    order = rng.permutation(len(points))
    for pts in (points, [points[k] for k in order]):
        one = EndpointIndex(tol)
        expected = [one.add(p) for p in pts]
        bulk = EndpointIndex(tol)
        assert bulk.add_many(pts) == expected
        assert bulk.points == one.points and bulk.grid == one.grid
        assert bulk.add((0.3, 0.3)) == one.add((0.3, 0.3))
    assert len(set(expected)) < 0.7 * len(points)  # many points joined a cluster


def test_a_50k_segment_drum_imports_and_fills_in_seconds(tmp_path):
    """Import (heal, contours), scene and fill of 400 seeds clear of 50 000 wall segments: each wall step
    looks only at the walls near a point or an end (measuring every site against every segment, as a
    plain fill would, takes ~10^8 distance pairs here)."""
    import time

    import numpy as np

    from workbench.config import validate_design
    from workbench.scene import build_scene

    n = 50000
    doc = new_doc()
    angle = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    radius = 60 * (1 + 0.01 * np.sin(7 * angle))
    drum = doc.modelspace().add_lwpolyline([], close=True, dxfattribs={"layer": "DRUM"})
    zero = np.zeros(n)  # set at once: adding 50 000 points one by one takes ezdxf minutes
    drum.lwpoints.set(np.column_stack([radius * np.cos(angle), radius * np.sin(angle), zero, zero, zero]))
    save(doc, tmp_path, "drum.dxf")
    design = validate_design({
        "name": "drum", "part": {"dxf": "drum.dxf", "layers": {"DRUM": {"motion": "fixed"}},
                                 "fill_region": [["-45 mm", "-35 mm"], ["45 mm", "-35 mm"], ["45 mm", "20 mm"],
                                                 ["-45 mm", "20 mm"]]},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "3 mm"}, "count": 400}},
        source_path=tmp_path / "drum.yaml")
    started = time.perf_counter()
    scene, info = build_scene(design)
    took = time.perf_counter() - started
    assert scene.n_primitives == n and info.import_warnings == [] and scene.n_particles == 400
    assert took < 15.0, f"{took:.1f} s"
