"""``run.bonds``: parallel bonds made between touching pebbles at a chosen time (kernels.bonds).

    run:
      bonds: {at: 0.2 s, normal_stiffness: 2 GPa/m, shear_stiffness: 1 GPa/m,
              tensile_strength: {mean: 40 kPa, sd: 10 kPa}, shear_strength: 40 kPa, radius_multiplier: 1}

A strength is a pressure (sd 0) or ``{mean, sd}``. ``gap``: pairs this close bond besides the touching ones;
``thickness``: of a 2D bond (default: the smaller pebble's diameter); ``seed``: of the strength draws
(default run.random_seed); ``pairs_file``: a CSV file of pebble id pairs ``a,b``, one a line, to bond
instead of every close pair (each must touch at ``at``). Whether the bonds' elastic stretch fits the neighbour
lists' skin is judged when the scene is built (``workbench.scene_bonds``), where the pebble sizes are known.
"""
from __future__ import annotations

from typing import Any, Optional

from pydantic import Field, model_validator

from workbench.config.fields import Section, converted, quantity


class StrengthSpec(Section):
    mean: quantity("pressure", gt=0.0)
    sd: quantity("pressure", ge=0.0) = 0.0

    @model_validator(mode="after")
    def _spread(self) -> "StrengthSpec":
        if self.sd > self.mean:
            raise ValueError("sd must not exceed the mean (draws are cut at mean - 3 sd and kept positive); "
                             "e.g. an sd of a quarter of the mean")
        return self


def _strength(value: Any) -> Any:
    return value if isinstance(value, dict) else {"mean": value}


class BondsSection(Section):
    at: quantity("time", ge=0.0)
    normal_stiffness: quantity("stiffness_per_area", gt=0.0)
    shear_stiffness: quantity("stiffness_per_area", gt=0.0)
    tensile_strength: converted(_strength, StrengthSpec)
    shear_strength: converted(_strength, StrengthSpec)
    radius_multiplier: quantity("dimensionless", gt=0.0, le=1.0) = 1.0
    gap: quantity("length", ge=0.0) = 0.0
    thickness: Optional[quantity("length", gt=0.0)] = None
    seed: Optional[int] = Field(default=None, ge=0)
    pairs_file: Optional[str] = None  # CSV of pebble id pairs "a,b" to bond instead (relative to the design)

    def spec(self, random_seed: int):
        """The kernels' BondSpec of this section."""
        from kernels.bonds import BondSpec

        return BondSpec(at=self.at, normal_stiffness=self.normal_stiffness, shear_stiffness=self.shear_stiffness,
                        tensile_strength=self.tensile_strength.mean, tensile_sd=self.tensile_strength.sd,
                        shear_strength=self.shear_strength.mean, shear_sd=self.shear_strength.sd,
                        radius_multiplier=self.radius_multiplier, gap=self.gap, thickness=self.thickness or 0.0,
                        seed=random_seed if self.seed is None else self.seed)
