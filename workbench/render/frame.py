"""FrameRenderer: a snapshot -> an RGB frame (headless, CPU), via the Taichi rasteriser in workbench.render.raster.

Particles are filled disks with a darker outline band around each particle's pebble union. With
``supersample=1`` (the default) their edges are anti-aliased by analytic coverage at pixel resolution (16
levels; disks up to 8 px in radius come from precomputed sprites, placed and sized to 1/16 px); with
2..8 each pixel averages ``supersample``² samples. Boundaries are exact segments and arcs at their pose,
anti-aliased by analytic coverage; the overlay (title, time, metrics, scale bar, colour bar) is blended on
top. y up in the world is up in the image. The view is fixed at the first frame, so a whole
video shares one scale.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from workbench.render import raster
from workbench.errors import UserError
from workbench.geometry.primitives import Arc, Body, Segment, posed_primitive
from workbench.render.colors import (
    BACKGROUND, FIXED_BODY, MATERIAL_PALETTE, MOVING_BODY, OUTLINE_SHADE, body_color, color_mode, colormap_lut,
    lut_index, nice_ceiling,
)
from workbench.render.overlay import ColorBar, OverlayPainter
from workbench.snapshot import Snapshot

View = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax (metres)
STRIP_ROWS = 32  # sample rows per rasteriser strip (one thread each); half that at 1x
EDGE_BAND_PX = 0.8  # outline band of the 1x path, pixels (the supersampled path: max(1, 0.6 s) samples)
PIECE_PIXELS = 16.0  # boundary pieces are about this long on screen (bounds the pixels each one visits)


def bodies_bounds(bodies: Iterable[Body], time: float = 0.0) -> View | None:
    """World bounds of the bodies' primitives at their pose at ``time`` (arcs sampled); None if empty."""
    xs: list[float] = []
    ys: list[float] = []
    for body in bodies:
        for prim in body.primitives:
            posed = posed_primitive(prim, body.motion, time)
            if isinstance(posed, Segment):
                xs += [posed.a[0], posed.b[0]]
                ys += [posed.a[1], posed.b[1]]
            else:
                n = max(8, int(abs(posed.sweep) / (math.pi / 32)) + 1)
                angles = posed.start + posed.sweep * np.linspace(0.0, 1.0, n + 1)
                xs += list(posed.center[0] + posed.radius * np.cos(angles))
                ys += list(posed.center[1] + posed.radius * np.sin(angles))
    if not xs:
        return None
    return min(xs), min(ys), max(xs), max(ys)


def fit_view(bounds: View, resolution: tuple[int, int], margin: float = 0.06) -> View:
    """Grow ``bounds`` by ``margin`` (fraction of its size) and to the frame's aspect ratio, centred."""
    xmin, ymin, xmax, ymax = bounds
    width, height = resolution
    span_x = max(xmax - xmin, 1e-9)
    span_y = max(ymax - ymin, 1e-9)
    span_x, span_y = span_x * (1 + 2 * margin), span_y * (1 + 2 * margin)
    aspect = width / height
    if span_x / span_y < aspect:
        span_x = span_y * aspect
    else:
        span_y = span_x / aspect
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    return cx - span_x / 2, cy - span_y / 2, cx + span_x / 2, cy + span_y / 2


@dataclass
class BoundaryArrays:
    """Bodies flattened for the rasteriser (body frame), plus their short pieces at one screen scale."""

    prim: np.ndarray  # (K, PRIM_COLUMNS) f32
    prim_body: np.ndarray  # (K,) i32
    piece_prim: np.ndarray  # (Q,) i32
    piece_ends: np.ndarray  # (Q,4) f32: each piece's chord, ax ay bx by
    piece_pad: np.ndarray  # (Q,) f32: how far the piece strays from its chord (0 for segments)
    body_color: np.ndarray  # (B,3) u8


def boundary_arrays(bodies: Sequence[Body], pixels_per_metre: float) -> BoundaryArrays:
    rows: list[list[float]] = []
    owners: list[int] = []
    piece_prim: list[np.ndarray] = []
    piece_ends: list[np.ndarray] = []
    piece_pad: list[np.ndarray] = []
    for b, body in enumerate(bodies):
        for prim in body.primitives:
            k = len(rows)
            if isinstance(prim, Segment):
                rows.append([raster.PRIM_SEGMENT, *prim.a, *prim.b, 0.0, 0.0, 0.0, 0.0])
                n = max(1, math.ceil(prim.length * pixels_per_metre / PIECE_PIXELS))
                t = np.arange(n + 1) / n
                a, e = np.asarray(prim.a), np.asarray(prim.b) - np.asarray(prim.a)
                points = a + t[:, None] * e
                pad = np.zeros(n)
            elif isinstance(prim, Arc):
                start, sweep = (prim.start, prim.sweep) if prim.sweep >= 0 else (prim.end, -prim.sweep)
                mode = 2 if prim.is_full_circle else (1 if sweep > math.pi else 0)
                rows.append([raster.PRIM_ARC, *prim.center, prim.radius, math.cos(start), math.sin(start),
                             math.cos(start + sweep), math.sin(start + sweep), float(mode)])
                n = max(1, math.ceil(prim.length * pixels_per_metre / PIECE_PIXELS))
                step = sweep / n
                angle = start + np.arange(n + 1) * step
                points = np.asarray(prim.center) + prim.radius * np.column_stack([np.cos(angle), np.sin(angle)])
                # a sub-arc of at most a half turn lies within its sagitta of its chord; a longer one (a short
                # arc drawn as one piece) within its diameter
                sag = prim.radius * (1.0 - math.cos(step / 2)) if step <= math.pi else 2.0 * prim.radius
                pad = np.full(n, sag)
            else:
                raise UserError(f"body {body.name!r}: unknown primitive {prim!r}; use Segment or Arc")
            owners.append(b)
            piece_prim.append(np.full(len(pad), k, dtype=np.int32))
            piece_ends.append(np.column_stack([points[:-1], points[1:]]))
            piece_pad.append(pad)
    colors = [body_color(body) for body in bodies] or [(0, 0, 0)]
    if rows:
        return BoundaryArrays(
            np.asarray(rows, dtype=np.float32), np.asarray(owners, dtype=np.int32),
            np.concatenate(piece_prim), np.concatenate(piece_ends).astype(np.float32),
            np.concatenate(piece_pad).astype(np.float32), np.asarray(colors, dtype=np.uint8),
        )
    return BoundaryArrays(
        np.zeros((0, raster.PRIM_COLUMNS), np.float32), np.zeros(0, np.int32), np.zeros(0, np.int32),
        np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.asarray(colors, dtype=np.uint8),
    )


def pack_rgb(colors: np.ndarray) -> np.ndarray:
    """(n,3) uint8 -> (n,) uint32 0x00BBGGRR, the rasteriser's colour format (never empty)."""
    colors = np.asarray(colors, dtype=np.uint32).reshape(-1, 3)
    if colors.shape[0] == 0:
        return np.zeros(1, dtype=np.uint32)
    return colors[:, 0] | (colors[:, 1] << 8) | (colors[:, 2] << 16)


def sample_key_colors(particle_colors: np.ndarray) -> np.ndarray:
    """Colour of every sample key (see workbench.render.raster): 0/1 background, 2p+2 outline and 2p+3 fill of
    particle p, with R, G, B in 16-bit lanes of a u64 so the resolve kernel averages with integer adds."""
    fills = np.asarray(particle_colors, dtype=np.uint64).reshape(-1, 3)
    outlines = np.round(fills.astype(np.float64) * OUTLINE_SHADE).astype(np.uint64)
    table = np.empty((2 * fills.shape[0] + 2, 3), dtype=np.uint64)
    table[0:2] = np.asarray(BACKGROUND, dtype=np.uint64)
    table[2::2] = outlines
    table[3::2] = fills
    return table[:, 0] | (table[:, 1] << np.uint64(16)) | (table[:, 2] << np.uint64(32))


def owner_entries(palette: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 1x path's colours: each particle's palette entry at [particle + 1], and the palette's mix table
    (``raster.build_mix_table``: outline-to-fill mixes over the background, with their luma)."""
    if index.shape[0] > raster.AA_MAX_PARTICLES:
        raise UserError(f"{index.shape[0]} particles: the 1x renderer keys at most {raster.AA_MAX_PARTICLES}; "
                        "render with supersample=2")
    entry = np.zeros(index.shape[0] + 1, dtype=np.int32)
    entry[1:] = index
    return entry, _mix_table(palette)


_MIX: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _mix_table(palette: np.ndarray) -> np.ndarray:
    """The mix table of a palette (cached: palettes are module-level tables)."""
    cached = _MIX.get(id(palette))
    if cached is None or cached[0] is not palette:
        colors = np.asarray(palette, dtype=np.float64).reshape(-1, 3)
        outline = np.round(colors * OUTLINE_SHADE).astype(np.uint8)
        table = np.empty(colors.shape[0] * 256, dtype=np.uint32)
        raster.build_mix_table(pack_rgb(colors.astype(np.uint8)), pack_rgb(outline),
                               int(pack_rgb(np.asarray(BACKGROUND, dtype=np.uint8))[0]), table)
        cached = (palette, table)
        if len(_MIX) >= 64:
            _MIX.clear()
        _MIX[id(palette)] = cached
    return cached[1]


def body_poses(bodies: Sequence[Body], time: float) -> np.ndarray:
    """(B,4) cos, sin, tx, ty with world = R p + t, the same pose as ``posed_primitive`` at ``time``."""
    poses = np.zeros((max(len(bodies), 1), 4), dtype=np.float32)
    poses[:, 0] = 1.0
    for b, body in enumerate(bodies):
        theta = body.motion.angle(time)
        tx, ty = body.motion.transform((0.0, 0.0), time)
        poses[b] = (math.cos(theta), math.sin(theta), tx, ty)
    return poses


def _bodies_key(bodies: Sequence[Body]) -> tuple:
    return tuple((b.name, tuple(b.primitives), b.motion.is_fixed, b.color) for b in bodies)


@functools.lru_cache(maxsize=1)
def disk_sprites() -> raster.DiskSprites:
    """The 1x path's disk sprites (built once per process, 10-50 ms, 2.7 MB)."""
    return raster.DiskSprites(EDGE_BAND_PX)


class FrameRenderer:
    """Renders snapshots to (H, W, 3) uint8 frames at a fixed resolution and view."""

    def __init__(
        self,
        resolution: tuple[int, int] = (1280, 720),
        view: View | None = None,
        color_by: str = "material",
        supersample: int = 1,
        title: str = "",
        color_range: tuple[float, float] | None = None,
        material_names: Sequence[str] | None = None,
        line_width: float = 2.5,
    ):
        width, height = int(resolution[0]), int(resolution[1])
        if width < 16 or height < 16:
            raise UserError(f"render.resolution = {resolution}: use at least 16 x 16 pixels, e.g. (1280, 720)")
        if not 1 <= int(supersample) <= 8:
            raise UserError(f"render.supersample = {supersample}: use an integer from 1 to 8 (1, analytic edges, "
                            "is the fast default)")
        if line_width < 1.0:
            raise UserError(f"render.line_width = {line_width}: boundaries need at least 1 px, e.g. 2.5")
        self.resolution = (width, height)
        self.mode = color_mode(color_by)
        self.color_by = color_by
        self.supersample = int(supersample)
        self.title = title
        self.color_range = color_range
        self.material_names = list(material_names) if material_names else None
        self.line_width = float(line_width)
        self.view: View | None = None if view is None else fit_view(view, self.resolution, margin=0.0)
        self._auto_high = 0.0
        self._boundary_cache: dict[tuple, BoundaryArrays] = {}
        self._overlay = OverlayPainter(self.resolution, title)
        raster.ensure_runtime()
        s = self.supersample
        self._sample_key = np.zeros(height * s * width * s, dtype=np.int32)
        self._line_key = np.zeros(height * width, dtype=np.int32)
        self._no_yuv = np.zeros(1, dtype=np.uint8)

    @property
    def writes_yuv420(self) -> bool:
        """True if ``render(snapshot, yuv420=buffer)`` works: 1x rendering at an even width and height."""
        return self.supersample == 1 and self.resolution[0] % 2 == 0 and self.resolution[1] % 2 == 0

    @property
    def pixels_per_metre(self) -> float:
        if self.view is None:
            raise UserError("the renderer has no view yet: pass view=(xmin, ymin, xmax, ymax) or render a frame")
        return self.resolution[0] / (self.view[2] - self.view[0])

    def set_view_from(self, bodies: Sequence[Body], time: float = 0.0) -> View:
        """Fix the view to the bodies' bounds (with a margin); used automatically on the first frame."""
        bounds = bodies_bounds(bodies, time)
        if bounds is None:
            raise UserError("cannot choose a view: the snapshot has no bodies; pass view=(xmin, ymin, xmax, ymax)")
        self.view = fit_view(bounds, self.resolution)
        return self.view

    def world_to_pixel(self, x: float, y: float) -> tuple[float, float]:
        """Pixel coordinates (column, row; continuous, pixel centres at +0.5) of a world point."""
        xmin, _, _, ymax = self.view  # type: ignore[misc]
        scale = self.pixels_per_metre
        return (x - xmin) * scale, (ymax - y) * scale

    # ------------------------------------------------------------------ colours
    def legend_entries(self, snapshot: Snapshot) -> tuple[tuple[str, tuple[int, int, int]], ...]:
        """(label, colour) of what the frame draws: the seed materials of the live particles in their palette
        colours (coloured by material only), then the bodies in their drawn colours, default-coloured bodies
        grouped as fixed walls and moving bodies."""
        entries: list[tuple[str, tuple[int, int, int]]] = []
        if self.mode.name == "material" and self.material_names:
            alive = np.asarray(snapshot.alive, dtype=bool)
            used = np.unique(np.asarray(snapshot.particle_material, dtype=np.intp)[alive])
            for m in used:
                name = self.material_names[m] if m < len(self.material_names) else f"material {m}"
                entries.append((name, tuple(int(c) for c in MATERIAL_PALETTE[m % len(MATERIAL_PALETTE)])))
        groups: dict[tuple[int, int, int], list[str]] = {}
        for body in snapshot.bodies:
            groups.setdefault(body_color(body), []).append(body.name)
        for colour, names in groups.items():
            if colour in (FIXED_BODY, MOVING_BODY) and len(names) > 1:
                label = f"{'fixed walls' if colour == FIXED_BODY else 'moving'} ({', '.join(names)})"
            else:
                label = ", ".join(names)
            entries.append((label, colour))
        return tuple(entries)

    def particle_colors(self, snapshot: Snapshot) -> tuple[np.ndarray, ColorBar | None]:
        """(n,3) uint8 colour of every particle, and the colour bar (None when coloured by material)."""
        palette, index, bar = self.particle_palette(snapshot)
        return palette[index], bar

    def particle_palette(self, snapshot: Snapshot) -> tuple[np.ndarray, np.ndarray, ColorBar | None]:
        """(K,3) uint8 palette, each particle's (n,) index into it, and the colour bar."""
        if self.mode.name == "material":
            material = np.asarray(snapshot.particle_material, dtype=np.intp)
            return MATERIAL_PALETTE, material % len(MATERIAL_PALETTE), None
        if self.mode.name == "speed":
            values = np.hypot(snapshot.particle_velocity[:, 0], snapshot.particle_velocity[:, 1])
        else:
            values = np.asarray(snapshot.particle_peak_force, dtype=np.float64)
        if self.color_range is not None:
            low, high = self.color_range
        else:
            # grows only, to round values, so colours mean the same thing across a video
            live = values[np.asarray(snapshot.alive, dtype=bool)] if values.size else values
            if live.size:
                self._auto_high = max(self._auto_high, nice_ceiling(float(np.max(live))))
            low, high = 0.0, self._auto_high or 1.0
        lut = colormap_lut(self.mode.colormap)
        return lut, lut_index(values, low, high), ColorBar(self.mode.label, self.mode.unit, low, high, lut)

    # ------------------------------------------------------------------ frame
    def _boundaries(self, bodies: Sequence[Body]) -> BoundaryArrays:
        key = (_bodies_key(bodies), self.pixels_per_metre)
        arrays = self._boundary_cache.get(key)
        if arrays is None:
            if len(self._boundary_cache) >= 16:
                self._boundary_cache.clear()
            arrays = self._boundary_cache[key] = boundary_arrays(bodies, self.pixels_per_metre)
        return arrays

    def render(self, snapshot: Snapshot, yuv420: np.ndarray | None = None) -> np.ndarray:
        """The frame of ``snapshot`` as an (H, W, 3) uint8 array (a new array each call).

        ``yuv420``: a (W*H*3/2,) uint8 buffer that also receives the frame as yuv420p in the same pass (the
        video writer's input; 1x rendering and even sizes only, see ``writes_yuv420``)."""
        if yuv420 is not None and not self.writes_yuv420:
            raise UserError(f"this renderer ({self.resolution[0]}x{self.resolution[1]}, supersample "
                            f"{self.supersample}) cannot write yuv420p itself; convert its RGB frames instead")
        if self.view is None:
            self.set_view_from(snapshot.bodies, snapshot.time)
        xmin, _, _, ymax = self.view  # type: ignore[misc]
        scale = self.pixels_per_metre
        s = self.supersample
        palette, color_index, color_bar = self.particle_palette(snapshot)
        self._overlay.ensure_static(scale, color_bar, self.legend_entries(snapshot) if self.material_names else None)
        self._overlay.update_dynamic(snapshot.time, snapshot.metrics)

        self._rasterise_pebbles(snapshot)

        tiles = self._overlay.tiles(raster.TILE_SHIFT)
        tiles_x = tiles.shape[1]
        tiles = tiles.reshape(-1)
        walls = self._boundaries(snapshot.bodies)
        if walls.piece_prim.size:
            view = np.asarray([xmin, ymax, scale], dtype=np.float32)
            raster.rasterise_boundaries(
                walls.piece_prim, walls.piece_ends, walls.piece_pad, walls.prim, walls.prim_body,
                body_poses(snapshot.bodies, snapshot.time), view, 0.5 * self.line_width,
                self.resolution[0], self.resolution[1], raster.lanes(), self._line_key, tiles, tiles_x,
            )
        width, height = self.resolution
        image = np.empty((height, width, 3), dtype=np.uint8)
        overlay = self._overlay.layer.reshape(-1).view(np.uint32)
        if s == 1:
            entry, mix = owner_entries(palette, color_index)
            want_yuv = yuv420 is not None
            raster.resolve_aa(self._sample_key, self._line_key, entry, mix, pack_rgb(walls.body_color), overlay,
                              width, height, raster.lanes(), image.reshape(-1), int(want_yuv),
                              yuv420 if want_yuv else self._no_yuv, tiles, tiles_x)
        else:
            raster.resolve(self._sample_key, self._line_key, sample_key_colors(palette[color_index]),
                           pack_rgb(walls.body_color), overlay, width, height, s, raster.lanes(),
                           image.reshape(-1))
        return image

    def _rasterise_pebbles(self, snapshot: Snapshot) -> None:
        live = snapshot.live_pebbles()
        if not live.size:
            return
        xmin, _, _, ymax = self.view  # type: ignore[misc]
        s = self.supersample
        to_samples = self.pixels_per_metre * s
        rows = self.resolution[1] * s
        strip_rows = STRIP_ROWS if s > 1 else STRIP_ROWS // 2
        strips = -(-rows // strip_rows)
        radius = np.asarray(snapshot.pebble_radius, dtype=np.float64)
        min_radius = 0.5 * s  # tiny seeds stay visible
        reach = max(float(radius.max()) * to_samples, min_radius) + 1.0
        span = int(math.ceil(2.0 * reach / strip_rows)) + 1  # strips a pebble can reach
        n = live.size
        center = np.empty((n, 2), dtype=np.float32)
        sorted_radius = np.empty(n, dtype=np.float32)
        owner = np.empty(n, dtype=np.int32)
        first = np.empty(strips, dtype=np.int32)
        last = np.empty(strips, dtype=np.int32)
        raster.bucket_pebbles(
            live.astype(np.int32), np.ascontiguousarray(snapshot.pebble_position, dtype=np.float64), radius,
            np.ascontiguousarray(snapshot.pebble_owner, dtype=np.int32), xmin, ymax, to_samples, min_radius,
            strip_rows, span, np.empty(strips + 1, dtype=np.int32), center, sorted_radius, owner, first, last,
        )
        if s == 1:
            sprites = disk_sprites()
            raster.rasterise_disk_sprites(center, sorted_radius, owner, first, last, strip_rows, EDGE_BAND_PX,
                                          self.resolution[0], rows, raster.lanes(), sprites.half, sprites.table,
                                          sprites.span, sprites.table_base, sprites.span_base, self._sample_key)
        else:
            raster.rasterise_disks(center, sorted_radius, owner, first, last, strip_rows, max(1.0, 0.6 * s),
                                   self.resolution[0] * s, rows, raster.lanes(), self._sample_key, False)
