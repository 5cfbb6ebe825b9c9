"""Validation report: each case simulates a known result and compares it with its target.

``run_validation(out, fast)`` runs the cases (the fast subset for CI with ``fast=True``), writes one PNG per
case into ``out/img`` and the Markdown report ``out/validation.md``, and returns the report's path. Without
``out`` the report goes into a new folder ``runs/validate-<time>`` (a run folder, like any other run's), so the
committed report in ``docs/`` changes only when asked for with ``out=Path("docs")`` (``--out docs``).
"""
from __future__ import annotations

import importlib
import time
from pathlib import Path

from workbench.log import log
from workbench.validate.report import CaseResult, merge_report, write_report

CASES = ("restitution", "incline", "hopper", "repose", "drum", "meter", "fluted", "shear", "bonded")
FAST_CASES = ("restitution", "incline", "fluted")


def run_case(name: str, out: Path, fast: bool) -> CaseResult:
    """Run one case by name, its plot going to ``out/img``."""
    if name not in CASES:
        from workbench.errors import UserError

        raise UserError(f"unknown validation case {name!r}; choose from {', '.join(CASES)}")
    module = importlib.import_module(f"workbench.validate.{name}")
    return module.run(Path(out) / "img", fast)


def default_folder(root: Path = Path("runs"), fast: bool = False) -> Path:
    """A new folder ``<root>/validate[-fast]-<YYYYmmdd-HHMMSS>`` (a numbered suffix if that one exists)."""
    stem = f"validate{'-fast' if fast else ''}-{time.strftime('%Y%m%d-%H%M%S')}"
    folder, n = Path(root) / stem, 1
    while folder.exists():
        n += 1
        folder = Path(root) / f"{stem}-{n}"
    return folder


def run_validation(out: Path | None = None, fast: bool = False, cases: tuple[str, ...] | None = None,
                   quiet: bool = False) -> Path:
    """Run the validation cases and write ``out/validation.md`` (plots in ``out/img``); returns the report path.

    ``out=None``: a new run folder from `default_folder` (``docs/`` is written only when given as ``out``).
    ``cases`` named into an existing report replace (or add) only their rows and sections there.
    """
    command = "workbench validate" + (" --fast" if fast else "") + ("" if out is None else f" --out {out}")
    if cases is not None:
        unknown = [name for name in cases if name not in CASES]
        if unknown:
            from workbench.errors import UserError

            raise UserError(f"unknown validation case(s) {', '.join(unknown)}; choose from {', '.join(CASES)}")
    out = default_folder(fast=fast) if out is None else Path(out)
    selected = cases or (FAST_CASES if fast else CASES)
    results = []
    for name in selected:
        log(f"validation: {name} ...", quiet=quiet)
        result = run_case(name, out, fast)
        log(f"validation: {name}: {result.verdict} ({result.measured}; target {result.target})", quiet=quiet)
        results.append(result)
    if cases is not None:
        return merge_report(results, out / "validation.md", fast=fast, command=command)
    return write_report(results, out / "validation.md", fast=fast, command=command)


__all__ = ["CASES", "FAST_CASES", "CaseResult", "default_folder", "run_case", "run_validation"]
