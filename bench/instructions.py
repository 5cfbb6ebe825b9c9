"""Instructions per particle-step of the engine's step, counted by valgrind's callgrind.

    apt-get install -y valgrind
    TI_SKIP_VERSION_CHECK=ON python -m bench.instructions --case box --size 20000
    TI_SKIP_VERSION_CHECK=ON python -m bench.instructions --case drum
    TI_SKIP_VERSION_CHECK=ON python -m bench.instructions --case box --size 5000 --soil bonds

Timing on a shared VM drifts over minutes, so an A/B comparison of two builds needs interleaved repeats
and still leaves a few per cent unresolved. An instruction count repeats exactly for the same build and
input, whatever else the machine does. It is not time: a change can cut instructions and still run slower,
or cut memory traffic and leave the count alone, so confirm a gain with interleaved timings.

How: the case runs on the serial stepper (one thread) under callgrind with instrumentation off; the
engine is built, loaded and stepped a few times, then instrumentation is switched on around one
``Engine.step(n)`` call (``callgrind_control -i on/off``). Two such runs, of SHORT and SHORT + STEPS steps,
cancel the fixed cost of the switch, so the difference divided by STEPS x particles is what one particle
costs in one step.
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


def collected(valgrind_output: str) -> int:
    """The instruction count callgrind reports at exit ("Collected : N")."""
    match = re.search(r"Collected\s*:\s*([0-9]+)", valgrind_output)
    if match is None:
        raise RuntimeError("no 'Collected' line in valgrind's output:\n" + valgrind_output[-2000:])
    return int(match.group(1))


SOILS = ("linear", "luding", "bonds")  # the box bed's contacts: the deck's linear law, cohesive, or bonded


def _scene(case: str, size: int, soil: str = "linear"):
    from dataclasses import replace

    from bench import cases

    if case == "drum":
        from bench.bench_drum import settled_scene

        return settled_scene()[0]
    from bench.bench_box2d import synthetic_state

    scene = cases.box_scene(synthetic_state(size))
    if soil == "luding":  # plastic and adhesive: every contact on one of Luding's branches
        scene.materials = [replace(m, unloading_ratio=3.0, adhesion_ratio=0.5) for m in scene.materials]
    if soil == "bonds":  # every touching pair of the bed bonded at the second step, far below its strength
        from kernels.bonds import BondSpec

        r = 0.5 * cases.DIAMETER
        kn = cases.K_N / cases.DIAMETER**2
        scene.bonds = BondSpec(at=2 * scene.dt, normal_stiffness=kn, shear_stiffness=kn / 3,
                               tensile_strength=kn * 0.05 * r, shear_strength=kn * 0.05 * r, gap=1e-3 * r)
    return scene


def _inner(case: str, size: int, steps: int, clumps: bool = False, peaks: bool = False,
           soil: str = "linear") -> None:
    """Runs under callgrind: counts one step(steps) call and prints the particle count."""
    from bench import timing

    scene = _scene(case, size, soil)
    engine = timing.bench_engine(scene.n_particles, "cpu", "f64", 1, serial=True, lanes=1, clumps=clumps,
                                 peaks=peaks, normal="luding" if soil == "luding" else "linear",
                                 bonds=soil == "bonds")
    engine.load(scene)
    engine.step(5)
    engine.counters()  # waits for the launch
    control = ["callgrind_control", "-i"]
    subprocess.run([*control, "on", str(os.getpid())], check=True, capture_output=True)
    engine.step(steps)
    engine.counters()
    subprocess.run([*control, "off", str(os.getpid())], check=True, capture_output=True)
    print(f"particles={scene.n_particles} rebuilds={engine.counters()['rebuilds']}", flush=True)
    if soil == "bonds":
        print(engine.counters(), flush=True)


def count(case: str, size: int, steps: int, clumps: bool = False, peaks: bool = False,
          soil: str = "linear") -> dict[str, float]:
    """Instructions per particle-step of `case` (two callgrind runs; see the module docstring)."""
    totals, particles = [], 0
    flags = [flag for flag, on in (("--clumps", clumps), ("--peaks", peaks)) if on] + ["--soil", soil]
    for n in (SHORT, SHORT + steps):
        with tempfile.TemporaryDirectory() as tmp:
            out = subprocess.run(
                ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={tmp}/cg.out",
                 sys.executable, "-m", "bench.instructions", "--case", case, "--size", str(size),
                 "--inner", str(n), *flags],
                capture_output=True, text=True, check=False, cwd=Path(__file__).resolve().parent.parent)
        if out.returncode != 0:
            raise RuntimeError(f"valgrind run failed ({out.returncode}):\n{out.stderr[-2000:]}")
        totals.append(collected(out.stderr))
        particles = int(re.search(r"particles=([0-9]+)", out.stdout).group(1))
    per = (totals[1] - totals[0]) / (steps * particles)
    return {"case": case, "particles": particles, "steps": steps, "clumps": clumps, "peaks": peaks, "soil": soil,
            "instructions_per_particle_step": per}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=["box", "drum"], default="box",
                    help="box: the synthetic settled bed of bench_box2d; drum: the 10k LAMMPS drum state")
    ap.add_argument("--size", type=int, default=20_000, help="disks of the box bed (the drum has 10k)")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--clumps", action="store_true", help="the engine built for clumps (see bench.timing)")
    ap.add_argument("--peaks", action="store_true", help="with the damage peaks (see bench.timing)")
    ap.add_argument("--soil", choices=SOILS, default="linear",
                    help="box: the linear law, Luding's cohesive law, or every touching pair bonded")
    ap.add_argument("--inner", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.inner is not None:
        _inner(args.case, args.size, args.inner, args.clumps, args.peaks, args.soil)
        return
    result = count(args.case, args.size, args.steps, args.clumps, args.peaks, args.soil)
    print(f"{result['case']} ({result['particles']} particles): "
          f"{result['instructions_per_particle_step']:.0f} instructions per particle-step")
    RESULTS.mkdir(exist_ok=True)
    tag = "" if args.soil == "linear" else f"_{args.soil}"
    (RESULTS / f"instructions_{args.case}{tag}.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
