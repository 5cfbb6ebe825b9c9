"""One Taichi runtime per process, initialised once (a second ti.init would invalidate every field), and
the one answer to how many CPU threads a run may use.

Taichi is imported when the runtime starts, so that asking for the thread count (scene building, study
planning) does not load it.
"""
from __future__ import annotations

import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

_state: dict[str, object] = {}
# Taichi's offline kernel cache (~/.cache/taichi) drops its least recently used quarter once it passes this
# size (Taichi's default is 100 MiB). One engine configuration's kernels take a few MiB, so a few designs,
# steppers and contact laws pass 100 MiB, and every run then recompiles what the last one evicted (minutes
# of compiling for seconds of stepping); at 1 GiB the kernels of every design in use stay cached.
OFFLINE_CACHE_BYTES = 1 << 30  # Taichi takes a 32-bit int here


def ensure_init(arch: str | None = None, precision: str | None = None, threads: int | None = None,
                profiler: bool = False) -> dict[str, object]:
    """Initialise Taichi on first call; later calls return the running configuration.

    A later call asking for a different arch or precision raises, because re-initialising would silently
    destroy the fields of every engine and renderer alive in this process; ``None`` accepts whatever is
    running (first call: cpu, f64). ``profiler`` turns on Taichi's kernel profiler (bench processes only:
    it times every task and slows stepping down).
    """
    import taichi as ti

    if _state:
        wanted = {"arch": arch or _state["arch"], "precision": precision or _state["precision"]}
        current = {k: _state[k] for k in wanted}
        if current != wanted:
            raise RuntimeError(
                f"Taichi is already running with {current}; this process cannot switch to {wanted}. "
                "Run the job in a new process (e.g. a separate `workbench run`)."
            )
        return dict(_state)
    arch, precision = arch or "cpu", precision or "f64"
    wanted = {"arch": arch, "precision": precision}
    arch_obj = {"cpu": ti.cpu, "cuda": ti.cuda, "gpu": ti.gpu, "vulkan": ti.vulkan}[arch]
    fp = {"f64": ti.f64, "f32": ti.f32}[precision]
    kwargs: dict[str, object] = dict(
        arch=arch_obj, default_fp=fp, offline_cache=True, log_level=ti.WARN, random_seed=0, fast_math=False,
        offline_cache_max_size_of_files=OFFLINE_CACHE_BYTES,
    )
    if threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = int(threads)
    if profiler:
        kwargs["kernel_profiler"] = True
    ti.init(**kwargs)
    _state.update(wanted, threads=threads, profiler=profiler)
    return dict(_state)


def _cores() -> int:
    """The CPU cores this process may run on (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # no affinity masks (macOS, Windows)
        return max(1, os.cpu_count() or 1)


def thread_count(threads: int | None = None) -> int:
    """How many CPU threads a run may use at once: ``threads`` (what the run asks for, e.g. run.threads) if
    given, else those of the running runtime (the cpu_max_num_threads it was started with), else all cores
    this process may run on, and never more than those cores: asking Taichi for 4 threads on 2 cores runs 2
    range-for chunks at a time, so 4 lanes would wait for 2 that start only when the first 2 end."""
    available = _cores()
    asked = threads or _state.get("threads")
    return max(1, min(int(asked or available), available))


def is_initialised() -> bool:
    return bool(_state)
