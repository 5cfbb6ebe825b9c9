"""Boundaries (segments and arcs of every body, at the body's pose) into ``line_key`` by analytic coverage."""
import taichi as ti

from workbench.render.raster.layout import (
    CHUNK, F32, LINE_BODY_BITS, PRIM_SEGMENT, TILE_LINES, TILE_SHIFT, _work_item,
)


@ti.func
def _segment_distance(px: ti.f32, py: ti.f32, ax: ti.f32, ay: ti.f32, bx: ti.f32, by: ti.f32) -> ti.f32:
    ex = bx - ax
    ey = by - ay
    length2 = ex * ex + ey * ey
    along = F32(0.0)
    if length2 > F32(0.0):
        along = ti.min(ti.max(((px - ax) * ex + (py - ay) * ey) / length2, F32(0.0)), F32(1.0))
    qx = ax + along * ex - px
    qy = ay + along * ey - py
    return ti.sqrt(qx * qx + qy * qy)


@ti.func
def _arc_distance(px: ti.f32, py: ti.f32, prim: ti.template(), k: ti.i32) -> ti.f32:
    """Distance to an arc given by centre, radius, unit start/end directions (CCW) and its gap mode.

    gap_mode 0: sweep <= pi (inside iff CCW of start and CW of end); 1: sweep > pi (inside unless in the
    gap, which is then < pi); 2: full circle.
    """
    cx = prim[k, 1]
    cy = prim[k, 2]
    r = prim[k, 3]
    u0x = prim[k, 4]
    u0y = prim[k, 5]
    u1x = prim[k, 6]
    u1y = prim[k, 7]
    mode = ti.cast(prim[k, 8], ti.i32)
    vx = px - cx
    vy = py - cy
    after_start = u0x * vy - u0y * vx >= F32(0.0)
    before_end = vx * u1y - vy * u1x >= F32(0.0)
    on_span = True
    if mode == 0:
        on_span = after_start and before_end
    elif mode == 1:
        on_span = after_start or before_end
    distance = F32(0.0)
    if on_span:
        distance = ti.abs(ti.sqrt(vx * vx + vy * vy) - r)
    else:
        d0x = vx - r * u0x
        d0y = vy - r * u0y
        d1x = vx - r * u1x
        d1y = vy - r * u1y
        distance = ti.sqrt(ti.min(d0x * d0x + d0y * d0y, d1x * d1x + d1y * d1y))
    return distance


@ti.kernel
def rasterise_boundaries(
    piece_prim: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (Q,) primitive of each piece
    piece_ends: ti.types.ndarray(dtype=ti.f32, ndim=2),  # (Q,4) ax ay bx by: the piece's chord, body frame
    piece_pad: ti.types.ndarray(dtype=ti.f32, ndim=1),  # (Q,) how far the piece strays from its chord
    prim: ti.types.ndarray(dtype=ti.f32, ndim=2),  # (K, PRIM_COLUMNS) body frame
    prim_body: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (K,)
    body_pose: ti.types.ndarray(dtype=ti.f32, ndim=2),  # (B,4) cos, sin, tx, ty: world = R p + t
    view: ti.types.ndarray(dtype=ti.f32, ndim=1),  # xmin, ymax, pixels per metre
    half_width: ti.f32,  # pixels
    width: ti.i32,
    height: ti.i32,
    lanes: ti.i32,  # see _work_item
    line_key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (height*width,) row-major
    tiles: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (tiles_y*tiles_x,) gets TILE_LINES where a piece may draw
    tiles_x: ti.i32,
):
    """Long primitives are split into short pieces (on the host) only to bound the pixels visited: each
    piece visits the pixels of a capsule around its chord, row by row. Each pixel's coverage is computed
    against the whole exact primitive, so piece joins are seamless."""
    xmin = view[0]
    ymax = view[1]
    scale = view[2]
    for i in range(CHUNK * lanes):  # pieces interleaved over the threads (see _work_item)
        q = _work_item(i, lanes)
        while q < piece_prim.shape[0]:
            _draw_piece(piece_prim, piece_ends, piece_pad, prim, prim_body, body_pose, xmin, ymax, scale,
                        half_width, width, height, line_key, tiles, tiles_x, q)
            q += CHUNK * lanes


@ti.func
def _draw_piece(piece_prim: ti.template(), piece_ends: ti.template(), piece_pad: ti.template(),
                prim: ti.template(), prim_body: ti.template(), body_pose: ti.template(), xmin: ti.f32,
                ymax: ti.f32, scale: ti.f32, half_width: ti.f32, width: ti.i32, height: ti.i32,
                line_key: ti.template(), tiles: ti.template(), tiles_x: ti.i32, q: ti.i32):
    k = piece_prim[q]
    b = prim_body[k]
    c = body_pose[b, 0]
    s = body_pose[b, 1]
    tx = body_pose[b, 2]
    ty = body_pose[b, 3]
    # the chord's ends in pixels
    ax = (c * piece_ends[q, 0] - s * piece_ends[q, 1] + tx - xmin) * scale
    ay = (ymax - (s * piece_ends[q, 0] + c * piece_ends[q, 1] + ty)) * scale
    ex = (c * piece_ends[q, 2] - s * piece_ends[q, 3] + tx - xmin) * scale - ax
    ey = (ymax - (s * piece_ends[q, 2] + c * piece_ends[q, 3] + ty)) * scale - ay
    reach = piece_pad[q] * scale + half_width + F32(1.0)  # pixels nearer the chord than this may be covered
    row0 = ti.max(ti.cast(ti.floor(ti.min(ay, ay + ey) - reach), ti.i32), 0)
    row1 = ti.min(ti.cast(ti.ceil(ti.max(ay, ay + ey) + reach), ti.i32), height - 1)
    for y in range(row0, row1 + 1):
        # the part of the chord within reach of this row (in y), widened by reach: a box around the capsule
        yc = ti.cast(y, ti.f32) + F32(0.5)
        t0 = F32(0.0)
        t1 = F32(1.0)
        if ti.abs(ey) > F32(1e-6):
            ta = (yc - reach - ay) / ey
            tb = (yc + reach - ay) / ey
            t0 = ti.max(ti.min(ta, tb), F32(0.0))
            t1 = ti.min(ti.max(ta, tb), F32(1.0))
        if t0 <= t1:
            x0 = ti.max(ti.cast(ti.floor(ax + ti.min(t0 * ex, t1 * ex) - reach), ti.i32), 0)
            x1 = ti.min(ti.cast(ti.ceil(ax + ti.max(t0 * ex, t1 * ex) + reach), ti.i32), width - 1)
            for tile_x in range(x0 >> TILE_SHIFT, (x1 >> TILE_SHIFT) + 1):  # none if x0 > x1
                ti.atomic_or(tiles[(y >> TILE_SHIFT) * tiles_x + tile_x], TILE_LINES)
            _piece_row(prim, k, b, c, s, tx, ty, xmin, ymax, scale, half_width, width, line_key, y, x0, x1)


@ti.func
def _piece_row(prim: ti.template(), k: ti.i32, b: ti.i32, c: ti.f32, s: ti.f32, tx: ti.f32, ty: ti.f32,
               xmin: ti.f32, ymax: ti.f32, scale: ti.f32, half_width: ti.f32, width: ti.i32,
               line_key: ti.template(), y: ti.i32, x0: ti.i32, x1: ti.i32):
    """One row of a piece: coverage of pixels x0..x1 by the whole primitive k (at its body's pose)."""
    for x in range(x0, x1 + 1):
        # pixel centre -> world -> body frame (inverse pose)
        pwx = xmin + (ti.cast(x, ti.f32) + F32(0.5)) / scale - tx
        pwy = ymax - (ti.cast(y, ti.f32) + F32(0.5)) / scale - ty
        px = c * pwx + s * pwy
        py = -s * pwx + c * pwy
        distance = F32(0.0)
        if ti.cast(prim[k, 0], ti.i32) == PRIM_SEGMENT:
            distance = _segment_distance(px, py, prim[k, 1], prim[k, 2], prim[k, 3], prim[k, 4])
        else:
            distance = _arc_distance(px, py, prim, k)
        coverage = ti.min(ti.max(half_width + F32(0.5) - distance * scale, F32(0.0)), F32(1.0))
        level = ti.cast(coverage * F32(255.0) + F32(0.5), ti.i32)
        if level > 0:
            ti.atomic_max(line_key[y * width + x], (level << LINE_BODY_BITS) | b)
