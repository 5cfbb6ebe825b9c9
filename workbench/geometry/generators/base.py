"""The generator contract: parameters with SI defaults and ranges, and a `build` that returns a part.

A generator turns a complete set of SI parameter values into a `PartGeometry`. `check_values` is the one
check of a generator's parameters: it fills defaults and checks names, types, units, ranges and choices,
returning every problem at once by parameter name; the design loader (`workbench.config.checks`) turns
those into its problem list with the file and line, `resolve_values` into a `UserError` for programs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from workbench.errors import UserError, did_you_mean
from workbench.geometry import Annotation, PartGeometry, Point
from workbench.units import convert_quantity, format_quantity

DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class Parameter:
    """One dimension or setting of a generator. ``default``, ``minimum`` and ``maximum`` are SI."""

    name: str
    kind: str  # units kind: "length", "angle", "angular_speed", "speed", "time", "count", "choice",
    # "dimensionless", "text"
    default: float | int | str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    gui: bool = False  # shown as a slider/selector in the interactive window
    doc: str = ""


@runtime_checkable
class Generator(Protocol):
    name: str
    title: str
    parameters: list[Parameter]

    def build(self, values: dict[str, Any]) -> PartGeometry: ...


def parameter_value(parameter: Parameter, value: Any) -> Any:
    """One parameter's value in SI (a number, or a string with a unit: "70 mm"), checked against the
    parameter's kind, range or choices; ``ValueError`` says what is wrong, to be shown after its name."""
    if parameter.kind == "choice":
        if isinstance(value, str) and value in parameter.choices:
            return value
        hint = did_you_mean(value, parameter.choices)
        raise ValueError(f"{value!r} is not one of {', '.join(parameter.choices)};{hint}".rstrip(";"))
    if parameter.kind == "text":
        if not isinstance(value, str):
            raise ValueError(f"must be text, got {value!r}")
        return value
    if parameter.kind == "count":  # may start at 0, unlike a count of seeds
        number = convert_quantity(value, "dimensionless", ge=parameter.minimum, le=parameter.maximum)
        if number != int(number):
            raise ValueError(f"must be a whole number, got {value!r}")
        return int(number)
    return convert_quantity(value, parameter.kind, ge=parameter.minimum, le=parameter.maximum)


def check_values(generator: Generator, values: dict[str, Any] | None) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """Every parameter's SI value (defaults filled in; a bad one left out) and every problem, as
    (parameter name, what is wrong): unknown names, types, units, ranges and choices, all at once."""
    given = dict(values or {})
    names = [p.name for p in generator.parameters]
    problems = [(key, f"{generator.name} has no parameter {key!r};{did_you_mean(key, names)} "
                      f"Its parameters: {', '.join(names)}.") for key in given if key not in names]
    resolved: dict[str, Any] = {}
    for parameter in generator.parameters:
        try:
            resolved[parameter.name] = parameter_value(parameter, given.get(parameter.name, parameter.default))
        except ValueError as error:
            problems.append((parameter.name, str(error)))
    return resolved, problems


def resolve_values(generator: Generator, values: dict[str, Any] | None) -> dict[str, Any]:
    """`check_values` for a program's call: the values, or one `UserError` listing every problem."""
    resolved, problems = check_values(generator, values)
    if problems:
        raise UserError(f"invalid parameters for generator {generator.name!r}",
                        problems=[f"{name}: {message}" for name, message in problems])
    return resolved


def impossible(message: str) -> UserError:
    """An error for a combination of parameters that cannot be built; the message names them."""
    return UserError(message)


def mm(value: float) -> str:
    """A length for a generator's message, to 4 significant digits: "12.5 mm"."""
    return format_quantity(value, "length", digits=4)


def dimension(label: str, p0: Point, p1: Point) -> Annotation:
    return Annotation(label, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])))


def polar(radius: float, angle: float, center: Point = (0.0, 0.0)) -> Point:
    return (center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle))


def box_domain(bounds: tuple[float, float, float, float], margin: float) -> tuple[float, float, float, float]:
    xmin, ymin, xmax, ymax = bounds
    return (xmin - margin, ymin - margin, xmax + margin, ymax + margin)
