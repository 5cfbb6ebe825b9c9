"""The benchmark plumbing: LAMMPS log/data parsing, deck-matched scenes, the DXF drum, the drum travel bound."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from bench import cases, peer_lammps, timing
from kernels.engine import _travel_rate
from kernels.laws import composition
from kernels.scene import ARC

DATA = """LAMMPS data file via write_data, version 29 Sep 2021, timestep = 2000

3 atoms
1 atom types

0 0.5 xlo xhi
0 0.25 ylo yhi
-0.005 0.005 zlo zhi

Atoms # sphere

3 1 0.006 3750 0.30 0.003 0 0 0 0
1 1 0.006 3750 0.10 0.003 0 0 0 0
2 1 0.008 3750 0.20 0.004 0 0 0 0

Velocities

2 0.5 -0.25 0 0 0 3.0
1 0.1 0.2 0 0 0 -1.0
3 0 0 0 0 0 0
"""

LOG = """PARAMS dim=2 d=0.006 mass=0.000424 kn=10000 dt=9.6e-06
Loop time of 0.5 on 1 procs for 200 steps with 3 atoms
TIMED_RUN_BEGIN
Loop time of 2.0 on 2 procs for 1000 steps with 3 atoms
"""


def test_read_data_sorts_by_id_and_pairs_velocities(tmp_path):
    path = tmp_path / "s.data"
    path.write_text(DATA)
    st = peer_lammps.read_data(path)
    assert list(st.ids) == [1, 2, 3]
    np.testing.assert_allclose(st.position, [[0.1, 0.003], [0.2, 0.004], [0.3, 0.003]])
    np.testing.assert_allclose(st.velocity, [[0.1, 0.2], [0.5, -0.25], [0.0, 0.0]])
    np.testing.assert_allclose(st.angular_velocity, [-1.0, 3.0, 0.0])
    np.testing.assert_allclose(st.diameter, [0.006, 0.008, 0.006])
    assert st.box == (0.0, 0.0, 0.5, 0.25)


def test_read_data_rejects_a_file_without_atoms(tmp_path):
    path = tmp_path / "bad.data"
    path.write_text("just text\n")
    with pytest.raises(RuntimeError, match="Atoms"):
        peer_lammps.read_data(path)


def test_timed_loop_takes_the_run_after_the_marker():
    assert peer_lammps.timed_loop(LOG) == (2.0, 1000, 3)
    assert peer_lammps.params(LOG)["kn"] == 1e4
    with pytest.raises(RuntimeError, match="TIMED_RUN_BEGIN"):
        peer_lammps.timed_loop("Loop time of 1 on 1 procs for 2 steps with 3 atoms")


def test_deck_dt_is_a_fiftieth_of_the_pair_collision_time():
    mass = 2500 * 0.006 * math.pi * 0.003**2
    zeta = -math.log(0.5) / math.sqrt(math.pi**2 + math.log(0.5) ** 2)
    t_c = math.pi / math.sqrt(1e4 / (0.5 * mass) * (1 - zeta**2))
    assert cases.deck_dt() == pytest.approx(t_c / 50, rel=1e-12)


def _state(n=4):
    x = (np.arange(n) + 0.5) * 0.0062
    return peer_lammps.DataFile(ids=np.arange(1, n + 1), diameter=np.full(n, 0.006),
                                position=np.stack([x, np.full(n, 0.003)], 1), velocity=np.zeros((n, 2)),
                                angular_velocity=np.zeros(n), box=(0.0, 0.0, n * 0.0062, 0.1))


def test_box_scene_matches_the_deck_contact_parameters():
    scene = cases.box_scene(_state())
    walls = set(int(m) for m in scene.body_material)
    laws = composition("linear")
    table = laws.pair_table(scene.materials, scene.pairs, 2 / 7, 0.5, walls)
    col = {name: i for i, name in enumerate(laws.columns)}
    # one material for particles and walls: k_n = 1e4 N/m for both contact kinds, as in LAMMPS
    assert table[0, 0, col["stiffness"]] == pytest.approx(1e4)
    assert table[0, 0, col["friction"]] == 0.5 and scene.materials[0].restitution == 0.5
    np.testing.assert_allclose(scene.mass, 2500 * 0.006 * math.pi * 0.003**2)
    np.testing.assert_allclose(scene.inertia, 0.5 * scene.mass * 0.003**2)
    assert scene.n_primitives == 3 and scene.dt == pytest.approx(cases.deck_dt())


def test_drum_comes_from_a_dxf_circle_and_needs_no_rebuild_for_turning(tmp_path):
    scene = cases.drum_scene(_state(), 0.4564, omega=1.0)
    assert list(scene.prim_kind) == [ARC]
    cx, cy, r, _start, sweep = scene.prim_data[0]
    assert (cx, cy) == pytest.approx((0.0, 0.0), abs=1e-12) and r == pytest.approx(0.4564)
    assert abs(sweep) == pytest.approx(2 * math.pi)
    assert scene.body_motion[0, 2] == 1.0
    assert _travel_rate(scene) == 0.0  # a full circle turning about its centre moves no wall point
    off_centre = cases.drum_scene(_state(), 0.4564, omega=1.0)
    off_centre.body_motion[0, 0] = 0.1  # rotating about another point: every point moves
    assert _travel_rate(off_centre) == pytest.approx(1.0 * (0.1 + 0.4564))


def test_cpu_ticks_reads_steal_and_total_from_proc_stat(tmp_path):
    stat = tmp_path / "stat"
    stat.write_text("cpu  100 5 20 800 3 0 2 70 9 0\ncpu0 50 2 10 400 1 0 1 35 0 0\n")
    assert timing.cpu_ticks(str(stat)) == (70, 100 + 5 + 20 + 800 + 3 + 0 + 2 + 70)
    assert timing.cpu_ticks(str(tmp_path / "missing")) is None
    stat.write_text("intr 1 2 3\n")
    assert timing.cpu_ticks(str(stat)) is None


def test_settledness_counts_overlapping_pairs_per_disk_and_the_rms_speed():
    # disks of diameter 6, 6 and 8 mm at x = 0.100, 0.105 and 0.1118: 1-2 overlap by 1 mm, 2-3 by 0.2 mm,
    # 1-3 are 11.8 mm apart (> 7 mm); a lone fourth disk far away
    state = peer_lammps.DataFile(ids=np.arange(1, 5), diameter=np.array([0.006, 0.006, 0.008, 0.006]),
                                 position=np.array([[0.1, 0.0], [0.105, 0.0], [0.1118, 0.0], [0.3, 0.0]]),
                                 velocity=np.array([[3.0, 4.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
                                 angular_velocity=np.zeros(4), box=(0.0, -0.1, 0.4, 0.1))
    touching, rms = timing.settledness(state)
    assert touching == pytest.approx(2 / 4)
    assert rms == pytest.approx(math.sqrt(25.0 / 4))
    state.position[2, 0] = 0.1122  # 2-3 now 7.2 mm apart: 0.2 mm of gap
    assert timing.settledness(state)[0] == pytest.approx(1 / 4)


def test_markdown_table_has_ratios():
    r = timing.CaseResult(case="bed", particles=10, steps=5, ours=[4.0, 2.0, 3.0], lammps_1=[1.0],
                          lammps_2=[1.5, 1.5])
    s = r.summary()
    assert s["ours"] == 3.0 and s["ratio_1"] == 3.0 and s["ratio_2"] == 2.0
    assert "| bed | 10 | 5 | — | 3 | 1 | 1.5 | 3.00 | 2.00 |" in timing.markdown([r], "t")
    r.stepper = "serial"
    assert "| bed | 10 | 5 | serial | 3 |" in timing.markdown([r], "t")
    # by round: ours 4, 2, 3 against 1.5, 1.5 -> the first two rounds' ratios 2.67 and 1.33, median 2.0
    assert s["ratio_2_by_round"] == pytest.approx(2.0)
    drift = timing.CaseResult(case="bed", particles=10, steps=5, ours=[1.0, 1.2, 3.0, 3.3, 3.6],
                              lammps_2=[0.5, 0.6, 1.5, 1.65, 1.8])  # the machine speeds up 3x mid-run
    assert drift.summary()["ratio_2"] == pytest.approx(2.0) == drift.summary()["ratio_2_by_round"]
    drift.lammps_2 = [0.5, 0.6, 0.7, 1.65, 1.8]  # one round where only LAMMPS stayed slow
    assert drift.summary()["ratio_2_by_round"] == pytest.approx(2.0)
    assert "| 2.00 | 0 | — | — | — |" in timing.markdown([drift], "t")
    drift.touching, drift.rms_speed, drift.steal = 1.97, 0.0201, [0.02, 0.11, 0.01]
    assert "| 2.00 | 0 | 1.97 | 0.020 | 2 % (11 %) |" in timing.markdown([drift], "t")
    assert timing.flatness([r, drift]) == pytest.approx(1.0)  # both medians are 3.0
    assert timing.flatness([r, timing.CaseResult(case="big", particles=20, steps=5, ours=[2.5])]) == 1.2
    assert timing.flatness([r]) is None
    case = timing._case_json(drift)  # the results JSON keeps every repeat beside the medians
    assert case["ours_repeats"] == drift.ours and case["lammps_2_repeats"] == drift.lammps_2
    assert case["ours"] == 3.0 and case["lammps_1_repeats"] == []


def test_auto_stepper_is_the_one_workbench_run_picks():
    import argparse

    from workbench.scene import LANES_MIN_PARTICLES, choose_stepper

    ap = argparse.ArgumentParser()
    timing.engine_arguments(ap, "x")
    auto = ap.parse_args([])
    assert auto.stepper == "auto" and auto.threads == 2
    assert timing.stepper_for(auto, LANES_MIN_PARTICLES - 1) == (True, 1)  # serial below the lanes size
    assert timing.stepper_for(auto, LANES_MIN_PARTICLES) == (True, 2) == timing.stepper_for(auto, 10**6)
    assert timing.stepper_for(ap.parse_args(["--arch", "cuda"]), 100) == (False, 1)
    assert timing.stepper_for(ap.parse_args(["--serial"]), 10**6) == (True, 1)
    assert timing.stepper_for(ap.parse_args(["--stepper", "parallel"]), 100) == (False, 1)
    # no more lanes than the cores: lanes beyond them would wait for lanes that never run
    three = ap.parse_args(["--stepper", "lanes", "--threads", "3"])
    assert timing.stepper_for(three, 100) == (True, min(3, len(os.sched_getaffinity(0))))
    assert timing.stepper_name(False, 1, auto.threads) == "parallel, 2 threads"
    assert timing.stepper_name(True, 2, auto.threads) == "lanes, 2 threads"
    assert choose_stepper("cpu", 10**6, threads=1) == (True, 1)  # one thread: no lanes to share
    with pytest.raises(ValueError, match="CPU stepper"):
        choose_stepper("cuda", 100, stepper="lanes")


@pytest.mark.heavy
def test_meter_bench_times_the_cpu_steppers_of_the_default_design():
    from bench import bench_meter
    from kernels.runtime import thread_count

    small = ["granular.count=30", "granular.inlet=null", "part.parameters.hopper_height=60mm"]
    frame = 1 / 30  # the design's output fps: the bench advances frame by frame, as `workbench run` does
    # the two CPU steppers `workbench run` picks; the parallel one goes through the same code with another
    # run.stepper value (its label is checked above) and needs a compile of its own kernels in a
    # cold CI cache, for a stepper that runs this design at a fiftieth of real time (bench/results/meter.md)
    rows = [bench_meter.time_meter(bench_meter.DEFAULT_DESIGN, small, s, warmup=frame, duration=2 * frame)
            for s in ("serial", "lanes")]
    assert rows[0]["stepper"] == "serial"
    assert rows[1]["stepper"] == f"lanes, {thread_count()} threads" or thread_count() == 1
    for r in rows:
        assert r["seeds_alive_max"] == 30 and r["steps"] == pytest.approx(2 * frame / r["dt"], abs=2)
        assert r["particle_steps_per_s"] == pytest.approx(r["steps_per_s"] * r["seeds_alive_mean"], rel=1e-6)
        assert r["simulated_s"] == pytest.approx(2 * frame, abs=r["dt"]) and 0.0 < r["engine_share"] <= 1.0


def test_instruction_counts_are_read_from_a_callgrind_dump():
    from bench.instructions import dumped

    # the head and tail of a dump that callgrind_control --dump requested: its summary line reads 0
    dump = ("# callgrind format\nversion: 1\ndesc: Trigger: dump bonds-10\nevents: Ir\nsummary: 0\n\n"
            "fn=(1) x\n1 3\n\ntotals: 34949755\n")
    assert dumped(dump) == 34949755
    with pytest.raises(RuntimeError, match="totals"):
        dumped("valgrind: command not found\n")
