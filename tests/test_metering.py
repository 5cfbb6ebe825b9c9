"""Metering indices (ISO 7256-1), per-cell fill counts, damage rate, drive loads and wear."""
import math
import re

import numpy as np
import pytest

from workbench.analysis import (
    CV_LABEL, cell_fill_stats, cell_passage_times, damage_rate, metering_indices, theoretical_spacing,
    torque_power_stats, wear_summary,
)
from workbench.errors import UserError
from workbench.geometry import MeterInfo, Motion

V, X_REF = 2.0, 0.05  # forward speed m/s, theoretical spacing m  ->  one release every 25 ms
DT = X_REF / V


def releases_from_spacings(spacings, start=1.0):
    return start + np.concatenate([[0.0], np.cumsum(spacings)]) / V


def test_theoretical_spacing():
    assert theoretical_spacing(2.0, 40.0, 24) == pytest.approx(60 * 2.0 / (40 * 24))
    assert theoretical_spacing(2.0, -40.0, 24) == pytest.approx(0.125)
    with pytest.raises(UserError, match="forward_speed"):
        theoretical_spacing(0.0, 40.0, 24)


def test_perfect_spacing_is_fully_qualified():
    result = metering_indices(1.0 + DT * np.arange(400), V, X_REF)
    assert result.n_spacings == 399 and result.n_releases == 400
    assert result.qualified_index == pytest.approx(100.0)
    assert result.multiple_index == 0.0 and result.miss_index == 0.0
    assert result.precision == pytest.approx(0.0, abs=1e-9)
    assert result.mean_spacing == pytest.approx(X_REF)
    assert result.warnings == []


def test_every_fourth_seed_missing_gives_the_miss_index():
    k = np.arange(1200)
    result = metering_indices(DT * k[k % 4 != 0], V, X_REF)
    n = result.n_spacings
    misses = np.sum(np.diff(k[k % 4 != 0]) == 2)
    assert result.miss_index == pytest.approx(100.0 * misses / n)
    assert result.miss_index == pytest.approx(100 / 3, abs=0.2)
    assert result.multiple_index == 0.0
    assert result.qualified_index == pytest.approx(100.0 - result.miss_index)


def test_doubles_give_the_multiple_index():
    cells = DT * np.arange(300)
    times = np.sort(np.concatenate([cells, cells + 0.1 * DT]))
    result = metering_indices(times, V, X_REF)
    assert result.multiple_index == pytest.approx(100.0 * 300 / 599)
    assert result.miss_index == 0.0
    assert result.qualified_index == pytest.approx(100.0 * 299 / 599)


def test_class_boundaries_follow_iso_7256():
    # spacings of exactly 0.5 X_ref are multiples, exactly 1.5 X_ref still qualified
    result = metering_indices(np.array([0.0, 0.5, 2.0, 3.0]), 1.0, 1.0, min_spacings=1)
    assert result.multiple_index == pytest.approx(100 / 3)
    assert result.miss_index == 0.0 and result.qualified_index == pytest.approx(200 / 3)


def test_uniform_qualified_spacings_approach_one_over_sqrt_twelve():
    rng = np.random.default_rng(11)
    spacings = X_REF * (1.5 - rng.uniform(0.0, 1.0, 40000))  # (0.5, 1.5] X_ref
    result = metering_indices(releases_from_spacings(spacings), V, X_REF)
    assert result.qualified_index == pytest.approx(100.0)
    limit = 100 / math.sqrt(12)
    assert result.precision == pytest.approx(limit, abs=0.4)
    small = metering_indices(releases_from_spacings(spacings[:300]), V, X_REF)
    assert small.precision < limit + 2.0
    assert result.cv_qualified == pytest.approx(result.precision * X_REF / np.mean(spacings), rel=1e-9)
    assert "Chinese" in CV_LABEL


def test_warning_below_min_spacings():
    few = metering_indices(DT * np.arange(100), V, X_REF)
    assert any("few spacings: N = 99 < 250" in w and "95 % interval" in w for w in few.warnings)
    enough = metering_indices(DT * np.arange(251), V, X_REF)
    assert enough.warnings == []


def test_transient_is_discarded_and_order_does_not_matter():
    rng = np.random.default_rng(12)
    steady = 1.0 + DT * np.arange(300)
    startup = rng.uniform(0.0, 0.99, 40)  # chaotic releases while the meter fills
    times = rng.permutation(np.concatenate([startup, steady]))
    result = metering_indices(times, V, X_REF, transient=1.0)
    assert result.n_releases == 300
    assert result.qualified_index == pytest.approx(100.0)
    polluted = metering_indices(times, V, X_REF, transient=0.0)
    assert polluted.qualified_index < 95.0


def test_no_spacings_gives_nan_and_a_warning():
    result = metering_indices(np.array([0.5]), V, X_REF)
    assert result.n_spacings == 0 and math.isnan(result.qualified_index) and math.isnan(result.precision)
    assert result.warnings
    with pytest.raises(UserError, match="x_ref"):
        metering_indices(np.arange(10.0), V, 0.0)


def _meter(omega, cells=12):
    return MeterInfo("wheel", (0.0, 0.0), omega, cells, tuple(2 * math.pi * k / cells for k in range(cells)),
                     -math.pi / 2)


@pytest.mark.parametrize("omega, fall_time", [(math.pi, 0.03), (-math.pi, 0.03), (math.pi, 0.41)])
def test_cell_fill_counts_on_a_synthetic_release_sequence(omega, fall_time):
    meter = _meter(omega)
    rng = np.random.default_rng(13)
    passages = cell_passage_times(meter, 0.0, 6.0)
    assert np.allclose(np.diff(passages), 2 * math.pi / (abs(omega) * 12))
    seeds = rng.choice([0, 1, 2, 3], size=len(passages), p=[0.1, 0.75, 0.1, 0.05])
    releases = np.concatenate([p + fall_time + rng.normal(0.0, 0.002, c) for p, c in zip(passages, seeds)])
    transient, t_end = 1.0, 5.5
    lands = (passages + fall_time >= transient) & (passages + fall_time <= t_end)
    stats = cell_fill_stats(releases, meter, transient, t_end)
    counted = seeds[lands]
    assert stats["cells_passed"] == len(counted)
    assert stats["empty"] == np.sum(counted == 0)
    assert stats["single"] == np.sum(counted == 1)
    assert stats["multiple"] == np.sum(counted >= 2)
    interval = 2 * math.pi / (abs(omega) * 12)
    assert stats["fall_time_offset"] == pytest.approx(fall_time % interval, abs=0.003)
    with_cells = metering_indices(releases, V, X_REF, transient=transient, meter=meter, t_end=t_end)
    assert with_cells.per_cell == stats


def test_passages_follow_a_ramped_wheel():
    motion = Motion(omega=2 * math.pi, ramp_time=0.5)
    meter = _meter(motion.omega, cells=6)
    times = cell_passage_times(meter, 0.0, 3.0, wheel_angle=motion.angle)
    for t in times:
        angles = np.array(meter.cell_angles) + motion.angle(t)
        error = np.min(np.abs(np.angle(np.exp(1j * (angles - meter.discharge_angle)))))
        assert error < 1e-4
    expected = 6 * (motion.angle(3.0) - motion.angle(0.0)) / (2 * math.pi)
    assert abs(len(times) - expected) <= 1
    with pytest.raises(UserError, match="does not rotate"):
        cell_passage_times(_meter(0.0), 0.0, 1.0)


def test_damage_rate():
    assert damage_rate(np.array([10.0, 50.0, 150.0, 200.0]), 100.0) == pytest.approx(50.0)
    assert damage_rate(np.array([100.0]), 100.0) == 0.0  # at the threshold is not above it
    assert math.isnan(damage_rate(np.array([]), 100.0))
    with pytest.raises(UserError, match="damage threshold"):
        damage_rate(np.array([1.0]), 0.0)


def test_torque_and_power_statistics():
    omega = 3.0
    times = np.linspace(0.0, 4.0, 4001)
    torque = np.where(times < 1.0, 50.0, 2.0 + 1.0 * np.sin(2 * math.pi * 2.0 * times))  # start-up spike
    stats = torque_power_stats(times, torque, omega, transient=1.0)
    assert stats["mean_torque"] == pytest.approx(2.0, rel=1e-4)
    assert stats["rms_torque"] == pytest.approx(math.sqrt(4.0 + 0.5), rel=1e-4)
    assert stats["peak_torque"] == pytest.approx(3.0, rel=1e-4)
    assert stats["mean_power"] == pytest.approx(6.0, rel=1e-4)
    assert stats["peak_power"] == pytest.approx(9.0, rel=1e-4)
    varying = torque_power_stats(times, np.full_like(times, 2.0), omega * times / 4.0)
    assert varying["mean_power"] == pytest.approx(2.0 * omega / 2, rel=1e-6)
    with pytest.raises(UserError, match="transient"):
        torque_power_stats(times, torque, omega, transient=10.0)


def test_wear_summary():
    wear = np.array([1.0, 3.0, 0.5, 0.5, 5.0])
    summary = wear_summary(wear, np.array([0, 0, 1, 1, 2]), ["wheel", "hopper", "brush"])
    assert summary["total"] == pytest.approx(10.0)
    assert summary["bodies"]["wheel"] == {"total": 4.0, "share": 40.0, "max": 3.0, "hotspot": 1}
    assert summary["bodies"]["hopper"]["share"] == pytest.approx(10.0)
    assert summary["hotspot"] == {"body": "brush", "primitive": 4, "wear": 5.0}
    empty = wear_summary(np.zeros(2), np.array([0, 0]), ["wheel", "tube"])
    assert empty["bodies"]["tube"]["hotspot"] is None and empty["bodies"]["wheel"]["share"] == 0.0


def test_precision_uses_the_sample_standard_deviation():
    # qualified spacings 0.9 and 1.1 X_ref (plus one miss that must not count): s2 = 0.1414 X_ref
    times = releases_from_spacings(np.array([0.9, 1.1, 2.0]) * X_REF)
    result = metering_indices(times, V, X_REF, min_spacings=1)
    assert result.precision == pytest.approx(100 * math.sqrt(0.02), rel=1e-9)
    assert result.cv_qualified == pytest.approx(100 * math.sqrt(0.02), rel=1e-9)
    assert result.miss_index == pytest.approx(100 / 3)


def _stalled_run():
    """40 rpm, 12 cells, v = 1 m/s (X_ref = 125 mm, one release per 0.125 s) from 1 s to 10.125 s, no release
    from 4.2 s to 8.1 s: the ISSUE-27 meter that stopped for ~3.9 s."""
    t = 1.0 + 0.125 * np.arange(73)
    return t[(t < 4.2) | (t > 8.1)], 1.0, 0.125


def test_a_stall_is_one_miss_spacing_for_iso_but_many_missed_seeds_for_gbt():
    times, v, x_ref = _stalled_run()
    result = metering_indices(times, v, x_ref, transient=1.0, t_end=10.125)
    # ISO 7256-1 shares: the 4 s gap is one of 41 spacings
    assert result.n_spacings == 41 and result.miss_index == pytest.approx(100 / 41)
    assert result.qualified_index == pytest.approx(100 * 40 / 41)
    # GB/T 6973 against N' = 9.125 s / 0.125 s = 73 theoretical spacings; the 4 s gap holds 31 seeds
    assert result.n_theoretical == 73 and result.missed_seeds == 31
    assert result.gbt_miss_index == pytest.approx(100 * 31 / 73)
    assert result.gbt_qualified_index == pytest.approx(100 - 100 * 31 / 73)
    assert result.gbt_multiple_index == 0.0
    assert [(s.start, s.duration, s.missed, s.open) for s in result.stalls] == [(4.125, pytest.approx(4.0), 31, False)]
    assert any(w.startswith("meter stalled") and "from 4.12 s" in w for w in result.warnings)


def test_gbt_indices_match_iso_without_gaps_and_count_doubles_against_n_prime():
    perfect = metering_indices(1.0 + DT * np.arange(400), V, X_REF, transient=1.0, t_end=1.0 + 399.4 * DT)
    assert perfect.n_theoretical == 399 and perfect.gbt_qualified_index == pytest.approx(100.0)
    assert perfect.stalls == [] and perfect.missed_seeds == 0
    cells = DT * np.arange(300)
    doubles = metering_indices(np.sort(np.concatenate([cells, cells[::10] + 0.1 * DT])), V, X_REF)
    assert doubles.n_theoretical == 299  # the span of the releases: t_end not given
    assert doubles.gbt_multiple_index == pytest.approx(100 * 30 / 299)
    assert doubles.gbt_qualified_index == pytest.approx(100 - 100 * 30 / 299)


def test_single_skips_count_one_seed_each_for_both_definitions():
    k = np.arange(1200)
    kept = k[k % 4 != 0]  # every fourth seed missing: gaps of 2 X_ref
    result = metering_indices(DT * kept, V, X_REF)
    gaps = int(np.sum(np.diff(kept) == 2))
    assert result.missed_seeds == gaps and result.stalls == []
    assert result.gbt_miss_index == pytest.approx(100 * gaps / result.n_theoretical)


def test_a_meter_that_stops_for_good_shows_an_open_stall_and_the_missed_tail():
    times = 1.0 + DT * np.arange(100)  # releases until 3.475 s, then nothing up to t_end = 6 s
    result = metering_indices(times, V, X_REF, transient=1.0, t_end=6.0, min_spacings=1)
    assert result.qualified_index == pytest.approx(100.0)  # the spacings alone look perfect
    assert len(result.stalls) == 1 and result.stalls[0].open and result.stalls[0].start == pytest.approx(times[-1])
    assert result.n_theoretical == 200 and result.missed_seeds == round((6.0 - times[-1]) / DT) - 1
    assert result.gbt_qualified_index < 55.0
    none = metering_indices(np.zeros(0), V, X_REF, transient=1.0, t_end=6.0)
    assert none.missed_seeds == none.n_theoretical == 200 and none.gbt_miss_index == pytest.approx(100.0)
    assert none.stalls[0].open and none.stalls[0].duration == pytest.approx(5.0)


def test_running_indices_only_see_releases_up_to_the_time():
    from workbench.analysis import RunningIndices

    times, v, x_ref = _stalled_run()
    running = RunningIndices(times, v, x_ref, transient=1.0)
    assert running.at(0.5) is None  # before the transient no index exists
    early = running.at(3.0)
    assert early.n_releases == 17 and early.stalls == [] and early.qualified_index == pytest.approx(100.0)
    during = running.at(6.0)  # 1.875 s into the stall: open, the spacings still look perfect
    assert during.qualified_index == pytest.approx(100.0) and during.stalls[0].open
    assert during.gbt_miss_index > 30.0
    final = running.at(10.125)
    assert final.gbt_miss_index == pytest.approx(100 * 31 / 73) and not final.stalls[0].open


def test_wilson_interval_brackets_the_share_and_narrows_with_n():
    from workbench.analysis import wilson_interval

    low, high = wilson_interval(40, 41)
    assert low < 100 * 40 / 41 < high <= 100.0 and low == pytest.approx(87.4, abs=0.1)
    wide, narrow = wilson_interval(5, 10), wilson_interval(500, 1000)
    assert wide[1] - wide[0] > 5 * (narrow[1] - narrow[0])
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    with pytest.raises(UserError, match="stall_factor"):
        metering_indices(np.arange(10.0), V, X_REF, stall_factor=1.0)


def test_the_table_shows_both_definitions_empty_cells_and_the_stall():
    from workbench.analysis.summary import format_table, index_metrics

    times, v, x_ref = _stalled_run()
    result = metering_indices(times, v, x_ref, transient=1.0, t_end=10.125)
    metrics = {"qualified_index": result.qualified_index, "multiple_index": result.multiple_index,
               "miss_index": result.miss_index, "n_spacings": result.n_spacings, "cells_empty": 30,
               "cells_passed": 72, "x_ref": x_ref, **index_metrics(result)}
    assert metrics["stalls"] == 1 and metrics["stall_longest"] == pytest.approx(4.0)
    assert metrics["stall_longest_start"] == pytest.approx(4.125) and "4.12 s" in metrics["stall_intervals"]
    table = format_table(metrics)
    flat = re.sub(r" {2,}", "  ", table)  # the label column's width follows the longest label of the table
    assert "qualified index A (ISO 7256-1)  97.6 %" in flat
    assert "qualified index (GB/T 6973, of N')  57.5 %" in flat
    assert "cells passed empty" in table and "30 of 72 cells" in table
    assert "spacings analysed N  41" in flat and "theoretical spacings N'  73" in flat
    assert "STALLED (1): no release for 4.00 s from 4.12 s" in table
    calm = format_table({"qualified_index": 99.0, "stalls": 0})
    assert "STALLED" not in calm


def test_a_seed_lifted_back_beside_the_release_line_counts_again_but_a_bounce_does_not():
    """A recirculating meter (inner-cell ring: released seeds fall back into the pool and are lifted again)
    releases the same seed many times; a seed bouncing on the line is still released once."""
    from engine_helpers import engine, material, wall, world
    from kernels import disk_scene

    el = dict(restitution=0.9, friction=0.0)
    scene = disk_scene([[0.0, 0.05]], 0.004, material(**el), segments=[(-0.1, -0.006, 0.1, -0.006)],
                       wall_material=wall(**el), **world(gravity=(0.0, -9.81), domain=(-0.2, -0.2, 0.2, 0.2),
                                                         release_line=(0.0, -0.05, 0.05)))
    eng = engine("linear")
    eng.load(scene)
    eng.step(int(0.6 / eng.dt))  # falls through the line and bounces (up to ~4 cm, inside the line's span)
    assert list(eng.drain_events()["id"]) == [0]

    def carry(to):  # move the seed (as a cell lifting it would) and let it go
        state = eng.save_state()
        for name in ("x", "v", "vp"):
            state[name][0] = to if name == "x" else 0.0
        eng.load_state(state)
        eng.contacts.rebuild[None] = 1

    carry([0.0, 0.045])  # straight up, inside the line's span: not re-armed
    eng.step(int(0.15 / eng.dt))
    assert len(eng.drain_events()["id"]) == 0
    carry([0.08, 0.05])  # beside the line, 5 cm above it: re-armed
    eng.step(5)
    carry([0.0, 0.03])
    eng.step(int(0.15 / eng.dt))
    assert list(eng.drain_events()["id"]) == [0]
