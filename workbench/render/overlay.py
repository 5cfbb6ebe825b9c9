"""Text and guides drawn over a frame: title, simulated time, live metrics, scale bar, colour bar, legend.

The overlay is a premultiplied RGBA layer at frame resolution. The parts that stay fixed for a video (title,
scale bar, colour bar, legend) are painted once with PIL; the time and the metrics are small patches repainted
each frame into their own boxes, so a frame costs a few small PIL calls, not a full-size redraw.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from workbench.render.colors import TEXT
from workbench.units import format_quantity

PANEL = (255, 255, 255, 200)  # backing behind text so it stays legible over particles
ALERT = (200, 20, 20)  # ink of alert lines (a stalled meter)
ALERT_KEY = "STALL"  # metric names starting with this are drawn as alerts, in ALERT ink
Rect = tuple[int, int, int, int]  # x0, y0, x1, y1 (exclusive)


@lru_cache(maxsize=32)
def font(size: int, bold: bool = False) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    """DejaVu Sans (shipped with matplotlib) at ``size`` px, or PIL's built-in font if it is missing."""
    try:
        import matplotlib

        name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
        return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name), size)
    except (ImportError, OSError):
        return ImageFont.load_default()


def text_patch(lines: Sequence[str], size: int, bold: bool = False, pad: int = 4,
               ink: tuple[int, int, int] = TEXT) -> np.ndarray:
    """A premultiplied RGBA patch with the lines of text (in ``ink``) on a light translucent panel."""
    face = font(size, bold)
    spacing = max(2, size // 4)
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    text = "\n".join(lines)
    x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), text, font=face, spacing=spacing)
    image = Image.new("RGBA", (x1 + 2 * pad, y1 + 2 * pad), PANEL)
    ImageDraw.Draw(image).multiline_text((pad, pad), text, font=face, fill=ink + (255,), spacing=spacing)
    return premultiply(np.asarray(image))


@lru_cache(maxsize=64)
def _cached_patch(lines: tuple[str, ...], size: int, alert: bool = False) -> np.ndarray:
    # metric text often repeats for many frames; patches are only read (pasted), never modified
    return text_patch(lines, size, bold=alert, ink=ALERT if alert else TEXT)


def _percent(value: float) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.1f}"


def index_overlay(result, rpm: float | None = None, transient: float | None = None) -> dict[str, str]:
    """Overlay lines for the metering indices so far: speed, both labelled index sets, the counts behind
    them (spacings N and N', empty cells) and a ``STALL`` alert while or after the meter stalled.

    ``result`` is a `workbench.analysis.MeteringResult` (e.g. ``RunningIndices.at(t)``) or None before the
    indices exist (then the lines say from when on they are counted)."""
    shown: dict[str, str] = {}
    if rpm is not None:
        shown["speed"] = f"{rpm:.3g} rpm"
    if result is None:
        if transient is not None:
            shown["indices"] = f"counted from t = {transient:.3g} s"
        return shown
    shown["ISO 7256-1 A/D/M"] = (f"{_percent(result.qualified_index)} / {_percent(result.multiple_index)} / "
                                 f"{_percent(result.miss_index)} %")
    shown["GB/T 6973 A/D/M"] = (f"{_percent(result.gbt_qualified_index)} / {_percent(result.gbt_multiple_index)} / "
                                f"{_percent(result.gbt_miss_index)} %")
    shown["spacings N / N'"] = f"{result.n_spacings} / {result.n_theoretical}"
    if result.per_cell and result.per_cell.get("cells_passed"):
        shown["empty cells"] = f"{result.per_cell['empty']} of {result.per_cell['cells_passed']}"
    if result.stalls:
        last = result.stalls[-1]
        if last.open:
            shown[ALERT_KEY] = f"no release for {last.duration:.2f} s (since {last.start:.2f} s)"
        else:
            shown[ALERT_KEY] = f"{last.duration:.2f} s at {last.start:.2f} s"
        if len(result.stalls) > 1:
            shown[ALERT_KEY] += f" ({len(result.stalls)} stalls)"
    return shown


def premultiply(rgba: np.ndarray) -> np.ndarray:
    out = rgba.astype(np.uint16)
    out[..., :3] = (out[..., :3] * out[..., 3:4] + 127) // 255
    return out.astype(np.uint8)


def paste(layer: np.ndarray, patch: np.ndarray, x: int, y: int) -> Rect:
    """Write ``patch`` into ``layer`` at (x, y), clipped to the layer; returns the rectangle written."""
    height, width = layer.shape[:2]
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + patch.shape[1], width), min(y + patch.shape[0], height)
    if x1 > x0 and y1 > y0:
        layer[y0:y1, x0:x1] = patch[y0 - y : y1 - y, x0 - x : x1 - x]
    return x0, y0, max(x1, x0), max(y1, y0)


def nice_length(target: float) -> float:
    """The largest of 1, 2, 5 x 10^k not above ``target`` (metres)."""
    exponent = math.floor(math.log10(target))
    best = 10.0**exponent
    for mantissa in (2.0, 5.0):
        if mantissa * 10.0**exponent <= target:
            best = mantissa * 10.0**exponent
    return best


def length_label(metres: float) -> str:
    """A scale bar's length: in m from 1 m, in mm from 1 mm, else in µm."""
    unit = "m" if metres >= 1.0 else "mm" if metres >= 1e-3 else "um"
    return format_quantity(metres, "length", unit=unit).replace(" um", " µm")


@dataclass(frozen=True)
class ColorBar:
    label: str  # e.g. "speed"
    unit: str  # e.g. "m/s"
    low: float
    high: float
    lut: np.ndarray  # (256,3) uint8


class OverlayPainter:
    """Paints the overlay layer of one frame size. ``layer`` is reused and updated in place."""

    def __init__(self, resolution: tuple[int, int], title: str):
        self.width, self.height = resolution
        self.title = title
        self.unit = max(self.height / 720.0, 0.5)
        self.margin = int(round(12 * self.unit))
        self.static = np.zeros((self.height, self.width, 4), dtype=np.uint8)
        self.layer = self.static.copy()
        self._static_key: tuple | None = None
        self._dynamic_rects: list[Rect] = []
        self._dynamic_key: tuple | None = None
        self._title_bottom = self.margin
        self._static_tiles: np.ndarray | None = None
        self._static_tiles_for: tuple | None = None  # (static key, tile shift) the tiles were made for

    def px(self, size: float) -> int:
        return max(int(round(size * self.unit)), 8)

    # ---------------------------------------------------------------- fixed parts
    def ensure_static(
        self, pixels_per_metre: float, color_bar: ColorBar | None,
        legend: Sequence[tuple[str, tuple[int, int, int]]] | None
    ) -> None:
        """Paint title, scale bar, colour bar and ``legend`` ((label, rgb) rows, the colours the frame draws)."""
        key = (pixels_per_metre, None if color_bar is None else (color_bar.label, color_bar.low, color_bar.high),
               tuple(legend or ()))
        if key == self._static_key:
            return
        self._static_key = key
        self.static[:] = 0
        self._title_bottom = self.margin
        if self.title:
            rect = paste(self.static, text_patch([self.title], self.px(22), bold=True), self.margin, self.margin)
            self._title_bottom = rect[3] + self.px(4)
        self._paint_scale_bar(pixels_per_metre)
        if color_bar is not None:
            self._paint_color_bar(color_bar)
        if legend:
            self._paint_legend(legend)
        self.layer[:] = self.static
        self._dynamic_rects = []
        self._dynamic_key = None

    def _paint_scale_bar(self, pixels_per_metre: float) -> None:
        metres = nice_length(0.15 * self.width / pixels_per_metre)
        bar = max(int(round(metres * pixels_per_metre)), 1)
        label = length_label(metres)
        face_size = self.px(15)
        thickness = self.px(6) // 2 + 2
        patch_text = text_patch([label], face_size)
        pad = 4
        width = max(bar, patch_text.shape[1]) + 2 * pad
        height = patch_text.shape[0] + thickness + 2 * pad
        panel = Image.new("RGBA", (width, height), PANEL)
        draw = ImageDraw.Draw(panel)
        text_box = draw.textbbox((0, 0), label, font=font(face_size))
        draw.text(((width - (text_box[2] - text_box[0])) // 2, pad), label, font=font(face_size), fill=TEXT + (255,))
        y_bar = height - pad - thickness
        x_bar = (width - bar) // 2
        draw.rectangle([x_bar, y_bar, x_bar + bar - 1, y_bar + thickness - 1], fill=TEXT + (255,))
        paste(self.static, premultiply(np.asarray(panel)), self.margin, self.height - self.margin - height)

    def _paint_color_bar(self, bar: ColorBar) -> None:
        face_size = self.px(14)
        face = font(face_size)
        bar_height = int(self.height * 0.4)
        bar_width = self.px(16)
        ticks = [(0.0, bar.high), (0.5, 0.5 * (bar.low + bar.high)), (1.0, bar.low)]
        labels = [format_quantity(v, unit=bar.unit, digits=3) for _, v in ticks]  # 3 digits: short ticks
        caption = f"{bar.label} [{bar.unit}]" if bar.unit else bar.label
        probe = ImageDraw.Draw(Image.new("L", (1, 1)))
        label_width = max(probe.textbbox((0, 0), s, font=face)[2] for s in labels)
        caption_box = probe.textbbox((0, 0), caption, font=face)
        pad = 6
        width = max(bar_width + pad + label_width, caption_box[2]) + 2 * pad
        top = pad + caption_box[3] + pad
        height = top + bar_height + pad + face_size // 2
        panel = Image.new("RGBA", (width, height), PANEL)
        draw = ImageDraw.Draw(panel)
        draw.text((pad, pad), caption, font=face, fill=TEXT + (255,))
        rows = np.linspace(255, 0, bar_height).astype(np.intp)
        strip = np.repeat(bar.lut[rows][:, None, :], bar_width, axis=1)
        panel.paste(Image.fromarray(np.ascontiguousarray(strip), "RGB"), (pad, top))
        draw.rectangle([pad, top, pad + bar_width - 1, top + bar_height - 1], outline=TEXT + (255,))
        for fraction, label in zip((t for t, _ in ticks), labels):
            y = top + int(fraction * (bar_height - 1))
            draw.line([pad + bar_width, y, pad + bar_width + 4, y], fill=TEXT + (255,))
            draw.text((pad + bar_width + pad, y - face_size // 2 - 1), label, font=face, fill=TEXT + (255,))
        x = self.width - self.margin - width
        y = (self.height - height) // 2
        paste(self.static, premultiply(np.asarray(panel)), x, y)

    def _paint_legend(self, entries: Sequence[tuple[str, tuple[int, int, int]]]) -> None:
        names = [name for name, _ in entries]
        face_size = self.px(14)
        face = font(face_size)
        probe = ImageDraw.Draw(Image.new("L", (1, 1)))
        pad = 6
        row = face_size + pad
        swatch = face_size
        text_width = max(probe.textbbox((0, 0), n, font=face)[2] for n in names)
        width = swatch + pad + text_width + 2 * pad
        height = row * len(names) + pad
        panel = Image.new("RGBA", (width, height), PANEL)
        draw = ImageDraw.Draw(panel)
        for i, name in enumerate(names):
            y = pad + i * row
            color = tuple(int(c) for c in entries[i][1]) + (255,)
            draw.rectangle([pad, y, pad + swatch - 1, y + swatch - 1], fill=color, outline=TEXT + (255,))
            draw.text((2 * pad + swatch, y - 1), name, font=face, fill=TEXT + (255,))
        paste(self.static, premultiply(np.asarray(panel)), self.width - self.margin - width,
              self.height - self.margin - height)

    def tiles(self, shift: int) -> np.ndarray:
        """(tiles_y, tiles_x) int32: 1 where a (1 << shift)-pixel square tile may hold overlay pixels."""
        size = 1 << shift
        if self._static_tiles is None or self._static_tiles_for != (self._static_key, shift):
            ty, tx = -(-self.height // size), -(-self.width // size)
            alpha = np.zeros((ty * size, tx * size), dtype=bool)
            alpha[: self.height, : self.width] = self.static[..., 3] != 0
            self._static_tiles = alpha.reshape(ty, size, tx, size).any(axis=(1, 3)).astype(np.int32)
            self._static_tiles_for = (self._static_key, shift)
        tiles = self._static_tiles.copy()
        for x0, y0, x1, y1 in self._dynamic_rects:
            if x1 > x0 and y1 > y0:
                tiles[y0 >> shift: ((y1 - 1) >> shift) + 1, x0 >> shift: ((x1 - 1) >> shift) + 1] = 1
        return tiles

    # ---------------------------------------------------------------- per-frame parts
    def update_dynamic(self, time: float, metrics: dict[str, str]) -> None:
        time_text = f"t = {time:.3f} s"
        metric_lines = [f"{name}: {value}" for name, value in metrics.items() if not name.startswith(ALERT_KEY)]
        alert_lines = [f"{name}: {value}" for name, value in metrics.items() if name.startswith(ALERT_KEY)]
        key = (time_text, tuple(metric_lines), tuple(alert_lines))
        if key == self._dynamic_key:
            return
        self._dynamic_key = key
        for x0, y0, x1, y1 in self._dynamic_rects:
            self.layer[y0:y1, x0:x1] = self.static[y0:y1, x0:x1]
        stamp = _cached_patch((time_text,), self.px(20))
        rects = [paste(self.layer, stamp, self.width - self.margin - stamp.shape[1], self.margin)]
        below = self._title_bottom
        if metric_lines:
            patch = _cached_patch(tuple(metric_lines), self.px(15))
            rects.append(paste(self.layer, patch, self.margin, below))
            below = rects[-1][3] + self.px(4)
        if alert_lines:
            patch = _cached_patch(tuple(alert_lines), self.px(17), alert=True)
            rects.append(paste(self.layer, patch, self.margin, below))
        self._dynamic_rects = rects
