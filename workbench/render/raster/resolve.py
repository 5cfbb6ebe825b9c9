"""Key buffers -> the RGB frame: particle colours (averaged samples, or the 1x mix table), then boundaries
and the overlay blended on top; the 1x resolve can write the frame as yuv420p in the same pass."""
import taichi as ti

from workbench.render.raster.layout import (
    AA_OWNER_MASK, CHUNK, F32, LINE_BODY_BITS, LINE_BODY_MASK, RGB, TILE_LINES, TILE_OVERLAY, TILE_SHIFT, _unpack_rgb,
    _work_item,
)
from workbench.render.raster.yuv import _chroma_row_pair, _luma


@ti.kernel
def resolve(
    sample_key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (H*s * W*s,) row-major
    line_key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (H*W,)
    key_color: ti.types.ndarray(dtype=ti.u64, ndim=1),  # colour of each sample key, channels in 16-bit lanes
    body_color: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (B,) packed 0x00BBGGRR
    overlay: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (H*W,) premultiplied RGBA packed 0xAABBGGRR
    width: ti.i32,
    height: ti.i32,
    supersample: ti.template(),
    lanes: ti.i32,  # see _work_item
    image: ti.types.ndarray(dtype=ti.u8, ndim=1),  # (H*W*3,) RGB output
):
    """Average each pixel's samples, blend boundaries and the overlay, write RGB; clears both key buffers.

    Memory-bound, so: flat buffers, a compile-time sample count (one compilation per supersample factor,
    never per scene or size), and a colour per sample *key* (background, outline, fill) with the three
    channels in 16-bit lanes of a u64, so averaging the samples is s*s integer adds and no branches.
    """
    sample_row = width * supersample
    for i in range(CHUNK * lanes):  # rows in parallel, interleaved over the threads (see _work_item)
        y = _work_item(i, lanes)
        while y < height:
            _resolve_row(sample_key, line_key, key_color, body_color, overlay, width, supersample, sample_row,
                         image, y)
            y += CHUNK * lanes


@ti.func
def _resolve_row(sample_key: ti.template(), line_key: ti.template(), key_color: ti.template(),
                 body_color: ti.template(), overlay: ti.template(), width: ti.i32, supersample: ti.template(),
                 sample_row: ti.i32, image: ti.template(), y: ti.i32):
    for x in range(width):
        acc = ti.u64(0)
        for sy in ti.static(range(supersample)):
            for sx in ti.static(range(supersample)):
                at = (y * supersample + sy) * sample_row + x * supersample + sx
                key = sample_key[at]
                acc += key_color[key]
                if key != 0:
                    sample_key[at] = 0
        count = supersample * supersample
        rgb = ti.Vector(
            [ti.cast(acc & 0xFFFF, ti.f32), ti.cast((acc >> 16) & 0xFFFF, ti.f32),
             ti.cast((acc >> 32) & 0xFFFF, ti.f32)], dt=ti.f32,
        ) * (F32(1.0) / count)
        pixel = y * width + x
        _write_rgb(image, pixel, _composite(rgb, pixel, TILE_LINES | TILE_OVERLAY, line_key, body_color, overlay))


@ti.func
def _composite(particles: RGB, pixel: ti.i32, flags: ti.i32, line_key: ti.template(), body_color: ti.template(),
               overlay: ti.template()) -> ti.u32:
    """Blend the boundaries and the overlay over a pixel's particle colour; packed RGB. Clears its line key.
    ``flags`` (TILE_LINES | TILE_OVERLAY) says which of the two buffers can be non-zero here."""
    rgb = particles
    lk = 0
    if flags & TILE_LINES:
        lk = line_key[pixel]
    if lk != 0:
        line_key[pixel] = 0
        coverage = ti.cast(lk >> LINE_BODY_BITS, ti.f32) * F32(1.0 / 255.0)
        wall = _unpack_rgb(body_color[lk & LINE_BODY_MASK])
        rgb = rgb * (F32(1.0) - coverage) + wall * coverage
    layer = ti.u32(0)
    if flags & TILE_OVERLAY:
        layer = overlay[pixel]
    if layer != 0:
        alpha = ti.cast(layer >> 24, ti.f32) * F32(1.0 / 255.0)
        rgb = rgb * (F32(1.0) - alpha) + _unpack_rgb(layer)
    packed = ti.u32(0)
    for ch in ti.static(range(3)):
        packed |= ti.cast(ti.min(rgb[ch] + F32(0.5), F32(255.0)), ti.u32) << (8 * ch)
    return packed


@ti.func
def _write_rgb(image: ti.template(), pixel: ti.i32, packed: ti.u32):
    for ch in ti.static(range(3)):
        image[pixel * 3 + ch] = ti.cast((packed >> (8 * ch)) & 0xFF, ti.u8)


@ti.kernel
def build_mix_table(
    fill_color: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (K,) palette, packed 0x00BBGGRR
    outline_color: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (K,)
    background: ti.u32,
    table: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (K*256,) out
):
    """The 1x colour of every (palette entry k, low key byte fill << 4 | coverage): the outline-to-fill mix
    blended over the background by the coverage, packed 0xYYBBGGRR with the pixel's luma (BT.601, as
    ``rgb_to_yuv420``) in the top byte. The resolve then costs one lookup per particle pixel."""
    bg = _unpack_rgb(background)
    for e in range(table.shape[0]):
        k = e >> 8
        fill = ti.cast((e >> 4) & 15, ti.f32) * F32(1.0 / 15.0)
        cover = ti.cast(e & 15, ti.f32) * F32(1.0 / 15.0)
        outline = _unpack_rgb(outline_color[k])
        color = outline + (_unpack_rgb(fill_color[k]) - outline) * fill
        rgb = bg + (color - bg) * cover
        packed = ti.u32(0)
        for ch in ti.static(range(3)):
            packed |= ti.cast(ti.min(rgb[ch] + F32(0.5), F32(255.0)), ti.u32) << (8 * ch)
        luma = _luma(ti.cast(packed & 0xFF, ti.i32), ti.cast((packed >> 8) & 0xFF, ti.i32),
                     ti.cast((packed >> 16) & 0xFF, ti.i32))
        table[e] = packed | (ti.cast(luma, ti.u32) << 24)


@ti.kernel
def resolve_aa(
    pixel_key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (H*W,) from rasterise_disks(..., analytic=True)
    line_key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (H*W,)
    owner_entry: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (P+1,) palette entry of particle p at [p + 1]
    mix: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (K*256,) from build_mix_table; [0] is the background
    body_color: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (B,) packed 0x00BBGGRR
    overlay: ti.types.ndarray(dtype=ti.u32, ndim=1),  # (H*W,) premultiplied RGBA packed 0xAABBGGRR
    width: ti.i32,
    height: ti.i32,
    lanes: ti.i32,  # see _work_item
    image: ti.types.ndarray(dtype=ti.u8, ndim=1),  # (H*W*3,) RGB output
    want_yuv: ti.i32,  # 1: also write ``yuv`` (width and height even)
    yuv: ti.types.ndarray(dtype=ti.u8, ndim=1),  # (H*W*3/2,) yuv420p output, as rgb_to_yuv420 would make it
    tiles: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (tiles_y*tiles_x,) TILE_* flags: the other pixels skip
    tiles_x: ti.i32,  # the line and overlay buffers (memory traffic is most of this kernel's time)
):
    """The 1x resolve: a pixel is its particle's outline-to-fill mix, blended over the background by the
    particle's coverage (looked up in the ``mix`` table); then boundaries and overlay. Clears both key
    buffers.

    Works on pairs of rows so that, for a video, the same pass also writes the frame as yuv420p
    (bit-identical to ``rgb_to_yuv420`` of the RGB image): luma per pixel as it is resolved, chroma from
    the pair's two RGB rows while they are still in cache; the encoder's input costs no second pass."""
    half_w = width // 2
    u_base = width * height
    v_base = u_base + half_w * (height // 2)
    for i in range(CHUNK * lanes):  # pairs of rows in parallel, interleaved over the threads (see _work_item)
        by = _work_item(i, lanes)
        while by < (height + 1) // 2:
            for dy in ti.static(range(2)):
                y = 2 * by + dy
                if y < height:
                    tile_row = (y >> TILE_SHIFT) * tiles_x
                    for x in range(width):
                        pixel = y * width + x
                        packed = _aa_pixel(pixel_key, line_key, owner_entry, mix, body_color, overlay, pixel,
                                           tiles[tile_row + (x >> TILE_SHIFT)])
                        _write_rgb(image, pixel, packed)
                        if want_yuv:
                            yuv[pixel] = ti.cast(packed >> 24, ti.u8)
            if want_yuv:  # chroma of the pair, from the two RGB rows just written (still in cache)
                _chroma_row_pair(image, width, half_w, u_base, v_base, yuv, by)
            by += CHUNK * lanes


@ti.func
def _aa_pixel(pixel_key: ti.template(), line_key: ti.template(), owner_entry: ti.template(), mix: ti.template(),
              body_color: ti.template(), overlay: ti.template(), pixel: ti.i32, flags: ti.i32) -> ti.u32:
    """Packed 0xYYBBGGRR of one pixel (Y: its luma); clears its key. mix[0] (coverage 0) is the background."""
    key = pixel_key[pixel]
    packed = mix[0]
    if key != 0:
        pixel_key[pixel] = 0
        packed = mix[(owner_entry[(key >> 8) & AA_OWNER_MASK] << 8) | (key & 0xFF)]
    if flags != 0:  # a wall or the overlay may lie on top (most pixels do not: the table's colour is final)
        packed = _composite(_unpack_rgb(packed), pixel, flags, line_key, body_color, overlay)
        packed |= ti.cast(_luma(ti.cast(packed & 0xFF, ti.i32), ti.cast((packed >> 8) & 0xFF, ti.i32),
                                ti.cast((packed >> 16) & 0xFF, ti.i32)), ti.u32) << 24
    return packed
