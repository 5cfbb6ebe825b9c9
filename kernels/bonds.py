"""2D parallel bonds (Potyondy & Cundall 2004, IJRMMS 41:1329): cemented pebble pairs that break.

A bond joins two pebbles of different particles that lie within ``gap`` of each other at time ``at`` (or
the pairs a scene lists). It is a beam of radius Rb = lambda min(r_a, r_b) and thickness t (default
2 min(r_a, r_b)): area A = 2 Rb t, second moment I = t (2 Rb)^3 / 12, and it carries, besides the contact
law and in parallel with it, a normal force, a shear force and a moment that grow with the relative motion
of the contact (per step: dF_n = -k_n A v_n dt, dF_s = -k_s A v_t dt, dM = -k_n I (w_a - w_b) dt; F_n > 0
pushes the pebbles apart like a contact force). It breaks for good when the largest tensile stress
-F_n/A + |M| Rb/I reaches its tensile strength or the shear stress |F_s|/A its shear strength; each bond
draws both strengths (mean, sd: a normal law cut at 3 sd and kept positive) from a hash of its two pebble
ids and the seed, so any thread count and any order of creation give the same bonds.

Its state lives in the pair history (``HISTORY``, fields ``h_bond`` ... beside the laws' values), so it is
carried across list rebuilds and checkpointed. A slot without a bond (never made, or broken) holds zeros in
every bond field, so the pair phase reads one flag for it and stores nothing of the bond; the strengths are
drawn once, when the bond is made. A bonded slot is evaluated at any gap, from the same contact kinematics
as the laws; a bonded pair whose gap grows past the skin leaves the lists and counts as broken by separation
(the bond's parameters must keep the gap at its strength well below the skin: ``check``). Breaks are counted
by cause (``counts``) and each one is recorded with its step, pebbles and position (``drain``).

Device code is deferred like the laws' (``kernels.laws.base.device``); the host side uses numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kernels.laws.base import device, ti

HISTORY = ("bond", "bfn", "bfs", "bm", "bsig", "btau")  # bonded (1/0), F_n, F_s, M, strengths (Pa)
CAUSES = ("tension", "shear", "separation")
SKIN_FRACTION = 0.25  # the elastic gap at the largest strength may be at most this part of the skin


@dataclass(frozen=True)
class BondSpec:
    """What bonds a scene makes, and when (all SI)."""

    at: float  # s: the time the bonds are made
    normal_stiffness: float  # Pa/m: k_n of the bond, per area
    shear_stiffness: float  # Pa/m
    tensile_strength: float  # Pa: mean
    shear_strength: float  # Pa: mean
    tensile_sd: float = 0.0  # Pa
    shear_sd: float = 0.0  # Pa
    radius_multiplier: float = 1.0  # lambda
    gap: float = 0.0  # m: pairs closer than this bond (touching ones always)
    thickness: float = 0.0  # m: t of a 2D bond; 0: 2 min(r_a, r_b), a square section
    seed: int = 0
    pairs: tuple[tuple[int, int], ...] | None = None  # pebble pairs to bond (None: every close pair)

    def strength_range(self) -> tuple[float, float]:
        """The largest tensile and shear strength a bond can draw."""
        return self.tensile_strength + 3 * self.tensile_sd, self.shear_strength + 3 * self.shear_sd


def check(spec: BondSpec, skin: float) -> list[tuple[str, str]]:
    """Problems of ``spec`` with neighbour lists of ``skin``: (parameter name, what is wrong)."""
    problems = []
    if spec.gap >= SKIN_FRACTION * skin:
        problems.append(("gap", f"{spec.gap:g} m must be below {SKIN_FRACTION:g} of the skin ({skin:g} m): "
                                "pairs farther apart are not in the neighbour lists"))
    sigma_max, _ = spec.strength_range()
    stretch = sigma_max / spec.normal_stiffness
    if spec.gap + stretch >= SKIN_FRACTION * skin:
        problems.append(("tensile_strength", f"a bond stretches {stretch:g} m before it breaks in tension "
                         "(its largest strength, mean + 3 sd, over normal_stiffness), which with the gap must stay "
                         f"below {SKIN_FRACTION:g} of the skin ({skin:g} m); raise normal_stiffness or lower the "
                         "tensile strength"))
    return problems


def _mix64(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser: a bijective scramble of 64-bit words."""
    with np.errstate(over="ignore"):
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _uniforms(a: np.ndarray, b: np.ndarray, seed: int, stream: int) -> np.ndarray:
    """A uniform number in (0, 1) per pair (a < b), from the ids, the seed and a stream number."""
    key = (np.asarray(a, np.uint64) << np.uint64(32)) | np.asarray(b, np.uint64)
    with np.errstate(over="ignore"):
        x = _mix64(key ^ _mix64(np.full_like(key, (seed << 8) + stream + 1, dtype=np.uint64)))
    return ((x >> np.uint64(11)).astype(np.float64) + 0.5) / float(1 << 53)


def strengths(a: np.ndarray, b: np.ndarray, spec: BondSpec) -> tuple[np.ndarray, np.ndarray]:
    """Tensile and shear strength of the bonds between pebbles a and b (either order)."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    out = []
    for mean, sd, stream in ((spec.tensile_strength, spec.tensile_sd, 0), (spec.shear_strength, spec.shear_sd, 2)):
        u1, u2 = _uniforms(lo, hi, spec.seed, stream), _uniforms(lo, hi, spec.seed, stream + 1)
        z = np.clip(np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * math.pi * u2), -3.0, 3.0)
        out.append(np.maximum(mean + sd * z, 0.01 * mean))
    return out[0], out[1]


def bond_step(spec: BondSpec | None, dt: float) -> int | None:
    """The step after which the bonds are made (None: no bonds)."""
    return None if spec is None else max(1, int(round(spec.at / dt)))


def make(engine) -> int:
    """Bond the pairs of ``engine``'s current lists that ``engine.scene.bonds`` selects; returns how many."""
    spec: BondSpec = engine.scene.bonds
    cur = int(engine.contacts.current[None])
    p = int(engine.pebble.n_pebbles[None])
    ncount = engine.contacts.ncount.to_numpy()[cur, :p]
    nlist = engine.contacts.nlist.to_numpy()[cur, :p]
    pos, rad = engine.pebbles()["position"], engine.pebble.prad.to_numpy()[:p]
    alive = engine.particles.alive.to_numpy()[engine.pebble.owner.to_numpy()[:p]] != 0
    slots = np.arange(nlist.shape[1])[None, :] < ncount[:, None]
    a, s = np.nonzero(slots)
    b = nlist[a, s]
    if spec.pairs is not None:
        wanted = {(min(i, j), max(i, j)) for i, j in spec.pairs}
        pick = np.array([(int(i), int(j)) in wanted for i, j in zip(a, b)], bool)
        missing = sorted(wanted - {(int(i), int(j)) for i, j in zip(a[pick], b[pick])})
        if missing:
            raise ValueError(f"bonds.pairs: pebbles {missing[:5]} are not neighbours at the bond time (their gap "
                             "exceeds the skin, or a pebble is not in the scene); bond pairs that touch")
    else:
        gap = np.linalg.norm(pos[a] - pos[b], axis=1) - rad[a] - rad[b]
        pick = gap <= spec.gap
    pick &= alive[a] & alive[b]
    a, s, b = a[pick], s[pick], b[pick]
    sig, tau = strengths(a, b, spec)
    for name, values in zip(HISTORY, (np.ones(len(a)), 0.0, 0.0, 0.0, sig, tau)):
        field = engine.fields[f"h_{name}"]
        full = field.to_numpy()
        full[cur, a, s] = values
        field.from_numpy(full)
    engine.bonding.bond_counts[3] = int(engine.bonding.bond_counts[3]) + len(a)
    return len(a)


def upload(engine, spec: BondSpec | None) -> None:
    """The bond parameters of a scene into ``engine``'s fields (load)."""
    if spec is not None:
        engine.bonding.bond_param[None] = (spec.normal_stiffness, spec.shear_stiffness, spec.radius_multiplier,
                                           spec.thickness)


def counts(engine) -> dict[str, int]:
    """Bonds made and broken so far, by cause."""
    c = engine.bonding.bond_counts.to_numpy()
    return {"bonds_made": int(c[3]), **{f"bonds_broken_{cause}": int(c[k]) for k, cause in enumerate(CAUSES)}}


def drain(engine) -> dict[str, np.ndarray]:
    """The breaks since the last call, sorted by (step, pebble a, pebble b): step, time, pebbles a < b,
    cause (an index into CAUSES) and where (the contact point; for a separation, the midpoint)."""
    m = min(int(engine.bonding.n_bond_events[None]), engine.bonding.bev_step.shape[0])
    steps, ab = engine.bonding.bev_step.to_numpy()[:m], engine.bonding.bev_ids.to_numpy()[:m]
    order = np.lexsort((ab[:, 1], ab[:, 0], steps))
    out = {"step": steps[order], "time": steps[order] * engine.dt, "a": ab[order, 0], "b": ab[order, 1],
           "cause": engine.bonding.bev_cause.to_numpy()[:m][order],
           "position": engine.bonding.bev_pos.to_numpy()[:m][order]}
    engine.bonding.n_bond_events[None] = 0
    return out


# ---------------------------------------------------------------------------------------- device code
@device
def geometry(r_a, r_b, radius_multiplier, thickness):
    """Bond radius and area of a pair (its second moment is I = t (2 R_b)^3 / 12 = A R_b^2 / 3)."""
    r = ti.min(r_a, r_b)
    rb = radius_multiplier * r
    t = thickness if thickness > 0.0 else 2.0 * r
    return rb, 2.0 * rb * t


@device
def force(v_n, v_t, w_rel, dt, r_a, r_b, kn, ks, radius_multiplier, thickness, fn, fs, m, sig, tau):
    """One step of a bond: its normal force, shear force and moment on a after this step's motion, and the
    cause it breaks by (-1: intact; 0 tension, 1 shear: then the forces are zero from this step on).

    The strengths are compared as forces, free of divisions: the tensile stress -F_n/A + |M| R_b/I reaches
    sigma_c where -F_n + 3 |M| / R_b reaches sigma_c A (R_b A / I = 3 / R_b), the shear stress where |F_s|
    reaches tau_c A."""
    rb, area = geometry(r_a, r_b, radius_multiplier, thickness)
    ka = kn * area * dt
    fn = fn - ka * v_n
    fs = fs - ks * area * dt * v_t
    m = m - ka * rb * rb * (1.0 / 3.0) * w_rel
    cause = -1
    if 3.0 * ti.abs(m) / rb - fn >= sig * area:
        cause = 0
    elif ti.abs(fs) >= tau * area:
        cause = 1
    if cause >= 0:
        fn = 0.0
        fs = 0.0
        m = 0.0
    return fn, fs, m, cause
