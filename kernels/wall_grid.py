"""Per-body grids of boundary primitives in the body frame, for the wall-candidate search (host side, numpy).

A body's primitives (``pdata``) are drawn in its frame at t = 0 and the body only moves rigidly, so a grid of
them in that frame holds at any time: it is built once per load. Each body gets its own uniform grid over the
bounding box of its primitives, a CSR table: for each cell, the ids of the primitives whose curve passes within
``MARGIN * h`` of the cell, in ascending order. The kernel side (``kernels.wall_search``) transforms a pebble
into the body frame and visits the cells its reach box overlaps; any primitive whose closest point lies within
the pebble's reach lies in one of them, so the candidates are exactly those a test of every primitive finds.

The cells are at least ``reach / (1 - 2 MARGIN)`` wide (``reach``: the largest pebble radius plus the skin), so
a reach box widened by ``MARGIN * h`` on each side spans at most three cells per axis (the kernel merges at most
3 x 3 sorted cell lists). A body whose table does not fit its share of the capacities (``cells_for``,
``entries_for``) gets coarser cells until it does; one cell holding every primitive of the body always fits.
"""
from __future__ import annotations

import math

import numpy as np

SEGMENT, ARC = 0, 1
MARGIN = 1.0 / 64.0  # of a cell: the slack around each curve and each reach box (rounding of the pose transform)
COARSEN = 1.25  # cell growth per try while a body's table does not fit
TWO_PI = 2.0 * math.pi


def cells_for(primitives: int, bodies: int) -> int:
    """Capacity of the grid cells of all bodies (a body with k primitives gets 4 k + 1 of them)."""
    return 4 * primitives + bodies


def entries_for(primitives: int) -> int:
    """Capacity of the (cell, primitive) entries of all bodies (a body with k primitives gets 8 k of them)."""
    return 8 * primitives


def smallest_cell(reach: float) -> float:
    """The narrowest cell for pebbles of reach ``reach``: a reach box plus margins spans at most 3 cells."""
    return max(reach, 1e-12) / (1.0 - 2.0 * MARGIN) * 1.000001


def _pieces(kind: np.ndarray, data: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every primitive cut into pieces no longer than a cell: (primitive index, piece box low (.,2), high (.,2)).

    A segment piece's box is that of its ends; an arc piece (at most a quarter turn) is bounded by the box of
    its chord widened by its sagitta. The boxes cover the curve; the caller widens them by the margin."""
    k = len(kind)
    arc = kind == ARC
    seg_len = np.where(arc, 0.0, np.hypot(data[:, 2] - data[:, 0], data[:, 3] - data[:, 1]))
    sweep = np.where(arc, np.minimum(np.abs(data[:, 4]), TWO_PI), 0.0)
    radius = np.where(arc, np.abs(data[:, 2]), 0.0)
    count = np.where(arc, np.maximum(np.ceil(radius * sweep / h), np.ceil(sweep / (0.5 * math.pi))),
                     np.ceil(seg_len / h))
    count = np.maximum(count, 1).astype(np.int64)
    prim = np.repeat(np.arange(k), count)
    first = np.cumsum(count) - count
    j = np.arange(len(prim)) - first[prim]  # piece index within its primitive
    t0, t1 = j / count[prim], (j + 1) / count[prim]
    d = data[prim]
    lo = np.empty((len(prim), 2))
    hi = np.empty((len(prim), 2))
    s = ~arc[prim]
    if np.any(s):
        a, b = d[s, 0:2], d[s, 2:4]
        p0 = a + (b - a) * t0[s, None]
        p1 = a + (b - a) * t1[s, None]
        lo[s], hi[s] = np.minimum(p0, p1), np.maximum(p0, p1)
    if np.any(~s):
        da = d[~s]
        span = sweep[prim[~s]]
        start = np.where(da[:, 4] < 0, da[:, 3] + da[:, 4], da[:, 3])  # as the engine stores it: counter-clockwise
        a0 = start + span * t0[~s]
        a1 = start + span * t1[~s]
        r = radius[prim[~s]]
        c = da[:, 0:2]
        p0 = c + r[:, None] * np.column_stack([np.cos(a0), np.sin(a0)])
        p1 = c + r[:, None] * np.column_stack([np.cos(a1), np.sin(a1)])
        sag = (r * (1.0 - np.cos(0.5 * (a1 - a0))))[:, None]
        lo[~s], hi[~s] = np.minimum(p0, p1) - sag, np.maximum(p0, p1) + sag
    return prim, lo, hi


def _table(kind, data, ids, h, low, nx, ny):
    """The sorted (cell, primitive id) entries of one body's grid of cell size ``h`` from ``low``."""
    prim, lo, hi = _pieces(kind, data, h)
    pad = MARGIN * h
    ix0 = np.clip(np.floor((lo[:, 0] - pad - low[0]) / h), 0, nx - 1).astype(np.int64)
    iy0 = np.clip(np.floor((lo[:, 1] - pad - low[1]) / h), 0, ny - 1).astype(np.int64)
    ix1 = np.clip(np.floor((hi[:, 0] + pad - low[0]) / h), 0, nx - 1).astype(np.int64)
    iy1 = np.clip(np.floor((hi[:, 1] + pad - low[1]) / h), 0, ny - 1).astype(np.int64)
    wx, wy = ix1 - ix0 + 1, iy1 - iy0 + 1
    n = wx * wy
    piece = np.repeat(np.arange(len(prim)), n)
    j = np.arange(len(piece)) - (np.cumsum(n) - n)[piece]
    cell = (iy0[piece] + j // wx[piece]) * nx + ix0[piece] + j % wx[piece]
    key = np.unique(cell * len(ids) + prim[piece])  # one entry per (cell, primitive), by cell, then id
    return key // len(ids), ids[key % len(ids)]


def build(kind: np.ndarray, data: np.ndarray, body: np.ndarray, bodies: int, reach: float, cells: int,
          entries: int) -> dict[str, np.ndarray]:
    """The grids of all ``bodies`` bodies, within ``cells`` cells and ``entries`` entries in all.

    Returns ``origin`` (B, 2) and ``h`` (B,): each grid's low corner and cell size (body frame); ``dims``
    (B, 3): nx, ny and the offset of its first cell in ``start``/``count`` (nx = ny = 0: no primitives);
    ``start`` and ``count`` per cell: its slice of ``ids``, the primitive ids of the cell in ascending order."""
    kind = np.asarray(kind)
    data = np.asarray(data, float).reshape(-1, 5)
    body = np.asarray(body)
    k = len(kind)
    origin = np.zeros((bodies, 2))
    size = np.ones(bodies)
    dims = np.zeros((bodies, 3), np.int64)
    starts, counts, lists = [], [], []
    used_cells = used_entries = 0
    h_min = smallest_cell(reach)
    order = np.argsort(body, kind="stable")
    bounds = np.searchsorted(body[order], np.arange(bodies + 1))
    for b in range(bodies):
        ids = np.sort(order[bounds[b]:bounds[b + 1]])  # this body's primitives, ascending
        dims[b, 2] = used_cells
        if len(ids) == 0:
            continue
        bk, bd = kind[ids], data[ids]
        _p, lo, hi = _pieces(bk, bd, math.inf)
        low, high = lo.min(axis=0), hi.max(axis=0)
        extent = np.maximum(high - low, 0.0)
        max_cells, max_entries = 4 * len(ids) + 1, 8 * len(ids)
        h = max(h_min, math.sqrt(float(extent[0] * extent[1]) / max_cells), float(extent.max()) / max_cells)
        while True:
            pad = MARGIN * h
            low_b = low - pad
            nx = max(1, math.ceil(float(extent[0] + 2 * pad) / h))
            ny = max(1, math.ceil(float(extent[1] + 2 * pad) / h))
            if nx * ny <= max_cells:
                cell, pid = _table(bk, bd, ids, h, low_b, nx, ny)
                if len(pid) <= max_entries or nx * ny == 1:
                    break
            h *= COARSEN
        if used_cells + nx * ny > cells or used_entries + len(pid) > entries:
            raise ValueError(f"the wall grids need more than {cells} cells or {entries} entries "
                             f"(body {b}: {nx * ny} cells, {len(pid)} entries)")
        cnt = np.bincount(cell, minlength=nx * ny)
        starts.append(used_entries + np.cumsum(cnt) - cnt)
        counts.append(cnt)
        lists.append(pid)
        origin[b], size[b] = low_b, h
        dims[b, :2] = nx, ny
        used_cells += nx * ny
        used_entries += len(pid)
    return {"origin": origin, "h": size, "dims": dims.astype(np.int32), "start": _cat(starts).astype(np.int32),
            "count": _cat(counts).astype(np.int32), "ids": _cat(lists).astype(np.int32), "primitives": k}


def _cat(parts: list) -> np.ndarray:
    """The parts joined, or an empty index array when there are none."""
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)
