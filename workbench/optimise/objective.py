"""From an Optuna trial's parameters to its runs and back: overrides, replicate runs through the study
runner (local pool or Dask), and the replicate means of the metrics, the objective values and the
constraint values Optuna takes.

A trial's runs are named after its parameter values (``p-<hash>__rep=<k>``), not its number: a trial
re-run after a kill, or one that draws the same values as an earlier trial, finds its finished replicate
runs in ``runs/`` and does not simulate them again.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench.optimise.spec import Spec
from workbench.study.runner import finished_record, record_path, run_folder
from workbench.study.sampling import Variant

INFEASIBLE = 1.0e6  # constraint value of a trial whose constraint metric is missing


def parameter_overrides(spec: Spec, params: dict[str, Any]) -> list[str]:
    return [f"{key}={spec.variables[key].text(params[key])}" for key in spec.variables]


def trial_variants(spec: Spec, params: dict[str, Any]) -> list[Variant]:
    """One `Variant` per replicate: the study's overrides, the parameters, and its own random fill."""
    design_overrides = parameter_overrides(spec, params)
    digest = hashlib.sha1("\n".join(design_overrides).encode()).hexdigest()[:12]
    values = {key: spec.variables[key].text(params[key]) for key in spec.variables}
    return [Variant(f"p-{digest}__rep={replicate}", values, replicate, None,
                    tuple(spec.overrides + design_overrides + [f"run.random_seed={spec.base_seed + replicate - 1}"]))
            for replicate in range(1, spec.replicates + 1)]


def task(spec: Spec, out: Path, variant: Variant, extra: list[str], run_function: str) -> dict[str, Any]:
    """The plain-data task `workbench.study.runner.run_variant` runs (the format the study runner uses)."""
    stale = record_path(out, variant).is_file()
    return {"design": str(spec.design_path), "overrides": list(variant.overrides), "extra_overrides": extra,
            "folder": str(run_folder(out, variant)), "record": str(record_path(out, variant)),
            "variant": {"name": variant.name, "values": variant.values, "replicate": variant.replicate,
                        "sample": variant.sample},
            "force": stale, "run_function": run_function}


@dataclass
class Evaluation:
    """A trial's outcome: the replicate means of the metrics, the objective and constraint values."""

    metrics: dict[str, float | None] = field(default_factory=dict)
    replicates: list[dict[str, Any]] = field(default_factory=list)
    values: list[float] | None = None  # None: the trial failed (a run failed or an objective is missing)
    constraints: list[float] = field(default_factory=list)
    error: str | None = None
    invalid: bool = False  # the design checks rejected the trial's values (a UserError): every constraint violated


def _mean(records: list[dict[str, Any]], metric: str) -> float | None:
    numbers = [r.get(metric) for r in records]
    numbers = [float(n) for n in numbers if isinstance(n, (int, float)) and not isinstance(n, bool)
               and math.isfinite(n)]
    return sum(numbers) / len(numbers) if len(numbers) == len(records) and numbers else None


def evaluate(spec: Spec, records: list[dict[str, Any]], errors: list[str]) -> Evaluation:
    """The trial's means, values and constraints from its replicate records (metrics dicts)."""
    result = Evaluation(replicates=records)
    result.metrics = {metric: _mean(records, metric) for metric in spec.metrics}
    if errors:
        result.error = errors[0].strip().splitlines()[-1]
        result.invalid = any(e.startswith("UserError:") for e in errors)
        if result.invalid:
            result.constraints = [INFEASIBLE for _, low, high in spec.constraints for bound in (low, high)
                                  if bound is not None]
        return result
    values = []
    for metric, _ in spec.objectives:
        value = result.metrics.get(metric)
        if value is None:
            result.error = (f"{metric} is undefined in some replicate (no spacings? a stalled meter); the trial "
                            "counts as failed")
            return result
        values.append(value)
    result.values = values
    for metric, low, high in spec.constraints:
        value = result.metrics.get(metric)
        if low is not None:
            result.constraints.append(INFEASIBLE if value is None else low - value)
        if high is not None:
            result.constraints.append(INFEASIBLE if value is None else value - high)
    return result


def finished_metrics(out: Path, variant: Variant) -> dict[str, Any] | None:
    record = finished_record(out, variant)
    return None if record is None else dict(record.get("metrics") or {})


__all__ = ["Evaluation", "evaluate", "finished_metrics", "parameter_overrides", "task", "trial_variants"]
