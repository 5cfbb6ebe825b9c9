"""Small disks at 1x from precomputed sprites: the analytic rim's keys tabulated per radius and sub-pixel
offset, so drawing a disk is a lookup per pixel."""
import taichi as ti

from workbench.render.raster.disks import _draw_strip_aa, _rim_pixel
from workbench.render.raster.layout import CHUNK, F32, _work_item, ensure_runtime


SPRITE_RADIUS_STEPS = 8  # disk sprites: radii in steps of 1/8 px ...
SPRITE_OFFSETS = 8  # ... and centres at 8 x 8 sub-pixel offsets (moved by at most 1/16 px)
SPRITE_MAX_RADIUS = 8.0  # px; larger disks are mostly solid span and keep the analytic path


class DiskSprites:
    """Precomputed 1x keys of small disks (``rasterise_disk_sprites``): for every radius in steps of
    1/``SPRITE_RADIUS_STEPS`` px up to ``SPRITE_MAX_RADIUS`` and every centre at one of
    ``SPRITE_OFFSETS``^2 sub-pixel offsets, the low bits of the pixel key (inside, fill, coverage) of each
    pixel of a square around the disk, by the same formula as the analytic rim, and each row's covered span.

    Drawing a disk then costs a load, an OR and a max per pixel instead of a square root and two clamps;
    the disk moves by at most half a step (1/16 px) and its radius by at most 1/16 px."""

    def __init__(self, edge_band: float):
        import numpy as np

        steps, offsets = SPRITE_RADIUS_STEPS, SPRITE_OFFSETS
        levels = int(SPRITE_MAX_RADIUS * steps) + 1
        self.half = np.array([int(np.ceil(q / steps + 0.5)) + 1 for q in range(levels)], dtype=np.int32)
        side = 2 * self.half
        per_sprite = np.repeat(side, offsets * offsets)  # sprite (q, fy, fx) is a side x side square
        self.table_base = np.concatenate([[0], np.cumsum(per_sprite * per_sprite)[:-1]]).astype(np.int32)
        self.span_base = np.concatenate([[0], np.cumsum(per_sprite)[:-1]]).astype(np.int32)
        self.table = np.zeros(int(np.sum(per_sprite * per_sprite)), dtype=np.int32)
        ensure_runtime()
        _build_sprites(self.half, self.table_base, float(edge_band), self.table)  # the analytic rim's formula
        spans = []
        for q in range(levels):  # each row's covered columns lo..hi (empty: 1..0), packed lo | hi << 8
            n = int(side[q])
            at = int(self.table_base[q * offsets * offsets])
            covered = self.table[at:at + offsets * offsets * n * n].reshape(-1, n, n) > 0
            lo = np.where(covered.any(axis=2), covered.argmax(axis=2), 1)
            hi = np.where(covered.any(axis=2), n - 1 - covered[..., ::-1].argmax(axis=2), 0)
            spans.append((lo | (hi << 8)).reshape(-1))
        self.span = np.concatenate(spans).astype(np.int32)


@ti.kernel
def _build_sprites(
    half: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (levels,) a sprite of level q is 2 half[q] pixels square
    table_base: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (levels * offsets^2,) where sprite (q, fy, fx) starts
    edge_band: ti.f32,
    table: ti.types.ndarray(dtype=ti.i32, ndim=1),  # out, zeroed: the low key bits (owner 0) of every pixel
):
    """Every sprite's keys by ``_rim_pixel`` itself, so sprites and the analytic path share one formula."""
    for sprite in range(table_base.shape[0]):
        q = sprite // (SPRITE_OFFSETS * SPRITE_OFFSETS)
        fy = (sprite // SPRITE_OFFSETS) % SPRITE_OFFSETS
        fx = sprite % SPRITE_OFFSETS
        r = ti.cast(q, ti.f32) / F32(float(SPRITE_RADIUS_STEPS))
        side = 2 * half[q]
        # the disk's centre, relative to the sprite's centre pixel corner
        cx = (ti.cast(fx, ti.f32) + F32(0.5)) / F32(float(SPRITE_OFFSETS))
        cy = (ti.cast(fy, ti.f32) + F32(0.5)) / F32(float(SPRITE_OFFSETS))
        for j in range(side):
            dy = ti.cast(j - half[q], ti.f32) + F32(0.5) - cy
            for i in range(side):
                dx = ti.cast(i - half[q], ti.f32) + F32(0.5) - cx
                _rim_pixel(table, table_base[sprite] + j * side + i, dx, dy, r, r + F32(0.5), r - edge_band, 0)


@ti.kernel
def rasterise_disk_sprites(
    center: ti.types.ndarray(dtype=ti.f32, ndim=2),  # (P,2) pixels, y down, grouped by strip
    radius: ti.types.ndarray(dtype=ti.f32, ndim=1),  # (P,) pixels
    owner: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (P,) particle index (higher is drawn on top)
    strip_first: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (S,) strip j draws pebbles first[j]..last[j]-1
    strip_last: ti.types.ndarray(dtype=ti.i32, ndim=1),
    strip_rows: ti.i32,
    edge_band: ti.f32,  # must be the one the sprites were built with (for the larger disks)
    width: ti.i32,
    height: ti.i32,
    lanes: ti.i32,
    half: ti.types.ndarray(dtype=ti.i32, ndim=1),  # DiskSprites arrays
    table: ti.types.ndarray(dtype=ti.i32, ndim=1),
    span: ti.types.ndarray(dtype=ti.i32, ndim=1),
    table_base: ti.types.ndarray(dtype=ti.i32, ndim=1),
    span_base: ti.types.ndarray(dtype=ti.i32, ndim=1),
    pixel_key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (height*width,) as rasterise_disks(analytic=True)
):
    """The 1x path of ``rasterise_disks`` with disks up to ``SPRITE_MAX_RADIUS`` drawn from ``DiskSprites``
    (the same strips and max rules; larger disks take the analytic path)."""
    for i in range(CHUNK * lanes):
        strip = _work_item(i, lanes)
        while strip < strip_first.shape[0]:
            row_lo = strip * strip_rows
            row_hi = ti.min(strip * strip_rows + strip_rows, height) - 1
            levels = half.shape[0]
            for p in range(strip_first[strip], strip_last[strip]):
                q = ti.cast(radius[p] * F32(float(SPRITE_RADIUS_STEPS)) + F32(0.5), ti.i32)
                if q >= levels:
                    _draw_strip_aa(center, radius, owner, p, p + 1, row_lo, row_hi, edge_band, width, pixel_key)
                else:
                    cx = center[p, 0]
                    cy = center[p, 1]
                    ix = ti.floor(cx)
                    iy = ti.floor(cy)
                    fx = ti.min(ti.cast((cx - ix) * F32(float(SPRITE_OFFSETS)), ti.i32), SPRITE_OFFSETS - 1)
                    fy = ti.min(ti.cast((cy - iy) * F32(float(SPRITE_OFFSETS)), ti.i32), SPRITE_OFFSETS - 1)
                    sprite = (q * SPRITE_OFFSETS + fy) * SPRITE_OFFSETS + fx
                    h = half[q]
                    side = 2 * h
                    x_org = ti.cast(ix, ti.i32) - h
                    y_org = ti.cast(iy, ti.i32) - h
                    t0 = table_base[sprite]
                    s0 = span_base[sprite]
                    base = (owner[p] + 1) << 8
                    for j in range(ti.max(row_lo - y_org, 0), ti.min(row_hi - y_org, side - 1) + 1):
                        packed = span[s0 + j]
                        lo = ti.max(packed & 0xFF, -x_org)
                        hi = ti.min(packed >> 8, width - 1 - x_org)
                        at = (y_org + j) * width + x_org
                        t = t0 + j * side
                        for c in range(lo, hi + 1):
                            pixel_key[at + c] = ti.max(pixel_key[at + c], base | table[t + c])
            strip += CHUNK * lanes
