"""RGB -> yuv420p (BT.601, limited range), the encoder's input format."""
import taichi as ti

from workbench.render.raster.layout import CHUNK, _work_item


@ti.func
def _luma(r: ti.i32, g: ti.i32, b: ti.i32) -> ti.i32:
    return (66 * r + 129 * g + 25 * b + 128 + 4096) >> 8


@ti.func
def _chroma(four_pixel_sum: ti.i32) -> ti.i32:
    return ti.min(ti.max((four_pixel_sum + 512 + 131072) >> 10, 0), 255)


@ti.kernel
def rgb_to_yuv420(
    image: ti.types.ndarray(dtype=ti.u8, ndim=1),  # (H*W*3,) RGB, even width and height
    width: ti.i32,
    height: ti.i32,
    lanes: ti.i32,  # see _work_item
    out: ti.types.ndarray(dtype=ti.u8, ndim=1),  # (H*W*3/2,) planar Y, then U and V at half resolution
):
    """RGB -> yuv420p (BT.601, limited range: what ffmpeg assumes for untagged H.264), chroma averaged over
    each 2x2 block. Done here, in parallel, so the encoder skips its own single-threaded conversion."""
    half_w = width // 2
    u_base = width * height
    v_base = u_base + half_w * (height // 2)
    for i in range(CHUNK * lanes):  # pairs of rows in parallel, interleaved over the threads
        by = _work_item(i, lanes)
        while by < height // 2:
            _yuv_row_pair(image, width, half_w, u_base, v_base, out, by)
            by += CHUNK * lanes


@ti.func
def _yuv_row_pair(image: ti.template(), width: ti.i32, half_w: ti.i32, u_base: ti.i32, v_base: ti.i32,
                  out: ti.template(), by: ti.i32):
    for dy in ti.static(range(2)):
        for x in range(width):
            pixel = (2 * by + dy) * width + x
            out[pixel] = ti.cast(_luma(ti.cast(image[3 * pixel], ti.i32), ti.cast(image[3 * pixel + 1], ti.i32),
                                       ti.cast(image[3 * pixel + 2], ti.i32)), ti.u8)
    _chroma_row_pair(image, width, half_w, u_base, v_base, out, by)


@ti.func
def _chroma_row_pair(image: ti.template(), width: ti.i32, half_w: ti.i32, u_base: ti.i32, v_base: ti.i32,
                     out: ti.template(), by: ti.i32):
    """U and V of one pair of rows: each averages a 2x2 block of the RGB image."""
    for bx in range(half_w):
        su = 0
        sv = 0
        for dy in ti.static(range(2)):
            for dx in ti.static(range(2)):
                pixel = (2 * by + dy) * width + 2 * bx + dx
                r = ti.cast(image[3 * pixel], ti.i32)
                g = ti.cast(image[3 * pixel + 1], ti.i32)
                b = ti.cast(image[3 * pixel + 2], ti.i32)
                su += -38 * r - 74 * g + 112 * b
                sv += 112 * r - 94 * g - 18 * b
        chroma = by * half_w + bx
        out[u_base + chroma] = ti.cast(_chroma(su), ti.u8)
        out[v_base + chroma] = ti.cast(_chroma(sv), ti.u8)
