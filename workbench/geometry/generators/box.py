"""Open-top box: three fixed walls; origin at the middle of the floor. Used by tests and the benchmark."""
from __future__ import annotations

from typing import Any

from workbench.geometry import PartGeometry
from workbench.geometry.generators.base import Parameter, box_domain, dimension, mm
from workbench.geometry.primitives import Body, Segment


class Box:
    name = "box"
    title = "Open-top box"
    parameters = [
        Parameter("width", "length", 0.1, 0.005, 10.0, gui=True, doc="inside width"),
        Parameter("height", "length", 0.1, 0.005, 10.0, gui=True, doc="wall height (the top is open)"),
    ]

    def build(self, v: dict[str, Any]) -> PartGeometry:
        half, height = v["width"] / 2, v["height"]
        corners = [(-half, height), (-half, 0.0), (half, 0.0), (half, height)]
        walls = [Segment(corners[k], corners[k + 1]) for k in range(3)]
        inset = min(0.0005, half / 10, height / 10)
        return PartGeometry(
            name="box",
            bodies=[Body("box", walls)],
            fill_region=[(-half + inset, inset), (half - inset, inset), (half - inset, height),
                         (-half + inset, height)],
            domain=box_domain((-half, 0.0, half, height), 0.1 * max(half, height)),
            annotations=[dimension(f"width {mm(2 * half)}", (-half, 0.0), (half, 0.0)),
                         dimension(f"height {mm(height)}", (half, 0.0), (half, height))],
            parameters=dict(v),
        )
