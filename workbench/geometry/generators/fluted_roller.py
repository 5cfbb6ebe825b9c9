"""Outer fluted roller fertiliser meter (外槽轮排肥器): a roller with axial flutes under a hopper.

Section perpendicular to the roller axis, y up, origin at the roller centre. The roller turns clockwise
(``omega = -speed``): the flutes take granules from the hopper at the top, carry them down the right side
through the channel between the roller and the housing, along the bottom over the tongue (排肥舌, an arc
``tongue_gap`` outside the rim) and drop them past the tongue's lip at ``tongue_end_angle`` into the outlet.
On the left, a seal arc ``seal_clearance`` outside the rim brings the emptied flutes back up into the hopper.

2D reduction (see docs/generators.md): the section stands for a slice one granule thick; rates per metre
of working length divide the slice's discharge by that depth, and the meter's rates multiply by
``working_length``. ``stagger`` shifts a second row of flutes (two rows of half the working length on one
roller, split by a ring) by that fraction of a flute pitch; its discharge is the first row's delayed by
stagger / (z n), which `workbench.analysis.dosing` adds to the section's own.
"""
from __future__ import annotations

import math
from typing import Any

from shapely.geometry import Point as ShapelyPoint, Polygon

from workbench.errors import UserError
from workbench.geometry import MeterInfo, PartGeometry
from workbench.geometry.checks import MIN_WALL, check_wall_thickness, closed_outline, leaks, sample_primitive
from workbench.geometry.generators.base import DEG, RPM, Parameter, box_domain, dimension, mm, polar
from workbench.geometry.generators.cells import CellProfile, CellRim, arc_via, cell_rim, local_cell
from workbench.geometry.primitives import Arc, Body, Motion, Segment

PROFILES = ("semicircular", "rectangular", "rounded")
SMALLEST_GRANULE = 0.002  # m: no gap this size may open anywhere but the outlet
SEAL_OPENING = 40 * DEG  # the seal arc starts this far (clockwise) past the tongue's lip: the outlet opening
HOPPER_EDGE_ANGLE = 135 * DEG  # where the seal arc meets the hopper's left funnel wall


def _rounded_flute(rim: float, width: float, depth: float) -> CellProfile:
    """Involute-like flute: the pushing (rear) face radial, a bottom arc on the circle ``rim - depth``,
    the trailing face an involute of that circle up to the rim (4 segments), so the flute opens gently
    behind its pushing face."""
    base = rim - depth
    t_max = math.sqrt((rim / base) ** 2 - 1.0)
    span = t_max - math.atan(t_max)  # polar angle the involute turns through from base to rim
    half = math.asin(width / (2 * rim))  # half the opening, as seen from the centre
    if 2 * half <= span * 1.05:
        raise UserError(
            f"rounded flutes of flute_width {mm(width)} are too narrow for flute_depth {mm(depth)} on a "
            f"{mm(2 * rim)} roller (the involute face alone needs {mm(2 * rim * math.sin(span / 2))}); "
            "increase flute_width or reduce flute_depth"
        )
    # local frame: axis along +y (w), u along the rim; at the top of the clockwise roller the flute moves
    # toward +u, so the face behind it (at -u) pushes the granules: that one is radial, the involute at +u
    lead = math.pi / 2 + half  # polar angle of the leading edge (CCW side = -u)
    trail_bottom = math.pi / 2 - half + span  # where the involute leaves the base circle
    left = polar(rim, lead)
    left_bottom = polar(base, lead)
    pieces: list = [Segment(left, left_bottom)]
    bottom = polar(base, trail_bottom)
    pieces.append(arc_via((0.0, 0.0), left_bottom, bottom, polar(base, 0.5 * (lead + trail_bottom))))
    points = []
    for k in range(5):
        t = t_max * k / 4
        radius = base * math.sqrt(1 + t * t)
        points.append(polar(radius, trail_bottom - (t - math.atan(t))))
    points[-1] = polar(rim, math.pi / 2 - half)
    pieces += [Segment(points[k], points[k + 1]) for k in range(4)]
    bowl = sample_primitive(pieces[1])
    if math.dist(bowl[0], left_bottom) > math.dist(bowl[-1], left_bottom):
        bowl = bowl[::-1]
    outline = [left, left_bottom] + bowl[1:] + points[1:]
    return CellProfile(pieces, left, points[-1], outline)


def flute_rim(v: dict[str, Any]) -> CellRim:
    """The roller's contour with its flutes (flute 0 at the top) from resolved parameters."""
    radius = v["roller_diameter"] / 2
    count, width, depth = v["flute_count"], v["flute_width"], v["flute_depth"]
    if width >= 0.9 * 2 * radius:
        raise UserError(f"flute_width {mm(width)} is as wide as the {mm(2 * radius)} roller; reduce flute_width "
                        "or increase roller_diameter")
    need = count * (2 * radius * math.asin(width / (2 * radius)) + MIN_WALL)
    if need > 2 * math.pi * radius:
        raise UserError(
            f"flute_count {count} flutes of flute_width {mm(width)} do not fit on a {mm(2 * radius)} roller "
            f"(need a circumference of {mm(need)}, have {mm(2 * math.pi * radius)}); reduce flute_count or "
            "flute_width, or increase roller_diameter"
        )
    if depth > 0.5 * radius:
        raise UserError(
            f"flute_depth {mm(depth)} is deeper than a {mm(2 * radius)} roller allows (at most half the radius, "
            f"{mm(0.5 * radius)}, leaving the hub); reduce flute_depth or increase roller_diameter"
        )
    profile = v["flute_profile"]
    if profile == "rounded":
        cell = _rounded_flute(radius, width, depth)
    else:
        cell = local_cell("round" if profile == "semicircular" else "rectangular", radius, width, depth, -1)
    return cell_rim(count, radius, cell, math.pi / 2, "flute_count, flute_width or flute_depth")


class FlutedRoller:
    name = "fluted_roller"
    title = "Outer fluted roller fertiliser meter"
    parameters = [
        Parameter("roller_diameter", "length", 0.050, 0.02, 0.2, gui=True, doc="outer diameter of the roller"),
        Parameter("flute_count", "count", 10, 3, 40, gui=True, doc="number of flutes z, evenly spaced"),
        Parameter("flute_profile", "choice", "semicircular", choices=PROFILES, gui=True,
                  doc="semicircular: one circular arc through both rim edges and the bottom (a half circle "
                      "when flute_depth = flute_width/2); rectangular: flat bottom; rounded: involute-like, "
                      "radial pushing face, arc bottom, involute trailing face"),
        Parameter("flute_width", "length", 0.010, 0.002, 0.05, gui=True, doc="flute opening along the rim (chord)"),
        Parameter("flute_depth", "length", 0.005, 0.001, 0.05, gui=True,
                  doc="from the rim to the flute bottom; at most half the roller radius"),
        Parameter("stagger", "dimensionless", 0.0, 0.0, 0.99,
                  doc="0: one row of straight flutes; s > 0: two rows, each half the working length, the "
                      "second turned s flute pitches behind the first (0.5 = staggered by half a pitch); "
                      "in 2D the second row's discharge is the section's, delayed by s / (z n)"),
        Parameter("working_length", "length", 0.030, 0.005, 0.5,
                  doc="effective (exposed) flute length along the axis: the meter's rates are the 2D "
                      "slice's per metre times this"),
        Parameter("tongue_gap", "length", 0.006, 0.0005, 0.05, gui=True,
                  doc="radial gap between the rim and the tongue (排肥舌) under the roller; must exceed "
                      "the largest granule"),
        Parameter("tongue_end_angle", "angle", -100 * DEG, -140 * DEG, -95 * DEG,
                  doc="the tongue's lip, from +x CCW (-90 deg = straight under the roller); granules drop "
                      "off past it. Just past the lowest point, as on real meters: a longer tongue drags a "
                      "packed layer along it and narrows the outlet, which smooths away the flute pulses"),
        Parameter("seal_clearance", "length", 0.001, 0.0002, 0.004,
                  doc="gap between the rim and the seal arc on the rising (left) side"),
        Parameter("speed", "angular_speed", 30 * RPM, 0.0, 100.0, gui=True,
                  doc="roller speed n (clockwise: the top moves toward the tongue side)"),
        Parameter("hopper_width", "length", 0.090, 0.03, 1.0, doc="inside width of the hopper"),
        Parameter("hopper_height", "length", 0.050, 0.01, 1.0, doc="hopper top above the funnel's lower edges"),
        Parameter("hopper_wall_angle", "angle", 45 * DEG, 5 * DEG, 90 * DEG,
                  doc="funnel walls from the vertical (90 deg = flat)"),
        Parameter("outlet_length", "length", 0.03, 0.005, 0.5, doc="outlet walls below the tongue's lip"),
    ]

    @staticmethod
    def check_granules(parameters: dict[str, Any], granular) -> list[tuple[str, str]]:
        return check_granules(parameters, granular)

    def build(self, v: dict[str, Any]) -> PartGeometry:
        radius = v["roller_diameter"] / 2
        rim = flute_rim(v)
        outline = closed_outline(rim.primitives, "fluted_roller roller")[0]
        check_wall_thickness(outline, MIN_WALL, "the roller between its flutes",
                             "reduce flute_count, flute_width or flute_depth")
        tongue = radius + v["tongue_gap"]
        seal = radius + v["seal_clearance"]
        half_width = v["hopper_width"] / 2
        if half_width <= tongue + SMALLEST_GRANULE:
            raise UserError(
                f"hopper_width {mm(2 * half_width)} must exceed the roller plus the tongue gap "
                f"({mm(2 * (tongue + SMALLEST_GRANULE))}); increase hopper_width or reduce roller_diameter"
            )
        left_edge = polar(seal, HOPPER_EDGE_ANGLE)
        edge_y = left_edge[1]
        wall = v["hopper_wall_angle"]
        rise_left = (half_width + left_edge[0]) / math.tan(wall) if wall < math.pi / 2 else 0.0
        rise_right = (half_width - tongue) / math.tan(wall) if wall < math.pi / 2 else 0.0
        shoulder = edge_y + max(rise_left, rise_right)
        top = edge_y + v["hopper_height"]
        if top <= shoulder:
            raise UserError(
                f"hopper_height {mm(v['hopper_height'])} does not reach above the funnel "
                f"({mm(shoulder - edge_y)} high); increase hopper_height or hopper_wall_angle, or reduce "
                "hopper_width"
            )
        left_shoulder = (-half_width, edge_y + rise_left)
        right_low = (tongue, shoulder - rise_right)  # the right funnel wall meets the housing wall x = tongue
        right_shoulder = (half_width, shoulder)
        hopper = [Segment(left_edge, left_shoulder), Segment(left_shoulder, (-half_width, top)),
                  Segment(right_low, right_shoulder), Segment(right_shoulder, (half_width, top))]
        housing = [Segment((tongue, 0.0), right_low)] if right_low[1] > 0 else []
        lip_angle = v["tongue_end_angle"]
        tongue_arc = Arc((0.0, 0.0), tongue, lip_angle, -lip_angle)  # CCW from the lip up to +x
        seal_end = lip_angle - SEAL_OPENING  # the seal arc runs CCW from the hopper's left edge down to here
        seal_arc = Arc((0.0, 0.0), seal, HOPPER_EDGE_ANGLE, seal_end + 2 * math.pi - HOPPER_EDGE_ANGLE)
        lip = polar(tongue, lip_angle)
        seal_low = polar(seal, seal_end)
        bottom = min(lip[1], seal_low[1]) - v["outlet_length"]
        outlet = [Segment(seal_low, (seal_low[0], bottom)), Segment(lip, (lip[0], bottom))]
        if lip[0] - seal_low[0] < 2 * SMALLEST_GRANULE:
            raise UserError("the outlet between the seal and the tongue's lip is too narrow; move "
                            "tongue_end_angle toward -95 deg")
        speed = v["speed"]
        bodies = [
            Body("roller", rim.primitives, Motion(center=(0.0, 0.0), omega=-speed)),
            Body("hopper", hopper + housing),
            Body("tongue", [tongue_arc]),
            Body("seal", [seal_arc]),
            Body("outlet", outlet),
        ]
        inside = Polygon([left_edge, left_shoulder, (-half_width, top), (half_width, top), right_shoulder,
                          right_low, (tongue, 0.0), (0.0, 0.0)])
        inside = inside.difference(ShapelyPoint(0, 0).buffer(radius + 0.0008, quad_segs=64))
        pieces = getattr(inside, "geoms", [inside])
        inside = max(pieces, key=lambda g: g.area)
        inside = inside.buffer(-0.0005)
        inside = max(getattr(inside, "geoms", [inside]), key=lambda g: g.area).simplify(1e-5)
        part = PartGeometry(
            name="fluted_roller",
            bodies=bodies,
            fill_region=[tuple(p) for p in inside.exterior.coords[:-1]],
            release_line=(bottom + 0.005, seal_low[0], lip[0]),
            meter=MeterInfo("roller", (0.0, 0.0), -speed, v["flute_count"], rim.cell_angles, lip_angle),
            parameters=dict(v),
        )
        xmin, ymin, xmax, ymax = box_domain(part.bounds(), 0.01)
        part.domain = (xmin, bottom - 0.002, xmax, ymax)
        problem = leaks(part, SMALLEST_GRANULE,
                        [Segment((-half_width, top), (half_width, top)),
                         Segment((seal_low[0], bottom), (lip[0], bottom))],
                        [ShapelyPoint(0, 0).buffer(radius, quad_segs=64)])
        if problem:
            x, y = problem[0]
            raise UserError(
                f"a {mm(SMALLEST_GRANULE)} granule can escape the hopper (toward ({x * 1000:.0f}, {y * 1000:.0f}) "
                "mm); reduce seal_clearance or check the hopper dimensions"
            )
        w, d = v["flute_width"], v["flute_depth"]
        half = math.asin(w / (2 * radius))
        part.annotations = [
            dimension(f"roller Ø{mm(2 * radius)}", (-radius, 0.0), (radius, 0.0)),
            dimension(f"hopper {mm(2 * half_width)}", (-half_width, top), (half_width, top)),
            dimension(f"flute {mm(w)}", polar(radius, math.pi / 2 + half), polar(radius, math.pi / 2 - half)),
            dimension(f"depth {mm(d)}", (0.0, radius), (0.0, radius - d)),
            dimension(f"gap {mm(v['tongue_gap'])}", polar(radius, -math.pi / 2), polar(tongue, -math.pi / 2)),
            dimension(f"outlet {mm(lip[0] - seal_low[0])}", (seal_low[0], bottom), (lip[0], bottom)),
        ]
        return part


def flute_pockets(v: dict[str, Any]) -> tuple[list[Polygon], tuple[float, ...]]:
    """The flute pockets (shapely polygons, closed by their chord) at t = 0 and their centre angles."""
    rim = flute_rim(v)
    return rim.pockets, rim.cell_angles


def largest_granule(granular) -> float | None:
    """The largest granule size a design's ``granular`` section can produce (m): disks mean + 4 std (normal)
    or + sqrt(3) std (uniform), capped at the sampler's 1.5 x mean; clumps the same on their width (the size
    that must pass a gap). None when the section gives no size."""
    size = granular.size
    if size is None:
        return None
    if size.diameter is not None:
        mean, std = size.diameter, size.std
    elif size.width is not None:
        mean, std = size.width, size.std_width
    else:
        return None
    spread = 4.0 if size.distribution == "normal" else math.sqrt(3.0)
    return min(mean + spread * std, 1.5 * mean) if std > 0 else mean


def check_granules(parameters: dict[str, Any], granular) -> list[tuple[str, str]]:
    """(parameter, message) for granules that cannot pass the tongue gap."""
    largest = largest_granule(granular)
    gap = parameters.get("tongue_gap")
    if largest is None or not isinstance(gap, (int, float)) or gap > largest:
        return []
    return [("tongue_gap", f"{mm(gap)} is not wider than the largest granule ({mm(largest)}, from "
                           "granular.size): granules would jam under the roller; increase tongue_gap")]


__all__ = ["FlutedRoller", "PROFILES", "check_granules", "flute_pockets", "flute_rim", "largest_granule"]
