"""Bit identity of results across refactors of the engine's internals.

The hashes below were recorded on the engine before its contact laws became declared modules and its state
named groups. A change to how the engine is organised must leave every one of them as it is; a change that
means to alter results (new physics, a new time-step rule) updates them in the same commit and says why.

Each case hashes the arrays a user reads back (``state_final.npz`` of a run, or ``Engine.state`` and
``Engine.loads`` of a bench scene), not the checkpoint layout, which may change.
"""
from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from kernels import EngineConfig

pytestmark = pytest.mark.heavy  # about 30 s with a warm kernel cache, two minutes cold

RUNS = {  # design -> sha1 of its state_final.npz arrays after 0.6 s
    "cell_wheel_meter": "20a21fcf0ef71c4b908316c513f210fa92c38291",
    "inner_cell_meter": "40237e596fd64e37b8524d68a444056f5ac9634a",
    "fluted_roller_meter": "4cfaff34cab4d5b437d1dfa1b611d6715e09f680",
}
SCENES = {  # bench-like scene -> sha1 of state and loads after 400 steps, on every stepper
    "bed": "1ba28d9a105bf8e1898b95a16c83a10201e47630",
    "drum": "c2d8f802eb4e5e021c61bca35077fdb26fdc5a54",
}


def array_hash(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha1()
    for name in sorted(arrays):
        a = np.ascontiguousarray(np.asarray(arrays[name]))
        h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()


def run_hash(name: str, tmp_path) -> str:
    from workbench.config.loading import load_design
    from workbench.run import run_design

    design = load_design(f"designs/{name}.yaml",
                         overrides=["run.duration=0.6s", "analysis.transient=0.1s"])
    folder = run_design(design, tmp_path, video=False, quiet=True).folder
    with np.load(folder / "state_final.npz") as data:
        return array_hash({k: data[k] for k in data.files})


def bed_scene():
    """A touching hex bed of 1500 disks in a box, falling into place (the bench deck's parameters)."""
    from bench import cases

    d = cases.DIAMETER
    nx, ny = 60, 25
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    pos = np.stack([((0.5 + i + 0.5 * (j % 2)) * d).ravel(), (0.5 * d + j * d * math.sqrt(3) / 2).ravel()], 1)
    width, height = (nx + 0.5) * d, ny * d * 1.3 + 4 * d
    rng = np.random.default_rng(7)
    vel = rng.normal(0.0, 0.05, pos.shape)
    from kernels import disk_scene

    return disk_scene(pos, 0.5 * d, cases.deck_material(), velocities=vel,
                      segments=[(0, 0, 0, height), (0, 0, width, 0), (width, 0, width, height)],
                      mass_model="disk", thickness=d, dt=cases.deck_dt(d),
                      domain=(-2 * d, -2 * d, width + 2 * d, height + 2 * d))


def drum_scene():
    """600 disks in a rotating drum of radius 0.1 m: a full-circle wall body and a segment baffle."""
    from bench import cases
    from kernels import disk_scene

    d = cases.DIAMETER
    r = 0.1
    g = np.arange(-r + d, r - d, 1.05 * d)
    x, y = np.meshgrid(g, g)
    pos = np.stack([x.ravel(), y.ravel()], 1)
    pos = pos[(np.linalg.norm(pos, axis=1) < r - d) & (pos[:, 1] < 0.02)][:600]
    motion = np.array([0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, 0, 0])
    return disk_scene(pos, 0.5 * d, cases.deck_material(), arcs=[(0.0, 0.0, r, 0.0, 2 * math.pi)],
                      segments=[(r - 3 * d, 0.0, r, 0.0)], motion=motion, mass_model="disk", thickness=d,
                      dt=cases.deck_dt(d), domain=(-r - 2 * d, -r - 2 * d, r + 2 * d, r + 2 * d))


def scene_hash(scene, serial: bool, lanes: int) -> str:
    from kernels.engine import shared_engine

    eng = shared_engine(EngineConfig(particles=2048, primitives=8, bodies=2, materials=2, neighbors=12,
                                     wall_neighbors=4, serial=serial, lanes=lanes))
    eng.load(scene)
    eng.step(150)
    eng.step(250)
    state = eng.state()
    return array_hash({**{k: state[k] for k in ("position", "velocity", "angle", "angular_velocity",
                                                "peak_force", "peak_energy", "alive")}, **eng.loads()})


@pytest.mark.parametrize("name", sorted(RUNS))
def test_design_runs_give_the_recorded_state(name, tmp_path):
    assert run_hash(name, tmp_path) == RUNS[name]


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("serial,lanes", [(False, 1), (True, 1), (True, 2)])
def test_bench_scenes_give_the_recorded_state_on_every_stepper(name, serial, lanes):
    from kernels.runtime import ensure_init, thread_count

    ensure_init(threads=2)
    if lanes > thread_count():
        pytest.skip("needs two CPU threads")
    scene = {"bed": bed_scene, "drum": drum_scene}[name]()
    assert scene_hash(scene, serial, lanes) == SCENES[name]
