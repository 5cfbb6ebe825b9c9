"""Laboratory tests of a soil material for calibration: the direct shear box (`workbench.lab.shear_box`) and
the Brazilian disc of a bonded specimen (`workbench.lab.brazilian`), each described by a small YAML file
(``test: shear_box`` or ``test: brazilian``, see designs/soil/) and run by `run_lab` (``workbench lab``).

A lab test is not a part design: its scene holds a free loading cap or platens that the design format has
no word for, so it builds its `kernels.scene.Scene` itself, from the material library and the same contact
laws a design names. Output: ``metrics.json`` (SI values; ``units`` names each key's unit), ``series.csv``
and a plot, in ``runs/<name>`` unless another folder is given.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

import yaml

from workbench.errors import UserError
from workbench.units import QuantityError, parse_quantity

TESTS = ("shear_box", "brazilian")


class Reader:
    """Typed reads of a lab file's keys, each error naming the file and the key (exit code 2)."""

    def __init__(self, data: dict[str, Any], file: str):
        self.data, self.file, self.used = data, file, {"test", "name", "description"}

    def fail(self, key: str, text: str) -> UserError:
        return UserError(f"{key}: {text}", file=self.file)

    def get(self, key: str, default: Any = None) -> Any:
        self.used.add(key.split(".")[0])
        value: Any = self.data
        for part in key.split("."):
            if not isinstance(value, dict):
                raise self.fail(key, f"{part!r} must sit under a mapping")
            if part not in value:
                return default
            value = value[part]
        return value

    def quantity(self, key: str, kind: str, default: Any = None, *, gt: float | None = None,
                 ge: float | None = None) -> float:
        value = self.get(key, default)
        try:
            number = parse_quantity(value, kind, where=key)
        except QuantityError as error:
            raise UserError(str(error), file=self.file) from None
        if gt is not None and not number > gt:
            raise self.fail(key, f"must be greater than {gt:g} (SI), got {value!r}")
        if ge is not None and not number >= ge:
            raise self.fail(key, f"must be at least {ge:g} (SI), got {value!r}")
        return float(number)

    def material(self):
        """The library material of ``material`` with ``overrides`` applied (errors naming this file)."""
        from workbench.materials import get_material

        name = self.get("material")
        if not isinstance(name, str):
            raise self.fail("material", f"a library soil material name, got {name!r}")
        try:
            return get_material(name, dict(self.mapping("overrides")))
        except UserError as error:
            raise UserError(error.message, file=self.file, problems=error.problems) from None

    def mapping(self, key: str) -> dict[str, Any]:
        value = self.get(key, {}) or {}
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a mapping, got {value!r}")
        return value

    def check_unused(self, allowed: tuple[str, ...]) -> None:
        unknown = sorted(set(self.data) - set(allowed) - {"test", "name", "description"})
        if unknown:
            raise UserError(f"unknown key(s) {', '.join(unknown)}; a {self.data.get('test')} file takes "
                            f"{', '.join(allowed)}", file=self.file)


def read_lab_file(path: Path, sets: list[str] | None = None) -> tuple[str, dict[str, Any]]:
    """The test name and the data of a lab YAML file, ``sets`` (``key.sub=value``) applied."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise UserError(f"cannot read the lab test file ({error.strerror})", file=str(path)) from None
    except yaml.YAMLError as error:
        raise UserError(f"not valid YAML: {error}", file=str(path)) from None
    if not isinstance(data, dict):
        raise UserError("a lab test file is a mapping with a 'test:' key", file=str(path))
    for item in sets or []:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UserError(f"--set {item!r}: write key=value, e.g. normal_stresses=[10 kPa, 20 kPa]")
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UserError(f"--set {item!r}: {part} is not a mapping", file=str(path))
        node[parts[-1]] = yaml.safe_load(text)
    test = data.get("test")
    if test not in TESTS:
        raise UserError(f"test: must be one of {', '.join(TESTS)}, got {test!r}", file=str(path))
    if not isinstance(data.get("name", ""), str) or "/" in str(data.get("name", "")):
        raise UserError(f"name: a plain name (no '/'), got {data.get('name')!r}", file=str(path))
    return str(test), data


def runner(test: str) -> Callable[[dict[str, Any], str, Path, bool], dict[str, Any]]:
    if test == "shear_box":
        from workbench.lab.shear_box import run_file
    else:
        from workbench.lab.brazilian import run_file
    return run_file


def run_lab(path: Path, out: Path | None = None, sets: list[str] | None = None, quiet: bool = False) -> Path:
    """Run the lab test of ``path`` into ``out`` (default runs/<name>); returns the metrics.json path."""
    test, data = read_lab_file(path, sets)
    folder = Path(out) if out is not None else Path("runs") / str(data.get("name") or Path(path).stem)
    folder.mkdir(parents=True, exist_ok=True)
    metrics = runner(test)(data, str(path), folder, quiet)
    target = folder / "metrics.json"
    tmp = target.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(target)
    return target


__all__ = ["TESTS", "Reader", "read_lab_file", "run_lab"]
