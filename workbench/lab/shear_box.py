"""A 2D direct shear box: the soil's shear stress against shear displacement under a held normal stress, and
the Mohr-Coulomb envelope over several normal stresses.

The box (frame: the shear plane at y = 0, the box from x = 0 to x = length):
* ``lower``, fixed: a floor at y = -half_height and two walls up to the shear plane, with a lip along the
  plane past its right wall (x = length .. length + lip) so the upper soil cannot fall past it as the upper
  half moves on;
* ``upper``: two walls from the plane up to y = half_height and a lip along the plane left of its left wall,
  which covers the lower soil the upper half uncovers; it stands still while the bed consolidates, then
  translates along +x at ``shear_speed`` until it has moved ``shear_displacement``;
* the loading cap: a free rigid clump of small disks spanning the box, lying on the soil.

Normal stress: dead weight. The engine moves its bodies by prescribed motions only (a pose is a closed-form
function of time, kernels/bodies.py), so a servo-controlled platen is not available to a run; a free cap of
the right mass is what a lab shear box does with a hanger, it holds the load exactly on average whatever the
soil's dilation, and it leaves the cap free to rise and fall (its travel is the dilatancy). The cap's
moment of inertia is raised a millionfold so it does not tilt (a guided cap). Its weight is set so that cap
plus soil above the plane weigh sigma L t (L the box length, t the slice thickness); the normal stress
reported is measured on the shear plane: the lower half's vertical load less the weight of the soil below
the plane, over L t. It falls short of the target by what wall friction in the upper half carries.

Shear stress: the horizontal force the upper half exerts on the soil and the cap (what a lab load cell
reads), over L t. The fill: disks of the soil's size distribution settle without friction in a tall box
(a dense, repeatable bed), those above ``fill_height`` are struck off, the cap is laid on and the bed
consolidates at full friction under it; every normal stress starts from that one bed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from kernels.scene import SEGMENT, MaterialSpec, PairSpec, Scene, disk_mass
from workbench.analysis.strength import interval_forces, mohr_coulomb, peak_and_residual, section_stress
from workbench.errors import SimulationError, UserError
from workbench.lab import Reader
from workbench.log import log

G = 9.81
KEYS = ("material", "overrides", "wall_material", "size", "contact", "box", "normal_stresses", "shear_speed",
        "shear_displacement", "samples", "random_seed", "dt_fraction")
REST_SPEED = 0.005  # m/s: a bed is at rest when no disk moves faster
CAP_INERTIA = 1e6  # the cap's moment of inertia over a free bar's (no tilting)
SETTLE_MAX = 3.0  # s


@dataclass(frozen=True)
class ShearBoxSpec:
    name: str
    material: str
    overrides: tuple[tuple[str, float], ...]
    wall_material: str
    diameter: float
    std: float
    normal: str
    rolling: str
    length: float
    half_height: float
    fill_height: float  # soil surface above the floor, before consolidation
    normal_stresses: tuple[float, ...]
    shear_speed: float
    shear_displacement: float
    samples: int
    seed: int
    dt_fraction: float

    @property
    def lip(self) -> float:
        return self.shear_displacement + 2 * self.diameter


def read_spec(data: dict[str, Any], file: str) -> ShearBoxSpec:
    """A ShearBoxSpec from a lab file's data; every bad key a UserError naming it."""
    r = Reader(data, file)
    r.check_unused(KEYS)
    material = r.material().name
    overrides = r.mapping("overrides")
    stresses = r.get("normal_stresses")
    if not isinstance(stresses, list) or not stresses:
        raise r.fail("normal_stresses", f"a list of one or more pressures, e.g. [10 kPa, 20 kPa, 30 kPa], "
                                        f"got {stresses!r}")
    values = []
    for k, value in enumerate(stresses):
        number = parse(value, "pressure", f"normal_stresses[{k}]", file)
        if not number > 0:
            raise r.fail(f"normal_stresses[{k}]", f"a normal stress must be positive (the cap presses on the "
                                                  f"soil), got {value!r}")
        values.append(number)
    contact = r.mapping("contact")
    diameter = r.quantity("size.diameter", "length", gt=0.0)
    std = r.quantity("size.std", "length", 0.0, ge=0.0)
    if std > 0.25 * diameter:
        raise r.fail("size.std", "at most a quarter of the diameter (disks are drawn within 2 sd)")
    length = r.quantity("box.length", "length", gt=0.0)
    half = r.quantity("box.half_height", "length", gt=0.0)
    fill = r.quantity("box.fill_height", "length", gt=0.0)
    if length < 10 * diameter or half < 4 * diameter:
        raise r.fail("box", f"a box of {length * 1e3:g} mm x 2 x {half * 1e3:g} mm holds too few disks of "
                            f"{diameter * 1e3:g} mm: make box.length at least 10 and box.half_height at least 4 "
                            "diameters")
    if not half + 2 * diameter <= fill < 2 * half - diameter:
        raise r.fail("box.fill_height", f"the soil must fill the lower half and stand at least 2 diameters into "
                                        f"the upper one, under its top: {(half + 2 * diameter) * 1e3:g} to "
                                        f"{(2 * half - diameter) * 1e3:g} mm, got {fill * 1e3:g} mm")
    displacement = r.quantity("shear_displacement", "length", gt=0.0)
    if displacement > 0.3 * length:
        raise r.fail("shear_displacement", f"at most 30 % of box.length ({0.3 * length * 1e3:g} mm): past that "
                                           "the shear plane's area is too small")
    samples = int(r.get("samples", 60))
    if samples < 20:
        raise r.fail("samples", f"at least 20 samples of the shear curve, got {samples}")
    return ShearBoxSpec(
        name=str(data.get("name") or "shear_box"), material=material,
        overrides=tuple(sorted((str(k), float(v)) for k, v in overrides.items())),
        wall_material=str(r.get("wall_material", "steel")), diameter=diameter, std=std,
        normal=str(contact.get("normal", "linear")), rolling=str(contact.get("rolling", "none")),
        length=length, half_height=half, fill_height=fill, normal_stresses=tuple(values),
        shear_speed=r.quantity("shear_speed", "speed", gt=0.0), shear_displacement=displacement,
        samples=samples, seed=int(r.get("random_seed", 1)),
        dt_fraction=r.quantity("dt_fraction", "dimensionless", 0.02, gt=0.0))


def parse(value: Any, kind: str, key: str, file: str) -> float:
    from workbench.units import QuantityError, parse_quantity

    try:
        return float(parse_quantity(value, kind, where=key))
    except QuantityError as error:
        raise UserError(str(error), file=file) from None


# ------------------------------------------------------------------------------------------ scene
def _materials(spec: ShearBoxSpec) -> tuple[list[MaterialSpec], dict]:
    """Soil (0), box walls (1) and cap (2): the walls smooth (no friction, as a greased lab box, so they carry
    none of the normal load), the cap as rough on the soil as the soil on itself (a gripping porous stone)."""
    from workbench.materials import get_material, pair_spec

    soil = get_material(spec.material, dict(spec.overrides))
    wall = get_material(spec.wall_material)
    pair = pair_spec(spec.material, spec.material)
    given = dict(spec.overrides)
    rough = PairSpec(**{k: (given[k] if k in given else getattr(pair, k))
                        for k in ("restitution", "friction", "rolling_friction")})
    smooth = PairSpec(friction=0.0, rolling_friction=0.0)
    return [soil, replace(wall, friction=0.0, rolling_friction=0.0), replace(wall, name="cap")], \
        {(0, 0): rough, (0, 1): smooth, (0, 2): rough, (1, 2): smooth}


def _radii(spec: ShearBoxSpec, n: int) -> np.ndarray:
    rng = np.random.default_rng(spec.seed)
    d = np.clip(rng.normal(spec.diameter, spec.std, n), spec.diameter - 2 * spec.std, spec.diameter + 2 * spec.std)
    return 0.5 * d


def _segments(spec: ShearBoxSpec, fill: bool) -> tuple[list, list]:
    L, h = spec.length, spec.half_height
    if fill:  # one tall box for the fill
        return [(0.0, -h, L, -h), (0.0, -h, 0.0, 7 * h), (L, -h, L, 7 * h)], []
    lower = [(0.0, -h, L, -h), (0.0, -h, 0.0, 0.0), (L, -h, L, 0.0), (L, 0.0, L + spec.lip, 0.0)]
    upper = [(0.0, 0.0, 0.0, h), (L, 0.0, L, h), (-spec.lip, 0.0, 0.0, 0.0)]
    return lower, upper


def build_scene(spec: ShearBoxSpec, position: np.ndarray, radius: np.ndarray, *, fill: bool = False,
                cap: tuple[float, float] | None = None, cap_mass: float = 0.0, moving: bool = False) -> Scene:
    """The box scene: soil disks at ``position``; with ``cap`` = (y of its disks' centres, their radius), the
    loading cap as particle n (a clump of ``cap_mass``); ``moving``: the upper half translates."""
    materials, pairs = _materials(spec)
    if fill:  # frictionless, cohesionless, well damped: a dense bed, the same for every adhesion and friction
        materials[0] = replace(materials[0], friction=0.0, rolling_friction=0.0, unloading_ratio=1.0,
                               adhesion_ratio=0.0)
        pairs = {key: PairSpec(restitution=0.1, friction=0.0, rolling_friction=0.0) for key in pairs}
    soil = materials[0]
    n = len(radius)
    mass, inertia = disk_mass(radius, soil.density)
    owner, offset, prad = np.arange(n, dtype=np.int32), np.zeros((n, 2)), np.asarray(radius, float)
    pos, material = np.asarray(position, float).reshape(n, 2), np.zeros(n, np.int32)
    if cap is not None:
        y, rc = cap
        xs = np.arange(rc + 1e-4, spec.length - rc - 1e-4 + 1e-12, rc)
        centre = np.array([0.5 * spec.length, y])
        offset = np.vstack([offset, np.column_stack([xs - centre[0], np.zeros(len(xs))])])
        owner = np.concatenate([owner, np.full(len(xs), n, np.int32)])
        prad = np.concatenate([prad, np.full(len(xs), rc)])
        mass = np.append(mass, cap_mass)
        inertia = np.append(inertia, CAP_INERTIA * cap_mass * spec.length**2 / 12)
        pos, material = np.vstack([pos, centre]), np.append(material, 2).astype(np.int32)
    lower, upper = _segments(spec, fill)
    segs = lower + upper
    motion = np.zeros((2 if upper else 1, 10))
    if moving:
        motion[1, 4] = spec.shear_speed  # MOTION.vx
    L, h = spec.length, spec.half_height
    m = len(pos)
    return Scene(
        position=pos, velocity=np.zeros((m, 2)), angle=np.zeros(m), angular_velocity=np.zeros(m), mass=mass,
        inertia=inertia, material=material, pebble_owner=owner, pebble_offset=offset, pebble_radius=prad,
        prim_kind=np.full(len(segs), SEGMENT, np.int32),
        prim_data=np.array([list(s) + [0.0] for s in segs], float).reshape(len(segs), 5),
        prim_body=np.array([0] * len(lower) + [1] * len(upper), np.int32), body_motion=motion,
        body_material=np.ones(len(motion), np.int32), body_names=["lower", "upper"][:len(motion)],
        materials=materials, pairs=pairs, gravity=(0.0, -G),
        domain=(-L - spec.lip, -2 * h, 2 * L + spec.lip, 8 * h))


def engine_for(spec: ShearBoxSpec, particles: int, pebbles: int, fill: bool = False):
    """A serial engine of the spec's laws (the fill's: linear, no rolling law) with power-of-two capacities,
    so the tests of one process share its compiled kernels."""
    from kernels.config import EngineConfig
    from kernels.engine import shared_engine

    def up(k: int) -> int:
        return 1 << max(9, math.ceil(math.log2(k)))
    return shared_engine(EngineConfig(particles=up(particles), pebbles=up(pebbles), primitives=16, bodies=2,
                                      cells=1 << 15, normal="linear" if fill else spec.normal,
                                      rolling="none" if fill else spec.rolling, serial=True))


def settle(engine, minimum: float, what: str, rest: float = REST_SPEED) -> None:
    """Step until no disk (nor the cap) moves faster than ``rest``."""
    chunk = max(1, int(0.05 / engine.dt))
    engine.step(int(minimum / engine.dt))
    while True:
        v = np.linalg.norm(engine.state()["velocity"], axis=1)
        if float(v.max()) < rest:
            return
        if engine.time > SETTLE_MAX + minimum:
            raise SimulationError(f"the shear box's {what} is not at rest after {engine.time:.2g} s (largest speed "
                                  f"{v.max():.3g} m/s); lower box.fill_height or the normal stress",
                                  time=engine.time, step=engine.step_count)
        engine.step(chunk)


def fill_bed(spec: ShearBoxSpec, dt_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Disk centres and radii of the struck-off bed (settled without friction), kept for the process: every
    spec of the same soil density and stiffness, sizes, box and seed reuses it."""
    soil = _materials(spec)[0][0]
    key = (soil.density, soil.stiffness, spec.diameter, spec.std, spec.length, spec.half_height,
           spec.fill_height, spec.seed, dt_fraction)
    if key not in _BEDS:
        _BEDS[key] = _fill(spec, dt_fraction)
    return _BEDS[key]


_BEDS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _fill(spec: ShearBoxSpec, dt_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    from kernels.engine import StepOptions

    L, h = spec.length, spec.half_height
    rmax = 0.5 * (spec.diameter + 2 * spec.std)
    pitch = 2 * rmax * 1.02
    cols = int((L - 2 * rmax) // pitch) + 1
    need = int(1.2 * L * (spec.fill_height + 2 * spec.diameter) * 0.84 / (math.pi * 0.25 * spec.diameter**2))
    rows = math.ceil(need / cols)
    if -h + rmax + (rows - 1) * pitch > 7 * h - rmax:
        raise UserError("the shear box's fill does not fit its fill column; lower box.fill_height")
    rng = np.random.default_rng(spec.seed + 1)
    ii, jj = np.meshgrid(np.arange(cols), np.arange(rows))
    x = rmax + 1e-4 + ii.ravel() * pitch + (jj.ravel() % 2) * 0.25 * pitch + rng.uniform(0, 0.1, ii.size) * pitch
    x = np.minimum(x, L - rmax - 1e-4)
    pos = np.column_stack([x, -h + rmax + 1e-4 + jj.ravel() * pitch])
    radius = _radii(spec, len(pos))
    scene = build_scene(spec, pos, radius, fill=True)
    engine = engine_for(spec, len(pos), len(pos), fill=True)
    engine.load(scene, StepOptions(dt_fraction=dt_fraction))
    settle(engine, 0.3, "fill", rest=4 * REST_SPEED)
    st = engine.state()
    keep = st["position"][:, 1] + radius < spec.fill_height - h
    if st["position"][:, 1].max() + rmax < spec.fill_height - h:
        raise UserError("the shear box's fill settled below box.fill_height; lower it")
    return st["position"][keep], radius[keep]


# ------------------------------------------------------------------------------------------ one test
def cap_load(spec: ShearBoxSpec, sigma: float, position: np.ndarray, radius: np.ndarray) -> tuple[float, float]:
    """The cap's mass, so that it and the soil above the shear plane weigh sigma L t, and the slice
    thickness t (sphere masses: the mean volume-equivalent diameter, the mean disk diameter)."""
    mass, _ = disk_mass(radius, _materials(spec)[0][0].density)
    thickness = float(np.mean(2 * np.asarray(radius)))
    above = float(mass[np.asarray(position)[:, 1] > 0.0].sum())
    cap_mass = sigma * spec.length * thickness / G - above
    if cap_mass <= 0.0:
        raise UserError(f"normal stress {sigma:g} Pa is below what the soil above the shear plane weighs by itself "
                        f"({above * G / (spec.length * thickness):.4g} Pa): raise it, or lower box.fill_height")
    return cap_mass, thickness


def shear_test(spec: ShearBoxSpec, sigma: float, bed: tuple[np.ndarray, np.ndarray], quiet: bool = True) -> dict:
    """One shear test at normal stress ``sigma`` on ``bed``: the curve (displacement, shear and normal
    stress, cap rise) and its indices."""
    from kernels.engine import StepOptions

    position, radius = bed
    n = len(radius)
    mass, _ = disk_mass(radius, _materials(spec)[0][0].density)
    cap_mass, thickness = cap_load(spec, sigma, position, radius)
    rc = 0.25 * spec.diameter
    cap = (float((position[:, 1] + radius).max()) + rc + 1e-5, rc)
    options = StepOptions(dt_fraction=spec.dt_fraction)
    pebbles = n + len(np.arange(rc + 1e-4, spec.length - rc - 1e-4 + 1e-12, rc))
    engine = engine_for(spec, n + 1, pebbles)
    engine.load(build_scene(spec, position, radius, cap=cap, cap_mass=cap_mass), options)
    settle(engine, 0.3, f"bed under {sigma:g} Pa")
    consolidated = dict(engine.save_state(), step_count=np.array(0))
    engine.load(build_scene(spec, position, radius, cap=cap, cap_mass=cap_mass, moving=True), options)
    engine.load_state(consolidated)
    duration = spec.shear_displacement / spec.shear_speed
    steps = max(1, int(round(duration / spec.samples / engine.dt)))
    times, impulse, below, cap_y = [0.0], [engine.loads()["impulse"].copy()], [], []
    y0 = float(engine.state()["position"][n, 1])
    for _ in range(spec.samples):
        engine.step(steps)
        st = engine.state()
        times.append(engine.time)
        impulse.append(engine.loads()["impulse"].copy())
        below.append(float(mass[st["position"][:n, 1] < 0.0].sum()))
        cap_y.append(float(st["position"][n, 1]) - y0)
        if not np.all(np.isfinite(st["position"])):
            raise SimulationError("the shear box blew up (NaN positions); lower dt_fraction", time=engine.time,
                                  step=engine.step_count)
    t, force = interval_forces(np.array(times), np.array(impulse))
    tau = section_stress(-force[:, 1, 0], spec.length, thickness)  # the soil pushes back on the upper half
    lower_load = -force[:, 0, 1] - np.array(below) * G
    sig = section_stress(lower_load, spec.length, thickness)
    disp = spec.shear_speed * t
    out = peak_and_residual(disp, tau)
    window = disp >= 0.7 * disp[-1]
    held = float(np.mean(sig[window]))
    out.update(normal_stress_target=sigma, normal_stress=held, normal_stress_error=(held - sigma) / sigma,
               slice_thickness=thickness, particles=n, cap_mass=cap_mass, dilation=float(cap_y[-1]))
    log(f"shear box: sigma {sigma / 1e3:.4g} kPa (held {held / 1e3:.4g} kPa): peak {out['peak_shear_stress'] / 1e3:.4g}"
        f" kPa, residual {out['residual_shear_stress'] / 1e3:.4g} kPa", quiet=quiet)
    return {"indices": out, "displacement": disp, "shear_stress": tau, "normal_stress": sig,
            "cap_rise": np.array(0.5 * (np.array([0.0] + cap_y[:-1]) + np.array(cap_y)))}


def shear_series(spec: ShearBoxSpec, quiet: bool = True) -> tuple[list[dict], dict | None]:
    """Every normal stress of ``spec`` on one bed; with 3 or more, the Mohr-Coulomb fits (peak, residual)."""
    bed = fill_bed(spec, spec.dt_fraction)
    tests = [shear_test(spec, s, bed, quiet) for s in spec.normal_stresses]
    fits = None
    if len(tests) >= 3:
        sig = [t["indices"]["normal_stress"] for t in tests]
        fits = {which: mohr_coulomb(sig, [t["indices"][f"{which}_shear_stress"] for t in tests])
                for which in ("peak", "residual")}
    return tests, fits


def run_file(data: dict[str, Any], file: str, folder: Path, quiet: bool) -> dict[str, Any]:
    """`workbench lab` on a shear_box file: metrics (per normal stress and the fits), series.csv, a plot."""
    from workbench.analysis.strength import UNITS

    spec = read_spec(data, file)
    tests, fits = shear_series(spec, quiet)
    metrics: dict[str, Any] = {"test": "shear_box", "material": spec.material, "tests": [t["indices"] for t in tests],
                               "units": UNITS}
    if fits:
        for which, fit in fits.items():
            metrics.update({f"{which}_{k}": v for k, v in fit.items()})
    rows = ["normal_stress_target,displacement,shear_stress,normal_stress,cap_rise"]
    for t in tests:
        target = t["indices"]["normal_stress_target"]
        rows += [f"{target:.6g},{x:.6g},{a:.6g},{b:.6g},{c:.6g}" for x, a, b, c in
                 zip(t["displacement"], t["shear_stress"], t["normal_stress"], t["cap_rise"])]
    (folder / "series.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    plot(tests, fits, folder / "shear_box.png", spec.name)
    return metrics


def plot(tests: list[dict], fits: dict | None, path: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=100)
    for t in tests:
        target = t["indices"]["normal_stress_target"]
        axes[0].plot(1e3 * t["displacement"], 1e-3 * t["shear_stress"], label=f"{target / 1e3:g} kPa")
    axes[0].set(xlabel="shear displacement (mm)", ylabel="shear stress (kPa)", title=f"{title}: shear curves")
    axes[0].legend(title="normal stress")
    sig = np.array([t["indices"]["normal_stress"] for t in tests])
    for which, marker in (("peak", "o"), ("residual", "s")):
        tau = np.array([t["indices"][f"{which}_shear_stress"] for t in tests])
        axes[1].plot(1e-3 * sig, 1e-3 * tau, marker, label=which)
        if fits:
            f = fits[which]
            s = np.linspace(0.0, sig.max() * 1.1, 2)
            axes[1].plot(1e-3 * s, 1e-3 * (f["cohesion"] + s * math.tan(math.radians(f["friction_angle"]))), "--",
                         label=f"{which}: phi {f['friction_angle']:.1f} deg, c {f['cohesion'] / 1e3:.2f} kPa")
    axes[1].set(xlabel="normal stress on the shear plane (kPa)", ylabel="shear stress (kPa)", title="Mohr-Coulomb")
    axes[1].legend()
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


__all__ = ["ShearBoxSpec", "build_scene", "cap_load", "fill_bed", "read_spec", "run_file", "shear_series", "shear_test"]
