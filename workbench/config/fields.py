"""Field types of design sections: quantities with units, vectors, polygons and named choices.

Each type is an ``Annotated`` type whose before-validator does all the work and raises ``ValueError`` with
a message that reads well after the dotted key (pydantic collects those errors with their location).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Callable

from pydantic import BaseModel, BeforeValidator, ConfigDict

from workbench.errors import did_you_mean
from workbench.units import convert_quantity, format_quantity


class Section(BaseModel):
    """Base of every design section: unknown keys are errors, assignment is validated."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


@dataclass(frozen=True)
class QuantityKind:
    """Marks a field's units kind in its ``Annotated`` metadata (read by `workbench.config.loading`)."""

    kind: str


def quantity(kind: str, **bounds: float) -> Any:
    """A float field of ``kind`` (an int for ``count``) given as a number (SI) or a unit string."""
    python_type = int if kind == "count" else float
    return Annotated[python_type, BeforeValidator(lambda value: convert_quantity(value, kind, **bounds)),
                     QuantityKind(kind)]


def _components(value: Any, size: int, what: str) -> list[Any]:
    if not isinstance(value, (list, tuple)) or len(value) != size:
        raise ValueError(f"must be a list of {size} {what}, e.g. [{', '.join(['0 mm'] * size)}], got {value!r}")
    return list(value)


def convert_vector(value: Any, kind: str, size: int = 2) -> tuple[float, ...]:
    """A list of ``size`` quantities of ``kind``, each with its own unit: ``[2 mm, 0 mm]``."""
    numbers = []
    for index, component in enumerate(_components(value, size, "values")):
        try:
            numbers.append(convert_quantity(component, kind))
        except ValueError as error:
            raise ValueError(f"item {index + 1} of {size}: {error}") from None
    return tuple(numbers)


def vector(kind: str, size: int = 2) -> Any:
    python_type = int if kind == "count" else float
    return Annotated[tuple[(python_type,) * size], BeforeValidator(lambda value: convert_vector(value, kind, size)),
                     QuantityKind(kind)]


def convert_polygon(value: Any) -> list[tuple[float, float]]:
    """At least three [x, y] corners (lengths) forming a simple polygon with area."""
    if not isinstance(value, (list, tuple)) or len(value) < 3:
        raise ValueError(f"must be a list of at least 3 corners [[x, y], ...] (lengths), got {value!r}")
    corners = []
    for index, corner in enumerate(value):
        try:
            x, y = convert_vector(corner, "length")
        except ValueError as error:
            raise ValueError(f"corner {index + 1}: {error}") from None
        corners.append((x, y))
    from shapely.geometry import Polygon  # imported here: shapely is slow to import

    shape = Polygon(corners)
    if not shape.is_valid or shape.area <= 0.0:
        raise ValueError("the corners must form a simple polygon with an area (edges must not cross; list "
                         "the corners in order around the outline)")
    return corners


def convert_box(value: Any) -> tuple[float, float, float, float]:
    xmin, ymin, xmax, ymax = convert_vector(value, "length", 4)
    if not (xmin < xmax and ymin < ymax):
        raise ValueError("must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax, got "
                         f"[{', '.join(format_quantity(v, 'length') for v in (xmin, ymin, xmax, ymax))}]")
    return xmin, ymin, xmax, ymax


def convert_choice(value: Any, options: tuple[str, ...]) -> str:
    if isinstance(value, str) and value in options:
        return value
    raise ValueError(f"{value!r} is not one of {', '.join(options)};{did_you_mean(value, options)}".rstrip(";"))


def choice(*options: str) -> Any:
    """A string field that must be one of ``options`` (unknown values get a "did you mean")."""
    return Annotated[str, BeforeValidator(lambda value: convert_choice(value, options))]


def converted(function: Callable[[Any], Any], python_type: Any) -> Any:
    return Annotated[python_type, BeforeValidator(function)]


Polygon = Annotated[list[tuple[float, float]], BeforeValidator(convert_polygon), QuantityKind("length")]
Box = Annotated[tuple[float, float, float, float], BeforeValidator(convert_box), QuantityKind("length")]
