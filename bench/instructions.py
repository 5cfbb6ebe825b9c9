"""Instructions per particle-step of the engine's step, counted by valgrind's callgrind.

    apt-get install -y valgrind
    TI_SKIP_VERSION_CHECK=ON python -m bench.instructions --case box --size 20000
    TI_SKIP_VERSION_CHECK=ON python -m bench.instructions --case drum
    TI_SKIP_VERSION_CHECK=ON python -m bench.instructions --case box --size 5000 --steps 40 --soil linear luding bonds

Timing on a shared VM drifts over minutes, so an A/B comparison of two builds needs interleaved repeats
and still leaves a few per cent unresolved. An instruction count repeats exactly for the same build and
input, whatever else the machine does. It is not time: a change can cut instructions and still run slower,
or cut memory traffic and leave the count alone, so confirm a gain with interleaved timings.

How: the case runs on the serial stepper (one thread) under callgrind with instrumentation off; the
engine is built, loaded and stepped a few times, then instrumentation is switched on around one
``Engine.step(SHORT)`` call and, after a dump, around one ``Engine.step(SHORT + STEPS)`` call
(``callgrind_control -i on/off``, ``--dump``: a dump zeroes the counters). The two segments cancel the
fixed cost of the switch, so their difference divided by STEPS x particles is what one particle costs in
one step. Several soils (``--soil linear luding bonds``) share one valgrind process, one engine each.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.timing import RESULTS

SHORT = 10


def dumped(profile: str) -> int:
    """The instruction count of one callgrind dump file: its "totals:" line (a dump that
    ``callgrind_control --dump`` requests has a "summary:" line of 0 before it)."""
    match = re.search(r"^totals:\s*([0-9]+)", profile, re.MULTILINE)
    if match is None:
        raise RuntimeError("no 'totals:' line in the callgrind dump:\n" + profile[:2000])
    return int(match.group(1))


SOILS = ("linear", "luding", "bonds")  # the box bed's contacts: the deck's linear law, cohesive, or bonded


def _scene(case: str, size: int, soil: str = "linear"):
    from bench import cases

    if case == "drum":
        from bench.bench_drum import settled_scene

        return settled_scene()[0]
    from bench.bench_box2d import synthetic_state
    from bench.bench_soil import soil_scene

    return soil_scene(cases.box_scene(synthetic_state(size)), soil)


def _inner(case: str, size: int, steps: int, soils: list[str], clumps: bool = False, peaks: bool = False) -> None:
    """Runs under callgrind: per soil, dumps one step(SHORT) and one step(SHORT + steps) call and prints
    the particle count."""
    from bench import timing

    control = ["callgrind_control"]
    for soil in soils:
        scene = _scene(case, size, soil)
        engine = timing.bench_engine(scene.n_particles, "cpu", "f64", 1, serial=True, lanes=1, clumps=clumps,
                                     peaks=peaks, normal="luding" if soil == "luding" else "linear",
                                     bonds=soil == "bonds")
        engine.load(scene)
        engine.step(5)
        engine.counters()  # waits for the launch
        for n in (SHORT, SHORT + steps):
            subprocess.run([*control, "-i", "on", str(os.getpid())], check=True, capture_output=True)
            engine.step(n)
            engine.counters()
            subprocess.run([*control, "-i", "off", str(os.getpid())], check=True, capture_output=True)
            subprocess.run([*control, f"--dump={soil}-{n}", str(os.getpid())], check=True, capture_output=True)
        print(f"soil={soil} particles={scene.n_particles} counters={engine.counters()}", flush=True)


def count(case: str, size: int, steps: int, soils: list[str], clumps: bool = False,
          peaks: bool = False) -> list[dict[str, float]]:
    """Instructions per particle-step of `case` for each soil (one callgrind run; see the module docstring)."""
    flags = [flag for flag, on in (("--clumps", clumps), ("--peaks", peaks)) if on] + ["--soil", *soils]
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={tmp}/cg.out",
             sys.executable, "-m", "bench.instructions", "--case", case, "--size", str(size),
             "--inner", str(steps), *flags],
            capture_output=True, text=True, check=False, cwd=Path(__file__).resolve().parent.parent)
        if out.returncode != 0:
            raise RuntimeError(f"valgrind run failed ({out.returncode}):\n{out.stderr[-2000:]}")
        dumps = sorted(Path(tmp).glob("cg.out.*"), key=lambda f: int(f.suffix[1:]))
        totals = [dumped(f.read_text()) for f in dumps]
    if len(totals) < 2 * len(soils):
        raise RuntimeError(f"{len(totals)} callgrind dumps for {len(soils)} soils:\n{out.stderr[-2000:]}")
    results = []
    for k, soil in enumerate(soils):
        particles = int(re.search(rf"soil={soil} particles=([0-9]+)", out.stdout).group(1))
        per = (totals[2 * k + 1] - totals[2 * k]) / (steps * particles)
        results.append({"case": case, "particles": particles, "steps": steps, "clumps": clumps, "peaks": peaks,
                        "soil": soil, "instructions_per_particle_step": per})
    print(out.stdout, end="")
    return results


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=["box", "drum"], default="box",
                    help="box: the synthetic settled bed of bench_box2d; drum: the 10k LAMMPS drum state")
    ap.add_argument("--size", type=int, default=20_000, help="disks of the box bed (the drum has 10k)")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--clumps", action="store_true", help="the engine built for clumps (see bench.timing)")
    ap.add_argument("--peaks", action="store_true", help="with the damage peaks (see bench.timing)")
    ap.add_argument("--soil", choices=SOILS, nargs="+", default=["linear"],
                    help="box: the linear law, Luding's cohesive law, or every touching pair bonded (several: "
                         "one after the other in one valgrind run)")
    ap.add_argument("--inner", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.inner is not None:
        _inner(args.case, args.size, args.inner, args.soil, args.clumps, args.peaks)
        return
    RESULTS.mkdir(exist_ok=True)
    for result in count(args.case, args.size, args.steps, args.soil, args.clumps, args.peaks):
        print(f"{result['case']} ({result['particles']} particles, {result['soil']}): "
              f"{result['instructions_per_particle_step']:.0f} instructions per particle-step")
        tag = "" if result["soil"] == "linear" else f"_{result['soil']}"
        (RESULTS / f"instructions_{args.case}{tag}.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
