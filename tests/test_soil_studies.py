"""The README's soil rows: the tine rake-angle comparison and the depth x speed study load, and every variant
of each reuses one soil bin (one cache key); the compare panels' draft lines from a run's time series."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

from workbench.analysis.tillage_metrics import draft_lines
from workbench.compare import variants
from workbench.config import load_design
from workbench.scene import part_for_design
from workbench.soil_bin import bin_box, bin_key, bin_record

SOIL = Path(__file__).resolve().parent.parent / "designs" / "soil"


def _bin_keys(designs) -> set[str]:
    keys = set()
    for design in designs:
        part, _ = part_for_design(design)
        keys.add(bin_key(bin_record(design, bin_box(design, part))))
    return keys


def test_depth_speed_study_runs_nine_variants_over_one_bin():
    from workbench.study.sampling import variants as study_variants
    from workbench.study.spec import load_study

    study = load_study(SOIL / "depth_speed.yaml")
    runs = study_variants(study)
    assert len(runs) == 9 and "draft" in study.metrics
    designs = [load_design(study.design_path, list(r.overrides)) for r in runs]
    assert sorted({round(d.part.parameters["depth"], 9) for d in designs}) == [0.04, 0.06, 0.08]
    assert len({d.part.parameters["speed"] for d in designs}) == 3
    assert len(_bin_keys(designs)) == 1
    for d in designs:  # the tine stays short of the end wall at every speed
        assert d.part.parameters["speed"] * d.run.duration < d.part.parameters["bin_length"] - 0.1


def test_tine_rake_comparison_of_the_readme_reuses_one_bin():
    plan = variants([SOIL / "tine_opener.yaml"], ["part.parameters.rake_angle=45deg,60deg,75deg"], [])
    assert [label for label, _, _ in plan] == ["rake_angle = 45deg", "rake_angle = 60deg", "rake_angle = 75deg"]
    designs = [load_design(path, ov) for _, path, ov in plan]
    assert len(_bin_keys(designs)) == 1


def test_draft_lines_follow_the_tool_power_and_average_the_steady_window(tmp_path):
    design = load_design(SOIL / "tine_opener.yaml", ["analysis.transient=0.2s"])
    part, _ = part_for_design(design)
    speed, width, thickness = 0.5, 0.025, 0.008
    rows = [(0.1 * k, 2.0 if k <= 2 else 1.0 + 0.2 * (k - 3)) for k in range(1, 7)]  # W on the slice
    (tmp_path / "timeseries.csv").write_text("time,tool.power\n" + "".join(f"{t},{p}\n" for t, p in rows))
    lines = draft_lines(design, part, tmp_path, {"slice_thickness": thickness})
    scale = width / (thickness * speed)
    assert lines(0.05) == {"draft": "-"}
    early = lines(0.2)
    assert early["draft"] == f"{2.0 * scale:.4g} N" and early["mean draft"] == "counted from t = 0.2 s"
    late = lines(0.6)
    mean = (1.0 + 1.2 + 1.4 + 1.6) / 4 * scale  # intervals ending 0.3 .. 0.6 s, all 0.1 s long
    assert late["draft"] == f"{1.6 * scale:.4g} N" and late["mean draft"] == f"{mean:.4g} N (from 0.2 s)"
    # a seed meter, or a run without a draft, has no draft lines
    assert draft_lines(design, part, tmp_path, {}) is None
    meter = SimpleNamespace(part=SimpleNamespace(generator="cell_wheel"))
    assert draft_lines(meter, part, tmp_path, {"slice_thickness": thickness}) is None
    assert math.isclose(scale, 6.25)


def test_compare_table_has_the_draft_column(tmp_path):
    from workbench.compare import VariantResult, _pretty, _table

    results = [VariantResult(tmp_path / "a-1", {"draft": 12.345, "draft_per_m": 493.8, "stalls": 0}),
               VariantResult(tmp_path / "b-2", error="failed")]
    pretty = _pretty(["rake_angle = 45deg", "rake_angle = 60deg"], results)
    head, first = pretty.splitlines()[:2]
    assert "draft N" in head and "12.35" in first
    csv_head, csv_first = _table(["rake_angle = 45deg", "rake_angle = 60deg"], results).splitlines()[:2]
    assert "draft,draft_sd,draft_per_m" in csv_head and "12.345" in csv_first and "493.8" in csv_first


def test_a_soil_tool_panel_shows_its_draft_not_a_drive_torque():
    from workbench.compare import _panel_metrics

    running = {"draft": "2.9 N", "mean draft": "4.4 N (from 0.1 s)", "released": "0"}
    end = _panel_metrics({"simulated_time": 0.3, "draft": 4.4, "mean_torque": 0.05}, running, 0.3)
    assert end == {"draft": "2.9 N", "mean draft": "4.4 N (from 0.1 s)"}
    meter = _panel_metrics({"simulated_time": 0.3, "mean_torque": 0.05}, {"released": "3"}, 0.3)
    assert meter == {"mean torque": "0.05 N m"}
