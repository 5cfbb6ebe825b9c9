"""Taichi rasteriser for frames: disks into an id buffer (analytic edge coverage at 1x, or supersampled),
boundaries by analytic coverage, a resolve to RGB, and RGB -> yuv420p for the video encoder.

The rasteriser draws; it holds no DEM. It shares the process's one Taichi runtime with the engine
(``kernels.runtime``), which is why it imports that module and nothing else from ``kernels``.

Everything a frame depends on (disk positions and colours, boundary primitives, body poses, image size) is
passed as ndarray data, so a new scene or resolution never recompiles a kernel.

Buffers are flat row-major 1-D arrays (cheaper to index than 2-D ndarrays on CPU); they are owned by the
caller and reused between frames, and every kernel here leaves them cleared:
- ``sample_key`` (H*s * W*s,) int32: per sub-pixel sample, ``2*(particle+1) + interior``; the max makes the
  highest particle index win at overlaps (deterministic) and, within one particle, interior beats the
  edge band, so a clump's outline is the outline of its pebble union.
- ``pixel_key`` (H * W,) int32, the 1x path: ``inside << 30 | (particle+1) << 8 | fill_4bit << 4 |
  coverage_4bit`` per pixel, from the analytic distance of the pixel centre to each disk's edge. The max
  keeps the semantics of ``sample_key``: a disk covering the pixel centre beats a fringe, the highest particle
  wins, and within one particle the interior beats the outline band (so clumps keep their union outline).
- ``line_key`` (H * W,) int32: ``coverage_8bit << 20 | body``; the most-covering boundary wins a pixel.

Modules: ``layout`` (key bits, primitive columns, tiles, thread split), ``disks`` (strips of disks),
``sprites`` (small disks at 1x from tables), ``boundaries`` (segments and arcs), ``resolve`` (keys -> RGB,
optionally yuv420p in the same pass), ``yuv`` (RGB -> yuv420p).
"""
from workbench.render.raster.boundaries import rasterise_boundaries
from workbench.render.raster.disks import bucket_pebbles, rasterise_disks
from workbench.render.raster.layout import (
    AA_INSIDE, AA_MAX_PARTICLES, AA_OWNER_BITS, AA_OWNER_MASK, CHUNK, LINE_BODY_BITS, LINE_BODY_MASK, PRIM_ARC,
    PRIM_COLUMNS, PRIM_SEGMENT, TILE_LINES, TILE_OVERLAY, TILE_SHIFT, ensure_runtime, lanes,
)
from workbench.render.raster.resolve import build_mix_table, resolve, resolve_aa
from workbench.render.raster.sprites import (
    SPRITE_MAX_RADIUS, SPRITE_OFFSETS, SPRITE_RADIUS_STEPS, DiskSprites, rasterise_disk_sprites,
)
from workbench.render.raster.yuv import rgb_to_yuv420

__all__ = [
    "AA_INSIDE", "AA_MAX_PARTICLES", "AA_OWNER_BITS", "AA_OWNER_MASK", "CHUNK", "LINE_BODY_BITS", "LINE_BODY_MASK",
    "PRIM_ARC", "PRIM_COLUMNS", "PRIM_SEGMENT", "SPRITE_MAX_RADIUS", "SPRITE_OFFSETS", "SPRITE_RADIUS_STEPS",
    "TILE_LINES", "TILE_OVERLAY", "TILE_SHIFT", "DiskSprites", "bucket_pebbles", "build_mix_table",
    "ensure_runtime", "lanes", "rasterise_boundaries", "rasterise_disk_sprites", "rasterise_disks", "resolve",
    "resolve_aa", "rgb_to_yuv420",
]
