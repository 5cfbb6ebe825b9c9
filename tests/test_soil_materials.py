"""Soil materials and the soil-tool steel: every value sourced, soil pairs in the table, a practical dt."""
import math

import pytest

from workbench.materials import get_material, material_info, pair_spec

SOILS = ["sandy_loam", "clay_loam_dry", "clay_loam_moist"]


@pytest.mark.parametrize("name", SOILS)
def test_soil_entries_are_sourced_sized_and_practical(name):
    spec, info = get_material(name), material_info(name)
    assert info["role"] == "seed" and info["shape"] == "disk"
    fields = ("density", "youngs_modulus", "poisson_ratio", "stiffness", "restitution", "friction",
              "rolling_friction", "angle_of_repose_deg", "size")
    assert set(fields) <= set(info["source"])
    assert 2500 <= spec.density <= 2700  # mineral soil particles
    assert info["literature"]["youngs_modulus"] > spec.youngs_modulus  # working modulus reduced for dt
    d = info["size"]["diameter"]
    mass = spec.density * math.pi / 6 * d**3  # run.mass_model sphere
    collision_time = math.pi * math.sqrt(0.5 * mass / spec.stiffness)
    assert 3e-4 < collision_time < 2e-3  # dt = t_c / 50 of 6-40 us: a bin of 1000 disks in about a minute
    assert 0.4 * 9.81 * 0.15 * 15 * mass / spec.stiffness < 0.02 * d  # a 0.15 m bed overlaps < 2 % of d


def test_moist_clay_loam_is_more_frictional_than_dry():
    dry, moist = get_material("clay_loam_dry"), get_material("clay_loam_moist")
    assert moist.friction > dry.friction and moist.rolling_friction > dry.rolling_friction
    repose = {name: material_info(name)["angle_of_repose_deg"] for name in ("clay_loam_moist", "clay_loam_dry")}
    assert repose["clay_loam_moist"] > repose["clay_loam_dry"]


@pytest.mark.parametrize("soil", SOILS)
@pytest.mark.parametrize("wall", ["steel", "steel_65mn"])
def test_every_soil_has_pairs_with_itself_and_the_steels(soil, wall):
    for other in (soil, wall):
        pair = pair_spec(soil, other)
        assert None not in (pair.restitution, pair.friction, pair.rolling_friction)


def test_tool_steel_from_the_same_table():
    steel = get_material("steel_65mn")
    info = material_info("steel_65mn")
    assert info["role"] == "wall" and steel.density == pytest.approx(7820)
    assert steel.youngs_modulus == pytest.approx(2 * 7.9e10 * 1.3, rel=0.01)  # E = 2 G (1 + nu)
    assert {"density", "youngs_modulus", "friction"} <= set(info["source"])
