"""What the soil-engaging tool generators share: the soil bin body, the common parameters, exact extents of
a contour, and the placement of a tool drawn in its own frame at working depth.

Frame: y up, the undisturbed soil surface at y = 0, the bin floor at y = -bin_depth. In a LONGITUDINAL
section x is the travel direction: the bin runs from x = 0 to x = bin_length and the tool starts outside
it, its front-most point ``start_gap`` behind the bin's start wall, its lowest point at y = -depth, and
translates at ``speed`` along +x (the walls act on particles only, so the tool passes through the start
wall). In a TRANSVERSE section x runs across the travel direction and the bin is centred on x = 0.
The bin is one fixed body, ``bin``: its floor and the two end walls, rising ``wall_height`` above the
surface; its ``fill_region`` is the bin below the surface, so a design fills (or a bin factory settles)
the soil there.
"""
from __future__ import annotations

import math
from typing import Any

from workbench.errors import UserError
from workbench.geometry import PartGeometry
from workbench.geometry.checks import check_wall_thickness, closed_outline
from workbench.geometry.generators.base import DEG, Parameter, dimension, mm
from workbench.geometry.primitives import Arc, Body, Motion, Point, Primitive, Segment

TOOL, BIN = "tool", "bin"
MIN_TOOL_WALL = 0.001  # m: no part of a tool's section may be thinner
FILL_INSET = 0.0005  # m: the fill region keeps this far from the walls


def bin_parameters(length: float = 1.0, depth: float = 0.2, transverse: bool = False) -> list[Parameter]:
    """The soil bin's parameters (SI defaults): its length (width across travel in a transverse section),
    depth and the walls' height above the surface."""
    along = "across the travel direction, centred on the opener" if transverse else "along the travel direction"
    return [
        Parameter("bin_length", "length", length, 0.05, 20.0, doc=f"inside length of the soil bin, {along}"),
        Parameter("bin_depth", "length", depth, 0.01, 5.0, doc="from the soil surface (y = 0) to the bin floor"),
        Parameter("wall_height", "length", 0.1, 0.0, 5.0, doc="the end walls rise this far above the soil surface"),
    ]


def travel_parameters(speed: float, width: float) -> list[Parameter]:
    """Forward speed, start position and out-of-plane width of a tool in a longitudinal section."""
    return [
        Parameter("speed", "speed", speed, 0.01, 20.0, gui=True,
                  doc="forward speed (the tool translates along +x)"),
        Parameter("start_gap", "length", 0.02, 0.0, 5.0,
                  doc="at t = 0 the tool's front-most point is this far behind the bin's start wall (x = 0)"),
        Parameter("working_width", "length", width, 0.001, 10.0,
                  doc="the tool's width across the travel direction (out of the plane): forces per metre of "
                      "the section times this give the tool's"),
    ]


def check_angle(name: str, value: float, low: float = 0.0, high: float = 180.0) -> None:
    """``value`` (rad) must lie strictly between ``low`` and ``high`` degrees."""
    if not low * DEG < value < high * DEG:
        raise UserError(f"{name} {value / DEG:g} deg must lie strictly between {low:g} and {high:g} deg")


def check_depth(v: dict[str, Any], what: str = "the tool") -> None:
    """The working depth must leave soil under the tool: a tool deeper than the bin is an error."""
    if v["depth"] >= v["bin_depth"]:
        raise UserError(f"depth {mm(v['depth'])} is not less than bin_depth {mm(v['bin_depth'])}: {what} would "
                        "cut through the bin floor; reduce depth or increase bin_depth")


def extent(primitives: list[Primitive], direction: tuple[float, float]) -> tuple[float, Point]:
    """The largest projection of the primitives on ``direction`` (a unit vector) and a point reaching it;
    exact for arcs (their extreme point is taken where it lies within the sweep)."""
    best, where = -math.inf, (0.0, 0.0)
    for prim in primitives:
        points = list(prim.endpoints)
        if isinstance(prim, Arc):
            angle = math.atan2(direction[1], direction[0])
            low = prim.start if prim.sweep >= 0 else prim.start + prim.sweep
            if prim.is_full_circle or (angle - low) % (2 * math.pi) <= abs(prim.sweep):
                points.append(prim.point_at(angle))
        for p in points:
            d = p[0] * direction[0] + p[1] * direction[1]
            if d > best:
                best, where = d, p
    return best, where


def shifted(primitives: list[Primitive], dx: float, dy: float) -> list[Primitive]:
    out: list[Primitive] = []
    for prim in primitives:
        if isinstance(prim, Segment):
            out.append(Segment((prim.a[0] + dx, prim.a[1] + dy), (prim.b[0] + dx, prim.b[1] + dy)))
        else:
            out.append(Arc((prim.center[0] + dx, prim.center[1] + dy), prim.radius, prim.start, prim.sweep))
    return out


def polygon_chain(points: list[Point]) -> list[Primitive]:
    """Segments joining ``points`` in order and back to the first (a closed polygon)."""
    return [Segment(points[k], points[(k + 1) % len(points)]) for k in range(len(points))]


def check_tool(primitives: list[Primitive], generator: str, advice: str) -> None:
    """The tool's section is one closed, simple contour and at least MIN_TOOL_WALL thick everywhere."""
    outlines = closed_outline(primitives, f"{generator} tool")
    if len(outlines) != 1:
        raise UserError(f"{generator} tool: the section is {len(outlines)} separate contours, not one; {advice}")
    check_wall_thickness(outlines[0], MIN_TOOL_WALL, f"the {generator} tool", advice)


def soil_bin(v: dict[str, Any], transverse: bool) -> tuple[Body, list[Point], float, float]:
    """The bin body, its fill region (the bin below the surface) and its x extent."""
    x0, x1 = (-v["bin_length"] / 2, v["bin_length"] / 2) if transverse else (0.0, v["bin_length"])
    floor, top = -v["bin_depth"], v["wall_height"]
    walls = [Segment((x0, top), (x0, floor)), Segment((x0, floor), (x1, floor)), Segment((x1, floor), (x1, top))]
    inset = min(FILL_INSET, v["bin_length"] / 20, v["bin_depth"] / 20)
    region = [(x0 + inset, floor + inset), (x1 - inset, floor + inset), (x1 - inset, 0.0), (x0 + inset, 0.0)]
    return Body(BIN, walls), region, x0, x1


def place_longitudinal(tool: list[Primitive], v: dict[str, Any]) -> list[Primitive]:
    """The tool drawn in any frame, moved so that its lowest point lies at y = -depth and its front-most
    point ``start_gap`` behind the bin's start wall."""
    low, _ = extent(tool, (0.0, -1.0))
    front, _ = extent(tool, (1.0, 0.0))
    return shifted(tool, -v["start_gap"] - front, low - v["depth"])


def check_above_surface(tool: list[Primitive], name: str, advice: str) -> None:
    """The tool must reach above the soil surface (a buried tool has nothing to carry it)."""
    top, _ = extent(tool, (0.0, 1.0))
    if top <= 0.0:
        raise UserError(f"the {name} tool ends {mm(-top)} below the soil surface; {advice}")


def soil_part(name: str, tool: list[Primitive], motion: Motion, v: dict[str, Any], transverse: bool,
              notes: list) -> PartGeometry:
    """The PartGeometry of a tool (already placed) and its bin, with the domain and the main dimensions."""
    bin_body, region, x0, x1 = soil_bin(v, transverse)
    bodies = [Body(TOOL, tool, motion), bin_body]
    tool_x0 = -extent(tool, (-1.0, 0.0))[0]
    tool_top = extent(tool, (0.0, 1.0))[0]
    margin = 0.25 * max(v["bin_depth"], 0.05)
    xmin = min(x0, tool_x0) - margin
    ymax = max(tool_top, v["wall_height"], 0.0) + margin + (0.5 * v["bin_depth"] if transverse else 0.0)
    floor = -v["bin_depth"]
    annotations = [dimension(f"bin {mm(x1 - x0)}", (x0, floor), (x1, floor)),
                   dimension(f"bin depth {mm(v['bin_depth'])}", (x1, floor), (x1, 0.0))] + notes
    return PartGeometry(name=name, bodies=bodies, fill_region=region,
                        domain=(xmin, floor - margin, x1 + margin, ymax),
                        annotations=annotations, parameters=dict(v))


def depth_note(tool: list[Primitive], v: dict[str, Any]) -> Any:
    """A dimension from the soil surface down to the tool's lowest point."""
    _, lowest = extent(tool, (0.0, -1.0))
    return dimension(f"depth {mm(v['depth'])}", (lowest[0], 0.0), (lowest[0], lowest[1]))


__all__ = ["BIN", "MIN_TOOL_WALL", "TOOL", "bin_parameters", "check_above_surface", "check_angle", "check_depth",
           "check_tool", "depth_note", "extent", "place_longitudinal", "polygon_chain", "shifted", "soil_bin",
           "soil_part", "travel_parameters"]
