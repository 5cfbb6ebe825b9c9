"""The parallel bonds in the step (kernels.bonds): a bonded slot's force, moment and breakage in the pair
phase, at any gap, and the bonds of pairs that leave the lists at a rebuild (broken by separation).

Compiled in only for an engine with EngineConfig.bonds; ``ForcesMixin._pair_contact`` (its slot:
``_bonded_pair``) and ``RebuildMixin._rebuild_lists`` call these under ``ti.static(self.bonds)``.
"""
import taichi as ti

from kernels import bonds

CAUSE_SEPARATION = 2


@ti.data_oriented
class BondMixin:
    bonds: bool

    @ti.func
    def _bond_clock(self, step, lane):
        """The step under way, for the rebuild's separation events (called by the drift before its barrier)."""
        if lane == 0:
            self.bonding.bond_now[None] = step

    @ti.func
    def _bond_record(self, step, a, b, cause, where):
        """Count one broken bond and keep its event (the host sorts them: ``kernels.bonds.drain``)."""
        ti.atomic_add(self.bonding.bond_counts[cause], 1)
        e = ti.atomic_add(self.bonding.n_bond_events[None], 1)
        if e < self.bonding.bev_step.shape[0]:
            self.bonding.bev_step[e] = step
            self.bonding.bev_cause[e] = cause
            self.bonding.bev_ids[e] = ti.Vector([a, b])
            self.bonding.bev_pos[e] = where

    @ti.func
    def _bond_slot(self, cur, a, s, b, v_n, v_t, w_rel, r_a, r_b, dt, step, pa, h_a, n):
        """Bonded slot s of pebble a: its bond's normal force, shear force and moment on a this step (zero if
        the bond breaks now), its bond history updated. A broken bond's slot is all zeros, like a slot that
        never held one, so a slot without a bond needs no stores (``_bonded_pair``)."""
        par = self.bonding.bond_param[None]
        f_n, f_s, m, cause = bonds.force(v_n, v_t, w_rel, dt, r_a, r_b, par[0], par[1], par[2], par[3],
                                         self.contacts.h_bfn[cur, a, s], self.contacts.h_bfs[cur, a, s],
                                         self.contacts.h_bm[cur, a, s], self.contacts.h_bsig[cur, a, s],
                                         self.contacts.h_btau[cur, a, s])
        self.contacts.h_bfn[cur, a, s] = f_n
        self.contacts.h_bfs[cur, a, s] = f_s
        self.contacts.h_bm[cur, a, s] = m
        if cause >= 0:
            self.contacts.h_bond[cur, a, s] = 0.0
            self.contacts.h_bsig[cur, a, s] = 0.0
            self.contacts.h_btau[cur, a, s] = 0.0
            self._bond_record(step, a, b, cause, pa - h_a * n)
        return f_n, f_s, m

    @ti.func
    def _bonded_pair(self, cur, a, s, b, ob, pa, pb, d, dist, overlap, rad_a, rad_b, va, wa, mass_a, inertia_a,
                     mat_a, arm_a, dt, step):
        """Slot s of pebble a (partner b of particle ob) in an engine with bonds: the contact laws where the
        pebbles touch, the bond where the slot holds one, at any gap (``ForcesMixin._pair_contact`` without
        bonds is the same code less the bond). One set of contact kinematics serves both, and a slot that
        neither touches nor holds a bond costs one flag read and the laws' history cleared. Returns the force
        on a, the torques on a and b, |F_n| and the impact energy (``peaks``)."""
        f_ab = ti.Vector([0.0, 0.0])
        torque_a = 0.0
        torque_b = 0.0
        fn_abs = 0.0
        energy = 0.0
        touching = overlap > 0.0 and dist > 0.0
        bonded = self.contacts.h_bond[cur, a, s] > 0.0
        if not touching:
            self._clear_history(self.contacts.h_on, self.law_history, a, s)
        if touching or (bonded and dist > 0.0):
            n = d / dist
            t = ti.Vector([-n[1], n[0]])
            # the contact plane: h_a from a's centre along -n and h_b from b's along +n (halfway across a gap)
            h_a = rad_a - 0.5 * overlap
            h_b = rad_b - 0.5 * overlap
            wb = self.particles.wp[ob]
            dv = va - self._vel(b)
            v_n = dv.dot(n)
            v_t = dv.dot(t) - (h_a * wa + h_b * wb)
            f_n = 0.0
            f_t = 0.0
            m_roll = 0.0
            if touching:
                mass_b = self.particles.mass[ob]
                inertia_b = self.particles.inertia[ob]
                m_eff = mass_a * mass_b / (mass_a + mass_b)
                i_eff = inertia_a * inertia_b / (inertia_a + inertia_b)
                r_eff = rad_a * rad_b / (rad_a + rad_b)
                f_n, f_t, m_roll, history = self._contact(
                    mat_a, self.particles.mat[ob], overlap, v_n, v_t, wa - wb, r_eff, m_eff, i_eff,
                    [h[cur, a, s] for h in ti.static(self.law_history)], dt)
                if ti.static(self.peaks):
                    if self.contacts.h_on[cur, a, s] == 0:
                        energy = 0.5 * m_eff * v_n * v_n
                self._store_history(self.contacts.h_on, self.law_history, a, s, 1, history)
            if bonded:
                b_n, b_s, b_m = self._bond_slot(cur, a, s, b, v_n, v_t, wa - wb, rad_a, rad_b, dt, step, pa, h_a, n)
                f_n += b_n
                f_t += b_s
                m_roll += b_m
            if ti.static(self.peaks):
                if touching:
                    fn_abs = ti.abs(f_n)
            f_ab = f_n * n + f_t * t
            torque_a = self._arm_torque(arm_a, f_ab, -h_a * f_t) + m_roll
            torque_b = self._arm_torque(self._arm(pb, ob), -f_ab, -h_b * f_t) - m_roll
        return f_ab, torque_a, torque_b, fn_abs, energy

    @ti.func
    def _bonds_left(self, q):
        """At a rebuild of q's list: every bond of q's old list whose partner is not in the new one is broken
        by separation (both lists are sorted by partner id), at the step the drift noted (``bond_now``)."""
        step = self.bonding.bond_now[None]
        old = self.contacts.current[None]
        new = 1 - old
        r = 0
        for s in range(self.contacts.ncount[old, q]):
            if self.contacts.h_bond[old, q, s] > 0.0:
                j = self.contacts.nlist[old, q, s]
                while r < self.contacts.ncount[new, q] and self.contacts.nlist[new, q, r] < j:
                    r += 1
                if not (r < self.contacts.ncount[new, q] and self.contacts.nlist[new, q, r] == j):
                    self._bond_record(step, q, j, CAUSE_SEPARATION, 0.5 * (self._pos(q) + self._pos(j)))
