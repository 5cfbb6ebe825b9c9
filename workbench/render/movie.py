"""Videos of finished runs, rendered from the snapshots a run stores (so rendering never slows stepping,
a resumed run still gets its whole video, and `compare` can lay several runs side by side)."""
from __future__ import annotations

from bisect import bisect_right
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from workbench.snapshot import Snapshot


def snapshot_files(folder: Path) -> list[Path]:
    return sorted(p for p in (Path(folder) / "snapshots").glob("[0-9]*.npz"))


def load_snapshots(folder: Path, bodies, sensors=None,
                   live: Callable[[float], dict[str, str]] | None = None) -> Iterator[Snapshot]:
    """Snapshots of a run folder in time order, with live metrics (released seeds, drive speed and torque,
    and ``live(t)``'s lines: the running metering indices, see `index_lines`)."""
    folder = Path(folder)
    with np.load(folder / "snapshots" / "static.npz") as st:
        radius, owner, material = st["pebble_radius"], st["pebble_owner"], st["particle_material"]
    release_times = sorted(r[0] for r in sensors.releases) if sensors else []
    rows = sensors.rows if sensors else []
    row_times = [r["time"] for r in rows]
    for path in snapshot_files(folder):
        with np.load(path) as s:
            t = float(s["time"])
            metrics = {"released": str(bisect_right(release_times, t + 1e-12))}
            k = bisect_right(row_times, t + 1e-12) - 1
            if k >= 0:
                for key, value in rows[k].items():
                    if key.endswith(".omega"):
                        metrics[key.replace(".omega", " speed")] = f"{abs(value) * 60 / (2 * np.pi):.3g} rpm"
                    elif key.endswith(".torque"):
                        metrics[key.replace(".torque", " torque")] = f"{value:.3g} N m"
            if live is not None:
                metrics.update(live(t))
            yield Snapshot(
                time=t, step=int(s["step"]), pebble_position=s["pebble_position"].astype(float),
                pebble_radius=radius, pebble_owner=owner, particle_position=s["particle_position"].astype(float),
                particle_velocity=s["particle_velocity"].astype(float),
                particle_angle=s["particle_angle"].astype(float), particle_material=material,
                particle_peak_force=s["particle_peak_force"].astype(float), alive=s["alive"].astype(bool),
                bodies=bodies, metrics=metrics)


def index_lines(design, part, release_times, speed: bool = True) -> Callable[[float], dict[str, str]] | None:
    """``t -> overlay lines`` of the metering indices of the releases up to t (a fertiliser meter: its
    discharge so far; None for a part without a meter); ``speed``: include the meter's nominal speed."""
    from workbench.analysis.summary import dosing_lines, meter_speed_rpm, running_indices
    from workbench.render.overlay import index_overlay

    running = running_indices(design, part, release_times)
    if running is None:
        return dosing_lines(design, part, release_times)  # a fertiliser meter's discharge, or None
    rpm = meter_speed_rpm(part) if speed else None
    return lambda t: index_overlay(running.at(t), rpm, running.transient)


def release_times_of(folder: Path) -> list[float]:
    """The release times in a run folder's releases.csv (empty when there is none)."""
    path = Path(folder) / "releases.csv"
    if not path.exists():
        return []
    import csv

    with path.open(newline="") as handle:
        return [float(row["time"]) for row in csv.DictReader(handle)]


def make_renderer(design, part, material_names, resolution=None, fixed_view: bool = True):
    """The design's renderer; the view is fixed on the part (or, with fixed_view False, on the first frame)."""
    from workbench.render.frame import FrameRenderer

    res = tuple(int(v) for v in (resolution or design.output.resolution))
    view = None
    if fixed_view:
        xmin, ymin, xmax, ymax = part.bounds()
        m = 0.05 * max(xmax - xmin, ymax - ymin)
        view = (xmin - m, ymin - m, xmax + m, ymax + m)
    return FrameRenderer(resolution=res, color_by=design.output.color_by, title=design.name,
                         material_names=material_names, view=view)
