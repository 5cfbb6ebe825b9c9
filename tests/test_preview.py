"""`workbench geometry`: a PNG of at least 1200 px whose labels do not overlap, and a DXF that carries the
main dimensions as DIMENSION entities and still reads back to the same bodies."""
from pathlib import Path

import ezdxf
import imageio.v3 as iio
import matplotlib.pyplot as plt
import pytest

from workbench.cad import import_dxf
from workbench.cli import main
from workbench.geometry.generators import REGISTRY, generate_part
from workbench.geometry.preview import MIN_PIXELS, draw_preview

ROOT = Path(__file__).resolve().parent.parent


def test_geometry_writes_a_large_png_and_a_dxf_with_dimensions(tmp_path):
    assert main(["geometry", str(ROOT / "designs" / "cell_wheel_meter.yaml"), "--out", str(tmp_path)]) == 0
    image = iio.imread(tmp_path / "cell_wheel_meter.png")
    assert min(image.shape[:2]) >= MIN_PIXELS == 1200
    doc = ezdxf.readfile(tmp_path / "cell_wheel_meter.dxf")
    dims = {e.dxf.text: e for e in doc.modelspace().query("DIMENSION")}
    assert {"wheel Ø60 mm", "cell 11 mm", "depth 8 mm"} <= set(dims)
    assert dims["wheel Ø60 mm"].dimtype == 3  # a diameter dimension
    assert dims["cell 11 mm"].dimtype in (0, 1)  # linear (rotated or aligned)
    # the measured lengths (drawing units mm) are the dimensions themselves
    assert dims["wheel Ø60 mm"].get_measurement() == pytest.approx(60.0)
    assert dims["cell 11 mm"].get_measurement() == pytest.approx(11.0)
    assert dims["depth 8 mm"].get_measurement() == pytest.approx(8.0)
    bodies, report = import_dxf(tmp_path / "cell_wheel_meter.dxf")
    assert sorted(b.name for b in bodies) == ["guard", "hopper", "scraper", "tube", "wheel"]
    assert {s.kind for s in report.ignored} == {"DIMENSION"}


# every generator's default part, and an 80 mm wheel whose depth and outlet labels fall on one another
PARTS = [(name, {}) for name in sorted(REGISTRY)] + [("cell_wheel", {"wheel_diameter": 0.08, "hopper_height": 0.12})]


@pytest.mark.parametrize("name, values", PARTS, ids=[f"{n}{'-' if v else ''}{'-'.join(v)}" for n, v in PARTS])
def test_preview_labels_do_not_overlap(name, values):
    part = generate_part(name, values)
    fig, labels = draw_preview(part)
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        boxes = [text.get_bbox_patch().get_window_extent(renderer) for text in labels]  # the white label boxes
        assert len(boxes) == len(part.annotations) + sum(body.motion.omega != 0 for body in part.bodies)
        for i in range(len(boxes)):
            for j in range(i):
                assert not boxes[i].overlaps(boxes[j]), (labels[i].get_text(), labels[j].get_text())
    finally:
        plt.close(fig)
