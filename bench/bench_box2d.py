"""Settled 2D bed of in.box2d.lmp on this engine and on LAMMPS (1 and 2 ranks), same settled positions.

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_box2d            # 10k and 50k
    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_box2d --big      # + 200k
    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_box2d --arch cuda --no-lammps --synthetic 1000000
    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_box2d --no-lammps --synthetic 10000 50000 200000  # flatness

Each size is settled once with LAMMPS (mode=prep, cached in $BENCH_WORK) and the settled data file is read
into the engine; then both time the same number of steps. Writes bench/results/box2d.{md,json}.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from bench import cases, peer_lammps, timing

# (nx, nrows, settling steps): the bed rings after it lands, the longer the taller it is, so the settling
# run grows with the rows (400 steps a row). A bed still bouncing when the timing begins has fewer touching
# pairs per disk than a settled one and times cheaper work (``timing.settledness`` reports both figures).
SIZES = {10_000: (200, 50, 20_000), 50_000: (500, 100, 40_000), 200_000: (1000, 200, 80_000)}
DECK = "in.box2d.lmp"


def deck_state(n: int) -> tuple[str, Path]:
    """The cache tag and the data file of the n-disk bed as the deck settles it (LAMMPS, once per machine)."""
    if n not in SIZES:
        raise SystemExit(f"--sizes: no deck size {n}; use one of {sorted(SIZES)}")
    nx, nrows, nsettle = SIZES[n]
    tag = f"box2d_{n}_settle{nsettle}"  # a state settled otherwise is another cache entry
    return tag, timing.prepare_state(DECK, tag, {"nx": nx, "nrows": nrows, "nsettle": nsettle})


def synthetic_state(n: int) -> peer_lammps.DataFile:
    """A touching hex bed of about n disks (for machines without LAMMPS, e.g. the GPU run)."""
    d = cases.DIAMETER
    nrows = max(2, int(round(math.sqrt(n / 5.0))))
    nx = max(2, n // nrows)
    s = 1.0 * d
    i, j = np.meshgrid(np.arange(nx), np.arange(nrows))
    x = (0.5 + i + 0.5 * (j % 2)) * s
    y = 0.5 * d + j * s * math.sqrt(3.0) / 2
    pos = np.stack([x.ravel(), y.ravel()], axis=1)
    width = (nx + 0.5) * s
    height = nrows * s * math.sqrt(3) / 2 * 1.3 + 4 * d
    m = len(pos)
    return peer_lammps.DataFile(ids=np.arange(1, m + 1), diameter=np.full(m, d), position=pos,
                                velocity=np.zeros((m, 2)), angular_velocity=np.zeros(m),
                                box=(0.0, 0.0, width, height))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[10_000, 50_000], help="of 10000 50000 200000")
    ap.add_argument("--big", action="store_true", help="add the 200k bed")
    ap.add_argument("--synthetic", type=int, nargs="*", default=[],
                    help="time generated beds of these many disks instead (no LAMMPS state needed)")
    timing.engine_arguments(ap, "box2d")
    args = ap.parse_args(argv)
    sizes = sorted(set(args.sizes + ([200_000] if args.big else [])))
    results = []
    for n in (args.synthetic or sizes):
        if args.synthetic:
            state, tag, state_path = synthetic_state(n), f"synthetic_{n}", None
        else:
            tag, state_path = deck_state(n)
            state = peer_lammps.read_data(state_path)
        scene = cases.box_scene(state)
        serial, lanes = timing.stepper_for(args, scene.n_particles)
        result = timing.CaseResult(case=f"settled bed {n // 1000}k", particles=scene.n_particles,
                                   steps=args.steps, stepper=timing.stepper_name(serial, lanes, args.threads))
        engine = timing.bench_engine(scene.n_particles, args.arch, args.precision, args.threads, serial=serial,
                                   lanes=lanes, clumps=args.clumps, peaks=args.peaks)
        if args.synthetic:  # let the touching lattice sit down under gravity first
            engine.load(scene)
            engine.step(2000)
            st = engine.state()
            state.position, state.velocity = st["position"], st["velocity"]
            state.angular_velocity = st["angular_velocity"]
            scene = cases.box_scene(state)
        result.touching, result.rms_speed = timing.settledness(state)
        lammps = None
        if not args.no_lammps and state_path is not None:
            lammps = timing.lammps_runs(DECK, tag, state_path, args.steps)
        timing.time_case(result, engine, scene, args.steps, args.repeats, lammps)
        results.append(result)
    flat = timing.flatness(results)
    notes = [] if flat is None else [f"Cost per particle-step, dearest / cheapest bed: {flat:.2f} (target <= 1.20)"]
    timing.write_results(args.name, results, f"Settled 2D bed ({args.arch}, {args.precision}, "
                                             f"{timing.engine_label(args)})",
                         label=timing.engine_label(args),
                         extra={**timing.engine_extra(args), "flatness": flat}, notes=notes)


if __name__ == "__main__":
    main()
