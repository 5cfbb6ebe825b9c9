"""Host-side time of a large DXF part: import, scene (import + fill) and engine configuration.

A drum drawn as one closed LWPOLYLINE of N segments (a slightly wavy circle, so no two segments are alike)
holds a fill region; 400 seeds of 3 mm are placed clear of all N segments. Prints the median seconds of each phase;
with ``--steps S`` also the engine's load of the scene (wall grids included) and S steps of the seeds falling
onto the drum (the stepper `workbench run` picks, timed after one untimed launch that compiles), with
``--all-primitives`` each rebuild testing every primitive for every seed instead of the wall grids:

    python -m bench.bench_dxf --sizes 2000 20000 100000 --repeats 3 [--steps 200] [--profile out.prof]
"""
from __future__ import annotations

import argparse
import cProfile
import math
import statistics
import tempfile
import time
from pathlib import Path

import ezdxf
import numpy as np


def write_drum(path: Path, n: int, radius_mm: float = 60.0) -> Path:
    doc = ezdxf.new("R2010", setup=False)
    doc.units = 4  # mm
    angle = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    r = radius_mm * (1.0 + 0.01 * np.sin(7 * angle))
    drum = doc.modelspace().add_lwpolyline([], close=True, dxfattribs={"layer": "DRUM"})
    zero = np.zeros(n)
    drum.lwpoints.set(np.column_stack([r * np.cos(angle), r * np.sin(angle), zero, zero, zero]))  # x y widths bulge
    doc.saveas(path)
    return path


def drum_design(folder: Path, count: int = 400):
    from workbench.config import validate_design

    return validate_design({
        "name": "drum", "part": {"dxf": "drum.dxf", "layers": {"DRUM": {"motion": "fixed"}},
                                 "fill_region": [["-45 mm", "-35 mm"], ["45 mm", "-35 mm"], ["45 mm", "20 mm"],
                                                 ["-45 mm", "20 mm"]]},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "3 mm"}, "count": count}},
        source_path=folder / "drum.yaml")


def time_steps(folder: Path, steps: int, all_primitives: bool) -> dict[str, float]:
    """The engine's load of the drum scene and ``steps`` steps (seconds), after a one-step launch that compiles."""
    from kernels.engine import shared_engine
    from workbench.scene import build_scene, engine_config

    design = drum_design(folder)
    scene, _info = build_scene(design)
    engine = shared_engine(engine_config(design, scene))
    engine.load(scene)
    engine.step(1)
    started = time.perf_counter()
    engine.load(scene)
    if all_primitives:
        engine.wall_search_all[None] = 1
    loaded = time.perf_counter()
    engine.step(steps)
    stepped = time.perf_counter()
    return {"engine_load": loaded - started, f"{steps}_steps": stepped - loaded,
            "rebuilds": float(engine.counters()["rebuilds"])}


def time_once(folder: Path) -> dict[str, float]:
    from workbench.cad import import_dxf
    from workbench.scene import build_scene, engine_config

    started = time.perf_counter()
    import_dxf(folder / "drum.dxf")
    imported = time.perf_counter()
    design = drum_design(folder)
    scene, _info = build_scene(design)
    built = time.perf_counter()
    engine_config(design, scene)
    configured = time.perf_counter()
    return {"import_dxf": imported - started, "build_scene": built - imported, "engine_config": configured - built}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[2000, 20000, 100000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=0, help="also time the engine's load and this many steps")
    parser.add_argument("--all-primitives", action="store_true",
                        help="with --steps: every rebuild tests every primitive (no wall grids)")
    parser.add_argument("--profile", help="write a cProfile of one build_scene of the largest size here")
    args = parser.parse_args()
    for n in args.sizes:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            write_drum(folder / "drum.dxf", n)
            runs = [time_once(folder) for _ in range(args.repeats)]
            if args.steps:
                runs = [{**r, **time_steps(folder, args.steps, args.all_primitives)} for r in runs]
            medians = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            shown = (f"{k} {v:.3g}" + ("" if k == "rebuilds" else " s") for k, v in medians.items())
            print(f"{n:>7} segments: " + ", ".join(shown)
                  + f"  (median of {args.repeats})", flush=True)
            if args.profile and n == max(args.sizes):
                from workbench.scene import build_scene

                design = drum_design(folder)
                cProfile.runctx("build_scene(design)", globals(), {"build_scene": build_scene, "design": design},
                                args.profile)


if __name__ == "__main__":
    main()
