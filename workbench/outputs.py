"""Run outputs as writers, one per output, fed by the run's snapshots.

A run makes a snapshot at every output interval. Each writer takes snapshots with ``snapshot(index, snap)``
and, once the run has stepped to its end, writes what is left with ``finish()``, which returns the files it
produced (paths relative to the run folder); the completion record lists them per writer (``name``).

- Live writers take each snapshot while the run steps: `SnapshotStore` (``snapshots/``) and `Checkpoints`
  (``checkpoint.npz`` every k-th snapshot).
- Frame writers, `VTKFiles` and `VideoFrames`, take the stored snapshots read back after stepping (`replay`):
  a resumed run's VTK files and video then cover the whole run, rendering never slows stepping, and a
  finished run can get the frame outputs it was made without. Each is enabled on its own (``output.vtk``,
  ``output.video`` and ``--no-video``).
- Record writers (`TimeSeries`, `Releases`, `FinalState`, `MetricsFile`) have no work per snapshot; they
  write from the finished simulation.
"""
from __future__ import annotations

import csv
import io
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np

from workbench.files import atomic_json, atomic_npz, atomic_text
from workbench.log import log
from workbench.snapshot import Snapshot

CHECKPOINT = "checkpoint.npz"
STATE_KEYS = ("position", "velocity", "angular_velocity", "radius", "angle", "alive", "peak_force", "mass")


class Writer:
    """One run output. ``metrics``: the entries it adds to metrics.json once finished (e.g. the video's name)."""

    name = ""

    def __init__(self) -> None:
        self.metrics: dict[str, str] = {}

    def snapshot(self, index: int, snap: Snapshot) -> None:
        """Take snapshot number ``index`` (0 at t = 0)."""

    def finish(self) -> list[str]:
        """Write what is left; the files this writer produced, relative to the run folder."""
        return []

    def abort(self) -> None:
        """The run failed before `finish`: drop what is half written."""


class EndWriter(Writer):
    """A writer that reads the finished simulation ``sim`` once, at `finish`, into ``folder``."""

    def __init__(self, folder: Path, sim):
        super().__init__()
        self.folder, self.sim = Path(folder), sim


# ------------------------------------------------------------------------------------------- live writers


class SnapshotStore(Writer):
    """``snapshots/static.npz`` (what never changes: pebble radii and owners, materials) and one compressed
    ``snapshots/NNNNNN.npz`` per snapshot, single precision: what the frame writers read back."""

    name = "snapshots"

    def __init__(self, folder: Path, scene, start: int = 0):
        super().__init__()
        self.folder = Path(folder) / "snapshots"
        self.last = start  # the latest snapshot index in the folder (a resumed run has the earlier ones)
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_npz(self.folder / "static.npz", {"pebble_radius": scene.pebble_radius,
                                                "pebble_owner": scene.pebble_owner,
                                                "particle_material": scene.material})

    def snapshot(self, index: int, snap: Snapshot) -> None:
        atomic_npz(self.folder / f"{index:06d}.npz", {
            "time": np.array(snap.time), "step": np.array(snap.step),
            "pebble_position": snap.pebble_position.astype(np.float32), "alive": snap.alive,
            "particle_position": snap.particle_position.astype(np.float32),
            "particle_velocity": snap.particle_velocity.astype(np.float32),
            "particle_angle": snap.particle_angle.astype(np.float32),
            "particle_peak_force": snap.particle_peak_force.astype(np.float32)})
        self.last = index

    def finish(self) -> list[str]:
        return ["snapshots/static.npz"] + [f"snapshots/{k:06d}.npz" for k in range(self.last + 1)]


class Checkpoints(Writer):
    """``checkpoint.npz`` (engine state and sensors, with the design hash) at every ``every``-th snapshot
    (counted in snapshots, so float round-off in times never skips one; 0: only at the end and on request)."""

    name = "checkpoint"

    def __init__(self, folder: Path, sim, digest: str, every: int):
        super().__init__()
        self.path = Path(folder) / CHECKPOINT
        self.sim, self.digest, self.every = sim, digest, every
        self.time = sim.time  # of the latest checkpoint this run wrote (or resumed from)
        self.written_at: int | None = None  # the snapshot index it was written at

    def snapshot(self, index: int, snap: Snapshot) -> None:
        if self.every and index and index % self.every == 0:
            self.write(index)

    def write(self, index: int | None = None) -> None:
        state = self.sim.save()
        state["design_hash"] = np.frombuffer(self.digest.encode(), dtype=np.uint8)
        atomic_npz(self.path, state, compress=False)
        self.time, self.written_at = self.sim.time, index

    def write_at(self, index: int) -> None:
        """Write one at snapshot ``index`` unless the snapshot itself already did (an interrupted run)."""
        if self.written_at != index:
            self.write(index)

    def kept(self) -> str:
        """A sentence naming the checkpoint a failed run leaves behind (empty when there is none)."""
        if not self.path.exists():
            return ""
        return f" The last good checkpoint (t = {self.time:.4g} s) is kept in {self.path}."

    def finish(self) -> list[str]:
        self.write()
        return [CHECKPOINT]


# ------------------------------------------------------------------------------------------ frame writers


class VTKFiles(Writer):
    """``vtk/``: per snapshot a particles and a boundaries .vtu, and the ``run.pvd`` index (ParaView). The
    folder is written afresh, so it holds exactly the series of this run's snapshots."""

    name = "vtk"

    def __init__(self, folder: Path):
        from workbench.render.vtk import VTKWriter

        super().__init__()
        self.root = Path(folder)
        shutil.rmtree(self.root / "vtk", ignore_errors=True)
        self.writer = VTKWriter(self.root / "vtk")
        self.files: list[Path] = []

    def snapshot(self, index: int, snap: Snapshot) -> None:
        self.files += self.writer.write(snap)

    def finish(self) -> list[str]:
        pvd = self.writer.close()
        self.metrics = {"vtk": str(pvd.relative_to(self.root))}
        return sorted(str(p.relative_to(self.root)) for p in [*self.files, pvd])


class VideoFrames(Writer):
    """``video.mp4`` (a GIF where ffmpeg cannot run) and its poster: one rendered frame per snapshot, with
    the live metrics and the running metering indices drawn over it."""

    name = "video"

    def __init__(self, folder: Path, design, info, sensors, quiet: bool = False):
        from workbench.render.movie import index_lines, make_renderer
        from workbench.render.video import VideoWriter

        super().__init__()
        self.root, self.quiet = Path(folder), quiet
        self.renderer = make_renderer(design, info.part, info.material_names)
        # the time series already gives each body's speed; the overlay adds the running indices
        self.live = index_lines(design, info.part, [r[0] for r in sensors.releases], speed=not sensors.rows)
        self.video = VideoWriter(self.root / "video.mp4", fps=design.output.fps)

    def snapshot(self, index: int, snap: Snapshot) -> None:
        if self.live is not None:
            snap = replace(snap, metrics={**snap.metrics, **self.live(snap.time)})
        self.video.append_snapshot(self.renderer, snap)

    def finish(self) -> list[str]:
        from workbench.render.video import poster_path

        path = self.video.close()
        log(f"video: {path}", quiet=self.quiet)
        self.metrics = {"video": path.name}
        poster = poster_path(path)
        return [path.name] + ([poster.name] if poster.is_file() else [])

    def abort(self) -> None:
        self.video.close(keep=False)


def frame_writers(folder: Path, design, info, sensors, *, video: bool, vtk: bool, quiet: bool) -> list[Writer]:
    """The enabled frame writers: VTK files when ``vtk``, video frames when ``video``."""
    writers: list[Writer] = []
    if vtk:
        writers.append(VTKFiles(folder))
    if video:
        writers.append(VideoFrames(folder, design, info, sensors, quiet=quiet))
    return writers


def replay(folder: Path, info, sensors, writers: list[Writer]) -> dict[str, list[str]]:
    """Feed the run folder's stored snapshots, in time order, to ``writers`` and finish them; what each
    produced, by writer name. On an error every writer is aborted."""
    from workbench.render.movie import load_snapshots

    if not writers:
        return {}
    try:
        for index, snap in enumerate(load_snapshots(folder, info.part.bodies, sensors)):
            for writer in writers:
                writer.snapshot(index, snap)
        return {writer.name: writer.finish() for writer in writers}
    except BaseException:
        for writer in writers:
            writer.abort()
        raise


# ----------------------------------------------------------------------------------------- record writers


class TimeSeries(EndWriter):
    """``timeseries.csv``: one row per snapshot interval (torque, power, speed per moving body, sensor
    counts); none for a run too short to have a row."""

    name = "timeseries"

    def finish(self) -> list[str]:
        rows = self.sim.sensors.rows
        if not rows:
            return []
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=list(rows[-1].keys()))
        writer.writeheader()
        writer.writerows(rows)
        atomic_text(self.folder / "timeseries.csv", buf.getvalue())
        return ["timeseries.csv"]


class Releases(EndWriter):
    """``releases.csv``: every seed that crossed the release line (time, seed, x, vx, vy)."""

    name = "releases"

    def finish(self) -> list[str]:
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(["time", "seed", "x", "vx", "vy"])
        writer.writerows(self.sim.sensors.releases)
        atomic_text(self.folder / "releases.csv", buf.getvalue())
        return ["releases.csv"]


class FinalState(EndWriter):
    """``state_final.npz``: the particles at the end of the run, full precision."""

    name = "state"

    def finish(self) -> list[str]:
        st = self.sim.engine.state()
        atomic_npz(self.folder / "state_final.npz", {k: st[k] for k in STATE_KEYS})
        return ["state_final.npz"]


class MetricsFile(Writer):
    """``metrics.json``: the run's metrics plus the entries of the writers finished before it."""

    name = "metrics"

    def __init__(self, folder: Path, metrics: dict):
        super().__init__()
        self.folder, self.values = Path(folder), metrics

    def finish(self) -> list[str]:
        atomic_json(self.folder / "metrics.json", self.values)
        return ["metrics.json"]


def record_writers(folder: Path, sim) -> list[Writer]:
    return [TimeSeries(folder, sim), Releases(folder, sim), FinalState(folder, sim)]


def read_sensors(folder: Path):
    """The `Sensors` of a finished run read back from its releases.csv and timeseries.csv."""
    from workbench.simulation import Sensors

    with open(Path(folder) / "releases.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))[1:]
    releases = [(float(t), int(i), float(x), float(vx), float(vy)) for t, i, x, vx, vy in rows]
    series: list[dict[str, float]] = []
    path = Path(folder) / "timeseries.csv"
    if path.is_file():
        with open(path, newline="", encoding="utf-8") as f:
            series = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return Sensors(releases=releases, rows=series)
