"""`workbench watch`: rerun a short preview whenever the design YAML or the DXF it references is saved.

Every save (debounced, since editors write a temporary file and rename it) reloads the design; a broken file
prints its UserError and the watch goes on. The preview is a normal run (short duration, small video) in a
cached run folder, so saving an unchanged design reuses its results. The newest poster and video are copied
to ``out/latest_preview.png`` and ``out/latest.mp4``, and a table shows how the metrics moved against the
previous preview. All runs share one Taichi runtime and the engine pool, so reruns compile nothing.
"""
from __future__ import annotations

import math
import os
import shutil
import threading
import time as wallclock
from dataclasses import dataclass
from pathlib import Path

from watchdog.events import FileSystemEventHandler

from workbench.config import Design, load_design
from workbench.errors import SimulationError, UserError
from workbench.log import log

PREVIEW_RESOLUTION = (640, 360)
DEBOUNCE_SECONDS = 0.3
LATEST_POSTER = "latest_preview.png"
LATEST_VIDEO = "latest"  # + the video's suffix (.mp4, or .gif where ffmpeg is unusable)


def parse_preview_time(text: str | float | None) -> float:
    """The preview's simulated time in seconds from ``--duration`` (e.g. "0.5 s", "300 ms")."""
    from workbench.units import parse_quantity

    value = parse_quantity("0.5 s" if text is None else text, "time", where="--duration")
    if value <= 0:
        raise UserError(f"--duration {text!r}: the preview needs a positive simulated time, e.g. 0.5 s")
    return value


def preview_design(path: Path, overrides: list[str], preview_time: float) -> Design:
    """The design at ``path`` (after ``overrides``) cut to a short preview with a small video.

    The analysis transient is shortened too when it would cover the whole preview.
    """
    full = load_design(path, overrides, command_line=True)
    transient = min(full.analysis.transient, 0.5 * preview_time)
    width, height = PREVIEW_RESOLUTION
    preview = [f"run.duration={preview_time!r} s", f"analysis.transient={transient!r} s", "output.video=true",
               f"output.resolution=[{width}, {height}]"]
    return load_design(path, [*overrides, *preview], command_line=True)


def watched_files(path: Path, design: Design | None) -> set[Path]:
    """The design file and, where the part is drawn in CAD, its DXF file (absolute paths)."""
    files = {Path(path).resolve()}
    if design is not None and design.dxf_path is not None:
        files.add(design.dxf_path.resolve())
    return files


# ----------------------------------------------------------------------------------- metric changes


@dataclass(frozen=True)
class MetricChange:
    label: str
    unit: str
    before: float | None
    after: float | None
    fmt: str

    @property
    def delta(self) -> float | None:
        if self.before is None or self.after is None:
            return None
        return self.after - self.before


def _number(metrics: dict, key: str, unit: str) -> float | None:
    value = metrics.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value) * (1000.0 if unit == "mm" else 1.0)


def metric_changes(before: dict, after: dict) -> list[MetricChange]:
    """The end-of-run table's metrics (see analysis.summary.TABLE) in either run, before and after."""
    from workbench.analysis.summary import TABLE

    changes = []
    for key, label, unit, fmt in TABLE:
        old, new = _number(before, key, unit), _number(after, key, unit)
        if old is not None or new is not None:
            changes.append(MetricChange(label, unit, old, new, "{:.0f}" if fmt == "{:d}" else fmt))
    return changes


def format_changes(changes: list[MetricChange], title: str = "") -> str:
    """A table: metric, before, after, delta (``-`` where a run lacks the metric)."""

    def text(value: float | None, fmt: str, signed: bool = False) -> str:
        if value is None:
            return "-"
        shown = fmt.format(value)
        return f"+{shown}" if signed and not shown.startswith("-") and float(shown) != 0.0 else shown

    rows = [(f"{c.label}" + (f" [{c.unit}]" if c.unit else ""), text(c.before, c.fmt), text(c.after, c.fmt),
             text(c.delta, c.fmt, signed=True)) for c in changes]
    header = ("metric", "before", "after", "delta")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(4)]
    lines = [title] if title else []
    lines.append("  " + "  ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths))))
    for row in rows:
        cells = (v.ljust(w) if i == 0 else v.rjust(w) for i, (v, w) in enumerate(zip(row, widths)))
        lines.append("  " + "  ".join(cells))
    if not rows:
        lines.append("  (no metrics to compare)")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------- outputs


def _replace_copy(source: Path, target: Path) -> None:
    """Copy under a temporary name, then rename: a viewer never opens a half-written file."""
    partial = target.with_name(f".{target.name}.partial")
    shutil.copyfile(source, partial)
    os.replace(partial, target)


def publish_preview(run_folder: Path, metrics: dict, out: Path) -> dict[str, Path]:
    """Copy the run's poster and video to ``out/latest_preview.png`` and ``out/latest.<ext>``."""
    from workbench.render.video import poster_path

    published: dict[str, Path] = {}
    name = metrics.get("video")
    if not name:
        return published
    video = Path(run_folder) / str(name)
    if video.exists():
        target = Path(out) / f"{LATEST_VIDEO}{video.suffix}"
        _replace_copy(video, target)
        published["video"] = target
    poster = poster_path(video)
    if poster.exists():
        target = Path(out) / LATEST_POSTER
        _replace_copy(poster, target)
        published["poster"] = target
    return published


# ----------------------------------------------------------------------------------- file events


class ChangeWatcher:
    """Watchdog observer on the folders of some files; `wait` returns once saves have gone quiet."""

    def __init__(self, debounce: float = DEBOUNCE_SECONDS):
        self.debounce = debounce
        self.files: set[Path] = set()
        self._changed = threading.Event()
        self._last_event = 0.0
        self._lock = threading.Lock()
        self._observer = None
        self._folders: set[Path] = set()

    def watch(self, files: set[Path]) -> None:
        """Watch exactly ``files`` (re-schedules the observer if their folders changed)."""
        from watchdog.observers import Observer

        with self._lock:
            self.files = {Path(f).resolve() for f in files}
        folders = {f.parent for f in self.files}
        if folders == self._folders and self._observer is not None:
            return
        self.stop()
        self._observer = Observer()
        handler = _Handler(self)
        for folder in sorted(folders):
            if folder.is_dir():
                self._observer.schedule(handler, str(folder), recursive=False)
        self._observer.daemon = True
        self._observer.start()
        self._folders = folders

    def notify(self, *paths: str) -> None:
        with self._lock:
            hit = any(p and Path(p).resolve() in self.files for p in paths)
        if hit:
            self._last_event = wallclock.monotonic()
            self._changed.set()

    def wait(self, timeout: float | None = None) -> bool:
        """True once a watched file changed and no further change came for ``debounce`` seconds."""
        if not self._changed.wait(timeout):
            return False
        while True:
            quiet_for = wallclock.monotonic() - self._last_event
            if quiet_for >= self.debounce:
                break
            wallclock.sleep(self.debounce - quiet_for)
        self._changed.clear()
        return True

    def stop(self) -> None:
        if self._observer is not None:
            self._observer.stop()
            self._observer.join(timeout=2.0)
            self._observer = None
            self._folders = set()


class _Handler(FileSystemEventHandler):
    def __init__(self, watcher: ChangeWatcher):
        super().__init__()
        self.watcher = watcher

    def on_any_event(self, event) -> None:
        if event.is_directory or event.event_type in ("opened", "closed_no_write"):
            return
        self.watcher.notify(getattr(event, "src_path", ""), getattr(event, "dest_path", ""))


# ----------------------------------------------------------------------------------- the session


class WatchSession:
    """The previews of one design file: each `rerun` loads, runs (cached), publishes and compares."""

    def __init__(self, path: Path, overrides: list[str], out: Path, preview_time: float, quiet: bool = False):
        self.path = Path(path)
        self.overrides = list(overrides)
        self.out = Path(out)
        self.preview_time = preview_time
        self.quiet = quiet
        self.design: Design | None = None
        self.previous: dict | None = None
        self.last_folder: Path | None = None

    def rerun(self):
        """One preview; returns the RunResult, or None when the file is broken or the run failed."""
        from workbench.run import run_design, run_folder

        try:
            design = preview_design(self.path, self.overrides, self.preview_time)
        except UserError as error:
            log(f"error: {error}\n(still watching; save the file again once it is fixed)")
            return None
        self.design = design
        self.out.mkdir(parents=True, exist_ok=True)
        try:
            result = run_design(design, run_folder(design, self.out), video=True, quiet=self.quiet)
        except (UserError, SimulationError) as error:
            log(f"error: {error}\n(still watching)")
            return None
        published = publish_preview(result.folder, result.metrics, self.out)
        if "poster" in published:
            log(f"preview: {published['poster']}", quiet=self.quiet)
        if self.previous is not None and result.folder != self.last_folder:
            changes = metric_changes(self.previous, result.metrics)
            print(format_changes(changes, "\nchanges against the previous preview:"))
        elif self.previous is not None:
            log("design unchanged: reused the previous preview", quiet=self.quiet)
        self.previous, self.last_folder = result.metrics, result.folder
        return result

    def files(self) -> set[Path]:
        return watched_files(self.path, self.design)


def watch_command(design: Path, overrides: list[str], out: Path, preview_time: str | float | None, *,
                  once: bool = False, quiet: bool = False, max_reruns: int | None = None):
    """Run a preview now, then again after every save of the design or its DXF (Ctrl-C stops).

    ``once`` runs one preview and returns its RunResult; ``max_reruns`` stops after that many reruns.
    """
    path = Path(design)
    if not path.exists():
        raise UserError(f"{path}: no such design file; give the path of a design YAML, e.g. "
                        "designs/cell_wheel_meter.yaml")
    session = WatchSession(path, overrides, out, parse_preview_time(preview_time), quiet=quiet)
    result = session.rerun()
    if once:
        if result is None:
            raise UserError(f"{path}: the preview did not run; fix the problems above and try again")
        return result
    watcher = ChangeWatcher()
    reruns = 0
    try:
        watcher.watch(session.files())
        log(f"watching {', '.join(str(f) for f in sorted(session.files()))} (Ctrl-C stops)", quiet=quiet)
        while max_reruns is None or reruns < max_reruns:
            if not watcher.wait(timeout=1.0):
                continue
            log(f"\n{path.name} changed: rerunning the preview", quiet=quiet)
            result = session.rerun()
            reruns += 1
            watcher.watch(session.files())  # the design may now reference another DXF
    finally:
        watcher.stop()
    return result
