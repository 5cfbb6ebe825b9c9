"""Simulation health: a blow-up (dt too large, stiffness too high), deep overlaps, energy growing without
input and seeds escaping through a gap stop the run with an explanation and keep the last good checkpoint."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.config import validate_design
from workbench.errors import SimulationError
from workbench.health import (
    HealthRecord, Start, check_energy, check_escapes, check_overlaps, deepest_overlap, mechanical_energy,
    overlap_cause,
)
from workbench.run import run_design

sys.path.insert(0, str(Path(__file__).parent / "bad_inputs"))
from make_corpus import _line, drawing  # noqa: E402

sys.path.pop(0)

WHERE = {"time": 0.1, "step": 10}
FALLING = [{"position": [f"{x} mm", "20 mm"], "radius": "2.5 mm"} for x in (-10, 0, 10)]


def box_design(**sections) -> dict:
    design = {"name": "health", "part": {"generator": "box", "parameters": {"width": "40 mm", "height": "40 mm"}},
              "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"}, "count": 20},
              "run": {"duration": "0.1 s", "checkpoint_interval": "0.01 s"},
              "analysis": {"transient": "0 s"}, "output": {"video": False, "fps": 100}}
    for key, values in sections.items():
        design[key].update(values)
    return design


def _fails(design: dict, folder: Path, tmp_path: Path) -> SimulationError:
    with pytest.raises(SimulationError) as caught:
        run_design(validate_design(design, source_path=tmp_path / "health.yaml"), folder, video=False, quiet=True)
    return caught.value


def _assert_last_good_checkpoint_kept(folder: Path, error: SimulationError) -> None:
    assert not (folder / "metrics.json").exists()
    with np.load(folder / "checkpoint.npz") as checkpoint:
        assert 0 < int(checkpoint["step_count"]) < error.step
        assert np.all(np.isfinite(checkpoint["x"])) and np.all(np.isfinite(checkpoint["v"]))


# ------------------------------------------------------------------------------------ whole runs


@pytest.mark.filterwarnings("ignore:time step")
def test_dt_far_too_large_stops_and_keeps_the_checkpoint(tmp_path):
    design = box_design(granular={"count": None, "particles": FALLING}, run={"dt": "1 ms"})
    error = _fails(design, tmp_path / "run", tmp_path)
    assert "run.dt" in str(error) and "unstable" in str(error)
    _assert_last_good_checkpoint_kept(tmp_path / "run", error)


@pytest.mark.filterwarnings("ignore:time step")
def test_huge_stiffness_stops_and_names_stiffness(tmp_path):
    design = box_design(granular={"count": None, "particles": FALLING, "overrides": {"stiffness": "1e9 N/m"}},
                        run={"dt": "20 us"})
    error = _fails(design, tmp_path / "run", tmp_path)
    assert "stiffness" in str(error) and "run.dt" in str(error)
    _assert_last_good_checkpoint_kept(tmp_path / "run", error)


def test_cli_exit_code_3_without_traceback(tmp_path, capsys):
    design = tmp_path / "blowup.yaml"
    design.write_text("part: {generator: box, parameters: {width: 40 mm, height: 40 mm}}\n"
                      "granular: {material: maize, shape: disk, size: {diameter: 5 mm}, count: 20}\n"
                      "run: {duration: 0.05 s, dt_fraction: 0.9}\nanalysis: {transient: 0 s}\n"
                      "output: {video: false, fps: 100}\n")
    with pytest.warns(UserWarning):
        code = main(["run", str(design), "--out", str(tmp_path / "runs"), "--no-video", "--quiet"])
    err = capsys.readouterr().err
    assert code == 3
    assert err.startswith("simulation failed") and "run.dt_fraction" in err and "Traceback" not in err
    assert err.count("simulation failed") == 1


def test_soft_seeds_sinking_into_each_other_are_detected(tmp_path):
    stack = [{"position": ["0 mm", f"{y} mm"], "radius": "2.5 mm"} for y in (2.5, 7.6, 12.7, 17.8)]
    design = box_design(granular={"count": None, "particles": stack, "overrides": {"stiffness": "2 N/m"}})
    error = _fails(design, tmp_path / "run", tmp_path)
    assert "overlap" in str(error) and "stiffness" in str(error)
    _assert_last_good_checkpoint_kept(tmp_path / "run", error)


def test_seeds_escaping_through_a_gap_in_the_floor(tmp_path):
    walls = [((-20, 40), (-20, 0)), ((-20, 0), (-6, 0)), ((6, 0), (20, 0)), ((20, 0), (20, 40))]
    (tmp_path / "gap.dxf").write_text(drawing([_line("WALLS", a, b) for a, b in walls]))
    design = box_design(run={"duration": "0.3 s"})
    design["part"] = {"dxf": "gap.dxf", "layers": {"WALLS": {"motion": "fixed"}},
                      "fill_region": [["-15 mm", "5 mm"], ["15 mm", "5 mm"], ["15 mm", "35 mm"], ["-15 mm", "35 mm"]]}
    error = _fails(design, tmp_path / "run", tmp_path)
    assert "gap" in str(error) and "left the domain" in str(error)
    x = float(str(error).split(" at (")[1].split(" mm")[0])
    assert -6 <= x <= 6, "the message points at the gap"
    _assert_last_good_checkpoint_kept(tmp_path / "run", error)


def test_a_healthy_box_passes(tmp_path):
    result = run_design(validate_design(box_design(), source_path=tmp_path / "ok.yaml"), tmp_path / "run",
                        video=False, quiet=True)
    assert (tmp_path / "run" / "metrics.json").exists() and not result.reused


def test_energy_injected_into_a_resting_box_is_detected(tmp_path):
    """Through Simulation.check_health: pump velocity into the state (as an unstable integrator would)."""
    from workbench.simulation import Simulation

    sim = Simulation(validate_design(box_design(), source_path=tmp_path / "ok.yaml"))
    sim.advance(0.02)
    state = sim.engine.save_state()
    state["v"] = state["v"] + np.array([0.0, 1.0])  # every seed thrown upwards
    sim.engine.load_state(state)
    with pytest.raises(SimulationError, match="energy grew.*run.dt_fraction"):
        sim.check_health()


def test_energy_injected_into_a_driven_meter_is_detected(tmp_path):
    """The cell wheel turns, so energy may rise by the work it does, but not by a kick from nowhere."""
    from workbench.config import load_design
    from workbench.simulation import Simulation

    root = Path(__file__).resolve().parents[1]
    sim = Simulation(load_design(root / "designs" / "cell_wheel_meter.yaml",
                                 ["granular.count=40", "granular.inlet=null", "part.parameters.hopper_height=60mm"]))
    assert sim.moving
    for t in (0.02, 0.04, 0.06):
        sim.advance(t)  # healthy steps with the wheel working on the seeds
    assert np.sum(sim.engine.loads()["work"]) != 0.0
    state = sim.engine.save_state()
    state["v"] = state["v"] + np.array([0.0, 3.0])  # every seed thrown upwards
    sim.engine.load_state(state)
    with pytest.raises(SimulationError, match="energy grew.*moving parts put in.*run.dt_fraction"):
        sim.check_health()


# ------------------------------------------------------------------------------------ the checks alone


def _brute_force(position, radius, owner):
    best = 0.0
    for i in range(len(position)):
        for j in range(i + 1, len(position)):
            if owner[i] != owner[j]:
                depth = radius[i] + radius[j] - np.linalg.norm(position[i] - position[j])
                best = max(best, depth / min(radius[i], radius[j]))
    return best


@pytest.mark.parametrize("seed", range(5))
def test_deepest_overlap_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 60
    position = rng.uniform(0, 0.05, (n, 2))
    radius = rng.uniform(0.001, 0.004, n)
    owner = rng.integers(0, 40, n)
    depth, i, j = deepest_overlap(position, radius, owner)
    assert depth == pytest.approx(_brute_force(position, radius, owner), abs=1e-12)
    if depth > 0:
        assert owner[i] != owner[j]


def test_pebbles_of_one_clump_may_overlap():
    pebbles = {"position": np.array([[0.0, 0.0], [0.001, 0.0]]), "radius": np.array([0.002, 0.002]),
               "owner": np.array([0, 0])}
    check_overlaps(pebbles, np.array([True]), WHERE)
    pebbles["owner"] = np.array([0, 1])
    with pytest.raises(SimulationError, match="overlap by 150%"):
        check_overlaps(pebbles, np.array([True, True]), WHERE)
    check_overlaps(pebbles, np.array([True, False]), WHERE)  # a removed seed does not count


def _state(velocity, y, alive=None, released=None):
    n = len(y)
    return {"position": np.column_stack([np.zeros(n), y]), "velocity": np.asarray(velocity, float),
            "angular_velocity": np.zeros(n), "mass": np.full(n, 2.0), "inertia": np.full(n, 1.0),
            "alive": np.ones(n, bool) if alive is None else np.asarray(alive),
            "released": np.zeros(n, bool) if released is None else np.asarray(released)}


def test_mechanical_energy_counts_motion_and_height():
    state = _state([[3.0, 4.0]], [1.5])
    energy = mechanical_energy(state, (0.0, -10.0), (-1.0, 0.5, 1.0, 2.0))
    assert energy == pytest.approx(0.5 * 2 * 25 + 2 * 10 * (1.5 - 0.5))


def test_energy_may_fall_but_not_grow_without_input():
    record, gravity, domain = HealthRecord(), (0.0, -9.81), (-1.0, 0.0, 1.0, 1.0)
    check_energy(_state([[0.0, 0.0]] * 2, [0.5, 0.5]), gravity, domain, record, where=WHERE)
    check_energy(_state([[0.0, 0.0]] * 2, [0.2, 0.2]), gravity, domain, record, where=WHERE)
    with pytest.raises(SimulationError, match="energy grew.*no moving part"):
        check_energy(_state([[0.0, 3.0]] * 2, [0.5, 0.5]), gravity, domain, record, where=WHERE)
    # a seed removed: a new reference
    check_energy(_state([[0.0, 9.0]] * 2, [0.5, 0.5], alive=[True, False]), gravity, domain, record, where=WHERE)


def test_energy_may_grow_by_the_work_of_the_moving_bodies():
    record, gravity, domain = HealthRecord(), (0.0, -9.81), (-1.0, 0.0, 1.0, 1.0)
    resting = _state([[0.0, 0.0]] * 2, [0.5, 0.5])
    check_energy(resting, gravity, domain, record, work=4.0, where=WHERE)  # reference: 19.6 J, 4 J done so far
    thrown = _state([[0.0, 3.0]] * 2, [0.5, 0.5])  # 18 J of motion more
    check_energy(thrown, gravity, domain, record, work=4.0 + 18.0, where=WHERE)  # the bodies put it in
    with pytest.raises(SimulationError, match="energy grew.*more than the 2 J the moving parts put in"):
        check_energy(thrown, gravity, domain, record, work=4.0 + 2.0, where=WHERE)
    # bodies that take energy out (negative work) lower the budget
    with pytest.raises(SimulationError, match="energy grew"):
        check_energy(resting, gravity, domain, record, work=4.0 - 10.0, where=WHERE)


def test_released_seeds_are_not_escapes():
    n = 40
    gone = np.zeros(n, bool)
    gone[:10] = True
    check_escapes(_state(np.zeros((n, 2)), np.zeros(n), alive=~gone, released=gone), has_release_line=True,
                  where=WHERE)
    with pytest.raises(SimulationError, match="without crossing the release line"):
        check_escapes(_state(np.zeros((n, 2)), np.zeros(n), alive=~gone), has_release_line=True, where=WHERE)
    with pytest.raises(SimulationError, match="thrown out.*unstable"):
        check_escapes(_state(np.full((n, 2), 500.0), np.zeros(n), alive=~gone), has_release_line=True,
                      speed_limit=20.0, where=WHERE)


def test_one_stray_seed_is_an_escape_named_with_its_place_and_edge():
    n = 40
    gone = np.arange(n) == 7
    state = _state(np.zeros((n, 2)), np.zeros(n), alive=~gone, released=np.zeros(n, bool))
    state["position"][7] = [0.031, 0.012]
    with pytest.raises(SimulationError) as caught:
        check_escapes(state, has_release_line=False, where=WHERE, domain=(-0.03, -0.01, 0.03, 0.05), since=0.09)
    text = str(caught.value)
    assert "seed 7 left the domain through the domain's right edge at (31.0 mm, 12.0 mm)" in text
    assert "between t = 0.09 s and 0.1 s" in text and "gap" in text


def test_seeds_below_the_release_line_within_its_span_left_through_the_outlet():
    """A seed that leaves through the outlet under the release line (the meter's discharge) is no escape,
    even if it was never counted as crossing it; one beside the outlet is."""
    n = 3
    state = _state(np.zeros((n, 2)), np.array([0.0, -0.09, -0.09]), alive=[True, False, True])
    state["position"][1, 0] = 0.004
    line = (-0.08, -0.01, 0.01)
    check_escapes(state, has_release_line=True, release_line=line, where=WHERE)
    state["alive"][2] = False
    state["position"][2, 0] = 0.02
    with pytest.raises(SimulationError, match="seed 2 left the domain"):
        check_escapes(state, has_release_line=True, release_line=line, where=WHERE)


def _start(position, radius, speed=None, walls=()):
    position = np.asarray(position, float)
    speed = np.zeros(len(position)) if speed is None else np.asarray(speed, float)
    return Start(position, speed, np.asarray(radius, float), list(walls))


def test_escape_causes_are_read_from_the_start():
    from workbench.geometry.primitives import Segment

    state = _state(np.zeros((2, 2)), np.array([0.0, -0.2]), alive=[True, False])
    wall = [Segment((-0.1, 0.0), (0.1, 0.0))]
    on_wall = _start([[0.0, 0.0], [0.0, 0.001]], [0.0025, 0.0025], walls=wall)
    with pytest.raises(SimulationError, match=r"seed 1 .*started overlapping a wall .*1.5 mm into it"):
        check_escapes(state, has_release_line=False, where=WHERE, start=on_wall, dt=1e-5)
    thrown = _start([[0.0, 0.0], [0.0, 0.02]], [0.0025, 0.0025], speed=[0.0, 100.0], walls=wall)
    with pytest.raises(SimulationError, match=r"100 m/s, 2 mm per time step.*more than 50% of its radius"):
        check_escapes(state, has_release_line=False, where=WHERE, start=thrown, dt=2e-5)
    with pytest.raises(SimulationError, match=r"sinks 3.18 mm into the wall.*more than its radius"):
        check_escapes(state, has_release_line=False, where=WHERE, start=thrown, dt=1e-6, collision_time=1e-4)
    calm = _start([[0.0, 0.0], [0.0, 0.02]], [0.0025, 0.0025], speed=[0.0, 1.0], walls=wall)
    with pytest.raises(SimulationError, match="gap"):
        check_escapes(state, has_release_line=False, where=WHERE, start=calm, dt=1e-5, collision_time=1e-4)


def test_deep_overlap_names_the_cause_from_the_state():
    state = _state(np.zeros((2, 2)), np.zeros(2))
    apart = _start([[0.0, 0.0], [0.01, 0.0]], [0.0025, 0.0025])
    same = _start([[0.0, 0.0], [0.0001, 0.0]], [0.0025, 0.0025])
    assert "started 0.1 mm apart" in overlap_cause(0, 1, 0.0025, state, same, (0.0, -9.81), 1e-5)
    assert "granular.particles" in overlap_cause(0, 1, 0.0025, state, same, (0.0, -9.81), 1e-5)
    assert "Gravity is 981 m/s^2, 100 times" in overlap_cause(0, 1, 0.0025, state, apart, (0.0, -981.0), 1e-5)
    state["velocity"][1] = [-200.0, 0.0]
    assert "approach at 200 m/s" in overlap_cause(0, 1, 0.0025, state, apart, (0.0, -9.81), 1e-5)
    state["velocity"][1] = [-100.0, 0.0]
    assert "sink 3.18 mm into each other" in overlap_cause(0, 1, 0.0025, state, apart, (0.0, -9.81), 1e-6, 1e-4)
    state["velocity"][1] = [-0.2, 0.0]
    assert "stiffness" in overlap_cause(0, 1, 0.0025, state, apart, (0.0, -9.81), 1e-5, 1e-4)


def test_seed_spawned_on_a_wall_stops_the_run_naming_it(tmp_path):
    """One seed placed across the box's left wall (its centre outside): pushed out, it falls out of the
    domain. One stray seed is an escape."""
    seeds = FALLING + [{"position": ["-21 mm", "20 mm"], "radius": "2.5 mm"}]
    design = box_design(granular={"count": None, "particles": seeds}, run={"duration": "0.2 s"})
    error = _fails(design, tmp_path / "run", tmp_path)
    text = str(error)
    assert "seed 3 left the domain" in text and "started overlapping a wall" in text, text


def test_seed_thrown_at_100_m_per_s_stops_the_run_naming_it(tmp_path):
    seeds = FALLING + [{"position": ["0 mm", "8 mm"], "radius": "2.5 mm", "velocity": ["100 m/s", "0 m/s"]}]
    design = box_design(granular={"count": None, "particles": seeds}, run={"duration": "0.05 s"})
    error = _fails(design, tmp_path / "run", tmp_path)
    text = str(error)
    assert "seed 3 left the domain through the domain's right edge" in text, text
    assert "moves at up to 100 m/s" in text and "goes through" in text, text
