"""The typed sections of a design file (pydantic v2, unknown keys forbidden). All values SI.

Structure only: a key's own type, unit and range. Rules that involve several keys, the generator registry,
the material library or files on disk live in `workbench.config.checks`.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import Field, create_model, field_validator, model_validator

from workbench.config.bonds import BondsSection
from workbench.config.fields import (
    Box, Polygon, Section, choice, convert_choice, convert_quantity, converted, quantity, vector,
)
from workbench.geometry import Motion

Length = quantity("length")
PositiveLength = quantity("length", gt=0.0)
NonNegativeLength = quantity("length", ge=0.0)
PositiveTime = quantity("time", gt=0.0)
Point = vector("length")

MOTIONS = ("fixed", "rotation", "translation", "oscillation", "combined")
SHAPE_TEMPLATES = ("disk", "maize_flat", "soybean", "wheat", "rice")
# kinematic keys of a body, and the keys each motion needs / allows
MOTION_KEYS = ("center", "speed", "ramp_time", "velocity", "amplitude", "frequency", "phase")
MOTION_REQUIRES = {"fixed": (), "rotation": ("speed",), "translation": ("velocity",),
                   "oscillation": ("amplitude", "frequency"), "combined": ()}
MOTION_ALLOWS = {"fixed": (), "rotation": ("center", "speed", "ramp_time"), "translation": ("velocity",),
                 "oscillation": ("amplitude", "frequency", "phase"), "combined": MOTION_KEYS}


def _text_keys(value: Any) -> Any:
    """YAML reads a layer named 0 as an int key; layer and body names are text."""
    return {str(key): item for key, item in value.items()} if isinstance(value, dict) else value


def _auto_time(value: Any) -> float | None:
    if value is None or (isinstance(value, str) and value.strip().lower() == "auto"):
        return None
    return convert_quantity(value, "time", gt=0.0)


def _ratio_or_poisson(value: Any) -> float | str:
    if isinstance(value, str) and value.strip().lower() == "poisson":
        return "poisson"
    return convert_quantity(value, "dimensionless", gt=0.0)


# ----------------------------------------------------------------------------------------------- part


class BodySpec(Section):
    """A body's motion and wall material: a DXF layer, or an override of a generated body (None = keep)."""

    motion: Optional[choice(*MOTIONS)] = None
    center: Optional[Point] = None
    speed: Optional[quantity("angular_speed")] = None  # CCW positive
    ramp_time: Optional[quantity("time", ge=0.0)] = None
    velocity: Optional[vector("speed")] = None
    amplitude: Optional[Point] = None
    frequency: Optional[quantity("frequency", ge=0.0)] = None
    phase: Optional[quantity("angle")] = None
    material: Optional[str] = None
    color: Optional[tuple[int, int, int]] = None

    def given_motion_keys(self) -> list[str]:
        return [key for key in MOTION_KEYS if getattr(self, key) is not None]

    def applied_to(self, motion: Motion) -> Motion:
        """``motion`` with the kinematic keys given here replaced (``motion: fixed`` gives a fixed body)."""
        if self.motion == "fixed":
            return Motion()
        changes = {"center": self.center, "omega": self.speed, "ramp_time": self.ramp_time,
                   "velocity": self.velocity, "amplitude": self.amplitude, "frequency": self.frequency,
                   "phase": self.phase}
        return dataclasses.replace(motion, **{key: value for key, value in changes.items() if value is not None})

    def to_motion(self) -> Motion:
        """The body's motion, with everything not given at rest (a DXF layer)."""
        return self.applied_to(Motion())


class ReleaseLine(Section):
    y: Length
    xmin: Length
    xmax: Length


class PartSection(Section):
    """Either a parametric ``generator`` with ``parameters`` or a ``dxf`` drawing with ``layers``."""

    generator: Optional[str] = None
    parameters: dict[str, Any] = Field(default_factory=dict)  # SI after loading (defaults filled)
    bodies: dict[str, BodySpec] = Field(default_factory=dict)
    dxf: Optional[str] = None  # as written; relative to the design file
    units: Optional[choice("mm", "cm", "m", "in", "ft")] = None
    layers: dict[str, BodySpec] = Field(default_factory=dict)
    fill_region: Optional[Polygon] = None
    release_line: Optional[ReleaseLine] = None
    domain: Optional[Box] = None

    @field_validator("parameters", "bodies", "layers", mode="before")
    @classmethod
    def _mapping_by_name(cls, value: Any) -> Any:
        return {} if value is None else _text_keys(value)


# ------------------------------------------------------------------------------------------- granular


class _Overrides(Section):
    def given(self) -> dict[str, float]:
        """Only the overridden properties (for `workbench.materials.get_material`)."""
        return self.model_dump(exclude_none=True)


def _material_overrides() -> type[Section]:
    """A material's overridable properties: the material parameters the built-in contact laws declare
    (kernels.laws.material_params), each in its quantity kind and admissible range."""
    from kernels.laws import material_params

    keys = {p.name: (Optional[quantity(p.kind, **p.bounds())], None) for p in material_params().values()}
    return create_model("MaterialOverrides", __base__=_Overrides, __module__=__name__, **keys)


MaterialOverrides = _material_overrides()


class ShapeSpec(Section):
    """``disk``, a clump template name, or a custom clump ``{outline: [[x, y], ...], pebbles: 5}``."""

    template: Optional[choice(*SHAPE_TEMPLATES)] = None
    outline: Optional[Polygon] = None
    pebbles: Optional[quantity("count")] = None

    @property
    def is_disk(self) -> bool:
        return self.template == "disk"


def _shape(value: Any) -> Any:
    return {"template": value} if isinstance(value, str) else value


class SizeSpec(Section):
    diameter: Optional[PositiveLength] = None  # disks
    std: NonNegativeLength = 0.0
    length: Optional[PositiveLength] = None  # clumps
    width: Optional[PositiveLength] = None
    std_length: NonNegativeLength = 0.0
    std_width: NonNegativeLength = 0.0
    distribution: choice("normal", "uniform") = "normal"


class InletSpec(Section):
    rate: quantity("frequency", gt=0.0)  # seeds per second
    region: Polygon


class ParticleSpec(Section):
    position: Point
    velocity: vector("speed") = (0.0, 0.0)
    radius: PositiveLength
    angular_velocity: quantity("angular_speed") = 0.0


STATE_FORMATS = ("auto", "npz", "csv", "lammps")


class InitialStateSpec(Section):
    """Seeds read from a file (`workbench.initial_state`): a run's state_final.npz, a CSV or a LAMMPS data file."""

    file: str  # as written; relative to the design file
    format: choice(*STATE_FORMATS) = "auto"  # auto: by the file's extension


def _state_file(value: Any) -> Any:
    return {"file": value} if isinstance(value, str) else value


class SoilBinSpec(Section):
    """A soil bed settled in the part's ``bin`` body to ``bulk_density`` (solid area fraction x particle
    density) and cached as a state file (`workbench.soil_bin`); sizes from granular.size or ``sizes`` with
    number ``fractions``."""

    bulk_density: Optional[quantity("density", gt=0.0)] = None  # None: settled at full friction, as it lands
    tolerance: quantity("density", gt=0.0) = 20.0
    sizes: Optional[list[PositiveLength]] = None  # disk diameters
    fractions: Optional[list[quantity("dimensionless", ge=0.0)]] = None  # share of the disks of each size
    cache: Optional[str] = None  # folder of cached bins, relative to the design file; None: runs/soil_bins


class GranularSection(Section):
    material: str
    overrides: MaterialOverrides = Field(default_factory=MaterialOverrides)
    shape: converted(_shape, ShapeSpec) = Field(default_factory=lambda: ShapeSpec(template="disk"))
    size: Optional[SizeSpec] = None
    count: Optional[quantity("count")] = None
    fill_level: Optional[PositiveLength] = None
    inlet: Optional[InletSpec] = None
    particles: Optional[list[ParticleSpec]] = None
    initial_state: Optional[converted(_state_file, InitialStateSpec)] = None
    soil_bin: Optional[SoilBinSpec] = None
    wall_material: str = "steel"

    @field_validator("overrides", mode="before")
    @classmethod
    def _no_overrides(cls, value: Any) -> Any:
        return {} if value is None else value


# ------------------------------------------------------------------------------------------------ run


def law_name(kind: str) -> Any:
    """A contact law of ``kind``: a built-in name (kernels.laws) or the module path of a law of one's own."""
    from kernels import laws

    def check(value: Any) -> str:
        if isinstance(value, str) and laws.is_module_name(value):
            try:
                laws.law(kind, value)
            except laws.LawError as exc:
                raise ValueError(str(exc)) from None
            return value
        return convert_choice(value, laws.names(kind))

    return converted(check, str)


class ContactSpec(Section):
    normal: law_name("normal") = "linear"
    tangential: law_name("tangential") = "spring"
    tangential_ratio: converted(_ratio_or_poisson, float | Literal["poisson"]) = 2.0 / 7.0
    rolling: law_name("rolling") = "none"
    # every material's value of a parameter that these laws declare besides the MaterialSpec fields (a law
    # given by its module), in the law's units; a parameter not given keeps its declared default
    parameters: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _law_parameters(self) -> "ContactSpec":
        from kernels import laws
        from kernels.scene import MaterialSpec

        own = {f.name for f in dataclasses.fields(MaterialSpec)}
        declared = {p.name: p for one in laws.composition(self.normal, self.tangential, self.rolling).laws
                    for p in one.params if p.name not in own}
        values = {}
        for key, value in self.parameters.items():
            if key not in declared:
                raise ValueError(f"parameters.{key}: not a parameter of these contact laws"
                                 + (f"; theirs: {', '.join(declared)}" if declared else
                                    "; they declare none beyond the material properties"))
            try:
                values[key] = convert_quantity(value, declared[key].kind, **declared[key].bounds())
            except ValueError as exc:
                raise ValueError(f"parameters.{key}: {exc}") from None
        self.__dict__["parameters"] = values  # (plain store: an assignment would validate the model again)
        return self


class CapacitySpec(Section):
    contacts_per_particle: quantity("count") = 16
    wall_contacts_per_particle: quantity("count") = 6
    particles: Optional[quantity("count")] = None  # None: the number of particles the run creates


class RunSection(Section):
    duration: PositiveTime = 2.0
    dt: converted(_auto_time, Optional[float]) = None  # None: dt_fraction * smallest collision time
    dt_fraction: quantity("dimensionless", gt=0.0, le=1.0) = 0.02  # t_c / 50
    contact: ContactSpec = Field(default_factory=ContactSpec)
    mass_model: choice("sphere", "disk") = "sphere"
    thickness: Optional[PositiveLength] = None
    gravity: vector("acceleration") = (0.0, -9.81)
    random_seed: int = Field(default=1, ge=0)
    arch: choice("cpu", "cuda", "gpu") = "cpu"
    precision: choice("f64", "f32") = "f64"
    threads: Optional[quantity("count")] = None  # None: all cores
    stepper: choice("auto", "serial", "lanes", "parallel") = "auto"  # auto: workbench.scene.choose_stepper
    capacity: CapacitySpec = Field(default_factory=CapacitySpec)
    checkpoint_interval: Optional[PositiveTime] = 0.5
    bonds: Optional[BondsSection] = None  # parallel bonds (workbench.config.bonds)


# --------------------------------------------------------------------------------- analysis, output

MIN_RESOLUTION, MAX_RESOLUTION = 16, 8192  # video frame side in pixels (the renderer needs 16; 8192 is 8K)


SENSOR_NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def check_sensor_name(value: Any) -> str:
    if not isinstance(value, str) or not SENSOR_NAME_PATTERN.fullmatch(value):
        raise ValueError(f"{value!r} cannot name a timeseries.csv column; use letters, digits and '_' "
                         "(starting with a letter)")
    return value


class SensorSpec(Section):
    """A time series recorded at every snapshot interval: ``region_count`` counts the live seeds whose centre
    lies in ``region`` [xmin, ymin, xmax, ymax] (``above: true``: anywhere above ymin between xmin and xmax)."""

    kind: choice("region_count")
    name: converted(check_sensor_name, str)
    region: Box
    above: bool = False


class AnalysisSection(Section):
    forward_speed: quantity("speed", gt=0.0) = 1.0  # planter speed v in X_ref = 60 v / (n z)
    transient: quantity("time", ge=0.0) = 0.5
    min_spacings: quantity("count") = 250
    flow_window: quantity("time", gt=0.0) = 0.5  # fertiliser meters: flow-rate windows for the stability CV
    sensors: list[SensorSpec] = Field(default_factory=list)

    @field_validator("sensors", mode="before")
    @classmethod
    def _no_sensors(cls, value: Any) -> Any:
        return [] if value is None else value

    @field_validator("sensors")
    @classmethod
    def _unique_names(cls, value: list[SensorSpec]) -> list[SensorSpec]:
        names = [sensor.name for sensor in value]
        twice = sorted({name for name in names if names.count(name) > 1})
        if twice:
            raise ValueError(f"sensor names must differ (they name timeseries.csv columns); {twice} used twice")
        return value


class OutputSection(Section):
    video: bool = True
    fps: quantity("count") = 30
    resolution: vector("count") = (1280, 720)
    color_by: choice("material", "speed", "force") = "material"
    vtk: bool = False
    snapshot_interval: Optional[PositiveTime] = None  # None: 1 / fps

    @field_validator("resolution")
    @classmethod
    def _frame_size(cls, value: tuple[int, int]) -> tuple[int, int]:
        for side, name in zip(value, ("width", "height")):
            if not MIN_RESOLUTION <= side <= MAX_RESOLUTION:
                raise ValueError(f"the {name} must lie between {MIN_RESOLUTION} and {MAX_RESOLUTION} pixels, got "
                                 f"{side}; e.g. [1280, 720]")
        return value


SECTIONS: dict[str, type[Section]] = {
    "part": PartSection, "granular": GranularSection, "run": RunSection, "analysis": AnalysisSection,
    "output": OutputSection,
}
REQUIRED_SECTIONS = ("part", "granular")
TOP_LEVEL_KEYS = ("name", "description", *SECTIONS)
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
MAX_NAME_LENGTH = 100  # a run folder is <name>-<10 hex digits>; file systems allow 255 bytes a name


def check_design_name(value: Any) -> str:
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value):
        raise ValueError(f"{value!r} cannot name a run folder; use letters, digits, '_', '-' and '.' "
                         "(starting with a letter or digit)")
    if len(value) > MAX_NAME_LENGTH:
        raise ValueError(f"a name of {len(value)} characters is too long for a run folder; use at most "
                         f"{MAX_NAME_LENGTH}")
    return value


class Design(Section):
    """A validated design: every quantity SI, generator parameters resolved with their defaults."""

    name: converted(check_design_name, str)
    description: str = ""
    source_path: Optional[Path] = None
    part: PartSection
    granular: GranularSection
    run: RunSection = Field(default_factory=RunSection)
    analysis: AnalysisSection = Field(default_factory=AnalysisSection)
    output: OutputSection = Field(default_factory=OutputSection)

    @property
    def dxf_path(self) -> Path | None:
        """The part's DXF file, resolved against the design file's folder."""
        if self.part.dxf is None:
            return None
        base = self.source_path.parent if self.source_path is not None else Path.cwd()
        return (base / self.part.dxf).resolve()

    @property
    def initial_state_path(self) -> Path | None:
        """The file of ``granular.initial_state``, resolved against the design file's folder."""
        if self.granular.initial_state is None:
            return None
        base = self.source_path.parent if self.source_path is not None else Path.cwd()
        return (base / self.granular.initial_state.file).resolve()

    def resolved_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict of the design (SI values; the DXF path made absolute)."""
        data = self.model_dump(mode="json", exclude={"source_path"})
        if self.part.dxf is not None:
            data["part"]["dxf"] = str(self.dxf_path)
        if self.granular.initial_state is not None:
            data["granular"]["initial_state"]["file"] = str(self.initial_state_path)
        return data
