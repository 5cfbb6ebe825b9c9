"""The serial and the lanes stepper with and without busy processes: does a lanes engine keep up with one thread?

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_busy                  # 10k synthetic bed, 0 and 1 busy
    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_busy --busy 0 2 --steps 1000 --rounds 3

For each number of busy-looping Python processes (spawned, so nothing forks after ti.init), times the same
run of the settled-bed scene on one thread (EngineConfig.lanes=1) and on all threads (lanes), interleaved
round by round (the order of the two alternating): a load, ``--warm`` steps, then ``--steps`` timed steps.
Prints and writes (bench/results/busy.md and .json) the median rates, lanes/serial of the medians and the
median of every round's ratio (its two runs back to back), the same over warm and timed steps together (so
with the lanes engine's first launch after a load, on all lanes), how the lanes engine chose
(kernels/lane_choice.py): its stops (launches its lanes cut short by spinning too long at the barriers, and
probes of more lanes that lost), its probes (short launches on the other lane count) and the share of its
steps run on one lane, and the host's load average and CPU steal over the rounds. Target: lanes/serial no
lower than 1 by more than the noise, with a busy process as without.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from contextlib import contextmanager

from bench import bench_box2d, cases, timing
from kernels import engine as engine_module
from kernels.lane_choice import LaneChoice

TARGET = 0.95  # lanes/serial (median of the rounds' ratios) that counts as "not slower" on this shared host


@contextmanager
def busy(n: int):
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        time.sleep(0.2 if n else 0.0)  # let them start
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


class CountingChoice(LaneChoice):
    """The engine's lane choice, counting the steps run on each lane count (warm-up steps included)."""

    steps_by_lanes: dict[int, int] = {}

    def record(self, lanes: int, steps: int, seconds: float, stopped: bool, **timed) -> None:
        self.steps_by_lanes[lanes] = self.steps_by_lanes.get(lanes, 0) + steps
        super().record(lanes, steps, seconds, stopped, **timed)


def timed_run(engine, scene, warm: int, steps: int) -> tuple[float, float]:
    """(seconds of the ``steps`` timed steps, seconds of warm and timed steps) of one run from a fresh load."""
    engine.load(scene)
    t0 = time.perf_counter()
    engine.step(warm)
    t1 = time.perf_counter()
    engine.step(steps)
    t2 = time.perf_counter()
    if engine.counters()["alive"] != scene.n_particles:
        raise RuntimeError("particles left the domain during the bench")
    return t2 - t1, t2 - t0


def level(engines: dict, scene, n_busy: int, rounds: int, warm: int, steps: int) -> dict:
    """The rounds next to ``n_busy`` busy processes: rates, ratios, the lanes engine's choices, load, steal."""
    n = scene.n_particles
    rates: dict[str, list[float]] = {name: [] for name in engines}
    whole: dict[str, list[float]] = {name: [] for name in engines}
    steal: list[float] = []
    stops = probes = 0
    CountingChoice.steps_by_lanes = {}
    with busy(n_busy):
        load_before = os.getloadavg()[0]
        for k in range(rounds):
            before = timing.cpu_ticks()
            for name in (list(engines) if k % 2 == 0 else list(engines)[::-1]):
                eng = engines[name]
                timed, total = timed_run(eng, scene, warm, steps)
                rates[name].append(n * steps / timed)
                whole[name].append(n * (warm + steps) / total)
                if name == "lanes":
                    stops += eng.lane_choice.stops
                    probes += eng.lane_choice.probes
            after = timing.cpu_ticks()
            if before and after and after[1] > before[1]:
                steal.append((after[0] - before[0]) / (after[1] - before[1]))
        load_after = os.getloadavg()[0]
    by_lanes = CountingChoice.steps_by_lanes

    def ratios(table: dict[str, list[float]]) -> dict:
        s, l_ = statistics.median(table["serial"]), statistics.median(table["lanes"])
        rounds_ = [b / a for a, b in zip(table["serial"], table["lanes"])]
        return {"serial": s, "lanes": l_, "ratio": l_ / s, "ratio_by_round": statistics.median(rounds_),
                "rounds_serial": table["serial"], "rounds_lanes": table["lanes"], "rounds_ratio": rounds_}

    return {"busy": n_busy, "timed": ratios(rates), "with_first_launch": ratios(whole), "stops": stops,
            "probes": probes, "one_lane_share": by_lanes.get(1, 0) / max(1, sum(by_lanes.values())),
            "load_average": [load_before, load_after], "steal": steal}


def markdown(meta: dict, levels: list[dict]) -> str:
    lines = [f"## Lanes vs serial next to busy processes: {meta['particles']} disks, {meta['lanes']} lanes, "
             f"{meta['rounds']} interleaved rounds of a load, {meta['warm']} + {meta['steps']} steps", "",
             "particle-steps per second (median of rounds); lanes/serial of the medians, and by round: the median "
             "of each round's ratio (its two runs back to back); timed: the timed steps, with first launch: the "
             "warm and timed steps, so the lanes engine's first launch after the load (on all lanes) too", "",
             "| busy processes | serial | lanes | lanes/serial | by round | with first launch, by round | "
             "stops | probes | steps on one lane | load average (start, end) | CPU steal |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for lv in levels:
        t, w = lv["timed"], lv["with_first_launch"]
        steal = (f"{100 * statistics.median(lv['steal']):.0f} % ({100 * max(lv['steal']):.0f} %)"
                 if lv["steal"] else "—")
        lines.append(f"| {lv['busy']} | {t['serial']:.3g} | {t['lanes']:.3g} | {t['ratio']:.2f} | "
                     f"{t['ratio_by_round']:.2f} | {w['ratio_by_round']:.2f} | {lv['stops']} | {lv['probes']} | "
                     f"{100 * lv['one_lane_share']:.0f} % | {lv['load_average'][0]:.1f}, "
                     f"{lv['load_average'][1]:.1f} | {steal} |")
    lines += ["", f"Target: lanes/serial by round >= {TARGET} with and without a busy process (not slower than "
              "one thread, within the noise of a shared host)."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--warm", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--busy", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--name", default="busy", help="results file name (bench/results/NAME.md/json)")
    args = ap.parse_args(argv)
    from kernels.runtime import ensure_init, thread_count

    ensure_init()
    engine_module.LaneChoice = CountingChoice  # what Engine.load builds
    lanes = thread_count()
    scene = cases.box_scene(bench_box2d.synthetic_state(args.particles))
    engines = {"serial": timing.bench_engine(scene.n_particles, serial=True, lanes=1, threads=lanes),
               "lanes": timing.bench_engine(scene.n_particles, serial=True, lanes=lanes, threads=lanes)}
    for eng in engines.values():  # compile outside the timing
        timed_run(eng, scene, 10, 10)
    engines["lanes"].load(scene)
    engines["lanes"].lane_choice.lanes = 1  # and the serial kernel that the lanes engine runs on one lane
    engines["lanes"].step(10)
    meta = {"particles": scene.n_particles, "lanes": lanes, "rounds": args.rounds, "warm": args.warm,
            "steps": args.steps}
    levels = []
    for n_busy in args.busy:
        levels.append(level(engines, scene, n_busy, args.rounds, args.warm, args.steps))
        lv = levels[-1]
        print(f"busy {n_busy}: lanes/serial {lv['timed']['ratio_by_round']:.2f} by round "
              f"{[f'{r:.2f}' for r in lv['timed']['rounds_ratio']]}, with first launch "
              f"{lv['with_first_launch']['ratio_by_round']:.2f}; stops {lv['stops']}, probes {lv['probes']}, "
              f"load {lv['load_average'][0]:.1f}", flush=True)
    timing.RESULTS.mkdir(parents=True, exist_ok=True)
    payload = {"machine": {"node": platform.node(), "cpus": os.cpu_count(), "python": platform.python_version()},
               "time": time.strftime("%Y-%m-%dT%H:%M:%S"), **meta, "target": TARGET, "levels": levels}
    (timing.RESULTS / f"{args.name}.json").write_text(json.dumps(payload, indent=2))
    md = markdown(meta, levels)
    (timing.RESULTS / f"{args.name}.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
