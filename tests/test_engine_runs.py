"""Runs of the engine: checkpoints, the same bits on every stepper and thread count, no recompilation
between scenes, the lanes' guards, and wall-slot capacities (physics: test_engine_system.py)."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from engine_helpers import SMALL, engine, hex_gas, material, wall, world
from kernels import EngineConfig, disk_scene
from kernels.engine import compiled_kernel_count
from kernels.runtime import thread_count


def test_checkpoint_resume_is_bit_identical():
    rng = np.random.default_rng(2)
    pos, rad, vel = hex_gas(8, 0.0105, 0.005, rng, 0.2)
    scene = disk_scene(pos, rad, material(friction=0.5), velocities=vel, segments=[(-0.1, -0.05, 0.1, -0.05)],
                       wall_material=wall(friction=0.5), **world(gravity=(0.0, -9.81)))
    eng = engine("linear", "spring")
    eng.load(scene)
    eng.step(300)
    saved = eng.save_state()
    eng.step(400)
    ref = eng.save_state()
    eng.load(scene)
    eng.load_state(saved)
    eng.step(400)
    again = eng.save_state()
    for name in ref:
        assert np.array_equal(ref[name], again[name]), name


def test_a_state_of_other_laws_is_refused_naming_what_it_lacks():
    """A state saved by an engine whose laws keep other history (here: no rolling spring) does not load
    onto this one: a ValueError names the missing fields, and the engine's state is unchanged."""
    scene = disk_scene([[0.0, 0.0]], 0.005, material(), **world())
    plain = engine("linear", "none")
    plain.load(scene)
    saved = plain.save_state()
    eng = engine("linear", "spring")
    eng.load(scene)
    before = eng.save_state()
    with pytest.raises(ValueError, match="lacks h_roll, hw_roll: it was saved by an engine of other contact laws"):
        eng.load_state(saved)
    for name, value in eng.save_state().items():
        assert np.array_equal(value, before[name]), name


def _summed_in_lane_is_sound(eng, lanes: int) -> int:
    """A pebble whose contacts the pair phase sums itself (pmode 1) must have all its owners in its own
    lane (ids in its lane's share of the pebbles). Returns how many pebbles are in mode 1."""
    p = eng.pebble.n_pebbles[None]
    cap = eng.contacts.nlist.shape[2]
    c = eng.contacts
    mode, rcount, rlist = c.pmode.to_numpy()[:p], c.rcount.to_numpy()[:p], c.rlist.to_numpy()[:p]
    for q in np.flatnonzero(mode):
        lane = ((q + 1) * lanes - 1) // p  # stepper._span's share that holds q
        owners = rlist[q, : rcount[q]] // cap
        assert np.all(owners >= lane * p // lanes), (q, owners)
    return int(mode.sum())


class _TwoLanes:
    """A lane choice that runs every launch on two lanes (kernels.lane_choice.LaneChoice's interface)."""

    def next(self, steps: int) -> tuple[int, int]:
        return 2, steps

    def record(self, lanes: int, steps: int, seconds: float, stopped: bool, timed: bool = True) -> None:
        assert lanes == 2 and not stopped


@pytest.mark.heavy
@pytest.mark.skipif(thread_count() < 2, reason="needs two CPU threads")
def test_rewinding_to_a_checkpoint_on_two_lanes_is_bit_identical():
    """load_state onto an engine that kept stepping (no load in between): the lanes stepper's per-pebble
    summation modes belong to the lists of the moment, so they must not survive into the restored lists.
    Shuffled ids give many pebbles with owners in the other lane."""
    from kernels.fields import BAR_PATIENCE

    rng = np.random.default_rng(5)
    pos, rad, vel = hex_gas(12, 0.0098, 0.005, rng, 0.5)
    order = rng.permutation(len(rad))
    scene = disk_scene(pos[order], rad[order], material(friction=0.5), velocities=vel[order],
                       segments=[(-0.1, -0.08, 0.1, -0.08)], wall_material=wall(friction=0.5),
                       **world(gravity=(0.0, -9.81)))
    eng = engine("linear", "spring", lanes=2)
    eng.load(scene)
    # two lanes throughout, however busy the host and however the lane choice would time them (the modes
    # checked are those of two lanes; a launch on one lane leaves modes that fit one lane only)
    eng.lanes.barrier[BAR_PATIENCE] = 2**31 - 1
    eng.lane_choice = _TwoLanes()
    eng.step(300)
    saved = eng.save_state()
    eng.step(600)
    ref = eng.save_state()
    assert int(ref["n_rebuilds"]) > int(saved["n_rebuilds"]) + 1
    assert 0 < _summed_in_lane_is_sound(eng, 2) < scene.n_pebbles  # both ways are in use
    eng.load_state(saved)
    _summed_in_lane_is_sound(eng, 2)
    eng.step(600)
    again = eng.save_state()
    for name in ref:
        assert np.array_equal(ref[name], again[name]), name


@pytest.mark.heavy
def test_an_engine_for_disks_without_peaks_gives_the_same_bits():
    """EngineConfig(clumps=False, peaks=False) compiles the pebble poses, lever arms and damage peaks out:
    every other state field and the body loads must match the general engine bit for bit (here on two lanes
    against the serial stepper, shuffled ids so contacts also go through the slots), and the peaks stay 0."""
    rng = np.random.default_rng(5)
    pos, rad, vel = hex_gas(12, 0.0098, 0.005, rng, 0.5)
    order = rng.permutation(len(rad))
    scene = disk_scene(pos[order], rad[order], material(friction=0.5), velocities=vel[order],
                       segments=[(-0.1, -0.08, 0.1, -0.08)], arcs=[(0.0, -0.05, 0.01, 0.0, math.pi)],
                       wall_material=wall(friction=0.5), **world(gravity=(0.0, -9.81)))
    full = engine("linear", "spring")
    lean = engine("linear", "spring", lanes=min(2, thread_count()), clumps=False, peaks=False)
    states = []
    for eng in (full, lean):
        eng.load(scene)
        eng.step(600)
        states.append(eng.save_state())
    ref, got = states
    assert ref["peak_force"].max() > 0 and ref["peak_energy"].max() > 0
    assert not got["peak_force"].any() and not got["peak_energy"].any()
    assert np.abs(ref["acc_impulse"]).max() > 0
    assert set(ref) - set(got) == {"ppos", "pvel"}  # a disk's pebble pose is its particle's
    for name in got:
        if name not in ("peak_force", "peak_energy", "h_on"):  # h_on: a pair's flag only serves the peaks
            assert np.array_equal(ref[name], got[name]), name
    clump = disk_scene(pos[:4], rad[:4], material(), **world())
    clump.pebble_offset[2] = (0.001, 0.0)  # one disk off its particle's centre
    with pytest.raises(ValueError, match="clumps=True"):
        lean.load(clump)


@pytest.mark.heavy
def test_the_next_steps_drift_in_the_gather_gives_the_same_bits_for_any_launch_lengths():
    """Each step's gather runs the next step's kick-drift, all but the last step of a launch, whose particles
    the next launch drifts first: launches of any length give the same bits, with moving walls, a release
    line and particles leaving the domain, on the serial stepper of the general build and on two lanes of
    the disk build."""
    rng = np.random.default_rng(11)
    pos, rad, vel = hex_gas(12, 0.0098, 0.005, rng, 0.8)
    order = rng.permutation(len(rad))
    motion = np.array([0.0, -0.05, 4.0, 0.05, 0, 0, 0.002, 0, 6.0, 0])  # the arc turns and shakes
    scene = disk_scene(pos[order], rad[order], material(friction=0.5), velocities=vel[order],
                       segments=[(-0.1, -0.08, 0.1, -0.08)], arcs=[(0.0, -0.05, 0.01, 0.0, math.pi)],
                       wall_material=wall(friction=0.5), motion=motion,
                       **world(gravity=(0.0, -9.81), domain=(-0.056, -0.09, 0.056, 0.5)))
    scene.release_line = (-0.05, -0.05, 0.05)
    for eng in (engine("linear", "spring"),
                engine("linear", "spring", lanes=min(2, thread_count()), clumps=False, peaks=False)):
        runs = []
        for launches in ((1000,), (250, 1, 2, 747)):
            eng.load(scene)
            events = []
            for n in launches:
                eng.step(n)
                events.append(eng.drain_events())
            events = {name: np.concatenate([e[name] for e in events]) for name in events[0]}
            runs.append((eng.save_state(), eng.loads(), events, eng.counters()))
        (ref, ref_loads, ref_events, ref_counts), (got, got_loads, got_events, got_counts) = runs
        assert ref_counts == got_counts and ref_counts["alive"] < scene.n_particles  # some left the domain
        assert len(ref_events["id"]) > 0
        for name in ref:
            assert np.array_equal(ref[name], got[name]), name
        for name in ref_loads:
            assert np.array_equal(ref_loads[name], got_loads[name]), name
        for name in ref_events:
            assert np.array_equal(ref_events[name], got_events[name]), name


def test_new_scene_compiles_nothing():
    eng = engine("linear")
    rng = np.random.default_rng(0)
    pos, rad, vel = hex_gas(5, 0.011, 0.005, rng, 0.1)
    eng.load(disk_scene(pos, rad, material(), velocities=vel, segments=[(-0.1, -0.05, 0.1, -0.05)],
                        wall_material=wall(), **world()))
    eng.step(5)
    before = compiled_kernel_count()
    pos2, rad2, vel2 = hex_gas(7, 0.009, 0.004, rng, 0.3)  # other count, sizes, geometry, speed
    motion = np.array([0.0, 0.0, 3.0, 0.1, 0, 0, 0.001, 0, 5.0, 0])
    eng.load(disk_scene(pos2, rad2, material(restitution=0.7), velocities=vel2,
                        arcs=[(0.0, 0.0, 0.09, 0.0, 2 * math.pi)], segments=[(-0.05, 0.0, 0.05, 0.0)],
                        wall_material=wall(), motion=motion, **world()))
    eng.step(5)
    assert compiled_kernel_count() == before


DETERMINISM_SCRIPT = r"""
import sys, json, math, numpy as np
sys.path.insert(0, {tests!r})
from kernels.runtime import ensure_init
ensure_init(threads=int(sys.argv[1]))
from engine_helpers import engine, material, wall, world
from kernels import disk_scene
rng = np.random.default_rng(7)
n = 1500
rad = rng.uniform(0.002, 0.003, n)
pos = np.stack([rng.uniform(-0.09, 0.09, n), rng.uniform(-0.05, 0.25, n)], axis=1)
keep = [0]
for i in range(1, n):
    if np.all(np.linalg.norm(pos[keep] - pos[i], axis=1) > rad[keep] + rad[i]):
        keep.append(i)
pos, rad = pos[keep], rad[keep]
motion = np.array([0.0, -0.08, 2.0, 0, 0, 0, 0, 0, 0, 0])
kw = dict(friction=0.5, restitution=0.5, rolling_friction=0.05)
scene = disk_scene(pos, rad, material(**kw), arcs=[(0.0, -0.08, 0.11, math.pi, math.pi)],
                   segments=[(-0.11, -0.08, -0.11, 0.3), (0.11, -0.08, 0.11, 0.3)], wall_material=wall(**kw),
                   motion=motion, **world(gravity=(0.0, -9.81), domain=(-0.3, -0.3, 0.3, 0.4)))
mode = sys.argv[3]
eng = engine("linear", "spring", serial=mode != "parallel", lanes=int(sys.argv[1]) if mode == "lanes" else 1)
eng.load(scene)
eng.step(1000)
st = eng.save_state()
np.savez(sys.argv[2], **st)
"""


@pytest.mark.heavy
@pytest.mark.timeout(600)
def test_bit_identical_on_one_and_two_threads_and_serial(tmp_path):
    script = tmp_path / "det.py"
    script.write_text(DETERMINISM_SCRIPT.format(tests=str(Path(__file__).parent)))
    outs = []
    for threads, mode in ((1, "parallel"), (2, "parallel"), (2, "serial"), (2, "lanes")):
        out = tmp_path / f"state{threads}{mode}.npz"
        subprocess.run([sys.executable, str(script), str(threads), str(out), mode], check=True,
                       cwd=Path(__file__).parent.parent)
        outs.append(np.load(out))
    for other in outs[1:]:  # 1 thread, 2 threads, the single-launch stepper on 1 and on 2 lanes: bit for bit
        for name in outs[0].files:
            assert np.array_equal(outs[0][name], other[name]), name
    assert json.dumps(int(outs[0]["n_rebuilds"])) != "0"


@pytest.mark.heavy
def test_single_precision_runs_the_same_physics(tmp_path):
    """precision f32 (a new process: the precision is fixed when Taichi starts) keeps restitution right."""
    script = tmp_path / "f32.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from kernels.runtime import ensure_init\n"
        "ensure_init(precision='f32')\n"
        "from engine_helpers import engine, single_disk_on_floor\n"
        "eng = engine('linear')\n"
        "eng.load(single_disk_on_floor([0.0, -0.5], y0=0.0055))\n"
        "eng.step(int(4 * eng.collision_time / eng.dt) + 200)\n"
        "st = eng.state()\n"
        "print(st['position'].dtype, st['velocity'][0, 1] / 0.5)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).parent.parent).stdout.split()
    assert out[-2] == "float32"
    assert float(out[-1]) == pytest.approx(0.5, rel=0.01)


def test_lanes_are_checked_before_a_launch_could_hang():
    from kernels.engine import Engine
    from kernels.runtime import thread_count

    with pytest.raises(ValueError, match="serial=True"):
        EngineConfig(lanes=2)  # lanes share the single launch: the parallel stepper has none
    with pytest.raises(ValueError, match="exceeds the runtime"):
        Engine(EngineConfig(serial=True, lanes=thread_count() + 1, **SMALL))


@pytest.mark.heavy
@pytest.mark.skipif(thread_count() < 2, reason="needs two CPU threads")
def test_a_lane_that_never_runs_aborts_the_launch_instead_of_hanging():
    """More lanes than pool threads: the lanes that run wait at the first barrier for one that cannot start;
    past the spin limit they give up, the launch ends and the host raises (the engine stays usable)."""
    from kernels.fields import BAR_LIMIT

    eng = engine(lanes=2)
    scene = disk_scene(np.array([[0.0, 0.01]]), np.array([0.005]), material(), segments=[(-0.1, 0.0, 0.1, 0.0)],
                       wall_material=wall(), **world(gravity=(0.0, -9.81)))
    eng.load(scene)
    eng.lanes.barrier[BAR_LIMIT] = 20000
    eng._step_lanes(0, eng.dt, 10, thread_count() + 1)
    with pytest.raises(RuntimeError, match="did not all run at once"):
        eng._check_lanes()
    eng.load(scene)  # a fresh load clears the barrier: the two lanes step again
    eng.step(2000)  # 29 ms: the disk falls 4 mm
    assert eng.counters()["alive"] == 1 and eng.state()["position"][0, 1] < 0.007


# ------------------------------------------------------------------ capacities sized from the scene, grown
def _wheel_of_lines(count=288, radius=0.032):
    angle = np.linspace(0.0, 2 * math.pi, count + 1)
    pts = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    return np.zeros(count, np.int32), np.column_stack([pts[:-1], pts[1:], np.zeros(count)])


def _segments_within(points, data, reach):
    a, b = data[None, :, 0:2], data[None, :, 2:4]
    ab = b - a
    t = np.clip(np.sum((points[:, None] - a) * ab, axis=2) / np.sum(ab * ab, axis=2), 0.0, 1.0)
    return np.sum(np.linalg.norm(points[:, None] - a - t[..., None] * ab, axis=2) < reach, axis=1)


def test_wall_slots_bound_the_primitives_near_any_point():
    """A wheel whose rim is 288 short lines: a seed near the rim has ~20 of them within reach (6 slots were
    the default). The estimate is never below the count at any point, and not far above it."""
    from workbench.scene import primitives_within

    kinds, data = _wheel_of_lines()
    reach = 0.004 + 0.0024  # an 8 mm seed's radius + the default skin
    rng = np.random.default_rng(0)
    angle, r = rng.uniform(0, 2 * math.pi, 20000), rng.uniform(0.025, 0.039, 20000)
    points = np.column_stack([r * np.cos(angle), r * np.sin(angle)])
    brute = int(_segments_within(points, data, reach).max())
    estimate = primitives_within(kinds, data, reach)
    assert brute > 6 and brute <= estimate <= 2 * brute


@pytest.mark.slow
def test_capacity_overflow_grows_and_matches_a_run_started_larger():
    """A run whose wall slots (1 per seed) overflow grows them by itself, says so, and ends bit for bit where a
    run that started with the grown capacity ends. Seed 0 starts beside the left wall and falls into the
    corner, where the floor comes within reach too (after ~0.02 s: an overflow mid-run, with contact
    history in the lists)."""
    from workbench.config import validate_design
    from workbench.simulation import Simulation

    def design(walls):
        return validate_design({
            "name": "grow", "part": {"generator": "box", "parameters": {"width": "40 mm", "height": "40 mm"}},
            "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"}, "count": None,
                         "particles": [{"position": [f"{x} mm", f"{y} mm"], "radius": "2.5 mm"}
                                       for x, y in ((-17.4, 6.0), (-5, 2.6), (0, 2.6), (-2.5, 7.0), (10, 12))]},
            "run": {"duration": "0.03 s", "capacity": {"wall_contacts_per_particle": walls}},
            "analysis": {"transient": "0 s"}, "output": {"video": False, "fps": 100}})

    grown = Simulation(design(1), quiet=True)
    assert grown.engine.config.wall_neighbors == 1
    for k in range(1, 4):
        grown.advance(0.01 * k)
    size = grown.engine.config.wall_neighbors
    assert size > 1 and any("wall contact slots per seed grew from 1" in note and "at t = 0 s" not in note
                            for note in grown.notes), grown.notes
    started = Simulation(design(size), quiet=True)
    for k in range(1, 4):
        started.advance(0.01 * k)
    a, b = grown.engine.state(), started.engine.state()
    assert grown.engine.step_count == started.engine.step_count
    for key in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(a[key], b[key]), key
    assert grown.sensors.rows == started.sensors.rows
