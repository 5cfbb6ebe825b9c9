"""Soil lab tests (workbench.lab, `workbench lab`): bad lab files exit 2 naming the key; the shear box holds
its normal stress and shears; the Brazilian disc splits with broken bonds."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from workbench.cli import main

REPO = Path(__file__).resolve().parents[1]
SHEAR = REPO / "designs" / "soil" / "shear_box.yaml"
BRAZILIAN = REPO / "designs" / "soil" / "brazilian.yaml"


def _write(tmp_path: Path, base: Path, **changes) -> Path:
    data = yaml.safe_load(base.read_text())
    for key, value in changes.items():
        node = data
        parts = key.split("__")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("base, changes, fragments", [
    (SHEAR, {"normal_stresses": ["10 kPa", "0 kPa"]}, ["normal_stresses[1]", "must be positive"]),
    (SHEAR, {"normal_stresses": ["-5 kPa"]}, ["normal_stresses[0]", "must be positive"]),
    (SHEAR, {"normal_stresses": "10 kPa"}, ["normal_stresses", "a list"]),
    (SHEAR, {"normal_stresses": ["10 mm"]}, ["normal_stresses[0]", "pressure"]),
    (SHEAR, {"overrides": {"adhesion_ratio": -0.5}}, ["adhesion_ratio"]),
    (SHEAR, {"box__fill_height": "20 mm"}, ["box.fill_height", "lower half"]),
    (SHEAR, {"shear_displacement": "150 mm"}, ["shear_displacement", "30 %"]),
    (SHEAR, {"shear_speed": "0 mm/s"}, ["shear_speed", "greater than"]),
    (SHEAR, {"normal_stress": "10 kPa"}, ["unknown key", "normal_stress", "normal_stresses"]),
    (SHEAR, {"test": "triaxial"}, ["test:", "shear_box, brazilian"]),
    (BRAZILIAN, {"bonds__normal_stiffness": "5 kPa"}, ["bonds.normal_stiffness"]),
    (BRAZILIAN, {"bonds__tensile_strength": {"mean": "40 kPa", "sd": "80 kPa"}},
     ["bonds.tensile_strength", "sd must not exceed the mean"]),
    (BRAZILIAN, {"bonds__radius_multiplier": 2}, ["bonds.radius_multiplier"]),
    (BRAZILIAN, {"specimen_diameter": "30 mm"}, ["specimen_diameter", "8 disk diameters"]),
])
def test_a_bad_lab_file_exits_2_naming_the_key(tmp_path, capsys, base, changes, fragments):
    path = _write(tmp_path, base, **changes)
    code = main(["lab", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and str(path) in err
    for fragment in fragments:
        assert fragment in err


def test_a_set_override_reaches_the_lab_file(tmp_path, capsys):
    code = main(["lab", str(SHEAR), "--set", "normal_stresses=[5 kPa, -1 kPa]", "--out", str(tmp_path), "-q"])
    assert code == 2 and "normal_stresses[1]" in capsys.readouterr().err


@pytest.mark.heavy
def test_the_shear_box_holds_its_normal_stress_and_shears(tmp_path):
    """One short test: the cap's dead weight is held on the shear plane within 15 %, the shear stress rises
    to a peak below the normal stress (a frictional soil, tan phi < 1), and the outputs are written."""
    code = main(["lab", str(SHEAR), "--set", "normal_stresses=[10 kPa]", "--set", "shear_displacement=8 mm",
                 "--set", "samples=24", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    test = metrics["tests"][0]
    assert abs(test["normal_stress_error"]) < 0.15
    assert 0.2 * test["normal_stress"] < test["peak_shear_stress"] < test["normal_stress"]
    assert "peak_friction_angle" not in metrics  # one normal stress: no envelope
    assert (tmp_path / "shear_box.png").is_file() and len((tmp_path / "series.csv").read_text().splitlines()) == 1 + 24


@pytest.mark.heavy
def test_the_brazilian_disc_splits_at_two_f_over_pi_d_t(tmp_path):
    code = main(["lab", str(BRAZILIAN), "--set", "specimen_diameter=64 mm", "--set", "platen_speed=10 mm/s",
                 "--out", str(tmp_path), "--quiet"])
    assert code == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["split"] and m["bonds_broken"] > 0 and m["bonds_made"] > 100
    assert m["tensile_strength"] == pytest.approx(2 * m["peak_force"] / (3.141592653589793 * 0.064 * 0.008))
    assert m["bonds_broken"] == sum(v for k, v in m.items() if k.startswith("bonds_broken_"))


def _spec(**changes):
    from dataclasses import replace

    from workbench.lab.shear_box import read_spec

    return replace(read_spec(yaml.safe_load(SHEAR.read_text()), str(SHEAR)), **changes)


def test_the_box_scene_has_fixed_and_moving_halves_with_lips_and_a_heavy_cap():
    import numpy as np

    from workbench.lab.shear_box import G, cap_load, build_scene

    spec = _spec()
    position = np.array([[0.05, -0.02], [0.10, 0.01], [0.15, 0.02]])
    radius = np.full(3, 0.004)
    cap_mass, t = cap_load(spec, 10e3, position, radius)
    soil_above = 2 * 4 / 3 * np.pi * 0.004**3 * 2600.0
    assert t == pytest.approx(0.008) and (cap_mass + soil_above) * G == pytest.approx(10e3 * spec.length * t)
    scene = build_scene(spec, position, radius, cap=(0.05, 0.001), cap_mass=cap_mass, moving=True)
    assert scene.body_names == ["lower", "upper"] and scene.n_particles == 4
    assert scene.body_motion[0].tolist() == [0.0] * 10 and scene.body_motion[1, 4] == spec.shear_speed
    lower = scene.prim_data[scene.prim_body == 0]
    upper = scene.prim_data[scene.prim_body == 1]
    assert [spec.length, 0.0, spec.length + spec.lip, 0.0, 0.0] in lower.tolist()  # lip right of the lower half
    assert [-spec.lip, 0.0, 0.0, 0.0, 0.0] in upper.tolist()  # lip left of the upper half
    assert scene.mass[3] == cap_mass and scene.inertia[3] > 100 * cap_mass * spec.length**2 / 12  # no tilting
    cap = scene.pebble_owner == 3
    assert scene.pebble_radius[cap].min() == 0.001
    xs = scene.pebble_offset[cap, 0] + scene.position[3, 0]
    assert xs.min() - 0.001 > 0 and xs.max() + 0.001 < spec.length  # inside the box
    walls, cap_material = scene.materials[1], scene.materials[2]
    assert walls.friction == 0.0 and scene.pairs[(0, 1)].friction == 0.0  # smooth box walls
    assert scene.pairs[(0, 2)].friction == scene.pairs[(0, 0)].friction > 0  # the cap grips like the soil
    assert cap_material.name == "cap" and scene.material[3] == 2
    with pytest.raises(Exception, match="below what the soil above the shear plane weighs"):
        cap_load(spec, 1.0, position, radius)
