"""`workbench run` with a part drawn in CAD prints the DXF import report and keeps it in the run folder."""
from pathlib import Path

from workbench.cli import main
from workbench.config import load_design
from workbench.run import run_design
from workbench.scene import part_for_design

ROOT = Path(__file__).resolve().parent.parent
POLYLINE = ROOT / "designs" / "wheel_polyline.yaml"
SHORT = ["run.duration=0.2s", "analysis.transient=0.1s"]


def test_run_of_a_dxf_part_prints_and_saves_the_import_report(tmp_path, capsys):
    args = ["run", str(POLYLINE), "--no-video", "--out", str(tmp_path)]
    for item in SHORT:
        args += ["--set", item]
    assert main(args) == 0
    out = capsys.readouterr().out
    _, report = part_for_design(load_design(POLYLINE, SHORT))
    assert "drawing units mm" in report and "layer WHEEL: 1 LWPOLYLINE" in report
    (saved,) = tmp_path.glob("wheel_polyline-*/import_report.txt")
    assert saved.read_text() == report.rstrip("\n") + "\n"
    assert report in out
    assert out.index(report) < out.index("seeds released")  # read before the run, shown before its table


def test_quiet_run_saves_the_report_without_printing_it_and_a_generated_part_has_none(tmp_path, capsys):
    run_design(load_design(POLYLINE, SHORT), tmp_path / "dxf", quiet=True, video=False, max_steps=5)
    assert "LWPOLYLINE" in (tmp_path / "dxf" / "import_report.txt").read_text()
    assert "LWPOLYLINE" not in capsys.readouterr().out
    run_design(load_design(ROOT / "tests" / "data" / "tiny_box.yaml"), tmp_path / "box", quiet=True, video=False,
               max_steps=5)
    assert (tmp_path / "box" / "metrics.json").exists()
    assert not (tmp_path / "box" / "import_report.txt").exists()
