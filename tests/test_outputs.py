"""Run outputs as writers (workbench.outputs): each enabled on its own, fed the same snapshots, and listed per
writer in the completion record."""
from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from workbench.cli import main
from workbench.config import load_design
from workbench.outputs import Writer, replay
from workbench.run import COMPLETE, run_design, run_folder

DESIGN = """\
name: vtk_box
part:
  generator: box
  parameters: {width: 60 mm, height: 60 mm}
granular: {material: maize, shape: disk, size: {diameter: 6 mm}, count: 20}
run: {duration: 0.03 s}
analysis: {transient: 0 s}
output: {video: true, vtk: true, fps: 100, resolution: [64, 48]}
"""
WRITERS = {"inputs", "snapshots", "checkpoint", "timeseries", "releases", "state", "vtk", "metrics"}


def _record(folder: Path) -> dict:
    return json.loads((folder / COMPLETE).read_text())


def _vtk_files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted((folder / "vtk").iterdir())}


@pytest.fixture(scope="module")
def no_video(tmp_path_factory) -> tuple[Path, Path]:
    """`workbench run --no-video` of a design with output.vtk: (design file, run folder)."""
    root = tmp_path_factory.mktemp("outputs")
    path = root / "vtk_box.yaml"
    path.write_text(DESIGN)
    assert main(["run", str(path), "--out", str(root / "runs"), "--no-video", "--quiet"]) == 0
    return path, run_folder(load_design(path), root / "runs")


def test_no_video_still_writes_the_vtk_files(no_video):
    _, folder = no_video
    record = _record(folder)
    assert record["video"] is False and not (folder / "video.mp4").exists()
    pvd = ET.parse(folder / "vtk" / "run.pvd").getroot()
    assert len(pvd.find("Collection").findall("DataSet")) == 2 * (record["frames"] + 1)  # particles + boundaries
    assert record["writers"]["vtk"] == sorted(_vtk_files(folder))
    assert json.loads((folder / "metrics.json").read_text())["vtk"] == "vtk/run.pvd"


def test_the_completion_record_lists_what_each_writer_produced(no_video):
    _, folder = no_video
    record = _record(folder)
    assert set(record["writers"]) == WRITERS
    listed = [name for files in record["writers"].values() for name in files]
    assert sorted(listed) == sorted(record["outputs"])
    assert record["writers"]["snapshots"][-1] == f"snapshots/{record['frames']:06d}.npz"
    assert record["writers"]["state"] == ["state_final.npz"]


def test_vtk_files_are_the_same_with_or_without_the_video(no_video, tmp_path):
    path, folder = no_video
    with_video = run_design(load_design(path), tmp_path / "run", quiet=True).folder
    record = _record(with_video)
    assert record["video"] is True and record["writers"]["video"] == ["video.mp4", "video_poster.png"]
    assert _vtk_files(with_video) == _vtk_files(folder)


def test_a_video_request_later_keeps_the_vtk_files(no_video, tmp_path):
    path, done = no_video
    folder = tmp_path / "run"
    shutil.copytree(done, folder)
    before = {p.name: p.stat().st_mtime_ns for p in (folder / "vtk").iterdir()}
    result = run_design(load_design(path), folder, quiet=True)
    assert result.reused and result.metrics["video"] == "video.mp4" and result.metrics["vtk"] == "vtk/run.pvd"
    assert {p.name: p.stat().st_mtime_ns for p in (folder / "vtk").iterdir()} == before
    record = _record(folder)
    assert record["video"] is True and set(record["writers"]) == WRITERS | {"video"}
    assert "video.mp4" in record["outputs"] and "vtk/run.pvd" in record["outputs"]


@pytest.mark.parametrize("record_kind", ["without vtk", "from before writers were listed"])
def test_a_finished_run_without_its_vtk_files_gets_them_from_its_snapshots(no_video, tmp_path, record_kind):
    """A run finished before --no-video kept the VTK files: reusing it writes them, without a new simulation."""
    path, done = no_video
    folder = tmp_path / "run"
    shutil.copytree(done, folder)
    expected = _vtk_files(folder)
    record = _record(folder)
    for name in record["writers"].pop("vtk"):
        del record["outputs"][name]
    if record_kind == "from before writers were listed":
        del record["writers"]
    (folder / COMPLETE).write_text(json.dumps(record))
    shutil.rmtree(folder / "vtk")
    state = (folder / "state_final.npz").read_bytes()
    result = run_design(load_design(path), folder, video=False, quiet=True)
    assert result.reused and result.metrics["vtk"] == "vtk/run.pvd"
    assert _vtk_files(folder) == expected
    assert (folder / "state_final.npz").read_bytes() == state
    again = _record(folder)
    assert again["video"] is False and again["writers"]["vtk"] == sorted(expected)
    assert set(again["outputs"]) >= set(expected) | {"metrics.json", "state_final.npz"}
    assert run_design(load_design(path), folder, video=False, quiet=True).reused


def test_a_forced_shorter_rerun_leaves_no_vtk_files_of_the_longer_one(no_video, tmp_path):
    path, done = no_video
    folder = tmp_path / "run"
    shutil.copytree(done, folder)
    run_design(load_design(path), folder, video=False, quiet=True, force=True, max_steps=1)
    record = _record(folder)
    assert record["frames"] == 1
    assert sorted(_vtk_files(folder)) == record["writers"]["vtk"]
    assert len(ET.parse(folder / "vtk" / "run.pvd").getroot().find("Collection").findall("DataSet")) == 4


class _Counting(Writer):
    name = "counting"

    def __init__(self, fail_at: int | None = None):
        super().__init__()
        self.indices: list[int] = []
        self.fail_at, self.aborted, self.finished = fail_at, False, False

    def snapshot(self, index, snap):
        if index == self.fail_at:
            raise RuntimeError("disk full")
        self.indices.append(index)

    def finish(self):
        self.finished = True
        return []

    def abort(self):
        self.aborted = True


def test_replay_feeds_every_stored_snapshot_in_order_and_aborts_all_writers_on_an_error(no_video):
    from workbench.outputs import read_sensors
    from workbench.scene import build_scene

    path, folder = no_video
    _, info = build_scene(load_design(path))
    sensors = read_sensors(folder)
    ok = _Counting()
    assert replay(folder, info, sensors, [ok]) == {"counting": []}
    assert ok.indices == list(range(_record(folder)["frames"] + 1)) and ok.finished
    first, second = _Counting(), _Counting(fail_at=2)
    with pytest.raises(RuntimeError, match="disk full"):
        replay(folder, info, sensors, [first, second])
    assert first.aborted and second.aborted and not first.finished
