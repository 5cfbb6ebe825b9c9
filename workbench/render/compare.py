"""Side-by-side comparison of design variants: a grid of panels, each with a label bar and its metrics."""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from workbench.errors import UserError
from workbench.render.colors import BACKGROUND
from workbench.render.frame import FrameRenderer, bodies_bounds, fit_view
from workbench.render.overlay import ALERT, ALERT_KEY, font
from workbench.render.video import VideoWriter
from workbench.snapshot import Snapshot

LABEL_BAR = (40, 44, 52)  # dark bar with light text above each panel
LABEL_TEXT = (245, 245, 245)
METRIC_BAR = (228, 228, 222)
ERROR_BAR = (250, 214, 210)  # a variant whose run failed: its error instead of its metrics
GAP = 6  # pixels between panels


def _bar(text_lines: Sequence[str], width: int, height: int, size: int, fill, ink,
         alert_lines: Sequence[str] = ()) -> np.ndarray:
    """A bar with the lines of text, then ``alert_lines`` in bold ALERT ink."""
    from PIL import Image, ImageDraw

    image = Image.new("RGB", (width, height), fill)
    draw = ImageDraw.Draw(image)
    spacing = max(2, size // 4)
    every = list(text_lines) + list(alert_lines)
    y = max(min(size // 2, (height - _text_height(every, size, spacing)) // 2), 1)  # top-aligned when room
    for i, line in enumerate(every):
        alert = i >= len(text_lines)
        draw.text((8, y + i * (size + spacing)), line, font=font(size, bold=alert), fill=ALERT if alert else ink)
    return np.asarray(image)


def _text_height(lines: Sequence[str], size: int, spacing: int) -> int:
    return len(lines) * size + (len(lines) - 1) * spacing + size // 4


def _metric_lines(metrics: dict[str, str], per_line: int = 3) -> tuple[list[str], list[str]]:
    """(metric lines, ``per_line`` items each; alert lines, one per ``STALL...`` item)."""
    items = [f"{name}: {value}" for name, value in metrics.items() if not name.startswith(ALERT_KEY)]
    alerts = [f"{name}: {value}" for name, value in metrics.items() if name.startswith(ALERT_KEY)]
    return ["   ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)] or [""], alerts


def _error_lines(error: str, width: int, size: int, most: int = 6) -> list[str]:
    """``FAILED: <error>`` wrapped to the panel width (at most ``most`` lines)."""
    import textwrap

    lines = textwrap.wrap(f"FAILED: {error}", width=max(16, int((width - 16) / (0.55 * size))))
    if len(lines) > most:
        lines = lines[:most]
        lines[-1] = lines[-1][:-3] + "..."
    return lines


@dataclasses.dataclass(frozen=True)
class FlowSeries:
    """A variant's flow rate for the strip under its panel: release ``times`` (s) counted in bins of
    ``bin_width`` s from ``start`` on, as granules per second (a fertiliser meter's discharge)."""

    times: tuple[float, ...]
    bin_width: float
    end: float
    start: float = 0.0

    def rates(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(bin centres, granules/s) of the whole bins that ended by ``t``."""
        count = int(math.floor((min(t, self.end) - self.start) / self.bin_width + 1e-9))
        if count < 1:
            return np.zeros(0), np.zeros(0)
        edges = self.start + self.bin_width * np.arange(count + 1)
        n, _ = np.histogram(np.asarray(self.times, dtype=float), bins=edges)
        return 0.5 * (edges[:-1] + edges[1:]), n / self.bin_width

    def peak(self) -> float:
        """The largest binned rate over the whole run (the strip's fixed y scale)."""
        _, r = self.rates(self.end)
        return float(r.max()) if len(r) else 0.0


STRIP_INK = (31, 119, 180)


def flow_strip(series: FlowSeries, t: float, width: int, height: int, size: int) -> np.ndarray:
    """A small plot of ``series`` up to time ``t``: time axis 0 - end, rate axis 0 - 1.1 x the run's peak
    (fixed, so the curve grows without rescaling), the latest rate written at the top left."""
    from PIL import Image, ImageDraw

    image = Image.new("RGB", (width, height), (250, 250, 247))
    draw = ImageDraw.Draw(image)
    small = max(9, int(size * 0.8))
    x0, x1, y0, y1 = 8, width - 8, 4, height - 4  # plot box (y0 top)
    draw.line([(x0, y1), (x1, y1)], fill=(120, 120, 120))
    top = 1.1 * series.peak() or 1.0
    centres, rates = series.rates(t)
    if len(rates):
        xs = x0 + (x1 - x0) * centres / max(series.end, 1e-12)
        ys = y1 - (y1 - y0) * rates / top
        points = [(float(x), float(y)) for x, y in zip(xs, ys)]
        if len(points) > 1:
            draw.line(points, fill=STRIP_INK, width=2)
        else:
            draw.ellipse([points[0][0] - 2, points[0][1] - 2, points[0][0] + 2, points[0][1] + 2], fill=STRIP_INK)
    latest = f"{rates[-1]:.0f}" if len(rates) else "-"
    draw.text((x0 + 2, y0), f"flow {latest} granules/s (per {series.bin_width * 1000:.0f} ms; "
                            f"max {top / 1.1:.0f})", font=font(small), fill=(30, 30, 34))
    return np.asarray(image)


def compose_grid(
    frames: list[np.ndarray], labels: list[str], metrics: list[dict[str, str]], columns: int | None = None,
    metric_rows: int | None = None, strips: Sequence[np.ndarray | None] | None = None,
) -> np.ndarray:
    """Panels in a grid (``columns`` default: about square), a label bar above each and its metrics below.

    All panels take the size of the largest frame (smaller ones are centred); the grid has even dimensions
    so it can go straight into an H.264 video. The metric bar holds the metric lines and one alert line
    (a ``STALL`` item, in red); ``metric_rows`` fixes its height in lines (alert included; extra metric
    lines are dropped), so a video keeps one frame size while the metrics it shows change. ``strips`` (one
    per panel, None for none) are images, e.g. `flow_strip`, put between a panel and its metric bar; every
    cell gets room for the tallest.
    """
    if not frames:
        raise UserError("compare: there are no variants to show; give at least one")
    if not len(frames) == len(labels) == len(metrics):
        raise UserError(
            f"compare: {len(frames)} frames, {len(labels)} labels and {len(metrics)} metric sets; give one of "
            "each per variant"
        )
    columns = columns or math.ceil(math.sqrt(len(frames)))
    if columns < 1:
        raise UserError(f"compare: columns = {columns}; use at least 1")
    rows = math.ceil(len(frames) / columns)
    panel_h = max(f.shape[0] for f in frames)
    panel_w = max(f.shape[1] for f in frames)
    size = max(int(round(panel_h / 720 * 20)), 11)
    label_h = size * 2
    # a metrics dict with an "error" (a failed variant) shows the error text on a red bar
    metric_sets = [(_error_lines(m["error"], panel_w, size), []) if "error" in m else _metric_lines(m)
                   for m in metrics]
    # room for the alert line in every panel, so the grid keeps its size when a stall first shows up
    metric_lines = max(len(lines) for lines, _ in metric_sets) + 1
    if metric_rows is not None:
        if metric_rows < 2:
            raise UserError(f"compare: metric_rows = {metric_rows}; use at least 2 (a metric and an alert line)")
        metric_lines = metric_rows
        metric_sets = [(lines[: metric_rows - 1], alerts) for lines, alerts in metric_sets]
    metric_h = _text_height([""] * metric_lines, size, max(2, size // 4)) + size
    strips = list(strips) if strips is not None else [None] * len(frames)
    if len(strips) != len(frames):
        raise UserError(f"compare: {len(strips)} flow strips for {len(frames)} panels; give one (or None) per panel")
    strip_h = max((st.shape[0] for st in strips if st is not None), default=0)
    cell_h = label_h + panel_h + strip_h + metric_h
    height = rows * cell_h + (rows + 1) * GAP
    width = columns * panel_w + (columns + 1) * GAP
    grid = np.full((height + height % 2, width + width % 2, 3), 255, dtype=np.uint8)
    for i, (frame, label, (lines, alerts)) in enumerate(zip(frames, labels, metric_sets)):
        x = GAP + (i % columns) * (panel_w + GAP)
        y = GAP + (i // columns) * (cell_h + GAP)
        grid[y : y + label_h, x : x + panel_w] = _bar([label], panel_w, label_h, size, LABEL_BAR, LABEL_TEXT)
        panel = np.empty((panel_h, panel_w, 3), dtype=np.uint8)
        panel[:] = BACKGROUND
        oy, ox = (panel_h - frame.shape[0]) // 2, (panel_w - frame.shape[1]) // 2
        panel[oy : oy + frame.shape[0], ox : ox + frame.shape[1]] = frame[:, :, :3]
        grid[y + label_h : y + label_h + panel_h, x : x + panel_w] = panel
        strip = strips[i]
        if strip is not None:
            h, w = min(strip.shape[0], strip_h), min(strip.shape[1], panel_w)
            grid[y + label_h + panel_h : y + label_h + panel_h + h, x : x + w] = strip[:h, :w, :3]
        grid[y + label_h + panel_h + strip_h : y + cell_h, x : x + panel_w] = _bar(
            lines, panel_w, metric_h, size, ERROR_BAR if "error" in metrics[i] else METRIC_BAR, (30, 30, 34),
            alerts[:1]
        )
    return grid


class ComparisonVideo:
    """A grid video of ``n_panels`` variants advancing together.

    ``append([snapshot_or_None, ...])`` takes one entry per variant; ``None`` (a variant that has finished)
    holds that variant's last frame. ``flows`` (one `FlowSeries` or None per variant) plots that variant's
    flow rate up to the frame's time in a strip under its panel. One renderer is shared so every panel has the
    same scale; with no view given, the view covering every variant's bodies is fixed at the first frame. On
    close the video, its poster and ``<name>_final.png`` (the grid of final frames) are written.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        n_panels: int,
        labels: Sequence[str] | None = None,
        renderer: FrameRenderer | None = None,
        fps: float = 30,
        columns: int | None = None,
        metric_rows: int = 3,
        flows: Sequence[FlowSeries | None] | None = None,
    ):
        if n_panels < 1:
            raise UserError(f"compare: n_panels = {n_panels}; a comparison needs at least one variant")
        self.labels = list(labels) if labels is not None else [f"variant {i + 1}" for i in range(n_panels)]
        if len(self.labels) != n_panels:
            raise UserError(f"compare: {len(self.labels)} labels for {n_panels} panels; give one label per variant")
        self.n_panels = n_panels
        self.renderer = renderer or FrameRenderer(resolution=(640, 360))
        self.columns = columns
        self.metric_rows = metric_rows
        self.flows = list(flows) if flows is not None else [None] * n_panels
        if len(self.flows) != n_panels:
            raise UserError(f"compare: {len(self.flows)} flow series for {n_panels} panels; give one (or None) "
                            "per variant")
        self._times: list[float] = [0.0] * n_panels
        self.video = VideoWriter(path, fps=fps)
        self.final_png = Path(path).with_name(f"{Path(path).stem}_final.png")
        self._frames: list[np.ndarray | None] = [None] * n_panels
        self._metrics: list[dict[str, str]] = [{} for _ in range(n_panels)]
        self._last_grid: np.ndarray | None = None

    def __enter__(self) -> "ComparisonVideo":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)

    def _fix_view(self, snapshots: Sequence[Snapshot | None]) -> None:
        boxes = [bodies_bounds(s.bodies, s.time) for s in snapshots if s is not None]
        boxes = [b for b in boxes if b is not None]
        if boxes:
            union = (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes),
                     max(b[3] for b in boxes))
            self.renderer.view = fit_view(union, self.renderer.resolution)

    def append(self, snapshots: Sequence[Snapshot | None]) -> np.ndarray:
        """Add one grid frame; returns it."""
        if len(snapshots) != self.n_panels:
            raise UserError(f"compare: got {len(snapshots)} snapshots for {self.n_panels} panels; pass one per "
                            "variant (None for a variant that has finished)")
        if self.renderer.view is None:
            self._fix_view(snapshots)
        for i, snapshot in enumerate(snapshots):
            if snapshot is not None:
                # the metrics (or a failed variant's error) go in the bar under the panel, not into the frame
                self._frames[i] = self.renderer.render(dataclasses.replace(snapshot, metrics={}))
                self._metrics[i] = dict(snapshot.metrics)
                self._times[i] = snapshot.time
        if any(f is None for f in self._frames):
            missing = [self.labels[i] for i, f in enumerate(self._frames) if f is None]
            raise UserError(f"compare: no frame yet for {', '.join(missing)}; the first append needs every variant")
        width = max(f.shape[1] for f in self._frames)  # type: ignore[union-attr]
        size = max(int(round(max(f.shape[0] for f in self._frames) / 720 * 20)), 11)  # type: ignore[union-attr]
        strips = [None if flow is None else flow_strip(flow, t, width, 4 * size, size)
                  for flow, t in zip(self.flows, self._times)]
        self._last_grid = compose_grid(self._frames, self.labels, self._metrics, self.columns,
                                       self.metric_rows, strips)  # type: ignore[arg-type]
        self.video.append(self._last_grid)
        return self._last_grid

    def close(self, keep: bool = True) -> Path:
        path = self.video.close(keep=keep)
        if keep and self._last_grid is not None:
            import imageio.v3 as iio

            iio.imwrite(self.final_png, self._last_grid)
        return path
