"""Wide-blade draft against earth-pressure theory (case ``blade_depth``) and against cohesion (``blade_cohesion``).

(a) A wide blade (plane strain, ``designs/soil/wide_blade.yaml``'s generator) cuts a cohesionless bed of
sandy loam at several depths and rake angles. Draft per metre of width H grows as d^n (n fitted on log-log)
and with the rake angle. Reece's universal earth-moving equation with McKyes's planar-wedge factors (McKyes
1985, Soil Cutting and Tillage, ch. 4) gives, for c = 0 and no surcharge, H = gamma d^2 N_gamma sin(alpha + delta)
with

    N_gamma = (cot alpha + cot beta) / (2 [cos(alpha + delta) + sin(alpha + delta) cot(beta + phi)])

minimised over the failure-plane angle beta (alpha the rake angle, delta the soil-steel friction angle, phi
the soil's friction angle): n = 2 in the continuum limit, and the measured N_gamma = H / (gamma d^2 sin(alpha + delta))
is compared with it. gamma is the bed's weight per volume of the section: the weight of the disks in the
bed over its area and the slice thickness the draft is reduced by (`workbench.analysis.tillage_metrics`).

phi is the soil's angle of repose measured in this case (a fixed-base heap of the same material poured as
in case ``repose``): the critical-state friction angle of a cohesionless granular material is close to its
angle of repose, and the bed here is settled at its full friction (the loosest bed the soil-bin factory
makes, no density target), whose peak angle stays near the critical-state one.

Full mode: a fine, deep bin (depths spanning FINE.depths mean diameters, polydisperse) for n and the
N_gamma ratio, and the coarse bin's n and h/d beside it. Fast mode: the coarse bin only. One bin per
fineness is settled once and cached (``runs/soil_bins``) and reused by every blade variant and both cases.

(b) The same blade at one depth in the same bed with Luding's adhesive law (``run.contact.normal: luding``,
``adhesion_ratio`` kc/k1 rising from 0): draft rises with cohesion as the c d N_c term predicts, positive
slope. The bed is the cohesionless one (its positions taken as a plain state file), so only the contact law
differs; the figures are the draft ratio at the largest adhesion and the cohesion the increment implies,
c = dH / (d N_c sin(alpha + delta)), with McKyes's
N_c = (1 + cot beta cot(beta + phi)) / (cos(alpha + delta) + sin(alpha + delta) cot(beta + phi)).
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.validate.report import CaseResult, figure, save_figure

DEG = math.pi / 180.0
MATERIAL, TOOL_MATERIAL = "sandy_loam", "steel_65mn"
N_RANGE = (1.6, 2.4)
RATIO_RANGE = (0.7, 1.4)
SPEED = 0.3  # m/s: v^2 / (g d) < 0.1 at every depth (quasi-static)
DT_FRACTION = 0.05  # of the smallest collision time: 20 steps per contact
START_GAP = 0.02  # m: the blade's tip starts this far outside the bin's start wall
RECORD = 0.01  # s between samples of the tool's power (the draft series)


@dataclass(frozen=True)
class Bin:
    """A bed for the blade: mean disk diameter and spread, depths in mean diameters, rake angles (deg)."""

    name: str
    diameter: float
    std: float
    depths: tuple[float, ...]  # blade depths / mean diameter
    rakes: tuple[float, ...]  # rake angles at the middle depth, besides 45 deg at every depth
    adhesion: tuple[float, ...] = ()  # adhesion ratios of case (b), at the middle depth
    length: float | None = None  # m; None: just long enough for every variant (`bin_length`)
    stiffness: float | None = None  # N/m: a softer soil than the library's, for a longer time step

    def size(self, depth_d: float) -> float:
        return depth_d * self.diameter

    @property
    def bin_depth(self) -> float:
        return 1.5 * self.size(max(self.depths))

    def variants(self) -> list[tuple[float, float]]:
        """(depth / mean diameter, rake angle) of every blade run: 45 deg at each depth, the other rakes at
        the middle depth."""
        middle = self.depths[len(self.depths) // 2]
        return [(d, 45.0) for d in self.depths] + [(middle, rake) for rake in self.rakes]

    @property
    def bin_length(self) -> float:
        """Room for every variant's travel and the failure wedge ahead of its tip (about 2.5 depths)."""
        if self.length is not None:
            return self.length
        reach = max(entry(self.size(d), rake) - START_GAP + 3.5 * self.size(d) for d, rake in self.variants())
        return round(reach + 0.01, 4)  # the tip's last position + the wedge + 10 mm, to 0.1 mm


def entry(depth: float, rake_deg: float) -> float:
    """Travel until the blade's face is in the bin down to its tip (the start gap, the face's run d cot alpha
    and 10 mm)."""
    return START_GAP + depth / math.tan(rake_deg * DEG) + 0.01


COARSE = Bin("coarse", 0.008, 0.0016, (4.0, 6.0, 8.0), (30.0, 60.0), (0.5, 1.0))
# The fine bed holds about 10 000 disks whatever their size (depths of 15-40 diameters need a bin some 190 x 60
# diameters); its time step is what the full mode's cost turns on: a spread of 10 % (the smallest disk 0.7 of
# the mean, not 0.4 as at 20 %) and a stiffness of 2500 N/m (overlaps under the bed's weight stay below 0.6 % of
# a diameter at the floor and near 2 % in the passive zone of the deepest blade: grains that stay nearly rigid)
# take 4.6 times fewer steps.
FINE = Bin("fine", 0.004, 0.0004, (15.0, 25.0, 40.0), (30.0, 60.0), (0.5, 1.0), stiffness=2500.0)
FAST = Bin("coarse", 0.008, 0.0016, (4.0, 8.0), (60.0,), (1.0,), length=0.02 + 4.5 * 0.064)


# ------------------------------------------------------------------------------------------ theory
def mckyes_factors(alpha: float, delta: float, phi: float) -> dict[str, float]:
    """N_gamma minimised over the failure-plane angle beta, with that beta and N_c there (angles in rad)."""
    beta = np.linspace(0.5, 89.5, 1781) * DEG
    beta = beta[beta + phi < math.pi / 2 - 1e-6] if phi > 0 else beta
    denominator = math.cos(alpha + delta) + math.sin(alpha + delta) / np.tan(beta + phi)
    n_gamma = (1 / math.tan(alpha) + 1 / np.tan(beta)) / (2 * denominator)
    valid = denominator > 0
    k = int(np.argmin(np.where(valid, n_gamma, np.inf)))
    n_c = (1 + 1 / math.tan(beta[k]) / math.tan(beta[k] + phi)) / denominator[k]
    return {"n_gamma": float(n_gamma[k]), "beta": float(beta[k]), "n_c": float(n_c)}


# ------------------------------------------------------------------------------------------ runs
def blade_design(bed: Bin, depth: float, rake_deg: float, normal: str = "linear", adhesion: float = 0.0,
                 state: Path | None = None) -> dict:
    """The in-memory design of one blade run on ``bed`` (its bin cached under runs/soil_bins)."""
    length, bin_depth = bed.bin_length, bed.bin_depth
    start = entry(depth, rake_deg)
    travel = start + depth
    granular: dict = {"material": MATERIAL, "shape": "disk", "size": {"diameter": bed.diameter, "std": bed.std}}
    if state is None:
        granular["soil_bin"] = {}
    else:
        granular["initial_state"] = str(state)
    overrides = {} if bed.stiffness is None else {"stiffness": bed.stiffness}
    if normal == "luding":
        overrides.update(unloading_ratio=5.0, adhesion_ratio=adhesion)
    if overrides:
        granular["overrides"] = overrides
    return {
        "name": f"validate-blade-{bed.name}",
        "part": {"generator": "wide_blade",
                 "parameters": {"rake_angle": rake_deg * DEG, "depth": depth, "speed": SPEED, "thickness": 0.008,
                                "blade_length": 1.5 * depth / math.sin(rake_deg * DEG) + 0.02, "working_width": 1.0,
                                "bin_length": length, "bin_depth": bin_depth, "wall_height": 0.04,
                                "start_gap": START_GAP},
                 "bodies": {"tool": {"material": TOOL_MATERIAL}}},
        "granular": granular,
        "run": {"duration": round(travel / SPEED / RECORD) * RECORD, "dt_fraction": DT_FRACTION,
                "contact": {"normal": normal, "rolling": "constant"}},
        "analysis": {"transient": (start + 0.25 * depth) / SPEED},
        "output": {"video": False},
    }


def run_blade(data: dict) -> dict:
    """Draft per metre, gamma of the bed and the run's particles for one design."""
    from workbench.analysis.tillage_metrics import tillage_metrics
    from workbench.config import validate_design
    from workbench.simulation import Simulation

    sim = Simulation(validate_design(copy.deepcopy(data)), quiet=True)
    steps = int(round(data["run"]["duration"] / RECORD))
    for k in range(1, steps + 1):  # the tool's power is recorded at every interval: its draft series
        sim.advance(k * RECORD)
    metrics, _ = tillage_metrics(sim)
    v = data["part"]["parameters"]
    mass = np.asarray(sim.scene.mass, float)
    area = v["bin_length"] * v["bin_depth"]
    gamma = 9.81 * float(mass.sum()) / (area * metrics["slice_thickness"])
    return {"draft_per_m": float(metrics["draft_per_m"]), "sd": float(metrics["draft_per_m_sd"]),
            "gamma": gamma, "particles": int(sim.scene.n_particles), "steps": int(sim.engine.step_count),
            "dt": float(sim.dt)}


def bin_state(bed: Bin) -> Path:
    """The cached bed of ``bed`` (settled now if it is not cached), and a plain copy of its positions for
    runs whose contact law differs from the one it was settled with."""
    from workbench.config import validate_design
    from workbench.scene import part_for_design
    from workbench.soil_bin import prepare_bin

    data = blade_design(bed, bed.size(bed.depths[0]), 45.0)
    design = validate_design(data)
    part, _ = part_for_design(design)
    path = prepare_bin(design, part)
    plain = path.with_name(path.stem + "-plain.npz")
    if not plain.is_file():
        with np.load(path) as saved:
            arrays = {k: saved[k] for k in saved.files if k != "soil_bin"}
        np.savez(plain, **arrays)
    return plain


def friction_angle(fast: bool) -> tuple[float, float]:
    """The soil's angle of repose (deg), mean and sd over pours (see the module docstring)."""
    from workbench.validate.repose import pour

    angles = [pour(None, 200 if fast else 250, seed, material=MATERIAL)[0] for seed in ((3,) if fast else (3, 11, 19))]
    return float(np.mean(angles)), float(np.std(angles))


def depth_series(bed: Bin) -> list[dict]:
    rows = []
    for depth_d, rake in bed.variants():
        out = run_blade(blade_design(bed, bed.size(depth_d), rake))
        rows.append({"bin": bed.name, "depth_d": depth_d, "depth": bed.size(depth_d), "rake": rake, **out})
    return rows


def fit_exponent(rows: list[dict]) -> float:
    at45 = [r for r in rows if r["rake"] == 45.0]
    return float(np.polyfit(np.log([r["depth"] for r in at45]), np.log([r["draft_per_m"] for r in at45]), 1)[0])


def cohesion_series(bed: Bin, plain: Path) -> list[dict]:
    """Draft at the middle depth, 45 deg, for adhesion ratio 0 and ``bed.adhesion`` (luding law)."""
    depth = bed.size(bed.depths[len(bed.depths) // 2])
    rows = []
    for ratio in (0.0, *bed.adhesion):
        out = run_blade(blade_design(bed, depth, 45.0, "luding", ratio, plain))
        rows.append({"adhesion": ratio, "depth": depth, **out})
    return rows


def run(out: Path, fast: bool) -> CaseResult:
    from workbench.materials import pair_spec

    started = time.perf_counter()
    phi_deg, phi_sd = friction_angle(fast)
    delta = math.atan(pair_spec(MATERIAL, TOOL_MATERIAL).friction)
    phi = phi_deg * DEG
    beds = (FAST,) if fast else (COARSE, FINE)
    series = {bed.name: depth_series(bed) for bed in beds}
    main = beds[-1]
    rows = series[main.name]
    n = {name: fit_exponent(r) for name, r in series.items()}
    ratios = []
    for r in rows:
        theory = mckyes_factors(r["rake"] * DEG, delta, phi)
        r["n_gamma"] = r["draft_per_m"] / (r["gamma"] * r["depth"] ** 2 * math.sin(r["rake"] * DEG + delta))
        r["theory"] = theory["n_gamma"]
        ratios.append(r["n_gamma"] / theory["n_gamma"])
    middle = [r for r in rows if r["depth_d"] == main.depths[len(main.depths) // 2]]
    by_rake = sorted(middle, key=lambda r: r["rake"])
    rake_rises = all(b["draft_per_m"] > a["draft_per_m"] for a, b in zip(by_rake, by_rake[1:]))
    cohesion = cohesion_series(main, bin_state(main))
    a45 = mckyes_factors(45.0 * DEG, delta, phi)
    base = cohesion[0]["draft_per_m"]
    slope = float(np.polyfit([c["adhesion"] for c in cohesion], [c["draft_per_m"] for c in cohesion], 1)[0])
    for c in cohesion:
        c["implied_c"] = (c["draft_per_m"] - base) / (c["depth"] * a45["n_c"] * math.sin(45.0 * DEG + delta))
    draft_ratio = cohesion[-1]["draft_per_m"] / base
    n_main = n[main.name]
    ratio_mean = float(np.mean(ratios))
    passed = (N_RANGE[0] <= n_main <= N_RANGE[1] and RATIO_RANGE[0] <= ratio_mean <= RATIO_RANGE[1] and rake_rises
              and slope > 0)
    plot = _plot(out, series, cohesion)
    details = _details(series, rows, cohesion, n, phi_deg, phi_sd, delta, a45, fast)
    measured = (f"n = {n_main:.2f} ({main.name}, d/D {main.depths[0]:g}-{main.depths[-1]:g}), N_gamma ratio "
                f"{ratio_mean:.2f}, rake {'rises' if rake_rises else 'does not rise'}; cohesion: draft x "
                f"{draft_ratio:.2f} at kc/k1 {cohesion[-1]['adhesion']:g}")
    target = (f"n {N_RANGE[0]}-{N_RANGE[1]}, N_gamma / McKyes {RATIO_RANGE[0]}-{RATIO_RANGE[1]}, rising with rake; "
              "draft rising with adhesion")
    if fast:
        target += " (fast: coarse bin, n and ratio reported, not judged)"
        passed = rake_rises and slope > 0
    return CaseResult("tillage", "Wide blade draft: depth, rake angle, cohesion (McKyes)", measured, target, passed,
                      plot, details, time.perf_counter() - started)


def _details(series, rows, cohesion, n, phi_deg, phi_sd, delta, a45, fast) -> list[str]:
    lines = ["| bin | depth (mm) | depth / mean d | rake (deg) | disks | draft (N/m) | sd | gamma (N/m^3) | "
             "N_gamma measured | McKyes | ratio |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, rs in series.items():
        for r in rs:
            extra = (f"{r['n_gamma']:.2f} | {r['theory']:.2f} | {r['n_gamma'] / r['theory']:.2f}" if "theory" in r
                     else " | | ")
            lines.append(f"| {name} | {1e3 * r['depth']:.0f} | {r['depth_d']:g} | {r['rake']:g} | {r['particles']} | "
                         f"{r['draft_per_m']:.1f} | {r['sd']:.1f} | {r['gamma']:.0f} | {extra} |")
    exponents = ", ".join(f"{k} bin {v:.2f}" for k, v in n.items())
    lines += ["", f"Depth exponent n (draft ~ d^n, 45 deg): {exponents}.",
              "", f"Friction angle phi = {phi_deg:.1f} +- {phi_sd:.1f} deg: the angle of repose of {MATERIAL} measured "
              "here (fixed-base heap as in the repose case); soil-steel friction angle delta = "
              f"{delta / DEG:.1f} deg (library pair). McKyes factors at 45 deg: N_gamma {a45['n_gamma']:.2f}, "
              f"N_c {a45['n_c']:.2f}, failure plane beta {a45['beta'] / DEG:.1f} deg.", "",
              "| adhesion ratio kc/k1 | draft (N/m) | sd | ratio to kc = 0 | "
              "implied c = dH / (d N_c sin(alpha + delta)) (Pa) |",
              "|---|---|---|---|---|"]
    base = cohesion[0]["draft_per_m"]
    for c in cohesion:
        lines.append(f"| {c['adhesion']:g} | {c['draft_per_m']:.1f} | {c['sd']:.1f} | {c['draft_per_m'] / base:.2f} | "
                     f"{c['implied_c']:.0f} |")
    lines += ["", f"Blade at {SPEED:g} m/s, draft averaged from a quarter of a depth of travel after the blade has "
              "entered the bin to one depth of travel; bins settled once at full friction and cached, time step "
              f"{DT_FRACTION:g} of the smallest collision time. Cohesion runs: Luding's law (unloading ratio 5) "
              "on the same bed (its positions as a plain state)."]
    return lines


def _plot(out: Path, series, cohesion) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = figure("Wide blade draft", "depth (m)", "draft per metre (N/m)")
    plt.close(fig)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10.0, 4.0), dpi=100)
    for name, rows in series.items():
        for rake, marker in ((45.0, "o"), (30.0, "v"), (60.0, "^")):
            pick = [r for r in rows if r["rake"] == rake]
            if pick:
                ax.loglog([r["depth"] for r in pick], [r["draft_per_m"] for r in pick],
                          marker + ("-" if rake == 45 else ""), label=f"{name} bin, {rake:g} deg")
    ax.set_xlabel("depth (m)")
    ax.set_ylabel("draft per metre (N/m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax2.plot([c["adhesion"] for c in cohesion], [c["draft_per_m"] for c in cohesion], "s-")
    ax2.set_xlabel("adhesion ratio kc/k1 (luding)")
    ax2.set_ylabel("draft per metre (N/m)")
    ax2.grid(alpha=0.3)
    return save_figure(fig, Path(out) / "validation_tillage.png")
