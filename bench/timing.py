"""Timing both engines on one case and writing the result table (Markdown) and JSON in bench/results/."""
from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from bench import peer_lammps
from kernels.scene import Scene

RESULTS = Path(__file__).resolve().parent / "results"
WORK = Path(os.environ.get("BENCH_WORK", "/tmp/seed_dem_bench"))


@dataclass
class CaseResult:
    case: str
    particles: int
    steps: int
    ours: list[float] = field(default_factory=list)  # particle-steps/s per repeat
    lammps_1: list[float] = field(default_factory=list)
    lammps_2: list[float] = field(default_factory=list)
    rebuilds: int = 0
    stepper: str = ""  # stepper_name(): "serial", "lanes, N threads" or "parallel, N threads"
    steal: list[float] = field(default_factory=list)  # per round: the share of CPU time the host took away
    touching: float | None = None  # of the state both codes start from (``settledness``)
    rms_speed: float | None = None

    @staticmethod
    def _median(xs: list[float]) -> float | None:
        return statistics.median(xs) if xs else None

    def by_round(self, peer: list[float]) -> float | None:
        """The median over the rounds of ours / peer, each round's runs taken back to back (``time_case``):
        on a VM whose speed drifts over minutes, a ratio within a round compares like with like, where the
        ratio of the two medians can pair a fast spell of one code with a slow spell of the other."""
        pairs = [a / b for a, b in zip(self.ours, peer) if b]
        return self._median(pairs)

    def summary(self) -> dict[str, float | None]:
        ours, l1, l2 = (self._median(x) for x in (self.ours, self.lammps_1, self.lammps_2))
        return {"ours": ours, "lammps_1": l1, "lammps_2": l2,
                "ratio_1": ours / l1 if ours and l1 else None, "ratio_2": ours / l2 if ours and l2 else None,
                "ratio_2_by_round": self.by_round(self.lammps_2),
                "seconds_per_particle_step": 1.0 / ours if ours else None}


def settledness(state: peer_lammps.DataFile) -> tuple[float, float]:
    """Touching pairs per disk and the rms speed (m/s) of a bench state: how settled the timed bed is. The
    cost of a step follows the touching pairs, so a bed still bouncing after its settling run times cheaper
    work than a settled one (both codes alike)."""
    from scipy.spatial import cKDTree

    pos = np.asarray(state.position, dtype=float)[:, :2]
    radius = 0.5 * np.asarray(state.diameter, dtype=float)
    n = len(pos)
    if n == 0:
        return 0.0, 0.0
    pairs = cKDTree(pos).query_pairs(2.0 * float(radius.max()), output_type="ndarray")
    gap = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1) - radius[pairs[:, 0]] - radius[pairs[:, 1]]
    speed2 = (np.asarray(state.velocity, dtype=float)[:, :2] ** 2).sum(axis=1)
    return float((gap < 0.0).sum()) / n, float(np.sqrt(speed2.mean()))


def prepare_state(deck: str, tag: str, variables: dict[str, object], ranks: int = 2) -> Path:
    """Settle the case once with LAMMPS (mode=prep) and cache its data file under $BENCH_WORK/<tag>/."""
    workdir = WORK / tag
    state = workdir / "settled.data"
    if not state.exists():
        print(f"[prep] settling {tag} with LAMMPS ({ranks} ranks) ...", flush=True)
        t0 = time.perf_counter()
        peer_lammps.run_deck(deck, {"mode": "prep", "init": "init.data", "state": "settled.data", **variables},
                             workdir, ranks=ranks)
        print(f"[prep] {tag} settled in {time.perf_counter() - t0:.0f} s", flush=True)
    return state


def time_lammps(deck: str, tag: str, state: Path, steps: int, ranks: int) -> float:
    """One timed LAMMPS run of the case (``nwarm`` untimed, then ``steps`` timed steps from the settled state)
    on ``ranks`` MPI ranks: particle-steps per second of its "Loop time"."""
    log = peer_lammps.run_deck(deck, {"mode": "bench", "state": state.name, "nrun": steps}, WORK / tag,
                               ranks=ranks)
    seconds, n_steps, atoms = peer_lammps.timed_loop(log)
    return atoms * n_steps / seconds


def lammps_runs(deck: str, tag: str, state: Path, steps: int) -> Callable[[int], float]:
    """``runs(ranks)``: one timed LAMMPS run of the case on that many ranks (for ``time_case``)."""
    return lambda ranks: time_lammps(deck, tag, state, steps, ranks)


def engine_arguments(ap, name: str) -> None:
    """Options every engine-vs-LAMMPS bench takes."""
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--stepper", choices=["auto", "serial", "lanes", "parallel"], default="auto",
                    help="auto: what `workbench run` picks for the case's size (workbench.scene.choose_stepper); "
                         "serial: one single-threaded launch per step(n); lanes: that launch on --threads "
                         "threads; parallel: a parallel loop per phase on --threads threads")
    ap.add_argument("--serial", dest="stepper", action="store_const", const="serial", help="= --stepper serial")
    ap.add_argument("--precision", default="f64")
    ap.add_argument("--peaks", action="store_true",
                    help="also track each disk's peak contact force and impact energy (the seed-damage indices; "
                         "the LAMMPS decks compute neither, so the bench leaves them out by default)")
    ap.add_argument("--clumps", action="store_true",
                    help="the engine built for clumps (EngineConfig.clumps=True) although every bench particle "
                         "is one disk: pebble poses and lever arms as a seed-shape run pays them")
    ap.add_argument("--no-lammps", action="store_true", help="time this engine only")
    ap.add_argument("--name", default=name, help="results file name (bench/results/NAME.md/json)")


def bench_engine(n: int, arch: str = "cpu", precision: str = "f64", threads: int | None = 2,
                 neighbors: int = 12, serial: bool = False, lanes: int = 1, clumps: bool = False,
                 peaks: bool = False, normal: str = "linear", bonds: bool = False):
    """An engine sized for an n-disk bench case with a few walls (one per process and configuration). The
    bench cases are disks, so by default the engine is built for disks (``clumps=False``, what `workbench
    run` builds for a design whose seeds are disks) and without the damage peaks (LAMMPS computes none)."""
    from kernels.config import EngineConfig
    from kernels.engine import shared_engine

    cfg = EngineConfig(particles=n, primitives=8, bodies=2, materials=2, neighbors=neighbors, wall_neighbors=4,
                       cells=1 << 22, chunks=16, serial=serial, lanes=lanes, clumps=clumps, peaks=peaks,
                       normal=normal, bonds=bonds)
    return shared_engine(cfg, arch=arch, precision=precision, threads=threads)


def time_engine(engine, scene: Scene, steps: int, warm: int = 200) -> tuple[float, int]:
    """One timed run of ``steps`` steps from a fresh load of the scene and ``warm`` untimed steps (the first
    run compiles): the stretch of the trajectory that each LAMMPS run times (``nwarm`` untimed and ``nrun``
    timed steps from the settled state). Consecutive blocks of one run would time later stretches instead,
    and a turning drum gets slower as its flow develops. Returns the rate and the run's rebuilds."""
    engine.load(scene)
    engine.step(warm)
    t0 = time.perf_counter()
    engine.step(steps)
    rate = scene.n_particles * steps / (time.perf_counter() - t0)
    counters = engine.counters()
    if counters["alive"] != scene.n_particles:
        raise RuntimeError(f"{scene.n_particles - counters['alive']} particles left the domain during the bench")
    return rate, counters["rebuilds"]


def cpu_ticks(stat: str = "/proc/stat") -> tuple[int, int] | None:
    """(steal, total) CPU ticks since boot from Linux's /proc/stat, None elsewhere. On a VM "steal" is the
    time the host ran something else while this guest wanted the CPU: a round of a bench that lost a tenth
    of its time this way reads slow for reasons no code change explains."""
    try:
        with open(stat) as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu" or len(fields) < 9:
        return None
    ticks = [int(x) for x in fields[1:]]
    return ticks[7], sum(ticks[:8])  # user nice system idle iowait irq softirq steal (guest time is in user)


def time_case(result: CaseResult, engine, scene: Scene, steps: int, repeats: int,
              lammps: Callable[[int], float] | None) -> None:
    """Fill ``result``: this engine, then LAMMPS on 1 and on 2 ranks (``lammps(ranks)``: one timed run),
    ``repeats`` times over. Interleaved, a slow spell of a shared VM slows all three rather than one."""
    for k in range(repeats):
        before = cpu_ticks()
        try:
            rate, result.rebuilds = time_engine(engine, scene, steps)
        except Exception:
            print(f"[ours] {result.case}: repeat {k + 1} of {repeats} failed after the rates {result.ours}",
                  flush=True)
            raise
        result.ours.append(rate)
        if lammps is not None:
            result.lammps_1.append(lammps(1))
            result.lammps_2.append(lammps(2))
        after = cpu_ticks()
        if before and after and after[1] > before[1]:
            result.steal.append((after[0] - before[0]) / (after[1] - before[1]))
    print(f"[ours] {result.case}: {result.ours}", flush=True)
    if lammps is not None:
        print(f"[lammps 1] {result.case}: {result.lammps_1}", flush=True)
        print(f"[lammps 2] {result.case}: {result.lammps_2}", flush=True)


def _fmt(x: float | None, spec: str = ".3g") -> str:
    return "—" if x is None else format(x, spec)


def stepper_for(args, particles: int) -> tuple[bool, int]:
    """(serial, lanes) of this case's engine, per --stepper (auto: the workbench's own choice)."""
    from workbench.scene import choose_stepper

    return choose_stepper(args.arch, particles, args.threads, args.stepper)


def stepper_name(serial: bool, lanes: int, threads: int) -> str:
    """How an engine steps, for the tables: serial, "lanes, N threads" or "parallel, N threads"."""
    if lanes > 1:
        return f"lanes, {lanes} threads"
    return "serial" if serial else f"parallel, {threads} threads"


def engine_label(args) -> str:
    """How our engine ran: the stepper the workbench picks per size, the serial one or the parallel one, and
    what it computes beyond the LAMMPS deck's work."""
    label = {"auto": "stepper as `workbench run` picks it", "serial": "serial stepper",
             "lanes": f"lanes stepper, {args.threads} threads"}.get(args.stepper, f"{args.threads} threads")
    extras = [name for name, on in (("clump build", args.clumps), ("damage peaks", args.peaks)) if on]
    return label + "".join(f", {e}" for e in extras)


def engine_extra(args) -> dict:
    """The engine's settings for a results JSON."""
    return {"arch": args.arch, "precision": args.precision, "threads": args.threads, "stepper": args.stepper,
            "clumps": args.clumps, "peaks": args.peaks}


def markdown(results: list[CaseResult], title: str, label: str = "2 threads") -> str:
    lines = [f"## {title}", "",
             "particle-steps per second (median of repeats); ratio = ours / LAMMPS (of the medians; by round: "
             "the median of each round's ratio, its three runs back to back)", "",
             f"| case | N | steps | stepper | ours ({label}) | LAMMPS 1 rank | LAMMPS 2 ranks | ours/L1 | "
             "ours/L2 | ours/L2 by round | rebuilds | touching pairs per disk | rms speed (m/s) | CPU steal |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        s = r.summary()
        lines.append(f"| {r.case} | {r.particles} | {r.steps} | {r.stepper or '—'} | {_fmt(s['ours'])} | "
                     f"{_fmt(s['lammps_1'])} | "
                     f"{_fmt(s['lammps_2'])} | {_fmt(s['ratio_1'], '.2f')} | {_fmt(s['ratio_2'], '.2f')} | "
                     f"{_fmt(s['ratio_2_by_round'], '.2f')} | {r.rebuilds} | {_fmt(r.touching, '.2f')} | "
                     f"{_fmt(r.rms_speed, '.3f')} | {_steal(r.steal)} |")
    return "\n".join(lines) + "\n"


def _steal(shares: list[float]) -> str:
    """The rounds' CPU steal as "median (max)" in per cent."""
    if not shares:
        return "—"
    return f"{100 * statistics.median(shares):.0f} % ({100 * max(shares):.0f} %)"


def _case_json(r: CaseResult) -> dict:
    """A case for the results JSON: its medians and ratios, and every repeat under ``*_repeats`` (the
    medians take the plain names ``ours``, ``lammps_1``, ``lammps_2``)."""
    fields = asdict(r)
    repeats = {f"{name}_repeats": fields.pop(name) for name in ("ours", "lammps_1", "lammps_2")}
    return {**fields, **r.summary(), **repeats}


def flatness(results: list[CaseResult]) -> float | None:
    """The dearest over the cheapest cost per particle-step among the cases (medians): 1.0 is flat."""
    rates = [r.summary()["ours"] for r in results]
    rates = [x for x in rates if x]
    return max(rates) / min(rates) if len(rates) > 1 else None


def write_results(name: str, results: list[CaseResult], title: str, extra: dict | None = None,
                  label: str = "2 threads", notes: list[str] | None = None) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    payload = {"machine": {"node": platform.node(), "cpus": os.cpu_count(), "python": platform.python_version()},
               "time": time.strftime("%Y-%m-%dT%H:%M:%S"), **(extra or {}),
               "cases": [_case_json(r) for r in results]}
    (RESULTS / f"{name}.json").write_text(json.dumps(payload, indent=2))
    md = markdown(results, title, label) + "".join(f"\n{line}\n" for line in notes or [])
    (RESULTS / f"{name}.md").write_text(md)
    print(md)
    return RESULTS / f"{name}.json"
