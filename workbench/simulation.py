"""A running simulation of a design: engine + scene + sensors, advanced in intervals.

Shared by `workbench run`, `watch`, `gui` and `compare`: it turns the engine's cumulative loads and
release events into time series, checks the run's health, and makes snapshots for the renderer.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from kernels.config import CapacityError
from kernels.engine import Engine, StepOptions, shared_engine, widen_state
from kernels.runtime import ensure_init, thread_count
from workbench.config import Design
from workbench.errors import SimulationError
from workbench.log import log
from workbench.scene import SceneInfo, build_scene, engine_config
from workbench.snapshot import Snapshot


@dataclass
class Sensors:
    """Host-side records, all plain lists (saved in checkpoints)."""

    releases: list[tuple[float, int, float, float, float]] = field(default_factory=list)  # t, id, x, vx, vy
    rows: list[dict[str, float]] = field(default_factory=list)  # time-series rows
    last_loads: dict[str, list] | None = None
    last_time: float = 0.0
    next_inlet: int = 0  # index of the next scheduled inlet seed
    inlet_backlog: list[int] = field(default_factory=list)  # due inlet seeds waiting for room
    bond_breaks: list[tuple] = field(default_factory=list)  # t, a, b, cause, x, y (workbench.analysis.tillage_bonds)
    bond_events_lost: int = 0  # breaks the engine's event buffer had no room for (counted, not kept)


# capacities a run grows by itself when a step needs more (each a slot count per pebble, or a buffer)
GROWABLE = ("neighbors", "wall_neighbors", "events")
SLOTS_MAX = 4096  # slots per pebble beyond which a run stops: no seed meter needs that many


class Simulation:
    def __init__(self, design: Design, quiet: bool = False):
        self.design = design
        self.quiet = quiet
        self.scene, self.info = build_scene(design)
        run = design.run
        ensure_init(arch=run.arch, precision=run.precision, threads=run.threads)
        config = engine_config(design, self.scene)
        if config.lanes > thread_count():  # a runtime started earlier in this process with fewer threads
            config = dataclasses.replace(config, lanes=thread_count())
        self.engine: Engine = shared_engine(config, arch=run.arch, precision=run.precision, threads=run.threads)
        ratio = run.contact.tangential_ratio
        self.options = StepOptions(dt_fraction=run.dt_fraction,
                                   tangential_ratio=None if ratio == "poisson" else float(ratio))
        self.notes = list(self.info.import_warnings) + self.engine.load(self.scene, self.options)
        self.sensors = Sensors()
        self.moving = [i for i, b in enumerate(self.info.part.bodies) if not b.motion.is_fixed]
        self._speed_limit = self._speed_bound()
        self._bound = self.engine.state()["radius"]  # bounding radius per particle (for inlet placement)
        self._loads: dict[str, np.ndarray] = {}
        self._loads_at = -1  # the step count self._loads was read at

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return self.engine.time

    @property
    def dt(self) -> float:
        return self.engine.dt

    def advance(self, t_target: float, max_steps: int | None = None) -> int:
        """Step up to t_target (inlet activations on the way), then record sensors and check health."""
        steps = int(round(t_target / self.dt)) - self.engine.step_count
        if max_steps is not None:
            steps = min(steps, max_steps)
        info = self.info
        if self.sensors.inlet_backlog:
            self._feed([])
        while steps > 0:
            chunk = steps
            s = self.sensors
            if s.next_inlet < len(info.inlet_times):
                due = int(math.ceil(info.inlet_times[s.next_inlet] / self.dt)) - self.engine.step_count
                if due <= 0:
                    k = s.next_inlet
                    while k < len(info.inlet_times) and info.inlet_times[k] <= self.time:
                        k += 1
                    new = list(range(s.next_inlet, k))
                    s.next_inlet = k
                    self._feed(new)
                    continue
                chunk = min(chunk, due)
            self._drain()  # the buffered events are not part of a saved state
            self.engine.keep_state()  # the last consistent state, should a capacity overflow (on the device)
            try:
                self.engine.step(chunk)
            except CapacityError as e:
                self._grow(e, self.engine.kept_state())
                continue  # the same chunk again, from the state before it
            steps -= chunk
        self._record()
        self.check_health()
        return self.engine.step_count

    def _grow(self, error: CapacityError, state: dict[str, np.ndarray]) -> None:
        """Rebuild the engine with the overflowing capacity doubled (or raised to what the step needed) and
        put back ``state``, saved before the step: the run goes on as one started with the larger capacity,
        bit for bit (lists are sorted by partner id, so their contents do not depend on the capacity)."""
        name, current = error.capacity, getattr(self.engine.config, error.capacity, error.current)
        step = int(state["step_count"])
        if name not in GROWABLE:
            raise SimulationError(_capacity_message(error), time=step * self.dt, step=step) from None
        needed = int(self.engine.fields[f"overflow_{'walls' if name == 'wall_neighbors' else name}"][None]) \
            if name != "events" else 0
        size = max(2 * current, 4 * math.ceil(needed / 4))
        if name != "events" and size > SLOTS_MAX:
            raise SimulationError(f"{_capacity_message(error)}; growing it to {size} slots per seed would pass "
                                  f"{SLOTS_MAX}: seeds pile up far more densely than a seed meter allows",
                                  time=step * self.dt, step=step) from None
        old = self.engine.config
        config = dataclasses.replace(old, **{name: size})
        run = self.design.run
        engine = shared_engine(config, arch=run.arch, precision=run.precision, threads=run.threads)
        engine.load(self.scene, self.options)
        engine.load_state(widen_state(state, old, engine))
        self.engine = engine
        self._loads_at = -1
        note = (f"{CAPACITY_TEXT.get(name, name)} grew from {current} to {size} at t = {step * self.dt:.4g} s "
                f"(step {step}); the run goes on from that step" +
                (f" (set {CAPACITY_KEYS[name]}: {size} to start with it)" if name in CAPACITY_KEYS else ""))
        self.notes.append(note)
        log(f"note: {note}", quiet=self.quiet)

    def _feed(self, new: list[int]) -> None:
        """Activate the due inlet seeds whose spot is free; the others wait for room (a full hopper is
        topped up, never overfilled with overlapping seeds)."""
        s, info = self.sensors, self.info
        candidates = s.inlet_backlog + new
        st = self.engine.state()
        taken_pos = st["position"][st["alive"]]
        taken_r = self._bound[st["alive"]]
        placed, waiting = [], []
        for c in candidates:
            i, p = info.inlet_ids[c], info.inlet_positions[c, :2]
            if np.all(np.linalg.norm(taken_pos - p, axis=1) > taken_r + self._bound[i]):
                placed.append(c)
                taken_pos = np.vstack([taken_pos, p])
                taken_r = np.append(taken_r, self._bound[i])
            else:
                waiting.append(c)
        if placed:
            self.engine.activate(info.inlet_ids[placed], info.inlet_positions[placed, :2],
                                 angles=info.inlet_positions[placed, 2])
        s.inlet_backlog = waiting

    def waiting_inlet_ids(self) -> np.ndarray:
        """Seeds not yet fed in (scheduled later, or waiting for room)."""
        idx = self.sensors.inlet_backlog + list(range(self.sensors.next_inlet, len(self.info.inlet_ids)))
        return np.asarray(self.info.inlet_ids, dtype=int)[idx] if idx else np.zeros(0, dtype=int)

    def _drain(self) -> None:
        """Move the engine's buffered release events into the sensors (sorted by step, then seed id)."""
        ev = self.engine.drain_events()
        for t, i, p, v in zip(ev["time"], ev["id"], ev["position"], ev["velocity"]):
            self.sensors.releases.append((float(t), int(i), float(p[0]), float(v[0]), float(v[1])))
        if self.engine.bonds:
            from workbench.analysis.tillage_bonds import drain_breaks

            breaks, lost = drain_breaks(self.engine)
            self.sensors.bond_breaks += breaks
            self.sensors.bond_events_lost += lost

    def _record(self) -> None:
        s = self.sensors
        self._drain()
        loads = {k: v.tolist() for k, v in self.loads().items()}
        now = self.time
        row: dict[str, float] = {"time": now, "released": float(len(s.releases)),
                                 "alive": float(self.engine.counters()["alive"])}
        if s.last_loads is not None and now > s.last_time:
            span = now - s.last_time
            for b in self.moving:
                name = self.info.part.bodies[b].name
                # drive torque = minus the seeds' torque on the body, counted positive along the rotation
                seeds_torque = (loads["angular_impulse"][b] - s.last_loads["angular_impulse"][b]) / span
                sense = math.copysign(1.0, self.info.part.bodies[b].motion.omega or 1.0)
                row[f"{name}.torque"] = -seeds_torque * sense
                row[f"{name}.power"] = (loads["work"][b] - s.last_loads["work"][b]) / span
                row[f"{name}.omega"] = self._omega(b, now)
            if self.design.analysis.sensors:
                from workbench.analysis.regions import region_count

                st = self.engine.state()
                for sensor in self.design.analysis.sensors:
                    row[f"{sensor.name}.count"] = float(region_count(st["position"], st["alive"], sensor.region,
                                                                     sensor.above))
            if self.engine.bonds:
                from kernels.bonds import counts
                from workbench.analysis.tillage_bonds import broken_total

                row["bonds_broken"] = float(broken_total(counts(self.engine)))
            s.rows.append(row)
        s.last_loads, s.last_time = loads, now

    def _omega(self, body: int, t: float) -> float:
        m = self.info.part.bodies[body].motion
        return m.omega * (min(t / m.ramp_time, 1.0) if m.ramp_time > 0 else 1.0)

    # ------------------------------------------------------------------ health
    def _speed_bound(self) -> float:
        """Speeds above this mean the run has blown up (nothing in a seed meter moves this fast)."""
        xmin, ymin, xmax, ymax = self.scene.domain
        g = math.hypot(*self.scene.gravity)
        wall = 0.0
        for b in self.info.part.bodies:
            m = b.motion
            reach = math.hypot(xmax - xmin, ymax - ymin)
            wall = max(wall, abs(m.omega) * reach + math.hypot(*m.velocity)
                       + 2 * math.pi * m.frequency * math.hypot(*m.amplitude))
        initial = float(np.max(np.linalg.norm(self.scene.velocity, axis=1))) if self.scene.n_particles else 0.0
        return 20.0 * (math.sqrt(2 * g * (ymax - ymin)) + wall + initial) + 1.0

    def loads(self) -> dict[str, np.ndarray]:
        """``engine.loads()``, read back once per step count (the sensors and the health check share it)."""
        if self._loads_at != self.engine.step_count:
            self._loads, self._loads_at = self.engine.loads(), self.engine.step_count
        return self._loads

    def check_health(self) -> None:
        st = self.engine.state()
        alive = st["alive"]
        pos, vel = st["position"][alive], st["velocity"][alive]
        where = f"at t = {self.time:.4g} s (step {self.engine.step_count})"
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise SimulationError(f"the simulation produced NaN/inf {where}: the time step is too large for the "
                                  "stiffness. Use run.dt: auto with a smaller run.dt_fraction, or softer materials",
                                  time=self.time, step=self.engine.step_count)
        if len(vel) and float(np.max(np.linalg.norm(vel, axis=1))) > self._speed_limit:
            raise SimulationError(f"particles reached {np.max(np.linalg.norm(vel, axis=1)):.3g} m/s {where}, "
                                  f"far above any speed this design can produce ({self._speed_limit:.3g} m/s): the "
                                  "run is unstable. Reduce run.dt_fraction (or run.dt) or the stiffness",
                                  time=self.time, step=self.engine.step_count)
        from workbench.health import check_state

        check_state(self, st)  # deep overlaps, energy growing without input, seeds escaping through walls

    # ------------------------------------------------------------------ views
    def snapshot(self, metrics: dict[str, str] | None = None) -> Snapshot:
        st = self.engine.state()
        peb = self.engine.pebbles()
        return Snapshot(
            time=self.time, step=self.engine.step_count, pebble_position=peb["position"],
            pebble_radius=peb["radius"], pebble_owner=peb["owner"], particle_position=st["position"],
            particle_velocity=st["velocity"], particle_angle=st["angle"], particle_material=st["material"],
            particle_peak_force=st["peak_force"], alive=st["alive"], bodies=self.info.part.bodies,
            metrics=metrics or {},
        )

    def release_times(self) -> np.ndarray:
        return np.array([r[0] for r in self.sensors.releases])

    # ------------------------------------------------------------------ checkpoints
    def save(self) -> dict[str, np.ndarray]:
        import json

        state = self.engine.save_state()
        s = self.sensors
        state["sensors"] = np.frombuffer(json.dumps({
            "releases": s.releases, "rows": s.rows, "last_loads": s.last_loads, "last_time": s.last_time,
            "next_inlet": s.next_inlet, "inlet_backlog": s.inlet_backlog, "bond_breaks": s.bond_breaks,
            "bond_events_lost": s.bond_events_lost}).encode(), dtype=np.uint8)
        return state

    def restore(self, state: dict[str, np.ndarray]) -> None:
        import json

        slots = {"neighbors": int(np.shape(state["nlist"])[2]), "wall_neighbors": int(np.shape(state["wlist"])[2])}
        config = self.engine.config
        if any(slots[name] > getattr(config, name) for name in slots):  # saved by a run that grew them
            config = dataclasses.replace(config, **{k: max(v, getattr(config, k)) for k, v in slots.items()})
            run = self.design.run
            self.engine = shared_engine(config, arch=run.arch, precision=run.precision, threads=run.threads)
            self.engine.load(self.scene, self.options)
        if any(slots[name] < getattr(config, name) for name in slots):
            old = dataclasses.replace(config, **slots)
            state = widen_state(state, old, self.engine)
        self.engine.load_state(state)
        self._loads_at = -1
        raw = json.loads(bytes(np.asarray(state["sensors"], dtype=np.uint8)).decode())
        self.sensors = Sensors(releases=[tuple(r) for r in raw["releases"]], rows=raw["rows"],
                               last_loads=raw["last_loads"], last_time=raw["last_time"],
                               next_inlet=raw["next_inlet"], inlet_backlog=raw.get("inlet_backlog", []),
                               bond_breaks=[tuple(b) for b in raw.get("bond_breaks", [])],
                               bond_events_lost=raw.get("bond_events_lost", 0))


CAPACITY_TEXT = {"neighbors": "contact slots per seed", "wall_neighbors": "wall contact slots per seed",
                 "events": "release events buffered per interval"}
# which design key raises which engine capacity
CAPACITY_KEYS = {"neighbors": "run.capacity.contacts_per_particle",
                 "wall_neighbors": "run.capacity.wall_contacts_per_particle", "particles": "run.capacity.particles"}


def _capacity_message(error: CapacityError) -> str:
    key = CAPACITY_KEYS.get(error.capacity)
    if key is None:
        return str(error)
    return (f"{error}. In the design: raise {key} (now {error.current}), e.g. --set {key}={2 * error.current}; "
            "seeds of very different sizes need more contact slots")


__all__ = ["SceneInfo", "Sensors", "Simulation"]
