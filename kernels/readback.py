"""Reading an engine back: its state, pebbles, events, loads and counters as numpy, and its checkpoints
(save, keep on the device, restore, widen to larger slot capacities)."""
from typing import TYPE_CHECKING

import numpy as np
import taichi as ti

from kernels import bonds
from kernels.columns import STATE
from kernels.shadow import copy_fields

if TYPE_CHECKING:  # (the engine imports this module)
    from kernels.config import EngineConfig
    from kernels.engine import Engine




@ti.data_oriented
class ReadbackMixin:
    # ------------------------------------------------------------------ read-back (Engine.state, pebbles)
    @ti.kernel
    def _export_particles(self, n: ti.i32, out: ti.types.ndarray(ndim=2)):  # out: the engine's precision
        for i in range(n):
            for d in ti.static(range(2)):
                out[i, STATE.x + d] = self.particles.x[i][d]
                out[i, STATE.vx + d] = self.particles.v[i][d]
            out[i, STATE.theta] = self.particles.theta[i]
            out[i, STATE.omega] = self.particles.w[i]
            out[i, STATE.alive] = self.particles.alive[i]
            out[i, STATE.released] = self.particles.released[i]
            out[i, STATE.peak_force] = self.particles.peak_force[i]
            out[i, STATE.peak_energy] = self.particles.peak_energy[i]

    @ti.kernel
    def _export_pebbles(self, p: ti.i32, out: ti.types.ndarray(ndim=2)):
        for q in range(p):
            for d in ti.static(range(2)):
                out[q, d] = self._pos(q)[d]

    # ------------------------------------------------------------------ reading back
    # Each Taichi field read back is a kernel launch, and a run reads the state, the
    # pebbles, the loads and the events after every output frame: the per-particle arrays that only load()
    # sets are kept on the host, and the moving ones come back in one launch (StepperMixin._export_*).

    def _static(self) -> dict[str, np.ndarray]:
        """Per-particle and per-pebble arrays that only load() writes (read back once per load)."""
        if self._static_arrays is None:
            n, p = int(self.particles.n_particles[None]), int(self.pebble.n_pebbles[None])
            radius = np.zeros(n)
            prad = self.pebble.prad.to_numpy()[:p]
            offs = self.pebble.offset.to_numpy()[:p]
            owner = self.pebble.owner.to_numpy()[:p]
            np.maximum.at(radius, owner, prad + np.linalg.norm(offs, axis=1))
            self._static_arrays = {"n": n, "p": p, "radius": radius, "mass": self.particles.mass.to_numpy()[:n],
                                   "inertia": self.particles.inertia.to_numpy()[:n],
                                   "material": self.particles.mat.to_numpy()[:n],
                                   "pebble_radius": prad, "owner": owner}
        return self._static_arrays

    def state(self) -> dict[str, np.ndarray]:
        static = self._static()
        n = static["n"]
        out = np.empty((max(n, 1), len(STATE)), dtype=self._float)
        if n:
            self._export_particles(n, out)
        out = out[:n]
        return {
            "position": out[:, STATE.x:STATE.y + 1].copy(), "velocity": out[:, STATE.vx:STATE.vy + 1].copy(),
            "angle": out[:, STATE.theta].copy(), "angular_velocity": out[:, STATE.omega].copy(),
            "radius": static["radius"].copy(), "alive": out[:, STATE.alive] != 0.0,
            "released": out[:, STATE.released] != 0.0,
            "peak_force": out[:, STATE.peak_force].copy(), "peak_energy": out[:, STATE.peak_energy].copy(),
            "mass": static["mass"].copy(), "inertia": static["inertia"].copy(),
            "material": static["material"].copy(),
        }

    def pebbles(self) -> dict[str, np.ndarray]:
        static = self._static()
        p = static["p"]
        position = np.empty((max(p, 1), 2), dtype=self._float)
        if p:
            self._export_pebbles(p, position)
        return {"position": position[:p], "radius": static["pebble_radius"].copy(),
                "owner": static["owner"].copy()}

    def drain_events(self) -> dict[str, np.ndarray]:
        """Release-line crossings since the last call, sorted by (step, particle id)."""
        self.check_capacity()
        m = int(self.sensors.n_events[None])
        if m == 0:  # most frames: nothing to read back
            return {"step": np.zeros(0, np.int32), "time": np.zeros(0), "id": np.zeros(0, np.int32),
                    "position": np.zeros((0, 2)), "velocity": np.zeros((0, 2))}
        steps, ids = self.sensors.ev_step.to_numpy()[:m], self.sensors.ev_id.to_numpy()[:m]
        order = np.lexsort((ids, steps))
        out = {"step": steps[order], "time": steps[order] * self.dt, "id": ids[order],
               "position": self.sensors.ev_pos.to_numpy()[:m][order],
               "velocity": self.sensors.ev_vel.to_numpy()[:m][order]}
        self.sensors.n_events[None] = 0
        return out

    def loads(self) -> dict[str, np.ndarray]:
        """Cumulative body loads since load(): impulse (B,2), angular impulse (B,), work (B,); per primitive
        Archard wear (K,) and impact energy (K,). Chunk partials are summed here in a fixed order."""
        b, k = self.bounds.n_bodies[None], self.bounds.n_primitives[None]
        return {
            "impulse": self.sensors.acc_impulse.to_numpy().sum(axis=0)[:b],
            "angular_impulse": self.sensors.acc_angular_impulse.to_numpy().sum(axis=0)[:b],
            "work": self.sensors.acc_work.to_numpy().sum(axis=0)[:b],
            "wear": self.sensors.acc_wear.to_numpy().sum(axis=0)[:k],
            "impact_energy": self.sensors.acc_impact.to_numpy().sum(axis=0)[:k],
        }

    def counters(self) -> dict[str, int]:
        return {"removed": int(self.sensors.removed[None]), "rebuilds": int(self.contacts.n_rebuilds[None]),
                "alive": int(np.count_nonzero(self.particles.alive.to_numpy()[: self._static()["n"]])),
                "step": self.step_count, **(bonds.counts(self) if self.bonds else {})}

    def neighbor_pairs(self) -> set[tuple[int, int]]:
        """Pebble pairs (i < j) in the current Verlet lists (for tests against brute force)."""
        cur = int(self.contacts.current[None])
        nlist = self.contacts.nlist.to_numpy()[cur]
        ncount = self.contacts.ncount.to_numpy()[cur]
        pairs = set()
        for i in range(self.pebble.n_pebbles[None]):
            for j in nlist[i, : ncount[i]]:
                pairs.add((min(i, int(j)), max(i, int(j))))
        return pairs

    # ------------------------------------------------------------------ checkpoints
    def save_state(self) -> dict[str, np.ndarray]:
        out = {name: self.fields[name].to_numpy() for name in self.state_fields}
        out["step_count"] = np.array(self.step_count)
        out["dt"] = np.array(self.dt)
        return out

    def keep_state(self) -> None:
        """Copy the state fields into device-side shadow fields (one launch, no host copy): the state to go
        back to if the next step overflows a capacity (`kept_state`). The shadows are allocated on first use."""
        if self._shadow is None:
            self._shadow = {}
            for name in self.state_fields:
                f = self.fields[name]
                if isinstance(f, ti.MatrixField):
                    self._shadow[name] = ti.Vector.field(f.n, f.dtype, shape=f.shape)
                else:
                    self._shadow[name] = ti.field(f.dtype, shape=f.shape)
            pairs = tuple((self.fields[name], self._shadow[name]) for name in self.state_fields)
            self._shadow_pairs = tuple(pairs[i:i + 24] for i in range(0, len(pairs), 24))  # unrolled: keep short
        for group in self._shadow_pairs:
            copy_fields(group)
        self._kept_step = self.step_count

    def kept_state(self) -> dict[str, np.ndarray]:
        """The state ``keep_state`` copied, as a save_state() dict (read back from the shadow fields)."""
        out = {name: self._shadow[name].to_numpy() for name in self.state_fields}
        out["step_count"] = np.array(self._kept_step)
        out["dt"] = np.array(self.dt)
        return out

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a save_state() dict onto an engine that has loaded the same scene. A state that lacks one of
        this engine's state fields (saved by an engine of other contact laws, or by an older build) is refused
        with a ValueError naming them, before anything is changed."""
        missing = [name for name in self.state_fields + ("step_count", "dt") if name not in state]
        if missing:
            raise ValueError(f"the saved state lacks {', '.join(missing)}: it was saved by an engine of other "
                             f"contact laws ({self.config.normal}/{self.config.tangential}/{self.config.rolling} "
                             "here) or by an older build; start the run again from its scene")
        for name in self.state_fields:
            self.fields[name].from_numpy(np.asarray(state[name]))
        self.contacts.pmode.fill(0)  # every pebble's contacts through the lists until the next rebuild sets the modes
        self.modes_for = 0
        self._reindex_wall_pebbles()  # of the restored wall lists
        self.step_count = int(state["step_count"])
        self.dt = float(state["dt"])


def widen_state(state: dict[str, np.ndarray], old: "EngineConfig", engine: "Engine") -> dict[str, np.ndarray]:
    """A save_state() dict of an engine built with capacities ``old``, for ``engine`` (the same scene, larger
    slot capacities): each slot array is copied into zeros of the new shape, and the reverse-list codes
    (a * slots + s) are re-encoded. The lists are sorted by partner id and fill their slots from the first,
    so this is the state an engine built with the larger capacities would hold (bit for bit)."""
    out = {}
    for name, value in state.items():
        value = np.asarray(value)
        field = engine.fields.get(name)
        shape = field.to_numpy().shape if field is not None and value.ndim > 1 else None
        if name == "rlist" and engine.config.neighbors != old.neighbors:
            value = value // old.neighbors * engine.config.neighbors + value % old.neighbors
        if shape is not None and value.shape != shape and value.ndim == len(shape):
            if any(a > b for a, b in zip(value.shape, shape)):
                raise ValueError(f"state field {name} {value.shape} does not fit the engine's {shape}")
            wide = np.zeros(shape, dtype=value.dtype)
            wide[tuple(slice(0, s) for s in value.shape)] = value
            value = wide
        out[name] = value
    return out
