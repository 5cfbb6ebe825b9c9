"""Physical quantities in design files: "140 mm", "30 rpm", "2*pi rad/s" -> SI floats, and back.

Rules (documented in docs/design-format.md):

* A plain number (YAML ``0.06`` or the string ``"0.06"``) is already SI: metres, seconds, radians, kg ...
* A string is ``<expression> <unit>``; the space is optional (``70mm``). The expression is evaluated by a
  small safe evaluator: numbers, ``+ - * / **``, parentheses and the names ``pi`` and ``e``; nothing else.
* Each *kind* (length, time, angular_speed ...) accepts its own units; a unit of another kind is an error
  that says which units the kind accepts. Units are case-sensitive (``MPa`` is not ``mPa``), but a
  differently-cased spelling is accepted when it can only mean one unit (``RPM``, ``hz``).
* ``count`` takes a positive whole number without unit; ``dimensionless`` takes a number or a percentage.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from typing import Callable

from workbench.errors import UserError

__all__ = [
    "KINDS", "QuantityError", "convert_quantity", "evaluate_expression", "format_quantity", "is_dimensional",
    "kind_name", "parse_quantity",
    "plain_number", "suggested_unit", "unit_names",
]

_DEG = math.pi / 180.0
_RPM = 2.0 * math.pi / 60.0

# kind -> {unit spelling: SI factor}. The first spelling of each kind is its SI unit.
_UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "km": 1e3, "in": 0.0254, "ft": 0.3048},
    "area": {"m^2": 1.0, "mm^2": 1e-6, "cm^2": 1e-4},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": _DEG, "rev": 2.0 * math.pi},
    "angular_speed": {"rad/s": 1.0, "rpm": _RPM, "r/min": _RPM, "rev/min": _RPM, "rev/s": 2.0 * math.pi,
                      "deg/s": _DEG},
    "speed": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2, "km/h": 1.0 / 3.6},
    "acceleration": {"m/s^2": 1.0, "mm/s^2": 1e-3},
    "density": {"kg/m^3": 1.0, "g/cm^3": 1e3},
    "stiffness": {"N/m": 1.0, "kN/m": 1e3, "N/mm": 1e3, "MN/m": 1e6},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9, "N/m^2": 1.0, "N/mm^2": 1e6},
    "stiffness_per_area": {"Pa/m": 1.0, "kPa/m": 1e3, "MPa/m": 1e6, "GPa/m": 1e9, "N/m^3": 1.0},  # bond springs
    "mass": {"kg": 1.0, "g": 1e-3, "mg": 1e-6},
    "force": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "energy": {"J": 1.0, "mJ": 1e-3, "uJ": 1e-6, "kJ": 1e3, "N*m": 1.0},
    "frequency": {"Hz": 1.0, "kHz": 1e3, "1/s": 1.0, "/s": 1.0, "1/min": 1.0 / 60.0, "/min": 1.0 / 60.0},
    "dimensionless": {"%": 0.01},
    "count": {},
}
KINDS: tuple[str, ...] = tuple(_UNITS)

_KIND_NAMES = {
    "length": "a length", "area": "an area", "time": "a time", "angle": "an angle",
    "angular_speed": "an angular speed", "speed": "a speed", "acceleration": "an acceleration",
    "density": "a density", "stiffness": "a stiffness", "pressure": "a pressure (or modulus)",
    "stiffness_per_area": "a stiffness per area",
    "mass": "a mass", "force": "a force", "energy": "an energy", "frequency": "a frequency (or rate)",
    "dimensionless": "a plain number", "count": "a whole number",
}

# spelling -> (kind, factor), over all kinds (spellings are unique across kinds)
_ALL_UNITS: dict[str, tuple[str, float]] = {
    spelling: (kind, factor) for kind, table in _UNITS.items() for spelling, factor in table.items()
}
_BY_LOWER: dict[str, list[str]] = {}
for _spelling in _ALL_UNITS:
    _BY_LOWER.setdefault(_spelling.lower(), []).append(_spelling)


class QuantityError(UserError):
    """A value that is not a valid quantity of the expected kind. ``reason`` is the message without ``where``."""

    def __init__(self, reason: str, *, where: str = ""):
        self.reason = reason
        self.where = where
        super().__init__(f"{where}: {reason}" if where else reason)


def unit_names(kind: str) -> tuple[str, ...]:
    """The unit spellings accepted for ``kind`` (SI unit first)."""
    _check_kind(kind)
    return tuple(_UNITS[kind])


def kind_name(kind: str) -> str:
    """``kind`` in words: "a length", "an angular speed"."""
    _check_kind(kind)
    return _KIND_NAMES[kind]


def is_dimensional(kind: str) -> bool:
    """True for kinds with units (length, time ...), False for ``count`` and ``dimensionless``."""
    _check_kind(kind)
    return kind not in ("count", "dimensionless")


# the unit a plain number typed for a kind most likely meant (what drawings and data sheets use)
_LIKELY_UNIT = {"time": "s", "pressure": "MPa", "mass": "g"}


def suggested_unit(kind: str) -> str:
    """The unit to suggest for a number given without one: ``mm`` for a length, ``rpm`` for a speed ..."""
    _check_kind(kind)
    return _LIKELY_UNIT.get(kind) or _DISPLAY_UNIT.get(kind) or next(iter(_UNITS[kind]), "")


def plain_number(value: object) -> float | None:
    """The number ``value`` is when it has no unit (``70``, ``0.5``, ``"60/4"``), else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str) and _normal_unit(value) is None and _split(value)[1] is None:
        try:
            return evaluate_expression(value)
        except ValueError:
            return None
    return None


# --------------------------------------------------------------------------- safe arithmetic

_MAX_EXPRESSION_CHARS = 200
_MAX_EXPONENT = 1000.0
_NAMES = {"pi": math.pi, "e": math.e}
_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.Pow: math.pow,
}
_UNARY: dict[type, Callable[[float], float]] = {ast.UAdd: operator.pos, ast.USub: operator.neg}


def evaluate_expression(text: str) -> float:
    """Value of an arithmetic expression: numbers, + - * / **, parentheses, pi and e. Nothing else.

    Raises ``ValueError`` with a readable reason for anything else (names, calls, attribute access,
    exponents beyond 1000, overflow, division by zero). Works on floats only, so it cannot hang.
    """
    text = text.strip()
    if not text:
        raise ValueError("there is no number")
    if len(text) > _MAX_EXPRESSION_CHARS:
        raise ValueError(f"the expression is longer than {_MAX_EXPRESSION_CHARS} characters")
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise ValueError(f"{text!r} is not a number or arithmetic expression") from None
    try:
        value = _evaluate(tree.body)
    except ZeroDivisionError:
        raise ValueError(f"{text!r} divides by zero") from None
    except (OverflowError, RecursionError):
        raise ValueError(f"{text!r} is too large") from None
    if not math.isfinite(value):
        raise ValueError(f"{text!r} is not a finite number")
    return value


def _evaluate(node: ast.AST) -> float:
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ValueError(f"{node.value!r} is not a number")
        return float(node.value)
    if isinstance(node, ast.Name):
        if node.id not in _NAMES:
            raise ValueError(f"unknown name {node.id!r} (only pi and e may be used in arithmetic)")
        return _NAMES[node.id]
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _UNARY[type(node.op)](_evaluate(node.operand))
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left, right = _evaluate(node.left), _evaluate(node.right)
        if isinstance(node.op, ast.Pow) and abs(right) > _MAX_EXPONENT:
            raise ValueError(f"exponent {right:g} is too large (at most {_MAX_EXPONENT:g})")
        try:
            return _BINARY[type(node.op)](left, right)
        except ValueError:  # math.pow of a negative base with a fractional exponent
            raise ValueError(f"{left:g} ** {right:g} is not a real number") from None
    what = type(node).__name__
    raise ValueError(f"{what} is not allowed in a value (only numbers, + - * / ** ( ), pi and e)")


# --------------------------------------------------------------------------- parsing

_SUPERSCRIPTS = {"\u00b2": "^2", "\u00b3": "^3", "\u00b5": "u", "\u03bc": "u", "\u00b0": "deg"}
_OPERATOR_SPACES = re.compile(r"\s*([/*^])\s*")  # "kg / m ^ 3" -> "kg/m^3"
_BARE_POWER = re.compile(r"(?<=[A-Za-z])([23])(?![0-9])")  # m3 -> m^3, s2 -> s^2


def _normal_unit(text: str) -> str | None:
    """The canonical spelling of a unit written as ``text``, or None if it is not a unit."""
    unit = _OPERATOR_SPACES.sub(r"\1", text.strip()).replace("**", "^")
    for old, new in _SUPERSCRIPTS.items():
        unit = unit.replace(old, new)
    unit = _BARE_POWER.sub(r"^\1", unit)
    if unit in _ALL_UNITS:
        return unit
    matches = _BY_LOWER.get(unit.lower(), [])
    return matches[0] if len(matches) == 1 else None


def _split(text: str) -> tuple[str, str | None]:
    """Split ``"2*pi rad/s"`` into expression and canonical unit (None when there is no unit)."""
    for start in range(1, len(text)):
        head, tail = text[:start], text[start:]
        if head[-1].isalpha() and tail[0].isalpha():  # "furlong" does not end in the unit "g"
            continue
        unit = _normal_unit(tail)
        if unit is not None and head.strip():
            return head, unit
    return text, None


def _check_kind(kind: str) -> None:
    if kind not in _UNITS:
        raise ValueError(f"unknown quantity kind {kind!r}; kinds are {', '.join(KINDS)}")


def _accepted(kind: str) -> str:
    if kind == "count":
        return "write a whole number without unit, e.g. 300"
    if kind == "dimensionless":
        return "write a plain number (0.4) or a percentage (40 %)"
    return f"write a number (SI) or a number with one of: {', '.join(_UNITS[kind])}"


def parse_quantity(value: object, kind: str, *, where: str = "") -> float:
    """The SI value of ``value`` as a quantity of ``kind``.

    Numbers are taken as SI. Strings are ``"<expression> <unit>"`` (see the module doc). ``count``
    returns an ``int`` >= 1. Raises `QuantityError` (a `UserError`) naming ``where``, the value and
    the accepted units.
    """
    _check_kind(kind)
    if value is None:
        raise QuantityError(f"a value is required; {_accepted(kind)}", where=where)
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        got = "true/false" if isinstance(value, bool) else f"a {type(value).__name__}"
        raise QuantityError(f"expected {_KIND_NAMES[kind]}, got {got} ({value!r}); {_accepted(kind)}",
                            where=where)
    if isinstance(value, str):
        number = _parse_text(value, kind, where)
    else:
        number = float(value)
        if not math.isfinite(number):
            raise QuantityError(f"{value!r} is not a finite number", where=where)
    if kind == "count":
        return _as_count(number, value, where)
    return number


def convert_quantity(value: object, kind: str, *, gt: float | None = None, ge: float | None = None,
                     lt: float | None = None, le: float | None = None) -> float:
    """``parse_quantity`` plus bounds, raising ``ValueError`` with a unit-aware message."""
    try:
        number = parse_quantity(value, kind)
    except QuantityError as error:
        raise ValueError(error.reason) from None
    shown = format_quantity(number, kind)
    if gt is not None and not number > gt:
        raise ValueError(f"must be greater than {format_quantity(gt, kind)}, got {shown}")
    if ge is not None and not number >= ge:
        raise ValueError(f"must be at least {format_quantity(ge, kind)}, got {shown}")
    if lt is not None and not number < lt:
        raise ValueError(f"must be less than {format_quantity(lt, kind)}, got {shown}")
    if le is not None and not number <= le:
        raise ValueError(f"must be at most {format_quantity(le, kind)}, got {shown}")
    return number


def _parse_text(text: str, kind: str, where: str) -> float:
    if _normal_unit(text) is not None:
        raise QuantityError(f"{text!r} has a unit but no number; {_accepted(kind)}", where=where)
    expression, unit = _split(text)
    try:
        number = evaluate_expression(expression)
    except ValueError as failure:
        error = failure
        head, _, last_word = text.strip().rpartition(" ")
        if unit is None and head and _is_expression(head):
            error = ValueError(f"{last_word!r} is not a known unit")
        raise QuantityError(f"cannot read {text!r}: {error}; {_accepted(kind)}", where=where) from None
    if unit is None:
        return number
    unit_kind, factor = _ALL_UNITS[unit]
    if unit_kind != kind:
        raise QuantityError(
            f"{text!r} is {_KIND_NAMES[unit_kind]}, but {_KIND_NAMES[kind]} is expected; {_accepted(kind)}",
            where=where,
        )
    return number * factor


def _is_expression(text: str) -> bool:
    try:
        evaluate_expression(text)
    except ValueError:
        return False
    return True


def _as_count(number: float, original: object, where: str) -> int:
    if number != int(number) or number < 1:
        raise QuantityError(f"{original!r} is not a positive whole number; {_accepted('count')}", where=where)
    return int(number)


# --------------------------------------------------------------------------- formatting

_DISPLAY_UNIT = {
    "length": "mm", "area": "mm^2", "angle": "deg", "angular_speed": "rpm", "speed": "m/s",
    "acceleration": "m/s^2", "density": "kg/m^3", "stiffness": "N/m", "force": "N", "energy": "J",
    "frequency": "Hz",
}
# kinds whose display unit depends on magnitude: (threshold, unit), largest first; last one is the fallback
_SCALED_UNITS = {
    "time": ((0.01, "s"), (1e-5, "ms"), (0.0, "us")),
    "pressure": ((1e9, "GPa"), (1e6, "MPa"), (1e3, "kPa"), (0.0, "Pa")),
    "stiffness_per_area": ((1e9, "GPa/m"), (1e6, "MPa/m"), (1e3, "kPa/m"), (0.0, "Pa/m")),
    "mass": ((1.0, "kg"), (0.0, "g")),
}


def format_quantity(value: float, kind: str | None = None, *, digits: int = 6, unit: str | None = None) -> str:
    """``value`` (SI) written in the unit people use for ``kind``: 0.06 -> "60 mm", 3.1416 -> "30 rpm".

    ``parse_quantity(format_quantity(x, kind), kind)`` gives ``x`` back to ``digits`` significant digits.
    ``unit`` (one of the spellings of `unit_names`) writes it in that unit instead; the kind may then be
    left out (a colour bar's "0.25 m/s" knows its unit, not its kind).
    """
    if unit is not None:
        if unit not in _ALL_UNITS or (kind is not None and _ALL_UNITS[unit][0] != kind):
            raise ValueError(f"unknown unit {unit!r}" + (f" for {kind}" if kind else ""))
        return f"{value / _ALL_UNITS[unit][1]:.{digits}g} {unit}"
    if kind is None:
        raise ValueError("format_quantity needs a kind or a unit")
    _check_kind(kind)
    if kind == "count":
        return str(int(value))
    if kind == "dimensionless":
        return f"{value:.{digits}g}"
    unit = _DISPLAY_UNIT.get(kind)
    if unit is None:
        magnitude = abs(value)
        unit = next((u for threshold, u in _SCALED_UNITS[kind] if magnitude >= threshold and magnitude != 0),
                    _SCALED_UNITS[kind][0][1])
    return f"{value / _UNITS[kind][unit]:.{digits}g} {unit}"
