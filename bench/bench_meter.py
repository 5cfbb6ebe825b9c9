"""The default seed meter (designs/cell_wheel_meter.yaml) as `workbench run` steps it, without files or video.

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_meter [DESIGN.yaml] [--set key=value ...] [--duration 2]

No LAMMPS deck matches a seed meter (moving cell wheel, inlet, release line), so there is no peer ratio: the
bench reports what a designer waits for. For each stepper (the single-launch one on one thread, "serial", on all
cores, "lanes", and the parallel one; workbench.scene.choose_stepper says which `workbench run` takes) it runs
a warm-up, then ``--duration`` simulated seconds frame by frame (``Simulation.advance`` per output frame, as
``workbench.run`` does) and prints: seeds alive, steps per second, particle-steps per second, the real-time
factor (simulated / wall seconds), and the share of the wall time spent in the engine's step against the
host side (inlet feeding, sensors, health checks). Writes bench/results/NAME.md and .json.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_DESIGN = Path(__file__).resolve().parents[1] / "designs" / "cell_wheel_meter.yaml"


def time_meter(path: Path, overrides: list[str], stepper: str, warmup: float, duration: float) -> dict:
    """One stepper on one design: the figures of the table (see the module docstring)."""
    from bench.timing import stepper_name
    from kernels.runtime import thread_count
    from workbench.config import load_design
    from workbench.simulation import Simulation

    design = load_design(path, [*overrides, f"run.stepper={stepper}"])
    sim = Simulation(design)
    interval = design.output.snapshot_interval or 1.0 / design.output.fps
    engine = sim.engine
    stepped = {"seconds": 0.0}
    step = engine.step

    def timed_step(n):
        started = time.perf_counter()
        try:
            return step(n)
        finally:
            stepped["seconds"] += time.perf_counter() - started

    frame = 0
    while (frame + 1) * interval <= warmup + 1e-12:  # compile (or load the offline cache), fill the hopper
        frame += 1
        sim.advance(frame * interval)
    engine.step = timed_step
    t0, s0 = sim.time, engine.step_count
    particle_steps, alive = 0, []
    started = time.perf_counter()
    while sim.time < t0 + duration - 1e-12:
        frame += 1
        before = engine.step_count
        sim.advance(frame * interval)
        count = engine.counters()["alive"]
        alive.append(count)
        particle_steps += count * (engine.step_count - before)
    wall = time.perf_counter() - started
    engine.step = step
    steps = engine.step_count - s0
    return {
        "stepper": stepper_name(engine.config.serial, engine.config.lanes, thread_count()),
        "seeds_alive_mean": float(sum(alive) / len(alive)), "seeds_alive_max": int(max(alive)),
        "dt": engine.dt, "steps": steps, "simulated_s": sim.time - t0, "wall_s": wall,
        "steps_per_s": steps / wall, "particle_steps_per_s": particle_steps / wall,
        "realtime_factor": (sim.time - t0) / wall, "engine_share": stepped["seconds"] / wall,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("design", nargs="?", default=str(DEFAULT_DESIGN))
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="override key=value")
    parser.add_argument("--warmup", type=float, default=1.0, help="simulated seconds before timing (default 1)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds timed (default 2)")
    parser.add_argument("--stepper", choices=["all", "auto", "serial", "lanes", "parallel"], default="all",
                        help="all: serial, lanes and parallel in turn; auto: what `workbench run` picks")
    parser.add_argument("--name", default="meter", help="results file name (bench/results/NAME.md/json)")
    args = parser.parse_args(argv)
    steppers = ["serial", "lanes", "parallel"] if args.stepper == "all" else [args.stepper]
    rows = [time_meter(Path(args.design), args.overrides, s, args.warmup, args.duration) for s in steppers]

    header = ("| stepper | seeds alive (mean / max) | dt (us) | steps/s | particle-steps/s | real-time factor | "
              "engine share |")
    table = [header, "|---|---|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| {r['stepper']} | {r['seeds_alive_mean']:.0f} / {r['seeds_alive_max']} | "
                     f"{r['dt'] * 1e6:.2f} | {r['steps_per_s']:.3g} | {r['particle_steps_per_s']:.3g} | "
                     f"{r['realtime_factor']:.2f} | {100 * r['engine_share']:.0f} % |")
    title = (f"# Seed meter: {Path(args.design).name} {' '.join(args.overrides)}, {args.duration:g} s simulated "
             f"after {args.warmup:g} s, {os.cpu_count()} CPUs\n\n")
    print(title + "\n".join(table))
    RESULTS.mkdir(exist_ok=True)
    note = ("\nNo LAMMPS deck matches this case (moving cell wheel, inlet, release line): no peer ratio. The "
            "real-time factor is simulated seconds per wall second; the engine share is the part of the wall "
            "time inside Engine.step (the rest: inlet feeding, sensors, health checks).\n")
    (RESULTS / f"{args.name}.md").write_text(title + "\n".join(table) + "\n" + note)
    (RESULTS / f"{args.name}.json").write_text(json.dumps({
        "design": Path(args.design).name, "overrides": args.overrides, "warmup_s": args.warmup,
        "duration_s": args.duration, "cpus": os.cpu_count(), "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
