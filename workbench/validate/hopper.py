"""2D hopper discharge: the flow rate follows the Beverloo 2D form W = C (D - k d)^1.5 and not the fill height."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from workbench.validate.report import CaseResult, figure, save_figure

SEED_DIAMETER = 0.008
EXPONENT, EXPONENT_TOLERANCE = 1.5, 0.1
HEIGHT_TOLERANCE = 0.15  # relative rate change between a high and a low fill level


SILO_WIDTH, SILO_HEIGHT = 0.2, 1.1
# windows (fractions of the seeds in the silo) for high and low fill; the first 30 % leave while the loosely
# placed bed is still compacting, so they are not used
HIGH, LOW = (0.30, 0.50), (0.50, 0.70)


# Fills (random seeds of the placement) per orifice, whose rates are averaged. One fill per orifice passed
# (exponent 1.48) until a change of round-off alone (fast-math off) moved the rates by 4-6 % and the exponent
# to 1.36: one fill is a sample, not a measurement. Three fills, fixed before any run with them; the fast
# subset for CI keeps one.
SEEDS = (1, 2, 3)


def hopper_design(orifice: float, count: int, duration: float, seed: int = 1) -> dict:
    return {
        "name": "validate_hopper",
        "part": {"generator": "hopper", "parameters": {
            "width": SILO_WIDTH, "orifice_width": orifice, "wall_angle": "90 deg", "height": SILO_HEIGHT,
            "fill_height": SILO_HEIGHT - 0.02}},
        "granular": {"material": "maize", "size": {"diameter": SEED_DIAMETER, "std": 0.0004}, "count": count},
        "run": {"duration": duration, "contact": {"normal": "linear", "rolling": "constant"}, "random_seed": seed},
        "output": {"video": False},
    }


def discharge(orifice: float, count: int, duration: float, until: float = LOW[1] + 0.05,
              seed: int = 1) -> np.ndarray:
    """Sorted release-line crossing times of one discharge, stopped once ``until`` of the seeds are out."""
    from workbench.config import validate_design
    from workbench.simulation import Simulation

    sim = Simulation(validate_design(hopper_design(orifice, count, duration, seed)))
    t = 0.0
    while t < duration - 1e-12 and len(sim.release_times()) < until * count:
        t = min(t + 0.25, duration)
        sim.advance(t)
    return np.sort(sim.release_times())


def steady_rate(times: np.ndarray, lo: float, hi: float, count: int | None = None) -> float:
    """Seeds per second from the cumulative count between fractions lo..hi of ``count`` seeds (default: all
    released); 0 when fewer than 5 seeds came out in that window (a jammed orifice)."""
    n = len(times) if count is None else count
    a, b = int(lo * n), min(int(hi * n), len(times))
    if b - a < 5:
        return 0.0
    return float(np.polyfit(times[a:b], np.arange(a, b), 1)[0])


def beverloo_fit(widths: np.ndarray, rates: np.ndarray, d: float) -> tuple[float, float, float]:
    """Exponent b, k and C of W = C (D - k d)^b, by scanning k and regressing log W on log(D - k d)."""
    best = None
    for k in np.linspace(0.0, 0.95 * widths.min() / d, 400):
        x = np.log(widths - k * d)
        b, c = np.polyfit(x, np.log(rates), 1)
        residual = float(np.sum((np.log(rates) - (b * x + c)) ** 2))
        if best is None or residual < best[0]:
            best = (residual, float(b), float(k), float(np.exp(c)))
    assert best is not None
    return best[1], best[2], best[3]


def run(out: Path, fast: bool) -> CaseResult:
    started = time.perf_counter()
    ratios = np.array([6.0, 9.0, 12.0] if fast else [6.0, 7.5, 9.0, 10.5, 12.0])
    widths = ratios * SEED_DIAMETER
    count = 500 if fast else 1400
    seeds = SEEDS[:1] if fast else SEEDS
    rates, high, low, spread = [], [], [], []
    for w in widths:
        fills = [discharge(float(w), count, 8.0, seed=seed) for seed in seeds]
        per_fill = [steady_rate(t, HIGH[0], LOW[1], count) for t in fills]
        rates.append(float(np.mean(per_fill)))
        spread.append((min(per_fill), max(per_fill)))
        high.append(float(np.mean([steady_rate(t, *HIGH, count) for t in fills])))
        low.append(float(np.mean([steady_rate(t, *LOW, count) for t in fills])))
    rates_a = np.array(rates)
    ok_rates = all(lo > 0 for lo, _ in spread)  # no fill of any orifice jammed (so every mean is > 0 too)
    exponent, k, c = beverloo_fit(widths, rates_a, SEED_DIAMETER) if ok_rates else (float("nan"),) * 3
    change = max(abs(h - lo) / max(0.5 * (h + lo), 1e-9) for h, lo in zip(high, low))
    passed = ok_rates and abs(exponent - EXPONENT) <= EXPONENT_TOLERANCE and change <= HEIGHT_TOLERANCE
    fig, ax = figure("2D hopper discharge", "orifice width D / d", "discharge rate (seeds/s)")
    ax.plot(ratios, rates_a, "o", label="measured (30-70 % released)")
    ax.plot(ratios, high, "^", ms=4, label="high fill (30-50 %)")
    ax.plot(ratios, low, "v", ms=4, label="low fill (50-70 %)")
    if ok_rates:
        fine = np.linspace(max(k + 0.05, ratios.min() * 0.9), ratios.max() * 1.05, 100)
        ax.plot(fine, c * ((fine - k) * SEED_DIAMETER) ** exponent, "-",
                label=f"fit C (D - {k:.2f} d)^{exponent:.2f}")
    ax.legend()
    plot = save_figure(fig, out / "validation_hopper.png")
    bed = count * np.pi * (SEED_DIAMETER / 2) ** 2 / 0.82 / SILO_WIDTH
    details = ["| D / d | rate (seeds/s) | fills: lowest - highest | rate, high fill | rate, low fill |",
               "|---|---|---|---|---|"]
    details += [f"| {r:g} | {w:.1f} | {a:.1f} - {b:.1f} | {h:.1f} | {lo:.1f} |"
                for r, w, (a, b), h, lo in zip(ratios, rates, spread, high, low)]
    details += ["", f"Flat-bottomed silo {SILO_WIDTH * 1e3:.0f} mm wide, {count} maize disks (d = 8 mm, sd 0.4 mm) "
                f"settling to a bed about {bed * 1e3:.0f} mm ({bed / SILO_WIDTH:.1f} silo widths) deep, "
                f"{len(seeds)} random fill{'s' if len(seeds) > 1 else ''} (seeds {', '.join(map(str, seeds))}) "
                "per orifice, their rates averaged. Rates are fitted to the cumulative release count between "
                "30 % and 70 % of the seeds (the first 30 % leave "
                "while the loosely placed bed compacts); 'high' fill is the 30-50 % window, 'low' fill 50-70 % "
                f"(the bed is still about {(1 - LOW[1]) * bed * 1e3:.0f} mm deep at its end). "
                "Fit: the exponent b and k of W = C (D - k d)^b together, scanning k and regressing "
                "log W on log(D - k d). Orifices below 6 d arch and jam intermittently in 2D (4 d and 5 d "
                "stalled in trial runs), so they are left out.",
                f"Fitted k = {k:.2f}; largest high/low fill rate change {100 * change:.1f} % "
                f"(target <= {100 * HEIGHT_TOLERANCE:.0f} %)."]
    return CaseResult("hopper", "2D hopper discharge (Beverloo)", f"exponent {exponent:.2f} (k = {k:.2f}), fill "
                      f"effect {100 * change:.0f} %", f"{EXPONENT} +- {EXPONENT_TOLERANCE}; fill effect <= "
                      f"{100 * HEIGHT_TOLERANCE:.0f} %", passed, plot, details, time.perf_counter() - started)
