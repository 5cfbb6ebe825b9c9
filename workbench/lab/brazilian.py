"""A 2D Brazilian test: a bonded disc of soil squeezed between two platens until it splits; the indirect
tensile strength sigma_t = 2 F / (pi D t) from the peak platen force F of the section (t: slice thickness),
and the bonds made and broken.

The specimen: disks of one diameter on a hexagonal lattice (each touching its six neighbours) inside a
circle of ``specimen_diameter``, bonded (kernels.bonds: parallel bonds, Potyondy and Cundall 2004) at the
first steps. Platens: ``bottom`` fixed, ``top`` moving down at ``platen_speed``; no gravity (the specimen's
weight is nothing to its strength and would preload the lower contact). The test stops when the force has
fallen below half its peak past the peak (the disc has split) or the top platen has moved
``max_displacement``. Slice thickness: the disk diameter (sphere masses; the bonds' default section is
square, 2 r deep), so sigma_t is per unit thickness of the section as the 2D formula asks.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from kernels.scene import SEGMENT, Scene, disk_mass
from workbench.analysis.strength import brazilian_tensile_strength, interval_forces
from workbench.errors import UserError
from workbench.lab import Reader
from workbench.log import log

KEYS = ("material", "overrides", "wall_material", "size", "contact", "specimen_diameter", "bonds", "platen_speed",
        "max_displacement", "samples", "random_seed", "dt_fraction")


def read(data: dict[str, Any], file: str) -> dict[str, Any]:
    """The test's parameters (SI) from a brazilian lab file; every bad key a UserError naming it."""
    from pydantic import ValidationError

    from workbench.config.bonds import BondsSection

    r = Reader(data, file)
    r.check_unused(KEYS)
    soil = r.material()
    material = soil.name
    bonds = r.mapping("bonds")
    try:
        section = BondsSection.model_validate({"at": 0.0, **bonds})
    except ValidationError as error:
        problems = [f"bonds.{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in error.errors()]
        raise UserError("bonds: invalid bond parameters", file=file, problems=problems) from None
    d = r.quantity("size.diameter", "length", gt=0.0)
    big = r.quantity("specimen_diameter", "length", gt=0.0)
    if big < 8 * d:
        raise r.fail("specimen_diameter", f"at least 8 disk diameters ({8 * d * 1e3:g} mm): a smaller disc is a "
                                          "handful of bonds, not a specimen")
    contact = r.mapping("contact")
    return {"name": str(data.get("name") or "brazilian"), "material": material, "soil": soil,
            "wall_material": str(r.get("wall_material", "steel")), "diameter": d, "specimen_diameter": big,
            "bonds": section.spec(int(r.get("random_seed", 1))), "normal": str(contact.get("normal", "linear")),
            "rolling": str(contact.get("rolling", "none")),
            "platen_speed": r.quantity("platen_speed", "speed", gt=0.0),
            "max_displacement": r.quantity("max_displacement", "length", 0.1 * big, gt=0.0),
            "samples": int(r.get("samples", 200)), "dt_fraction": r.quantity("dt_fraction", "dimensionless", 0.02,
                                                                             gt=0.0)}


def specimen(diameter: float, specimen_diameter: float) -> np.ndarray:
    """Centres of touching disks of ``diameter`` on a hexagonal lattice within the specimen's circle."""
    r, big = 0.5 * diameter, 0.5 * specimen_diameter
    rows = int(big // (diameter * math.sqrt(3) / 2)) + 1
    pts = []
    for j in range(-rows, rows + 1):
        y = j * diameter * math.sqrt(3) / 2
        shift = 0.5 * diameter * (j % 2)
        for i in range(-rows - 1, rows + 2):
            x = i * diameter + shift
            if math.hypot(x, y) <= big - r:
                pts.append((x, y))
    return np.array(pts)


def build_scene(p: dict[str, Any], position: np.ndarray) -> Scene:
    from workbench.materials import get_material, pair_spec

    n, r = len(position), 0.5 * p["diameter"]
    mass, inertia = disk_mass(np.full(n, r), p["soil"].density)
    top, bottom = float(position[:, 1].max()) + r, float(position[:, 1].min()) - r
    half = 0.6 * p["specimen_diameter"]
    segs = [(-half, bottom, half, bottom), (half, top, -half, top)]
    motion = np.zeros((2, 10))
    motion[1, 5] = -p["platen_speed"]  # MOTION.vy
    big = p["specimen_diameter"]
    return Scene(
        position=position, velocity=np.zeros((n, 2)), angle=np.zeros(n), angular_velocity=np.zeros(n),
        mass=mass, inertia=inertia, material=np.zeros(n, np.int32), pebble_owner=np.arange(n, dtype=np.int32),
        pebble_offset=np.zeros((n, 2)), pebble_radius=np.full(n, r), prim_kind=np.full(2, SEGMENT, np.int32),
        prim_data=np.array([list(s) + [0.0] for s in segs]), prim_body=np.array([0, 1], np.int32),
        body_motion=motion, body_material=np.ones(2, np.int32), body_names=["bottom", "top"],
        materials=[p["soil"], get_material(p["wall_material"])],
        pairs={(0, 0): pair_spec(p["material"], p["material"]),
               (0, 1): pair_spec(p["material"], p["wall_material"])},
        gravity=(0.0, 0.0), domain=(-big, -big, big, big), bonds=p["bonds"])


def brazilian_test(p: dict[str, Any], quiet: bool = True) -> dict[str, Any]:
    """Run the test: the force-displacement curve, bond counts over it, and the indices."""
    from kernels.config import EngineConfig
    from kernels.engine import StepOptions, shared_engine

    position = specimen(p["diameter"], p["specimen_diameter"])
    n = len(position)
    cap = 1 << max(9, math.ceil(math.log2(n)))
    engine = shared_engine(EngineConfig(particles=cap, primitives=16, bodies=2, cells=1 << 15, normal=p["normal"],
                                        rolling=p["rolling"], serial=True, bonds=True, clumps=False))
    engine.load(build_scene(p, position), StepOptions(dt_fraction=p["dt_fraction"]))
    engine.step(2)  # the bonds are made at the first steps (at = 0)
    made = engine.counters()["bonds_made"]
    if made == 0:
        raise UserError("no bonds were made in the Brazilian specimen: check bonds.gap")
    steps = max(1, int(round(p["max_displacement"] / p["platen_speed"] / p["samples"] / engine.dt)))
    times, impulse, broken = [engine.time], [engine.loads()["impulse"][1].copy()], [0]
    peak, falling = 0.0, False
    while len(times) <= p["samples"] and not falling:
        engine.step(steps)
        times.append(engine.time)
        impulse.append(engine.loads()["impulse"][1].copy())
        c = engine.counters()
        broken.append(sum(v for k, v in c.items() if k.startswith("bonds_broken_")))
        force = (impulse[-1][1] - impulse[-2][1]) / (times[-1] - times[-2])
        peak = max(peak, force)
        falling = peak > 0 and force < 0.5 * peak and broken[-1] > 0
    t, f = interval_forces(np.array(times), np.array(impulse))
    load = f[:, 1]  # the specimen pushes the top platen up
    disp = p["platen_speed"] * (t - times[0])
    k = int(np.argmax(load))
    thickness = p["diameter"]
    counters = engine.counters()
    out = {"peak_force": float(load[k]), "peak_displacement": float(disp[k]),
           "tensile_strength": brazilian_tensile_strength(float(load[k]), p["specimen_diameter"], thickness),
           "slice_thickness": thickness, "particles": n, "bonds_made": made,
           "bonds_broken": int(broken[-1]), "broken_bond_fraction": broken[-1] / made,
           **{k2: v for k2, v in counters.items() if k2.startswith("bonds_broken_")}, "split": bool(falling)}
    log(f"brazilian: peak force {out['peak_force']:.4g} N (section), sigma_t {out['tensile_strength'] / 1e3:.4g} kPa, "
        f"{out['bonds_broken']} of {made} bonds broken", quiet=quiet)
    return {"indices": out, "displacement": disp, "force": load, "broken": np.array(broken[1:])}


def run_file(data: dict[str, Any], file: str, folder: Path, quiet: bool) -> dict[str, Any]:
    """`workbench lab` on a brazilian file: metrics, series.csv and a plot."""
    from workbench.analysis.strength import UNITS

    p = read(data, file)
    result = brazilian_test(p, quiet)
    rows = ["displacement,force,bonds_broken"] + [f"{x:.6g},{f:.6g},{b}" for x, f, b in
                                                  zip(result["displacement"], result["force"], result["broken"])]
    (folder / "series.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    ax.plot(1e3 * result["displacement"], result["force"], label="platen force")
    ax.set(xlabel="platen displacement (mm)", ylabel="force of the section (N)",
           title=f"{p['name']}: sigma_t = {result['indices']['tensile_strength'] / 1e3:.3g} kPa")
    twin = ax.twinx()
    twin.plot(1e3 * result["displacement"], result["broken"], "r--", label="broken bonds")
    twin.set_ylabel("broken bonds")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "brazilian.png")
    plt.close(fig)
    return {"test": "brazilian", "material": p["material"], **result["indices"], "units": UNITS}


__all__ = ["brazilian_test", "build_scene", "read", "run_file", "specimen"]
