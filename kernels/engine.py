"""Host API of the 2D DEM engine: build from a Scene, step, read back as numpy, save/load state.

An Engine owns fixed-capacity fields; ``load(scene)`` uploads a new scene into them (no recompilation),
``step(n)`` advances n steps with one kernel launch each and no host-device copies.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import taichi as ti

from kernels.columns import MOTION as M
from kernels.fields import (BAR_ABORT, BAR_ALLOWANCE, BAR_LIMIT, BAR_PATIENCE, BAR_STOP, CapacityError, EngineConfig,
                            allocate, group_fields, history_fields, state_fields)
from kernels import bonds
from kernels.bond_forces import BondMixin
from kernels.forces import ForcesMixin
from kernels.lane_choice import LaneChoice
from kernels.laws import Composition, compile_devices, compile_laws
from kernels.runtime import ensure_init, thread_count
from kernels.scene import ARC, Scene
from kernels.adjacency import primitive_adjacency, primitive_ends  # noqa: F401  (re-exported)
from kernels.lanes import SPIN_LIMIT, STOP_NONE
from kernels.readback import widen_state  # noqa: F401  (re-exported)
from kernels.stepper import StepperMixin
from kernels.wall_search import WallSearchMixin


# The lanes stepper's budget of barrier polls per lane and launch: LANE_PATIENCE, plus per step done
# LANE_ALLOWANCE_PER_PEBBLE per pebble of the scene (at least LANE_ALLOWANCE_MIN). A poll is a few times
# shorter than a lane's work per pebble and step, so a lane waits much less at its barriers than it works
# unless the host runs something else on the core the other lane needs (LanesMixin._step_lanes,
# kernels/lane_choice.py).
LANE_PATIENCE = 1 << 16
LANE_ALLOWANCE_PER_PEBBLE = 1
LANE_ALLOWANCE_MIN = 1 << 10


@dataclass(frozen=True)
class StepOptions:
    """Options of one loaded scene (all runtime data)."""

    dt_fraction: float = 0.02  # dt = fraction * smallest collision time when the scene gives no dt
    skin: float | None = None  # Verlet skin; default 0.6 * smallest pebble radius
    tangential_ratio: float | None = 2.0 / 7.0  # k_t/k_n for linear laws; None: from Poisson's ratio
    tangential_damping: float = 0.5  # c_t/c_n (LAMMPS convention gamma_t = gamma_n/2)
    impact_speed: float = 1.0  # m/s, for the Hertz collision time


class Engine(StepperMixin, ForcesMixin, WallSearchMixin, BondMixin):
    def __init__(self, config: EngineConfig | None = None, arch: str | None = None, precision: str | None = None,
                 threads: int | None = None):
        state = ensure_init(arch=arch, precision=precision, threads=threads)
        self.config = config or EngineConfig()
        if self.config.lanes > 1:
            if state["arch"] != "cpu":
                raise ValueError(f"EngineConfig.lanes={self.config.lanes} needs a CPU runtime (this one runs "
                                 f"{state['arch']}); on a GPU use the parallel stepper (serial=False, lanes=1)")
            if self.config.lanes > thread_count():
                raise ValueError(f"EngineConfig.lanes={self.config.lanes} exceeds the runtime's "
                                 f"{thread_count()} CPU threads: lanes would wait for lanes that never run; "
                                 "use lanes <= threads")
        self.laws = self.config.laws  # the contact laws, compiled in (StepperMixin._contact)
        compile_laws(self.laws)
        self.law_columns = tuple(self.laws.law_columns(one) for one in self.laws.laws)
        self.history_counts = (len(self.laws.tangential.history), len(self.laws.rolling.history))
        self._normal_contact, self._tangential_contact, self._rolling_contact = (
            one.contact.func() for one in self.laws.laws)
        self.clumps = self.config.clumps
        self.peaks = self.config.peaks
        self.bonds = self.config.bonds
        if self.bonds:
            compile_devices([bonds])
        self.state_fields = state_fields(self.config)
        self.fields = allocate(self.config)  # by name (checkpoints, load); the kernels read them by group
        groups = group_fields(self.fields)
        self.particles, self.pebble, self.contacts = groups["particles"], groups["pebble"], groups["contacts"]
        self.bounds, self.grid, self.sensors, self.lanes = (groups["bounds"], groups["grid"], groups["sensors"],
                                                              groups["lanes"])
        self.bonding = groups["bonding"]  # the parallel bonds' parameters, counts and events (kernels.bonds)
        self.pair_history = tuple(self.fields[name] for name in history_fields(self.config, "h"))
        self.wall_history = tuple(self.fields[name] for name in history_fields(self.config, "hw"))
        self.law_history = self.pair_history[:len(self.laws.history)]  # the laws' part (then the bonds')
        self.bond_step: int | None = None  # the step after which the scene's bonds are made
        self.step_count = 0
        self.lane_choice = LaneChoice(self.config.lanes)  # how many lanes each launch runs (see load)
        self.modes_for = 0  # the lane count the pebbles' gather modes were set for (0: all clear, fit any)
        self.serial_kernel_built = False  # whether a lanes engine has launched the serial kernel (compiled it)
        self.dt = 0.0
        self.collision_time = 0.0
        self.scene: Scene | None = None
        self._static_arrays: dict[str, np.ndarray] | None = None
        self._shadow: dict[str, object] | None = None  # keep_state's device-side copy of the state fields
        self._shadow_pairs: tuple = ()
        self._kept_step = 0
        self._float = np.float32 if self.particles.x.dtype == ti.f32 else np.float64  # what state() reads back

    # ------------------------------------------------------------------ building
    def _check_capacity(self, scene: Scene) -> None:
        cfg = self.config
        for label, need, have in (
            ("particles", scene.n_particles, cfg.particles), ("pebbles", scene.n_pebbles, cfg.pebble_capacity),
            ("primitives", scene.n_primitives, cfg.primitives), ("bodies", scene.n_bodies, cfg.bodies),
            ("materials", len(scene.materials), cfg.materials),
        ):
            if need > have:
                raise CapacityError(label, have, f"scene needs {need} {label} but the engine holds {have}; "
                                                 f"build the engine with a larger EngineConfig.{label}")

    def load(self, scene: Scene, options: StepOptions | None = None) -> list[str]:
        """Upload a scene (replacing any previous one). Returns warnings (e.g. a dt above the stability bound)."""
        opts = options or StepOptions()
        self._check_capacity(scene)
        self._static_arrays = None
        notes: list[str] = []
        n, p, k, b = scene.n_particles, scene.n_pebbles, scene.n_primitives, scene.n_bodies
        cfg = self.config

        def put(name: str, arr: np.ndarray, count: int) -> None:
            field = self.fields[name]
            full = np.zeros_like(field.to_numpy())
            full[:count] = arr
            field.from_numpy(full)

        for f in self.fields.values():  # clear everything, including history and accumulators
            f.fill(0)
        self.lanes.barrier[BAR_LIMIT] = SPIN_LIMIT
        self.lanes.barrier[BAR_PATIENCE] = LANE_PATIENCE
        self.lanes.barrier[BAR_ALLOWANCE] = max(LANE_ALLOWANCE_MIN, scene.n_pebbles * LANE_ALLOWANCE_PER_PEBBLE)
        self.lane_choice = LaneChoice(self.config.lanes, after=self.lane_choice)  # (the same host)
        self.modes_for = 0
        mass = np.asarray(scene.mass, float)
        inertia = np.asarray(scene.inertia, float)
        put("x", scene.position, n)
        put("v", scene.velocity, n)
        put("theta", scene.angle, n)
        put("w", scene.angular_velocity, n)
        put("mass", mass, n)
        put("inertia", inertia, n)
        put("inv_mass", np.where(mass > 0, 1.0 / np.maximum(mass, 1e-300), 0.0), n)
        put("inv_inertia", np.where(inertia > 0, 1.0 / np.maximum(inertia, 1e-300), 0.0), n)
        put("mat", scene.material.astype(np.int32), n)
        put("alive", (np.ones(n) if scene.alive is None else np.asarray(scene.alive)).astype(np.int32), n)
        put("force", mass[:, None] * np.asarray(scene.gravity)[None, :], n)
        owner = scene.pebble_owner.astype(np.int32)
        if p and np.any(np.diff(owner) < 0):
            raise ValueError("scene.pebble_owner must be sorted (pebbles grouped by particle)")
        if not cfg.clumps and not scene.disks_only:
            raise ValueError("this engine was built with EngineConfig(clumps=False), for scenes of single "
                             "disks at their centres, but the scene has a multi-disk clump or an offset disk; "
                             "build the engine with clumps=True")
        first = np.searchsorted(owner, np.arange(n)).astype(np.int32)
        count = np.bincount(owner, minlength=n).astype(np.int32)
        put("first_pebble", first, n)
        put("n_pebble", count, n)
        put("owner", owner, p)
        put("offset", scene.pebble_offset, p)
        put("prad", scene.pebble_radius, p)
        pos = scene.position[owner] + _rotate(scene.pebble_offset, scene.angle[owner])
        put("ppos", pos, p)
        put("pbuild", pos, p)

        data = np.array(scene.prim_data, float).reshape(-1, 5)
        arcs = scene.prim_kind == ARC
        neg = arcs & (data[:, 4] < 0)  # store every arc counter-clockwise
        data[neg, 3] += data[neg, 4]
        data[neg, 4] = -data[neg, 4]
        put("pkind", scene.prim_kind.astype(np.int32), k)
        put("pdata", data, k)
        put("pbody", scene.prim_body.astype(np.int32), k)
        scale = max(1e-3, float(np.max(np.abs(data[:, :3]))) if k else 1.0)
        put("padj", primitive_adjacency(scene.prim_kind, data, scene.prim_body, 1e-9 * scale), k)
        put("motion", scene.body_motion, b)
        put("bmat", scene.body_material.astype(np.int32), b)

        table = self.laws.pair_table(scene.materials, scene.pairs, opts.tangential_ratio, opts.tangential_damping,
                                     set(int(m) for m in scene.body_material))
        full_table = np.zeros(self.fields["pair"].shape)
        full_table[: table.shape[0], : table.shape[1]] = table
        self.fields["pair"].from_numpy(full_table)

        rmin = float(scene.pebble_radius.min()) if p else 1e-3
        rmax = float(scene.pebble_radius.max()) if p else 1e-3
        skin = opts.skin if opts.skin is not None else 0.6 * rmin
        self._set_grid(scene.domain, 2 * rmax + skin)
        self._load_wall_grid(scene.prim_kind, data, scene.prim_body, b, rmax + skin)
        self.particles.n_particles[None], self.pebble.n_pebbles[None] = n, p
        self.bounds.n_primitives[None], self.bounds.n_bodies[None] = k, b
        self.contacts.skin[None] = skin
        self.particles.gravity[None] = scene.gravity
        self.bounds.domain[None] = scene.domain
        self.sensors.wear_coefficient[None] = scene.wear_coefficient
        if scene.release_line is not None:
            self.sensors.release[None] = scene.release_line
            self.sensors.has_release[None] = 1
        self.bounds.travel_rate[None] = _travel_rate(scene)
        self.sensors.n_chunks[None] = cfg.chunks
        self.sensors.chunk_size[None] = max(1, -(-p // cfg.chunks))
        self.contacts.rebuild[None] = 1

        self.collision_time = _smallest_collision_time(scene, table, self.laws, opts.impact_speed)
        stable = self.collision_time * opts.dt_fraction
        self.dt = float(scene.dt) if scene.dt else stable
        if self.dt > 0.2 * self.collision_time:
            msg = (f"time step {self.dt:.3g} s is above the stability bound 0.2 t_c = "
                   f"{0.2 * self.collision_time:.3g} s (t_c = {self.collision_time:.3g} s); use dt: auto "
                   "or a smaller dt, or softer materials")
            warnings.warn(msg, stacklevel=2)
            notes.append(msg)
        self.step_count = 0
        self.scene = scene
        self._load_bonds(scene, skin)
        return notes

    def _load_bonds(self, scene: Scene, skin: float) -> None:
        if scene.bonds is not None and not self.bonds:
            raise ValueError("the scene makes bonds but this engine has none; build it with "
                             "EngineConfig(bonds=True)")
        if scene.bonds is not None:
            problems = bonds.check(scene.bonds, skin)
            if problems:
                raise ValueError("bonds: " + "; ".join(f"{key}: {text}" for key, text in problems))
            bonds.upload(self, scene.bonds)
        self.bond_step = bonds.bond_step(scene.bonds, self.dt)

    def _set_grid(self, domain: tuple[float, float, float, float], cell: float) -> None:
        xmin, ymin, xmax, ymax = domain
        w, h = max(xmax - xmin, cell), max(ymax - ymin, cell)
        while math.ceil(w / cell) * math.ceil(h / cell) > self.config.cells:
            cell *= 1.25
        self.grid.grid_h[None] = cell
        self.grid.grid_origin[None] = (xmin, ymin)
        self.grid.grid_nx[None] = math.ceil(w / cell)
        self.grid.grid_ny[None] = math.ceil(h / cell)
        self.grid.n_cells[None] = self.grid.grid_nx[None] * self.grid.grid_ny[None]

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return self.step_count * self.dt

    def step(self, n: int = 1) -> None:
        """Advance n steps (one kernel launch each), then check capacities once. The scene's bonds are made
        after step ``bond_step``, which rebuilds the lists (kernels.bonds.make reads them)."""
        if self.scene is None:
            raise RuntimeError("load a scene before stepping")
        if self.bond_step is not None and self.step_count < self.bond_step <= self.step_count + n:
            ahead = self.bond_step - self.step_count
            self._advance_steps(ahead - 1)
            self.contacts.rebuild[None] = 1
            self._advance_steps(1)
            bonds.make(self)
            n -= ahead
        self._advance_steps(n)

    def _advance_steps(self, n: int) -> None:
        if self.config.serial:
            while n > 0:
                chunk = min(n, 20000)  # bounded, so capacity overflows are reported soon after they happen
                if self.config.lanes > 1:
                    chunk = self._launch_lanes(chunk)
                else:
                    self._step_many(self.step_count, self.dt, chunk)
                self.step_count += chunk
                n -= chunk
                self.check_capacity()
            return
        rebuild = self.contacts.rebuild
        for k in range(n):  # the first step drifts every particle, each later one was drifted by the gather of
            # the step before (StepperMixin._forces), all but the last step of a call
            self.step_count += 1
            self._step_drift(self.step_count * self.dt, self.dt, self.step_count, int(k == 0))
            if rebuild[None]:
                self._step_rebuild()
            self._step_forces(self.dt, self.step_count, int(k < n - 1))
        self.check_capacity()

    def _launch_lanes(self, steps: int) -> int:
        """One launch of the lanes stepper on as many lanes as ``lane_choice`` gives it; returns the steps it
        ran (fewer than ``steps`` when a lane spun too long at the barriers, see LanesMixin._step_lanes)."""
        lanes, steps = self.lane_choice.next(steps)
        if lanes > 1 and self.modes_for not in (0, lanes):
            self._set_lane_modes(lanes)  # the lists were built for another lane count (see _set_lane_modes)
        t0 = time.perf_counter()
        compiles = lanes == 1 and not self.serial_kernel_built
        if lanes == 1:  # the serial kernel: the same bits, without the lanes' barriers and stop checks (faster)
            self._step_many(self.step_count, self.dt, steps)
            done = steps
            self.serial_kernel_built = True
        else:
            self._step_lanes(self.step_count, self.dt, steps, lanes)
            done = self._check_lanes(steps)
        self.lane_choice.record(lanes, done, time.perf_counter() - t0, done < steps, timed=not compiles)
        self.modes_for = lanes  # (a rebuild on one lane sets modes that fit one lane only)
        return done

    def _check_lanes(self, steps: int = 0) -> int:
        """After a lanes launch of ``steps`` steps from step_count: the steps it ran (all of them unless a lane
        asked the lanes to stop early), or a RuntimeError for a launch whose lanes did not all run."""
        words = self.lanes.barrier.to_numpy()
        if words[BAR_ABORT]:
            self.lanes.barrier.fill(0)
            raise RuntimeError(
                f"the {self.config.lanes} lanes of the single-launch stepper did not all run at once (a lane "
                "waited at a barrier for tens of seconds), so this state is lost; the CPU thread pool has "
                "fewer free threads than lanes. Load the scene again with EngineConfig.lanes=1 or fewer lanes "
                "(in a design: run.stepper: serial, or a smaller run.threads)")
        if words[BAR_STOP]:
            self.lanes.barrier[BAR_STOP] = 0
            return min(steps, STOP_NONE - int(words[BAR_STOP]) - 1 - self.step_count)
        return steps

    def activate(self, ids: np.ndarray, positions: np.ndarray, velocities: np.ndarray | None = None,
                 angles: np.ndarray | None = None) -> None:
        """Bring dormant particles to life (an inlet feeding seeds). Cost is per activated particle."""
        ids = np.asarray(ids, dtype=int)
        positions = np.asarray(positions, float).reshape(-1, 2)
        velocities = np.zeros_like(positions) if velocities is None else np.asarray(velocities, float).reshape(-1, 2)
        angles = np.zeros(len(ids)) if angles is None else np.asarray(angles, float)
        for i, p, v, a in zip(ids, positions, velocities, angles):
            if self.particles.alive[int(i)]:
                raise ValueError(f"particle {i} is already alive")
            self.particles.x[int(i)] = p
            self.particles.v[int(i)] = v
            self.particles.vp[int(i)] = v
            self.particles.theta[int(i)] = float(a)
            self.particles.alive[int(i)] = 1
        if len(ids):
            self.contacts.rebuild[None] = 1

    def check_capacity(self) -> None:
        cfg = self.config
        for flag, name in (("overflow_neighbors", "neighbors"), ("overflow_walls", "wall_neighbors")):
            need = int(self.fields[flag][None])
            if need:
                raise CapacityError(name, getattr(cfg, name),
                                    f"a particle has {need} {name.replace('_', ' ')} within the skin but only "
                                    f"{getattr(cfg, name)} slots; raise EngineConfig.{name}")
        if int(self.sensors.n_events[None]) > cfg.events:
            raise CapacityError("events", cfg.events, f"more than {cfg.events} release events between two "
                                "reads; read events more often or raise EngineConfig.events")


def _rotate(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)


def _travel_rate(scene: Scene) -> float:
    """Upper bound of the speed of any boundary point (for the Verlet rebuild criterion)."""
    rate = 0.0
    for bi in range(scene.n_bodies):
        m = scene.body_motion[bi]
        sel = scene.prim_body == bi
        if not np.any(sel):
            continue
        d = scene.prim_data[sel]
        arc = scene.prim_kind[sel] == ARC
        # segment: farthest endpoint; arc: centre distance + radius; a full circle about the rotation
        # centre is the same set at every angle, so rotating it moves no wall point (a turning drum)
        centre = np.linalg.norm(d[:, 0:2] - m[[M.cx, M.cy]], axis=1)
        seg_reach = np.maximum(centre, np.linalg.norm(d[:, 2:4] - m[[M.cx, M.cy]], axis=1))
        tol = 1e-12 * max(1.0, float(np.max(np.abs(d[:, 2]))))
        invariant = arc & (np.abs(d[:, 4]) >= 2 * math.pi - 1e-12) & (centre <= tol)
        reach = float(np.max(np.where(arc, np.where(invariant, 0.0, centre + d[:, 2]), seg_reach)))
        speed = (math.hypot(m[M.vx], m[M.vy]) + math.hypot(m[M.ampx], m[M.ampy]) * 2 * math.pi * abs(m[M.frequency])
                 + abs(m[M.omega]) * reach)
        rate = max(rate, speed)
    return rate


def _smallest_collision_time(scene: Scene, table: np.ndarray, laws: Composition, impact_speed: float) -> float:
    if scene.n_particles == 0:
        return 1.0
    m_min = float(np.min(scene.mass))
    r_min = float(np.min(scene.pebble_radius))
    mats = sorted(set(int(x) for x in scene.material))
    walls = sorted(set(int(x) for x in scene.body_material)) if scene.n_primitives else []
    times = []
    for a in mats:
        for b, m_eff in [(m, 0.5 * m_min) for m in mats] + [(w, m_min) for w in walls]:
            times.append(laws.collision_time(table[a, b], m_eff, 0.5 * r_min, impact_speed))
    return min(times)


_POOL: dict[tuple, Engine] = {}


def shared_engine(config: EngineConfig, arch: str | None = None, precision: str | None = None,
                  threads: int | None = None) -> Engine:
    """One engine per configuration per process: reloading a scene into it compiles nothing new."""
    key = (config, arch, precision, threads)
    if key not in _POOL:
        _POOL[key] = Engine(config, arch=arch, precision=precision, threads=threads)
    return _POOL[key]


def compiled_kernel_count() -> int:
    """Number of kernel instances Taichi has compiled in this process (for no-recompile tests)."""
    import gc

    from taichi.lang.kernel_impl import Kernel

    return sum(len(obj.compiled_kernels) for obj in gc.get_objects() if isinstance(obj, Kernel))
