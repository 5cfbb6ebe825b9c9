"""Soil bins (workbench.soil_bin): design hook and its bad input, the cache key, the density measure, a bin
file of another design, and (heavy) settling, the cache reused by a tool variant, a target density, a short
run of a soil design."""
import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from workbench.config import load_design, validate_design
from workbench.errors import UserError
from workbench.scene import part_for_design, build_scene
from workbench import soil_bin

DESIGNS = Path(__file__).resolve().parent.parent / "designs" / "soil"
SOIL_DESIGNS = ["wide_blade.yaml", "tine_opener.yaml", "opener_cross_section.yaml"]
SMALL_BIN = ["part.parameters.bin_length=150mm", "part.parameters.bin_depth=80mm", "part.parameters.depth=30mm",
             "part.parameters.blade_length=80mm"]  # about 200 disks of 8 mm


def _wide_blade_data() -> dict:
    return yaml.safe_load((DESIGNS / "wide_blade.yaml").read_text())


def _problems(data: dict) -> str:
    with pytest.raises(UserError) as error:
        validate_design(data, source_path=DESIGNS / "wide_blade.yaml")
    return str(error.value) + " ".join(error.value.problems)


@pytest.mark.parametrize("name", SOIL_DESIGNS)
def test_soil_design_loads_validates_and_names_its_bin(name):
    design = load_design(DESIGNS / name)
    assert design.granular.soil_bin is not None and design.granular.material in (
        "sandy_loam", "clay_loam_dry", "clay_loam_moist")
    part, _ = part_for_design(design)
    box = soil_bin.bin_box(design, part)
    v = design.part.parameters
    assert box.x1 - box.x0 == pytest.approx(v["bin_length"])
    assert box.surface - box.floor == pytest.approx(v["bin_depth"])
    assert box.surface == pytest.approx(0.0)
    tool = next(b for b in part.bodies if b.name == "tool")
    assert tool.material == "steel_65mn"


def test_negative_size_names_the_key():
    data = _wide_blade_data()
    del data["granular"]["size"]
    data["granular"]["soil_bin"].update(sizes=["6 mm", "-8 mm"], fractions=[0.5, 0.5])
    text = _problems(data)
    assert "granular.soil_bin.sizes[1]" in text and "greater than 0" in text


@pytest.mark.parametrize("change, key, words", [
    ({"fractions": [0.5, 0.4]}, "granular.soil_bin.fractions", "add up to 1"),
    ({"fractions": [1.0]}, "granular.soil_bin.fractions", "one share per size"),
])
def test_fractions_must_match_the_sizes(change, key, words):
    data = _wide_blade_data()
    del data["granular"]["size"]
    data["granular"]["soil_bin"].update(sizes=["6 mm", "9 mm"], **change)
    text = _problems(data)
    assert key in text and words in text


def test_sizes_in_two_places_or_none_are_refused():
    data = _wide_blade_data()
    data["granular"]["soil_bin"]["sizes"] = ["8 mm"]
    assert "not both" in _problems(data)
    data = _wide_blade_data()
    del data["granular"]["size"]
    assert "granular.size" in _problems(data) and "soil_bin.sizes" in _problems(data)


def test_soil_bin_with_a_count_is_refused():
    data = _wide_blade_data()
    data["granular"]["count"] = 100
    assert "give only one of count and soil_bin" in _problems(data)


def test_density_above_any_disk_packing_is_refused_before_settling(tmp_path, monkeypatch):
    monkeypatch.setattr(soil_bin, "_settle", lambda *a: pytest.fail("settled an unreachable target"))
    design = load_design(DESIGNS / "wide_blade.yaml", ["granular.soil_bin.bulk_density=2500 kg/m^3",
                                                       f"granular.soil_bin.cache={tmp_path}"])
    with pytest.raises(UserError) as error:
        build_scene(design)
    text = str(error.value)
    assert "granular.soil_bin.bulk_density 2500" in text and "Lower bulk_density" in text
    assert not list(tmp_path.iterdir())


def test_unreachable_density_exits_2_from_the_command_line(tmp_path):
    result = subprocess.run([sys.executable, "-m", "workbench.cli", "run", str(DESIGNS / "wide_blade.yaml"),
                             "--out", str(tmp_path), "--no-video", "--quiet", "--set",
                             "granular.soil_bin.bulk_density=2500 kg/m^3", "--set",
                             f"granular.soil_bin.cache={tmp_path / 'bins'}"],
                            capture_output=True, text=True, cwd=Path(__file__).resolve().parent.parent)
    assert result.returncode == 2, result.stderr
    assert "bulk_density" in result.stderr and "Traceback" not in result.stderr


def _key(overrides: list[str]) -> str:
    design = load_design(DESIGNS / "wide_blade.yaml", overrides)
    part, _ = part_for_design(design)
    return soil_bin.bin_key(soil_bin.bin_record(design, soil_bin.bin_box(design, part)))


def test_key_ignores_the_tool_and_follows_bin_soil_law_and_seed():
    base = _key([])
    assert _key(["part.parameters.rake_angle=60deg", "part.parameters.depth=70mm", "part.parameters.speed=1m/s",
                 "part.parameters.wall_height=60mm", "run.duration=3s"]) == base
    for change in (["part.parameters.bin_length=700mm"], ["granular.material=clay_loam_dry"],
                   ["granular.overrides.friction=0.3"], ["granular.size.std=0.4mm"], ["run.contact.normal=hertz"],
                   ["run.contact.rolling=none"], ["run.random_seed=2"], ["granular.soil_bin.bulk_density=2140kg/m^3"],
                   ["part.bodies.bin.material=steel_65mn"]):
        assert _key(change) != base, change


def test_solid_fraction_of_a_hexagonal_packing_and_of_one_disk():
    r, rows = 0.001, 60
    xs, ys = np.meshgrid(np.arange(rows) * 2 * r, np.arange(rows) * math.sqrt(3) * r)
    xs = xs + r * (np.arange(rows)[:, None] % 2)
    position = np.column_stack([xs.ravel(), ys.ravel()])
    fraction = soil_bin.solid_fraction(position, np.full(len(position), r), (0.0, 0.0, 0.1, 0.1), 0.02)
    assert fraction == pytest.approx(math.pi / (2 * math.sqrt(3)), rel=5e-3)
    one = soil_bin.solid_fraction(np.array([[0.5, 0.5]]), np.array([0.1]), (0.0, 0.0, 1.0, 1.0), 0.1)
    assert one == pytest.approx(math.pi * 0.01 / 0.64, rel=1e-3)


def _fake_bin(design, path: Path) -> Path:
    """A soil bin state file of ``design`` (a lattice of its bed, no settling)."""
    part, _ = part_for_design(design)
    box = soil_bin.bin_box(design, part)
    record = soil_bin.bin_record(design, box)
    xs = np.arange(box.x0 + 0.006, box.x1 - 0.006, 0.0085)
    ys = np.arange(box.floor + 0.005, box.surface - 0.004, 0.0085)
    position = np.array([(x, y) for y in ys for x in xs])
    n = len(position)
    np.savez(path, position=position, radius=np.full(n, 0.004), velocity=np.zeros((n, 2)),
             angular_velocity=np.zeros(n), angle=np.zeros(n), alive=np.ones(n, bool),
             soil_bin=np.frombuffer(json.dumps(dict(record, key=soil_bin.bin_key(record))).encode(), np.uint8))
    return path


def _with_state(path: Path, overrides: list[str], folder: Path) -> Path:
    data = copy.deepcopy(_wide_blade_data())
    del data["granular"]["soil_bin"]
    data["granular"]["initial_state"] = str(path)
    target = folder / "with_state.yaml"
    target.write_text(yaml.safe_dump(data))
    return target


def test_bin_file_of_its_own_design_is_accepted_and_of_another_refused(tmp_path):
    design = load_design(DESIGNS / "wide_blade.yaml")
    state = _fake_bin(design, tmp_path / "bin.npz")
    own = load_design(_with_state(state, [], tmp_path))
    scene, _ = build_scene(own)
    assert scene.n_particles > 100
    for change, words in ((["part.parameters.bin_length=700mm"], "bin x1"),
                          (["granular.material=clay_loam_dry"], "soil: file 'sandy_loam', design 'clay_loam_dry'")):
        other = load_design(_with_state(state, [], tmp_path), change)
        with pytest.raises(UserError) as error:
            build_scene(other)
        text = str(error.value) + " ".join(error.value.problems)
        assert "settled for another design" in text and words in text and str(state) in text


def test_bin_file_of_another_design_exits_2(tmp_path):
    design = load_design(DESIGNS / "wide_blade.yaml")
    state = _fake_bin(design, tmp_path / "bin.npz")
    result = subprocess.run([sys.executable, "-m", "workbench.cli", "run", str(_with_state(state, [], tmp_path)),
                             "--out", str(tmp_path), "--no-video", "--quiet", "--set",
                             "part.parameters.bin_length=700mm"],
                            capture_output=True, text=True, cwd=Path(__file__).resolve().parent.parent)
    assert result.returncode == 2, result.stderr
    assert "settled for another design" in result.stderr


# ------------------------------------------------------------------------------------------ heavy
@pytest.fixture(scope="module")
def bins(tmp_path_factory):
    return tmp_path_factory.mktemp("soil_bins")


@pytest.mark.heavy
def test_a_tool_variant_reuses_the_settled_bin(bins, monkeypatch, capsys):
    calls = []
    settle = soil_bin._settle
    monkeypatch.setattr(soil_bin, "_settle", lambda *a: calls.append(a[2]) or settle(*a))
    common = SMALL_BIN + [f"granular.soil_bin.cache={bins}"]
    first, _ = build_scene(load_design(DESIGNS / "wide_blade.yaml", common + ["part.parameters.rake_angle=45deg"]))
    assert calls and "soil bin: settling" in capsys.readouterr().err
    settled = len(calls)
    second, _ = build_scene(load_design(DESIGNS / "wide_blade.yaml", common + ["part.parameters.rake_angle=70deg"]))
    assert len(calls) == settled  # no settling the second time
    assert "soil bin: reusing" in capsys.readouterr().err
    n = first.n_particles
    assert second.n_particles == n and np.array_equal(first.position, second.position)
    assert np.array_equal(first.pebble_radius, second.pebble_radius)
    assert not np.array_equal(first.prim_data, second.prim_data)  # the tools differ
    meta = soil_bin.bin_metadata(next(bins.glob("*.npz")))
    assert meta["bulk_density"] == 2150.0 and meta["tolerance"] == 20.0  # the target, as the design gives it
    reached = meta["bed"]["bulk_density"]
    assert abs(reached - 2150.0) <= 20.0 and reached == meta["trials"][-1]["bulk_density"]
    assert meta["bed"]["particles"] == n
    # every disk in the bin, at rest, none above the surface by more than its radius
    assert np.all(first.position[:, 1] <= 1e-3 + first.pebble_radius)
    assert np.all((first.position[:, 0] > 0) & (first.position[:, 0] < 0.15))


@pytest.mark.heavy
def test_a_short_run_of_a_soil_design(bins, tmp_path):
    from workbench.run import run_design

    design = load_design(DESIGNS / "wide_blade.yaml", SMALL_BIN + [f"granular.soil_bin.cache={bins}",
                                                                    "run.duration=0.1s", "analysis.transient=0s"])
    result = run_design(design, tmp_path / "run", video=False, quiet=True)
    assert result.metrics["steps"] > 0 and result.metrics["seeds"] > 100 and result.metrics["removed"] == 0


def _fake_run(design, rows, before, after, radius, mass):
    from types import SimpleNamespace

    part, _ = part_for_design(design)
    state = {"alive": np.ones(len(radius), bool), "radius": radius, "position": after}
    info = SimpleNamespace(part=part, seed_material=SimpleNamespace(density=2600.0))
    return SimpleNamespace(design=design, info=info, engine=SimpleNamespace(state=lambda: state),
                           scene=SimpleNamespace(position=before, mass=mass), sensors=SimpleNamespace(rows=rows))


def test_tillage_metrics_draft_from_the_tool_power_and_a_furrow():
    from workbench.analysis.tillage_metrics import tillage_metrics

    design = load_design(DESIGNS / "wide_blade.yaml", ["analysis.transient=0.1s"])
    radius = np.full(4, 0.004)
    mass = np.full(4, 2600.0 * math.pi / 6 * 0.008 ** 3)  # spheres of 8 mm: slice 8 mm deep
    before = np.array([[0.1, -0.05], [0.2, -0.05], [0.3, -0.05], [0.4, -0.05]])
    after = before + [[0.0, 0.0], [0.05, 0.02], [0.0, 0.0], [0.0, 0.0]]
    # 5 W delivered by the tool at 0.5 m/s after the transient: 10 N on the 8 mm slice; 50 W before it
    rows = [{"time": 0.05 * k, "tool.power": 50.0 if k <= 2 else 5.0} for k in range(1, 11)]
    out, _ = tillage_metrics(_fake_run(design, rows, before, after, radius, mass))
    assert out["slice_thickness"] == pytest.approx(0.008)
    assert out["draft_per_m"] == pytest.approx(10.0 / 0.008) and out["draft_per_m_sd"] == pytest.approx(0.0, abs=1e-9)
    assert out["draft"] == pytest.approx(10.0 / 0.008 * 0.3) and out["draft_power"] == pytest.approx(out["draft"] * 0.5)
    assert out["window_start"] == pytest.approx(0.1) and out["specific_draft"] == pytest.approx(10.0 / 0.008 / 0.05)
    assert out["disturbed_particles"] == 1
    transverse = load_design(DESIGNS / "opener_cross_section.yaml")
    xs = np.arange(-0.146, 0.15, 0.008)
    bed = np.array([(x, y) for x in xs for y in (-0.012, -0.004)])
    dug = bed.copy()
    dug[np.abs(dug[:, 0]) < 0.03, 1] -= 0.02  # a 60 mm wide, 20 mm deep furrow
    out, _ = tillage_metrics(_fake_run(transverse, [], bed, dug, np.full(len(bed), 0.004), np.ones(len(bed))))
    assert "draft" not in out
    assert out["furrow_depth"] == pytest.approx(0.02, abs=1e-3) and 0.05 < out["top_width"] < 0.08


def test_runs_started_together_settle_the_bin_once(tmp_path, monkeypatch):
    import threading
    import time

    calls = []

    def slow_settle(design, box, scale):  # a stand-in bed: what matters is who settles it
        calls.append(scale)
        time.sleep(0.5)
        return (np.array([[0.05, -0.05]]), np.array([0.004]),
                {"bulk_density": 2150.0, "solid_fraction": 0.83, "particles": 1, "friction_scale": scale,
                 "particle_density": 2600.0})

    monkeypatch.setattr(soil_bin, "_settle", slow_settle)
    design = load_design(DESIGNS / "wide_blade.yaml", [f"granular.soil_bin.cache={tmp_path}"])
    part, _ = part_for_design(design)
    paths = []
    workers = [threading.Thread(target=lambda: paths.append(soil_bin.prepare_bin(design, part))) for _ in range(3)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert calls == [1.0] and len(paths) == 3 and len(set(paths)) == 1 and paths[0].is_file()
