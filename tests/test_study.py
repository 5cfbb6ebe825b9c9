"""Parameter studies: the study file, the runs it expands to, local pool and Dask, resume, tables, report.

Most tests use `fake_run_design` (same signature as workbench.run.run_design, milliseconds per run, a log of
every run it made); `test_real_runs_*` use the real engine.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from workbench.config import resolved_parameters
from workbench.errors import UserError
from workbench.study import load_study, run_study, study_command, variants
from workbench.study.plots import main_effect
from workbench.study.results import collect, summary
from workbench.study.sampling import safe_text, short_names

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
TINY = ROOT / "designs" / "studies" / "tiny.yaml"
SPEED_CELLS = ROOT / "designs" / "studies" / "speed_cells.yaml"
BASE_DESIGN = ROOT / "designs" / "cell_wheel_meter.yaml"
FAKE = "test_study:fake_run_design"


def fake_run_design(design, out, *, video=True, force=False, quiet=False, progress=True, max_steps=None):
    """A stand-in for run_design: metrics from the design's speed, cell length and seed; logs each run."""
    folder = Path(out)
    done = folder / "metrics.json"
    if done.exists() and not force:
        return SimpleNamespace(folder=folder, metrics=json.loads(done.read_text()), reused=True)
    if folder.name in os.environ.get("FAKE_RUN_FAIL", "").split(","):
        raise RuntimeError(f"fake failure of {folder.name}")
    time.sleep(float(os.environ.get("FAKE_RUN_SLEEP", "0")))
    parameters = resolved_parameters(design)
    rpm = parameters["speed"] * 60 / (2 * math.pi)
    cell_mm = parameters["cell_length"] * 1000
    seed = design.run.random_seed
    metrics = {"qualified_index": 100 - abs(rpm - 30) - 2 * abs(cell_mm - 11) - seed,
               "multiple_index": 2 * cell_mm + 0.5 * seed, "miss_index": rpm / 2, "precision": None,
               "mean_torque": 0.001 * rpm * cell_mm, "threads": design.run.threads, "label": "fake"}
    folder.mkdir(parents=True, exist_ok=True)
    temporary = folder / ".metrics.tmp"
    temporary.write_text(json.dumps(metrics))
    os.replace(temporary, done)
    log = os.environ.get("FAKE_RUN_LOG")
    if log:
        with open(log, "a") as handle:
            handle.write(folder.name + "\n")
    return SimpleNamespace(folder=folder, metrics=metrics, reused=False)


def fake_metering_run(design, out, **kwargs):
    """fake_run_design plus the spacing counts and warnings a real run reports: N = 10 x rpm / 20, a stall at
    40 rpm."""
    result = fake_run_design(design, out, **kwargs)
    rpm = round(resolved_parameters(design)["speed"] * 60 / (2 * math.pi))
    stalled = rpm == 40
    result.metrics.update(n_spacings=int(10 * rpm / 20), n_theoretical=int(10 * rpm / 20) + (30 if stalled else 0),
                          cells_empty=30 if stalled else 1, cells_passed=72, stalls=int(stalled),
                          stall_longest=3.9 if stalled else 0.0, stall_longest_start=4.2 if stalled else None,
                          warnings=f"few spacings: N = {int(10 * rpm / 20)} < 250"
                          + (" | meter stalled" if stalled else ""))
    (Path(out) / "metrics.json").write_text(json.dumps(result.metrics))
    return result


@pytest.fixture
def fake_env(tmp_path, monkeypatch):
    """Worker processes (spawned, or Dask's) import this module: put tests/ on their path; log runs."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(TESTS), os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("FAKE_RUN_LOG", str(tmp_path / "runs.log"))
    monkeypatch.delenv("FAKE_RUN_FAIL", raising=False)
    return tmp_path / "runs.log"


def logged(log: Path) -> list[str]:
    return log.read_text().split() if log.exists() else []


def write_study(tmp_path: Path, body: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(f"design: {BASE_DESIGN}\n" + textwrap.dedent(body))
    return path


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


# --------------------------------------------------------------------------------------- study file


def test_speed_cells_expands_to_a_grid_with_replicates():
    study = load_study(SPEED_CELLS)
    runs = variants(study)
    assert len(runs) == 5 * 3 * 2
    names = [run.name for run in runs]
    assert len(set(names)) == len(names)
    assert "speed=30rpm__cell_length=11mm__rep=1" in names
    first, second = runs[0], runs[1]
    assert first.values == second.values and (first.replicate, second.replicate) == (1, 2)
    seeds = {run.replicate: [o for o in run.overrides if o.startswith("run.random_seed=")] for run in runs[:2]}
    assert seeds[1] != seeds[2]
    assert "part.parameters.speed=20 rpm" in first.overrides and "output.video=false" in first.overrides
    # enough spacings per run: 12 cells at the slowest speed over the time after the transient
    duration = float(next(o for o in first.overrides if o.startswith("run.duration=")).split("=")[1].rstrip("s"))
    assert 12 * 20 / 60 * (duration - 1.0) >= 50
    assert {"n_spacings", "cells_empty", "stalls", "gbt_qualified_index"} <= set(study.metrics)


def test_zip_pairs_lists_and_folder_names_are_safe(tmp_path):
    path = write_study(tmp_path, """
        vary:
          mode: zip
          parameters:
            part.parameters.speed: [2 rad/s, 4 rad/s]
            part.parameters.cell_length: [9 mm, 10 mm]
        """)
    runs = variants(load_study(path))
    assert [run.name for run in runs] == ["speed=2rad_s__cell_length=9mm__rep=1",
                                         "speed=4rad_s__cell_length=10mm__rep=1"]
    assert all("run.random_seed" not in " ".join(run.overrides) for run in runs)  # one replicate: design's seed
    assert safe_text("1/2 in") == "1_2in" and safe_text("-3.5 mm") == "-3.5mm"
    assert short_names(["a.speed", "b.speed", "c.size"]) == {"a.speed": "a.speed", "b.speed": "b.speed",
                                                             "c.size": "size"}


@pytest.mark.parametrize("mode", ["lhs", "sobol"])
def test_sampled_modes_stay_in_range_and_are_reproducible(tmp_path, mode):
    path = write_study(tmp_path, f"""
        vary:
          mode: {mode}
          samples: 8
          seed: 3
          parameters:
            part.parameters.speed: {{min: 10 rpm, max: 60 rpm}}
            part.parameters.cell_count: {{min: 8, max: 16, integer: true}}
        """)
    runs = variants(load_study(path))
    assert len(runs) == 8 and runs[0].name.startswith("sample=1__speed=")
    speeds = [float(run.values["part.parameters.speed"].split()[0]) for run in runs]
    counts = [run.values["part.parameters.cell_count"] for run in runs]
    assert all(10 <= speed <= 60 for speed in speeds) and all(isinstance(c, int) and 8 <= c <= 16 for c in counts)
    if mode == "lhs":  # one sample in each eighth of the range
        assert sorted(int((speed - 10) / (50 / 8)) for speed in speeds) == list(range(8))
    assert [run.values for run in variants(load_study(path))] == [run.values for run in runs]


@pytest.mark.parametrize("body, expected", [
    ("vary: {mode: grid, parameters: {part.parameters.speed: [10 rpm]}}\nreplicate: 2\n",
     ["replicate (line 3): unknown key; did you mean 'replicates'?"]),
    ("vary: {mode: zip, parameters: {part.parameters.speed: [10 rpm, 20 rpm], part.parameters.cell_length: [9 mm]}}\n",
     ["zip pairs the lists item by item", "part.parameters.speed: 2", "use mode grid"]),
    ("vary: {mode: grid, parameters: {part.parameters.cell_length: [9 mm, 1 mm]}}\n",
     ["vary.parameters.part.parameters.cell_length[1] (line 2)", "rejects it", "cell_length"]),
    ("vary: {mode: grid, parameters: {part.parameters.speed: [10 rpm, 2 rad/s]}}\n",
     ["mixes units", "'rad/s'", "'rpm'"]),
    ("vary: {mode: lhs, parameters: {part.parameters.speed: {min: 60 rpm, max: 10 rpm}}}\n",
     ["needs 'samples: N'", "min must be less than max"]),
    ("vary: {mode: grid, parameters: {part.parameters.speed: 10 rpm}}\n",
     ["must be a non-empty list of values"]),
    ("vary: {mode: cube, parameters: {part.parameters.speed: [1]}}\n", ["vary.mode (line 2)", "'cube' is not one of"]),
    ("vary: {mode: grid, parameters: {part.parameters.whel: [1]}}\nset: [run.duration=3s]\n",
     ["rejects it", "whel"]),
    ("vary: {mode: grid, parameters: {part.parameters.speed: [10 rpm]}}\nset: [part.parameters.speed=5rpm]\n",
     ["also varied"]),
    ("vary: [grid\n", ["invalid YAML"]),
])
def test_bad_study_files_get_a_clear_error(tmp_path, body, expected):
    path = write_study(tmp_path, body)
    with pytest.raises(UserError) as caught:
        load_study(path)
    message = str(caught.value)
    assert message.startswith(str(path))
    for piece in expected:
        assert piece in message, message


def test_missing_design_and_missing_study_file(tmp_path):
    path = tmp_path / "study.yaml"
    path.write_text("design: nowhere.yaml\nvary: {mode: grid, parameters: {a.b: [1]}}\n")
    with pytest.raises(UserError, match=r"design \(line 1\): design file .*nowhere.yaml not found"):
        load_study(path)
    with pytest.raises(UserError, match="study file not found"):
        run_study(tmp_path / "none.yaml")
    with pytest.raises(UserError, match="--workers"):
        run_study(TINY, workers=0)


# --------------------------------------------------------------------------------------- running


def test_local_pool_runs_each_variant_once_and_writes_tables_plots_report(tmp_path, fake_env):
    out = tmp_path / "out"
    result = run_study(TINY, out=out, workers=2, quiet=True, run_function=FAKE)
    assert (result.total, result.ran, result.skipped, result.failed) == (6, 6, 0, {})
    assert sorted(logged(fake_env)) == sorted(variant.name for variant in variants(load_study(TINY)))
    rows = read_csv(out / "results.csv")
    assert [row["run"] for row in rows] == [variant.name for variant in variants(load_study(TINY))]
    assert list(rows[0]) == ["run", "replicate", "speed [rpm]", "cell_length [mm]", "released", "qualified_index",
                             "mean_torque", "steps", "n_spacings"]
    row = rows[2]  # speed 40 rpm, cell 9 mm
    assert (float(row["speed [rpm]"]), float(row["cell_length [mm]"])) == (40.0, 9.0)
    assert float(row["qualified_index"]) == pytest.approx(100 - 10 - 4 - 1)
    assert float(row["mean_torque"]) == pytest.approx(0.001 * 40 * 9)
    assert row["released"] == ""  # the fake does not report it
    records = [json.loads(p.read_text()) for p in (out / "records").glob("*.json")]
    assert {record["metrics"]["threads"] for record in records} == {max(1, (os.cpu_count() or 1) // 2)}
    assert sorted(p.name for p in result.plots) == ["mean_torque.png", "qualified_index.png"]
    report = (out / "report.md").read_text()
    assert "![qualified_index](plots/qualified_index.png)" in report and "finished runs: 6 of 6" in report
    assert "| 40 | 9 | 1 | – | 85 ± 0 |" in report

    again = run_study(TINY, out=out, workers=2, quiet=True, run_function=FAKE)
    assert (again.ran, again.skipped) == (0, 6) and len(logged(fake_env)) == 6


def test_report_shows_spacings_empty_cells_stalls_and_run_warnings(tmp_path, fake_env):
    out = tmp_path / "out"
    run_study(TINY, out=out, workers=1, quiet=True, run_function="test_study:fake_metering_run")
    report = (out / "report.md").read_text()
    assert "## Spacings behind the indices" in report and "Spacings per run: 10 to 30." in report
    assert "6 of 6 runs rest on fewer than 50 spacings" in report
    assert "The meter stalled in 2 run(s)" in report
    row = next(line for line in report.splitlines() if line.startswith("| `speed=40rpm__cell_length=9mm"))
    assert "| 20 | 50 | 30 of 72 | 1 (longest 3.90 s at 4.20 s) | few spacings: N = 20 < 250; meter stalled |" in row


def test_report_states_when_no_run_has_a_spacing(tmp_path, fake_env, monkeypatch):
    out = tmp_path / "out"
    run_study(TINY, out=out, workers=1, quiet=True, run_function=FAKE)
    assert "No run reports seed spacings" in (out / "report.md").read_text()
    for record in (out / "records").glob("*.json"):
        data = json.loads(record.read_text())
        data["metrics"]["n_spacings"] = 0
        record.write_text(json.dumps(data))
    run_study(TINY, out=out, workers=1, quiet=True, run_function=FAKE)
    assert "every metering index is undefined" in (out / "report.md").read_text()


def test_changed_overrides_rerun_and_failed_runs_are_reported_then_retried(tmp_path, fake_env, monkeypatch):
    study = write_study(tmp_path, """
        vary: {mode: grid, parameters: {part.parameters.speed: [20 rpm, 40 rpm]}}
        replicates: 2
        set: [run.duration=3s]
        metrics: [qualified_index]
        """)
    out = tmp_path / "out"
    monkeypatch.setenv("FAKE_RUN_FAIL", "speed=40rpm__rep=2")
    first = run_study(study, out=out, workers=1, quiet=True, run_function=FAKE)
    assert (first.ran, list(first.failed)) == (3, ["speed=40rpm__rep=2"])
    assert "fake failure" in first.failed["speed=40rpm__rep=2"]
    assert "## Failed runs" in (out / "report.md").read_text()
    assert len(read_csv(out / "results.csv")) == 3  # finished runs only
    assert study_command(study, workers=1, out=out, quiet=True, run_function=FAKE) == 3  # still failing
    assert logged(fake_env).count("speed=20rpm__rep=1") == 1  # finished runs were not run again

    monkeypatch.setenv("FAKE_RUN_FAIL", "")
    retry = run_study(study, out=out, workers=1, quiet=True, run_function=FAKE)
    assert (retry.ran, retry.skipped, retry.failed) == (1, 3, {})
    assert logged(fake_env).count("speed=40rpm__rep=2") == 1

    study.write_text(study.read_text().replace("run.duration=3s", "run.duration=4s"))
    changed = run_study(study, out=out, workers=1, quiet=True, run_function=FAKE)
    assert (changed.ran, changed.skipped) == (4, 0)  # every record was made with other overrides


def test_replicate_summary_and_main_effect(tmp_path, fake_env):
    study = load_study(write_study(tmp_path, """
        vary: {mode: grid, parameters: {part.parameters.speed: [20 rpm, 40 rpm]}}
        replicates: 3
        metrics: [qualified_index, precision]
        """))
    out = tmp_path / "out"
    run_study(study.path, out=out, workers=1, quiet=True, run_function=FAKE)
    columns, rows = summary(collect(study, out))
    assert columns[:2] == ["speed [rpm]", "runs"]
    expected = [100 - 10 - 0 - seed for seed in (1, 2, 3)]  # base seed 1, then 2 and 3
    assert rows[0]["runs"] == 3 and rows[0]["qualified_index mean"] == pytest.approx(statistics.fmean(expected))
    assert rows[0]["qualified_index std"] == pytest.approx(statistics.stdev(expected))
    assert rows[0]["precision mean"] is None and rows[0]["precision n"] == 0

    x, y = [0.0, 0.1, 0.9, 1.0], [1.0, 3.0, 10.0, 20.0]
    effect = main_effect(x, y, bins=2)
    assert [(centre, mean, count) for centre, mean, _, count in effect] == [(0.25, 2.0, 2), (0.75, 15.0, 2)]
    assert effect[1][2] == pytest.approx(statistics.stdev([10.0, 20.0]) / math.sqrt(2))


def test_sampled_study_plots_main_effects(tmp_path, fake_env):
    study = write_study(tmp_path, """
        vary:
          mode: sobol
          samples: 4
          parameters:
            part.parameters.speed: {min: 10 rpm, max: 60 rpm}
            part.parameters.cell_length: {min: 9 mm, max: 13 mm}
        metrics: [qualified_index]
        """)
    result = run_study(study, out=tmp_path / "out", workers=2, quiet=True, run_function=FAKE)
    rows = read_csv(result.table)
    assert len(rows) == 4 and list(rows[0])[:3] == ["run", "sample", "replicate"]
    assert [p.name for p in result.plots] == ["qualified_index.png"] and result.plots[0].stat().st_size > 1000


def test_local_pool_and_dask_cluster_give_identical_tables(tmp_path, fake_env):
    distributed = pytest.importorskip("distributed")
    local = run_study(TINY, out=tmp_path / "local", workers=2, quiet=True, run_function=FAKE)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster:
        remote = run_study(TINY, out=tmp_path / "dask", scheduler=cluster.scheduler_address, quiet=True,
                           run_function=FAKE)
    assert (local.ran, remote.ran, remote.failed) == (6, 6, {})
    for name in ("results.csv", "summary.csv"):
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()


def test_dask_scheduler_that_is_not_there_is_a_user_error(tmp_path, fake_env, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("workbench.study.runner.SCHEDULER_TIMEOUT", "1s")
    with pytest.raises(UserError, match="cannot reach the Dask scheduler"):
        run_study(TINY, out=tmp_path / "out", scheduler="tcp://127.0.0.1:9", quiet=True, run_function=FAKE)


def test_killed_study_resumes_without_rerunning_finished_runs(tmp_path, fake_env):
    out = tmp_path / "out"
    script = (f"from workbench.study import run_study; run_study({str(TINY)!r}, out={str(out)!r}, workers=1, "
              f"quiet=True, run_function={FAKE!r})")
    env = dict(os.environ, FAKE_RUN_SLEEP="0.4")
    process = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not list((out / "records").glob("*.json")) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the study and its worker, mid-way
        process.wait()
    done_before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*/metrics.json")
                   for p in [p.parent]}
    before = logged(fake_env)
    assert 1 <= len(before) < 6, "the study should have been killed after its first finished run"
    assert not (out / "results.csv").exists()

    result = run_study(TINY, out=out, workers=1, quiet=True, run_function=FAKE)
    assert result.finished == 6 and result.skipped >= len(before)
    names = logged(fake_env)
    assert sorted(names) == sorted(set(names)) and len(names) == 6  # every run exactly once, killed or not
    for name, mtime in done_before.items():
        assert (out / "runs" / name).stat().st_mtime_ns == mtime
    assert len(read_csv(out / "results.csv")) == 6


def test_ctrl_c_stops_the_study_and_keeps_the_finished_runs_in_the_tables(tmp_path, fake_env):
    out = tmp_path / "out"
    script = (f"import sys; from workbench.study import run_study; r = run_study({str(TINY)!r}, out={str(out)!r}, "
              f"workers=1, quiet=True, run_function={FAKE!r}); sys.exit(130 if r.interrupted else 0)")
    # a test run may have left SIGINT ignored, and an ignored signal stays ignored in the child: reset it
    process = subprocess.Popen([sys.executable, "-c", script], env=dict(os.environ, FAKE_RUN_SLEEP="1.0"),
                               start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while not list((out / "records").glob("*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the study and its worker
    try:
        assert process.wait(timeout=30) == 130
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    rows = read_csv(out / "results.csv")
    assert 1 <= len(rows) < 6 and len(rows) == len(logged(fake_env))
    assert f"finished runs: {len(rows)} of 6" in (out / "report.md").read_text()


# --------------------------------------------------------------------------------------- real engine


def test_real_runs_fill_the_table(tmp_path):
    pytest.importorskip("workbench.run")
    study = tmp_path / "real.yaml"
    study.write_text(TINY.read_text().replace("../cell_wheel_meter.yaml", str(BASE_DESIGN))
                     .replace("[20 rpm, 40 rpm, 60 rpm]", "[20 rpm]").replace("[9 mm, 11 mm]", "[9 mm]"))
    result = run_study(study, out=tmp_path / "out", workers=1, quiet=True)
    assert (result.ran, result.failed) == (1, {}), result.failed
    rows = read_csv(result.table)
    assert len(rows) == 1 and int(rows[0]["steps"]) > 100
    metrics = json.loads((tmp_path / "out" / "runs" / rows[0]["run"] / "metrics.json").read_text())
    assert float(rows[0]["steps"]) == metrics["steps"] and metrics["wheel_rpm"] == pytest.approx(20)
    again = run_study(study, out=tmp_path / "out", workers=1, quiet=True)
    assert (again.ran, again.skipped) == (0, 1)


@pytest.mark.slow
def test_real_runs_identical_on_local_pool_and_dask(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = run_study(TINY, out=tmp_path / "local", workers=2, quiet=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster:
        remote = run_study(TINY, out=tmp_path / "dask", scheduler=cluster.scheduler_address, quiet=True)
    assert (local.failed, remote.failed) == ({}, {}), (local.failed, remote.failed)
    local_rows, remote_rows = read_csv(local.table), read_csv(remote.table)
    assert local_rows == remote_rows and len(local_rows) == 6
