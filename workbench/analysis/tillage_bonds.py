"""Broken bonds of a run with ``run.bonds``: how many over time, by cause, and where.

The kernels count every break by cause (``kernels.bonds.counts``, exact however many) and keep each break
as an event (step, pebbles, position) in a buffer of ``EngineConfig.events`` slots that the host drains
(``kernels.bonds.drain``). The run drains it before every chunk of steps and at every output time
(`drain_breaks`), so the buffer holds one chunk's breaks at most; breaks past its size within one chunk
are not kept (their count still is): `drain_breaks` returns how many were lost, the run reports the sum
as ``bond_events_lost`` in metrics.json, in the table and as a warning, and the ``where`` figures then
describe the breaks kept only.

Outputs (`bond_metrics`, `BondBreaks`): metrics ``bonds_made``, ``bonds_broken`` and by cause,
``broken_bond_fraction``, ``bond_breaks_kept``, ``bond_events_lost``, the first break's time and the
breaks' mean position and depth below the soil surface; the time series column ``bonds_broken``
(cumulative, at each output time); ``bond_breaks.csv`` (one row a break: time, pebbles, cause, x, y) and
``bond_breaks.png`` (broken bonds over time; where they broke, coloured by time).
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

BREAK_FIELDS = ("time", "a", "b", "cause", "x", "y")


def drain_breaks(engine) -> tuple[list[tuple[float, int, int, int, float, float]], int]:
    """The breaks buffered since the last call (sorted by step, then pebbles) and how many of them the
    buffer had no room for."""
    from kernels.bonds import drain

    recorded = int(engine.bonding.n_bond_events[None])
    if recorded == 0:
        return [], 0
    lost = max(0, recorded - int(engine.bonding.bev_step.shape[0]))
    ev = drain(engine)
    rows = [(float(t), int(a), int(b), int(c), float(p[0]), float(p[1]))
            for t, a, b, c, p in zip(ev["time"], ev["a"], ev["b"], ev["cause"], ev["position"])]
    return rows, lost


def broken_total(counts: dict[str, int]) -> int:
    return int(sum(v for k, v in counts.items() if k.startswith("bonds_broken_")))


def bond_metrics(sim, surface: float | None = None) -> tuple[dict, list[str]]:
    """Bond counts, broken fraction and where the kept breaks lie (``surface``: the soil surface's y, for
    their depth below it), and a warning when break events were lost."""
    from kernels.bonds import counts

    from workbench.analysis.tillage import bond_breakage

    c = counts(sim.engine)
    broken = broken_total(c)
    out: dict = dict(c)
    out.update(bond_breakage(c["bonds_made"], broken) if broken <= c["bonds_made"] else
               {"bonds_made": c["bonds_made"], "bonds_broken": broken})
    breaks = sim.sensors.bond_breaks
    lost = int(sim.sensors.bond_events_lost)
    out.update(bond_breaks_kept=len(breaks), bond_events_lost=lost)
    notes = []
    if lost:
        notes.append(f"{lost} of {broken} bond breaks were not kept (more than {sim.engine.config.events} in one "
                     "chunk of steps): bonds_broken counts them all, the break positions in bond_breaks.csv and "
                     "the bond_break_* figures describe the kept ones only")
    if breaks:
        arr = np.asarray(breaks, float)
        out["bond_break_first"] = float(arr[:, 0].min())
        out["bond_break_x_mean"] = float(arr[:, 4].mean())
        if surface is not None:
            out["bond_break_depth_mean"] = float(surface - arr[:, 5].mean())
    return out, notes


class BondBreaks:
    """``bond_breaks.csv`` and ``bond_breaks.png`` of a run with bonds (a record writer, like TimeSeries)."""

    name = "bond_breaks"

    def __init__(self, folder: Path, sim):
        self.folder, self.sim, self.metrics = Path(folder), sim, {}

    def snapshot(self, index, snap) -> None:  # a record writer: everything is written at the end
        pass

    def abort(self) -> None:
        pass

    def finish(self) -> list[str]:
        from workbench.files import atomic_text

        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(BREAK_FIELDS)
        writer.writerows(self.sim.sensors.bond_breaks)
        atomic_text(self.folder / "bond_breaks.csv", buf.getvalue())
        plot_breaks(self.sim, self.folder / "bond_breaks.png")
        return ["bond_breaks.csv", "bond_breaks.png"]


def plot_breaks(sim, path: Path) -> Path:
    """Broken bonds over time (cumulative, by the counts) and the kept breaks' positions over the bodies."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sim.sensors.rows
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7.0, 6.5), dpi=100, gridspec_kw={"height_ratios": [1, 1.3]})
    times = [0.0] + [r["time"] for r in rows if "bonds_broken" in r]
    broken = [0.0] + [r["bonds_broken"] for r in rows if "bonds_broken" in r]
    ax.step(times, broken, where="post", color="firebrick")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("broken bonds (cumulative)")
    made = sim.engine.bonding.bond_counts.to_numpy()[3]
    lost = int(sim.sensors.bond_events_lost)
    ax.set_title(f"{sim.design.name}: {int(broken[-1])} of {int(made)} bonds broken"
                 + (f" ({lost} break positions not kept)" if lost else ""))
    ax.grid(alpha=0.3)
    for body in sim.info.part.bodies:
        for prim in body.primitives:
            points = np.asarray(getattr(prim, "endpoints", ()), float).reshape(-1, 2)
            if len(points) == 2:
                ax2.plot(points[:, 0], points[:, 1], "k-", lw=1)
    breaks = np.asarray(sim.sensors.bond_breaks, float).reshape(-1, len(BREAK_FIELDS))
    if len(breaks):
        dots = ax2.scatter(breaks[:, 4], breaks[:, 5], c=breaks[:, 0], s=6, cmap="viridis")
        fig.colorbar(dots, ax=ax2, label="time of break (s)")
    xmin, ymin, xmax, ymax = sim.scene.domain
    ax2.set_xlim(xmin, xmax)
    ax2.set_ylim(ymin, ymax)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.set_title("where bonds broke (tool and bin at t = 0)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


__all__ = ["BREAK_FIELDS", "BondBreaks", "bond_metrics", "broken_total", "drain_breaks", "plot_breaks"]
