"""Soil-engaging tools in the LONGITUDINAL section (x = travel direction, y up, soil surface at y = 0):
a wide blade, a narrow tine / hoe opener, a mouldboard section and a shoe (runner) opener, each with the
soil bin (`soil_bin`) as a second body.

Every tool is one closed contour (body ``tool``), placed with its lowest point at y = -depth and its
front-most point ``start_gap`` behind the bin's start wall, translating at ``speed`` along +x. The rake
angle is the angle between the tool's working face and the horizontal, measured on the side of the face
that leads (the face rises from the tip backward for angles under 90 deg, upright at 90, leaning forward
over the tip above 90). The section is plane strain: the soil's forces on it are per metre of width, and
``working_width`` scales them to the tool (how the tillage indices report them).
"""
from __future__ import annotations

import math
from typing import Any

from workbench.errors import UserError
from workbench.geometry import PartGeometry
from workbench.geometry.generators.base import DEG, Parameter, dimension, mm
from workbench.geometry.generators.soil_bin import (
    bin_parameters, check_above_surface, check_angle, check_depth, check_tool, depth_note, extent,
    place_longitudinal, polygon_chain, soil_part, travel_parameters,
)
from workbench.geometry.primitives import Arc, Motion, Primitive, Segment

TIP_SHAPES = ("bevel", "square", "round")
MAX_BOARD_TURN = 150 * DEG  # a mouldboard's face may turn up to this from the horizontal


def face(angle: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Unit vectors of a face at ``angle`` from the horizontal: ``u`` up along it from the tip, ``n`` its
    normal toward the back of the tool (away from the soil it works)."""
    return (-math.cos(angle), math.sin(angle)), (-math.sin(angle), -math.cos(angle))


def _at(p, vector, k: float):
    return (p[0] + k * vector[0], p[1] + k * vector[1])


def bevel_point(tip, angle: float, thickness: float):
    """Where the back of a plate at ``angle`` (``thickness`` behind its face) meets the horizontal through
    its tip, and how far up the back line that is (the sharpened, flat-bottomed edge: included angle =
    ``angle``)."""
    u, n = face(angle)
    along = thickness * math.cos(angle) / math.sin(angle)
    return _at(_at(tip, n, thickness), u, along), along


def forward(v: dict[str, Any]) -> Motion:
    """Translation at the forward speed."""
    return Motion(velocity=(v["speed"], 0.0))


class WideBlade:
    name = "wide_blade"
    title = "Wide blade (soil bin, longitudinal section)"
    parameters = [
        Parameter("rake_angle", "angle", 45 * DEG, 0.0, 180 * DEG, gui=True,
                  doc="blade face from the horizontal, strictly between 0 and 180 deg (90 = upright)"),
        Parameter("depth", "length", 0.1, 0.005, 5.0, gui=True, doc="working depth: lowest point below the surface"),
        Parameter("blade_length", "length", 0.3, 0.01, 10.0, doc="length of the face from the tip"),
        Parameter("thickness", "length", 0.01, 0.001, 0.5, doc="plate thickness, normal to the face"),
        Parameter("tip_shape", "choice", "bevel", choices=TIP_SHAPES,
                  doc="bevel: the end cut horizontally, a sharp edge at the face (included angle = rake "
                      "angle); square: cut normal to the face; round: a half circle of the thickness"),
        *travel_parameters(1.0, 0.3),
        *bin_parameters(1.0, 0.25),
    ]

    def build(self, v: dict[str, Any]) -> PartGeometry:
        alpha, length, t = v["rake_angle"], v["blade_length"], v["thickness"]
        check_angle("rake_angle", alpha)
        check_depth(v, "the blade")
        u, n = face(alpha)
        tip = (0.0, 0.0)
        top = _at(tip, u, length)
        top_back = _at(top, n, t)
        shape = v["tip_shape"]
        if shape == "bevel":
            heel, along = bevel_point(tip, alpha, t)
            if along >= length - t:
                raise UserError(
                    f"a bevelled blade {mm(t)} thick at rake_angle {alpha / DEG:g} deg needs blade_length over "
                    f"{mm(along + t)} (the bevel runs {mm(along)} up its back); increase blade_length or "
                    "rake_angle, reduce thickness, or use tip_shape: square")
            tool: list[Primitive] = polygon_chain([tip, top, top_back, heel])
        else:
            tool = polygon_chain([tip, top, top_back, _at(tip, n, t)])
            if shape == "round":
                start = math.atan2(n[1], n[0])
                tool[-1] = Arc(_at(tip, n, t / 2), t / 2, start, math.pi)
        tool = place_longitudinal(tool, v)
        check_above_surface(tool, self.name, f"blade_length {mm(length)} at rake_angle {alpha / DEG:g} deg does "
                                             f"not reach the surface from depth {mm(v['depth'])}; increase "
                                             "blade_length or reduce depth")
        check_tool(tool, self.name, "increase thickness")
        face_segment = tool[0]
        notes = [depth_note(tool, v),
                 dimension(f"blade {mm(length)}, rake {alpha / DEG:g} deg", face_segment.b, face_segment.a)]
        return soil_part(self.name, tool, forward(v), v, False, notes)


class Tine:
    name = "tine"
    title = "Narrow tine / hoe opener (longitudinal section)"
    parameters = [
        Parameter("rake_angle", "angle", 60 * DEG, 0.0, 180 * DEG, gui=True,
                  doc="chisel face from the horizontal, strictly between 0 and 180 deg"),
        Parameter("depth", "length", 0.08, 0.005, 5.0, gui=True, doc="working depth: the chisel's flat sole"),
        Parameter("shank_width", "length", 0.03, 0.002, 1.0,
                  doc="fore-aft width of the upright shank as drawn in the section"),
        Parameter("tip_length", "length", 0.06, 0.005, 2.0, doc="length of the chisel face from the tip"),
        Parameter("shank_height", "length", 0.15, 0.01, 5.0, doc="the shank's top above the soil surface"),
        *travel_parameters(1.0, 0.025),
        *bin_parameters(1.0, 0.2),
    ]

    def build(self, v: dict[str, Any]) -> PartGeometry:
        alpha, w, chisel = v["rake_angle"], v["shank_width"], v["tip_length"]
        check_angle("rake_angle", alpha)
        check_depth(v, "the tine")
        u, _ = face(alpha)
        tip = (0.0, 0.0)
        chisel_top = _at(tip, u, chisel)
        top = v["depth"] + v["shank_height"]
        if chisel_top[1] >= top:
            raise UserError(f"the chisel (tip_length {mm(chisel)} at rake_angle {alpha / DEG:g} deg) rises above "
                            "the shank's top; reduce tip_length or increase shank_height")
        if chisel_top[0] >= w:
            raise UserError(
                f"at rake_angle {alpha / DEG:g} deg the chisel leans {mm(chisel_top[0])} ahead of its tip, more "
                f"than shank_width {mm(w)}: the shank would not stand on it; reduce tip_length or rake_angle, "
                "or increase shank_width")
        x = chisel_top[0]
        tool = place_longitudinal(polygon_chain([tip, chisel_top, (x, top), (x - w, top), (x - w, 0.0)]), v)
        check_tool(tool, self.name, "increase shank_width")
        notes = [depth_note(tool, v),
                 dimension(f"chisel {mm(chisel)}, rake {alpha / DEG:g} deg", tool[0].b, tool[0].a),
                 dimension(f"shank {mm(w)}", tool[2].b, tool[2].a)]
        return soil_part(self.name, tool, forward(v), v, False, notes)


class Mouldboard:
    name = "mouldboard"
    title = "Mouldboard plough section (longitudinal section)"
    parameters = [
        Parameter("share_angle", "angle", 25 * DEG, 0.0, 90 * DEG, gui=True,
                  doc="the share's face from the horizontal (lift angle), strictly between 0 and 90 deg"),
        Parameter("curvature_radius", "length", 0.3, 0.02, 10.0,
                  doc="radius of the board's face, curving up from the share (concave toward the soil)"),
        Parameter("depth", "length", 0.15, 0.005, 5.0, gui=True, doc="working depth: the share's flat sole"),
        Parameter("length", "length", 0.5, 0.02, 10.0, doc="developed length of the face, share plus board"),
        Parameter("share_length", "length", 0.12, 0.01, 5.0, doc="straight share at the tip, part of length"),
        Parameter("thickness", "length", 0.008, 0.001, 0.2, doc="share and board thickness"),
        *travel_parameters(1.5, 0.35),
        *bin_parameters(1.5, 0.3),
    ]

    def build(self, v: dict[str, Any]) -> PartGeometry:
        theta0, radius, t = v["share_angle"], v["curvature_radius"], v["thickness"]
        share, length = v["share_length"], v["length"]
        check_angle("share_angle", theta0, 0.0, 90.0)
        check_depth(v, "the share")
        if share >= length:
            raise UserError(f"share_length {mm(share)} leaves no board within length {mm(length)}; increase "
                            "length or reduce share_length")
        turn = (length - share) / radius
        theta1 = theta0 + turn
        if theta1 > MAX_BOARD_TURN:
            raise UserError(
                f"the board of {mm(length - share)} (length - share_length) on curvature_radius {mm(radius)} "
                f"turns its face to {theta1 / DEG:.0f} deg, past {MAX_BOARD_TURN / DEG:.0f} deg: it would curl "
                "back over the soil; reduce length or increase curvature_radius")
        u0, n0 = face(theta0)
        tip = (0.0, 0.0)
        heel, along = bevel_point(tip, theta0, t)
        if along >= share - t:
            raise UserError(f"a share {mm(t)} thick at share_angle {theta0 / DEG:g} deg needs share_length over "
                            f"{mm(along + t)}; increase share_length or share_angle, or reduce thickness")
        joint = _at(tip, u0, share)
        centre = _at(joint, (-n0[0], -n0[1]), radius)  # on the soil side of the face
        start = -math.pi / 2 - theta0
        end = _at(centre, face(theta1)[1], radius)
        tool: list[Primitive] = [
            Segment(tip, joint), Arc(centre, radius, start, -turn),
            Segment(end, _at(end, face(theta1)[1], t)), Arc(centre, radius + t, start, -turn),
            Segment(_at(joint, n0, t), heel), Segment(heel, tip),
        ]
        tool = place_longitudinal(tool, v)
        check_above_surface(tool, self.name, f"length {mm(length)} does not reach the surface from depth "
                                             f"{mm(v['depth'])}; increase length or reduce depth")
        check_tool(tool, self.name, "increase thickness")
        arc = tool[1]
        middle = arc.point_at(arc.start + arc.sweep / 2)
        notes = [depth_note(tool, v),
                 dimension(f"share {mm(share)}, {theta0 / DEG:g} deg", tool[0].b, tool[0].a),
                 dimension(f"R {mm(radius)}", arc.center, middle)]
        return soil_part(self.name, tool, forward(v), v, False, notes)


class ShoeOpener:
    name = "shoe_opener"
    title = "Shoe (runner) opener (longitudinal section)"
    parameters = [
        Parameter("front_radius", "length", 0.08, 0.005, 2.0, gui=True,
                  doc="radius of the curved front, rising from the sole (tangent to it) forward and up"),
        Parameter("depth", "length", 0.05, 0.005, 5.0, gui=True, doc="working depth: the runner's flat sole"),
        Parameter("length", "length", 0.25, 0.01, 5.0, doc="fore-aft length, from the back to the front-most point"),
        Parameter("shank_height", "length", 0.1, 0.01, 5.0, doc="the runner's top above the soil surface"),
        *travel_parameters(1.5, 0.04),
        *bin_parameters(1.0, 0.15),
    ]

    def build(self, v: dict[str, Any]) -> PartGeometry:
        radius, length = v["front_radius"], v["length"]
        check_depth(v, "the runner")
        top = v["depth"] + v["shank_height"]
        centre = (0.0, radius)
        if radius >= top:  # the front curve is cut off by the top
            reach = math.asin((top - radius) / radius)
            front = (radius * math.cos(reach), top)
            upright = []
        else:
            reach = 0.0
            front = (radius, top)
            upright = [Segment((radius, radius), front)]
        back = front[0] - length
        if back >= 0.0:
            raise UserError(f"length {mm(length)} is no longer than the curved front ({mm(front[0])} with "
                            f"front_radius {mm(radius)}): the runner would have no sole; increase length or "
                            "reduce front_radius")
        tool: list[Primitive] = [Segment((back, 0.0), (0.0, 0.0)), Arc(centre, radius, -math.pi / 2,
                                                                       reach + math.pi / 2)]
        tool += upright + [Segment(front, (back, top)), Segment((back, top), (back, 0.0))]
        tool = place_longitudinal(tool, v)
        check_tool(tool, self.name, "increase length")
        sole, arc = tool[0], tool[1]
        high = extent(tool, (0.0, 1.0))[0]
        notes = [depth_note(tool, v),
                 dimension(f"length {mm(length)}", (sole.a[0], high), (sole.b[0] + front[0], high)),
                 dimension(f"R {mm(radius)}", arc.center, arc.point_at(arc.start + arc.sweep / 2))]
        return soil_part(self.name, tool, forward(v), v, False, notes)


__all__ = ["Mouldboard", "ShoeOpener", "TIP_SHAPES", "Tine", "WideBlade", "bevel_point", "face", "forward"]
