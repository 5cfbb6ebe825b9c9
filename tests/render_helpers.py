"""Scenes and a renderer shared by the render tests (test_render, test_render_video)."""
from __future__ import annotations

import math
import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import numpy as np  # noqa: E402

from workbench.geometry.primitives import Arc, Body, Segment  # noqa: E402
from workbench.render import FrameRenderer  # noqa: E402
from workbench.snapshot import Snapshot, disks_snapshot  # noqa: E402

MM = 1e-3
VIEW = (-40 * MM, -30 * MM, 40 * MM, 30 * MM)  # 80 x 60 mm
RESOLUTION = (320, 240)  # 4 px per mm


def floor_and_ring() -> list[Body]:
    floor = Body("floor", [Segment((-30 * MM, -20 * MM), (30 * MM, -20 * MM))])
    ring = Body("ring", [Arc((0.0, 0.0), 15 * MM, 0.0, 2 * math.pi)], color=(20, 160, 40))
    return [floor, ring]


def renderer(**options) -> FrameRenderer:
    options.setdefault("view", VIEW)
    options.setdefault("resolution", RESOLUTION)
    return FrameRenderer(**options)


def pixel(image: np.ndarray, frame: FrameRenderer, x: float, y: float) -> np.ndarray:
    column, row = frame.world_to_pixel(x, y)
    return image[int(row), int(column)].astype(int)


def close_to(color, expected, tolerance: int = 12) -> bool:
    return bool(np.all(np.abs(np.asarray(color, dtype=int) - np.asarray(expected, dtype=int)) <= tolerance))


def moving_snapshots(count: int) -> list[Snapshot]:
    return [disks_snapshot([(-20 * MM + 4 * MM * i, 0.0)], 3 * MM, bodies=floor_and_ring(), time=0.1 * i)
            for i in range(count)]
