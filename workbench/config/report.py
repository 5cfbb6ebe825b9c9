"""Turning validation failures into problems a user can act on: dotted key, line, what to do."""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from workbench.config.fields import did_you_mean
from workbench.config.source import DesignSource, KeyPath, Problem
from workbench.errors import UserError


def dotted(path: KeyPath) -> str:
    """``("granular", "particles", 0, "radius")`` -> ``"granular.particles[0].radius"``."""
    text = ""
    for step in path:
        text += f"[{step}]" if isinstance(step, int) else (f".{step}" if text else str(step))
    return text


def _unwrap(annotation: Any) -> Any:
    """The model, dict or list type inside ``Annotated[...]`` / ``Optional[...]``."""
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin is typing.Union or origin is types.UnionType:
            options = [a for a in typing.get_args(annotation) if a is not type(None)]
            annotation = options[0]
        else:
            return annotation


def keys_at(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """The keys the section ``model`` allows at ``loc`` (empty when ``loc`` does not lead to a mapping)."""
    annotation: Any = model
    for step in loc:
        annotation = _unwrap(annotation)
        origin = typing.get_origin(annotation)
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            if step not in annotation.model_fields:
                return []
            annotation = annotation.model_fields[step].annotation
        elif origin is dict:
            annotation = typing.get_args(annotation)[1]
        elif origin in (list, tuple):
            annotation = typing.get_args(annotation)[0]
        else:
            return []
    annotation = _unwrap(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [name for name in annotation.model_fields if name != "source_path"]
    return []


def unknown_key_message(key: object, allowed: list[str]) -> str:
    hint = did_you_mean(key, allowed)
    message = f"unknown key;{hint}" if hint else "unknown key."
    return message + (f" Keys allowed here: {', '.join(allowed)}." if allowed else "")


def _describe(error: dict[str, Any], model: type[BaseModel]) -> str:
    kind, loc, value = error["type"], tuple(error["loc"]), error.get("input")
    if kind == "extra_forbidden":
        return unknown_key_message(loc[-1], keys_at(model, loc[:-1]))
    if kind == "missing":
        return f"is required; add '{loc[-1]}:' here (see docs/design-format.md)"
    if kind == "value_error":
        return str(error["ctx"]["error"]) if "ctx" in error else error["msg"]
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"must be a mapping of keys (key: value ...), got {value!r}"
    message = error["msg"].replace("Input should be", "must be")
    return f"{message}, got {value!r}"


def problems_from(error: ValidationError, model: type[BaseModel], prefix: KeyPath = ()) -> list[Problem]:
    """One `Problem` per pydantic error of validating ``model``; paths start with ``prefix``."""
    problems = []
    for item in error.errors():
        path = prefix + tuple(item["loc"])
        problems.append(Problem(path, _describe(item, model)))
    return problems


def format_problem(problem: Problem, source: DesignSource) -> str:
    """``"part.parameters.wheel_diameter (line 7): must be at least 20 mm, got 5 mm"``."""
    origin = source.origin(problem.path)
    key = dotted(problem.path)
    label = f"{key} ({origin})" if key and origin else key or origin
    return f"{label}: {problem.message}" if label else problem.message


def file_problems(error: ValidationError, model: type[BaseModel]) -> list[Problem]:
    """`problems_from` for a whole input file's model: an unknown top-level key lists the keys allowed."""
    problems = problems_from(error, model)
    for problem in problems:
        if problem.message.startswith("unknown key") and len(problem.path) == 1:
            problem.message = unknown_key_message(problem.path[0], list(model.model_fields))
    return problems


def raise_problems(source: DesignSource, file: str | None, what: str = "design", see: str | None = None) -> None:
    """One `UserError` listing every problem (sorted by line), if there are any; ``what`` names the kind of
    file in the headline ("study", "requirements", ...), ``see`` the document to read."""
    if not source.problems:
        return

    def line_of(problem: Problem) -> int:
        origin = source.origin(problem.path)
        return int(origin[5:]) if origin.startswith("line ") else 10**9

    ordered = sorted(source.problems, key=line_of)
    count = len(ordered)
    headline = f"{count} problem{'s' if count > 1 else ''} in the {what}; fix {'them' if count > 1 else 'it'} " \
               f"and run again{f' (see {see})' if see else ''}"
    raise UserError(headline, file=file, problems=[format_problem(p, source) for p in ordered])
