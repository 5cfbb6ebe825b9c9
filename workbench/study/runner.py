"""Running the variants of a study: in spawned local worker processes, or on a Dask cluster.

A study folder holds ``runs/<variant>/`` (each run's own folder, written by the run function) and
``records/<variant>.json`` (what the study needs from a finished run: its values, overrides and metrics).
A run counts as finished when its record exists with the same overrides, or its folder holds the
completion record ``complete.json`` (the run writes it last, after ``metrics.json``); finished runs are
never run again, so a study killed at any moment and started again only runs what is missing.

The function sent to workers (`run_variant`) takes plain data only -- paths and override strings -- so it
pickles for a process pool and for Dask alike.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from kernels.runtime import thread_count
from workbench.errors import UserError
from workbench.files import atomic_json
from workbench.study.sampling import Variant, variants
from workbench.study.spec import Study, load_study

DEFAULT_RUN_FUNCTION = "workbench.run:run_design"
# Taichi has one runtime per process: runs sharing a process (Dask worker threads) take turns
_ONE_RUN_AT_A_TIME = threading.Lock()
SCHEDULER_TIMEOUT = "20s"  # how long to wait for a Dask scheduler to answer
_stopping = False  # set in a local worker by Ctrl-C: it starts no further runs


def _stop_on_interrupt(signum: int, frame: Any) -> None:
    global _stopping
    _stopping = True
    raise KeyboardInterrupt


PARENT_POLL_S = 0.5  # how often a local worker checks that the study that started it is still alive


def _watch_parent(parent: int) -> None:
    """Exit as soon as the study process ``parent`` is gone (killed with SIGKILL, no handler ran): else the
    worker, orphaned, would hold its memory for ever. Its files are written atomically, so none is half."""
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(PARENT_POLL_S)


def _die_with_parent() -> None:
    """Linux: ask the kernel to SIGKILL this process when its parent dies. Immediate even while a Taichi
    kernel compiles and holds the GIL (the polling thread then waits for it)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _local_worker_started(parent: int | None = None) -> None:
    """Initializer of local workers: Ctrl-C (sent to the whole process group) stops the worker's queue; the
    worker exits when its parent ``parent`` (the study's process id) does."""
    signal.signal(signal.SIGINT, _stop_on_interrupt)
    if parent is not None:
        _die_with_parent()
        # everywhere, and for a parent that died before the line above: poll
        threading.Thread(target=_watch_parent, args=(parent,), name="watch-parent", daemon=True).start()


@dataclass
class StudyResult:
    """What a study run produced: its folder, tables and report, and how many runs did what."""

    name: str
    folder: Path
    total: int
    finished: int  # runs with results, before and after this call
    ran: int  # runs executed by this call
    skipped: int  # runs already finished before this call
    failed: dict[str, str] = field(default_factory=dict)  # variant name -> error message
    interrupted: bool = False  # stopped by Ctrl-C; started again, the study continues
    table: Path | None = None
    report: Path | None = None
    plots: list[Path] = field(default_factory=list)


def default_out(study: Study) -> Path:
    """``studies/<name>`` under the current folder."""
    return Path.cwd() / "studies" / study.name


def record_path(out: Path, variant: Variant) -> Path:
    return out / "records" / f"{variant.name}.json"


def run_folder(out: Path, variant: Variant) -> Path:
    return out / "runs" / variant.name


def _record(variant: Variant, metrics: dict[str, Any], folder: Path, reused: bool) -> dict[str, Any]:
    return {"name": variant.name, "values": variant.values, "replicate": variant.replicate,
            "sample": variant.sample, "overrides": list(variant.overrides), "metrics": metrics,
            "folder": str(folder), "reused": reused}


def finished_record(out: Path, variant: Variant) -> dict[str, Any] | None:
    """The record of ``variant``'s finished run, or None when it still has to run.

    A record written for other overrides (the study's ``set`` changed) does not count. A run folder with
    ``complete.json`` but no record (killed between the two writes) gets its record now.
    """
    path = record_path(out, variant)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        record = None
    if record is not None and record.get("overrides") == list(variant.overrides):
        return record
    metrics_file = run_folder(out, variant) / "metrics.json"
    if record is None and metrics_file.is_file() and (metrics_file.parent / "complete.json").is_file():
        try:
            metrics = json.loads(metrics_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        record = _record(variant, metrics, run_folder(out, variant), reused=True)
        atomic_json(path, record)
        return record
    return None


def _load_function(dotted_name: str) -> Callable[..., Any]:
    module_name, _, attribute = dotted_name.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError) as error:
        raise UserError(f"cannot load the run function {dotted_name!r} ({error}); give it as "
                        "'package.module:function'") from None


def run_variant(task: dict[str, Any]) -> dict[str, Any]:
    """Run one variant (in a worker process) and write its record; plain data in, plain data out.

    ``task``: design (path), overrides (the variant's), extra_overrides (e.g. run.threads, not recorded),
    folder, record, variant (name, values, replicate, sample), force, run_function. Returns
    ``{"status": "finished", "record": {...}}``, ``{"status": "failed", "error": "..."}`` or, after Ctrl-C,
    ``{"status": "cancelled"}``.
    """
    from workbench.config import load_design

    variant = Variant(task["variant"]["name"], task["variant"]["values"], task["variant"]["replicate"],
                      task["variant"]["sample"], tuple(task["overrides"]))
    global _stopping
    cancelled = {"status": "cancelled", "name": variant.name}
    with _ONE_RUN_AT_A_TIME:
        if _stopping:
            return cancelled
        try:
            run = _load_function(task["run_function"])
            design = load_design(task["design"], list(task["overrides"]) + list(task["extra_overrides"]),
                                 command_line=False)  # a plain number in a study file is SI
            result = run(design, Path(task["folder"]), video=design.output.video, force=task["force"],
                         quiet=True, progress=False)
        except KeyboardInterrupt:
            _stopping = True
            return cancelled
        except Exception as error:  # one bad run must not end the study: it is reported and rerun next time
            if type(error).__name__ == "Interrupted":  # the run caught Ctrl-C itself and wrote a checkpoint
                _stopping = True
                return cancelled
            detail = str(error) if isinstance(error, UserError) else traceback.format_exc(limit=4)
            return {"status": "failed", "name": variant.name, "error": f"{type(error).__name__}: {detail}"}
        record = _record(variant, dict(result.metrics), Path(result.folder), bool(result.reused))
        atomic_json(Path(task["record"]), record)
        return {"status": "finished", "name": variant.name, "record": record}


def _task(study: Study, out: Path, variant: Variant, extra: list[str], run_function: str) -> dict[str, Any]:
    stale = record_path(out, variant).is_file()  # a record for other overrides: run again, do not reuse
    return {"design": str(study.design_path), "overrides": list(variant.overrides), "extra_overrides": extra,
            "folder": str(run_folder(out, variant)), "record": str(record_path(out, variant)),
            "variant": {"name": variant.name, "values": variant.values, "replicate": variant.replicate,
                        "sample": variant.sample},
            "force": stale, "run_function": run_function}


def _local_results(tasks: list[dict[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    context = multiprocessing.get_context("spawn")  # never fork: Taichi's runtime does not survive it
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_local_worker_started,
                             initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(run_variant, task): task for task in tasks}
        try:
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as error:  # the worker process died (killed, out of memory, crashed)
                    yield {"status": "failed", "name": futures[future]["variant"]["name"],
                           "error": f"the worker process died ({type(error).__name__}: {error})"}
        finally:  # on Ctrl-C, start no more runs; the running ones checkpoint and stop on their own SIGINT
            pool.shutdown(wait=False, cancel_futures=True)


def _dask_results(tasks: list[dict[str, Any]], scheduler: str) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise UserError("--scheduler needs dask.distributed; install it with pip install 'dask[distributed]'") \
            from None
    try:
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as error:
        raise UserError(f"cannot reach the Dask scheduler {scheduler!r} ({error}); start one with "
                        "'dask scheduler' and workers with 'dask worker tcp://HOST:PORT', and check the "
                        "address") from None
    try:
        futures = {client.submit(run_variant, task, pure=False, key=f"study-run-{task['variant']['name']}-"
                                 f"{os.getpid()}-{index}"): task for index, task in enumerate(tasks)}
        for future in dask_completed(list(futures)):
            try:
                yield future.result()
            except Exception as error:
                yield {"status": "failed", "name": futures[future]["variant"]["name"],
                       "error": f"the Dask task failed ({type(error).__name__}: {error})"}
    finally:
        client.close()


def _progress(results: Iterable[dict[str, Any]], total: int, initial: int, quiet: bool) -> Iterator[dict]:
    if quiet:
        yield from results
        return
    from tqdm import tqdm

    with tqdm(total=total, initial=initial, unit="run", desc="study") as bar:
        for result in results:
            if result["status"] == "cancelled":
                continue
            bar.update(1)
            if result["status"] == "failed":
                bar.write(f"run {result['name']} failed: {result['error'].splitlines()[0]}")
            yield result


def execute(study: Study, out: Path, *, workers: int | None = None, scheduler: str | None = None,
            quiet: bool = False, run_function: str = DEFAULT_RUN_FUNCTION) -> StudyResult:
    """Run every unfinished variant of ``study`` into ``out``; the tables are made by `run_study`."""
    runs = variants(study)
    pending = [variant for variant in runs if finished_record(out, variant) is None]
    result = StudyResult(study.name, out, total=len(runs), finished=len(runs) - len(pending), ran=0,
                         skipped=len(runs) - len(pending))
    if not pending:
        return result
    if scheduler is not None:
        tasks = [_task(study, out, variant, [], run_function) for variant in pending]
        results = _dask_results(tasks, scheduler)
    else:
        cores = thread_count()
        count = max(1, min(workers or cores, len(pending)))
        threads = [f"run.threads={max(1, cores // count)}"]
        tasks = [_task(study, out, variant, threads, run_function) for variant in pending]
        results = _local_results(tasks, count)
    try:
        for outcome in _progress(results, len(runs), result.finished, quiet):
            if outcome["status"] == "finished":
                result.ran += 1
                result.finished += 1
            elif outcome["status"] == "failed":
                result.failed[outcome["name"]] = outcome["error"]
    except KeyboardInterrupt:
        result.interrupted = True  # the caller still writes the tables of the runs that finished
    return result


def check_workers(workers: int | None) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise UserError(f"--workers must be a whole number of at least 1, got {workers!r}")


__all__ = ["DEFAULT_RUN_FUNCTION", "StudyResult", "default_out", "execute", "finished_record", "load_study",
           "run_variant"]
