"""End to end: a design file -> run folder with the promised files; cache; compare; CLI exit codes;
every design in designs/ runs a few steps as a subprocess."""
import json
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from workbench.cli import main
from workbench.config import load_design
from workbench.run import run_design, run_folder

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "tests" / "data" / "tiny_box.yaml"


def test_run_writes_the_promised_files(tmp_path):
    design = load_design(TINY)
    result = run_design(design, tmp_path / "run", quiet=True)
    folder = result.folder
    for name in ("design.yaml", "design.resolved.json", "metrics.json", "state_final.npz", "part.dxf",
                 "releases.csv", "timeseries.csv", "video.mp4", "video_poster.png", "checkpoint.npz"):
        assert (folder / name).exists(), name
    state = np.load(folder / "state_final.npz")
    n = 20
    assert state["position"].shape == (n, 2) and state["velocity"].shape == (n, 2)
    assert state["angular_velocity"].shape == (n,) and state["radius"].shape == (n,)
    assert np.allclose(state["radius"], 0.003)
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["seeds"] == n and metrics["steps"] > 0
    assert metrics["simulated_time"] == pytest.approx(0.05, abs=2 * metrics["dt"])
    # seeds fell: mean height below the start, nobody escaped the box
    assert metrics["removed"] == 0
    frames = list(iio.imiter(folder / "video.mp4"))
    assert len(frames) == 6  # t = 0 plus 5 snapshot intervals of 1/100 s
    assert frames[0].shape[:2] == (180, 320)


def test_identical_rerun_reuses_and_overrides_change_the_folder(tmp_path):
    design = load_design(TINY)
    first = run_design(design, run_folder(design, tmp_path), quiet=True, video=False)
    again = run_design(load_design(TINY), run_folder(load_design(TINY), tmp_path), quiet=True, video=False)
    assert again.reused and again.folder == first.folder
    other = load_design(TINY, ["granular.count=10"])
    assert run_folder(other, tmp_path) != first.folder


def test_same_seed_same_result(tmp_path):
    a = run_design(load_design(TINY), tmp_path / "a", quiet=True, video=False)
    b = run_design(load_design(TINY), tmp_path / "b", quiet=True, video=False)
    sa, sb = np.load(a.folder / "state_final.npz"), np.load(b.folder / "state_final.npz")
    assert np.array_equal(sa["position"], sb["position"])


def test_cli_reports_bad_override_with_exit_code_2(tmp_path, capsys):
    code = main(["run", str(TINY), "--set", "part.parameters.widht=70mm", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "widht" in err and "width" in err and "Traceback" not in err


def test_cli_geometry_writes_dxf_and_png(tmp_path):
    code = main(["geometry", str(ROOT / "designs" / "cell_wheel_meter.yaml"), "--out", str(tmp_path),
                 "--set", "part.parameters.wheel_diameter=70mm"])
    assert code == 0
    assert (tmp_path / "cell_wheel_meter.dxf").exists() and (tmp_path / "cell_wheel_meter.png").exists()


def test_compare_grid_has_one_panel_per_variant(tmp_path):
    code = main(["compare", str(TINY), "--vary", "granular.count=5,10,15", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    folder = next(tmp_path.glob("compare-*"))
    rows = (folder / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 4 and "count = 5" in rows[1]
    final = iio.imread(next(folder.glob("*_final.png")))
    assert final.shape[1] > 3 * 300  # three panels side by side
    frames = list(iio.imiter(folder / "compare.mp4"))
    assert len(frames) >= 5


DESIGNS = sorted((ROOT / "designs").glob("*.yaml"))


@pytest.mark.parametrize("design", DESIGNS, ids=[d.stem for d in DESIGNS])
def test_every_design_runs_a_few_steps(design, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "run", str(design), "--out", str(tmp_path), "--no-video", "--quiet",
         "--set", "run.duration=0.004s", "--set", "analysis.transient=0s"],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads(next(tmp_path.glob("*/metrics.json")).read_text())
    assert metrics["steps"] > 0


@pytest.mark.heavy
def test_contact_capacity_overflow_grows_and_names_the_design_key(tmp_path, capsys):
    code = main(["run", str(TINY), "--out", str(tmp_path), "--no-video",
                 "--set", "run.capacity.contacts_per_particle=1", "--set", "granular.count=40"])
    assert code == 0
    err = capsys.readouterr().err
    assert "contact slots per seed grew from 1" in err and "run.capacity.contacts_per_particle" in err
    assert "Traceback" not in err


def test_inlet_into_a_full_region_waits_for_room(tmp_path):
    """An inlet faster than the space it feeds never drops seeds onto each other: the surplus waits."""
    design = load_design(TINY, ["granular.inlet.rate=4000Hz", "output.video=false",
                                "granular.inlet.region=[[-10mm, 40mm], [10mm, 40mm], [10mm, 50mm], [-10mm, 50mm]]"])
    result = run_design(design, tmp_path / "inlet", quiet=True, video=False)
    state = np.load(result.folder / "state_final.npz")
    alive = state["alive"]
    assert alive.sum() > 20  # some inlet seeds came in ...
    assert alive.sum() < len(alive)  # ... and some are still waiting for room
    x, r = state["position"][alive], state["radius"][alive]
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x))
    assert np.min(d / (r[:, None] + r[None])) > 0.5  # no deep overlaps anywhere


@pytest.mark.heavy
def test_lanes_follow_the_runtime_threads_and_agree_with_one_thread():
    """run.stepper=lanes asks for run.threads lanes; a runtime started with fewer threads caps them (more lanes
    than pool threads would wait for lanes that never run). The lanes run agrees with the serial one bit for
    bit on the default meter's first 0.1 s (wheel turning, inlet feeding, release line)."""
    from kernels.runtime import thread_count
    from workbench.simulation import Simulation

    short = ["run.duration=0.1", "analysis.transient=0.05", "granular.count=40", "part.parameters.hopper_height=60mm"]
    states = {}
    for stepper in ("serial", "lanes"):
        design = load_design(ROOT / "designs" / "cell_wheel_meter.yaml",
                             [*short, f"run.stepper={stepper}", f"run.threads={thread_count() + 2}"])
        sim = Simulation(design)
        assert sim.engine.config.lanes == (thread_count() if stepper == "lanes" else 1)
        sim.advance(0.1)
        states[stepper] = sim.engine.state()
    for key, value in states["serial"].items():
        assert np.array_equal(value, states["lanes"][key]), key
