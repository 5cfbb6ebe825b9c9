"""Material parameters shared by several laws, the parameters every material has, and the mixing rules.

A parameter declared by two laws is one object here, so both mean the same MaterialSpec field.
"""
from __future__ import annotations

import math

from kernels.laws.base import Mixing, Param

# every material (not a law's): the engine's mass model and the seed-damage index read them
DENSITY = Param("density", "density", "kg/m^3", "material density (mass and inertia of the particles)", 1000.0, low=0.0)
DAMAGE_FORCE = Param("damage_force", "force", "N", "peak contact force above which a seed counts as damaged",
                     float("inf"), low=0.0, infinite=True)
COMMON = (DENSITY, DAMAGE_FORCE)

STIFFNESS = Param("stiffness", "stiffness", "N/m",
                  "normal spring k_n of the linear and hysteretic laws, the loading k1 of luding", 1e4, low=0.0)
YOUNGS_MODULUS = Param("youngs_modulus", "pressure", "Pa", "Young's modulus (Hertz-Mindlin)", 1e7, low=0.0)
POISSON_RATIO = Param("poisson_ratio", "dimensionless", "-",
                      "Poisson's ratio (Hertz-Mindlin; k_t/k_n when given as poisson)", 0.3, low=-1.0, high=0.5)
RESTITUTION = Param("restitution", "dimensionless", "-", "coefficient of restitution e of a binary impact", 0.5,
                    low=0.0, high=1.0, high_open=False)
FRICTION = Param("friction", "dimensionless", "-", "sliding (Coulomb) friction coefficient mu", 0.5,
                 low=0.0, low_open=False)
ROLLING_FRICTION = Param("rolling_friction", "dimensionless", "-",
                         "rolling friction coefficient mu_r (times the effective radius: a torque arm)", 0.0,
                         low=0.0, low_open=False)

UNLOADING_RATIO = Param("unloading_ratio", "dimensionless", "-", "k2/k1 of the luding law: unloading over loading "
                        "stiffness (1: elastic)", 1.0, low=1.0, low_open=False, high=1e3, high_open=False)
ADHESION_RATIO = Param("adhesion_ratio", "dimensionless", "-", "kc/k1 of the luding law: adhesion over loading "
                       "stiffness (a pair takes the smaller; 0: none)", 0.0, low=0.0, low_open=False, high=1e3,
                       high_open=False)


def harmonic(a: float, b: float) -> float:
    """a b / (a + b), with an infinite value giving the other one."""
    if math.isinf(a):
        return b
    if math.isinf(b):
        return a
    return a * b / (a + b)


def spring(a, b, mix: Mixing) -> float:
    """k_n: k1 k2/(k1+k2) between particles, the particle's own k_n against a wall (the seed paper's rule)."""
    if mix.wall_a and not mix.wall_b:
        return b.stiffness
    if mix.wall_b and not mix.wall_a:
        return a.stiffness
    return harmonic(a.stiffness, b.stiffness)


def smaller(name: str):
    """The mixing rule 'the pair's own value, else the smaller of the two materials' values'."""
    def mix(a, b, m: Mixing) -> float:
        own = m.override(name)
        return own if own is not None else min(getattr(a, name), getattr(b, name))
    mix.__doc__ = f"the pair's {name}, else the smaller of the two"
    return mix


restitution = smaller("restitution")


def youngs_effective(a, b, mix: Mixing) -> float:
    """E* = 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b)."""
    return 1.0 / ((1 - a.poisson_ratio**2) / a.youngs_modulus + (1 - b.poisson_ratio**2) / b.youngs_modulus)


def shear_effective(a, b, mix: Mixing) -> float:
    """G* = 1 / ((2 - nu_a)/G_a + (2 - nu_b)/G_b), G = E / (2 (1 + nu))."""
    g_a = a.youngs_modulus / (2 * (1 + a.poisson_ratio))
    g_b = b.youngs_modulus / (2 * (1 + b.poisson_ratio))
    return 1.0 / ((2 - a.poisson_ratio) / g_a + (2 - b.poisson_ratio) / g_b)


def tangential_ratio(a, b, mix: Mixing) -> float:
    """k_t/k_n: the run's value, or from Poisson's ratio k_t/k_n = 2(1-nu)/(2-nu) with nu the mean."""
    if mix.tangential_ratio is None:
        nu = 0.5 * (a.poisson_ratio + b.poisson_ratio)
        return 2 * (1 - nu) / (2 - nu)
    return mix.tangential_ratio


def tangential_damping(a, b, mix: Mixing) -> float:
    """c_t/c_n: the run's value."""
    return mix.tangential_damping


def linear_damping_ratio(e: float) -> float:
    """zeta with c_n = 2 zeta sqrt(m* k_n), i.e. c_n = -2 ln e sqrt(m* k_n) / sqrt(pi^2 + ln^2 e)."""
    if e >= 1.0:
        return 0.0
    e = max(e, 1e-6)
    ln_e = math.log(e)
    return -ln_e / math.sqrt(math.pi**2 + ln_e**2)
