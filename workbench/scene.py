"""Design -> scene: the part's bodies, the seeds (disks or clumps) placed in the hopper, the materials.

Plain Python + numpy; the result is a ``kernels.scene.Scene`` plus what analysis and rendering need to know
about it (``SceneInfo``). Same design + same random seed -> the same scene, bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from kernels.config import EngineConfig
from kernels.runtime import thread_count
from kernels.scene import ARC, MOTION_FIELDS, SEGMENT, MaterialSpec, PairSpec, Scene
from workbench.config import Design
from workbench.errors import UserError
from workbench.geometry import Arc, Body, Motion, PartGeometry, Segment
from workbench.scene_bonds import check_bonds


@dataclass
class SceneInfo:
    part: PartGeometry
    material_names: list[str]
    seed_material: MaterialSpec
    templates: list[str]  # clump template name per particle
    inlet_times: np.ndarray = field(default_factory=lambda: np.zeros(0))  # activation time per dormant seed
    inlet_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    inlet_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    import_report: str = ""
    import_warnings: list[str] = field(default_factory=list)  # what the run log should show (open contours)


def part_for_design(design: Design) -> tuple[PartGeometry, str]:
    """The part's geometry from its generator or its DXF, with per-body overrides applied, and the DXF
    import report's summary (empty for a generator)."""
    geometry, report, _ = _part_for_design(design)
    return geometry, report


def _part_for_design(design: Design) -> tuple[PartGeometry, str, list[str]]:
    """``part_for_design`` plus the import's warnings (open contours) for the run log."""
    report, warnings = "", []
    if design.part.generator:
        geometry = _generated_part(design)
    else:
        geometry, report, warnings = _drawn_part(design)
    _apply_part_keys(design, geometry)
    return geometry, report, warnings


def _generated_part(design: Design) -> PartGeometry:
    """The generator's part, with the design's per-body motion, material and colour overrides."""
    part = design.part
    from workbench.geometry.generators import generate_part as generate

    try:
        geometry = generate(part.generator, dict(part.parameters))
    except UserError as error:
        if error.file:
            raise
        # the generator knows the parameters, not the file: say where they are written
        raise UserError(f"part.parameters of generator {part.generator!r}: {error.message}",
                        file=str(design.source_path or ""), problems=error.problems) from None
    unknown = sorted(set(part.bodies) - {b.name for b in geometry.bodies})
    if unknown:
        raise UserError(f"part.bodies names {unknown}, but generator {part.generator!r} makes bodies "
                        f"{[b.name for b in geometry.bodies]}; use one of those names",
                        file=str(design.source_path or ""))
    bodies = []
    for body in geometry.bodies:
        spec = part.bodies.get(body.name)
        if spec is not None:
            body = replace(body, motion=spec.applied_to(body.motion), material=spec.material or body.material,
                           color=spec.color or body.color)
        bodies.append(body)
    geometry.bodies = bodies
    return geometry


def _drawn_part(design: Design) -> tuple[PartGeometry, str, list[str]]:
    """The part read from the design's DXF (one body per layer), its import report and open-contour warnings."""
    part = design.part
    from workbench.cad.dxf_import import LayerSpec, import_dxf

    layers = {name: LayerSpec(motion=spec.to_motion(), material=spec.material or design.granular.wall_material,
                              body=name) for name, spec in part.layers.items()}
    bodies, rep = import_dxf(design.dxf_path, layers=layers, units=part.units)
    warnings = [f"{design.dxf_path.name}: {c.describe()}" for c in rep.open_contours]
    if part.fill_region is None and design.granular.particles is None:
        raise UserError("a DXF part needs part.fill_region (the polygon where seeds start), e.g. "
                        "[[-30 mm, 40 mm], [30 mm, 40 mm], [30 mm, 90 mm], [-30 mm, 90 mm]]",
                        file=str(design.source_path or ""))
    return PartGeometry(name=design.name, bodies=bodies), rep.summary(), warnings


def _apply_part_keys(design: Design, geometry: PartGeometry) -> None:
    """part.fill_region, part.release_line and part.domain where the design gives them; a domain 10 % wider
    than the part where neither the design nor the generator does."""
    part = design.part
    if part.fill_region is not None:
        geometry.fill_region = [tuple(p) for p in part.fill_region]
    if part.release_line is not None:
        rl = part.release_line
        geometry.release_line = (rl.y, rl.xmin, rl.xmax)
    if part.domain is not None:
        geometry.domain = tuple(part.domain)
    if geometry.domain is None:
        xmin, ymin, xmax, ymax = geometry.bounds()
        margin = 0.1 * max(xmax - xmin, ymax - ymin)
        geometry.domain = (xmin - margin, ymin - margin, xmax + margin, ymax + margin)


def _materials(design: Design, bodies: list[Body]) -> tuple[list[MaterialSpec], list[str], dict, np.ndarray]:
    from workbench.materials import get_material, pair_spec

    g = design.granular
    seed = get_material(g.material, g.overrides.given())
    names = [g.material]
    body_mats = []
    for body in bodies:
        spec = design.part.bodies.get(body.name) or design.part.layers.get(body.name)
        name = (spec.material if spec is not None and spec.material else None) or (
            g.wall_material if g.wall_material != "steel" else body.material)
        if name not in names:
            names.append(name)
        body_mats.append(names.index(name))
    mats = [seed] + [get_material(n) for n in names[1:]]
    if design.run.contact.parameters:  # a law's own material parameters: the same for every material
        mats = [replace(m, extra={**m.extra, **design.run.contact.parameters}) for m in mats]
    pairs = {}
    for j, name in enumerate(names):
        p = pair_spec(g.material, name)
        if any(v is not None for v in (p.restitution, p.friction, p.rolling_friction)):
            pairs[(0, j)] = p
    # a user override of the seed's own property wins over the library's pair values for seed-seed
    over = g.overrides.given()
    if (0, 0) in pairs:
        pairs[(0, 0)] = PairSpec(**{k: (None if k in over else getattr(pairs[(0, 0)], k))
                                    for k in ("restitution", "friction", "rolling_friction")})
    return mats, names, pairs, np.array(body_mats, dtype=np.int32)


def primitive_arrays(bodies: list[Body]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scene boundary arrays (prim_kind, prim_data, prim_body, body_motion) from bodies."""
    kinds, data, owner = [], [], []
    for bi, body in enumerate(bodies):
        for prim in body.primitives:
            if isinstance(prim, Segment):
                kinds.append(SEGMENT)
                data.append([prim.a[0], prim.a[1], prim.b[0], prim.b[1], 0.0])
            elif isinstance(prim, Arc):
                kinds.append(ARC)
                data.append([prim.center[0], prim.center[1], prim.radius, prim.start, prim.sweep])
            else:
                raise TypeError(f"body {body.name!r} holds a {type(prim).__name__}; expected Segment or Arc")
            owner.append(bi)
    motion = np.array([_motion_row(b.motion) for b in bodies], float).reshape(-1, len(MOTION_FIELDS))
    return (np.array(kinds, np.int32), np.array(data, float).reshape(-1, 5), np.array(owner, np.int32), motion)


def _motion_row(m: Motion) -> list[float]:
    return [m.center[0], m.center[1], m.omega, m.ramp_time, m.velocity[0], m.velocity[1],
            m.amplitude[0], m.amplitude[1], m.frequency, m.phase]


def _seed_shapes(design: Design, n: int, rng: np.random.Generator):
    """Per seed: (offsets, radii, area-template name) with sizes drawn from the size distribution."""
    from workbench.seeds import clump_from_outline, make_template, sample_sizes

    g = design.granular
    shape, size = g.shape, g.size
    if shape.outline is not None:
        template, _ = clump_from_outline(shape.outline, int(shape.pebbles or 5))
        return [template] * n
    name = shape.template or "disk"
    if name == "disk":
        diameters = sample_sizes(rng, n, size.diameter, size.std, size.distribution)
        return [make_template("disk", float(d)) for d in np.atleast_1d(diameters)]
    dims = sample_sizes(rng, n, (size.length, size.width), (size.std_length, size.std_width), size.distribution)
    cache: dict[tuple, object] = {}
    out = []
    for length, width in np.asarray(dims).reshape(n, 2):
        key = (round(float(length), 5), round(float(width), 5))  # 10 um classes keep template building cheap
        if key not in cache:
            cache[key] = make_template(name, key[0], key[1], shape.pebbles)
        out.append(cache[key])
    return out


@dataclass
class _Seeds:
    """A scene's seeds before they become pebbles: the template of each (the placed ones first, then the
    inlet's), the start pose (x, y, angle) of the placed ones, everyone's start velocity and spin, and the
    activation time of each inlet seed."""

    templates: list
    placed: np.ndarray
    velocity: np.ndarray
    spin: np.ndarray
    inlet_times: np.ndarray = field(default_factory=lambda: np.zeros(0))


def build_scene(design: Design) -> tuple[Scene, SceneInfo]:
    geometry, report, warnings = _part_for_design(design)
    mats, names, pairs, body_mats = _materials(design, geometry.bodies)
    g = design.granular
    rng = np.random.default_rng(design.run.random_seed)
    seeds = _given_seeds(g) if g.particles else _filled_seeds(design, geometry, rng)
    if not seeds.templates:
        raise UserError("the design creates no seeds; set granular.count, granular.fill_level, granular.inlet "
                        "or granular.particles", file=str(design.source_path or ""))
    info = SceneInfo(part=geometry, material_names=names, seed_material=mats[0],
                     templates=[t.name for t in seeds.templates], import_report=report,
                     import_warnings=warnings)
    positions, alive = _start_poses(design, seeds, rng, info)
    masses, inertias, owners, offsets, radii = _pebbles(design, seeds.templates, mats[0])
    kinds, data, prim_body, motion = primitive_arrays(geometry.bodies)
    n, run = len(seeds.templates), design.run
    scene = Scene(
        position=positions[:, :2].copy(), velocity=seeds.velocity, angle=positions[:, 2].copy(),
        angular_velocity=seeds.spin, mass=masses, inertia=inertias,
        material=np.zeros(n, np.int32), pebble_owner=owners, pebble_offset=offsets, pebble_radius=radii,
        prim_kind=kinds, prim_data=data, prim_body=prim_body, body_motion=motion, body_material=body_mats,
        body_names=[b.name for b in geometry.bodies], materials=mats, pairs=pairs,
        gravity=tuple(run.gravity), dt=run.dt, domain=tuple(geometry.domain),
        release_line=geometry.release_line, alive=alive,
        bonds=None if run.bonds is None else run.bonds.spec(run.random_seed),
    )
    check_bonds(design, scene)
    return scene, info


def _given_seeds(g) -> _Seeds:
    """granular.particles: disks given one by one, with their position and velocities."""
    from workbench.seeds import make_template

    templates = [make_template("disk", 2 * p.radius) for p in g.particles]
    placed = np.array([[p.position[0], p.position[1], 0.0] for p in g.particles])
    velocity = np.array([p.velocity for p in g.particles], float)
    spin = np.array([p.angular_velocity for p in g.particles], float)
    return _Seeds(templates, placed, velocity, spin)


def _filled_seeds(design: Design, geometry: PartGeometry, rng: np.random.Generator) -> _Seeds:
    """Seeds filled into the part's fill region (granular.count or fill_level) or read from the initial
    state file, plus the inlet's, at rest. Draws from ``rng`` in a fixed order: inlet schedule, sizes, fill."""
    from workbench.fill import inlet_schedule

    g = design.granular
    inlet_times = inlet_schedule(g.inlet.rate, design.run.duration, rng) if g.inlet else np.zeros(0)
    if g.initial_state is not None or g.soil_bin is not None:  # a state file, or a (cached) soil bin
        return _seeds_from_file(design, geometry, rng, inlet_times)
    n_fill = int(g.count or 0) if g.fill_level is None else None
    n_guess = n_fill if n_fill is not None else 4000
    templates = _seed_shapes(design, n_guess + len(inlet_times), rng)
    placed = _fill(design, geometry, templates[:n_guess], n_fill, rng) if n_fill != 0 else np.zeros((0, 3))
    templates = list(templates[: len(placed)]) + list(templates[n_guess:])
    return _Seeds(templates, placed, np.zeros((len(templates), 2)), np.zeros(len(templates)), inlet_times)


def _seeds_from_file(design: Design, geometry: PartGeometry, rng: np.random.Generator,
                     inlet_times: np.ndarray) -> _Seeds:
    """granular.initial_state or soil_bin: disks read from a file (checked against the part), then the
    inlet's seeds."""
    from workbench.initial_state import load_initial_state
    from workbench.seeds import make_template

    start = load_initial_state(design, geometry)
    templates = [make_template("disk", 2 * r) for r in start.radius]
    templates += _seed_shapes(design, len(inlet_times), rng) if len(inlet_times) else []
    velocity, spin = np.zeros((len(templates), 2)), np.zeros(len(templates))
    velocity[: start.n], spin[: start.n] = start.velocity, start.angular_velocity
    return _Seeds(templates, np.column_stack([start.position, start.angle]), velocity, spin, inlet_times)


def _fill(design: Design, geometry: PartGeometry, templates: list, count: int | None,
          rng: np.random.Generator) -> np.ndarray:
    """Start poses of ``count`` seeds (None: up to granular.fill_level) dropped into the fill region."""
    from workbench.fill import fill_region

    g = design.granular
    if geometry.fill_region is None:
        raise UserError("this part has no fill region; give part.fill_region or granular.particles",
                        file=str(design.source_path or ""))
    try:
        return fill_region(geometry.fill_region, [t.bounding_radius for t in templates], rng,
                           count=count, fill_level=g.fill_level, obstacles=geometry.bodies)
    except UserError as error:
        if error.file:
            raise
        key = "granular.count" if g.fill_level is None else "granular.fill_level"
        raise UserError(f"{key}: {error.message}", file=str(design.source_path or ""),
                        problems=error.problems) from None


def _start_poses(design: Design, seeds: _Seeds, rng: np.random.Generator,
                 info: SceneInfo) -> tuple[np.ndarray, np.ndarray]:
    """(x, y, angle) and alive flag per seed: the placed ones alive, the inlet's dormant at random spots of
    the inlet region (their schedule and spots go into ``info``)."""
    n, inlet_n = len(seeds.templates), len(seeds.inlet_times)
    positions = np.zeros((n, 3))
    positions[: len(seeds.placed)] = seeds.placed
    alive = np.ones(n, bool)
    if inlet_n:
        region = np.asarray(design.granular.inlet.region, float)
        lo, hi = region.min(axis=0), region.max(axis=0)
        ids = np.arange(n - inlet_n, n)
        pts = np.column_stack([rng.uniform(lo[0], hi[0], inlet_n), rng.uniform(lo[1], hi[1], inlet_n),
                               rng.uniform(0, 2 * math.pi, inlet_n)])
        positions[ids] = pts
        alive[ids] = False
        info.inlet_times, info.inlet_positions, info.inlet_ids = seeds.inlet_times, pts, ids
    return positions, alive


def _pebbles(design: Design, templates: list, seed: MaterialSpec):
    """Per seed mass and moment of inertia; per pebble owner, offset and radius (the scene's arrays)."""
    from workbench.seeds import mass_properties

    run = design.run
    masses, inertias, owners, offsets, radii = [], [], [], [], []
    for i, t in enumerate(templates):
        m, inertia = mass_properties(t, seed.density, run.mass_model, run.thickness)
        masses.append(m)
        inertias.append(inertia)
        owners += [i] * len(t.radii)
        offsets.append(np.asarray(t.offsets, float).reshape(-1, 2))
        radii.append(np.asarray(t.radii, float))
    return (np.array(masses), np.array(inertias), np.array(owners, np.int32), np.concatenate(offsets),
            np.concatenate(radii))


LANES_MIN_PARTICLES = 512  # below this one lane beats several (equal at ~300 disks): docs/performance.md


def choose_stepper(arch: str, particles: int, threads: int | None = None, stepper: str = "auto") -> tuple[bool, int]:
    """(serial, lanes) of the EngineConfig for a run: how its steps are launched.

    On a CPU every step runs in one launch per frame interval: on one thread (serial) below
    LANES_MIN_PARTICLES, where the barriers between phases would cost more than half the work saves, and on
    all ``threads`` (lanes) from there. The parallel stepper (a thread-pool hand-off per loop, 10 a step) is
    for GPUs; on a CPU it is slower at every size measured (docs/performance.md). ``stepper`` forces one."""
    lanes = thread_count(threads)
    if stepper == "auto":
        if arch != "cpu":
            stepper = "parallel"
        else:
            stepper = "lanes" if particles >= LANES_MIN_PARTICLES and lanes > 1 else "serial"
    if stepper == "parallel":
        return False, 1
    if stepper == "lanes":
        if arch != "cpu":
            raise ValueError(f"run.stepper: lanes is a CPU stepper; arch {arch!r} runs auto or parallel")
        return True, lanes
    return True, 1


def _pow2(n: int, floor: int) -> int:
    return max(floor, 1 << max(0, math.ceil(math.log2(max(n, 1)))))


def primitives_within(kinds: np.ndarray, data: np.ndarray, reach: float) -> int:
    """An upper bound of how many of these primitives lie within ``reach`` of any one point.

    The primitives are sampled every ``reach / 4`` (each sample stands for the piece within ``s / 2`` of it),
    and the count is taken at the points of a grid ``reach / 2`` apart near them, with the radius widened by
    half a cell diagonal and half a sample spacing: every point is that close to a grid point, so no point
    has more primitives within ``reach`` than the largest count found."""
    from scipy.spatial import cKDTree

    k = len(kinds)
    if k == 0 or reach <= 0:
        return 0
    data = np.asarray(data, float).reshape(-1, 5)
    spacing, h = reach / 4, reach / 2
    arc = np.asarray(kinds) == ARC
    length = np.where(arc, np.abs(data[:, 2] * data[:, 4]), np.hypot(data[:, 2] - data[:, 0], data[:, 3] - data[:, 1]))
    pieces = np.maximum(1, np.ceil(length / spacing)).astype(np.int64)
    owner = np.repeat(np.arange(k), pieces)
    frac = (np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces) + 0.5) / pieces[owner]
    d = data[owner]
    angle = d[:, 3] + frac * d[:, 4]
    pts = np.where(arc[owner][:, None],
                   np.column_stack([d[:, 0] + d[:, 2] * np.cos(angle), d[:, 1] + d[:, 2] * np.sin(angle)]),
                   d[:, 0:2] + frac[:, None] * (d[:, 2:4] - d[:, 0:2]))
    slack = (length[owner] / pieces[owner]) / 2
    radius = reach + h * math.sqrt(0.5) + float(slack.max())
    cells = np.unique(np.floor(pts / h).astype(np.int64), axis=0)
    span = int(math.ceil(radius / h))
    steps = np.arange(-span, span + 1)
    offsets = np.array(np.meshgrid(steps, steps)).reshape(2, -1).T
    grid = np.unique((cells[:, None, :] + offsets[None, :, :]).reshape(-1, 2), axis=0) * h
    tree = cKDTree(pts)
    samples = tree.query_ball_point(grid, radius, return_length=True)  # >= the primitives there
    order = np.argsort(-samples, kind="stable")
    best = 0
    for lo in range(0, len(grid), 256):  # the most crowded grid points first, until none can beat best
        batch = order[lo:lo + 256]
        if samples[batch[0]] <= best:
            break
        near = tree.query_ball_point(grid[batch], radius)
        which = np.repeat(np.arange(len(batch)), samples[batch])
        prims = owner[np.concatenate([np.asarray(x, np.int64) for x in near])]
        pairs = np.unique(which * k + prims)
        best = max(best, int(np.bincount(pairs // k).max()))
    return best


def wall_slots_needed(scene: Scene, skin: float) -> int:
    """Wall slots a pebble may need: primitives within its radius + the Verlet skin of any point. Fixed
    bodies are counted together; each moving body on its own and added, as it may pass any fixed wall."""
    if scene.n_primitives == 0:
        return 0
    reach = float(scene.pebble_radius.max()) + skin
    moving = np.any(scene.body_motion[:, [2, 4, 5, 6, 7]] != 0.0, axis=1)
    fixed = ~moving[scene.prim_body]
    total = primitives_within(scene.prim_kind[fixed], scene.prim_data[fixed], reach) if fixed.any() else 0
    for b in np.flatnonzero(moving):
        sel = scene.prim_body == b
        total += primitives_within(scene.prim_kind[sel], scene.prim_data[sel], reach)
    return total


def contact_slots_needed(scene: Scene, skin: float) -> int:
    """Contact slots a pebble may need: the seeds (their smallest pebbles, hexagonally packed, the densest
    packing of disks) within reach of its largest pebble, times the pebbles a seed has at most."""
    if scene.n_pebbles == 0:
        return 0
    rmin, rmax = float(scene.pebble_radius.min()), float(scene.pebble_radius.max())
    per = int(np.bincount(scene.pebble_owner).max())
    disks = 0.9069 * ((rmax + skin + 2 * rmin) / rmin) ** 2
    return int(math.ceil(disks * per)) - 1


def _slots(given: set[str], key: str, value: float, needed: int) -> int:
    """A slot capacity: the design's value where it gives one, else the default or what the scene needs,
    rounded up to a multiple of 4 (runs of similar scenes reuse the compiled kernels)."""
    if key in given:
        return max(1, int(value))
    return max(int(value), 4 * math.ceil(needed / 4))


def engine_config(design: Design, scene: Scene) -> EngineConfig:
    """Capacities rounded up to powers of two, so edits that change counts a little reuse compiled kernels.
    Slots per pebble are sized from the scene (`wall_slots_needed`, `contact_slots_needed`) unless the
    design gives them; a run grows them when a step needs more (`Simulation`)."""
    cap = design.run.capacity
    n = max(scene.n_particles, int(cap.particles or 0))
    pebbles_per = scene.n_pebbles / max(scene.n_particles, 1)
    skin = 0.6 * float(scene.pebble_radius.min()) if scene.n_pebbles else 0.0  # StepOptions' default skin
    given = set(cap.model_fields_set)
    return EngineConfig(
        particles=_pow2(n, 256), pebbles=_pow2(int(math.ceil(n * pebbles_per)), 256),
        primitives=_pow2(scene.n_primitives, 256), bodies=16, materials=8,
        neighbors=_slots(given, "contacts_per_particle", cap.contacts_per_particle, contact_slots_needed(scene, skin)),
        wall_neighbors=_slots(given, "wall_contacts_per_particle", cap.wall_contacts_per_particle,
                              wall_slots_needed(scene, skin)),
        normal=design.run.contact.normal, tangential=design.run.contact.tangential,
        rolling=design.run.contact.rolling, bonds=scene.bonds is not None,
        clumps=not scene.disks_only,  # seeds that are single disks: no pebble poses, no lever arms
        **dict(zip(("serial", "lanes"), choose_stepper(design.run.arch, n, design.run.threads, design.run.stepper))),
    )
