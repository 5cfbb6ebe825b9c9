"""One contact: the engine's normal, tangential and rolling laws composed (kernels.laws), and the touching
flag and law history of a contact slot carried over a list rebuild and stored each step."""
import taichi as ti




@ti.data_oriented
class ContactMixin:
    peaks: bool  # EngineConfig.peaks: compiled in

    # ------------------------------------------------------------------ contact law composition
    @ti.func
    def _contact(self, ma, mb, overlap, v_n, v_t, w_rel, r_eff, m_eff, i_eff, history, dt):
        """The engine's normal, tangential and rolling laws (``kernels.laws``) as one contact between
        materials ma and mb: returns (F_n, F_t, M_roll, updated history). ``history`` holds the contact's
        stored values in ``Composition.history`` order (tangential, rolling, normal); each law gets its own
        pair-table entries and history values, and the normal law gives the tangential spring k_t and
        dashpot c_t that the other two use."""
        nt, nr = ti.static(self.history_counts)
        cols_n, cols_t, cols_r = ti.static(self.law_columns)
        normal = self._normal_contact(overlap, v_n, r_eff, m_eff, *[self.contacts.pair[ma, mb, c] for c in cols_n],
                                      *history[nt + nr:])
        f_n = normal[0]
        k_t = normal[1]
        tangential = self._tangential_contact(v_t, k_t, normal[2], f_n, dt,
                                              *[self.contacts.pair[ma, mb, c] for c in cols_t], *history[:nt])
        rolling = self._rolling_contact(w_rel, k_t, r_eff, i_eff, f_n, dt,
                                        *[self.contacts.pair[ma, mb, c] for c in cols_r], *history[nt:nt + nr])
        return f_n, tangential[0], rolling[0], tangential[1:] + rolling[1:] + normal[3:]  # (no `*` in a tuple)

    @ti.func
    def _carry_history(self, on: ti.template(), history: ti.template(), q, slot, old_slot, found):
        """Copy one contact's touching flag and history (the laws' fields ``history``) from the old list's
        old_slot to the new list's slot, or start it fresh; the particle and the wall lists alike."""
        old = self.contacts.current[None]
        new = 1 - old
        on[new, q, slot] = on[old, q, old_slot] if found else 0
        for k in ti.static(range(len(history))):
            history[k][new, q, slot] = history[k][old, q, old_slot] if found else 0.0

    def _keeps_flag(self, on) -> bool:
        """Whether a step stores the touching flags ``on``: a pair contact's flag only serves its impact
        energy (EngineConfig.peaks); a wall contact's also selects the body loads."""
        return self.peaks or on is not self.contacts.h_on

    @ti.func
    def _store_history(self, on: ti.template(), history: ti.template(), q, slot, touching, values):
        """This step's touching flag and history ``values`` of one contact slot in the current list."""
        cur = self.contacts.current[None]
        if ti.static(self._keeps_flag(on)):
            on[cur, q, slot] = touching
        for k in ti.static(range(len(history))):
            history[k][cur, q, slot] = values[k]

    @ti.func
    def _clear_history(self, on: ti.template(), history: ti.template(), q, slot):
        """A slot that does not touch: its flag and history are zero in the current list."""
        cur = self.contacts.current[None]
        if ti.static(self._keeps_flag(on)):
            on[cur, q, slot] = 0
        for k in ti.static(range(len(history))):
            history[k][cur, q, slot] = 0.0
