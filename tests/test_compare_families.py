"""What a comparison and a run's video show per part family: a fertiliser meter's discharge, not seed
spacings; a seed meter's indices; a soil tool's draft (tests/test_soil_studies.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from workbench.analysis.summary import dosing_lines, running_indices
from workbench.compare import VariantResult, _panel_metrics, _pretty
from workbench.config import load_design
from workbench.render.movie import index_lines
from workbench.scene import part_for_design

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fluted():
    design = load_design(REPO / "designs" / "fluted_roller_meter.yaml")
    return design, part_for_design(design)[0]


def test_a_fertiliser_meter_has_no_seed_spacing_indices_but_its_discharge(fluted):
    design, part = fluted
    assert running_indices(design, part, []) is None
    times = [design.analysis.transient + 0.1 * k for k in range(1, 21)]  # 20 granules over 2 s after it
    lines = index_lines(design, part, times)
    assert lines is not None and "ISO 7256-1 A/D/M" not in lines(5.0)
    rpm = abs(part.meter.omega) * 60 / (2 * 3.141592653589793)
    at = design.analysis.transient + 2.0
    shown = lines(at)
    assert shown["discharged"] == "20 granules"
    assert shown["per revolution"] == f"{20 / (2.0 * rpm / 60):.1f} granules/rev"
    assert "per revolution" not in lines(design.analysis.transient / 2)


def test_dosing_lines_are_only_for_fertiliser_meters():
    design = load_design(REPO / "designs" / "cell_wheel_meter.yaml")
    part = part_for_design(design)[0]
    assert dosing_lines(design, part, [0.5]) is None
    assert running_indices(design, part, [0.5]) is not None


def test_the_printed_table_of_fertiliser_meters_has_dosing_columns_not_seed_ones(tmp_path):
    metrics = {"discharge_per_rev": 42.13, "flow_cv": 15.94, "pulsation_cv": 50.3, "mean_torque": 0.003, "stalls": 0}
    results = [VariantResult(tmp_path / "a-1", metrics), VariantResult(tmp_path / "b-2", error="failed")]
    pretty = _pretty(["flute_profile = semicircular", "flute_profile = rectangular"], results)
    head, first = pretty.splitlines()[:2]
    assert "g/rev" in head and "flow CV %" in head and "ISO A %" not in head and "GB/T" not in pretty
    assert "42.1" in first and "15.9" in first
    seeds = _pretty(["a"], [VariantResult(tmp_path / "c-3", {"qualified_index": 97.6, "cells_passed": 40,
                                                               "cells_empty": 1, "stalls": 0})])
    assert "ISO A %" in seeds and "g/rev" not in seeds and "ISO 7256-1" in seeds


def test_a_fertiliser_meter_panel_ends_with_its_discharge_and_flow_cv():
    end = _panel_metrics({"simulated_time": 5.0, "discharge_per_rev": 42.13, "flow_cv": 15.94,
                          "mean_torque": 0.003}, {"discharged": "400 granules"}, 5.0)
    assert end == {"discharged": "400 granules", "discharge": "42.1 g/rev", "flow CV": "15.9 %",
                   "mean torque": "0.003 N m"}
