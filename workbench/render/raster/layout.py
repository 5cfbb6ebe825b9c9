"""What the rasteriser's kernels share: the bit layout of the key buffers, the boundary primitive table, the
overlay tiles, the packed colour format, and how a parallel loop is split over the CPU threads."""
import taichi as ti

from kernels.runtime import ensure_init, is_initialised, thread_count

LINE_BODY_BITS = 20
LINE_BODY_MASK = (1 << LINE_BODY_BITS) - 1
PRIM_SEGMENT = 0
PRIM_ARC = 1
PRIM_COLUMNS = 9  # kind, then segment: ax ay bx by | arc: cx cy r u0x u0y u1x u1y gap_mode
AA_OWNER_BITS = 22  # pixel_key holds particle + 1 in bits 8..29
AA_OWNER_MASK = (1 << AA_OWNER_BITS) - 1
AA_MAX_PARTICLES = AA_OWNER_MASK - 1
AA_INSIDE = 1 << 30
TILE_SHIFT = 4  # tiles of 16 x 16 pixels flag where the overlay (bit 0) and boundaries (bit 1) are
TILE_OVERLAY = 1
TILE_LINES = 2
F32 = ti.f32  # literals in kernels: F32(0.5), not 0.5, which is f64 under default_fp=f64 and would turn
# every f32 pixel operation into f32 <-> f64 conversions
RGB = ti.types.vector(3, ti.f32)  # colours inside kernels (f32 whatever the default precision)


CHUNK = 512  # Taichi's CPU backend hands a parallel loop to its threads in chunks of (at least) 512 iterations


def ensure_runtime() -> None:
    """Use the process-wide Taichi runtime, starting it (CPU) only if nobody has yet."""
    if not is_initialised():
        ensure_init()


def lanes() -> int:
    """Threads that share the rasteriser's interleaved loops (see ``_work_item``)."""
    return thread_count()


@ti.func
def _work_item(i: ti.i32, lanes: ti.i32) -> ti.i32:
    """Item handled first by iteration i of ``range(CHUNK * lanes)`` (later ones: + CHUNK * lanes).

    Taichi's CPU backend gives each thread contiguous chunks of 512 iterations, so a loop over 45 strips (or
    700 image rows) would run on one thread (or split 512 : 188). Interleaving the items over the chunks
    (chunk c takes items c, c + lanes, c + 2 lanes, ...) hands every thread the same share of every part of
    the image. On a GPU it is just a loop with a few idle iterations."""
    return (i % CHUNK) * lanes + i // CHUNK


@ti.func
def _unpack_rgb(packed: ti.u32) -> RGB:
    """0x..BBGGRR -> (r, g, b) as f32; the top byte (alpha or luma) is ignored."""
    return ti.Vector(
        [ti.cast(packed & 0xFF, ti.f32), ti.cast((packed >> 8) & 0xFF, ti.f32),
         ti.cast((packed >> 16) & 0xFF, ti.f32)], dt=ti.f32,
    )
