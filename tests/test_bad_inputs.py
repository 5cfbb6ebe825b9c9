"""Every file of the bad-input corpus (tests/bad_inputs/) through the real CLI: exit code 2, one message that
names the file and the key/line/entity and says what to do, no traceback (unless --debug)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import yaml

from workbench.cli import main
from workbench.errors import UserError

CORPUS = Path(__file__).parent / "bad_inputs"
EXPECTED: dict[str, dict] = yaml.safe_load((CORPUS / "expected.yaml").read_text())
HELPERS = {"expected.yaml", "design_ok.yaml", "make_corpus.py", "dxf_box.dxf"}
REPO = Path(__file__).resolve().parents[1]

sys.path.insert(0, str(CORPUS))
import make_corpus  # noqa: E402

sys.path.remove(str(CORPUS))


def _command(name: str, entry: dict, out: Path) -> list[str]:
    path = str(CORPUS / name)
    if entry["command"] == "geometry":
        return ["geometry", path, "--out", str(out)]
    if entry["command"] == "run":
        return ["run", path, "--out", str(out), "--no-video", "--quiet",
                "--set", "run.duration=0.01s", "--set", "analysis.transient=0s"]
    if entry["command"] == "study":
        return ["study", path, "--out", str(out), "--quiet", "--workers", "1"]
    if entry["command"] == "propose":
        return ["propose", path, "--out", str(out), "--quiet"]
    if entry["command"] == "optimise":
        return ["optimise", path, "--out", str(out), "--quiet", "--workers", "1"]
    raise AssertionError(f"expected.yaml: {name}: unknown command {entry['command']!r}")


def test_corpus_is_large_and_fully_listed():
    files = {p.name for p in CORPUS.iterdir() if p.is_file()} - HELPERS
    named = set(EXPECTED) | {entry["file"] for entry in EXPECTED.values() if "file" in entry}
    assert len(files) >= 40
    assert files == named, "every corpus file needs an entry in expected.yaml (and every entry a file)"
    kinds = {name.split("_")[0] for name in EXPECTED}
    assert kinds == {"design", "dxf", "study", "requirements", "optimise"}


def test_generated_files_are_reproducible(tmp_path):
    assert make_corpus.corpus() == make_corpus.corpus()
    written = make_corpus.write(tmp_path)
    for path in written:
        assert path.read_bytes() == (CORPUS / path.name).read_bytes(), \
            f"{path.name} differs from the committed corpus: run python tests/bad_inputs/make_corpus.py"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_input_is_rejected_clearly(name, tmp_path, capsys):
    entry = EXPECTED[name]
    code = main(_command(name, entry, tmp_path / "out"))
    captured = capsys.readouterr()
    message = captured.err
    assert code == 2, f"{name}: exit code {code}, stderr: {message!r}, stdout: {captured.out!r}"
    assert message.startswith("error: ")
    assert entry.get("file", name) in message, f"{name}: the message does not name the file: {message}"
    for part in entry["contains"]:
        assert part in message, f"{name}: {part!r} missing from: {message}"
    assert entry["advice"] in message, f"{name}: advice {entry['advice']!r} missing from: {message}"
    assert "Traceback" not in message + captured.out
    assert len(message.splitlines()) <= 6, f"{name}: the message should be short: {message}"
    assert len(message) <= 2000, f"{name}: the message echoes too much ({len(message)} characters)"


def _command_lines(tmp: Path) -> dict[str, tuple[list[str], list[str], str]]:
    """Bad command lines: name -> (arguments, what the message contains, the advice it gives)."""
    ok = str(CORPUS / "design_ok.yaml")
    study = str(CORPUS / "study_bad_set.yaml")
    a_file = tmp / "a_file.txt"
    a_file.write_text("not a folder\n")
    run = ["--no-video", "--quiet", "--set", "run.duration=0.01s", "--set", "analysis.transient=0s"]
    return {
        "run_unknown_option": (["run", ok, "--bogus"], ["No such option: --bogus"], "see 'workbench run --help'"),
        "study_workers_not_a_number": (["study", study, "--workers", "abc"], ["'--workers'"],
                                       "see 'workbench study --help'"),
        "run_without_design": (["run"], ["give the design file"], "workbench run --resume RUN_FOLDER"),
        "resume_not_a_run_folder": (["run", "--resume", str(tmp)], [str(tmp), "is not a run folder"],
                                    "give the folder that the interrupted run printed"),
        "geometry_out_is_a_file": (["geometry", ok, "--out", str(a_file)], [str(a_file)],
                                   "a file stands where a folder is needed; give a folder with --out"),
        "run_out_is_a_file": (["run", ok, "--out", str(a_file), *run], [str(a_file)],
                              "a file stands where a folder is needed; give a folder with --out"),
        "run_out_dev_null": (["run", ok, "--out", "/dev/null", *run], ["/dev/null"],
                             "a file stands where a folder is needed; give a folder with --out"),
        "geometry_out_name_too_long": (["geometry", ok, "--out", str(tmp / ("o" * 300))], ["(File name too long)"],
                                       "a file or folder name is too long; use a shorter --out path"),
        "set_name_too_long": (["geometry", ok, "--set", "name=" + "n" * 300], ["name (--set name=", "300 characters"],
                              "use at most 100"),
        "set_huge_integer": (["geometry", ok, "--set", "granular.count=" + "7" * 5000], ["granular.count"],
                             "write a whole number"),
        "set_long_value": (["geometry", ok, "--set", "granular.material=" + "q" * 100_000],
                           ["granular.material", "… (100000 characters)'"], "Available: "),
    }


COMMAND_LINES = ["run_unknown_option", "study_workers_not_a_number", "run_without_design", "resume_not_a_run_folder",
                 "geometry_out_is_a_file", "run_out_is_a_file", "run_out_dev_null", "geometry_out_name_too_long",
                 "set_name_too_long", "set_huge_integer", "set_long_value"]


@pytest.mark.parametrize("name", COMMAND_LINES)
def test_bad_command_line_is_rejected_clearly(name, tmp_path, capsys):
    """Usage mistakes and --out folders that cannot be written: exit 2, one short message, no traceback."""
    probes = _command_lines(tmp_path)
    assert sorted(probes) == sorted(COMMAND_LINES)
    arguments, contains, advice = probes[name]
    code = main(arguments)
    captured = capsys.readouterr()
    message = captured.err
    assert code == 2, f"{name}: exit code {code}, stderr: {message!r}"
    assert message.startswith("error: ")
    for part in contains:
        assert part in message, f"{name}: {part!r} missing from: {message}"
    assert advice in message, f"{name}: advice {advice!r} missing from: {message}"
    assert "Traceback" not in message + captured.out
    assert len(message.splitlines()) <= 6 and len(message) <= 2000, f"{name}: the message should be short"


def test_debug_shows_the_traceback():
    with pytest.raises(UserError, match="granualr"):
        main(["--debug", "geometry", str(CORPUS / "design_misspelt_section.yaml")])


def test_python_tags_never_execute(tmp_path, capsys):
    marker = tmp_path / "executed"
    design = tmp_path / "evil.yaml"
    design.write_text((CORPUS / "design_ok.yaml").read_text()
                      + f"description: !!python/object/apply:os.mkdir ['{marker}']\n")
    assert main(["geometry", str(design), "--out", str(tmp_path / "out")]) == 2
    assert not marker.exists()
    assert "python/object/apply" in capsys.readouterr().err
    study = tmp_path / "evil_study.yaml"
    study.write_text(f"design: !!python/object/apply:os.mkdir ['{marker}']\n")
    assert main(["study", str(study), "--out", str(tmp_path / "out")]) == 2
    assert not marker.exists()


def test_no_code_execution_of_inputs_in_the_sources():
    """Design and study files are data: no eval/exec, no pickle, no unsafe YAML loader anywhere."""
    pattern = re.compile(r"\b(eval|exec)\s*\(|\bpickle\b|yaml\.load\s*\(|yaml\.unsafe_load|yaml\.Loader\b"
                         r"|yaml\.FullLoader|allow_pickle\s*=\s*True")
    offenders = []
    for folder in ("workbench", "kernels"):
        for path in sorted((REPO / folder).rglob("*.py")):
            for number, line in enumerate(path.read_text().splitlines(), 1):
                code = line.split("#", 1)[0]
                if pattern.search(code):
                    offenders.append(f"{path.relative_to(REPO)}:{number}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_the_valid_design_of_the_corpus_passes(tmp_path, capsys):
    """The corpus's reference design is valid, so each bad file fails for its own reason only."""
    assert main(["geometry", str(CORPUS / "design_ok.yaml"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "corpus_ok.dxf").is_file()


def test_anchors_aliases_and_merges_still_work(tmp_path):
    """The alias budget refuses bombs only: ordinary anchors, aliases and merges load as before."""
    from workbench.config import load_design

    design = tmp_path / "anchored.yaml"
    design.write_text((CORPUS / "design_ok.yaml").read_text().replace(
        "    width: 40 mm\n    height: 40 mm\n", "    width: &side 40 mm\n    height: *side\n").replace(
        "  size:\n    diameter: 5 mm\n", "  size: {<<: &seed {diameter: 5 mm}}\n"))
    loaded = load_design(design)
    assert loaded.part.parameters["width"] == loaded.part.parameters["height"] == pytest.approx(0.04)
    assert loaded.granular.size.diameter == pytest.approx(0.005)


def test_messages_clip_echoed_values_and_count_surplus_problems():
    huge = "v" * 17_000_000
    error = UserError(f"unknown material {huge!r}; pick one of maize, wheat", file="d.yaml",
                      problems=[f"key{k}: got {huge}" for k in range(3)] + [f"key{k}: bad" for k in range(40)])
    text = str(error)
    assert len(text) < 10_000
    assert f"… ({len(huge)} characters)'; pick one of maize, wheat" in text  # the advice after the value stays
    assert text.endswith("  ... and 13 more problems")
