"""The lanes stepper against one thread on scenes large enough for its lanes to race (see
StepperMixin._rebuild_due): a host busy with other work makes a lane late at a barrier, and a late lane
used to read a rebuild request that the other lane had posted for the next step."""
from __future__ import annotations

import hashlib
import subprocess
import sys
from contextlib import contextmanager

import numpy as np
import pytest

from engine_helpers import hex_gas, material, wall
from kernels import EngineConfig, disk_scene
from kernels.fields import BAR_PATIENCE
from kernels.lane_choice import HOLD_MIN, PROBE_SHARE, LaneChoice
from kernels.runtime import thread_count

pytestmark = pytest.mark.skipif(thread_count() < 2, reason="needs two CPU threads")


@contextmanager
def busy_cores():
    """One busy-looping process per core while the block runs, so the lanes get preempted."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(thread_count())]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def lanes_engine(lanes: int, particles: int):
    from kernels.engine import shared_engine

    return shared_engine(EngineConfig(particles=particles, primitives=8, bodies=2, materials=2, neighbors=12,
                                      wall_neighbors=4, serial=True, lanes=lanes, clumps=False, peaks=False))


def state_hash(eng) -> str:
    st = eng.state()
    return hashlib.sha1(st["position"].tobytes() + st["velocity"].tobytes()).hexdigest()


def serial_and_lanes(scene, steps: int, particles: int, marks=()) -> tuple[list[str], list[str]]:
    """State hashes after ``marks`` and ``steps`` steps on one thread and on two lanes next to busy cores."""
    out = []
    for lanes in (1, 2):
        eng = lanes_engine(lanes, particles)
        eng.load(scene)
        eng.lanes.barrier[BAR_PATIENCE] = 2**31 - 1  # keep both lanes however long they wait (no fallback)
        hashes, done = [], 0
        with busy_cores() if lanes > 1 else _nothing():
            for m in (*marks, steps):
                eng.step(m - done)
                done = m
                hashes.append(state_hash(eng))
        out.append(hashes)
    return out[0], out[1]


@contextmanager
def _nothing():
    yield


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_a_fast_gas_on_two_busy_lanes_matches_one_thread():
    """2025 disks at 3 m/s in a box rebuild every ~60 steps; on two lanes next to busy cores the race gave
    other states, or a "13 neighbors but only 12 slots" overflow that one thread never sees."""
    rng = np.random.default_rng(3)
    pos, rad, vel = hex_gas(45, 0.012, 0.005, rng, 3.0)
    half = 0.012 * 45 / 2 + 0.01
    box = [(-half, -half, half, -half), (half, -half, half, half), (half, half, -half, half),
           (-half, half, -half, -half)]
    scene = disk_scene(pos, rad, material(stiffness=1e5, friction=0.5), velocities=vel, segments=box,
                       wall_material=wall(stiffness=1e5), gravity=(0.0, 0.0),
                       domain=(-half - 0.02, -half - 0.02, half + 0.02, half + 0.02))
    serial, lanes = serial_and_lanes(scene, 2000, 2048)
    assert serial == lanes


def silo_scene(closed: bool, position=None, velocity=None, spin=None):
    """A silo 60 d wide (d = 6 mm, the bench decks' disks: linear law, e = 0.5, mu = 0.5) on a segment floor
    with a 9 d orifice in its middle (``closed``: a segment across it); 7800 disks from a jittered lattice."""
    from bench.cases import DIAMETER as d, deck_dt, deck_material

    width = 60 * d
    if position is None:
        rows = []
        for row in range(140):
            x0 = -width / 2 + 0.505 * d + (0.505 * d if row % 2 else 0.0)
            for c in range(59 - row % 2):
                rows.append((x0 + 1.01 * c * d, 0.5 * d + 0.8787 * d * row))
        position = np.array(rows[:7800]) + np.random.default_rng(1).uniform(-0.02 * d, 0.02 * d, (7800, 2))
    height = 1.0
    walls = [(-width / 2, 0.0, -width / 2, height), (width / 2, 0.0, width / 2, height),
             (-width / 2, 0.0, -4.5 * d, 0.0), (4.5 * d, 0.0, width / 2, 0.0)]
    if closed:
        walls.append((-4.5 * d, 0.0, 4.5 * d, 0.0))
    return disk_scene(position, 0.5 * d, deck_material(), velocities=velocity, angular_velocities=spin,
                      segments=walls, mass_model="disk", thickness=d, gravity=(0.0, -9.81), dt=deck_dt(d),
                      domain=(-width / 2 - 2 * d, -0.15, width / 2 + 2 * d, height))


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_a_discharging_silo_of_7800_disks_on_two_busy_lanes_matches_one_thread():
    """The issue's scene: 7800 disks settled in the closed silo, then the orifice opens; the lanes stepper
    gave the serial hash after 1000 steps and others after 2000 (at a rebuild: lists, then everything)."""
    eng = lanes_engine(1, 8192)
    eng.load(silo_scene(True))
    eng.step(30000)
    st = eng.state()
    assert np.all(st["alive"]) and np.abs(st["velocity"]).max() < 0.2  # settled enough to discharge
    scene = silo_scene(False, st["position"], st["velocity"], st["angular_velocity"])
    serial, lanes = serial_and_lanes(scene, 4000, 8192, marks=(1000, 2000, 3000))
    assert serial == lanes


def gas_scene(side: int = 45, speed: float = 3.0):
    rng = np.random.default_rng(3)
    pos, rad, vel = hex_gas(side, 0.012, 0.005, rng, speed)
    half = 0.012 * side / 2 + 0.01
    box = [(-half, -half, half, -half), (half, -half, half, half), (half, half, -half, half),
           (-half, half, -half, -half)]
    return disk_scene(pos, rad, material(stiffness=1e5, friction=0.5), velocities=vel, segments=box,
                      wall_material=wall(stiffness=1e5), gravity=(0.0, 0.0),
                      domain=(-half - 0.02, -half - 0.02, half + 0.02, half + 0.02))


@pytest.mark.heavy
def test_lanes_that_wait_too_long_stop_and_the_rest_runs_on_one_lane_bit_for_bit():
    """A lane whose polls pass the budget stops the launch at a step all lanes agree on; the engine runs the
    rest on one lane, and tries two again after the hold: the same bits as one thread throughout."""
    scene = gas_scene(20)
    one = lanes_engine(1, 2048)
    one.load(scene)
    one.step(600)
    two = lanes_engine(2, 2048)
    two.load(scene)
    two.lanes.barrier[BAR_PATIENCE] = 0  # every poll is too many: each launch on two lanes stops after its first step
    for _ in range(6):
        two.step(100)
    assert two.step_count == 600 and two.lane_choice.stops >= 1
    assert state_hash(two) == state_hash(one)


def test_lane_choice_holds_fewer_lanes_after_a_stop_then_tries_again():
    now = [0.0]
    choice = LaneChoice(2, clock=lambda: now[0])
    assert choice.next(1000) == (2, 1000)
    choice.record(2, 10, 0.01, stopped=True)  # stopped after 10 steps
    assert choice.next(990) == (1, 250)  # until the probe is due, at the rate of the lanes' steps
    choice.record(1, 250, 0.25, stopped=False)  # 1 ms a step on one lane
    now[0] += HOLD_MIN
    assert choice.next(5000) == (2, 50)  # the trial: 50 ms at one lane's rate
    choice.record(2, 50, 0.1, stopped=False)  # 2 ms a step: slower than one lane, so another (longer) hold
    assert choice.next(100) == (1, 100) and choice.stops == 2
    assert choice.hold == pytest.approx(max(2 * HOLD_MIN, 0.05 / PROBE_SHARE))  # at least 50 ms lost / share
    now[0] += choice.hold
    lanes, steps = choice.next(100)
    choice.record(lanes, steps, 0.5e-3 * steps, stopped=False)  # faster than one lane: two lanes again
    assert lanes == 2 and choice.next(100) == (2, 100)
