"""``report.md``: a one-page Markdown report of a study -- what was varied, a summary table, how many seed
spacings back each run's indices (with the runs' warnings: few spacings, a stalled meter), the plots and the
runs that failed."""

from __future__ import annotations

import math
from pathlib import Path

from workbench.study.results import Cell, ResultsTable, summary
from workbench.study.runner import finished_record
from workbench.study.sampling import variants
from workbench.study.spec import Study

FEW_SPACINGS = 50  # below this many spacings a run's indices are flagged as uncertain in the report


def _number(value: Cell) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _varied(study: Study) -> list[str]:
    lines = []
    for key, values in study.parameters.items():
        if isinstance(values, list):
            lines.append(f"- `{key}`: {', '.join(str(value) for value in values)}")
        else:
            lines.append(f"- `{key}`: {values.low.text()} to {values.high.text()}"
                         + (" (whole numbers)" if values.integer else ""))
    return lines


def summary_markdown(table: ResultsTable) -> list[str]:
    """The replicate summary as a Markdown table: parameters, runs, and ``mean ± std`` per metric."""
    columns, rows = summary(table)
    keys = columns[:columns.index("runs")]
    header = keys + ["runs"] + table.metrics
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [_number(row.get(key)) for key in keys] + [str(row["runs"])]
        for metric in table.metrics:
            mean, std = row[f"{metric} mean"], row[f"{metric} std"]
            cells.append("–" if mean is None else f"{_number(mean)} ± {_number(std)}")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _count(value: object) -> int | None:
    return int(value) if isinstance(value, (int, float)) and not isinstance(value, bool) and value == value \
        else None


def spacings_markdown(study: Study, out: Path) -> list[str]:
    """The spacings (N, and N' of GB/T 6973) behind each finished run's indices, its empty cells, stalls and
    warnings, under a statement of how far the indices can be trusted."""
    runs = []
    for variant in variants(study):
        record = finished_record(out, variant)
        if record is not None:
            runs.append((variant.name, record.get("metrics") or {}))
    if not runs:
        return []
    counts = [_count(m.get("n_spacings")) for _, m in runs]
    known = [n for n in counts if n is not None]
    lines = ["## Spacings behind the indices", ""]
    if not known:
        lines.append("**No run reports seed spacings** (`n_spacings`): the metering indices are undefined here.")
    elif max(known) == 0:
        lines.append("**No run released two seeds after the transient (`n_spacings` = 0 everywhere): every "
                     "metering index is undefined.** Lengthen `run.duration` for indices.")
    else:
        few = sum(1 for n in known if n < FEW_SPACINGS)
        lines.append(f"Spacings per run: {min(known)} to {max(known)}."
                     + (f" **{few} of {len(known)} runs rest on fewer than {FEW_SPACINGS} spacings: their indices "
                        "are uncertain by several percent** (see each run's 95 % interval in its warnings); "
                        "ISO 7256-1 asks for 250." if few else ""))
    stalled = [name for name, m in runs if _count(m.get("stalls"))]
    if stalled:
        lines.append(f"**The meter stalled in {len(stalled)} run(s)** (a gap over a few X_ref): their ISO 7256-1 "
                     "shares count each gap as one miss spacing; the GB/T 6973 indices (`gbt_*`) count the "
                     "missed seeds.")
    lines += ["", "| run | spacings N | theoretical N' | empty cells | stalls | warnings |",
              "|---|---|---|---|---|---|"]
    for (name, m), n in zip(runs, counts):
        empty = (f"{_count(m.get('cells_empty'))} of {_count(m.get('cells_passed'))}"
                 if _count(m.get("cells_passed")) else "–")
        stalls = _count(m.get("stalls"))
        stall_text = (f"{stalls} (longest {m['stall_longest']:.2f} s at {m['stall_longest_start']:.2f} s)"
                      if stalls and isinstance(m.get("stall_longest_start"), (int, float)) else _number(stalls))
        warnings = str(m.get("warnings") or "").replace(" | ", "; ").replace("|", "/") or "–"
        lines.append(f"| `{name}` | {_number(n)} | {_number(_count(m.get('n_theoretical')))} | {empty} | "
                     f"{stall_text} | {warnings} |")
    return lines + [""]


def write_report(study: Study, table: ResultsTable, plots: list[Path], out: Path, *, total: int,
                 failed: dict[str, str]) -> Path:
    """Write ``out/report.md`` (plots linked relative to it) and return its path."""
    lines = [f"# Study {study.name}", ""]
    if study.description:
        lines += [study.description, ""]
    lines += [f"- base design: `{study.design_path}`", f"- mode: {study.mode}"
              + (f", {study.samples} samples (seed {study.seed})" if study.samples else ""),
              f"- replicates: {study.replicates} (run.random_seed from {study.base_seed})",
              f"- finished runs: {len(table.rows)} of {total}"]
    if study.overrides:
        lines.append(f"- every run: {', '.join(f'`{text}`' for text in study.overrides)}")
    lines += ["", "## Varied", ""] + _varied(study)
    lines += ["", "## Results (mean ± standard deviation over replicates)", ""]
    lines += summary_markdown(table) if table.rows else ["No run has finished yet."]
    lines += ["", "Every run: [results.csv](results.csv); per combination: [summary.csv](summary.csv).", ""]
    lines += spacings_markdown(study, out)
    if plots:
        lines += ["## Plots", ""]
        for plot in plots:
            lines += [f"![{plot.stem}]({plot.relative_to(out).as_posix()})", ""]
    if failed:
        lines += ["## Failed runs (they run again when the study is started again)", ""]
        for name, error in sorted(failed.items()):
            lines.append(f"- `{name}`: {error.strip().splitlines()[-1]}")
        lines.append("")
    path = out / "report.md"
    temporary = path.with_name(".report.md.tmp")
    temporary.write_text("\n".join(lines), encoding="utf-8")
    temporary.replace(path)
    return path
