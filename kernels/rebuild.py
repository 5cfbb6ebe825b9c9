"""The neighbour rebuild: pebbles binned in a uniform grid (a blocked prefix sum of the cell counts), half
lists of the particle partners and lists of the wall primitives within the skin, with the contacts' history
carried over, and the reverse lists the gather reads."""
import taichi as ti


from kernels.lanes import span as _span

SCAN_BLOCK = 256  # cells per block of the parallel prefix sum (fields.allocate sizes block_sum by it)

@ti.data_oriented
class RebuildMixin:

    @ti.func
    def _rebuild_lists(self, lane, lanes, sync: ti.template(), scatter: ti.template()):
        lo_c, hi_c = _span(self.grid.n_cells[None], lane, lanes)
        for c in range(lo_c, hi_c):
            self.grid.cell_count[c] = 0
            self.grid.cell_fill[c] = 0
        self._sync(lane, lanes, sync)
        lo, hi = _span(self.pebble.n_pebbles[None], lane, lanes)
        for q in range(lo, hi):
            self.pebble.cell_of[q] = -1
            self.contacts.rcount[q] = 0
            if self.particles.alive[self._owner(q)]:
                cell = self._cell_index(self._pos(q))
                self.pebble.cell_of[q] = cell
                ti.atomic_add(self.grid.cell_count[cell], 1)
        self._sync(lane, lanes, sync)
        # exclusive prefix sum of the cell counts in blocks: block totals in parallel, a short serial scan
        # over the blocks, then each block's starts in parallel (integer sums: any order gives the same)
        nb = (self.grid.n_cells[None] + SCAN_BLOCK - 1) // SCAN_BLOCK
        lo_b, hi_b = _span(nb, lane, lanes)
        for blk in range(lo_b, hi_b):
            total = 0
            for c in range(blk * SCAN_BLOCK, ti.min((blk + 1) * SCAN_BLOCK, self.grid.n_cells[None])):
                total += self.grid.cell_count[c]
            self.grid.block_sum[blk] = total
        self._sync(lane, lanes, sync)
        if lane == 0:
            ti.loop_config(serialize=True)
            for blk in range(nb):
                if blk > 0:
                    self.grid.block_start[blk] = self.grid.block_start[blk - 1] + self.grid.block_sum[blk - 1]
                else:
                    self.grid.block_start[blk] = 0
        self._sync(lane, lanes, sync)
        for blk in range(lo_b, hi_b):
            start = self.grid.block_start[blk]
            for c in range(blk * SCAN_BLOCK, ti.min((blk + 1) * SCAN_BLOCK, self.grid.n_cells[None])):
                self.grid.cell_start[c] = start
                start += self.grid.cell_count[c]
        self._sync(lane, lanes, sync)
        for q in range(lo, hi):
            cell = self.pebble.cell_of[q]
            if cell >= 0:
                slot = ti.atomic_add(self.grid.cell_fill[cell], 1)
                self.pebble.sorted_ids[self.grid.cell_start[cell] + slot] = q
        self._sync(lane, lanes, sync)
        for q in range(lo, hi):
            if self.pebble.cell_of[q] >= 0:
                self._build_particle_list(q)
                self._build_wall_list(q)
                self.pebble.pbuild[q] = self._pos(q)
                self._post_reverse_entries(q)
            else:
                self.contacts.ncount[1 - self.contacts.current[None], q] = 0
                self.contacts.wcount[1 - self.contacts.current[None], q] = 0
            if ti.static(self.bonds):
                self._bonds_left(q)  # bonded pairs that left the lists: broken by separation
        self._sync(lane, lanes, sync)
        for q in range(lo, hi):
            self._sort_reverse_list(q)
            # q's contacts are summed in the pair phase (see ForcesMixin._pair_contact) if all its owners
            # run in this lane: the lowest-id one (the reverse list's first) is in this lane's share
            self.contacts.pmode[q] = 0
            self.contacts.p_acc[q] = self._no_load()
            if ti.static(scatter):
                if (self.contacts.rcount[q] == 0
                        or ti.raw_div(self.contacts.rlist[q, 0], self.contacts.nlist.shape[2]) >= lo):
                    self.contacts.pmode[q] = 1
        self._sync(lane, lanes, sync)
        self._index_wall_pebbles(1 - self.contacts.current[None], lane, lanes, sync)
        if lane == 0:
            self.contacts.current[None] = 1 - self.contacts.current[None]
            self.bounds.travel[None] = 0.0
            self.contacts.n_rebuilds[None] = self.contacts.n_rebuilds[None] + 1
            self.contacts.rebuild[None] = 0
        self._sync(lane, lanes, sync)  # every lane sees the new `current` before it uses the lists

    @ti.func
    def _index_wall_pebbles(self, buf, lane, lanes, sync: ti.template()):
        """``wall_ids``: the pebbles with wall candidates in wall lists ``buf``, in increasing id, by a blocked
        prefix sum like the cells'; ``chunk_first[c]``: where load chunk c's pebbles start among them.

        The wall phase and the body-load chunks visit these only, not every pebble for the few per cent that
        have wall candidates (a bed, the drum)."""
        n = self.pebble.n_pebbles[None]
        chunk = self.sensors.chunk_size[None]
        nb = (n + SCAN_BLOCK - 1) // SCAN_BLOCK
        lo_b, hi_b = _span(nb, lane, lanes)
        for blk in range(lo_b, hi_b):
            total = 0
            for q in range(blk * SCAN_BLOCK, ti.min((blk + 1) * SCAN_BLOCK, n)):
                if self.contacts.wcount[buf, q] > 0:
                    total += 1
            self.contacts.wblock_sum[blk] = total
        self._sync(lane, lanes, sync)
        if lane == 0:
            start = 0
            ti.loop_config(serialize=True)
            for blk in range(nb):
                self.contacts.wblock_start[blk] = start
                start += self.contacts.wblock_sum[blk]
            self.contacts.n_wall_ids[None] = start
            ti.loop_config(serialize=True)
            for c in range((n + chunk - 1) // chunk, self.sensors.n_chunks[None] + 1):  # chunks past the last pebble
                self.contacts.chunk_first[c] = start
        self._sync(lane, lanes, sync)
        for blk in range(lo_b, hi_b):
            pos = self.contacts.wblock_start[blk]
            for q in range(blk * SCAN_BLOCK, ti.min((blk + 1) * SCAN_BLOCK, n)):
                if q % chunk == 0:
                    self.contacts.chunk_first[q // chunk] = pos
                if self.contacts.wcount[buf, q] > 0:
                    self.contacts.wall_ids[pos] = q
                    pos += 1
        self._sync(lane, lanes, sync)

    @ti.kernel
    def _reindex_wall_pebbles(self):
        self._index_wall_pebbles(self.contacts.current[None], 0, 1, False)

    @ti.func
    def _cell_index(self, p):
        h = self.grid.grid_h[None]
        o = self.grid.grid_origin[None]
        ix = ti.min(ti.max(ti.cast(ti.floor((p[0] - o[0]) / h), ti.i32), 0), self.grid.grid_nx[None] - 1)
        iy = ti.min(ti.max(ti.cast(ti.floor((p[1] - o[1]) / h), ti.i32), 0), self.grid.grid_ny[None] - 1)
        return iy * self.grid.grid_nx[None] + ix

    @ti.func
    def _build_particle_list(self, q):
        old = self.contacts.current[None]
        new = 1 - old
        cap = self.contacts.nlist.shape[2]
        n = 0
        cell = self.pebble.cell_of[q]
        cx = cell % self.grid.grid_nx[None]
        cy = cell // self.grid.grid_nx[None]
        reach = self.pebble.prad[q] + self.contacts.skin[None]
        for dy in ti.static(range(-1, 2)):
            for dx in ti.static(range(-1, 2)):
                ix, iy = cx + dx, cy + dy
                if 0 <= ix < self.grid.grid_nx[None] and 0 <= iy < self.grid.grid_ny[None]:
                    c = iy * self.grid.grid_nx[None] + ix
                    for k in range(self.grid.cell_start[c], self.grid.cell_start[c] + self.grid.cell_count[c]):
                        j = self.pebble.sorted_ids[k]
                        if j > q and self._owner(j) != self._owner(q) and \
                                (self._pos(j) - self._pos(q)).norm() < reach + self.pebble.prad[j]:
                            if n < cap:
                                # insertion keeps the list sorted by id: summation order is thread-independent
                                pos = n
                                while pos > 0 and self.contacts.nlist[new, q, pos - 1] > j:
                                    self.contacts.nlist[new, q, pos] = self.contacts.nlist[new, q, pos - 1]
                                    pos -= 1
                                self.contacts.nlist[new, q, pos] = j
                            else:
                                ti.atomic_max(self.contacts.overflow_neighbors[None], n + 1)
                            n += 1
        n = ti.min(n, cap)
        self.contacts.ncount[new, q] = n
        # carry contact history over from the old (also sorted) list
        r = 0
        for s in range(n):
            j = self.contacts.nlist[new, q, s]
            while r < self.contacts.ncount[old, q] and self.contacts.nlist[old, q, r] < j:
                r += 1
            found = r < self.contacts.ncount[old, q] and self.contacts.nlist[old, q, r] == j
            self._carry_history(self.contacts.h_on, self.pair_history, q, s, r, found)

    @ti.func
    def _post_reverse_entries(self, q):
        """Post each slot s of q's new half list to its partner's reverse list as the code q * cap + s
        (an atomic count per partner: the entries land in any order, ``_sort_reverse_list`` orders them).

        Posting from the list just built spares a second search of the nine cells for q in the list of every
        lower-id pebble near it, which would be most of a rebuild's work."""
        new = 1 - self.contacts.current[None]
        cap = self.contacts.nlist.shape[2]
        for s in range(self.contacts.ncount[new, q]):
            b = self.contacts.nlist[new, q, s]
            k = ti.atomic_add(self.contacts.rcount[b], 1)
            if k < cap:
                self.contacts.rlist[b, k] = q * cap + s

    @ti.func
    def _sort_reverse_list(self, q):
        """Sort q's posted reverse-list codes (a * cap + s), so by owner a: the gather's summation order, the
        same for any thread count. A list longer than the capacity is cut and reported."""
        cap = self.contacts.nlist.shape[2]
        n = self.contacts.rcount[q]
        if n > cap:
            ti.atomic_max(self.contacts.overflow_neighbors[None], n)
            n = cap
        for r in range(1, n):  # insertion sort: two or three entries, nearly always
            code = self.contacts.rlist[q, r]
            pos = r
            while pos > 0 and self.contacts.rlist[q, pos - 1] > code:
                self.contacts.rlist[q, pos] = self.contacts.rlist[q, pos - 1]
                pos -= 1
            self.contacts.rlist[q, pos] = code
        self.contacts.rcount[q] = n

    @ti.func
    def _build_wall_list(self, q):
        self._wall_list(q)  # kernels/wall_search.py: through the per-body grids of primitives
