"""The soil calibration validation cases (shear box, bonded bar) and `workbench validate --case`, which puts
the named cases into an existing report without touching the others."""
from __future__ import annotations

from pathlib import Path

import pytest


def _fake(measured: str):
    def case(name, out, fast):
        from workbench.validate.report import CaseResult

        return CaseResult(name, f"case {name}", measured, "1 s", True, details=[f"{name} details {measured}"])
    return case


def test_validate_case_replaces_only_its_section(tmp_path, monkeypatch):
    import workbench.validate as validate
    from workbench.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(validate, "CASES", ("restitution", "incline", "shear", "bonded"))
    monkeypatch.setattr(validate, "FAST_CASES", ("restitution", "incline", "shear"))
    monkeypatch.setattr(validate, "run_case", _fake("first"))
    assert main(["validate", "--fast", "--out", "docs"]) == 0
    report = tmp_path / "docs" / "validation.md"
    before = report.read_text()
    monkeypatch.setattr(validate, "run_case", _fake("second"))
    assert main(["validate", "--case", "shear", "--case", "bonded", "--out", "docs"]) == 0
    after = report.read_text()
    assert after.count("## case shear") == 1 and "shear details second" in after and "shear details first" not in after
    assert "restitution details first" in after and "incline details first" in after
    assert after.index("## case bonded") > after.index("## case shear")  # a new case goes last
    rows = [line for line in after.splitlines() if line.startswith("| case ") and " | **" in line]
    assert [r.split(" | ")[0] for r in rows] == ["| case restitution", "| case incline", "| case shear",
                                                 "| case bonded"]
    assert "| case shear | second |" in after
    assert before.splitlines()[:3] == after.splitlines()[:3]  # the header stays
    assert main(["validate", "--case", "nonsense", "--out", "docs"]) == 2


@pytest.mark.heavy
def test_bonded_bar_modulus_is_within_five_percent():
    from workbench.validate.bonded import TOLERANCE, bar_modulus

    measured, theory, _, _ = bar_modulus(2.5e8, 0.5)
    assert theory == pytest.approx(2.5e8 * (4e-3 + 2e-5))
    assert abs(measured - theory) / theory <= TOLERANCE


@pytest.mark.heavy
def test_bonded_case_fast_mode_passes(tmp_path):
    from workbench.validate.bonded import run

    result = run(Path(tmp_path), fast=True)
    assert result.passed and result.plot.is_file() and "max error" in result.measured
