"""Cell-wheel seed meter: qualified, multiple and miss indices against wheel speed and cell size.

Runs designs/cell_wheel_meter.yaml with documented overrides (speed, cell length and depth, duration). The
published trend (e.g. the cell-wheel studies summarised in GB/T 6973 test reports) is that the qualified
index falls and the miss index rises as the wheel turns faster.
"""
from __future__ import annotations

import time
from pathlib import Path

from workbench.validate.report import CaseResult, figure, save_figure

DESIGN = Path(__file__).resolve().parents[2] / "designs" / "cell_wheel_meter.yaml"
CELLS = 12
FIT = (0.011, 0.008)  # cell length, depth (m) for the 8 mm maize of the design
UNDERSIZED = (0.0085, 0.005)
OVERSIZED = (0.018, 0.009, 8)  # room for two seeds; only 8 such cells fit on the 60 mm wheel


def meter_indices(rpm: float, cell: tuple = FIT, passages: int = 24, transient: float = 1.0) -> dict:
    """Metrics of a headless run lasting ``transient`` plus ``passages`` cell passages at ``rpm``.

    ``cell`` is (length, depth) in m, optionally with a third item, the cell count (default CELLS)."""
    from workbench.analysis.summary import run_metrics
    from workbench.config import load_design
    from workbench.simulation import Simulation

    cells = int(cell[2]) if len(cell) > 2 else CELLS
    duration = transient + passages / (rpm / 60.0 * cells)
    design = load_design(DESIGN, [f"part.parameters.speed={rpm} rpm", f"part.parameters.cell_length={cell[0]}",
                                  f"part.parameters.cell_depth={cell[1]}", f"part.parameters.cell_count={cells}",
                                  f"run.duration={duration}",
                                  # the inlet feeds about what the cells take away, so the hopper neither
                                  # overflows at low speed nor runs dry at high speed
                                  f"granular.inlet.rate={rpm / 60.0 * cells} Hz",
                                  f"analysis.transient={transient}", "analysis.min_spacings=10",
                                  "output.video=false"])
    sim = Simulation(design)
    t = 0.0
    while t < duration - 1e-9:
        t = min(t + 0.5, duration)
        sim.advance(t)
    metrics, _ = run_metrics(sim)
    return metrics


def run(out: Path, fast: bool) -> CaseResult:
    started = time.perf_counter()
    speeds = [15, 60] if fast else [10, 20, 30, 45, 60]
    passages = 12 if fast else 24
    by_speed = [(rpm, meter_indices(rpm, FIT, passages)) for rpm in speeds]
    by_cell = [] if fast else [(name, meter_indices(20, cell, passages))
                               for name, cell in (("undersized 8.5x5 mm", UNDERSIZED), ("fitting 11x8 mm", FIT),
                                                  ("oversized 18x9 mm, 8 cells", OVERSIZED))]
    q = [m["qualified_index"] for _, m in by_speed]
    miss = [m["miss_index"] for _, m in by_speed]
    falls = q[-1] < q[0]
    rises = miss[-1] > miss[0]
    passed = falls and rises
    fig, ax = figure("Cell-wheel meter, maize 8 mm, 12 cells", "wheel speed (rpm)", "index (%)")
    for key, label in (("qualified_index", "qualified"), ("multiple_index", "multiple"), ("miss_index", "miss")):
        ax.plot(speeds, [m[key] for _, m in by_speed], "o-", label=label)
    ax.legend()
    plot = save_figure(fig, out / "validation_meter.png")
    details = ["| wheel speed (rpm) | cell | spacings | qualified % | multiple % | miss % |",
               "|---|---|---|---|---|---|"]
    details += [f"| {rpm} | fitting 11x8 mm | {m['n_spacings']} | {m['qualified_index']:.1f} | "
                f"{m['multiple_index']:.1f} | {m['miss_index']:.1f} |" for rpm, m in by_speed]
    details += [f"| 20 | {name} | {m['n_spacings']} | {m['qualified_index']:.1f} | {m['multiple_index']:.1f} | "
                f"{m['miss_index']:.1f} |" for name, m in by_cell]
    details += ["", f"designs/cell_wheel_meter.yaml with speed, cell size and duration overridden; {passages} cell "
                "passages after a 1 s start-up per run, the inlet feeding one seed per cell passage, so each index "
                "rests on few spacings (ISO 7256-1 asks for "
                "250): the trend is the validated quantity, not the values."]
    return CaseResult("meter", "Seed meter indices vs wheel speed and cell size",
                      f"qualified {q[0]:.0f} -> {q[-1]:.0f} %, miss {miss[0]:.0f} -> {miss[-1]:.0f} % "
                      f"({speeds[0]} -> {speeds[-1]} rpm)", "qualified falls and miss rises with speed", passed,
                      plot, details, time.perf_counter() - started)
