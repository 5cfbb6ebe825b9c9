"""The time step as Taichi kernels: kick-drift, poses, neighbour rebuild, contact forces, kick, loads.

Velocity Verlet (kick-drift-kick) with forces evaluated once per step. Neighbour lists are *half* lists:
the lower-id pebble of a pair owns it and computes its contact once per step from its own history. Every
pebble sums its contacts in one fixed order, increasing partner id (lower-id owners first, then its own
list), with no atomics: either the pair phase adds them up as it goes (one thread runs a lane's pebbles in
increasing id, so a pebble whose owners all run in its lane gets them in that order), or the gather reads
them back from the pairs' slots through the reverse lists. Both do the same operations in the same order,
so results are identical for any thread count and for each of the three ways of running a step: the
parallel kernels (one parallel loop per phase, three launches a step; slots only), the serial kernel
(n steps in one launch on one thread) and the lanes kernel
(n steps in one launch on several CPU threads that meet at a barrier between phases).
"""

import taichi as ti

from kernels.bodies import BodiesMixin
from kernels.contact import ContactMixin
from kernels.fields import BAR_STOP
from kernels.lanes import STOP_NONE, LanesMixin
from kernels.lanes import span as _span
from kernels.laws import common, geometry
from kernels.readback import ReadbackMixin
from kernels.rebuild import RebuildMixin

REARM_HEIGHT = 0.02  # m above the release line, beside its span, that re-arms a released seed


@ti.data_oriented
class StepperMixin(BodiesMixin, ContactMixin, LanesMixin, RebuildMixin, ReadbackMixin):
    clumps: bool  # EngineConfig.clumps and .peaks: compiled-in switches, like the laws
    peaks: bool

    # ------------------------------------------------------------------ the step
    # Every phase is a loop over one index space (particles, pebbles, cells, prefix-sum blocks, reduction
    # chunks) restricted to a lane's share, ``_span(n, lane, lanes)``. The parallel kernels run each phase
    # with lane 0 of 1 as a top-level (parallel) loop; the serial kernel runs them all in one thread; the
    # lanes kernel runs them in ``lanes`` threads at once, which meet at a barrier between phases.
    # The parallel step is three launches: a rebuild is decided by the drift, and a kernel whose rebuild
    # loops have trip count 0 still pays one thread-pool hand-off per loop (a sizeable part of a small
    # scene's step). The host reads the flag between the launches.
    @ti.kernel
    def _step_drift(self, t_new: float, dt: float, step: ti.i32, particles: ti.i32):
        self._drift(t_new, dt, step, 0, 1, False, particles)

    @ti.kernel
    def _step_rebuild(self):
        self._rebuild_lists(0, 1, False, False)

    @ti.kernel
    def _step_forces(self, dt: float, step: ti.i32, drift_next: ti.i32):
        self._forces(dt, 0, 1, False, False, step, drift_next, self.bounds.travel[None])

    @ti.kernel
    def _step_many(self, step0: ti.i32, dt: float, n: ti.i32):
        """n steps in one launch, every loop serial: for small scenes on a CPU the thread-pool handoff of
        each parallel loop costs more than the work, so one thread doing everything is several times faster."""
        ti.loop_config(serialize=True)
        for k in range(n):
            self._advance((step0 + k + 1) * dt, dt, step0 + k + 1, 0, 1, False, k == 0, k < n - 1)

    @ti.func
    def _advance(self, t_new, dt, step, lane, lanes, sync: ti.template(), first, drift_next):
        """One step of a launch: the first step drifts every particle, each later one finds them drifted by
        the step before (``_forces``' ``drift_next``), and the last one leaves them at the end of the step."""
        travel = self._drift(t_new, dt, step, lane, lanes, sync, first)
        drift_on = drift_next
        if ti.static(sync):  # not into a step that the lanes stop before (read after the drift's barrier, so
            # every lane sees a request posted at this step's start: see _lanes_go_on); the next launch drifts
            if step + 1 >= STOP_NONE - ti.atomic_add(self.lanes.barrier[BAR_STOP], 0):
                drift_on = 0
        if self._rebuild_due(step):  # 3. neighbour lists when needed (every lane reads the flag after the drift)
            self._rebuild_lists(lane, lanes, sync, True)
            travel = 0.0
        self._forces(dt, lane, lanes, sync, True, step, drift_on, travel)
        self._sync(lane, lanes, sync)  # every lane ends the step before any lane starts the next

    @ti.func
    def _rebuild_due(self, step):
        """Whether step ``step`` rebuilds the lists: ``rebuild`` holds 0 (no request) or the first step that
        must rebuild (the host's 1: the next one). A request is stamped with the step it is for, because the
        lanes read the word after the drift's barrier while a lane that is already past it may post the next
        step's request (``_forces``' ``drift_next``): a plain flag set then made a lane that read it late
        rebuild alone, out of step with the others at every barrier after (different lists than one thread's,
        or a capacity overflow that was never there)."""
        request = self.contacts.rebuild[None]
        return request != 0 and request <= step

    @ti.func
    def _skin_limit(self, travel_before, dt):
        """The moving walls' travel since the last rebuild after one more step, and the squared pebble
        displacement that forces a rebuild (negative limit: the walls alone force one)."""
        travel = travel_before + self.bounds.travel_rate[None] * dt
        limit = ti.min(0.5 * self.contacts.skin[None], self.contacts.skin[None] - travel)
        return travel, limit, ti.max(limit, 0.0) ** 2

    @ti.func
    def _drift(self, t_new, dt, step, lane, lanes, sync: ti.template(), particles):
        """The start of a step: travel, body poses and, if ``particles``, every particle's kick-drift (which
        the step before did otherwise, particle by particle: see ``_forces``). Returns the new travel."""
        # 0. travel of moving walls since the last rebuild, and the pebble displacement that forces one
        #    (every lane computes the same limit; lane 0 stores the travel once all lanes have read it)
        travel, limit, limit2 = self._skin_limit(self.bounds.travel[None], dt)
        if limit <= 0.0:
            self.contacts.rebuild[None] = step
        # 1. body poses at the new time
        if lane == 0:
            self._pose_bodies(t_new)
        # 2. first half kick and drift, pebble poses
        if particles:
            lo, hi = _span(self.particles.n_particles[None], lane, lanes)
            # the scene's constants read once, not per particle: a store to any field may alias them for the
            # compiler, so inside the loop it would load them again for every particle
            release = self.sensors.release[None]
            has_release = self.sensors.has_release[None]
            domain = self.bounds.domain[None]
            for i in range(lo, hi):
                self._drift_particle(i, dt, step, limit2, release, has_release, domain)
        if ti.static(self.bonds):
            self._bond_clock(step, lane)
        self._sync(lane, lanes, sync)
        if lane == 0:
            self.bounds.travel[None] = travel
        return travel

    @ti.func
    def _drift_particle(self, i, dt, step, limit2, rl, has_release, dom):
        """Kick-drift of particle i for step ``step`` and its pebble poses; leaving the domain removes it,
        crossing the release line records it; a pebble beyond the skin limit requests a rebuild for ``step``
        (every writer stores the same number: see ``_rebuild_due``)."""
        if self.particles.alive[i]:
            # plain loads and stores, never `field[i] += ...`: that is an atomic add, which Taichi turns back
            # into a plain one only in a serial loop or when i is the parallel loop's own index, so in
            # the lanes stepper it would cost a compare-and-swap loop per component
            f = self.particles.force[i]
            tq = self.particles.torque[i]
            inv_m = self.particles.inv_mass[i]
            inv_i = self.particles.inv_inertia[i]
            v = self.particles.v[i] + 0.5 * dt * f * inv_m
            w = self.particles.w[i] + 0.5 * dt * tq * inv_i
            x_old = self.particles.x[i]
            y_old = x_old[1]
            p = x_old + dt * v
            self.particles.v[i] = v
            self.particles.w[i] = w
            self.particles.x[i] = p
            theta = self.particles.theta[i] + dt * w
            self.particles.theta[i] = theta
            # predicted full-step velocities for the velocity-dependent forces (keeps damping 2nd order)
            vp = v + 0.5 * dt * f * inv_m
            wp = w + 0.5 * dt * tq * inv_i
            self.particles.vp[i] = vp
            self.particles.wp[i] = wp
            # a seed is released once per pass, at its first downward crossing (one bouncing on the line
            # is not a second seed); a seed carried back REARM_HEIGHT above the line beside its span (a
            # meter whose released seeds fall back into its pool and are lifted again) counts again when it
            # next crosses; `and` does not short-circuit in Taichi, hence the nesting
            if has_release:
                if self.particles.released[i] == 1 and p[1] > rl[0] + REARM_HEIGHT:
                    if p[0] < rl[1] or p[0] > rl[2]:
                        self.particles.released[i] = 0
                if self.particles.released[i] == 0 and y_old > rl[0] >= p[1] and rl[1] <= p[0] <= rl[2]:
                    self.particles.released[i] = 1
                    e = ti.atomic_add(self.sensors.n_events[None], 1)
                    if e < self.sensors.ev_step.shape[0]:
                        self.sensors.ev_step[e] = step
                        self.sensors.ev_id[e] = i
                        self.sensors.ev_pos[e] = p
                        self.sensors.ev_vel[e] = v
            if not (dom[0] <= p[0] <= dom[2] and dom[1] <= p[1] <= dom[3]):
                self.particles.alive[i] = 0
                ti.atomic_add(self.sensors.removed[None], 1)
                # rebuilt before this step's forces, so no list ever holds a dead pebble (Engine.activate
                # requests a rebuild too): the pair, wall and load loops test no alive flag
                self.contacts.rebuild[None] = step
            if ti.static(self.clumps):
                c, s = 1.0, 0.0
                q0 = self.particles.first_pebble[i]
                if (self.particles.n_pebble[i] > 1 or self.pebble.offset[q0][0] != 0.0
                        or self.pebble.offset[q0][1] != 0.0):
                    c, s = ti.cos(theta), ti.sin(theta)  # a clump (a disk needs no pose)
                for q in range(q0, q0 + self.particles.n_pebble[i]):
                    arm = geometry.rotate(self.pebble.offset[q], c, s)
                    pq = p + arm
                    self.pebble.ppos[q] = pq
                    self.pebble.pvel[q] = vp + geometry.cross_w(wp, arm)
                    if (pq - self.pebble.pbuild[q]).norm_sqr() > limit2:
                        self.contacts.rebuild[None] = step
            else:  # pebble i is disk i at its centre: x and vp are its pose (see ForcesMixin._pos)
                if (p - self.pebble.pbuild[i]).norm_sqr() > limit2:
                    self.contacts.rebuild[None] = step

    def _fused(self, scatter) -> bool:
        """Whether the pair phase gathers a particle itself as soon as its sum is complete (a disk whose sum
        it accumulates: see ForcesMixin._pair_contact): the single-launch steppers of an engine for disks."""
        return scatter and not self.clumps

    @ti.func
    def _forces(self, dt, lane, lanes, sync: ti.template(), scatter: ti.template(), step, drift_next, travel):
        """4. Each owned pair contact once and each pebble's walls, then per particle: gather them, second
        half kick and, with ``drift_next``, the first half kick and drift of step ``step + 1`` at once.

        That drift is the one the next step's ``_drift`` would do, by the same operations on the same
        numbers (``travel``: this step's travel after any rebuild), while the particle is still in cache: a
        particle's position is read by its own pair contacts, its lower-id owners' and its walls only, and
        all of them ran before its gather (the owners in its lane before its turn, any others before the
        barrier). A separate drift loop would stream every particle's records through the caches once more
        per step."""
        lo, hi = _span(self.pebble.n_pebbles[None], lane, lanes)
        gravity = self.particles.gravity[None]  # once, not per particle (see _drift)
        _travel, _limit, limit2 = self._skin_limit(travel, dt)  # limit2: the next drift's squared skin limit
        release = self.sensors.release[None]
        has_release = self.sensors.has_release[None]
        domain = self.bounds.domain[None]
        if ti.static(self._fused(scatter)):
            # the walls of the lane's own pebbles first: the pair loop then finishes each disk whose sum it
            # accumulates on its turn (its lower-id owners ran before it, in this lane)
            for k in range(self._first_wall_id(lo), self._first_wall_id(hi)):
                self._pebble_walls(self.contacts.wall_ids[k], dt)
        for a in range(lo, hi):
            self._pair_contact(a, dt, gravity, scatter, step + 1, drift_next, limit2, release, has_release, domain)
        if ti.static(not self._fused(scatter)):  # otherwise the walls, split evenly among the lanes
            lo_w, hi_w = _span(self.contacts.n_wall_ids[None], lane, lanes)
            for k in range(lo_w, hi_w):
                self._pebble_walls(self.contacts.wall_ids[k], dt)
        self._sync(lane, lanes, sync)
        lo_i, hi_i = _span(self.particles.n_particles[None], lane, lanes)
        for i in range(lo_i, hi_i):
            gather = True
            if ti.static(self._fused(scatter)):
                gather = self.contacts.pmode[i] == 0  # a disk with an owner in the other lane: its sum is complete now
            if gather:
                self._gather_particle(i, dt, gravity, scatter)
                if drift_next:
                    self._drift_particle(i, dt, step + 1, limit2, release, has_release, domain)
        # 5. body loads and wear, reduced per fixed chunk of pebbles in index order (with no barrier after the
        #    gather: the chunks read only what the wall loop stored before the barrier above)
        lo_c, hi_c = _span(self.sensors.n_chunks[None], lane, lanes)
        for c in range(lo_c, hi_c):
            self._load_chunk(c, dt)

    @ti.func
    def _first_wall_id(self, q):
        """Where the pebbles from id q on start in ``wall_ids`` (increasing ids): a binary search."""
        lo = 0
        hi = self.contacts.n_wall_ids[None]
        while lo < hi:
            mid = ti.raw_div(lo + hi, 2)
            if self.contacts.wall_ids[mid] < q:
                lo = mid + 1
            else:
                hi = mid
        return lo

    @ti.func
    def _gather_particle(self, i, dt, gravity, scatter: ti.template()):
        if self.particles.alive[i]:
            if ti.static(self.clumps):
                f = self.particles.mass[i] * gravity
                tq = 0.0
                peak = 0.0
                energy = 0.0
                for q in range(self.particles.first_pebble[i],
                               self.particles.first_pebble[i] + self.particles.n_pebble[i]):
                    pf, pt, pmax, pe = self._pebble_load(q, scatter)
                    f += pf
                    tq += pt
                    peak = common.larger(peak, pmax)
                    energy = common.larger(energy, pe)
                self._kick_particle(i, f, tq, peak, energy, dt)
            else:  # particle i is pebble i
                pf, pt, pmax, pe = self._pebble_load(i, scatter)
                self._kick_disk(i, self.particles.mass[i], gravity, pf, pt, pmax, pe, dt)

    @ti.func
    def _kick_disk(self, i, mass, gravity, pf, pt, pmax, pe, dt):
        """The end of disk i's gather from its one pebble's load (pair contacts and walls): the same operations
        as the clump gather's pebble loop, whether the gather or the pair phase (``_fused``) runs it."""
        f = mass * gravity
        tq = 0.0
        f += pf
        tq += pt
        self._kick_particle(i, f, tq, common.larger(0.0, pmax), common.larger(0.0, pe), dt)

    @ti.func
    def _kick_particle(self, i, f, tq, peak, energy, dt):
        """Particle i's force and torque of this step, its damage peaks, and the second half kick."""
        self.particles.force[i] = f
        self.particles.torque[i] = tq
        if ti.static(self.peaks):
            self.particles.peak_force[i] = common.larger(self.particles.peak_force[i], peak)
            self.particles.peak_energy[i] = common.larger(self.particles.peak_energy[i], energy)
        # (no `+=`: see _drift_particle)
        self.particles.v[i] = self.particles.v[i] + 0.5 * dt * f * self.particles.inv_mass[i]
        self.particles.w[i] = self.particles.w[i] + 0.5 * dt * tq * self.particles.inv_inertia[i]
