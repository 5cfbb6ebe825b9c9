"""Parametric part generators: name -> generator, and `generate_part` to fill defaults, check and build."""
from __future__ import annotations

from typing import Any

from workbench.errors import UserError
from workbench.geometry import PartGeometry
from workbench.geometry.generators.base import Generator, Parameter, resolve_values
from workbench.geometry.generators.box import Box
from workbench.geometry.generators.cell_wheel import CellWheel
from workbench.geometry.generators.drum import Drum
from workbench.geometry.generators.fluted_roller import FlutedRoller
from workbench.geometry.generators.hopper import Hopper
from workbench.geometry.generators.inner_cell import InnerCell
from workbench.geometry.generators.opener_section import OpenerSection
from workbench.geometry.generators.tillage_tools import Mouldboard, ShoeOpener, Tine, WideBlade

REGISTRY: dict[str, Generator] = {g.name: g for g in (CellWheel(), InnerCell(), Hopper(), Drum(), Box(),
                                                  FlutedRoller(), WideBlade(), Tine(), Mouldboard(),
                                                  ShoeOpener(), OpenerSection())}


def generate_part(name: str, values: dict[str, Any] | None = None) -> PartGeometry:
    """Build generator ``name`` from SI ``values`` (missing ones take their defaults; ranges checked)."""
    if name not in REGISTRY:
        raise UserError(f"unknown generator {name!r}; choose one of {', '.join(REGISTRY)}")
    generator = REGISTRY[name]
    return generator.build(resolve_values(generator, values))


__all__ = ["Generator", "Parameter", "REGISTRY", "generate_part", "resolve_values"]
