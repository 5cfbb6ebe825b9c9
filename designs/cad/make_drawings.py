"""Write the sample drawings of designs/cad/ the way a CAD user draws them, with a design YAML for each,
and the generator drawings of docs/img/.

    python designs/cad/make_drawings.py

1. wheel_polyline.dxf: the wheel as one closed LWPOLYLINE with bulges on layer WHEEL (mm);
2. wheel_block.dxf: one cell drawn as a BLOCK and inserted once per cell with rotation (mm);
3. wheel_inches.dxf: a cell wheel drawn in inches ($INSUNITS = 1).
Each is a working meter made by the cell_wheel generator (8 mm maize seeds fit their cells).
"""
from __future__ import annotations

import math
from pathlib import Path

import ezdxf
from shapely.geometry import Polygon

from workbench.cad.dxf_export import export_dxf, write_primitives
from workbench.geometry import PartGeometry
from workbench.geometry.generators import REGISTRY, generate_part
from workbench.geometry.generators.cells import cell_rim, local_cell
from workbench.geometry.preview import render_preview
from workbench.geometry.primitives import Body

HERE = Path(__file__).resolve().parent
DESIGNS = HERE.parent
DOCS_IMG = HERE.parents[1] / "docs" / "img"
LAYERS = {"wheel": "WHEEL", "hopper": "HOPPER", "scraper": "HOPPER", "guard": "GUARD", "tube": "TUBE"}


def drawing_layers(part: PartGeometry) -> PartGeometry:
    """The generated bodies on the layers a CAD user would use (scraper drawn with the hopper)."""
    merged: dict[str, list] = {}
    for body in part.bodies:
        merged.setdefault(LAYERS[body.name], []).extend(body.primitives)
    return PartGeometry(part.name, [Body(name, prims) for name, prims in merged.items()])


def length(value: float, scale: float, unit: str) -> str:
    return f"{round(value / scale, 3):g} {unit}"


def design_yaml(name: str, part: PartGeometry, description: str, unit: str = "mm", scale: float = 0.001) -> str:
    region = Polygon(part.fill_region).simplify(0.0005)
    points = ", ".join(f"[{length(x, scale, unit)}, {length(y, scale, unit)}]" for x, y in region.exterior.coords[:-1])
    y, x0, x1 = part.release_line
    domain = ", ".join(length(v, scale, unit) for v in part.domain)
    speed = part.meter.omega * 60 / (2 * math.pi)
    return f"""description: {description}
part:
  dxf: cad/{name}.dxf
  layers:
    WHEEL: {{motion: rotation, center: [0 {unit}, 0 {unit}], speed: {speed:g} rpm}}
    HOPPER: {{motion: fixed}}
    GUARD: {{motion: fixed}}
    TUBE: {{motion: fixed}}
  fill_region: [{points}]
  release_line: {{y: {length(y, scale, unit)}, xmin: {length(x0, scale, unit)}, xmax: {length(x1, scale, unit)}}}
  domain: [{domain}]
granular: {{material: maize, shape: disk, size: {{diameter: 8 mm}}, count: 60}}
run: {{duration: 1 s}}
"""


def wheel_polyline() -> None:
    part = generate_part("cell_wheel", {"cell_depth": 0.008})
    export_dxf(drawing_layers(part), HERE / "wheel_polyline.dxf", units="mm", polylines=True)
    (DESIGNS / "wheel_polyline.yaml").write_text(design_yaml(
        "wheel_polyline", part, "60 mm cell wheel, 12 round cells, drawn as one closed polyline with bulges"))


def wheel_block() -> None:
    values = {"wheel_diameter": 0.064, "cell_count": 10, "cell_depth": 0.008, "cell_length": 0.011}
    part = generate_part("cell_wheel", values)
    radius = values["wheel_diameter"] / 2
    cell = local_cell("round", radius, values["cell_length"], values["cell_depth"], -1)
    one = cell_rim(values["cell_count"], radius, cell, math.pi / 2, "cells")  # the block: the top cell
    doc = ezdxf.new("R2010", setup=False)
    doc.units = 4
    block = doc.blocks.new("CELL")
    write_primitives(block, one.primitives[:2], "0")  # the pocket and the rim arc to the next cell
    msp = doc.modelspace()
    doc.layers.add("WHEEL", color=1)
    for k in range(values["cell_count"]):
        msp.add_blockref("CELL", (0, 0), dxfattribs={"layer": "WHEEL", "rotation": 360.0 * k / values["cell_count"]})
    for body in drawing_layers(part).bodies:
        if body.name != "WHEEL":
            doc.layers.add(body.name)
            write_primitives(msp, body.primitives, body.name)
    doc.saveas(HERE / "wheel_block.dxf")
    (DESIGNS / "wheel_block.yaml").write_text(design_yaml(
        "wheel_block", part, "64 mm cell wheel whose 10 cells are one CAD block inserted with rotation"))


def wheel_inches() -> None:
    part = generate_part("cell_wheel", {"wheel_diameter": 2.5 * 0.0254, "cell_count": 10, "cell_length": 0.0115,
                                     "cell_depth": 0.008, "hopper_width": 3.5 * 0.0254})
    export_dxf(drawing_layers(part), HERE / "wheel_inches.dxf", units="in")
    (DESIGNS / "wheel_inches.yaml").write_text(design_yaml(
        "wheel_inches", part, "2.5 inch cell wheel drawn in inches ($INSUNITS = 1)", unit="in", scale=0.0254))


def docs_drawings() -> None:
    for name, generator in REGISTRY.items():
        render_preview(generate_part(name), DOCS_IMG / f"{name}.png", generator.title)


if __name__ == "__main__":
    wheel_polyline()
    wheel_block()
    wheel_inches()
    docs_drawings()
    print(f"wrote the drawings in {HERE} and {DOCS_IMG}")
