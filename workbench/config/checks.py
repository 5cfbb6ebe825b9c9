"""Rules of a design that span several keys, the generator registry, the material library or files.

Each check appends `Problem`s (with the key path to blame) instead of stopping at the first one.
The registry and the library are imported lazily: they are other modules' data, loaded on first use.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from workbench.config.sections import (
    MOTION_ALLOWS, MOTION_REQUIRES, AnalysisSection, BodySpec, GranularSection, OutputSection, PartSection,
    RunSection,
)
from workbench.config.source import KeyPath, Problem
from workbench.errors import UserError, did_you_mean
from workbench.units import format_quantity

# the motion that a kinematic key belongs to, to suggest when it is given with another motion
_NATURAL_MOTION = {"center": "rotation", "speed": "rotation", "ramp_time": "rotation", "velocity": "translation",
                   "amplitude": "oscillation", "frequency": "oscillation", "phase": "oscillation"}


# -------------------------------------------------------------------------------- generator parameters


def resolve_generator_parameters(generator_name: str, given: dict[str, Any], problems: list[Problem],
                                 prefix: KeyPath = ("part",)) -> dict[str, Any] | None:
    """SI values of every parameter of ``generator_name`` (defaults filled), or None if the name is wrong.

    The generator layer checks the values (`generators.base.check_values`); each of its problems is
    placed at ``part.parameters.<name>``, where the report finds the line."""
    try:
        from workbench.geometry.generators import REGISTRY
        from workbench.geometry.generators.base import check_values
    except ImportError as error:
        problems.append(Problem(prefix + ("generator",), f"the generator registry cannot be loaded ({error}); "
                                                         "reinstall the workbench"))
        return None
    if generator_name not in REGISTRY:
        names = sorted(REGISTRY)
        problems.append(Problem(prefix + ("generator",), f"unknown generator {generator_name!r};"
                                f"{did_you_mean(generator_name, names)} Available: {', '.join(names)}."))
        return None
    resolved, found = check_values(REGISTRY[generator_name], given)
    problems.extend(Problem(prefix + ("parameters", name), message) for name, message in found)
    return resolved


# ----------------------------------------------------------------------------------------------- part


def check_body_motion(body: BodySpec, path: KeyPath, problems: list[Problem], *, is_layer: bool) -> None:
    """The kinematic keys given must fit the body's ``motion`` (a layer without motion is fixed)."""
    motion = body.motion or ("fixed" if is_layer else None)
    if motion is None:  # an override of a generated body: the given keys replace those of its motion
        return
    given = body.given_motion_keys()
    if motion == "combined" and not given:
        problems.append(Problem(path + ("motion",), "combined needs at least one of center, speed, velocity, "
                                                    "amplitude, frequency"))
    for key in MOTION_REQUIRES[motion]:
        if key not in given:
            problems.append(Problem(path + (key,), f"is required for motion: {motion}"))
    for key in given:
        if key not in MOTION_ALLOWS[motion]:
            shown = motion if body.motion else "fixed (no 'motion:' given)"
            problems.append(Problem(path + (key,), f"does not apply to motion: {shown}; set motion: "
                                                   f"{_NATURAL_MOTION[key]}, or combined to combine motions"))


def check_part(part: PartSection, design_folder: Path, problems: list[Problem]) -> None:
    """Generator xor DXF, keys of the other kind absent, DXF file present, parameters resolved to SI."""
    at = ("part",)
    if part.generator is not None and part.dxf is not None:
        problems.append(Problem(at + ("dxf",), "give either 'generator:' or 'dxf:', not both"))
        return  # which keys belong can only be said once the kind of part is clear
    if part.generator is None and part.dxf is None:
        problems.append(Problem(at, "needs 'generator: <name>' (a parametric part) or 'dxf: <file>' "
                                    "(a drawing made in CAD)"))
    if part.generator is not None:
        for key in ("layers", "units"):
            if getattr(part, key):
                problems.append(Problem(at + (key,), "belongs to DXF parts; remove it (change a generated "
                                                     "body with 'bodies:')"))
        count = len(problems)
        resolved = resolve_generator_parameters(part.generator, part.parameters, problems)
        if resolved is not None:
            part.parameters = resolved
            if len(problems) == count:
                check_meter_speed(part, problems)
    if part.dxf is not None:
        for key in ("parameters", "bodies"):
            if getattr(part, key):
                problems.append(Problem(at + (key,), "belongs to generator parts; remove it (a DXF part "
                                                     "maps its drawing layers with 'layers:')"))
        if not part.layers:
            problems.append(Problem(at + ("layers",), "is required for a DXF part: map drawing layers to "
                                                      "bodies, e.g. layers: {WHEEL: {motion: rotation, "
                                                      "speed: 30 rpm}, HOPPER: {motion: fixed}}"))
        drawing = (design_folder / part.dxf).resolve()
        if not drawing.is_file():
            problems.append(Problem(at + ("dxf",), f"file not found: {drawing} (the path is relative to the "
                                                   f"design file's folder {design_folder})"))
    for group, is_layer in (("bodies", False), ("layers", True)):
        for name, body in getattr(part, group).items():
            check_body_motion(body, at + (group, name), problems, is_layer=is_layer)
    line = part.release_line
    if line is not None and not line.xmin < line.xmax:
        problems.append(Problem(at + ("release_line", "xmax"), "must be greater than xmin"))


def check_meter_speed(part: PartSection, problems: list[Problem]) -> None:
    """A metering part (its cells counted at a release line) whose wheel does not turn: the metering
    indices need cells passing the discharge point, so a speed of 0 would fail only after the whole run."""
    from workbench.geometry.generators import REGISTRY

    generator = REGISTRY[part.generator]
    still = [p.name for p in generator.parameters if p.kind == "angular_speed" and part.parameters.get(p.name) == 0]
    if not still:
        return
    try:  # the generator says which body meters (cheap: no seeds, no Taichi)
        geometry = generator.build(dict(part.parameters))
    except Exception:  # noqa: BLE001 -- a part that does not build is reported when the scene is built
        return
    meter = geometry.meter
    if meter is None or meter.omega != 0 or (geometry.release_line is None and part.release_line is None):
        return
    problems.append(Problem(("part", "parameters", still[0]),
                            f"is 0, but {part.generator}'s {meter.wheel_body!r} meters the seeds: with the wheel "
                            "at rest no cell passes the discharge point and the metering indices cannot be "
                            "computed; give it a speed, e.g. 30 rpm"))


# ------------------------------------------------------------------------------------ granular, run


def _check_size(granular: GranularSection, problems: list[Problem]) -> None:
    size, shape, at = granular.size, granular.shape, ("granular", "size")
    if size is None:
        if granular.count is not None or granular.fill_level is not None or granular.inlet is not None:
            example = "{diameter: 8 mm}" if shape.is_disk else "{length: 10 mm, width: 7 mm}"
            problems.append(Problem(at, f"is required to create seeds; add e.g. size: {example}"))
        return
    if shape.is_disk:
        if size.diameter is None:
            problems.append(Problem(at + ("diameter",), "is required for shape: disk"))
        elif size.std >= size.diameter / 2:
            problems.append(Problem(at + ("std",), "must be less than half the diameter"))
        for key in ("length", "width"):
            if getattr(size, key) is not None:
                problems.append(Problem(at + (key,), "applies to clump shapes; a disk takes 'diameter'"))
        return
    if size.diameter is not None:
        problems.append(Problem(at + ("diameter",), "applies to disks; a clump takes 'length' and 'width'"))
    if shape.template is not None:
        for key in ("length", "width"):
            if getattr(size, key) is None:
                problems.append(Problem(at + (key,), f"is required for shape: {shape.template}"))


def check_granular(granular: GranularSection, problems: list[Problem]) -> None:
    at = ("granular",)
    shape = granular.shape
    if (shape.template is None) == (shape.outline is None):
        problems.append(Problem(at + ("shape",), "give either a template name (disk, maize_flat, soybean, wheat, "
                                                 "rice) or a clump {outline: [[x, y], ...], pebbles: 5}"))
    elif shape.template is not None and shape.pebbles is not None:
        problems.append(Problem(at + ("shape", "pebbles"), "applies only to an outline; remove it"))
    elif shape.outline is not None and shape.pebbles is None:
        shape.pebbles = 5
    fills = [key for key in ("count", "fill_level", "particles", "initial_state", "soil_bin")
             if getattr(granular, key) is not None]
    if len(fills) > 1:
        problems.append(Problem(at + (fills[1],), f"give only one of {' and '.join(fills)}"))
    if not fills and granular.inlet is None:
        problems.append(Problem(at, "say how seeds enter: count: N (fill the fill region), fill_level: "
                                    "<height>, particles: [...], initial_state: <file> or inlet: {rate: 50 /s, "
                                    "region: [...]}"))
    if granular.particles is not None and not shape.is_disk:
        problems.append(Problem(at + ("shape",), "explicit particles are disks; use shape: disk"))
    if granular.initial_state is not None and not shape.is_disk:
        problems.append(Problem(at + ("shape",), "the particles of an initial_state file are disks; use shape: disk"))
    _check_size(granular, problems)
    if granular.soil_bin is not None:
        from workbench.soil_bin import check_soil_bin_spec

        problems += [Problem(at + key, message) for key, message in check_soil_bin_spec(granular)]


def check_initial_state(granular: GranularSection, design_folder: Path, problems: list[Problem]) -> None:
    """The file of ``granular.initial_state`` exists (its content is checked against the part by
    `workbench.initial_state` when the scene is built)."""
    if granular.initial_state is None:
        return
    path = (design_folder / granular.initial_state.file).resolve()
    if not path.is_file():
        problems.append(Problem(("granular", "initial_state", "file"), f"file not found: {path} (the path is "
                                f"relative to the design file's folder {design_folder})"))


def check_run(run: RunSection, problems: list[Problem]) -> None:
    if run.mass_model == "disk" and run.thickness is None:
        problems.append(Problem(("run", "thickness"), "is required for mass_model: disk (the seed thickness "
                                                      "out of the plane, e.g. thickness: 4 mm)"))
    if run.mass_model == "sphere" and run.thickness is not None:
        problems.append(Problem(("run", "thickness"), "applies only to mass_model: disk; remove it or set "
                                                      "mass_model: disk"))


def check_output(run: RunSection, output: OutputSection, problems: list[Problem]) -> None:
    """No more snapshots than steps when the time step is given (with dt: auto the run checks it, once the
    time step is known)."""
    if run.dt is None:
        return
    interval = output.snapshot_interval or 1.0 / output.fps
    if interval < run.dt * (1 - 1e-9):
        key = ("output", "snapshot_interval") if output.snapshot_interval else ("output", "fps")
        problems.append(Problem(key, f"asks for a snapshot every {format_quantity(interval, 'time')}, shorter than "
                                     f"run.dt = {format_quantity(run.dt, 'time')}: at most {1.0 / run.dt:.6g} "
                                     "snapshots per second; lower output.fps (or raise output.snapshot_interval)"))


def check_together(part: PartSection, granular: GranularSection, run: RunSection, analysis: AnalysisSection,
                   problems: list[Problem]) -> None:
    """Rules across sections."""
    fills_region = granular.count is not None or granular.fill_level is not None
    if part.generator is None and part.dxf is not None and part.fill_region is None and fills_region:
        problems.append(Problem(("part", "fill_region"), "is required for a DXF part when granular.count or "
                                                         "granular.fill_level is given: the polygon seeds fill"))
    if part.generator is not None and isinstance(part.parameters, dict):
        from workbench.geometry.generators import REGISTRY

        check_granules = getattr(REGISTRY.get(part.generator), "check_granules", None)
        for key, message in (check_granules(part.parameters, granular) if check_granules else []):
            problems.append(Problem(("part", "parameters", key), message))
    if run.bonds is not None and run.bonds.at >= run.duration:
        problems.append(Problem(("run", "bonds", "at"), f"must be before the end of the run "
                                                        f"({format_quantity(run.duration, 'time')})"))
    if analysis.transient >= run.duration:
        problems.append(Problem(("analysis", "transient"), f"must be shorter than run.duration "
                                                           f"({format_quantity(run.duration, 'time')})"))


def _material_references(data: dict[str, Any]) -> list[tuple[KeyPath, Any]]:
    """(path, name) of every material named in the raw design data, well-typed sections or not."""
    granular = data.get("granular") if isinstance(data.get("granular"), dict) else {}
    part = data.get("part") if isinstance(data.get("part"), dict) else {}
    references: list[tuple[KeyPath, Any]] = [
        (("granular", key), granular[key]) for key in ("material", "wall_material") if key in granular]
    for group in ("bodies", "layers"):
        bodies = part.get(group) if isinstance(part.get(group), dict) else {}
        references += [(("part", group, str(name), "material"), body["material"])
                       for name, body in bodies.items() if isinstance(body, dict) and "material" in body]
    return [(path, name) for path, name in references if isinstance(name, str)]


def check_materials(data: dict[str, Any], problems: list[Problem]) -> None:
    """Every material named in the design must be in the material library."""
    references = _material_references(data)
    if not references:
        return
    try:
        from workbench.materials import material_names
    except ImportError:
        return  # no library installed: the scene builder reports unknown names
    try:
        names = list(material_names())
    except UserError as error:
        problems.append(Problem(references[0][0], f"the material library cannot be read: {error}"))
        return
    for path, name in references:
        if name not in names:
            problems.append(Problem(path, f"unknown material {name!r};{did_you_mean(name, names)} "
                                          f"Available: {', '.join(names)}."))


def check_raw_parameters(data: dict[str, Any], problems: list[Problem]) -> None:
    """Generator parameters of a part section that failed its own validation (still worth reporting)."""
    part = data.get("part")
    if not isinstance(part, dict) or not isinstance(part.get("generator"), str) or "dxf" in part:
        return
    parameters = part.get("parameters") or {}
    if isinstance(parameters, dict):
        resolve_generator_parameters(part["generator"], {str(k): v for k, v in parameters.items()}, problems)
