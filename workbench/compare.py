"""`workbench compare`: run design variants and show them side by side (video grid, final PNG, table).

Every variant's design and geometry (part and scene) is checked before the first run, and all problems are
reported at once. A variant whose simulation fails does not end the comparison: the others complete, the
failed one is a row of the table and a panel of the video showing its error (and its frames up to the
failure), and the command ends with a `SimulationError` (exit code 3) once every output is written.
"""
from __future__ import annotations

import csv
import io
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

from workbench.config import load_design
from workbench.errors import SimulationError, UserError
from workbench.files import atomic_text
from workbench.log import log

FINAL_METRICS = (("discharge_per_rev", "discharge", "{:.3g} g/rev"), ("flow_cv", "flow CV", "{:.1f} %"),
                 ("mean_torque", "mean torque", "{:.3g} N m"))  # shown once the run's last frame is reached


def parse_vary(items: list[str]) -> list[tuple[str, list[str]]]:
    """["part.parameters.cell_length=9mm,11mm"] -> [("part.parameters.cell_length", ["9mm", "11mm"])]."""
    out = []
    for item in items:
        key, sep, values = item.partition("=")
        parts = [v.strip() for v in values.split(",") if v.strip()]
        if not sep or not key.strip() or not parts:
            raise UserError(f"--vary {item!r}: write key=value1,value2,... e.g. "
                            "--vary part.parameters.cell_length=9mm,11mm,13mm")
        out.append((key.strip(), parts))
    return out


def _label(key: str, value: str) -> str:
    return f"{key.split('.')[-1]} = {value}"


def variants(designs: list[Path], vary: list[str], overrides: list[str]) -> list[tuple[str, Path, list[str]]]:
    """(label, design file, overrides) per variant: a grid over --vary, or one per design file."""
    axes = parse_vary(vary)
    if axes and len(designs) != 1:
        raise UserError("compare with --vary takes exactly one design file; to compare files, list them "
                        "without --vary")
    if not axes:
        if len(designs) < 2:
            raise UserError("compare needs several design files or --vary key=v1,v2,...")
        return [(Path(d).stem, Path(d), list(overrides)) for d in designs]
    out = []
    for combo in itertools.product(*[[(k, v) for v in vs] for k, vs in axes]):
        label = ", ".join(_label(k, v) for k, v in combo)
        out.append((label, Path(designs[0]), list(overrides) + [f"{k}={v}" for k, v in combo]))
    return out


@dataclass
class VariantResult:
    """One variant's outcome: its run folder and metrics, or the error its run ended with."""

    folder: Path
    metrics: dict = field(default_factory=dict)
    error: str | None = None


def check_variants(loaded: list[tuple[str, object]]) -> None:
    """Build every variant's part and scene (no simulation); one `UserError` lists every variant's problem."""
    from workbench.scene import build_scene

    problems = []
    for label, design in loaded:
        try:
            build_scene(design)
        except UserError as error:
            problems.append(f"{label}: {error}".replace("\n", "\n    "))
    if problems:
        raise UserError(f"compare: {len(problems)} of {len(loaded)} variants cannot be built; nothing was run. "
                        "Fix or drop them and run again", problems=problems)


def _panel_metrics(metrics: dict, running: dict[str, str], time: float) -> dict[str, str]:
    """A panel's lines at ``time``: the running indices (``running``, from the snapshot) and, from the run's
    last frame on, its final FINAL_METRICS; the stall alert last."""
    shown = {k: v for k, v in running.items() if k != "released"}
    alert = {k: shown.pop(k) for k in list(shown) if k.startswith("STALL")}
    end = metrics.get("simulated_time")
    if not isinstance(end, (int, float)) or time < end - 1e-9:
        return {**shown, **alert}
    for key, label, fmt in FINAL_METRICS:
        if key == "mean_torque" and "draft" in metrics:  # a translating soil tool: its draft says it
            continue
        value = metrics.get(key)
        if isinstance(value, (int, float)) and not (isinstance(value, float) and math.isnan(value)):
            shown[label] = fmt.format(value)
    return {**shown, **alert}


def compare_command(designs: list[Path], vary: list[str], overrides: list[str], out: Path, *,
                    force: bool = False, quiet: bool = False, command_line: bool = False) -> Path:
    """Run the variants and write the comparison; with ``quiet`` only the comparison folder is printed.
    ``command_line``: ``vary`` and ``overrides`` were typed by a user (see `load_design`)."""
    from workbench.log import quiet_taichi

    with quiet_taichi(quiet):
        return _compare(designs, vary, overrides, out, force=force, quiet=quiet, command_line=command_line)


def _compare(designs: list[Path], vary: list[str], overrides: list[str], out: Path, *, force: bool,
             quiet: bool, command_line: bool) -> Path:
    from workbench.analysis.tillage_metrics import draft_lines
    from workbench.render.compare import ComparisonVideo
    from workbench.render.movie import index_lines, load_snapshots, make_renderer, release_times_of
    from workbench.run import run_design, run_folder
    from workbench.scene import part_for_design

    plan = variants(designs, vary, overrides)
    # all validated before any run
    loaded = [(label, load_design(path, ov, command_line=command_line)) for label, path, ov in plan]
    check_variants(loaded)
    results: list[VariantResult] = []
    for i, (label, design) in enumerate(loaded):
        log(f"[{i + 1}/{len(loaded)}] {label}", quiet=quiet)
        run_dir = run_folder(design, out)
        try:
            r = run_design(design, run_dir, video=False, force=force, quiet=True, progress=not quiet)
            results.append(VariantResult(r.folder, r.metrics))
        except (SimulationError, UserError) as error:
            log(f"[{i + 1}/{len(loaded)}] {label}: {error}", quiet=quiet)
            results.append(VariantResult(run_dir, error=str(error)))
    folder = Path(out) / ("compare-" + "-".join(r.folder.name.rsplit("-", 1)[-1][:6] for r in results))
    folder.mkdir(parents=True, exist_ok=True)
    parts = [part_for_design(d)[0] for _, d in loaded]
    first = loaded[0][1]
    columns = 3 if len(loaded) > 4 else len(loaded)
    width = max(320, min(960, 1920 // columns)) // 2 * 2
    # no fixed view: the comparison fixes one view covering every variant at its first frame
    renderer = make_renderer(first, parts[0], [first.granular.material],
                             resolution=(width, int(width * 9 / 16) // 2 * 2), fixed_view=False)
    labels = [label for label, _ in loaded]
    # panels show the indices of the releases so far (running values); final-only values once a run ends
    # a soil tool's panel shows its draft instead (workbench.analysis.tillage_metrics.draft_lines)
    lives = [index_lines(d, p, release_times_of(r.folder)) or draft_lines(d, p, r.folder, r.metrics)
             for (_, d), r, p in zip(loaded, results, parts)]
    streams = [_snapshots(r, p, load_snapshots, live) for r, p, live in zip(results, parts, lives)]
    flows = [flow_series(d, p, r.folder) for (_, d), r, p in zip(loaded, results, parts)]
    with ComparisonVideo(folder / "compare.mp4", len(loaded), labels=labels, renderer=renderer,
                         fps=first.output.fps, columns=columns, flows=flows) as video:
        while True:
            frame = [next(s, None) for s in streams]
            if all(f is None for f in frame):
                break
            for f, r in zip(frame, results):
                if f is not None:
                    f.metrics = ({"error": r.error} if r.error
                                 else _panel_metrics(r.metrics, f.metrics, f.time))
            video.append(frame)
    table = _table(labels, results)
    atomic_text(folder / "metrics.csv", table)
    if not quiet:
        print(_pretty(labels, results))
        print(f"\nvideo: {folder / 'compare.mp4'}\nfinal frames: {video.final_png}\ntable: {folder / 'metrics.csv'}")
    else:
        print(folder)
    failed = [(label, r) for label, r in zip(labels, results) if r.error]
    if failed:
        names = "; ".join(label for label, _ in failed)
        raise SimulationError(f"{len(failed)} of {len(results)} variants failed ({names}); the others "
                              f"completed, and the table, video and final frames in {folder} show every variant "
                              "(the failed ones with their error)")
    return folder


def flow_series(design, part, folder: Path):
    """The flow strip's series of a fertiliser meter variant (generator in DOSING_GENERATORS): its releases
    counted per flute passage 60 / (z n); None for other parts (a seed meter's panel has no strip)."""
    from workbench.analysis.dosing import DOSING_GENERATORS
    from workbench.render.compare import FlowSeries
    from workbench.render.movie import release_times_of

    meter = getattr(part, "meter", None)
    if design.part.generator not in DOSING_GENERATORS or meter is None or not meter.omega or not meter.cell_count:
        return None
    passage = 2 * math.pi / (abs(meter.omega) * meter.cell_count)
    return FlowSeries(tuple(release_times_of(folder)), passage, design.run.duration)


def _snapshots(result: VariantResult, part, load_snapshots, live):
    """The variant's frames; a run that failed before its first frame shows its part without seeds."""
    if (result.folder / "snapshots" / "static.npz").is_file():
        frames = load_snapshots(result.folder, part.bodies, live=live)
        first = next(frames, None)
        if first is not None:
            yield first
            yield from frames
            return
    import numpy as np

    from workbench.snapshot import disks_snapshot

    yield disks_snapshot(np.zeros((0, 2)), np.zeros(0), bodies=part.bodies)


COLUMNS = ("qualified_index", "multiple_index", "miss_index", "precision", "n_spacings", "released",
           "mean_torque", "mean_power", "damage_rate", "gbt_qualified_index", "gbt_multiple_index",
           "gbt_miss_index", "n_theoretical", "missed_seeds", "cells_empty", "cells_passed", "stalls",
           "stall_longest", "stall_intervals", "draft", "draft_sd", "draft_per_m", "specific_draft", "furrow_depth",
           "top_width", "discharge_per_rev", "discharge_per_rev_per_m", "mean_flow_rate", "flow_cv", "pulsation_cv")


def _table(labels, results) -> str:
    """metrics.csv: one row per variant; a failed variant has status "failed", its error and no metrics."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["variant", "folder", "status", *COLUMNS, "error"])
    for label, r in zip(labels, results):
        w.writerow([label, r.folder.name, "failed" if r.error else "ok", *[r.metrics.get(c) for c in COLUMNS],
                    r.error or ""])
    return buf.getvalue()


SEED_COLUMNS = (("ISO A %", "qualified_index", "{:.1f}"), ("D %", "multiple_index", "{:.1f}"),
                ("M %", "miss_index", "{:.1f}"), ("C %", "precision", "{:.1f}"), ("N", "n_spacings", "{:.0f}"),
                ("GB/T A %", "gbt_qualified_index", "{:.1f}"), ("D %", "gbt_multiple_index", "{:.1f}"),
                ("M %", "gbt_miss_index", "{:.1f}"), ("N'", "n_theoretical", "{:.0f}"))
DOSING_COLUMNS = (("g/rev", "discharge_per_rev", "{:.3g}"), ("flow CV %", "flow_cv", "{:.1f}"),
                  ("pulsation CV %", "pulsation_cv", "{:.1f}"))


def _pretty(labels, results) -> str:
    """The printed table: the seed-spacing columns when a variant has seed indices, the dosing columns when
    one is a fertiliser meter, the draft when one is a soil tool; torque, stalls and status always."""
    def has(key):
        return any(isinstance(r.metrics.get(key), (int, float)) for r in results)

    seeds, dosing, draft = has("qualified_index") or has("cells_passed"), has("discharge_per_rev"), has("draft")
    if not (seeds or dosing or draft):
        seeds = True  # (every variant failed: the seed meter's columns, empty)
    picked = (SEED_COLUMNS if seeds else ()) + (DOSING_COLUMNS if dosing else ())
    head = ["variant", *[h for h, _, _ in picked], *(["empty cells"] if seeds else []), "torque N m",
            *(["draft N"] if draft else []), "stall", "status"]
    rows = []
    for label, r in zip(labels, results):
        m = r.metrics

        def f(key, fmt="{:.1f}", m=m):
            v = m.get(key)
            return fmt.format(v) if isinstance(v, (int, float)) and v == v else "-"
        empty = f"{f('cells_empty', '{:.0f}')} of {f('cells_passed', '{:.0f}')}" if "cells_empty" in m else "-"
        stall = (f"STALLED {m['stall_longest']:.2f} s at {m['stall_longest_start']:.2f} s"
                 + (f" ({m['stalls']} stalls)" if m["stalls"] > 1 else "")) if m.get("stalls") else "-"
        rows.append([label, *[f(key, fmt) for _, key, fmt in picked], *([empty] if seeds else []),
                     f("mean_torque", "{:.3g}"), *([f("draft", "{:.4g}")] if draft else []), stall,
                     "FAILED" if r.error else "ok"])
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(row, widths)).rstrip() for row in [head, *rows]]
    if seeds:
        lines.append("ISO A/D/M: ISO 7256-1 shares of the N measured spacings; GB/T A/D/M: GB/T 6973, against the "
                     "N' theoretical spacings (a gap of k X_ref holds k-1 missed seeds)")
    lines += [f"FAILED {label}: {r.error}" for label, r in zip(labels, results) if r.error]
    return "\n".join(lines)
