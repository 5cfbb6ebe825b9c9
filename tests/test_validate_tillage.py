"""Validation case ``tillage`` (workbench.validate.tillage): McKyes's earth-pressure factors against closed
forms, the blade variants' designs over one cached bin, and (slow) the fast mode end to end."""
from __future__ import annotations

import math

import pytest

from workbench.validate.tillage import COARSE, DEG, FAST, FINE, blade_design, mckyes_factors


def test_mckyes_factors_reduce_to_rankine_for_a_smooth_upright_wall():
    for phi in (20.0, 30.0, 40.0):
        f = mckyes_factors(90 * DEG, 0.0, phi * DEG)
        kp = math.tan((45 + phi / 2) * DEG) ** 2
        assert f["n_gamma"] == pytest.approx(kp / 2, rel=1e-4)  # passive earth pressure, gamma d^2 Kp / 2
        assert f["beta"] == pytest.approx((45 - phi / 2) * DEG, abs=0.06 * DEG)
        assert f["n_c"] == pytest.approx(2 * math.sqrt(kp), rel=1e-3)  # Rankine's cohesion term 2 c d sqrt(Kp)


def test_draft_factor_rises_with_rake_angle_and_soil_tool_friction():
    delta, phi = math.atan(0.5), 30 * DEG
    drafts = [mckyes_factors(a * DEG, delta, phi)["n_gamma"] * math.sin(a * DEG + delta) for a in (30, 45, 60, 75)]
    assert drafts == sorted(drafts)
    assert mckyes_factors(45 * DEG, 0.4, phi)["n_gamma"] > mckyes_factors(45 * DEG, 0.1, phi)["n_gamma"]


@pytest.mark.parametrize("bed", [FAST, COARSE, FINE], ids=["fast", "coarse", "fine"])
def test_every_blade_variant_of_a_bed_shares_its_bin(bed):
    from workbench.config import validate_design
    from workbench.scene import part_for_design
    from workbench.soil_bin import bin_box, bin_key, bin_record

    keys = set()
    designs = [blade_design(bed, bed.size(depth_d), rake) for depth_d, rake in bed.variants()]
    assert len(designs) == len(bed.depths) + len(bed.rakes)
    for data in designs:
        design = validate_design(data)
        part, _ = part_for_design(design)
        box = bin_box(design, part)
        keys.add(bin_key(bin_record(design, box)))
        depth = data["part"]["parameters"]["depth"]
        assert box.surface - box.floor >= 1.5 * depth - 1e-9  # the deepest blade stays well above the floor
        # the run ends before the wedge ahead of the blade's tip reaches the end wall
        tip = data["run"]["duration"] * data["part"]["parameters"]["speed"] - data["part"]["parameters"]["start_gap"]
        assert tip + 2.5 * depth <= box.x1 - box.x0 + 1e-9
    assert len(keys) == 1
    assert max(bed.depths) / min(bed.depths) >= 2


def test_the_fine_bin_spans_the_continuum_range():
    assert FINE.depths[0] >= 15 and FINE.depths[-1] >= 40 and FINE.std / FINE.diameter >= 0.1
    data = blade_design(FINE, FINE.size(25), 45.0, "luding", 0.5, state=None)
    assert data["granular"]["overrides"] == {"stiffness": 2500.0, "unloading_ratio": 5.0, "adhesion_ratio": 0.5}
    assert "overrides" not in blade_design(FAST, FAST.size(4), 45.0)["granular"]


@pytest.mark.slow  # minutes: a repose pour, a bin settled, five blade runs
def test_fast_mode_reports_every_figure(tmp_path):
    from workbench.validate import run_case

    result = run_case("tillage", tmp_path, fast=True)
    text = "\n".join(result.details)
    assert "Depth exponent n" in text and "N_gamma measured" in text and "implied c" in text
    assert result.plot is not None and result.plot.stat().st_size > 1000
    assert "rake" in result.measured and "cohesion" in result.measured

