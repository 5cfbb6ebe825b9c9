"""Broken bonds over time and where (workbench.analysis.tillage_bonds): the engine's break events drained with
the count of those its buffer had no room for, the metrics, the table rows and the run's outputs."""
from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from workbench.analysis.summary import format_table
from workbench.analysis.tillage_bonds import BondBreaks, bond_metrics, broken_total, drain_breaks
from workbench.simulation import Sensors


def _bursting_block(events: int):
    """A hexagonal block of bonded disks flying apart radially: every bond breaks within a few steps."""
    from engine_helpers import SMALL, material, wall, world
    from kernels import EngineConfig, disk_scene
    from kernels.bonds import BondSpec
    from kernels.engine import StepOptions, shared_engine

    r = 0.002
    rows = [[i * 2 * r + (r if j % 2 else 0.0), j * r * math.sqrt(3)] for j in range(6) for i in range(8)]
    pos = np.array(rows) - np.mean(rows, axis=0)
    vel = 2.0 * pos / np.max(np.linalg.norm(pos, axis=1))
    scene = disk_scene(pos, r, material(friction=0.5), velocities=vel, segments=[(-0.4, -0.4, 0.4, -0.4)],
                       wall_material=wall(), **world())
    scene.bonds = BondSpec(at=0.0, normal_stiffness=2e9, shear_stiffness=1e9, tensile_strength=1e3,
                           tensile_sd=0.0, shear_strength=1e3, shear_sd=0.0, gap=1e-4, seed=2)
    eng = shared_engine(EngineConfig(normal="linear", bonds=True, serial=True, events=events, **SMALL))
    eng.load(scene, StepOptions(dt_fraction=0.05))
    return eng


@pytest.mark.heavy  # compiles a bonded engine with an 8-slot event buffer
def test_breaks_past_the_event_buffer_are_counted_as_lost_not_dropped_silently():
    from kernels.bonds import counts

    eng = _bursting_block(events=8)
    eng.step(400)
    c = counts(eng)
    broken = broken_total(c)
    assert c["bonds_made"] > 50 and broken > 8  # more breaks than the buffer holds
    kept, lost = drain_breaks(eng)
    assert len(kept) == 8 and lost == broken - 8
    assert drain_breaks(eng) == ([], 0)  # drained: the buffer starts empty again
    # kept rows: time, pebbles a < b, a cause index, a position inside the block's reach
    assert all(a < b and 0 <= cause <= 2 and abs(x) < 0.1 and abs(y) < 0.1 for _, a, b, cause, x, y in kept)


def _fake_sim(made: int, by_cause: tuple[int, int, int], breaks: list[tuple], lost: int, rows: list[dict]):
    fields = SimpleNamespace(bond_counts=SimpleNamespace(to_numpy=lambda: np.array([*by_cause, made])))
    sensors = Sensors(rows=rows, bond_breaks=breaks, bond_events_lost=lost)
    part = SimpleNamespace(bodies=[])
    return SimpleNamespace(engine=SimpleNamespace(bonding=fields, bonds=True, config=SimpleNamespace(events=8)),
                           sensors=sensors, design=SimpleNamespace(name="bonded"), info=SimpleNamespace(part=part),
                           scene=SimpleNamespace(domain=(-0.1, -0.1, 0.1, 0.1)))


def test_bond_metrics_report_counts_causes_where_and_lost_events(tmp_path):
    breaks = [(0.01, 1, 2, 0, 0.02, -0.03), (0.03, 4, 9, 1, 0.04, -0.05)]
    sim = _fake_sim(40, (3, 1, 0), breaks, lost=2, rows=[{"time": 0.02, "bonds_broken": 1.0},
                                                         {"time": 0.04, "bonds_broken": 4.0}])
    out, notes = bond_metrics(sim, surface=0.0)
    assert out["bonds_made"] == 40 and out["bonds_broken"] == 4 and out["broken_bond_fraction"] == 0.1
    assert out["bonds_broken_tension"] == 3 and out["bonds_broken_shear"] == 1
    assert out["bond_breaks_kept"] == 2 and out["bond_events_lost"] == 2
    assert out["bond_break_first"] == 0.01 and out["bond_break_x_mean"] == pytest.approx(0.03)
    assert out["bond_break_depth_mean"] == pytest.approx(0.04)
    assert len(notes) == 1 and "2 of 4 bond breaks were not kept" in notes[0]
    table = format_table(out)
    assert "bonds broken" in table and re.search(r"break positions not kept \(buffer full\) +2$", table, re.M)
    assert "mean depth of the breaks" in table and "40.0 mm" in table
    written = BondBreaks(tmp_path, sim).finish()
    assert written == ["bond_breaks.csv", "bond_breaks.png"]
    lines = (tmp_path / "bond_breaks.csv").read_text().splitlines()
    assert lines[0] == "time,a,b,cause,x,y" and len(lines) == 3
    assert (tmp_path / "bond_breaks.png").stat().st_size > 1000
    clean, notes = bond_metrics(_fake_sim(40, (0, 0, 0), [], 0, []))
    assert clean["bonds_broken"] == 0 and clean["bond_events_lost"] == 0 and not notes
    assert "bond_break_first" not in clean
