"""The 10k rotating drum of in.drum2d.lmp, the drum wall drawn as a DXF circle and imported via workbench.cad.

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_drum

The LAMMPS deck settles the bed with the drum already turning (mode=prep, cached in $BENCH_WORK); the same
settled state is read into the engine, whose drum is the imported DXF body rotating at 1 rad/s. Both time
the same number of steps. Writes bench/results/drum2d.{md,json}.
"""
from __future__ import annotations

import argparse

from bench import cases, peer_lammps, timing

DECK = "in.drum2d.lmp"
RADIUS = 0.4564
OMEGA = 1.0
TAG = "drum2d_10000"


def settled_scene():
    """The engine scene of the settled drum (LAMMPS settles it once, cached), the LAMMPS data file and the
    state read from it."""
    state_path = timing.prepare_state(DECK, TAG, {"R": RADIUS, "omega": OMEGA})
    state = peer_lammps.read_data(state_path)
    return cases.drum_scene(state, RADIUS, OMEGA), state_path, state


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    timing.engine_arguments(ap, "drum2d")
    args = ap.parse_args(argv)
    scene, state_path, state = settled_scene()
    serial, lanes = timing.stepper_for(args, scene.n_particles)
    result = timing.CaseResult(case="rotating drum 10k", particles=scene.n_particles, steps=args.steps,
                               stepper=timing.stepper_name(serial, lanes, args.threads))
    engine = timing.bench_engine(scene.n_particles, args.arch, args.precision, args.threads, serial=serial,
                                   lanes=lanes, clumps=args.clumps, peaks=args.peaks)
    result.touching, result.rms_speed = timing.settledness(state)
    lammps = None if args.no_lammps else timing.lammps_runs(DECK, TAG, state_path, args.steps)
    timing.time_case(result, engine, scene, args.steps, args.repeats, lammps)
    timing.write_results(args.name, [result], f"Rotating drum ({args.arch}, {args.precision}, "
                                              f"{timing.engine_label(args)})",
                         label=timing.engine_label(args),
                         extra={**timing.engine_extra(args),
                                "wall_damping_note": "LAMMPS wall damping uses the particle-pair m* (m/2); "
                                                     "the engine uses m* = m at walls: sqrt(2) more damping"})


if __name__ == "__main__":
    main()
