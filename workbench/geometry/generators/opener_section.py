"""TRANSVERSE section of a furrow opener (x across the travel direction, y up, soil surface at y = 0): the
opener's profile sinks into the soil bin to working depth and leaves it again, the way its section plane
sees an opener pass, leaving a furrow.

Profiles: ``wedge`` (a V of ``included_angle``, sharp tip) and ``disc`` (the bottom a circular arc of
``disc_radius``, the sides tangent to it and opening at ``included_angle``; 0 gives a U). The profile runs
``profile_height`` up from its tip and is closed across its top (body ``tool``, one closed contour).

Motion. A body's prescribed motion (`Motion`) is a constant velocity plus a sinusoid; a sink that stops
and holds is not among them. The opener uses the sinusoid's half period: its tip starts ``start_height``
above the surface, is at y = -depth at t = ``sink_time`` with zero velocity (the deepest point, reached
smoothly), and rises back out by 2 ``sink_time``, as the tool passing the section leaves it. A run of
duration ``sink_time`` ends with the opener at depth; one of 2 ``sink_time`` or more ends with the furrow it
leaves (the soil that falls back into the furrow behind a real opener falls back here too).
"""
from __future__ import annotations

import math
from typing import Any

from workbench.errors import UserError
from workbench.geometry import PartGeometry
from workbench.geometry.generators.base import DEG, Parameter, dimension, mm
from workbench.geometry.generators.soil_bin import (
    bin_parameters, check_angle, check_depth, check_tool, extent, polygon_chain, shifted, soil_part,
)
from workbench.geometry.primitives import Arc, Motion, Primitive, Segment

PROFILES = ("wedge", "disc")


def sink_motion(v: dict[str, Any]) -> Motion:
    """Down by start_height + depth in sink_time (half a cosine: at rest at both ends), then back up."""
    drop = v["start_height"] + v["depth"]
    return Motion(amplitude=(0.0, drop / 2), frequency=1.0 / (2.0 * v["sink_time"]), phase=math.pi / 2)


class OpenerSection:
    name = "opener_section"
    title = "Furrow opener, transverse section"
    parameters = [
        Parameter("profile", "choice", "wedge", choices=PROFILES, gui=True,
                  doc="wedge: a sharp V of included_angle; disc: a round bottom of disc_radius with sides "
                      "tangent to it at included_angle"),
        Parameter("included_angle", "angle", 40 * DEG, 0.0, 170 * DEG, gui=True,
                  doc="angle between the two sides (more than 0 for a wedge; 0 = parallel sides for a disc)"),
        Parameter("disc_radius", "length", 0.02, 0.002, 1.0, doc="disc profile only: radius of the round bottom"),
        Parameter("depth", "length", 0.05, 0.002, 5.0, gui=True, doc="working depth of the tip below the surface"),
        Parameter("profile_height", "length", 0.12, 0.005, 5.0,
                  doc="from the tip to the profile's top (must exceed depth, so the top stays above the soil)"),
        Parameter("start_height", "length", 0.01, 0.0, 2.0, doc="the tip's height above the surface at t = 0"),
        Parameter("sink_time", "time", 0.5, 0.01, 100.0,
                  doc="the tip reaches depth at this time, then rises back out over as long again"),
        *bin_parameters(0.4, 0.15, transverse=True),
    ]

    def build(self, v: dict[str, Any]) -> PartGeometry:
        beta, height, depth = v["included_angle"], v["profile_height"], v["depth"]
        check_depth(v, "the opener")
        if height <= depth:
            raise UserError(f"profile_height {mm(height)} is not more than depth {mm(depth)}: the opener would "
                            "sink below the surface; increase profile_height or reduce depth")
        half = beta / 2
        if v["profile"] == "wedge":
            check_angle("included_angle", beta, 0.0, 180.0)
            spread = height * math.tan(half)
            tool: list[Primitive] = polygon_chain([(0.0, 0.0), (spread, height), (-spread, height)])
        else:
            r = v["disc_radius"]
            side = (r * math.cos(half), r * (1.0 - math.sin(half)))  # right tangent point
            if side[1] >= height:
                raise UserError(f"profile_height {mm(height)} does not reach above the round bottom "
                                f"(disc_radius {mm(r)}); increase profile_height or reduce disc_radius")
            spread = side[0] + (height - side[1]) * math.tan(half)
            tool = [Arc((0.0, r), r, half - math.pi, math.pi - beta), Segment(side, (spread, height)),
                    Segment((spread, height), (-spread, height)), Segment((-spread, height), (-side[0], side[1]))]
        if 2 * spread >= v["bin_length"]:
            raise UserError(f"the opener's top is {mm(2 * spread)} wide, not narrower than bin_length "
                            f"{mm(v['bin_length'])}; increase bin_length or reduce included_angle or profile_height")
        tool = shifted(tool, 0.0, v["start_height"])
        check_tool(tool, self.name, "increase included_angle or disc_radius")
        low = extent(tool, (0.0, -1.0))[1]
        top = v["start_height"] + height
        notes = [dimension(f"depth {mm(depth)} (at t = {v['sink_time']:g} s)", (low[0] + 0.25 * spread, 0.0),
                           (low[0] + 0.25 * spread, -depth)),
                 dimension(f"top {mm(2 * spread)}, {beta / DEG:g} deg", (-spread, top), (spread, top))]
        return soil_part(self.name, tool, sink_motion(v), v, True, notes)


__all__ = ["OpenerSection", "PROFILES", "sink_motion"]
