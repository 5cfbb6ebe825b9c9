"""Cost of cohesion and bonds: one dense bin stepped unbonded (linear), cohesive (Luding) and bonded.

    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_soil                  # the 50k bin
    TI_SKIP_VERSION_CHECK=ON python -m bench.bench_soil --sizes 2000 --steps 200 --repeats 2 --settle 200

A generated touching hex bed of N disks (``bench_box2d.synthetic_state``, the deck's disks and walls) sits
down under gravity for ``--settle`` steps with the linear law; that settled state is then timed three ways
(``SOILS``), each from a fresh load and ``time_engine``'s 200 untimed steps:

- linear: the deck's linear law;
- luding: Luding's cohesive law at the same loading stiffness (k2 = 3 k1, kc = k1/2), so every contact
  runs on one of its branches;
- bonds: the linear law with every touching pair bonded at the second step, far below the bonds'
  strength (no bond breaks while the bed sits).

The three run back to back in each round (``--repeats`` rounds), so a slow spell of the shared machine
slows all three; the ratios are cost per particle-step over linear's, as the median of the rounds' ratios.
Writes NAME.md and NAME.json under ``--out`` (bench/results by default), with the load average and each
round's CPU steal.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from dataclasses import replace
from pathlib import Path

from bench import cases, timing

SOILS = ("linear", "luding", "bonds")
TARGETS = {"luding": 1.2, "bonds": 1.6}  # cost per particle-step over linear's (issue #28)


def soil_scene(scene, soil: str):
    """``scene`` (a bench bed of the deck's material) with its contacts made cohesive or bonded (in place)."""
    if soil == "luding":  # plastic and adhesive: every contact on one of Luding's branches
        scene.materials = [replace(m, unloading_ratio=3.0, adhesion_ratio=0.5) for m in scene.materials]
    if soil == "bonds":  # every touching pair of the bed bonded at the second step, far below its strength
        from kernels.bonds import BondSpec

        r = 0.5 * cases.DIAMETER
        kn = cases.K_N / cases.DIAMETER**2
        scene.bonds = BondSpec(at=2 * scene.dt, normal_stiffness=kn, shear_stiffness=kn / 3,
                               tensile_strength=kn * 0.05 * r, shear_strength=kn * 0.05 * r, gap=1e-3 * r)
    return scene


def soil_engine(args, soil: str, n: int):
    """The bench engine for one soil: the linear or the Luding law, with bonds compiled in or not."""
    serial, lanes = timing.stepper_for(args, n)
    engine = timing.bench_engine(n, args.arch, args.precision, args.threads, serial=serial, lanes=lanes,
                                 normal="luding" if soil == "luding" else "linear", bonds=soil == "bonds")
    return engine, timing.stepper_name(serial, lanes, args.threads)


def settled_state(args, n: int):
    """The generated n-disk bed after ``args.settle`` steps under gravity on the linear law."""
    from bench.bench_box2d import synthetic_state

    state = synthetic_state(n)
    engine, _ = soil_engine(args, "linear", len(state.ids))
    engine.load(cases.box_scene(state))
    engine.step(args.settle)
    st = engine.state()
    state.position, state.velocity, state.angular_velocity = st["position"], st["velocity"], st["angular_velocity"]
    return state


def bench_size(args, n: int) -> dict:
    """The three soils on the n-disk bed, interleaved over the rounds."""
    state = settled_state(args, n)
    touching, rms = timing.settledness(state)
    scenes = {soil: soil_scene(cases.box_scene(state), soil) for soil in SOILS}
    engines = {soil: soil_engine(args, soil, len(state.ids)) for soil in SOILS}
    rates = {soil: [] for soil in SOILS}
    rebuilds, steal, bonds = {}, [], {}
    for _ in range(args.repeats):
        before = timing.cpu_ticks()
        for soil in SOILS:
            engine = engines[soil][0]
            rate, rebuilds[soil] = timing.time_engine(engine, scenes[soil], args.steps)
            rates[soil].append(rate)
            if soil == "bonds":
                bonds = {k: v for k, v in engine.counters().items() if k.startswith("bonds_")}
        after = timing.cpu_ticks()
        if before and after and after[1] > before[1]:
            steal.append((after[0] - before[0]) / (after[1] - before[1]))
        print(f"[round] {n}: " + ", ".join(f"{s} {rates[s][-1]:.3g}" for s in SOILS), flush=True)
    rows = []
    for soil in SOILS:
        by_round = [lin / r for lin, r in zip(rates["linear"], rates[soil])]  # cost over linear's, per round
        rows.append({"soil": soil, "stepper": engines[soil][1], "rates": rates[soil],
                     "rate": statistics.median(rates[soil]),
                     "ns_per_particle_step": 1e9 / statistics.median(rates[soil]),
                     "cost_ratio": statistics.median(by_round), "cost_ratio_rounds": by_round,
                     "rebuilds": rebuilds[soil], "target": TARGETS.get(soil)})
    return {"particles": len(state.ids), "steps": args.steps, "repeats": args.repeats, "settle": args.settle,
            "touching": touching, "rms_speed": rms, "steal": steal, "bonds": bonds, "rows": rows}


def markdown(sizes: list[dict], title: str, load: tuple[float, float]) -> str:
    lines = [f"## {title}", "",
             "particle-steps per second (median of the rounds); cost = seconds per particle-step over the linear "
             "bed's, the median of each round's ratio (the three soils back to back)", "",
             "| N | soil | stepper | steps | particle-steps/s | ns per particle-step | cost / linear | target | "
             "rebuilds | touching pairs per disk | CPU steal |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for size in sizes:
        steal = "—" if not size["steal"] else \
            f"{100 * statistics.median(size['steal']):.0f} % ({100 * max(size['steal']):.0f} %)"
        for r in size["rows"]:
            target = "—" if r["target"] is None else f"<= {r['target']:.1f}"
            lines.append(f"| {size['particles']} | {r['soil']} | {r['stepper']} | {size['steps']} | "
                         f"{r['rate']:.3g} | {r['ns_per_particle_step']:.1f} | {r['cost_ratio']:.2f} | {target} | "
                         f"{r['rebuilds']} | {size['touching']:.2f} | {steal} |")
    bonds = [f"{s['particles']}: " + ", ".join(f"{k} {v}" for k, v in s["bonds"].items()) for s in sizes]
    lines += ["", "Bonds of the bonded bed (last round): " + "; ".join(bonds),
              "", f"Load average (1 min) before and after: {load[0]:.2f}, {load[1]:.2f} on {os.cpu_count()} CPUs"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[50_000], help="disks of the generated bed")
    ap.add_argument("--settle", type=int, default=2000, help="steps the generated bed sits down before timing")
    ap.add_argument("--out", type=Path, default=timing.RESULTS, help="where NAME.md and NAME.json go")
    timing.engine_arguments(ap, "soil")
    ap.set_defaults(steps=1000)
    args = ap.parse_args(argv)
    load_before = os.getloadavg()[0]
    sizes = [bench_size(args, n) for n in args.sizes]
    load = (load_before, os.getloadavg()[0])
    title = f"Soil bin: cohesive and bonded against linear ({args.arch}, {args.precision}, {timing.engine_label(args)})"
    md = markdown(sizes, title, load)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.name}.md").write_text(md)
    payload = {"machine": {"node": platform.node(), "cpus": os.cpu_count(), "python": platform.python_version()},
               "time": time.strftime("%Y-%m-%dT%H:%M:%S"), **timing.engine_extra(args),
               "load_average": list(load), "sizes": sizes}
    (args.out / f"{args.name}.json").write_text(json.dumps(payload, indent=2) + "\n")
    print(md)


if __name__ == "__main__":
    main()
