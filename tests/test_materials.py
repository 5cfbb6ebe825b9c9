"""Material library: values, sources, overrides, pair tables and library validation."""
import math

import pytest

from kernels.scene import MaterialSpec, PairSpec
from workbench.errors import UserError
from workbench.materials import (
    LIBRARY_FILE, _validate_library, get_material, material_info, material_names, pair_spec,
)

SEEDS = ["maize", "soybean", "wheat", "rice"]
FERTILISERS = ["urea", "npk_compound", "potassium_chloride"]  # granular materials too; tested in test_fluted.py
WALLS = ["steel", "abs", "rubber"]
SOILS = ["sandy_loam", "clay_loam_dry", "clay_loam_moist"]  # and the wall steel_65mn: tested in test_soil_materials.py


def test_library_lists_seeds_then_walls():
    assert material_names() == SEEDS + FERTILISERS + SOILS + ["steel", "steel_65mn", "abs", "rubber"]


@pytest.mark.parametrize("name, low, high", [("maize", 1190, 1260), ("soybean", 1150, 1260),
                                              ("wheat", 1340, 1410), ("rice", 1190, 1360),
                                              ("steel", 7800, 7900), ("abs", 1000, 1100), ("rubber", 1000, 1200)])
def test_densities_are_in_the_published_ranges(name, low, high):
    spec = get_material(name)
    assert isinstance(spec, MaterialSpec) and spec.name == name
    assert low <= spec.density <= high


def test_wall_elastic_constants():
    steel, abs_, rubber = (get_material(n) for n in WALLS)
    assert steel.youngs_modulus == pytest.approx(2e11) and steel.poisson_ratio == pytest.approx(0.3)
    assert abs_.youngs_modulus == pytest.approx(2.2e9)
    assert rubber.youngs_modulus == pytest.approx(5e6)
    assert all(math.isinf(get_material(n).damage_force) for n in WALLS)


@pytest.mark.parametrize("name", SEEDS + WALLS)
def test_every_material_is_sourced_and_practical(name):
    spec = get_material(name)
    info = material_info(name)
    assert {"density", "youngs_modulus"} <= set(info["source"])
    assert 1e4 <= spec.stiffness <= 5e4
    assert 0 < spec.restitution <= 1 and spec.friction >= 0 and spec.rolling_friction >= 0


@pytest.mark.parametrize("name", SEEDS)
def test_seed_working_modulus_is_reduced_from_literature_and_dt_is_practical(name):
    spec = get_material(name)
    info = material_info(name)
    assert math.isfinite(spec.damage_force) and info["damage_energy"] > 0
    assert info["literature"]["youngs_modulus"] > spec.youngs_modulus
    kernel_mass = spec.density * 4 / 3 * math.pi * 0.004**3  # a 8 mm kernel
    collision_time = math.pi * math.sqrt(0.5 * kernel_mass / spec.stiffness)
    assert 1e-4 < collision_time < 1e-3  # dt = t_c / 50 of a few microseconds


def test_maize_angle_of_repose_metadata():
    assert material_info("maize")["angle_of_repose_deg"] == pytest.approx(27.8)


def test_overrides_replace_fields_and_keep_the_rest():
    base = get_material("maize")
    spec = get_material("maize", {"friction": 0.25, "stiffness": 3e4})
    assert spec.friction == 0.25 and spec.stiffness == 3e4
    assert spec.density == base.density and spec.restitution == base.restitution
    assert get_material("maize").friction == base.friction  # the library itself is untouched


def test_unknown_override_key_and_bad_value_are_reported_together():
    with pytest.raises(UserError) as err:
        get_material("maize", {"frction": 0.3, "restitution": 1.5})
    text = str(err.value)
    assert "frction" in text and "'friction'" in text and "restitution" in text and "(0, 1]" in text


def test_unknown_material_suggests_the_close_name():
    with pytest.raises(UserError, match="Did you mean 'maize'"):
        get_material("maise")


def test_pair_spec_is_order_independent_and_in_range():
    a, b = pair_spec("maize", "steel"), pair_spec("steel", "maize")
    assert a == b and isinstance(a, PairSpec)
    assert 0.5 <= a.restitution <= 0.6 and 0.3 <= a.friction <= 0.4
    assert pair_spec("maize", "maize").restitution is not None


def test_pair_without_table_entry_has_none_fields():
    assert pair_spec("rice", "rubber") == PairSpec(None, None, None)


def test_pair_with_unknown_material_raises():
    with pytest.raises(UserError, match="unknown material 'stel'"):
        pair_spec("maize", "stel")


def test_library_validation_collects_every_problem():
    raw = {
        "materials": {
            "maize": {"role": "seed", "density": "1.2e3", "colour": "yellow"},
            "steel": {"role": "metal", "restitution": 0.0},
        },
        "pairs": [{"between": ["maize", "steel"], "friction": -1},
                  {"between": ["steel", "maize"]},
                  {"between": ["maize", "glass"]}],
    }
    with pytest.raises(UserError) as err:
        _validate_library(raw, LIBRARY_FILE)
    problems = err.value.problems
    joined = "\n".join(problems)
    for fragment in ["maize.density: must be a number", "maize.colour: unknown key", "steel.role",
                     "steel.restitution", "pairs[0].friction", "listed twice", "unknown material 'glass'"]:
        assert fragment in joined


def test_soils_live_in_their_own_file_and_load_with_the_rest():
    import yaml

    from workbench.materials import LIBRARY_FILES, SOILS_FILE

    soils = yaml.safe_load(SOILS_FILE.read_text())["materials"]
    rest = yaml.safe_load(LIBRARY_FILE.read_text())["materials"]
    assert {"sandy_loam", "clay_loam_dry", "clay_loam_moist"} <= set(soils) and not set(soils) & set(rest)
    assert SOILS_FILE in LIBRARY_FILES and set(soils) | set(rest) == set(material_names())
    assert pair_spec("steel_65mn", "sandy_loam").friction == 0.305  # a soil file pair naming a wall material


def test_a_material_defined_in_two_library_files_is_refused(tmp_path):
    from workbench.materials import _library

    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text("materials:\n  steel: {role: wall}\n")
    b.write_text("materials:\n  steel: {role: wall}\n")
    with pytest.raises(UserError, match="steel are defined in two library files") as err:
        _library((a, b))
    assert err.value.file == str(b)
