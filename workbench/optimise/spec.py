"""The optimisation file: a start design, variables with ranges and units, objectives, constraints,
replicates per trial, a trial budget, overrides for every run.

    spec = load_spec("designs/optimise/cell_wheel.yaml")
    spec.variables["part.parameters.cell_length"]   # Variable(low=8.0, high=14.0, unit="mm", integer=False)

Every problem is reported at once in one `UserError` with its dotted key and line (the reading and messages
of `workbench.config`); a variable range is checked against the generator's own range, and the design is
loaded at both ends of every range. The format is described in docs/optimise.md.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from workbench.config.fields import choice, did_you_mean
from workbench.config.report import file_problems, raise_problems
from workbench.config.sections import check_design_name
from workbench.config.source import DesignSource, Problem, read_yaml_source
from workbench.errors import UserError
from workbench.study.spec import Quantity, split_quantity

DIRECTIONS = ("maximise", "minimise")
# the DB32/T 1023-class thresholds of a precision meter, the default constraints
DEFAULT_CONSTRAINTS = ({"metric": "multiple_index", "max": 8.0}, {"metric": "miss_index", "max": 8.0},
                       {"metric": "damage_rate", "max": 1.5})


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ObjectiveEntry(_Model):
    metric: str
    direction: choice(*DIRECTIONS)


class ConstraintEntry(_Model):
    metric: str
    max: Optional[float] = None
    min: Optional[float] = None


class ConfirmEntry(_Model):
    duration: Optional[str] = None  # the confirming run's run.duration (None: the design's own)
    seed: Optional[int] = Field(default=None, ge=0)  # its run.random_seed (None: one no trial used)


class SpecFile(_Model):
    name: Optional[str] = None
    description: str = ""
    design: str
    variables: dict[str, Any]
    objectives: list[ObjectiveEntry] = Field(min_length=1)
    constraints: list[ConstraintEntry] = Field(default_factory=lambda: [ConstraintEntry(**c)
                                                                        for c in DEFAULT_CONSTRAINTS])
    replicates: int = Field(default=1, ge=1)
    trials: int = Field(default=40, ge=1)
    set: list[str] = Field(default_factory=list)
    seed: int = Field(default=0, ge=0)
    confirm: ConfirmEntry = Field(default_factory=ConfirmEntry)


@dataclass(frozen=True)
class Variable:
    """A design key optimised between ``low`` and ``high`` in ``unit`` (whole numbers when ``integer``)."""

    key: str
    low: float
    high: float
    unit: str
    integer: bool

    def text(self, value: float) -> str:
        """The value as a design override reads it: ``12.5 mm``, ``14``."""
        if self.integer:
            return str(int(round(value)))
        return Quantity(float(f"{value:.6g}"), self.unit).text()


@dataclass
class Spec:
    name: str
    description: str
    path: Path
    design_path: Path
    variables: dict[str, Variable]
    objectives: list[tuple[str, str]]  # (metric, direction)
    constraints: list[tuple[str, float | None, float | None]]  # (metric, min, max)
    replicates: int
    trials: int
    overrides: list[str]
    seed: int
    confirm_duration: str | None
    confirm_seed: int | None
    base_seed: int = 1
    metrics: list[str] = field(default_factory=list)


def load_spec(path: str | Path) -> Spec:
    """The validated optimisation file ``path``; one `UserError` lists every problem with its key and line."""
    path = Path(path)
    source = read_yaml_source(path, "optimisation", "at least design:, variables: and objectives: (see "
                              "docs/optimise.md)", "optimisation keys (design:, variables:, objectives:, ...)")
    spec = _validate(source, path)
    if spec is not None and not source.problems:
        _check_against_design(spec, source)
    if source.problems:
        _raise(source, path)
    assert spec is not None
    return spec


def _raise(source: DesignSource, path: Path) -> None:
    raise_problems(source, str(path), "optimisation file", "docs/optimise.md")


def _validate(source: DesignSource, path: Path) -> Spec | None:
    from workbench.analysis.summary import TABLE

    try:
        raw = SpecFile.model_validate(source.data)
    except ValidationError as error:
        for problem in file_problems(error, SpecFile):
            source.problems.append(problem)
        return None
    problems = source.problems
    name = raw.name if raw.name is not None else re.sub(r"[^A-Za-z0-9_.-]", "_", path.stem)
    try:
        check_design_name(name)
    except ValueError as error:
        problems.append(Problem(("name",), str(error)))
    design_path = (path.resolve().parent / raw.design).resolve()
    if not design_path.is_file():
        problems.append(Problem(("design",), f"design file {design_path} not found; the path is relative to the "
                                             "optimisation file's folder"))
    variables: dict[str, Variable] = {}
    if not raw.variables:
        problems.append(Problem(("variables",), "is empty; list design keys with ranges, e.g. "
                                                "'part.parameters.cell_length: {min: 8 mm, max: 14 mm}'"))
    for key, value in raw.variables.items():
        variable = _variable(key, value, ("variables", key), problems)
        if variable is not None:
            variables[key] = variable
    known = sorted({key for key, *_ in TABLE} | {"n_spacings", "gbt_qualified_index", "gbt_multiple_index",
                                                 "gbt_miss_index", "peak_power", "cells_empty"})
    for index, entry in enumerate(raw.objectives):
        if entry.metric not in known:
            problems.append(Problem(("objectives", index, "metric"), f"unknown metric {entry.metric!r};"
                                    f"{did_you_mean(entry.metric, known)} metrics: {', '.join(known)}"))
    constraints = []
    for index, entry in enumerate(raw.constraints):
        if entry.metric not in known:
            problems.append(Problem(("constraints", index, "metric"), f"unknown metric {entry.metric!r};"
                                    f"{did_you_mean(entry.metric, known)} metrics: {', '.join(known)}"))
        if entry.max is None and entry.min is None:
            problems.append(Problem(("constraints", index), "give max: or min: (e.g. {metric: miss_index, max: 8})"))
        constraints.append((entry.metric, entry.min, entry.max))
    for index, text in enumerate(raw.set):
        key, sep, _ = text.partition("=")
        if not sep or not key.strip():
            problems.append(Problem(("set", index), f"{text!r}: write KEY=VALUE, e.g. run.duration=2s"))
        elif key.strip() in variables:
            problems.append(Problem(("set", index), f"{key.strip()} is also a variable; set it in one place only"))
        elif key.strip() == "run.random_seed":
            problems.append(Problem(("set", index), "the replicates set run.random_seed (one random fill each); "
                                                    "remove it from set"))
    if "run.random_seed" in variables:
        problems.append(Problem(("variables", "run.random_seed"), "the random fill is not a design variable; "
                                                                  "use replicates"))
    if problems:
        return None
    objectives = [(entry.metric, entry.direction) for entry in raw.objectives]
    metrics = list(dict.fromkeys([m for m, _ in objectives] + [c[0] for c in constraints]
                                 + ["qualified_index", "multiple_index", "miss_index", "n_spacings"]))
    return Spec(name=name, description=raw.description, path=path.resolve(), design_path=design_path,
                variables=variables, objectives=objectives, constraints=constraints, replicates=raw.replicates,
                trials=raw.trials, overrides=list(raw.set), seed=raw.seed, confirm_duration=raw.confirm.duration,
                confirm_seed=raw.confirm.seed, metrics=metrics)


def _variable(key: str, value: Any, at: tuple, problems: list[Problem]) -> Variable | None:
    if not isinstance(value, dict) or not {"min", "max"} <= set(value) or set(value) - {"min", "max", "integer"}:
        problems.append(Problem(at, f"give a range {{min: 8 mm, max: 14 mm}} (optionally 'integer: true'), got "
                                    f"{value!r}"))
        return None
    low, high = split_quantity(value["min"]), split_quantity(value["max"])
    if low is None or high is None:
        problems.append(Problem(at, "min and max must be numbers with an optional unit, e.g. 8 mm"))
        return None
    if low.unit != high.unit:
        problems.append(Problem(at, f"min and max must use the same unit (got {low.unit!r} and {high.unit!r})"))
        return None
    if not low.number < high.number:
        problems.append(Problem(at, f"min must be less than max (got {low.text()} and {high.text()})"))
        return None
    integer = value.get("integer", False)
    if not isinstance(integer, bool):
        problems.append(Problem(at + ("integer",), f"must be true or false, got {integer!r}"))
        return None
    if integer and (low.unit or low.number != int(low.number) or high.number != int(high.number)):
        problems.append(Problem(at, "an integer variable takes whole numbers without a unit, e.g. {min: 8, max: 16, "
                                    "integer: true}"))
        return None
    return Variable(key, low.number, high.number, low.unit, integer)


def _check_against_design(spec: Spec, source: DesignSource) -> None:
    """Each range inside its generator parameter's range, and the design loading at both ends of it."""
    from workbench.config import load_design
    from workbench.geometry.generators import REGISTRY
    from workbench.units import format_quantity, parse_quantity

    try:
        base = load_design(spec.design_path, spec.overrides, command_line=False)
    except UserError as error:
        source.problems.append(Problem(("set",), f"the design {spec.design_path.name} rejects it: "
                                                 f"{'; '.join(error.problems) or error.message}"))
        return
    spec.base_seed = base.run.random_seed
    generator = REGISTRY.get(base.part.generator or "")
    parameters = {p.name: p for p in generator.parameters} if generator is not None else {}
    for key, variable in spec.variables.items():
        at = ("variables", key)
        name = key.split(".", 2)[2] if key.startswith("part.parameters.") else None
        parameter = parameters.get(name) if name else None
        if name is not None and parameter is not None and parameter.kind not in ("choice", "text"):
            try:
                low = parse_quantity(variable.text(variable.low), parameter.kind)
                high = parse_quantity(variable.text(variable.high), parameter.kind)
            except UserError as error:
                source.problems.append(Problem(at, f"{error}"))
                continue
            outside = ((parameter.minimum is not None and low < parameter.minimum - 1e-12)
                       or (parameter.maximum is not None and high > parameter.maximum + 1e-12))
            if outside:
                source.problems.append(Problem(at, f"the range {variable.text(variable.low)} to "
                                                   f"{variable.text(variable.high)} goes outside the {generator.name} "
                                                   f"generator's {name} range, "
                                                   f"{format_quantity(parameter.minimum, parameter.kind)} to "
                                                   f"{format_quantity(parameter.maximum, parameter.kind)}; narrow it"))
                continue
        for bound in (variable.low, variable.high):
            try:
                load_design(spec.design_path, spec.overrides + [f"{key}={variable.text(bound)}"], command_line=False)
            except UserError as error:
                detail = "; ".join(error.problems) if error.problems else error.message
                source.problems.append(Problem(at, f"the design {spec.design_path.name} rejects "
                                                   f"{variable.text(bound)}: {detail}"))
                break


__all__ = ["DEFAULT_CONSTRAINTS", "Spec", "Variable", "load_spec"]
