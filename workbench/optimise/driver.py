"""The Optuna loop of `workbench optimise`: ask a batch of trials, run their replicates on the study runner's
local pool or Dask cluster, tell the results, until the trial budget is spent.

The Optuna study lives in ``<folder>/optuna.db`` (SQLite; ``optuna-dashboard sqlite:///optuna.db`` opens
it). Killed at any moment and started again, the loop continues: finished trials stay in the database and
count against the budget; a trial that was running when the process died is closed as failed, marked
``interrupted`` (it counts for nothing) and asked again with the same parameters, whose finished replicate
runs are reused. The sampler is seeded with ``seed + number of trials so far``, so a restart does not
replay the parameters it drew before.

One objective: TPE; several: NSGA-II; constraints (``value <= 0`` feasible) through ``constraints_func``.
A trial whose design the design checks reject (a UserError of its runs, e.g. cells that leave no web between
them) is told as pruned with every constraint violated, not as failed: Optuna's samplers learn nothing from
failed trials, so a TPE that drew an impossible corner would keep drawing it and spend the budget there,
while a pruned infeasible trial goes to the sampler's "bad" group. It counts against the budget as a failed
trial does and never becomes the best.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kernels.runtime import thread_count
from workbench.errors import UserError
from workbench.optimise.objective import (
    INFEASIBLE, Evaluation, evaluate, finished_metrics, task, trial_variants,
)
from workbench.optimise.spec import Spec
from workbench.study.runner import DEFAULT_RUN_FUNCTION

STORAGE_FILE = "optuna.db"


@dataclass
class LoopResult:
    folder: Path
    finished: int = 0  # trials that count against the budget (complete or failed)
    ran: int = 0  # trials finished by this call
    interrupted: bool = False
    failed: dict[int, str] = field(default_factory=dict)


def constraints_of(trial: Any) -> list[float]:
    return list(trial.user_attrs.get("constraint", []))


def open_study(spec: Spec, folder: Path, *, seed_offset: int | None = None):
    """The Optuna study of ``spec`` in ``folder/optuna.db`` (created on the first call, loaded later)."""
    import warnings

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # constraints_func is marked experimental in Optuna 4; its interface is what this module uses
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    folder.mkdir(parents=True, exist_ok=True)
    storage = f"sqlite:///{(folder / STORAGE_FILE).resolve()}"
    directions = ["maximize" if d == "maximise" else "minimize" for _, d in spec.objectives]
    existing = None
    try:
        existing = optuna.load_study(study_name=spec.name, storage=storage)
    except KeyError:
        pass
    count = len(existing.trials) if existing is not None else 0
    if existing is not None and list(existing.directions) != [optuna.study.StudyDirection.MAXIMIZE if d == "maximize"
                                                               else optuna.study.StudyDirection.MINIMIZE
                                                               for d in directions]:
        raise UserError(f"{folder / STORAGE_FILE} holds study {spec.name!r} with other objectives; use another "
                        "--out folder or delete the old one")
    seed = spec.seed + (count if seed_offset is None else seed_offset)
    constraints = constraints_of if spec.constraints else None
    if len(directions) == 1:
        sampler = optuna.samplers.TPESampler(seed=seed, constraints_func=constraints,
                                             n_startup_trials=min(10, max(4, spec.trials // 4)))
    else:
        sampler = optuna.samplers.NSGAIISampler(seed=seed, constraints_func=constraints,
                                                population_size=max(4, min(20, spec.trials // 4)))
    return optuna.create_study(study_name=spec.name, storage=storage, directions=directions, sampler=sampler,
                               load_if_exists=True)


def counted(study) -> list:
    """The trials that count against the budget: complete, invalid designs (pruned), or failed other than
    by an interruption."""
    from optuna.trial import TrialState

    return [t for t in study.trials if t.state in (TrialState.COMPLETE, TrialState.PRUNED)
            or (t.state == TrialState.FAIL and not t.user_attrs.get("interrupted"))]


def close_interrupted(study) -> list[dict[str, Any]]:
    """Close the trials left running by a killed process (failed, marked interrupted); return their params."""
    from optuna.trial import TrialState

    again = []
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study._storage.set_trial_user_attr(trial._trial_id, "interrupted", True)
        study.tell(trial.number, state=TrialState.FAIL)
        again.append(dict(trial.params))
    return again


def suggest(spec: Spec, trial) -> dict[str, Any]:
    params = {}
    for key, variable in spec.variables.items():
        if variable.integer:
            params[key] = trial.suggest_int(key, int(variable.low), int(variable.high))
        else:
            params[key] = trial.suggest_float(key, variable.low, variable.high)
    return params


def _run_tasks(tasks: list[dict[str, Any]], workers: int | None, scheduler: str | None):
    from workbench.study.runner import _dask_results, _local_results

    if scheduler is not None:
        return _dask_results(tasks, scheduler)
    return _local_results(tasks, max(1, min(workers or thread_count(), len(tasks))))


def run_loop(spec: Spec, folder: Path, *, workers: int | None = None, scheduler: str | None = None,
             quiet: bool = False, run_function: str = DEFAULT_RUN_FUNCTION) -> LoopResult:
    """Run trials until ``spec.trials`` count; return what happened. Ctrl-C stops after telling the
    finished ones (the rest are asked again next time)."""
    study = open_study(spec, folder)
    result = LoopResult(folder)
    for params in close_interrupted(study):
        study.enqueue_trial(params, skip_if_exists=False)
    cores = thread_count()
    while True:
        done = len(counted(study))
        result.finished = done
        if done >= spec.trials:
            return result
        batch = max(1, min(workers or cores, spec.trials - done)) if scheduler is None else \
            max(1, min(workers or 4, spec.trials - done))
        trials = [study.ask() for _ in range(batch)]
        plans = []
        for trial in trials:
            params = suggest(spec, trial)  # an enqueued (re-asked) trial gets its fixed params back
            plans.append((trial, params, trial_variants(spec, params)))
        pending = [v for _, _, variants in plans for v in variants if finished_metrics(folder, v) is None]
        parallel = max(1, min(workers or cores, len(pending) or 1))
        threads = [] if scheduler is not None else [f"run.threads={max(1, cores // parallel)}"]
        errors: dict[str, str] = {}
        try:
            if pending:
                tasks = [task(spec, folder, v, threads, run_function) for v in pending]
                for outcome in _run_tasks(tasks, workers, scheduler):
                    if outcome["status"] == "failed":
                        errors[outcome["name"]] = outcome["error"]
                    elif outcome["status"] == "cancelled":
                        raise KeyboardInterrupt
        except KeyboardInterrupt:
            result.interrupted = True
        for trial, params, variants in plans:
            records = [finished_metrics(folder, v) for v in variants]
            trial_errors = [errors[v.name] for v in variants if v.name in errors]
            if any(r is None for r in records) and not trial_errors:
                # interrupted before its runs finished: left running, as after a kill; the next start closes
                # it as interrupted and asks its values again
                continue
            evaluation = evaluate(spec, [r or {} for r in records], trial_errors)
            _tell(study, trial, params, variants, evaluation)
            result.ran += 1
            if evaluation.values is None:
                result.failed[trial.number] = evaluation.error or "failed"
            if not quiet:
                shown = ", ".join(f"{m} {v:.4g}" for (m, _), v in zip(spec.objectives, evaluation.values or []))
                state = "" if evaluation.values is None or _feasible(evaluation) else " (violates a constraint)"
                failed = ("invalid design: " if evaluation.invalid else "failed: ") + str(evaluation.error)
                print(f"trial {trial.number}: {shown or failed}{state}", flush=True)
        if result.interrupted:
            result.finished = len(counted(study))
            return result


def _feasible(evaluation: Evaluation) -> bool:
    return evaluation.values is not None and all(c <= 0 for c in evaluation.constraints)


def _tell(study, trial, params: dict, variants: list, evaluation: Evaluation) -> None:
    from optuna.trial import TrialState

    trial.set_user_attr("runs", [v.name for v in variants])
    trial.set_user_attr("metrics", {k: v for k, v in evaluation.metrics.items()})
    trial.set_user_attr("overrides", [o for o in variants[0].overrides if not o.startswith("run.random_seed=")])
    if evaluation.values is None:
        trial.set_user_attr("error", evaluation.error)
        if evaluation.invalid:
            trial.set_user_attr("invalid_design", True)
            trial.set_user_attr("constraint", evaluation.constraints or [INFEASIBLE])
            trial.set_user_attr("feasible", False)
            study.tell(trial, state=TrialState.PRUNED)
            return
        study.tell(trial, state=TrialState.FAIL)
        return
    trial.set_user_attr("constraint", evaluation.constraints)
    trial.set_user_attr("feasible", all(c <= 0 for c in evaluation.constraints))
    study.tell(trial, evaluation.values)


__all__ = ["LoopResult", "STORAGE_FILE", "close_interrupted", "counted", "open_study", "run_loop"]
