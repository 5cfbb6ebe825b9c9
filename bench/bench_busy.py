"""The serial and the lanes stepper next to busy processes: does a lanes engine keep up with one thread?

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_busy                 # 10k synthetic bed, 1 busy process
    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_busy --busy 0 2 --steps 1000 --rounds 3

For each number of busy-looping Python processes (spawned, so nothing forks after ti.init), times the same
steps of the settled-bed scene on one thread (EngineConfig.lanes=1) and on all threads (lanes), interleaved
round by round, and prints the median rates, lanes/serial of the medians and of every round (each round's
two runs back to back), and how the lanes engine chose (kernels/lane_choice.py): its stops (launches its
lanes cut short by spinning too long at the barriers, and probes of more lanes that lost), its probes (short
launches on the other lane count) and the share of its steps run on one lane. The ratio should not drop
below 1 by more than the noise.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from contextlib import contextmanager

from bench import bench_box2d, cases, timing
from kernels import engine as engine_module
from kernels.lane_choice import LaneChoice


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


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--busy", type=int, nargs="+", default=[1])
    args = ap.parse_args(argv)
    from kernels.runtime import ensure_init, thread_count

    ensure_init()
    engine_module.LaneChoice = CountingChoice  # what Engine.load builds
    lanes = thread_count()
    scene = cases.box_scene(bench_box2d.synthetic_state(args.particles))
    engines = {"serial": timing.bench_engine(scene.n_particles, serial=True, lanes=1, threads=lanes),
               "lanes": timing.bench_engine(scene.n_particles, serial=True, lanes=lanes, threads=lanes)}
    for eng in engines.values():  # compile outside the timing
        timing.time_engine(eng, scene, 10, warm=10)
    engines["lanes"].load(scene)
    engines["lanes"].lane_choice.lanes = 1  # and the serial kernel that the lanes engine runs on one lane
    engines["lanes"].step(10)
    print(f"{scene.n_particles} disks, {args.steps} steps a round, {lanes} lanes; particle-steps/s (median)")
    for n_busy in args.busy:
        rates: dict[str, list[float]] = {name: [] for name in engines}
        stops = probes = 0
        steps_by_lanes = CountingChoice.steps_by_lanes = {}
        with busy(n_busy):
            for _ in range(args.rounds):
                for name, eng in engines.items():
                    rate, _rebuilds = timing.time_engine(eng, scene, args.steps, warm=50)
                    rates[name].append(rate)
                    if name == "lanes":
                        stops += eng.lane_choice.stops
                        probes += getattr(eng.lane_choice, "probes", 0)  # (choices without probe counts: 0)
        s, l_ = statistics.median(rates["serial"]), statistics.median(rates["lanes"])
        one = steps_by_lanes.get(1, 0) / max(1, sum(steps_by_lanes.values()))
        by_round = [f"{b / a:.2f}" for a, b in zip(rates["serial"], rates["lanes"])]
        print(f"busy {n_busy}: serial {s:.3g}  lanes {l_:.3g}  lanes/serial {l_ / s:.2f}, by round {by_round}  "
              f"(lanes: stops {stops}, probes {probes}, steps on one lane {100 * one:.0f} %; rounds serial "
              f"{[f'{r:.3g}' for r in rates['serial']]} lanes {[f'{r:.3g}' for r in rates['lanes']]})", flush=True)


class CountingChoice(LaneChoice):
    """The engine's lane choice, counting the steps run on each lane count (warm-up steps included)."""

    steps_by_lanes: dict[int, int] = {}

    def record(self, lanes: int, steps: int, seconds: float, stopped: bool, **timed) -> None:
        self.steps_by_lanes[lanes] = self.steps_by_lanes.get(lanes, 0) + steps
        super().record(lanes, steps, seconds, stopped, **timed)


if __name__ == "__main__":
    main()
