"""Cohesive (luding) and bonded beds: bit-identical on one and two threads and on every stepper, and after a
checkpoint and resume, before and after the bonds are made (bond history, counts and break events included)."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = r"""
import sys, math, numpy as np
sys.path[:0] = [{tests!r}, {root!r}]  # this tree's kernels, not an installed copy
from kernels.runtime import ensure_init
ensure_init(threads=int(sys.argv[1]))
from engine_helpers import SMALL, material, wall, world
from kernels import EngineConfig, disk_scene
from kernels.bonds import BondSpec, drain
from kernels.engine import StepOptions, shared_engine

kind, mode, out = sys.argv[2], sys.argv[3], sys.argv[4]
r = 0.002
rows = []
for j in range(9):  # a hexagonal block of touching disks in the lower half of a drum
    y = -0.045 + j * r * math.sqrt(3)
    for i in range(-12, 13):
        x = i * 2 * r + (r if j % 2 else 0.0)
        if math.hypot(x, y) < 0.06 - 1.5 * r:
            rows.append([x, y])
pos = np.array(rows)
rng = np.random.default_rng(5)
vel = rng.normal(0.0, 0.01, pos.shape)
kw = dict(friction=0.5, restitution=0.5, rolling_friction=0.05)
if kind == "luding":
    kw.update(unloading_ratio=4.0, adhesion_ratio=1.0)
motion = np.array([0.0, 0.0, 4.0, 0.0, 0, 0, 0, 0, 0, 0])
scene = disk_scene(pos, r, material(**kw), velocities=vel, arcs=[(0.0, 0.0, 0.06, 0.0, 2 * math.pi)],
                   wall_material=wall(**kw), motion=motion, **world(gravity=(0.0, -9.81)))
bonds = kind == "bonds"
opts = StepOptions(dt_fraction=0.05)
eng = shared_engine(EngineConfig(normal="luding" if kind == "luding" else "linear", rolling="spring", bonds=bonds,
                                 serial=mode != "parallel", lanes=int(sys.argv[1]) if mode == "lanes" else 1,
                                 **SMALL))
if bonds:
    scene.bonds = BondSpec(at=0.0, normal_stiffness=2e9, shear_stiffness=1e9, tensile_strength=4e4,
                           tensile_sd=2e4, shear_strength=4e4, shear_sd=2e4, gap=1e-6, seed=2)
eng.load(scene, opts)
if bonds:
    scene.bonds = BondSpec(**{{**scene.bonds.__dict__, "at": 300 * eng.dt}})
    eng.load(scene, opts)


def events():
    return drain(eng) if bonds else {{}}


if mode != "resume":
    eng.step(2500)
    st = eng.save_state()
    st.update({{f"event_{{k}}": v for k, v in events().items()}})
    np.savez(out, **st)
else:  # checkpoints before (step 200) and after (step 900) the bonds are made at step 300
    for k in (200, 900):
        eng.load(scene, opts)
        eng.step(k)
        saved = eng.save_state()
        eng.step(2500 - k)
        ref = eng.save_state()
        eng.load(scene, opts)
        eng.load_state(saved)
        eng.step(2500 - k)
        again = eng.save_state()
        for name in ref:
            assert np.array_equal(ref[name], again[name]), (k, name)
    counts = eng.counters()
    print(counts)
    np.savez(out, **{{k: np.array(v) for k, v in counts.items()}})
"""


def _run(tmp_path, kind, threads, mode):
    script = tmp_path / "soil.py"
    script.write_text(SCRIPT.format(tests=str(Path(__file__).parent), root=str(Path(__file__).parent.parent)))
    out = tmp_path / f"{kind}_{threads}_{mode}.npz"
    subprocess.run([sys.executable, str(script), str(threads), kind, mode, str(out)], check=True,
                   cwd=Path(__file__).parent.parent)
    return np.load(out)


@pytest.mark.heavy
@pytest.mark.timeout(900)
@pytest.mark.parametrize("kind", ["luding", "bonds"])
def test_cohesive_and_bonded_beds_are_bit_identical_on_threads_and_steppers(tmp_path, kind):
    outs = [_run(tmp_path, kind, threads, mode) for threads, mode in ((1, "parallel"), (2, "parallel"), (2, "lanes"))]
    for other in outs[1:]:
        assert outs[0].files == other.files
        for name in outs[0].files:
            assert np.array_equal(outs[0][name], other[name]), name
    if kind == "bonds":
        counts = outs[0]["bond_counts"]
        assert counts[3] > 100 and 0 < counts[:3].sum() < counts[3]  # bonds made, some of them broken
        assert len(outs[0]["event_step"]) == counts[:3].sum()
    else:
        assert outs[0]["h_dmax"].max() > 0.0


@pytest.mark.heavy
@pytest.mark.timeout(900)
@pytest.mark.parametrize("kind", ["luding", "bonds"])
def test_cohesive_and_bonded_beds_resume_bit_identically(tmp_path, kind):
    counts = _run(tmp_path, kind, 2, "resume")
    if kind == "bonds":
        broken = int(counts["bonds_broken_tension"]) + int(counts["bonds_broken_shear"])
        assert int(counts["bonds_made"]) > 100 and broken > 0
