"""Where a step's time goes: Taichi's kernel profiler on the settled bed (bench-only process).

    TI_SKIP_VERSION_CHECK=ON python -m bench.profile_step --size 50000 --steps 500

Reads the settled state bench_box2d times (its cache entry; LAMMPS settles it first if it is missing).
"""
from __future__ import annotations

import argparse

from bench import bench_box2d, cases, peer_lammps, timing


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=50_000)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    _tag, path = bench_box2d.deck_state(args.size)
    scene = cases.box_scene(peer_lammps.read_data(path))
    import taichi as ti

    from kernels.runtime import ensure_init

    ensure_init(threads=args.threads, profiler=True)
    engine = timing.bench_engine(scene.n_particles, threads=args.threads)
    engine.load(scene)
    engine.step(50)
    ti.profiler.clear_kernel_profiler_info()
    engine.step(args.steps)
    ti.profiler.print_kernel_profiler_info("count")


if __name__ == "__main__":
    main()
