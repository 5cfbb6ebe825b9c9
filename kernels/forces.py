"""Contact forces on each pebble (particle-particle and particle-boundary) and the load reductions."""

import taichi as ti

from kernels.laws import common, geometry
from kernels.columns import CONTACT_OUT as C
from kernels.columns import LOAD as L


@ti.data_oriented
class ForcesMixin:
    @ti.func
    def _pair_contact(self, a, dt, gravity, scatter: ti.template(), step_next, drift_next, limit2, release,
                      has_release, domain):
        """The pair contacts that pebble a owns (its half list: partners of higher id), each once.

        Each contact's result reaches the pebbles' sums in the gather's order (lower-id owners first, in
        increasing id, then a's own list in slot order) one of two ways, which give the same bits:
        - *accumulated here* (``scatter``: this lane's pebbles in increasing id, one thread): a pebble
          whose owners all run in its own lane (``pmode`` 1, set at the rebuild) has every lower-id owner's
          contribution in ``p_acc`` before its own turn, adds its own list to it, and the gather reads one
          sum (and clears it for the next step);
        - *through the slot* ``c_out[a, s]``, which the gather reads back from the lists: a pebble with an
          owner in another lane (which runs at the same time), and every pebble in the parallel stepper.
        Accumulating here spares the gather the reverse-list walk and the slot reads. In an engine for disks
        (``StepperMixin._fused``) a's sum is then complete at the end of its turn, its walls having run
        before the pair loop, so its gather and second half kick follow at once, from the sum in registers,
        and with them the next step's kick-drift (``drift_next``, ``limit2``, ``release``, ``has_release``,
        ``domain``: see ``StepperMixin._forces``).

        Everything of pebble a and its particle is read once into locals before the slot loop, and each
        slot's results are stored once: Taichi caches loop-invariant field reads itself only in serial
        loops, and inside a parallel loop (the lanes stepper) the compiler cannot tell a store to c_force
        from a read of ppos, so it would re-read every field after every store."""
        cur = self.contacts.current[None]
        oa = self._owner(a)
        pa = self._pos(a)
        rad_a = self.pebble.prad[a]
        va = self._vel(a)
        wa = self.particles.wp[oa]
        mass_a = self.particles.mass[oa]
        inertia_a = self.particles.inertia[oa]
        mat_a = self.particles.mat[oa]
        arm_a = self._arm(pa, oa)
        here_a = False  # a's sum is accumulated here (see above)
        acc = self._no_load()  # F_x, F_y, torque (and with peaks: peak |F_n|, peak impact energy)
        if ti.static(scatter):
            if self.contacts.pmode[a]:
                here_a = True
                acc = self.contacts.p_acc[a]
        for s in range(self.contacts.ncount[cur, a]):
            b = self.contacts.nlist[cur, a, s]
            ob = self._owner(b)
            f_ab = ti.Vector([0.0, 0.0])
            torque_a = 0.0
            torque_b = 0.0
            fn_abs = 0.0
            energy = 0.0
            pb = self._pos(b)
            rad_b = self.pebble.prad[b]
            d = pa - pb
            dist = d.norm()
            overlap = rad_a + rad_b - dist
            if overlap <= 0.0 or dist <= 0.0:
                if ti.static(self.bonds):  # a bond acts at any gap (kernels.bond_forces)
                    if self.contacts.h_bond[cur, a, s] > 0.0 and dist > 0.0:
                        f_ab, torque_a, torque_b = self._bond_apart(cur, a, s, b, pa, va, wa, dt, step_next - 1)
                    else:
                        self._clear_history(self.contacts.h_on, self.pair_history, a, s)
                else:
                    self._clear_history(self.contacts.h_on, self.pair_history, a, s)
            else:
                n = d / dist
                t = ti.Vector([-n[1], n[0]])
                # the contact point lies h_a from a's centre along -n and h_b from b's along +n, so a spin
                # moves it along t only: v_n is the centres' relative velocity along n, v_t gains
                # -(h_a w_a + h_b w_b), and only the tangential force turns a pebble, by -h f_t (n x t = 1)
                h_a = rad_a - 0.5 * overlap
                h_b = rad_b - 0.5 * overlap
                wb = self.particles.wp[ob]
                dv = va - self._vel(b)
                v_n = dv.dot(n)
                v_t = dv.dot(t) - (h_a * wa + h_b * wb)
                mass_b = self.particles.mass[ob]
                inertia_b = self.particles.inertia[ob]
                m_eff = mass_a * mass_b / (mass_a + mass_b)
                i_eff = inertia_a * inertia_b / (inertia_a + inertia_b)
                r_eff = rad_a * rad_b / (rad_a + rad_b)
                f_n, f_t, m_roll, history = self._contact(
                    mat_a, self.particles.mat[ob], overlap, v_n, v_t, wa - wb, r_eff, m_eff, i_eff,
                    [h[cur, a, s] for h in ti.static(self.law_history)], dt)
                if ti.static(self.bonds):
                    b_n, b_s, b_m = self._bond_slot(cur, a, s, b, v_n, v_t, wa - wb, rad_a, rad_b, dt, step_next - 1,
                                                    pa - h_a * n)
                    f_n += b_n
                    f_t += b_s
                    m_roll += b_m
                if ti.static(self.peaks):
                    if self.contacts.h_on[cur, a, s] == 0:
                        energy = 0.5 * m_eff * v_n * v_n
                    fn_abs = ti.abs(f_n)
                self._store_history(self.contacts.h_on, self.law_history, a, s, 1, history)
                f_ab = f_n * n + f_t * t
                torque_a = self._arm_torque(arm_a, f_ab, -h_a * f_t) + m_roll
                torque_b = self._arm_torque(self._arm(pb, ob), -f_ab, -h_b * f_t) - m_roll
            via_slot = True
            if ti.static(scatter):
                via_slot = not here_a
                if self.contacts.pmode[b]:  # the same operations as the gather's reverse-list walk, in the same order
                    self.contacts.p_acc[b] = self._add_load(self.contacts.p_acc[b], -f_ab, torque_b, fn_abs, energy)
                else:
                    via_slot = True
                if here_a:
                    acc = self._add_load(acc, f_ab, torque_a, fn_abs, energy)
            if via_slot:
                if ti.static(self.peaks):
                    self.contacts.c_out[a, s] = ti.Vector([f_ab[0], f_ab[1], torque_a, torque_b, fn_abs, energy])
                else:
                    self.contacts.c_out[a, s] = ti.Vector([f_ab[0], f_ab[1], torque_a, torque_b])
        if ti.static(scatter):
            if here_a:
                if ti.static(self._fused(scatter)):  # a's sum is complete: gather disk a now (its walls ran)
                    self.contacts.p_acc[a] = self._no_load()  # the next step's sum starts here
                    if self.particles.alive[a]:
                        f_sum, t_sum, fmax_sum, emax_sum = self._sum_load(acc)
                        pf, pt, pmax, pe = self._with_walls(a, f_sum, t_sum, fmax_sum, emax_sum)
                        self._kick_disk(a, mass_a, gravity, pf, pt, pmax, pe, dt)
                        if drift_next:
                            self._drift_particle(a, dt, step_next, limit2, release, has_release, domain)
                else:
                    self.contacts.p_acc[a] = acc

    @ti.func
    def _pos(self, q):
        """Pebble q's position: its pose (``ppos``, set by the drift), or without clumps its particle's centre,
        which is the same number, so a disk engine neither stores nor reads a copy."""
        p = ti.Vector([0.0, 0.0])
        if ti.static(self.clumps):
            p = self.pebble.ppos[q]
        else:
            p = self.particles.x[q]
        return p

    @ti.func
    def _vel(self, q):
        """Pebble q's predicted velocity (``pvel``), or without clumps its particle's (``vp``): see ``_pos``."""
        v = ti.Vector([0.0, 0.0])
        if ti.static(self.clumps):
            v = self.pebble.pvel[q]
        else:
            v = self.particles.vp[q]
        return v

    @ti.func
    def _owner(self, q):
        """The particle of pebble q (itself without clumps: EngineConfig.clumps=False)."""
        o = q
        if ti.static(self.clumps):
            o = self.pebble.owner[q]
        return o

    @ti.func
    def _arm(self, p, o):
        """A pebble at p relative to its particle o: exactly zero for a disk at its centre, so without clumps
        the zero is a constant, not two loads and a subtraction (see ``_arm_torque``)."""
        arm = ti.Vector([0.0, 0.0])
        if ti.static(self.clumps):
            arm = p - self.particles.x[o]
        return arm

    @ti.func
    def _arm_torque(self, arm, f, own):
        """Torque on a particle of a contact force f on its pebble with arm ``arm``, ``own`` being the torque
        about the pebble's centre: without clumps the arm is zero and adds nothing (0.0 + own is own, up to
        the sign of a zero)."""
        torque = own
        if ti.static(self.clumps):
            torque = geometry.cross2(arm, f) + own
        return torque

    @ti.func
    def _no_load(self):
        """An empty pair-contact sum: F_x, F_y, torque, and with peaks the peak |F_n| and impact energy."""
        return ti.Vector.zero(float, ti.static(len(L) if self.peaks else L.fn))

    @ti.func
    def _add_load(self, acc, f, torque, fn_abs, energy):
        """One contact added to a pebble's pair-contact sum (the gather's operations, in its order)."""
        if ti.static(self.peaks):
            return ti.Vector([acc[L.fx] + f[0], acc[L.fy] + f[1], acc[L.torque] + torque,
                              common.larger(acc[L.fn], fn_abs), common.larger(acc[L.energy], energy)])
        else:
            return ti.Vector([acc[L.fx] + f[0], acc[L.fy] + f[1], acc[L.torque] + torque])

    @ti.func
    def _pebble_walls(self, q, dt):
        """Pebble q's wall contacts, summed into its slot of ``w_out`` for the gather. Called for the pebbles
        of ``wall_ids`` only, which all have wall candidates (a pebble without them keeps a stale slot, which
        the gather does not read).

        A loop of its own, run in the pair phase: inlined into the gather, the wall code (closest points,
        joint rule, the law, the per-slot stores) would cost every pebble, walls or not, where only a few
        per cent of the particles of a bed have wall candidates."""
        o = self._owner(q)
        wf, wt, wmax, wemax = self._wall_forces(q, o, self._arm(self._pos(q), o), dt)
        self.contacts.w_out[q] = ti.Vector([wf[0], wf[1], wt, wmax, wemax])

    @ti.func
    def _pebble_load(self, q, scatter: ti.template()):
        """Force, torque, peak |F_n| and impact energy on pebble q: its pair contacts in increasing partner
        id (lower ids from the reverse list, then its own half list, or their sum accumulated in the pair
        phase: see ``_pair_contact``), then its walls (``_pebble_walls``)."""
        cur = self.contacts.current[None]
        cap = self.contacts.nlist.shape[2]
        force = ti.Vector([0.0, 0.0])
        torque = 0.0
        fmax = 0.0
        emax = 0.0
        lists = True
        if ti.static(scatter):
            if self.contacts.pmode[q]:
                lists = False
                acc = self.contacts.p_acc[q]
                self.contacts.p_acc[q] = self._no_load()  # the next step's sum starts here
                force, torque, fmax, emax = self._sum_load(acc)
        if lists:
            for r in range(self.contacts.rcount[q]):
                code = self.contacts.rlist[q, r]
                a = ti.raw_div(code, cap)  # codes are >= 0: no floor correction (`//` is Python's floor division)
                s = code - a * cap
                out = self.contacts.c_out[a, s]
                force -= ti.Vector([out[C.fx], out[C.fy]])
                torque += out[C.torque_b]
                if ti.static(self.peaks):
                    fmax = common.larger(fmax, out[C.fn])
                    emax = common.larger(emax, out[C.energy])
            for s in range(self.contacts.ncount[cur, q]):
                out = self.contacts.c_out[q, s]
                force += ti.Vector([out[C.fx], out[C.fy]])
                torque += out[C.torque_a]
                if ti.static(self.peaks):
                    fmax = common.larger(fmax, out[C.fn])
                    emax = common.larger(emax, out[C.energy])
        return self._with_walls(q, force, torque, fmax, emax)

    @ti.func
    def _sum_load(self, acc):
        """A pair-contact sum (``_no_load``) as force, torque, peak |F_n| and peak impact energy."""
        fmax = 0.0
        emax = 0.0
        if ti.static(self.peaks):
            fmax = acc[L.fn]
            emax = acc[L.energy]
        return ti.Vector([acc[L.fx], acc[L.fy]]), acc[L.torque], fmax, emax

    @ti.func
    def _with_walls(self, q, force, torque, fmax, emax):
        """Pebble q's pair-contact load (force, torque, peak |F_n|, peak impact energy) with its walls added."""
        cur = self.contacts.current[None]
        wf = ti.Vector([0.0, 0.0])
        wt = 0.0
        wmax = 0.0
        wemax = 0.0
        if self.contacts.wcount[cur, q] > 0:
            out = self.contacts.w_out[q]
            wf = ti.Vector([out[L.fx], out[L.fy]])
            wt = out[L.torque]
            wmax = out[L.fn]
            wemax = out[L.energy]
        return force + wf, torque + wt, common.larger(fmax, wmax), common.larger(emax, wemax)

    @ti.func
    def _wall_forces(self, q, o, arm, dt):
        cur = self.contacts.current[None]
        force = ti.Vector([0.0, 0.0])
        torque = 0.0
        fmax = 0.0
        emax = 0.0
        p = self._pos(q)
        rad = self.pebble.prad[q]
        for s in range(self.contacts.wcount[cur, q]):
            k = self.contacts.wlist[cur, q, s]
            qw, flag, dist = self._closest_wall(k, p)
            touching = dist < rad and dist > 0.0
            if touching and flag != 0:
                # at a joint of two primitives of one body a particle gets one contact: an endpoint contact
                # yields to the neighbour's face contact, or to the lower-numbered endpoint contact
                nb = self.bounds.padj[k][flag - 1]
                if nb >= 0:
                    qn, flag_n, dist_n = self._closest_wall(nb, p)
                    if dist_n < rad and (flag_n == 0 or nb < k):
                        touching = False
            self.contacts.wl_force[q, s] = ti.Vector([0.0, 0.0])
            self.contacts.wl_torque[q, s] = 0.0
            self.contacts.wl_power[q, s] = 0.0
            self.contacts.wl_wear[q, s] = 0.0
            self.contacts.wl_impact[q, s] = 0.0
            if not touching:
                self._clear_history(self.contacts.hw_on, self.wall_history, q, s)
                continue
            b = self.bounds.pbody[k]
            overlap = rad - dist
            n = (p - qw) / dist
            t = ti.Vector([-n[1], n[0]])
            r_p = -(rad - 0.5 * overlap) * n
            contact = p + r_p
            v_wall = self.bounds.bvel[b] + geometry.cross_w(self.bounds.bomega[b], contact - self.bounds.bcenter[b])
            v_rel = self._vel(q) + geometry.cross_w(self.particles.wp[o], r_p) - v_wall
            v_n = v_rel.dot(n)
            v_t = v_rel.dot(t)
            m_eff = self.particles.mass[o]
            f_n, f_t, m_roll, history = self._contact(
                self.particles.mat[o], self.bounds.bmat[b], overlap, v_n, v_t,
                self.particles.wp[o] - self.bounds.bomega[b], rad, m_eff,
                self.particles.inertia[o], [h[cur, q, s] for h in ti.static(self.wall_history)], dt)
            if self.contacts.hw_on[cur, q, s] == 0:
                e_imp = 0.5 * m_eff * v_n * v_n
                emax = common.larger(emax, e_imp)
                self.contacts.wl_impact[q, s] = e_imp
            self._store_history(self.contacts.hw_on, self.wall_history, q, s, 1, history)
            f = f_n * n + f_t * t
            fmax = common.larger(fmax, ti.abs(f_n))
            force += f
            torque += geometry.cross2(arm + r_p, f) + m_roll
            # reaction on the body: force, torque about its rotation centre, power it delivers
            body_torque = geometry.cross2(contact - self.bounds.bcenter[b], -f) - m_roll
            self.contacts.wl_force[q, s] = -f
            self.contacts.wl_torque[q, s] = body_torque
            self.contacts.wl_power[q, s] = f.dot(v_wall)  # drive power: what the body delivers to the seed
            self.contacts.wl_wear[q, s] = self.sensors.wear_coefficient[None] * ti.abs(f_n) * ti.abs(v_t) * dt
        return force, torque, fmax, emax

    @ti.func
    def _load_chunk(self, c, dt):
        """Body loads and wear of reduction chunk c: its pebbles' wall contacts, summed in index order (the
        pebbles without wall candidates add nothing, so ``wall_ids`` skips them)."""
        cur = self.contacts.current[None]
        # its pebbles with wall candidates
        for j in range(self.contacts.chunk_first[c], self.contacts.chunk_first[c + 1]):
            q = self.contacts.wall_ids[j]
            for s in range(self.contacts.wcount[cur, q]):
                if self.contacts.hw_on[cur, q, s]:
                    k = self.contacts.wlist[cur, q, s]
                    b = self.bounds.pbody[k]
                    self.sensors.acc_impulse[c, b] = self.sensors.acc_impulse[c, b] + dt * self.contacts.wl_force[q, s]
                    self.sensors.acc_angular_impulse[c, b] = (self.sensors.acc_angular_impulse[c, b]
                                                              + dt * self.contacts.wl_torque[q, s])
                    self.sensors.acc_work[c, b] = self.sensors.acc_work[c, b] + dt * self.contacts.wl_power[q, s]
                    self.sensors.acc_wear[c, k] = self.sensors.acc_wear[c, k] + self.contacts.wl_wear[q, s]
                    self.sensors.acc_impact[c, k] = self.sensors.acc_impact[c, k] + self.contacts.wl_impact[q, s]
