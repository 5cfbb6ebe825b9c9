"""Material library: seeds and wall materials as engine `MaterialSpec`s, plus seed-wall pair tables.

The numbers live in ``workbench/data/materials.yaml`` (seeds, fertilisers, walls) and
``workbench/data/soils.yaml`` (soils), each value with a ``source:`` note; this module reads the files
(`LIBRARY_FILES`) once as one library (a pair may name materials of either file), validates it, and
hands out `MaterialSpec` / `PairSpec` objects. A design can override any
MaterialSpec field of a library material (``overrides``), e.g. a calibrated friction.
"""
from __future__ import annotations

import difflib
from dataclasses import fields, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from kernels.laws import Param, material_params
from kernels.scene import MaterialSpec, PairSpec
from workbench.errors import UserError

LIBRARY_FILE = Path(__file__).parent / "data" / "materials.yaml"
SOILS_FILE = LIBRARY_FILE.with_name("soils.yaml")
LIBRARY_FILES = (LIBRARY_FILE, SOILS_FILE)  # one library, split by kind of material

PARAMS = material_params()  # what every material has, and what the built-in contact laws read
SPEC_FIELDS = tuple(PARAMS)
PAIR_FIELDS = tuple(f.name for f in fields(PairSpec))
# keys of a library entry that are metadata, not MaterialSpec fields
METADATA_KEYS = ("role", "damage_energy", "angle_of_repose_deg", "literature", "source", "size", "shape")
ROLES = ("seed", "wall")


def _check_value(key: str, value: Any, where: str, params: dict[str, Param] = PARAMS) -> str | None:
    """Return a problem description if ``value`` is not admissible for material parameter ``key`` (its law's
    declared range)."""
    return params[key].problem(value, where)


def _validate_library(raw: Any, path: Path) -> tuple[dict[str, dict], dict[frozenset, dict]]:
    problems: list[str] = []
    if not isinstance(raw, dict) or not isinstance(raw.get("materials"), dict):
        raise UserError("the material library needs a 'materials:' mapping", file=str(path))
    materials: dict[str, dict] = {}
    for name, entry in raw["materials"].items():
        where = f"materials.{name}"
        if not isinstance(entry, dict):
            problems.append(f"{where}: must be a mapping of properties")
            continue
        unknown = set(entry) - set(SPEC_FIELDS) - set(METADATA_KEYS)
        problems += [f"{where}.{key}: unknown key; allowed: {', '.join(SPEC_FIELDS + METADATA_KEYS)}"
                     for key in sorted(unknown)]
        if entry.get("role") not in ROLES:
            problems.append(f"{where}.role: must be one of {ROLES}, got {entry.get('role')!r}")
        for key in SPEC_FIELDS:
            if key in entry:
                problem = _check_value(key, entry[key], where)
                if problem:
                    problems.append(problem)
        materials[str(name)] = entry
    pairs: dict[frozenset, dict] = {}
    for index, entry in enumerate(raw.get("pairs") or []):
        where = f"pairs[{index}]"
        between = entry.get("between") if isinstance(entry, dict) else None
        if not (isinstance(between, list) and len(between) == 2):
            problems.append(f"{where}.between: must list two material names")
            continue
        for name in between:
            if name not in raw["materials"]:
                problems.append(f"{where}.between: unknown material {name!r}")
        key = frozenset(between)
        if key in pairs:
            problems.append(f"{where}: pair {between} is listed twice; keep one entry")
        unknown = set(entry) - set(PAIR_FIELDS) - {"between", "source"}
        problems += [f"{where}.{k}: unknown key; allowed: {', '.join(PAIR_FIELDS)}" for k in sorted(unknown)]
        for k in PAIR_FIELDS:
            if k in entry:
                problem = _check_value(k, entry[k], where)
                if problem:
                    problems.append(problem)
        pairs[key] = entry
    if problems:
        raise UserError("the material library has errors; fix these entries", file=str(path), problems=problems)
    return materials, pairs


@lru_cache(maxsize=4)
def _library(paths: tuple[Path, ...] = LIBRARY_FILES) -> tuple[dict[str, dict], dict[frozenset, dict]]:
    """The library files merged: their materials (a name in two files is an error) and their pairs."""
    merged: dict[str, Any] = {"materials": {}, "pairs": []}
    for path in paths:
        with open(path, encoding="utf-8") as handle:
            raw = yaml.safe_load(handle)
        if not isinstance(raw, dict) or not isinstance(raw.get("materials"), dict):
            raise UserError("a material library file needs a 'materials:' mapping", file=str(path))
        twice = sorted(set(raw["materials"]) & set(merged["materials"]))
        if twice:
            raise UserError(f"material(s) {', '.join(twice)} are defined in two library files; keep one entry",
                            file=str(path))
        merged["materials"].update(raw["materials"])
        merged["pairs"] += list(raw.get("pairs") or [])
    return _validate_library(merged, paths[0].parent)


def _entry(name: str) -> dict:
    materials, _ = _library()
    if name not in materials:
        close = difflib.get_close_matches(str(name), list(materials), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise UserError(
            f"unknown material {name!r}.{hint} Library materials: {', '.join(materials)} "
            f"(add new ones to {LIBRARY_FILE.name} or {SOILS_FILE.name}, or override a library material's fields)"
        )
    return materials[name]


def material_names() -> list[str]:
    """Names of all library materials, seeds first then walls, in file order."""
    materials, _ = _library()
    return [n for r in ROLES for n, e in materials.items() if e["role"] == r]


def material_info(name: str) -> dict[str, Any]:
    """Metadata of a library material: role, damage_energy, angle_of_repose_deg, literature, source, and for
    granular materials that have one, the size and shape a design should use."""
    entry = _entry(name)
    return {key: entry[key] for key in METADATA_KEYS if key in entry}


def get_material(name: str, overrides: dict[str, float] | None = None,
                 params: dict[str, Param] | None = None) -> MaterialSpec:
    """The library material ``name`` as a MaterialSpec, with ``overrides`` (material parameter names)
    applied. ``params``: the parameters an override may set (default: those of the built-in laws; a run
    passes its laws', ``kernels.laws.material_params``); one that is not a MaterialSpec field goes to
    ``extra``.

    Unknown names raise UserError with a did-you-mean hint; unknown or inadmissible override keys raise
    UserError listing every problem.
    """
    entry = _entry(name)
    spec = MaterialSpec(name=name, **{k: float(entry[k]) for k in SPEC_FIELDS if k in entry})
    if not overrides:
        return spec
    params = PARAMS if params is None else params
    allowed = tuple(params)
    problems = []
    for key, value in overrides.items():
        if key not in params:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(f"{key}: not a material property{hint}; allowed: {', '.join(allowed)}")
            continue
        problem = _check_value(key, value, "overrides", params)
        if problem:
            problems.append(problem)
    if problems:
        raise UserError(f"invalid overrides for material {name!r}", problems=problems)
    extra = {k: float(v) for k, v in overrides.items() if k not in SPEC_FIELDS}
    return replace(spec, **{k: float(v) for k, v in overrides.items() if k in SPEC_FIELDS},
                   extra={**spec.extra, **extra})


def pair_spec(a: str, b: str) -> PairSpec:
    """Pair-table values for materials ``a`` and ``b`` (order-independent); None where the table is silent."""
    _entry(a)
    _entry(b)
    _, pairs = _library()
    entry = pairs.get(frozenset((a, b)), {})
    return PairSpec(**{k: (float(entry[k]) if k in entry else None) for k in PAIR_FIELDS})


__all__ = ["LIBRARY_FILE", "LIBRARY_FILES", "SOILS_FILE", "get_material", "material_info", "material_names",
           "pair_spec"]
