"""The outputs of an optimisation, made from the trials in its ``optuna.db``: ``trials.csv`` (and
``trials.parquet`` with pyarrow), ``plots/convergence.png`` and (several objectives) ``plots/pareto.png``,
the best design(s) as YAML + DXF under ``best/``, the confirming run of the best design with a random fill
no trial used, the start-against-best comparison video, and ``report.md``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from workbench.optimise.driver import counted
from workbench.optimise.spec import Spec
from workbench.study.results import ResultsTable, write_csv, write_parquet

CONFIRM_SEED_OFFSET = 1000  # the confirming run's random fill: base seed + this, used by no replicate


def _column(spec: Spec, key: str) -> str:
    variable = spec.variables[key]
    label = key.rsplit(".", 1)[-1]
    return f"{label} [{variable.unit}]" if variable.unit else label


def trial_rows(spec: Spec, study) -> tuple[list[str], list[dict[str, Any]]]:
    columns = ["trial", "state"] + [_column(spec, key) for key in spec.variables]
    columns += [f"{m} ({d})" for m, d in spec.objectives] + list(dict.fromkeys(spec.metrics)) + ["feasible", "error"]
    rows = []
    for trial in counted(study):
        row: dict[str, Any] = {"trial": trial.number, "state": trial.state.name.lower()}
        for key in spec.variables:
            row[_column(spec, key)] = trial.params.get(key)
        for (metric, direction), value in zip(spec.objectives, trial.values or [None] * len(spec.objectives)):
            row[f"{metric} ({direction})"] = value
        for metric, value in (trial.user_attrs.get("metrics") or {}).items():
            row[metric] = value
        row["feasible"] = trial.user_attrs.get("feasible", False)
        row["error"] = trial.user_attrs.get("error")
        rows.append(row)
    return columns, rows


def write_trials(spec: Spec, study, folder: Path) -> list[Path]:
    columns, rows = trial_rows(spec, study)
    written = [write_csv(folder / "trials.csv", columns, rows)]
    table = ResultsTable(columns, rows, {}, {}, [], False)
    parquet = write_parquet(folder / "trials.parquet", table)
    if parquet is not None:
        written.append(parquet)
    return written


def best_trials(spec: Spec, study) -> list:
    """The feasible best: the best value (one objective) or the feasible Pareto front (several)."""
    from optuna.trial import TrialState

    feasible = [t for t in counted(study) if t.state == TrialState.COMPLETE and t.user_attrs.get("feasible")]
    if not feasible:
        return []
    signs = [1.0 if d == "maximise" else -1.0 for _, d in spec.objectives]
    if len(signs) == 1:
        return [max(feasible, key=lambda t: signs[0] * t.values[0])]

    def dominates(a, b) -> bool:
        better = [s * x >= s * y for s, x, y in zip(signs, a.values, b.values)]
        strictly = [s * x > s * y for s, x, y in zip(signs, a.values, b.values)]
        return all(better) and any(strictly)

    front, seen = [], set()
    for t in sorted(feasible, key=lambda t: t.number):
        key = tuple(sorted(t.params.items()))  # a trial that drew an earlier trial's values: shown once
        if key not in seen and not any(dominates(o, t) for o in feasible if o is not t):
            front.append(t)
            seen.add(key)
    return front


def plot_convergence(spec: Spec, study, path: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot

    from optuna.trial import TrialState

    trials = [t for t in counted(study) if t.state == TrialState.COMPLETE]
    if not trials:
        return None
    metric, direction = spec.objectives[0]
    sign = 1.0 if direction == "maximise" else -1.0
    figure, axes = pyplot.subplots(figsize=(6.4, 3.8))
    try:
        feasible = [t for t in trials if t.user_attrs.get("feasible")]
        other = [t for t in trials if not t.user_attrs.get("feasible")]
        axes.scatter([t.number for t in feasible], [t.values[0] for t in feasible], s=18, label="feasible trials")
        axes.scatter([t.number for t in other], [t.values[0] for t in other], s=18, marker="x", color="grey",
                     label="violates a constraint")
        best, xs, ys = -math.inf, [], []
        for t in sorted(trials, key=lambda t: t.number):
            if t.user_attrs.get("feasible") and sign * t.values[0] > best:
                best = sign * t.values[0]
            if best > -math.inf:
                xs.append(t.number)
                ys.append(sign * best)
        if xs:
            axes.step(xs, ys, where="post", color="black", label="best feasible so far")
        axes.set_xlabel("trial")
        axes.set_ylabel(metric)
        axes.grid(alpha=0.3)
        axes.legend(fontsize="x-small")
        axes.set_title(f"{spec.name}: convergence ({len(trials)} complete trials)")
        figure.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=100)
    finally:
        pyplot.close(figure)
    return path


def plot_pareto(spec: Spec, study, best: list, path: Path) -> Path | None:
    """The first two objectives of every complete trial, the feasible Pareto front highlighted."""
    if len(spec.objectives) < 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot

    from optuna.trial import TrialState

    trials = [t for t in counted(study) if t.state == TrialState.COMPLETE]
    if not trials:
        return None
    figure, axes = pyplot.subplots(figsize=(5.6, 4.2))
    try:
        axes.scatter([t.values[0] for t in trials], [t.values[1] for t in trials], s=16, color="grey",
                     label="trials")
        front = sorted(best, key=lambda t: t.values[0])
        axes.plot([t.values[0] for t in front], [t.values[1] for t in front], "o-", color="C3",
                  label="feasible Pareto front")
        axes.set_xlabel(f"{spec.objectives[0][0]} ({spec.objectives[0][1]})")
        axes.set_ylabel(f"{spec.objectives[1][0]} ({spec.objectives[1][1]})")
        axes.grid(alpha=0.3)
        axes.legend(fontsize="x-small")
        figure.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=100)
    finally:
        pyplot.close(figure)
    return path


def write_design(spec: Spec, overrides: list[str], name: str, path: Path) -> Path:
    """The start design with ``overrides`` applied, as YAML (a DXF path made absolute), checked by loading."""
    from workbench.config import load_design
    from workbench.config.source import apply_overrides, read_design_source

    source = read_design_source(spec.design_path)
    apply_overrides(source, overrides)
    data = source.data
    data["name"] = name
    data["description"] = f"best design of optimisation {spec.name} ({', '.join(overrides)})"
    part = data.get("part") or {}
    if isinstance(part.get("dxf"), str):
        part["dxf"] = str((spec.design_path.parent / part["dxf"]).resolve())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# Best design of `workbench optimise {spec.path.name}`; see report.md.\n"
                    + yaml.safe_dump(data, sort_keys=False, allow_unicode=True), encoding="utf-8")
    load_design(path, command_line=False)
    return path


def export_best(spec: Spec, trial, folder: Path) -> dict[str, Path]:
    from workbench.cad.dxf_export import export_dxf
    from workbench.config import load_design
    from workbench.scene import part_for_design

    overrides = [o for o in trial.user_attrs.get("overrides", []) if not o.startswith("run.")
                 and not o.startswith("output.") and not o.startswith("analysis.")]
    design_overrides = [o for o in overrides if o.split("=", 1)[0] in spec.variables]
    name = f"{spec.name}-trial{trial.number}"
    path = write_design(spec, design_overrides, name, folder / f"{name}.yaml")
    part, _ = part_for_design(load_design(path, command_line=False))
    return {"design": path, "dxf": export_dxf(part, folder / f"{name}.dxf")}


def confirm(spec: Spec, design_path: Path, folder: Path,
            run_function: str = "workbench.run:run_design") -> dict[str, Any]:
    """A fresh run of the best design: the study's overrides (its duration replaced by confirm.duration),
    a random fill that no trial used."""
    from workbench.config import load_design
    from workbench.run import run_folder
    from workbench.study.runner import _load_function

    run_design = _load_function(run_function)

    seed = spec.confirm_seed if spec.confirm_seed is not None else spec.base_seed + CONFIRM_SEED_OFFSET
    overrides = [o for o in spec.overrides if not (spec.confirm_duration and o.startswith("run.duration="))]
    if spec.confirm_duration:
        overrides.append(f"run.duration={spec.confirm_duration}")
    overrides += [f"run.random_seed={seed}", "output.video=false"]
    design = load_design(design_path, overrides, command_line=False)
    result = run_design(design, run_folder(design, folder), video=False, quiet=True, progress=False)
    metrics = dict(result.metrics)
    metrics.update(folder=str(result.folder), random_seed=seed, duration=design.run.duration)
    return metrics


def _number(value: Any, unit: str = "") -> str:
    if isinstance(value, bool) or value is None:
        return "–" if value is None else str(value)
    if isinstance(value, float):
        return "–" if math.isnan(value) else f"{value:.4g}{unit}"
    return f"{value}{unit}"


def meets(spec: Spec, metrics: dict[str, Any]) -> list[str]:
    """The constraints a metrics dict violates (text), empty when it meets all."""
    failed = []
    for metric, low, high in spec.constraints:
        value = metrics.get(metric)
        if not isinstance(value, (int, float)):
            failed.append(f"{metric} undefined")
        elif low is not None and value < low:
            failed.append(f"{metric} {value:.3g} < {low:g}")
        elif high is not None and value > high:
            failed.append(f"{metric} {value:.3g} > {high:g}")
    return failed


FEW_SPACINGS = 50  # as in a study's report: below this many spacings the indices are uncertain by several %


def _few_spacings(metrics: dict[str, Any]) -> list[str]:
    count = metrics.get("n_spacings")
    if isinstance(count, (int, float)) and count < FEW_SPACINGS:
        return [f"**These indices rest on {count:g} spacings (fewer than {FEW_SPACINGS}): uncertain by several "
                "percent or more**; lengthen run.duration (set, confirm.duration) for indices to act on.", ""]
    return []


def write_report(spec: Spec, study, folder: Path, *, tables: list[Path], plots: list[Path], best: list,
                 exported: list[dict[str, Path]], confirmed: dict[str, Any] | None, compare: Path | None,
                 interrupted: bool, start_metrics: dict[str, Any] | None = None) -> Path:
    from optuna.trial import TrialState

    done = counted(study)
    complete = [t for t in done if t.state == TrialState.COMPLETE]
    invalid = sum(t.state == TrialState.PRUNED for t in done)
    sampler = "TPE" if len(spec.objectives) == 1 else "NSGA-II"
    lines = [f"# Optimisation {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [f"- start design: `{spec.design_path}`", f"- sampler: Optuna {sampler} (seed {spec.seed}), storage "
              f"`optuna.db` (`optuna-dashboard sqlite:///{(folder / 'optuna.db').resolve()}`)",
              f"- trials: {len(done)} of {spec.trials} counted ({len(complete)} complete, {invalid} invalid designs "
              f"the design checks rejected, {len(done) - len(complete) - invalid} failed)"
              f"{' -- interrupted; run again to continue' if interrupted else ''}",
              f"- replicates per trial: {spec.replicates} (random fills run.random_seed = {spec.base_seed} to "
              f"{spec.base_seed + spec.replicates - 1})",
              f"- every run: {', '.join(f'`{o}`' for o in spec.overrides) or 'the design as it is'}", "",
              "## Variables", ""]
    for key, v in spec.variables.items():
        lines.append(f"- `{key}`: {v.text(v.low)} to {v.text(v.high)}{' (whole numbers)' if v.integer else ''}")
    lines += ["", "## Objectives and constraints", ""]
    lines += [f"- {d} `{m}`" for m, d in spec.objectives]
    for metric, low, high in spec.constraints:
        lines.append(f"- `{metric}` {'>= ' + format(low, 'g') if low is not None else ''}"
                     f"{' and ' if low is not None and high is not None else ''}"
                     f"{'<= ' + format(high, 'g') if high is not None else ''}")
    lines += ["", "## Best design" + ("s (feasible Pareto front)" if len(spec.objectives) > 1 else ""), ""]
    if not best:
        lines += ["**No feasible trial yet**: no trial meets every constraint. Widen the variables, run more trials "
                  "or lengthen the runs.", ""]
    for trial, files in zip(best, exported):
        metrics = trial.user_attrs.get("metrics") or {}
        lines += [f"### Trial {trial.number}", "", "| variable | value |", "|---|---|"]
        lines += [f"| `{k}` | {spec.variables[k].text(trial.params[k])} |" for k in spec.variables]
        lines += ["", "| metric (mean of replicates) | value |", "|---|---|"]
        lines += [f"| {m} | {_number(metrics.get(m))} |" for m in spec.metrics]
        lines += [""] + _few_spacings(metrics)
        lines += [f"Design: [{files['design'].name}](best/{files['design'].name}), drawing: "
                  f"[{files['dxf'].name}](best/{files['dxf'].name})", ""]
    if start_metrics is not None:
        lines += ["## Start design", "", "| metric | value |", "|---|---|"]
        lines += [f"| {m} | {_number(start_metrics.get(m))} |" for m in spec.metrics] + [""]
    if confirmed is not None:
        failed = meets(spec, confirmed)
        lines += ["## Confirming run", "", f"The best design run again with a random fill no trial used "
                  f"(run.random_seed = {confirmed['random_seed']}, {confirmed['duration']:g} s simulated, folder "
                  f"`{confirmed['folder']}`):", "", "| metric | value |", "|---|---|"]
        lines += [f"| {m} | {_number(confirmed.get(m))} |" for m in spec.metrics]
        lines += ["", "**Meets every constraint.**" if not failed else f"**Misses: {'; '.join(failed)}.**", ""]
        lines += _few_spacings(confirmed)
    lines += ["## Files", ""] + [f"- [{p.name}]({p.relative_to(folder).as_posix()})" for p in tables]
    if compare is not None:
        lines.append(f"- start against best, side by side: [{compare.name}]({compare.relative_to(folder).as_posix()})")
    lines.append("")
    for plot in plots:
        lines += [f"![{plot.stem}]({plot.relative_to(folder).as_posix()})", ""]
    path = folder / "report.md"
    temporary = path.with_name(".report.md.tmp")
    temporary.write_text("\n".join(lines), encoding="utf-8")
    temporary.replace(path)
    return path
