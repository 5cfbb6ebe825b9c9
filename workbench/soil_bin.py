"""Soil bins: a bed of soil disks settled in the part's ``bin`` body to a target bulk density, prepared once
and cached as a state file that the run reads like ``granular.initial_state``.

Design hook: ``granular.soil_bin: {bulk_density, tolerance, sizes, fractions, cache}`` (`SoilBinSpec`). The
bin is the part's body named ``bin`` (a floor and two upright end walls, as the soil-tool generators make
it), its bed the part's fill region: from wall to wall, from the floor up to the soil surface (the fill
region's top). The tool plays no part in it, so every variant of a tool over the same bin reuses one bed.

Preparation, all in a `Box` generator's open box of the bin's width (taller, so the surplus fits):
1. disks of the size distribution (granular.size: mean, sd; or ``sizes`` with number ``fractions``) are
   placed on a lattice (`workbench.fill.fill_region`), enough to overfill the bed;
2. they settle under gravity to rest (every speed below REST_SPEED) with the soil-soil friction and rolling
   friction scaled by s in [0, 1] (lower friction packs denser);
3. the disks whose centre lies above the surface are struck off, and the rest relax to rest again at full
   friction (the run's contact law throughout: ``run.contact`` is copied as the design gives it);
4. the bulk density is measured in the bed less MARGIN_DIAMETERS largest diameters from walls, floor and
   surface. In 2D it is the solid AREA fraction (disk area in the window / window area) x the particle
   density; disks pack at 0.80-0.86 of the plane where spheres fill 0.55-0.64 of space, so a 3D bulk
   density does not carry over: the target is for the section.
With a target, s = 1 is tried first (the loosest bed), then s = 0 (the densest), then the bracket is
narrowed (regula falsi) until the density lies within the tolerance; a target outside what s = 1 .. 0
reach is an error saying what to change. Without a target the bed settles once at s = 1.

Cache: ``<cache>/<material>-<key>.npz`` (default cache folder runs/soil_bins), the key a sha256 of all that
decides the bed: bin box, soil and wall materials with overrides and pair values, sizes, target and
tolerance, contact law, time step, mass model, gravity, random seed, precision. The file is a state file
(position, radius, ...) plus ``soil_bin``, the JSON record of that key's inputs, the settlings tried and
the bed reached (``bed``: bulk_density, solid_fraction, particles, friction_scale, particle_density);
given explicitly as ``granular.initial_state`` it must match the design's bin and soil (`check_bin_file`).
A process looking up or settling a bin holds a lock on ``<file>.lock``, so runs started together (a study's
workers) settle it once and the others then read it from the cache.
"""
from __future__ import annotations

import hashlib
import json
import math
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from workbench.errors import SimulationError, UserError
from workbench.log import log

FACTORY_VERSION = 1  # part of the key: a change in how bins are made makes new ones
BIN_BODY = "bin"
DEFAULT_CACHE = Path("runs") / "soil_bins"
REST_SPEED = 0.02  # m/s: a bed is at rest when no disk moves faster
SETTLE_CHUNK = 0.05  # s between rest checks
SETTLE_MIN, RELAX_MIN = 0.2, 0.05  # s: least settling time before the first rest check
SETTLE_MAX = 6.0  # s: a bed not at rest by then is a simulation failure
MAX_TRIALS = 7  # settlings for one target (s = 1, s = 0, then the bracket)
SURPLUS = 1.15  # disks placed per disk the bed holds at GUESS_FRACTION
GUESS_FRACTION = 0.84
MAX_PACKING = math.pi / (2 * math.sqrt(3))  # hexagonal packing of equal disks: no bed of disks is denser
MARGIN_DIAMETERS = 2.0
FILL_INSET = 0.0005  # as the Box generator's fill region


@dataclass(frozen=True)
class BinBox:
    """The bed's box in the part's frame (m) and the bin body's wall material."""

    x0: float
    x1: float
    floor: float
    surface: float
    wall_material: str

    def describe(self) -> str:
        return f"{(self.x1 - self.x0) * 1e3:.4g} x {(self.surface - self.floor) * 1e3:.4g} mm"


def bin_box(design, part) -> BinBox:
    """The bed of ``part``: its ``bin`` body (floor and two end walls) up to the fill region's top."""
    where = str(design.source_path or "")
    body = next((b for b in part.bodies if b.name == BIN_BODY), None)
    if body is None:
        raise UserError(f"granular.soil_bin needs a part with a body named {BIN_BODY!r} (a floor and two end walls); "
                        f"this part has {[b.name for b in part.bodies]}. Use a soil-tool generator (wide_blade, tine, "
                        "mouldboard, shoe_opener, opener_section) or name the bin's DXF layer 'bin'", file=where)
    points = np.array([p for prim in body.primitives for p in getattr(prim, "endpoints", ())], float).reshape(-1, 2)
    if len(points) == 0 or any(type(prim).__name__ != "Segment" for prim in body.primitives):
        raise UserError(f"granular.soil_bin: body {BIN_BODY!r} must be straight segments (a floor and two end "
                        "walls)", file=where)
    if part.fill_region is None:
        raise UserError("granular.soil_bin needs the part's fill region (the bed below the soil surface); give "
                        "part.fill_region", file=where)
    spec = design.part.bodies.get(BIN_BODY) or design.part.layers.get(BIN_BODY)
    wall = (spec.material if spec is not None and spec.material else None) or (
        design.granular.wall_material if design.granular.wall_material != "steel" else body.material)
    box = BinBox(float(points[:, 0].min()), float(points[:, 0].max()), float(points[:, 1].min()),
                 float(max(p[1] for p in part.fill_region)), wall)
    if not (box.x1 > box.x0 and box.surface > box.floor):
        raise UserError(f"granular.soil_bin: the bin body and fill region make no bed ({box.describe()})", file=where)
    return box


# --------------------------------------------------------------------------------------------- input
def check_soil_bin_spec(granular) -> list[tuple[tuple, str]]:
    """(key under granular, message) for each problem of ``granular.soil_bin`` that its types cannot say."""
    spec, out = granular.soil_bin, []
    if not granular.shape.is_disk:
        out.append((("shape",), "a soil bin is made of disks; use shape: disk"))
    if spec.sizes is not None and granular.size is not None:
        out.append((("soil_bin", "sizes"), "give the sizes either here (sizes, fractions) or in granular.size "
                                           "(diameter, std), not both"))
    if spec.sizes is None and granular.size is None:
        out.append((("size",), "a soil bin needs its sizes: granular.size {diameter: 8 mm, std: 1.6 mm} or "
                               "soil_bin.sizes [6 mm, 8 mm, 10 mm] with soil_bin.fractions [0.3, 0.4, 0.3]"))
    if spec.fractions is not None:
        if spec.sizes is None:
            out.append((("soil_bin", "fractions"), "applies to soil_bin.sizes; give the sizes too"))
        elif len(spec.fractions) != len(spec.sizes):
            out.append((("soil_bin", "fractions"), f"has {len(spec.fractions)} values for the {len(spec.sizes)} "
                                                   "sizes; give one share per size"))
        elif abs(sum(spec.fractions) - 1.0) > 1e-3:
            out.append((("soil_bin", "fractions"), f"must add up to 1 (shares of the disks by number); they add "
                                                   f"up to {sum(spec.fractions):.6g}"))
    if spec.sizes is not None and len(spec.sizes) == 0:
        out.append((("soil_bin", "sizes"), "is empty; list the disk diameters, e.g. [6 mm, 8 mm]"))
    return out


def _diameters(design, n: int, rng: np.random.Generator) -> np.ndarray:
    from workbench.seeds import sample_sizes

    g = design.granular
    spec = g.soil_bin
    if spec.sizes:
        shares = np.asarray(spec.fractions if spec.fractions else [1.0] * len(spec.sizes), float)
        return rng.choice(np.asarray(spec.sizes, float), size=n, p=shares / shares.sum())
    return np.atleast_1d(sample_sizes(rng, n, g.size.diameter, g.size.std, g.size.distribution)).astype(float)


def _size_record(design) -> dict:
    g = design.granular
    if g.soil_bin.sizes:
        return {"sizes": list(g.soil_bin.sizes), "fractions": list(g.soil_bin.fractions or [])}
    return {"diameter": g.size.diameter, "std": g.size.std, "distribution": g.size.distribution}


# ------------------------------------------------------------------------------------------ the key
def bin_record(design, box: BinBox) -> dict:
    """Everything that decides the bed, as JSON-able values (the cache key is its sha256)."""
    from workbench.materials import get_material, pair_spec

    g, run, spec = design.granular, design.run, design.granular.soil_bin
    soil = get_material(g.material, g.overrides.given())
    return {
        "version": FACTORY_VERSION, "bin": asdict(box), "material": asdict(soil),
        "wall": asdict(get_material(box.wall_material)),
        "pairs": {"self": asdict(pair_spec(g.material, g.material)),
                  "wall": asdict(pair_spec(g.material, box.wall_material))},
        "sizes": _size_record(design), "bulk_density": spec.bulk_density, "tolerance": spec.tolerance,
        "run": {"contact": run.contact.model_dump(mode="json"), "dt": run.dt, "dt_fraction": run.dt_fraction,
                "mass_model": run.mass_model, "thickness": run.thickness, "gravity": list(run.gravity),
                "random_seed": run.random_seed, "precision": run.precision, "arch": run.arch},
    }


def bin_key(record: dict) -> str:
    return hashlib.sha256(json.dumps(record, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def cache_folder(design) -> Path:
    given = design.granular.soil_bin.cache
    if given is None:
        return DEFAULT_CACHE
    base = design.source_path.parent if design.source_path is not None else Path.cwd()
    return base / given


def bin_metadata(path: Path) -> dict | None:
    """The ``soil_bin`` record of a state file, or None for a state file that is no soil bin."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if "soil_bin" not in data.files:
                return None
            raw = bytes(np.asarray(data["soil_bin"], np.uint8))
    except Exception:  # not an npz: read_state reports what is wrong with it
        return None
    try:
        return json.loads(raw.decode())
    except ValueError:
        raise UserError("its soil_bin record is damaged; delete the file to settle the bin again",
                        file=str(path)) from None


def check_bin_file(design, part, path: Path) -> None:
    """A soil bin's state file must belong to this design's bin and soil: else a UserError saying what differs."""
    meta = bin_metadata(Path(path))
    if meta is None:
        return
    box = bin_box(design, part)
    from workbench.materials import get_material

    soil = asdict(get_material(design.granular.material, design.granular.overrides.given()))
    made = meta.get("bin", {})
    problems = [f"bin {key}: file {made.get(key)!r}, design {value!r}" for key, value in asdict(box).items()
                if not (made.get(key) == value or (isinstance(value, float) and isinstance(made.get(key), float)
                                                   and abs(made[key] - value) <= 1e-9))]
    made_soil = meta.get("material", {})
    if made_soil.get("name") != soil["name"]:  # another soil: its name says it (not each of its parameters)
        problems.append(f"soil: file {made_soil.get('name')!r}, design {soil['name']!r}")
    else:
        problems += [f"soil {key}: file {made_soil.get(key)!r}, design {value!r}"
                     for key, value in soil.items() if made_soil.get(key) != value]
    if problems:
        made_box = BinBox(**made).describe() if set(made) == set(asdict(box)) else "?"
        raise UserError(f"this soil bin was settled for another design (a {made_box} bed of "
                        f"{meta.get('material', {}).get('name', '?')}); this design's bin is a {box.describe()} bed "
                        f"of {design.granular.material}. Give this design's own bin file, or replace "
                        "granular.initial_state by granular.soil_bin to settle (and cache) one for it",
                        file=str(path), problems=problems)


# ------------------------------------------------------------------------------------------ settling
def prepare_bin(design, part) -> Path:
    """The state file of the design's soil bin: from the cache, or settled now (and cached)."""
    box = bin_box(design, part)
    record = bin_record(design, box)
    key = bin_key(record)
    path = cache_folder(design) / f"{design.granular.material}-{key[:16]}.npz"
    if not path.is_file():
        _check_target(design, record)  # a target no bed reaches is refused before anything is written
        with _settling_lock(path, design):  # runs of a study started together settle the bin once, not each
            return _cached_or_settled(design, box, record, key, path)
    return _cached_or_settled(design, box, record, key, path)


@contextmanager
def _settling_lock(path: Path, design):
    """An exclusive lock on ``<path>.lock`` while the bin is looked up and settled: a second process asking
    for the same bin waits, then finds it cached. Where there is no fcntl (Windows) there is no lock."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle = open(path.with_suffix(".lock"), "a")
    except OSError as error:
        raise UserError(f"cannot write the soil bin cache ({error}); set granular.soil_bin.cache to a folder "
                        "that can be written", file=str(design.source_path or "")) from None
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _cached_or_settled(design, box: BinBox, record: dict, key: str, path: Path) -> Path:
    from workbench.files import atomic_npz

    if path.is_file():
        bed = (bin_metadata(path) or {}).get("bed", {})
        log(f"soil bin: reusing {path} ({box.describe()}, bulk density {bed.get('bulk_density', float('nan')):.1f} "
            f"kg/m^3, {bed.get('particles', '?')} disks)")
        return path
    log(f"soil bin: settling a {box.describe()} bed of {design.granular.material} (key {key[:16]})")
    bed, trials = _search(design, box, record)
    position, radius, result = bed
    meta = dict(record, key=key, trials=trials, bed=result)
    n = len(radius)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_npz(path, {"position": position, "radius": radius, "velocity": np.zeros((n, 2)),
                          "angular_velocity": np.zeros(n), "angle": np.zeros(n), "alive": np.ones(n, bool),
                          "soil_bin": np.frombuffer(json.dumps(meta).encode(), np.uint8)})
    except OSError as error:
        raise UserError(f"cannot write the soil bin cache ({error}); set granular.soil_bin.cache to a folder "
                        "that can be written", file=str(design.source_path or "")) from None
    log(f"soil bin: {n} disks, bulk density {result['bulk_density']:.1f} kg/m^3 (solid area fraction "
        f"{result['solid_fraction']:.4f}) after {len(trials)} settling(s); cached in {path}")
    return path


def _check_target(design, record: dict) -> None:
    target, density = record["bulk_density"], record["material"]["density"]
    if target is not None and target - record["tolerance"] > MAX_PACKING * density:
        raise UserError(
            f"granular.soil_bin.bulk_density {target:g} kg/m^3 is {target / density:.3f} of the particle density "
            f"{density:g} kg/m^3: no bed of disks packs denser than {MAX_PACKING:.4f} (hexagonal), and settled beds "
            f"reach about 0.80-0.86 ({0.80 * density:.0f}-{0.86 * density:.0f} kg/m^3). Lower bulk_density (it is "
            "the solid area fraction x particle density, not a 3D bulk density) or raise the particle density "
            "(granular.overrides.density)", file=str(design.source_path or ""))


def _search(design, box: BinBox, record: dict):
    """Settle at friction scales until the density is within tolerance; the bed and the trials made."""
    target, tol = record["bulk_density"], record["tolerance"]
    trials: list[dict] = []

    def trial(scale: float):
        bed = _settle(design, box, scale)
        trials.append({"friction_scale": scale, "bulk_density": bed[2]["bulk_density"]})
        log(f"soil bin: friction x {scale:.3g}: bulk density {bed[2]['bulk_density']:.1f} kg/m^3")
        return bed

    loose = trial(1.0)
    if target is None or abs(loose[2]["bulk_density"] - target) <= tol:
        return loose, trials
    key, where = "granular.soil_bin.bulk_density", str(design.source_path or "")
    if loose[2]["bulk_density"] > target + tol:
        raise UserError(f"{key} {target:g} kg/m^3 is looser than this soil settles: at its full friction the bed "
                        f"reaches {loose[2]['bulk_density']:.1f} kg/m^3, the loosest the factory makes. Raise "
                        f"bulk_density to at least {loose[2]['bulk_density'] - tol:.0f} kg/m^3, or raise the soil's "
                        "friction or rolling_friction (granular.overrides), or widen tolerance", file=where)
    dense = trial(0.0)
    if abs(dense[2]["bulk_density"] - target) <= tol:
        return dense, trials
    if dense[2]["bulk_density"] < target - tol:
        raise UserError(f"{key} {target:g} kg/m^3 cannot be reached: settled without friction the bed reaches "
                        f"{dense[2]['bulk_density']:.1f} kg/m^3, the densest the factory makes. Lower bulk_density to "
                        f"at most {dense[2]['bulk_density'] + tol:.0f} kg/m^3, widen the size distribution (std or "
                        "sizes), or raise the particle density (granular.overrides.density)", file=where)
    lo, hi = (0.0, dense), (1.0, loose)  # (scale, bed): lo denser than the target, hi looser
    best = min((dense, loose), key=lambda b: abs(b[2]["bulk_density"] - target))
    for _ in range(MAX_TRIALS - 2):
        d_lo, d_hi = lo[1][2]["bulk_density"], hi[1][2]["bulk_density"]
        s = lo[0] + (hi[0] - lo[0]) * (d_lo - target) / (d_lo - d_hi)
        span = hi[0] - lo[0]
        s = min(max(s, lo[0] + 0.1 * span), hi[0] - 0.1 * span)
        bed = trial(s)
        density = bed[2]["bulk_density"]
        if abs(density - target) <= tol:
            return bed, trials
        best = min((best, bed), key=lambda b: abs(b[2]["bulk_density"] - target))
        if density > target:
            lo = (s, bed)
        else:
            hi = (s, bed)
    raise UserError(f"{key} {target:g} kg/m^3 lies between what the factory reaches ({lo[1][2]['bulk_density']:.1f} "
                    f"and {hi[1][2]['bulk_density']:.1f} kg/m^3) but no bed of {MAX_TRIALS} settlings came within "
                    f"{tol:g} kg/m^3 (closest {best[2]['bulk_density']:.1f}): packings of few disks are noisy. Widen "
                    "granular.soil_bin.tolerance or make the bin longer or deeper", file=where)


def _settle(design, box: BinBox, scale: float):
    """One bed at friction scale ``scale``: (position, radius, result) in the part's frame."""
    from workbench.analysis.tillage import surface_profile
    from workbench.fill import fill_region

    width = box.x1 - box.x0
    depth = box.surface - box.floor
    surplus = SURPLUS
    for _ in range(3):
        rng = np.random.default_rng(design.run.random_seed)
        probe = _diameters(design, 2000, np.random.default_rng(design.run.random_seed))
        mean_area = float(np.mean(math.pi * probe ** 2 / 4))
        n = int(math.ceil(surplus * width * depth * GUESS_FRACTION / mean_area))
        radius = 0.5 * _diameters(design, n, rng)
        pitch = 2.0 * radius.max() * 1.02
        inner = width - 2 * FILL_INSET - 2 * pitch
        if inner <= 0:
            raise UserError(f"the soil bin ({box.describe()}) is narrower than a few of its largest disks "
                            f"({2e3 * radius.max():.3g} mm); make the bin longer or the disks smaller",
                            file=str(design.source_path or ""))
        height = 1.25 * n * pitch ** 2 * math.sqrt(3) / 2 / inner + 3 * pitch
        half = width / 2
        region = [(-half + FILL_INSET, FILL_INSET), (half - FILL_INSET, FILL_INSET), (half - FILL_INSET, height),
                  (-half + FILL_INSET, height)]
        placed = fill_region(region, radius, rng, count=n, angles=False)
        position, radius = _run(design, box, placed[:, :2], radius, scale, height + 2 * pitch, SETTLE_MIN)
        # the bed must stand above the surface everywhere before it is struck off
        edges = np.linspace(-half, half, max(2, int(width / (2 * radius.max())) + 1))
        _, top = surface_profile(position, radius, edges)
        if np.all(np.nan_to_num(top, nan=-np.inf) >= depth + radius.mean()):
            break
        surplus *= 1.15
    else:
        raise SimulationError(f"the soil bin's bed did not rise above its surface after three fills ({n} disks)")
    keep = position[:, 1] <= depth
    position, radius = _run(design, box, position[keep], radius[keep], 1.0, height + 2 * pitch, RELAX_MIN)
    fraction = solid_fraction(position, radius, (-half, 0.0, half, depth), MARGIN_DIAMETERS * 2 * radius.max())
    density = fraction * _soil_density(design)
    shifted = position + np.array([0.5 * (box.x0 + box.x1), box.floor])
    return shifted, radius, {"bulk_density": density, "solid_fraction": fraction, "particles": int(len(radius)),
                             "friction_scale": scale, "particle_density": _soil_density(design)}


def _soil_density(design) -> float:
    from workbench.materials import get_material

    return get_material(design.granular.material, design.granular.overrides.given()).density


def solid_fraction(position: np.ndarray, radius: np.ndarray, bed: tuple[float, float, float, float],
                   margin: float) -> float:
    """Disk area inside the bed [xmin, ymin, xmax, ymax] less ``margin`` on every side / that window's area."""
    import shapely

    xmin, ymin, xmax, ymax = bed[0] + margin, bed[1] + margin, bed[2] - margin, bed[3] - margin
    if not (xmax > xmin and ymax > ymin):
        raise UserError(f"the soil bin is too small to measure its density away from the walls ({margin * 1e3:.3g} mm "
                        "from each side); make the bin longer and deeper or the disks smaller")
    window = shapely.box(xmin, ymin, xmax, ymax)
    disks = shapely.buffer(shapely.points(position), radius, quad_segs=32)
    return float(np.sum(shapely.area(shapely.intersection(disks, window))) / window.area)


def _run(design, box: BinBox, position: np.ndarray, radius: np.ndarray, scale: float, height: float,
         least: float) -> tuple[np.ndarray, np.ndarray]:
    """Settle disks (box frame: origin mid-floor) to rest in an open box of the bin's width; the live ones."""
    from workbench.config import validate_design
    from workbench.materials import get_material
    from workbench.simulation import Simulation

    g = design.granular
    soil = get_material(g.material, g.overrides.given())
    overrides = dict(g.overrides.given(), friction=soil.friction * scale,
                     rolling_friction=soil.rolling_friction * scale)
    run = design.run.model_dump(mode="json")
    run.update(duration=SETTLE_MAX, checkpoint_interval=None)
    run["capacity"]["particles"] = None  # the box holds the surplus, more than the bed
    data = {"name": "soil-bin", "part": {"generator": "box",
                                         "parameters": {"width": box.x1 - box.x0, "height": height},
                                         "bodies": {"box": {"material": box.wall_material}}},
            "granular": {"material": g.material, "overrides": overrides, "shape": "disk",
                         "particles": [{"position": [float(x), float(y)], "radius": float(r)}
                                       for (x, y), r in zip(position, radius)]},
            "run": run, "output": {"video": False}}
    sim = Simulation(validate_design(data), quiet=True)
    t = 0.0
    while True:
        t = min(t + SETTLE_CHUNK, SETTLE_MAX)
        sim.advance(t)
        st = sim.engine.state()
        if np.count_nonzero(st["alive"]) < len(radius):
            raise SimulationError(f"{len(radius) - np.count_nonzero(st['alive'])} soil disks left the settling box",
                                  time=t)
        speed = float(np.max(np.hypot(*st["velocity"].T)))
        if t >= least and speed < REST_SPEED:
            return st["position"].copy(), st["radius"].copy()
        if t >= SETTLE_MAX:
            raise SimulationError(f"the soil bin did not come to rest within {SETTLE_MAX:g} s (fastest disk "
                                  f"{speed:.3g} m/s); lower the soil's restitution or run.dt_fraction", time=t)


__all__ = ["BIN_BODY", "BinBox", "bin_box", "bin_key", "bin_metadata", "bin_record", "cache_folder",
           "check_bin_file", "check_soil_bin_spec", "prepare_bin", "solid_fraction"]
