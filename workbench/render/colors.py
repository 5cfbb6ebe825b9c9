"""Colours: the material palette, colour maps for speed and peak force, and body colours by role."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import UserError
from workbench.geometry.primitives import Body

BACKGROUND = (246, 245, 240)
TEXT = (30, 30, 34)
FIXED_BODY = (105, 108, 112)
MOVING_BODY = (214, 96, 24)
OUTLINE_SHADE = 0.55  # a particle's outline is its fill colour times this

# Distinct, print-friendly fills for up to ten materials (then they repeat).
MATERIAL_PALETTE = np.array(
    [
        (224, 176, 58),  # wheat
        (70, 130, 180),  # steel blue
        (96, 168, 96),  # green
        (200, 82, 82),  # brick
        (150, 110, 190),  # violet
        (64, 176, 176),  # teal
        (230, 140, 60),  # orange
        (140, 140, 70),  # olive
        (210, 120, 170),  # pink
        (120, 90, 60),  # brown
    ],
    dtype=np.uint8,
)


@dataclass(frozen=True)
class ColorMode:
    """What a particle's colour shows; ``unit`` and ``label`` are written on the colour bar."""

    name: str
    label: str
    unit: str
    colormap: str


COLOR_MODES = {
    "material": ColorMode("material", "material", "", ""),
    "speed": ColorMode("speed", "speed", "m/s", "viridis"),
    "force": ColorMode("force", "peak force", "N", "inferno"),
}


def color_mode(name: str) -> ColorMode:
    if name not in COLOR_MODES:
        raise UserError(
            f"render.color_by = {name!r} is not known; use one of {', '.join(sorted(COLOR_MODES))}"
        )
    return COLOR_MODES[name]


_LUTS: dict[str, np.ndarray] = {}


def colormap_lut(name: str) -> np.ndarray:
    """(256,3) uint8 look-up table of a matplotlib colour map (cached)."""
    if name not in _LUTS:
        import matplotlib

        cmap = matplotlib.colormaps[name]
        # keep away from the near-black end of inferno/viridis so small values stay visible on walls
        samples = cmap(np.linspace(0.12, 1.0, 256))[:, :3]
        _LUTS[name] = np.clip(np.round(samples * 255.0), 0, 255).astype(np.uint8)
    return _LUTS[name]


def lut_index(values: np.ndarray, low: float, high: float, size: int = 256) -> np.ndarray:
    """Index of each value into a ``size``-entry colour table spanning low..high (clipped at both ends)."""
    span = high - low if high > low else 1.0
    index = np.clip((np.asarray(values, dtype=np.float64) - low) * ((size - 1) / span), 0.0, size - 1.0)
    return index.astype(np.intp)



def nice_ceiling(value: float) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^k that is >= value (colour bar ranges)."""
    if not math.isfinite(value) or value <= 0.0:
        return 1.0
    exponent = math.floor(math.log10(value))
    for mantissa in (1.0, 2.0, 2.5, 5.0, 10.0):
        candidate = mantissa * 10.0**exponent
        if candidate >= value * (1 - 1e-12):
            return candidate
    return 10.0 ** (exponent + 1)


def body_color(body: Body) -> tuple[int, int, int]:
    """The colour hint if the body has one, else grey for fixed and orange for moving bodies."""
    if body.color is not None:
        return tuple(int(c) for c in body.color)  # type: ignore[return-value]
    return FIXED_BODY if body.motion.is_fixed else MOVING_BODY
