"""`workbench optimise`: the optimisation file's checks, trials and replicates, outputs, and resume after a kill
(with a cheap stand-in for the simulation, tests/optimise_fakes.py)."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("optuna")

from workbench.cli import main  # noqa: E402
from workbench.errors import UserError  # noqa: E402
from workbench.optimise.objective import trial_variants  # noqa: E402
from workbench.optimise.spec import load_spec  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DESIGN = ROOT / "designs" / "cell_wheel_meter.yaml"
FAKE = "tests.optimise_fakes:fake_run"


def _spec(tmp_path: Path, body: str, name: str = "opt.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(body).replace("DESIGN", str(DESIGN)), encoding="utf-8")
    return path


GOOD = """\
    name: fake
    design: DESIGN
    variables:
      part.parameters.cell_length: {min: 9 mm, max: 14 mm}
      part.parameters.cell_count: {min: 8, max: 12, integer: true}
    objectives:
      - {metric: qualified_index, direction: maximise}
    replicates: 2
    trials: TRIALS
    set: [run.duration=0.5s, analysis.transient=0.1s, output.video=false]
    """


def test_the_shipped_file_loads_and_starts_from_a_poor_design():
    spec = load_spec(ROOT / "designs" / "optimise" / "cell_wheel.yaml")
    assert spec.design_path.name == "cell_wheel_start.yaml"
    assert spec.variables["part.parameters.cell_count"].integer
    assert ("multiple_index", None, 8.0) in spec.constraints and ("damage_rate", None, 1.5) in spec.constraints
    assert spec.trials <= 40


def test_a_range_outside_the_generator_is_refused_with_exit_2(tmp_path, capsys):
    path = _spec(tmp_path, GOOD.replace("min: 9 mm, max: 14 mm", "min: 1 mm, max: 14 mm").replace("TRIALS", "3"))
    with pytest.raises(UserError) as caught:
        load_spec(path)
    assert "outside the cell_wheel generator's cell_length range, 2 mm to 100 mm" in str(caught.value)
    assert "variables.part.parameters.cell_length (line 4)" in str(caught.value)
    assert main(["optimise", str(path)]) == 2
    assert "goes outside" in capsys.readouterr().err


def test_an_unknown_metric_gets_a_did_you_mean(tmp_path):
    path = _spec(tmp_path, GOOD.replace("metric: qualified_index", "metric: qualifed_index").replace("TRIALS", "3"))
    with pytest.raises(UserError, match="did you mean 'qualified_index'"):
        load_spec(path)


def test_an_integer_variable_with_a_unit_is_refused(tmp_path):
    path = _spec(tmp_path, GOOD.replace("{min: 8, max: 12, integer: true}", "{min: 8 mm, max: 12 mm, integer: true}")
                 .replace("TRIALS", "3"))
    with pytest.raises(UserError, match="integer variable takes whole numbers"):
        load_spec(path)


def test_replicates_are_different_random_fills_of_the_same_parameters(tmp_path):
    spec = load_spec(_spec(tmp_path, GOOD.replace("TRIALS", "3")))
    variants = trial_variants(spec, {"part.parameters.cell_length": 11.5, "part.parameters.cell_count": 10})
    assert [v.replicate for v in variants] == [1, 2]
    seeds = [o for v in variants for o in v.overrides if o.startswith("run.random_seed=")]
    assert seeds == [f"run.random_seed={spec.base_seed}", f"run.random_seed={spec.base_seed + 1}"]
    assert "part.parameters.cell_length=11.5 mm" in variants[0].overrides
    assert "part.parameters.cell_count=10" in variants[0].overrides
    again = trial_variants(spec, {"part.parameters.cell_length": 11.5, "part.parameters.cell_count": 10})
    other = trial_variants(spec, {"part.parameters.cell_length": 12.5, "part.parameters.cell_count": 10})
    assert [v.name for v in again] == [v.name for v in variants] != [v.name for v in other]


def test_an_optimisation_writes_its_tables_plots_best_design_and_report(tmp_path):
    from workbench.optimise import optimise_command

    path = _spec(tmp_path, GOOD.replace("TRIALS", "6"))
    out = tmp_path / "out"
    code = optimise_command(path, workers=1, out=out, compare=False, quiet=True, run_function=FAKE)
    assert code == 0
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 6 and {"cell_length [mm]", "cell_count", "qualified_index (maximise)"} <= set(rows[0])
    assert (out / "optuna.db").is_file() and (out / "plots" / "convergence.png").is_file()
    best = sorted((out / "best").glob("*.yaml"))
    assert len(best) == 1 and best[0].with_suffix(".dxf").is_file()
    from workbench.config import load_design

    design = load_design(best[0])  # a valid design for `workbench run`
    feasible = [r for r in rows if r["feasible"] == "True"]
    top = max(feasible, key=lambda r: float(r["qualified_index (maximise)"]))
    assert design.part.parameters["cell_length"] == pytest.approx(float(top["cell_length [mm]"]) / 1000, rel=1e-5)
    report = (out / "report.md").read_text()
    assert "## Confirming run" in report and "run.random_seed = 1001" in report
    assert "convergence.png" in report
    assert "rest on" not in report  # the fake runs report 100 spacings


def test_a_design_the_checks_reject_is_an_infeasible_pruned_trial_the_sampler_learns_from(tmp_path):
    from optuna.trial import TrialState

    from workbench.optimise import optimise_command

    path = _spec(tmp_path, GOOD.replace("TRIALS", "24"))
    out = tmp_path / "out"
    assert optimise_command(path, workers=1, out=out, compare=False, confirm_best=False, quiet=True,
                            run_function="tests.optimise_fakes:fake_run_with_web_check") == 0
    trials = _trials(out)
    assert len(trials) == 24 and not any(t.state == TrialState.FAIL for t in trials)
    invalid = [t for t in trials if t.state == TrialState.PRUNED]
    assert invalid and all(t.user_attrs["invalid_design"] and "no material" in t.user_attrs["error"]
                           and list(t.system_attrs["constraints"]) == [1.0e6] * 3 for t in invalid)
    # told as failed, such trials teach TPE nothing and it kept drawing the invalid corner next to the best
    assert sum(t.state == TrialState.PRUNED for t in trials[10:]) <= 5
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 24 and {r["state"] for r in rows if r["feasible"] == "False"} >= {"pruned"}
    assert f"24 of 24 counted ({24 - len(invalid)} complete, {len(invalid)} invalid designs" in \
        (out / "report.md").read_text()
    best = next((out / "best").glob("*.yaml"))
    from workbench.config import load_design

    parameters = load_design(best).part.parameters
    assert parameters["cell_length"] * 1000 * parameters["cell_count"] <= 125.0


def test_the_report_flags_indices_from_few_spacings():
    from workbench.optimise.report import _few_spacings

    assert "rest on 5 spacings" in _few_spacings({"n_spacings": 5})[0]
    assert _few_spacings({"n_spacings": 120}) == []


def _trials(out: Path):
    import optuna

    study = optuna.load_study(study_name="fake", storage=f"sqlite:///{out / 'optuna.db'}")
    return study.trials


@pytest.mark.timeout(240)
def test_kill_and_restart_loses_and_repeats_no_finished_trial(tmp_path):
    from optuna.trial import TrialState

    path = _spec(tmp_path, GOOD.replace("TRIALS", "8"))
    out, log = tmp_path / "out", tmp_path / "runs.log"
    env = dict(os.environ, OPTIMISE_FAKE_LOG=str(log), OPTIMISE_FAKE_SLEEP="0.4", PYTHONPATH=str(ROOT))
    script = (f"from workbench.optimise import optimise_command; optimise_command({str(path)!r}, workers=1, "
              f"out={str(out)!r}, compare=False, confirm_best=False, quiet=True, run_function={FAKE!r})")
    process = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 150
        while time.monotonic() < deadline:
            # the database is read only once runs were logged: by then the optimiser has created its tables
            # (two processes creating them at once race on optuna's schema-version row)
            if log.is_file() and log.read_text().count("\n") >= 3:
                try:
                    if sum(t.state == TrialState.COMPLETE for t in _trials(out)) >= 3:
                        break
                except Exception:  # the database is being written
                    pass
            assert process.poll() is None, "the optimisation ended before it could be killed"
            time.sleep(0.2)
        else:
            pytest.fail("no 3 complete trials within the time")
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    before = {t.number: (t.params, t.values) for t in _trials(out) if t.state == TrialState.COMPLETE}
    assert 3 <= len(before) < 8
    from workbench.optimise import optimise_command

    os.environ["OPTIMISE_FAKE_LOG"] = str(log)
    try:
        assert optimise_command(path, workers=1, out=out, compare=False, confirm_best=False, quiet=True,
                                run_function=FAKE) == 0
    finally:
        del os.environ["OPTIMISE_FAKE_LOG"]
    trials = _trials(out)
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 8  # the budget, no more
    after = {t.number: (t.params, t.values) for t in complete}
    assert all(after[number] == kept for number, kept in before.items())  # nothing lost or changed
    params = [tuple(sorted(t.params.items())) for t in complete]
    assert len(set(params)) == len(params)  # no finished trial repeated
    executed = log.read_text().split()
    for number in before:  # the runs of a trial finished before the kill were not executed again
        for run in next(t for t in trials if t.number == number).user_attrs["runs"]:
            assert executed.count(run) == 1
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 8


def test_trials_run_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    from optuna.trial import TrialState

    from workbench.optimise import optimise_command

    path = _spec(tmp_path, GOOD.replace("TRIALS", "3"))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster:
        code = optimise_command(path, scheduler=cluster.scheduler_address, out=tmp_path / "dask", compare=False,
                                confirm_best=False, quiet=True, run_function=FAKE)
    assert code == 0
    trials = _trials(tmp_path / "dask")
    assert sum(t.state == TrialState.COMPLETE for t in trials) == 3
    assert len(list((tmp_path / "dask" / "records").glob("*.json"))) == 6  # 3 trials x 2 replicates


def test_two_objectives_use_nsga2_and_give_a_pareto_plot_without_repeated_designs(tmp_path):
    from workbench.optimise import optimise_command

    body = GOOD.replace("TRIALS", "8").replace(
        "  - {metric: qualified_index, direction: maximise}",
        "  - {metric: qualified_index, direction: maximise}\n      - {metric: mean_torque, direction: minimise}")
    out = tmp_path / "out"
    assert optimise_command(_spec(tmp_path, body), workers=1, out=out, compare=False, confirm_best=False,
                            quiet=True, run_function=FAKE) == 0
    assert (out / "plots" / "pareto.png").is_file()
    report = (out / "report.md").read_text()
    assert "NSGA-II" in report and "feasible Pareto front" in report
    from workbench.optimise.report import best_trials
    from workbench.optimise.driver import open_study
    from workbench.optimise.spec import load_spec

    spec = load_spec(tmp_path / "opt.yaml")
    front = best_trials(spec, open_study(spec, out, seed_offset=0))
    assert front and len({tuple(sorted(t.params.items())) for t in front}) == len(front)


@pytest.mark.slow
def test_the_start_design_is_poor_many_doubles_at_30_rpm(tmp_path):
    from workbench.config import load_design
    from workbench.run import run_design

    design = load_design(ROOT / "designs" / "optimise" / "cell_wheel_start.yaml",
                         ["run.duration=6s", "run.checkpoint_interval=null"], command_line=False)
    assert design.part.parameters["speed"] == pytest.approx(30 * 2 * 3.141592653589793 / 60)
    metrics = run_design(design, tmp_path / "run", video=False, quiet=True, progress=False).metrics
    assert metrics["multiple_index"] >= 30.0
