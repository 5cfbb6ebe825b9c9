"""Wall candidates of a pebble at a neighbour rebuild, through per-body grids of primitives (Taichi side).

``kernels.wall_grid`` bins each body's primitives in the body frame once per load. At a rebuild a pebble is
taken into each body's frame (as ``StepperMixin._closest_wall`` does), the cells its reach box overlaps (at
most 3 x 3: see wall_grid) are merged in ascending primitive id with duplicates dropped, and each candidate
gets the same distance test as a test of every primitive. Hits go into the wall list in increasing id, so the
list, its history carried from the old list and any overflow are those of testing every primitive, bit for bit.
"""
from __future__ import annotations

import numpy as np
import taichi as ti

from kernels import wall_grid
from kernels.columns import MOTION as M
from kernels.laws import geometry

NO_ID = 2147483647  # larger than any primitive id: an exhausted cell in the merge


def allocate(cfg) -> dict[str, object]:
    """The grid fields, sized from EngineConfig.primitives and .bodies (wall_grid.cells_for, entries_for)."""
    b, k = cfg.bodies, cfg.primitives
    return {
        "wg_origin": ti.Vector.field(2, float, shape=b),  # a body's grid: low corner (body frame), cell size,
        "wg_h": ti.field(float, shape=b),
        "wg_dims": ti.Vector.field(3, ti.i32, shape=b),  # nx, ny, first cell (nx = 0: no primitives)
        "wg_start": ti.field(ti.i32, shape=wall_grid.cells_for(k, b)),  # per cell: its slice of wg_ids
        "wg_count": ti.field(ti.i32, shape=wall_grid.cells_for(k, b)),
        "wg_ids": ti.field(ti.i32, shape=max(1, wall_grid.entries_for(k))),
        "wall_search_all": ti.field(ti.i32, shape=()),  # 1: test every primitive instead (the reference)
    }


@ti.data_oriented
class WallSearchMixin:
    def _load_wall_grid(self, kind: np.ndarray, data: np.ndarray, body: np.ndarray, bodies: int,
                        reach: float) -> None:
        """Bin the scene's primitives (``data`` as stored in pdata) for pebbles of reach up to ``reach``."""
        grid = wall_grid.build(kind, data, body, bodies, reach, self.bounds.wg_start.shape[0],
                               self.bounds.wg_ids.shape[0])
        for name, value in (("wg_origin", grid["origin"]), ("wg_h", grid["h"]), ("wg_dims", grid["dims"]),
                            ("wg_start", grid["start"]), ("wg_count", grid["count"]), ("wg_ids", grid["ids"])):
            field = self.fields[name]
            full = np.zeros(field.shape + ((field.n,) if isinstance(field, ti.MatrixField) else ()),
                            dtype=field.to_numpy().dtype)
            full[:len(value)] = value
            field.from_numpy(full)

    @ti.func
    def _wall_list(self, q):
        """Pebble q's new wall list (the primitives within its radius plus the skin, by increasing id, the
        first ``cap`` of them), with the history of those in its old list; more than ``cap`` is reported."""
        old = self.contacts.current[None]
        new = 1 - old
        cap = self.contacts.wlist.shape[2]
        p = self._pos(q)
        reach = self.pebble.prad[q] + self.contacts.skin[None]
        n = 0
        if self.bounds.wall_search_all[None]:
            for k in range(self.bounds.n_primitives[None]):
                n = self._wall_hit(q, k, p, reach, new, cap, n)
        else:
            for b in range(self.bounds.n_bodies[None]):
                if self.bounds.wg_dims[b][0] > 0:
                    n = self._wall_body_hits(q, b, p, reach, new, cap, n)
        if n > cap:
            ti.atomic_max(self.contacts.overflow_walls[None], n)
        n = ti.min(n, cap)
        self.contacts.wcount[new, q] = n
        r = 0  # carry the history over from the old (also sorted) list
        for s in range(n):
            k = self.contacts.wlist[new, q, s]
            while r < self.contacts.wcount[old, q] and self.contacts.wlist[old, q, r] < k:
                r += 1
            found = r < self.contacts.wcount[old, q] and self.contacts.wlist[old, q, r] == k
            self._carry_history(self.contacts.hw_on, self.wall_history, q, s, r, found)

    @ti.func
    def _wall_body_hits(self, q, b, p, reach, new, cap, n):
        """Test the primitives of body b's cells near p (world) in ascending id, each once; returns n plus
        the hits."""
        dims = self.bounds.wg_dims[b]
        h = self.bounds.wg_h[b]
        o = self.bounds.wg_origin[b]
        m = self.bounds.motion[b]
        pb = ti.Vector([m[M.cx], m[M.cy]]) + geometry.rotate(p - self.bounds.bcenter[b], self.bounds.bcos[b],
                                                           -self.bounds.bsin[b])
        ext = reach + wall_grid.MARGIN * h
        fx0, fx1 = (pb[0] - ext - o[0]) / h, (pb[0] + ext - o[0]) / h
        fy0, fy1 = (pb[1] - ext - o[1]) / h, (pb[1] + ext - o[1]) / h
        if fx1 >= 0.0 and fy1 >= 0.0 and fx0 < dims[0] and fy0 < dims[1]:
            ix0 = ti.cast(ti.floor(ti.max(fx0, 0.0)), ti.i32)
            iy0 = ti.cast(ti.floor(ti.max(fy0, 0.0)), ti.i32)
            ix1 = ti.cast(ti.floor(ti.min(fx1, dims[0] - 1.0)), ti.i32)
            iy1 = ti.cast(ti.floor(ti.min(fy1, dims[1] - 1.0)), ti.i32)
            cur = ti.Vector([0, 0, 0, 0, 0, 0, 0, 0, 0])
            end = ti.Vector([0, 0, 0, 0, 0, 0, 0, 0, 0])
            for j in ti.static(range(9)):
                ix, iy = ix0 + j % 3, iy0 + j // 3
                if ix <= ix1 and iy <= iy1:
                    c = dims[2] + iy * dims[0] + ix
                    cur[j] = self.bounds.wg_start[c]
                    end[j] = self.bounds.wg_start[c] + self.bounds.wg_count[c]
            going = True
            while going:  # merge the cells' ascending lists: the smallest id left, once
                k = NO_ID
                for j in ti.static(range(9)):
                    if cur[j] < end[j]:
                        k = ti.min(k, self.bounds.wg_ids[cur[j]])
                if k == NO_ID:
                    going = False
                else:
                    for j in ti.static(range(9)):
                        if cur[j] < end[j]:
                            if self.bounds.wg_ids[cur[j]] == k:
                                cur[j] += 1
                    n = self._wall_hit(q, k, p, reach, new, cap, n)
        return n

    @ti.func
    def _wall_hit(self, q, k, p, reach, new, cap, n):
        """Primitive k's distance test (as StepperMixin._closest_wall measures it) and, within reach, its
        insertion by id among the first ``cap`` hits (the last is dropped from a full list); returns the
        hits counted so far."""
        _qw, _flag, dist = self._closest_wall(k, p)
        count = n
        if dist < reach:
            if n < cap or k < self.contacts.wlist[new, q, cap - 1]:
                pos = ti.min(n, cap - 1)
                shifting = True
                while shifting:
                    shifting = False
                    if pos > 0:
                        if self.contacts.wlist[new, q, pos - 1] > k:
                            self.contacts.wlist[new, q, pos] = self.contacts.wlist[new, q, pos - 1]
                            pos -= 1
                            shifting = True
                self.contacts.wlist[new, q, pos] = k
            count = n + 1
        return count
