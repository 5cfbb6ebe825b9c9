"""One run of a design: simulate, checkpoint, record, analyse, render -- into one folder.

Folder layout: started.json (the design hash the folder was started for), design.yaml (as given),
design.resolved.json (SI, every default filled), part.dxf, snapshots/ (one compressed frame per snapshot
interval), checkpoint.npz, timeseries.csv, releases.csv, state_final.npz, vtk/ (with output.vtk), video.mp4
(+ poster), metrics.json, and complete.json, written last: the completion record. Each output is a writer
of `workbench.outputs` fed the run's snapshots; the record lists the files each writer produced. A folder
is finished only when its complete.json names the same design hash and every output it lists (with size
and sha256) is there; a run asking for a video (or VTK files) of a finished run without them writes them
from the snapshots. A resumed run must be given the design the folder was started for (its hash is
checked), and a run whose folder is removed while it runs fails instead of leaving a partial folder behind.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import time as wallclock
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench import limits
from workbench.config import Design, design_hash
from workbench.errors import SimulationError, UserError
from workbench.files import atomic_json, atomic_text
from workbench.log import log, progress_bar
from workbench.outputs import (CHECKPOINT, Checkpoints, MetricsFile, SnapshotStore, Writer, frame_writers, read_sensors,
                               record_writers, replay)

COMPLETE = "complete.json"  # the completion record, written last
STARTED = "started.json"  # the design hash the folder was started for, written first


@dataclass
class RunResult:
    folder: Path
    metrics: dict
    reused: bool = False


class Interrupted(Exception):
    """SIGINT/SIGTERM arrived; a checkpoint was written."""

    def __init__(self, folder: Path):
        super().__init__(f"interrupted; checkpoint written. Continue with: workbench run --resume {folder}")
        self.folder = folder


def run_folder(design: Design, root: Path) -> Path:
    """<root>/<design name>-<hash of the resolved design>: an identical rerun finds its results."""
    return Path(root) / f"{design.name}-{design_hash(design)[:10]}"


def _write_inputs(design: Design, folder: Path, sim) -> list[str]:
    """design.yaml (as given), the resolved design (JSON and YAML) and part.dxf; the files written."""
    import yaml

    copy = folder / "design.yaml"
    source = Path(design.source_path) if design.source_path is not None else None
    # `--resume DIR` without a design file reads DIR/design.yaml itself: nothing to copy then
    if source is not None and source.exists() and not (copy.exists() and copy.samefile(source)):
        shutil.copyfile(source, copy)
    resolved = design.resolved_dict()
    atomic_json(folder / "design.resolved.json", resolved)
    atomic_text(folder / "design.resolved.yaml", yaml.safe_dump(resolved, sort_keys=False))
    from workbench.cad.dxf_export import export_dxf

    export_dxf(sim.info.part, folder / "part.dxf")
    names = ["design.resolved.json", "design.resolved.yaml", "part.dxf"]
    return names + (["design.yaml"] if copy.is_file() else [])


class _Signals:
    """Turn SIGINT/SIGTERM into a flag checked between intervals (so a checkpoint is always consistent)."""

    def __init__(self) -> None:
        self.caught: int | None = None
        self._old: dict[int, object] = {}

    def __enter__(self) -> "_Signals":
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.caught = signum

    def __exit__(self, *exc) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


def run_design(design: Design, out: Path, *, video: bool = True, force: bool = False, quiet: bool = False,
               progress: bool = True, max_steps: int | None = None, resume: bool = False) -> RunResult:
    """Run ``design`` into folder ``out`` (reusing finished results unless ``force``).

    Before anything is allocated the run's memory, disk and time are estimated (`workbench.limits`): what
    this machine cannot hold is refused with a UserError, a run of hours gets a warning. The run's outputs
    are the writers of `workbench.outputs`; ``video=False`` (``--no-video``) leaves out the video alone.
    """
    folder = Path(out)
    digest = design_hash(design)
    want_video = bool(video and design.output.video)
    if not force and not resume:
        reused = _reuse(folder, design, digest, want_video, quiet)
        if reused is not None:
            return reused
    if resume:
        check_resume(folder, design, digest)
    limits.check_memory(design, want_video)
    started = wallclock.perf_counter()
    sim = _prepare(design, folder, digest, resume=resume, video=want_video, quiet=quiet)
    guard, inputs = _open_folder(design, folder, digest, sim, clear=force and not resume)
    store, checkpoints = _live_writers(design, folder, digest, sim)
    frames = _step(sim, design, guard, store, checkpoints, max_steps=max_steps, show=progress and not quiet)
    produced = {"inputs": inputs, store.name: store.finish()}
    return _finish(sim, folder, digest, guard, checkpoints, produced, frames=frames, started=started,
                   video=want_video, quiet=quiet)


def _interval(design: Design) -> float:
    """Simulated time between snapshots."""
    return design.output.snapshot_interval or 1.0 / design.output.fps


def _prepare(design: Design, folder: Path, digest: str, *, resume: bool, video: bool, quiet: bool):
    """The Simulation of ``design``, restored from the folder's checkpoint when resuming; its notes, the DXF
    import report and the plan's warnings logged."""
    from workbench.simulation import Simulation

    sim = Simulation(design, quiet=quiet)
    for note in sim.notes:
        log(f"warning: {note}", quiet=quiet)
    if sim.info.import_report:  # a DXF part: what was read from the drawing (units, entities, warnings)
        atomic_text(folder / "import_report.txt", sim.info.import_report.rstrip("\n") + "\n")
        if not quiet:
            print(sim.info.import_report)
    if resume and (folder / CHECKPOINT).exists():
        _restore(sim, folder / CHECKPOINT, digest)
        log(f"resumed {folder} at t = {sim.time:.4g} s", quiet=quiet)
    elif resume:
        log(f"no checkpoint in {folder}; starting from t = 0", quiet=quiet)
    for warning in limits.check_plan(design, sim.dt, sim.scene.n_particles, sim.scene.n_pebbles, folder,
                                     start_time=sim.time, video=video):
        log(f"warning: {warning}", quiet=quiet)
    return sim


def _open_folder(design: Design, folder: Path, digest: str, sim, *, clear: bool) -> tuple["_FolderGuard", list[str]]:
    """Mark the folder unfinished (``clear``: drop a forced rerun's earlier results), start guarding it and
    write the inputs; the guard and the input files."""
    (folder / COMPLETE).unlink(missing_ok=True)  # from here on the folder is not finished until we say so
    if clear and folder.exists():
        for name in ("metrics.json", CHECKPOINT):
            (folder / name).unlink(missing_ok=True)
        shutil.rmtree(folder / "snapshots", ignore_errors=True)
    folder.mkdir(parents=True, exist_ok=True)
    guard = _FolderGuard(folder, digest)
    return guard, _write_inputs(design, folder, sim)


def _live_writers(design: Design, folder: Path, digest: str, sim) -> tuple[SnapshotStore, Checkpoints]:
    """The writers fed while the run steps: the snapshot store and the checkpoints."""
    interval, every = _interval(design), design.run.checkpoint_interval
    every_frames = max(1, int(round(every / interval))) if every else 0
    store = SnapshotStore(folder, sim.scene, start=int(round(sim.time / interval)))
    return store, Checkpoints(folder, sim, digest, every_frames)


def _step(sim, design: Design, guard: "_FolderGuard", store: SnapshotStore, checkpoints: Checkpoints, *,
          max_steps: int | None, show: bool) -> int:
    """Step from the simulation's time to the run's duration, one snapshot interval at a time, feeding each
    snapshot to the live writers; the index of the last snapshot. SIGINT/SIGTERM write a checkpoint and
    raise `Interrupted`; ``max_steps`` stops early."""
    interval, duration = _interval(design), design.run.duration
    n_frames = max(1, int(math.ceil(duration / interval - 1e-9)))
    frame = store.last
    budget = max_steps
    with _Signals() as signals, progress_bar(n_frames, f"{design.name}", quiet=not show, initial=frame) as bar:
        if frame == 0:
            _feed(sim, guard, (store, checkpoints), 0)
        while frame < n_frames:
            budget = _advance(sim, min((frame + 1) * interval, duration), budget, checkpoints)
            frame += 1
            _feed(sim, guard, (store, checkpoints), frame)
            bar.update(1)
            if signals.caught is not None:
                checkpoints.write_at(frame)
                raise Interrupted(guard.folder)
            if budget is not None and budget <= 0:
                break
    return frame


def _advance(sim, target: float, budget: int | None, checkpoints: Checkpoints) -> int | None:
    """Advance to ``target`` within ``budget`` steps (None: no limit); the budget left. A simulation
    failure names the checkpoint it leaves."""
    before = sim.engine.step_count
    try:
        sim.advance(target, max_steps=budget)
    except SimulationError as e:
        raise SimulationError(f"{e.message}{checkpoints.kept()}", time=e.time, step=e.step) from None
    return None if budget is None else budget - (sim.engine.step_count - before)


def _feed(sim, guard: "_FolderGuard", writers, index: int) -> None:
    guard.check(sim)
    snap = sim.snapshot()
    for writer in writers:
        writer.snapshot(index, snap)


def _finish(sim, folder: Path, digest: str, guard: "_FolderGuard", checkpoints: Checkpoints,
            produced: dict[str, list[str]], *, frames: int, started: float, video: bool, quiet: bool) -> RunResult:
    """The final checkpoint, the metrics, the record writers, the frame writers fed the stored snapshots,
    metrics.json and last the completion record; the table printed."""
    from workbench.analysis.summary import format_table, run_metrics

    design = sim.design
    guard.check(sim)
    produced[checkpoints.name] = checkpoints.finish()
    metrics, warnings = run_metrics(sim)
    metrics["wall_time"] = wallclock.perf_counter() - started
    metrics["design_hash"] = digest
    for writer in record_writers(folder, sim):
        produced[writer.name] = writer.finish()
    guard.check(sim)
    writers = frame_writers(folder, design, sim.info, sim.sensors, video=video, vtk=design.output.vtk, quiet=quiet)
    produced.update(replay(folder, sim.info, sim.sensors, writers))
    _close(folder, digest, metrics, writers, produced, frames=frames, guard=guard, sim=sim)
    if not quiet:
        print(format_table(metrics, f"\n{design.name}  ({folder})"))
        for w in warnings:
            print(f"  note: {w}")
    return RunResult(folder, metrics)


def _close(folder: Path, digest: str, metrics: dict, writers: list[Writer], produced: dict[str, list[str]], *,
           frames: int, guard: "_FolderGuard", sim=None) -> None:
    """metrics.json, with the frame writers' entries, then the completion record."""
    for writer in writers:
        metrics.update(writer.metrics)
    guard.check(sim)
    metrics_file = MetricsFile(folder, metrics)
    produced[metrics_file.name] = metrics_file.finish()
    _write_completion(folder, digest, frames=frames, metrics=metrics, produced=produced, guard=guard, sim=sim)


def _restore(sim, path: Path, digest: str) -> None:
    """Load the checkpoint ``path`` into ``sim``; a damaged file or one of another design is a UserError."""
    import zipfile

    try:
        with np.load(path) as ck:
            state = {k: ck[k] for k in ck.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise UserError(f"the checkpoint cannot be read ({type(error).__name__}: {str(error)[:200]}); it is "
                        f"damaged, e.g. cut short by a full disk or a crash while it was written. Delete it to "
                        f"restart the run from t = 0 with --resume, or rerun with --force", file=str(path)) from None
    if "design_hash" in state and bytes(np.asarray(state["design_hash"], np.uint8)).decode(errors="replace") != digest:
        raise UserError("this checkpoint was written by a run of another design (its design hash differs); "
                        "resume the folder it came from, or delete it to restart from t = 0", file=str(path))
    try:
        sim.restore(state)
    except Exception as error:  # missing arrays, other shapes, unreadable sensor records
        raise UserError(f"the checkpoint does not fit this design ({type(error).__name__}: {str(error)[:200]}); "
                        f"it is damaged or from another version of the workbench. Delete it to restart the run "
                        f"from t = 0 with --resume, or rerun with --force", file=str(path)) from None


class _FolderGuard:
    """Notices a run folder removed (or replaced) while the run writes into it, before writing any more."""

    def __init__(self, folder: Path, digest: str):
        self.folder = folder
        atomic_json(folder / STARTED, {"design_hash": digest})
        st = os.stat(folder)
        self.identity = (st.st_dev, st.st_ino)

    def check(self, sim=None) -> None:
        try:
            st = os.stat(self.folder)
            intact = (st.st_dev, st.st_ino) == self.identity and (self.folder / STARTED).is_file()
        except OSError:
            intact = False
        if not intact:
            where = {} if sim is None else {"time": sim.time, "step": sim.engine.step_count}
            raise SimulationError(f"the run folder {self.folder} was removed or replaced while the run was "
                                  "writing to it, so its results are incomplete; nothing in it counts as "
                                  "finished. Start the run again", **where)


def _file_record(path: Path, digest: bool = True) -> dict:
    record = {"size": path.stat().st_size}
    if digest:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        record["sha256"] = h.hexdigest()
    return record


def _write_completion(folder: Path, digest: str, *, frames: int, metrics: dict, produced: dict[str, list[str]],
                      guard: _FolderGuard, sim=None) -> None:
    """complete.json, the last file a run writes: the design hash, whether a video was made, every output
    with its size and sha256, and the files each writer produced. Fails (the folder then stays unfinished)
    if an output is missing."""
    outputs = {}
    for name in dict.fromkeys(name for files in produced.values() for name in files):
        try:
            outputs[name] = _file_record(folder / name)
        except OSError:
            guard.check(sim)
            raise SimulationError(f"the run folder {folder} lost {name} while the run was writing to it, so its "
                                  "results are incomplete; start the run again") from None
    guard.check(sim)
    atomic_json(folder / COMPLETE, {"design_hash": digest, "video": "video" in produced, "frames": frames,
                                    "simulated_time": metrics.get("simulated_time"), "outputs": outputs,
                                    "writers": produced})


def completion_record(folder: Path, digest: str) -> dict | None:
    """The completion record of ``folder`` if the folder is finished for the design of hash ``digest``:
    the record is there, names that hash, and every output it lists is there with its recorded size
    (metrics.json with its recorded sha256 too). None otherwise."""
    folder = Path(folder)
    try:
        record = json.loads((folder / COMPLETE).read_text(encoding="utf-8"))
        if record.get("design_hash") != digest:
            return None
        for name, entry in record["outputs"].items():
            if (folder / name).stat().st_size != entry["size"]:
                return None
        if _file_record(folder / "metrics.json")["sha256"] != record["outputs"]["metrics.json"]["sha256"]:
            return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return record


FRAME_OUTPUTS = {"vtk": "VTK files", "video": "video"}  # the frame writers, by name, as the log names them


def _reuse(folder: Path, design: Design, digest: str, want_video: bool, quiet: bool) -> RunResult | None:
    """The finished run in ``folder`` (the frame outputs this request wants and the run was made without
    written from its snapshots), or None when the folder has to be run (again)."""
    record = completion_record(folder, digest)
    if record is None:
        return None
    metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    missing = _missing_frame_outputs(record, design, want_video)
    if missing:
        what = " and the ".join(FRAME_OUTPUTS[name] for name in missing)
        log(f"rendering the {what} of finished run {folder} from its snapshots", quiet=quiet)
        _render_finished(folder, design, digest, record, metrics, missing, quiet)
    else:
        log(f"reusing finished run {folder} (use --force to rerun)", quiet=quiet)
    if not quiet:
        from workbench.analysis.summary import format_table

        print(format_table(metrics, f"\n{design.name}  ({folder}, reused)"))
    return RunResult(folder, metrics, reused=True)


def _missing_frame_outputs(record: dict, design: Design, want_video: bool) -> list[str]:
    """The frame writers this request wants that the finished run's record does not list."""
    made = record.get("writers")
    if made is None:  # a record from before writers were listed: VTK files were written with the video only
        made = FRAME_OUTPUTS if record.get("video") else {}
    wanted = [name for name, on in (("vtk", design.output.vtk), ("video", want_video)) if on]
    return [name for name in wanted if name not in made]


def _render_finished(folder: Path, design: Design, digest: str, record: dict, metrics: dict, missing: list[str],
                     quiet: bool) -> None:
    """Write the frame outputs ``missing`` of a finished run from its snapshots and record them."""
    from workbench.scene import build_scene

    _, info = build_scene(design)
    sensors = read_sensors(folder)
    (folder / COMPLETE).unlink()
    guard = _FolderGuard(folder, digest)
    writers = frame_writers(folder, design, info, sensors, video="video" in missing, vtk="vtk" in missing,
                            quiet=quiet)
    # a record from before writers were listed keeps its outputs as one group
    produced = dict(record.get("writers") or {"outputs": list(record["outputs"])})
    produced.update(replay(folder, info, sensors, writers))
    _close(folder, digest, metrics, writers, produced, frames=int(record["frames"]), guard=guard)


# ------------------------------------------------------------------------------------------- resume


def _comparable(resolved: dict) -> dict:
    """A resolved design as `design_hash` sees it (no description, no DXF location)."""
    data = json.loads(json.dumps(resolved))
    data.pop("description", None)
    if isinstance(data.get("part"), dict):
        data["part"]["dxf"] = None
    return data


def _flat(data, prefix: str = "") -> dict[str, object]:
    if isinstance(data, dict):
        out: dict[str, object] = {}
        for key, value in data.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out if out or not prefix else {prefix[:-1]: {}}
    return {prefix[:-1]: data}


def _short(value: object) -> str:
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


def design_differences(before: dict, after: dict) -> list[str]:
    """'key: a -> b' for each key whose value differs between two resolved designs (SI values)."""
    a, b = _flat(_comparable(before)), _flat(_comparable(after))
    return [f"{key}: {_short(a.get(key))} -> {_short(b.get(key))}" for key in sorted(set(a) | set(b))
            if a.get(key) != b.get(key)]


def check_resume(folder: Path, design: Design, digest: str) -> None:
    """Refuse to resume ``folder`` with a design other than the one it was started for."""
    recorded = None
    for name in (STARTED, COMPLETE):
        try:
            recorded = json.loads((folder / name).read_text(encoding="utf-8"))["design_hash"]
            break
        except (OSError, ValueError, KeyError, TypeError):
            continue
    try:
        stored = json.loads((folder / "design.resolved.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        stored = None
    differences = design_differences(stored, design.resolved_dict()) if isinstance(stored, dict) else []
    if recorded is None and not differences:
        return  # a folder from before started.json, with the same resolved design (or nothing to compare)
    if recorded == digest:
        return
    if not differences:
        differences = ["the content of the DXF file part.dxf (its bytes differ from the run's)"]
    shown = differences[:6] + ([f"and {len(differences) - 6} more"] if len(differences) > 6 else [])
    duration = any(d.startswith("run.duration:") for d in differences)
    raise UserError(
        "this run folder was started for another design, so it cannot be resumed with this one. Differences "
        f"(folder -> given, SI units): {'; '.join(shown)}. A resumed run continues the folder's own design: "
        f"resume with `workbench run - --resume {folder}`, or with the design file and --set options it was "
        "started with. To run the changed design, leave out --resume: it gets a folder of its own"
        + (". run.duration is part of the design (and of the folder's name), so a run of another duration is "
           "a new run, not a resumed one" if duration else ""), file=str(folder))
