"""One implementation of each shared rule: the generator-parameter check, the thread count, the quantity
formatter, and one meaning per part-building name; and a key nothing reads is refused by name."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from kernels import runtime
from kernels.runtime import thread_count
from workbench.config import load_design
from workbench.errors import UserError
from workbench.geometry.generators import generate_part
from workbench.units import format_quantity

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "tests" / "bad_inputs" / "design_ok.yaml").read_text()

# -------------------------------------------------------------------- one generator-parameter check

BAD_PARAMETERS = [
    ("wheel_diameter", "5 mm", "must be at least 20 mm, got 5 mm"),
    ("wheel_diameter", "60 rpm", "'60 rpm' is an angular speed, but a length is expected"),
    ("wheel_diamter", "60 mm", "cell_wheel has no parameter 'wheel_diamter'; did you mean 'wheel_diameter'?"),
    ("cell_shape", "ovall", "'ovall' is not one of round, semicircular, rectangular, custom"),
    ("cell_count", 2.5, "must be a whole number, got 2.5"),
    ("cell_profile", 5, "must be text, got 5"),
]


def _design_problem(tmp_path: Path, key: str, value: object) -> str:
    """The message the design loader gives for one bad cell_wheel parameter, after its key and line."""
    text = BASE.replace("generator: box", "generator: cell_wheel").replace(
        "  parameters:\n    width: 40 mm\n    height: 40 mm\n", f"  parameters:\n    {key}: {value}\n")
    path = tmp_path / "design.yaml"
    path.write_text(text)
    with pytest.raises(UserError) as error:
        load_design(path)
    [problem] = error.value.problems
    line = text.splitlines().index(f"    {key}: {value}") + 1
    assert problem.startswith(f"part.parameters.{key} (line {line}): "), problem
    return problem.split(": ", 1)[1]


@pytest.mark.parametrize("key,value,expected", BAD_PARAMETERS)
def test_a_program_and_a_design_file_get_the_same_parameter_message(key, value, expected, tmp_path):
    """`generate_part` (a program's call, SI numbers or unit strings) and the design loader report a bad
    parameter with the same words: the loader only adds the key path and the line."""
    from_design = _design_problem(tmp_path, key, value)
    with pytest.raises(UserError) as error:
        generate_part("cell_wheel", {key: value})
    assert error.value.problems == [f"{key}: {from_design}"]
    assert expected in from_design


def test_a_program_may_give_parameters_with_units():
    assert generate_part("cell_wheel", {"wheel_diameter": "70 mm"}).parameters["wheel_diameter"] == \
        pytest.approx(0.07)


# -------------------------------------------------------------------------------- one thread count


def _cores(monkeypatch, count: int, runtime_threads: int | None = None) -> None:
    """This process may run on ``count`` cores; a runtime started with ``runtime_threads`` (None: none)."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(count)), raising=False)
    monkeypatch.setattr(runtime, "_state", {} if runtime_threads is None else {"threads": runtime_threads})


def test_thread_count_is_bounded_by_the_cores_this_process_may_run_on(monkeypatch):
    _cores(monkeypatch, 1)
    assert thread_count() == 1 and thread_count(4) == 1
    _cores(monkeypatch, 4)
    assert thread_count() == 4 and thread_count(2) == 2 and thread_count(9) == 4
    _cores(monkeypatch, 4, runtime_threads=3)
    assert thread_count() == 3 and thread_count(2) == 2


def test_the_stepper_choice_asks_the_same_thread_count(monkeypatch):
    from workbench.scene import choose_stepper

    _cores(monkeypatch, 2)
    assert choose_stepper("cpu", 5000, threads=8, stepper="lanes") == (True, 2)
    assert choose_stepper("cpu", 5000) == (True, 2)
    _cores(monkeypatch, 1)
    assert choose_stepper("cpu", 5000) == (True, 1)


def test_a_study_spreads_its_runs_over_the_same_threads(monkeypatch, tmp_path):
    from workbench.study import load_study
    from workbench.study import runner

    planned: list[tuple[int, list[list[str]]]] = []

    def plan(tasks, workers):
        planned.append((workers, [task["extra_overrides"] for task in tasks]))
        return iter(())

    monkeypatch.setattr(runner, "_local_results", plan)
    _cores(monkeypatch, 1)
    runner.execute(load_study(ROOT / "designs" / "studies" / "tiny.yaml"), tmp_path, quiet=True)
    [(workers, extras)] = planned
    assert workers == 1 and len(extras) > 1 and all(extra == ["run.threads=1"] for extra in extras)


def test_asking_for_the_thread_count_does_not_load_taichi():
    code = ("import sys, workbench.scene, kernels.runtime; kernels.runtime.thread_count(); "
            "print('taichi' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"


# ------------------------------------------------------------------------------ one quantity formatter


def test_a_quantity_can_be_written_in_a_given_unit():
    assert format_quantity(0.25, unit="m/s", digits=3) == "0.25 m/s"
    assert format_quantity(12.345, unit="N", digits=3) == "12.3 N"
    assert format_quantity(5e-4, "length", unit="um") == "500 um"
    assert format_quantity(0.0115, "length", digits=4) == "11.5 mm"
    with pytest.raises(ValueError, match="unknown unit 'rpm' for length"):
        format_quantity(1.0, "length", unit="rpm")


def test_the_overlay_texts_are_those_of_the_one_formatter():
    """The scale bar and colour bar texts read as before: m, mm or µm; three digits on a colour bar."""
    from workbench.render.overlay import length_label

    assert [length_label(m) for m in (2.0, 1.0, 0.05, 0.002, 5e-4)] == ["2 m", "1 m", "50 mm", "2 mm", "500 µm"]
    assert [format_quantity(v, unit="m/s", digits=3) for v in (2.5, 1.25, 0.0)] == ["2.5 m/s", "1.25 m/s", "0 m/s"]


# ----------------------------------------------------------------- one meaning per part-building name


def test_generate_part_builds_a_generator_and_part_for_design_a_design(tmp_path):
    from workbench.scene import part_for_design

    path = tmp_path / "design.yaml"
    path.write_text(BASE.replace("width: 40 mm", "width: 50 mm"))
    design = load_design(path)
    from_design, report = part_for_design(design)
    generated = generate_part("box", {"width": 0.05, "height": 0.04})
    assert report == ""
    assert from_design.bodies == generated.bodies and from_design.domain == generated.domain


# ----------------------------------------------------------------------------- the tangential law key


def test_the_tangential_law_key_names_a_declared_law():
    """run.contact.tangential chooses a declared tangential law (kernels.laws): the built-in spring is
    accepted, an unknown name is refused with the choices."""
    design = load_design(ROOT / "tests" / "bad_inputs" / "design_ok.yaml", ["run.contact.tangential=spring"])
    assert design.run.contact.tangential == "spring"
    with pytest.raises(UserError) as error:
        load_design(ROOT / "tests" / "bad_inputs" / "design_ok.yaml", ["run.contact.tangential=sticky"])
    [problem] = error.value.problems
    assert problem.startswith("run.contact.tangential (--set run.contact.tangential=sticky)")
    assert "spring" in problem
