"""The design rules of seed-meter practice, each a small named function that returns its inputs, outputs and
source, so a rationale can list every rule applied with the numbers that went in and came out.

Values are SI inside; `Applied` holds them formatted for people (mm, rpm, m/s). Where a rule is a rule of
thumb rather than a derived or measured relation, its source says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from workbench.units import format_quantity

G = 9.81
HANDBOOK = ("农业机械设计手册 (Agricultural Machinery Design Handbook), Chinese Academy of Agricultural "
            "Mechanization Sciences, 2007, cell-wheel (型孔轮式) seed meters, as commonly quoted (the value was "
            "not checked against the handbook's text here)")


@dataclass
class Applied:
    """One rule applied: its name, what it says, its source, and its inputs and outputs (formatted)."""

    name: str
    statement: str
    source: str
    inputs: dict[str, str] = field(default_factory=dict)
    outputs: dict[str, str] = field(default_factory=dict)


def mm(value: float) -> str:
    """A length in a rule's inputs and outputs, to 3 significant digits: "9.5 mm"."""
    return format_quantity(value, "length", digits=3)


def seed_extremes(length: float, width: float, thickness: float, std_length: float, std_width: float,
                  std_thickness: float) -> tuple[Applied, dict[str, float]]:
    values = {"length_max": length + 2 * std_length, "width_max": width + 2 * std_width,
              "thickness_max": thickness + 2 * std_thickness, "thickness_min": thickness - 2 * std_thickness}
    return Applied("seed_extremes", "largest and smallest seed of the lot: mean ± 2 standard deviations",
                   "statistics: covers about 98 % of a normally distributed lot (rule of thumb for sizing)",
                   {"L": f"{mm(length)} ± {mm(std_length)}", "W": f"{mm(width)} ± {mm(std_width)}",
                    "T": f"{mm(thickness)} ± {mm(std_thickness)}"},
                   {"L_max": mm(values["length_max"]), "W_max": mm(values["width_max"]),
                    "T_max": mm(values["thickness_max"]), "T_min": mm(values["thickness_min"])}), values


def model_seed(length: float, width: float, thickness: float, std_length: float, std_width: float,
               std_thickness: float, thousand_seed_mass: float, density: float) -> tuple[Applied, dict[str, float]]:
    """The 2D DEM seed: a disk of the kernel's geometric mean diameter (L W T)^(1/3), its spread from the
    spreads of L, W and T (first-order propagation)."""
    diameter = (length * width * thickness) ** (1 / 3)
    spread = diameter / 3 * math.sqrt((std_length / length) ** 2 + (std_width / width) ** 2
                                      + (std_thickness / thickness) ** 2)
    model_mass = density * math.pi * diameter ** 3 / 6
    return Applied("model_seed", "the DEM seed: a disk of the geometric mean diameter D_g = (L W T)^(1/3), "
                   "spread by first-order propagation of the L, W, T spreads",
                   "geometric mean diameter after Mohsenin, Physical Properties of Plant and Animal Materials "
                   "(1986), the usual equivalent sphere of seed DEM models; the disk stands for that sphere in the "
                   "2D section (workbench convention)",
                   {"L": mm(length), "W": mm(width), "T": mm(thickness)},
                   {"D_g": f"{mm(diameter)} ± {mm(spread)}", "D_g max (+2 sd)": mm(diameter + 2 * spread),
                    "model seed mass (sphere of D_g)": f"{model_mass * 1000:.3g} g (measured: "
                                                        f"{thousand_seed_mass:.3g} g per seed x 1000)"}), \
        {"diameter": diameter, "std": spread, "max": diameter + 2 * spread}


def cell_size(length_max: float, width_max: float, thickness_max: float, thickness_min: float, model: float,
              model_max: float, clearance: float) -> tuple[Applied, dict[str, float]]:
    """Cells sized for the seed the DEM simulates (the model disk: length and depth in the 2D section), and
    for the real kernel (the 3D wheel: length, width, depth from L, W, T)."""
    length = model_max + clearance
    depth = model
    width = width_max + 1.0e-3
    kernel = {"length": length_max + clearance, "width": width, "depth": thickness_max + 0.5e-3}
    return Applied("cell_size", "cell length = largest seed + (1-2) mm, width = W_max + about 1 mm; depth: a "
                   "round seed sits flush with the rim (depth = D_g), a flat kernel lying in its cell needs "
                   "T_max + about 0.5 mm",
                   f"{HANDBOOK}: cell length and width from the largest seed plus a clearance (rule of thumb); "
                   "the depth rules for single seeding are rules of thumb",
                   {"D_g": mm(model), "D_g max": mm(model_max), "L_max": mm(length_max), "W_max": mm(width_max),
                    "T_max": mm(thickness_max), "clearance": mm(clearance)},
                   {"cell_length (2D model)": mm(length), "cell_depth (2D model)": mm(depth),
                    "cell_width": mm(width),
                    "kernel cell for the 3D wheel": f"{mm(kernel['length'])} x {mm(kernel['width'])} x "
                                                    f"{mm(kernel['depth'])} deep"
                                                    + (" (one kernel deep)" if kernel["depth"] < 2 * thickness_min
                                                       else " (deep enough for two kernels: check)")}), \
        {"length": length, "width": width, "depth": depth, "kernel": kernel}


def seed_rate(forward_speed: float, spacing: float, rows: int, row_spacing: float,
              thousand_seed_mass: float) -> tuple[Applied, dict[str, float]]:
    rate = forward_speed / spacing
    per_hectare = 1.0e4 / (spacing * row_spacing)
    mass_rate = rate * thousand_seed_mass / 1000
    return Applied("seed_rate", "seeds per second a row meter delivers: q = v / X; plant density 10^4 / (X b)",
                   "kinematics of precision drilling (X_ref = 60 v / (n z), ISO 7256-1 / GB/T 6973)",
                   {"v": f"{forward_speed:.3g} m/s ({forward_speed * 3.6:.3g} km/h)", "X": mm(spacing),
                    "rows": str(rows), "row spacing b": mm(row_spacing)},
                   {"q": f"{rate:.3g} seeds/s per row", "mass rate": f"{mass_rate * 1000:.3g} g/s per row, "
                    f"{mass_rate * rows * 1000:.3g} g/s for {rows} rows",
                    "plant density": f"{per_hectare:.4g} seeds/ha ({per_hectare * thousand_seed_mass / 1000:.3g} "
                                     "kg/ha)"}), \
        {"rate": rate, "mass_rate": mass_rate}


def wheel_speed(rate: float, cells: int, diameter: float) -> tuple[Applied, dict[str, float]]:
    revs = rate / cells
    rpm = 60 * revs
    peripheral = math.pi * diameter * revs
    return Applied("wheel_speed", "n = v / (X z) rev/s, peripheral speed v_p = pi D n",
                   "kinematics: one seed per cell (X = v / (n z))",
                   {"q": f"{rate:.3g} seeds/s", "z": str(cells), "D": mm(diameter)},
                   {"n": f"{rpm:.3g} rpm", "v_p": f"{peripheral:.3g} m/s"}), {"rpm": rpm, "peripheral": peripheral}


def cell_pitch(diameter: float, cell_length: float, min_wall: float) -> tuple[Applied, dict[str, float]]:
    """Most cells on the rim with a web of at least half a cell length (and the generator's thinnest wall)."""
    radius = diameter / 2
    chord_arc = 2 * radius * math.asin(min(1.0, cell_length / diameter))
    web = max(0.5 * cell_length, min_wall)
    z_max = int(math.floor(math.pi * diameter / (chord_arc + web)))
    return Applied("cell_count_limit", "the cells and webs fit on the rim: z <= pi D / (cell arc + web), web >= "
                   "half a cell length",
                   "rule of thumb: webs of about half a cell length keep neighbouring cells from sharing seeds; "
                   "at least the generator's thinnest wall",
                   {"D": mm(diameter), "cell_length": mm(cell_length)},
                   {"z_max": str(z_max), "web": mm(web)}), {"z_max": z_max}


def filling_limit(cell_length: float, seed: float, handbook_limit: float,
                  peripheral: float) -> tuple[Applied, dict[str, float]]:
    """The seed is caught once its centre has dropped by its radius below the rim (the cell's trailing wall
    then carries it); it falls that far in t = sqrt(d / g) while the cell moves on by at most l - d/2:
    v_max = (l - d/2) sqrt(g / d)."""
    fall = math.sqrt(seed / G)
    kinematic = (cell_length - seed / 2) / fall
    limit = min(kinematic, handbook_limit)
    return Applied("filling_speed_limit", "reliable filling: v_p <= min(limit of the handbook, (l - d/2) "
                   "sqrt(g / d))",
                   f"{HANDBOOK}: peripheral speed of cell wheels up to about 0.35 m/s for reliable filling (rule "
                   "of thumb); the capture bound is a simplified free-fall estimate (derived here)",
                   {"l": mm(cell_length), "d": mm(seed), "handbook limit": f"{handbook_limit:.3g} m/s",
                    "v_p": f"{peripheral:.3g} m/s"},
                   {"capture bound": f"{kinematic:.3g} m/s", "limit": f"{limit:.3g} m/s",
                    "v_p / limit": f"{peripheral / limit:.2f}"}), {"limit": limit, "fall_time": fall}


def filling_time(window: float, peripheral: float, pitch: float, fall_time: float) -> tuple[Applied, dict[str, float]]:
    time = window / peripheral
    return Applied("filling_time", "time a cell spends under the seed mass t = outlet window / v_p, cells in the "
                   "window = window / pitch; aim for t >= 3 seed fall times and >= 2 cells",
                   "rule of thumb (filling time against the seed's fall time into the cell)",
                   {"window": mm(window), "v_p": f"{peripheral:.3g} m/s", "pitch": mm(pitch),
                    "fall time": f"{fall_time * 1000:.3g} ms"},
                   {"t_fill": f"{time * 1000:.3g} ms", "fall times": f"{time / fall_time:.3g}",
                    "cells in window": f"{window / pitch:.2g}"}), {"time": time, "cells": window / pitch}


def beverloo_outlet(mass_rate: float, bulk_density: float, particle: float, across: float,
                    safety: float = 2.0) -> tuple[Applied, dict[str, float]]:
    """Smallest slot outlet (width b, length ``across``) whose Beverloo discharge is ``safety`` times the seed
    mass rate the cells take: W = C rho_b sqrt(g) (B - k d)(b - k d)^(3/2), C = 0.58, k = 1.4."""
    c, k = 0.58, 1.4
    effective = max(across - k * particle, 0.5 * particle)
    width = k * particle + (safety * mass_rate / (c * bulk_density * math.sqrt(G) * effective)) ** (2 / 3)
    jam_free = 5 * particle
    return Applied("hopper_outlet", "Beverloo discharge of the hopper slot >= 2 x the seed mass rate, and at least "
                   "5 seed diameters so that no arch jams it",
                   "Beverloo, Leniger and van de Velde 1961, Chem. Eng. Sci. 15: W = C rho_b sqrt(g) (D - k d)^(5/2) "
                   "for orifices, here in its slot form with C = 0.58, k = 1.4 (rule of thumb for a slot); "
                   "5 d against jamming is a rule of thumb (see Mankoc et al. 2007, Granular Matter 9)",
                   {"mass rate": f"{mass_rate * 1000:.3g} g/s", "rho_b": f"{bulk_density:.4g} kg/m^3",
                    "d (geometric mean)": mm(particle), "slot length B": mm(across)},
                   {"b (Beverloo)": mm(width), "b (5 d)": mm(jam_free)}), \
        {"beverloo": width, "jam_free": jam_free}


__all__ = ["Applied", "beverloo_outlet", "cell_pitch", "cell_size", "filling_limit", "filling_time",
           "model_seed", "seed_extremes", "seed_rate", "wheel_speed"]
