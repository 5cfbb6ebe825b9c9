"""Parallel bonds (kernels/bonds.py, kernels/bond_forces.py): the bond beam against beam theory, breakage at
strength, strength draws, a bonded bar's modulus, separation, and the engine's checks."""
import math

import numpy as np
import pytest

from engine_helpers import SMALL, material, world
from kernels import EngineConfig, disk_scene
from kernels.bonds import BondSpec, check, strengths
from kernels.engine import StepOptions

R = 0.002  # m, every disk here
KN = 1e9  # Pa/m
_KERNEL = []


def _kernel():
    """One Taichi kernel taking a bond through prescribed relative velocities, step by step (compiled once)."""
    if not _KERNEL:
        import taichi as ti

        from kernels import bonds
        from kernels.laws import compile_devices
        from kernels.runtime import ensure_init

        ensure_init()
        compile_devices([bonds])

        @ti.kernel
        def run(motion: ti.types.ndarray(), out: ti.types.ndarray(), dt: float, kn: float, ks: float, lam: float,
                thick: float, sig: float, tau: float):
            for _ in range(1):
                fn, fs, m = 0.0, 0.0, 0.0
                intact = 1
                for i in range(motion.shape[0]):
                    cause = -2
                    if intact:
                        fn, fs, m, cause = bonds.force(motion[i, 0], motion[i, 1], motion[i, 2], dt, R, R, kn, ks,
                                                       lam, thick, fn, fs, m, sig, tau)
                        if cause >= 0:
                            intact = 0
                    out[i, 0] = fn
                    out[i, 1] = fs
                    out[i, 2] = m
                    out[i, 3] = cause

        _KERNEL.append(run)
    return _KERNEL[0]


def _drive(motion, dt=1e-6, kn=KN, ks=KN / 3, lam=1.0, thick=0.0, sig=1e30, tau=1e30):
    """Bond forces after each step of relative motion ``motion`` rows (v_n, v_t, w_rel)."""
    motion = np.asarray(motion, float).reshape(-1, 3)
    out = np.zeros((len(motion), 4))
    _kernel()(motion, out, dt, kn, ks, lam, thick, sig, tau)
    return out


def _section(lam=1.0, thick=0.0):
    rb = lam * R
    t = thick or 2 * R
    return rb, 2 * rb * t, t * (2 * rb) ** 3 / 12


@pytest.mark.parametrize("lam,thick", [(1.0, 0.0), (0.5, 0.01)])
def test_tension_shear_and_bending_follow_beam_theory(lam, thick):
    rb, area, inertia = _section(lam, thick)
    steps, dt = 100, 1e-6
    du, us, dtheta = 2e-7, 1e-7, 1e-4  # total opening, shear slip and relative rotation
    motion = np.tile([du / (steps * dt), us / (steps * dt), dtheta / (steps * dt)], (steps, 1))
    out = _drive(motion, dt=dt, lam=lam, thick=thick)
    assert out[-1, 0] == pytest.approx(-KN * area * du, rel=1e-9)  # F = k_n A du (tension: negative F_n)
    assert out[-1, 1] == pytest.approx(-KN / 3 * area * us, rel=1e-9)  # F_s = k_s A u_s against the slip
    assert out[-1, 2] == pytest.approx(-KN * inertia * dtheta, rel=1e-9)  # M = k_n I dtheta
    assert np.all(out[:, 3] == -1)
    back = _drive(np.vstack([motion, -motion]), dt=dt, lam=lam, thick=thick)  # elastic: back to zero
    assert np.allclose(back[-1, :3], 0.0, atol=1e-12 * KN * area * du)


def test_a_bond_breaks_at_the_step_its_stress_reaches_the_strength():
    rb, area, inertia = _section()
    sig, dt, v = 4e4, 1e-6, 1e-3  # each step opens 1 nm: sigma grows by k_n * 1e-9 = 1 Pa
    out = _drive(np.tile([v, 0.0, 0.0], (50000, 1)), dt=dt, sig=sig)
    k = int(np.argmax(out[:, 3] >= 0))
    assert out[k, 3] == 0 and np.all(out[:k, 3] == -1)  # tension, once
    stress_before = -out[k - 1, 0] / area
    assert stress_before < sig <= stress_before + KN * v * dt * (1 + 1e-9)
    assert np.all(out[k:, :3] == 0.0)  # irreversible: nothing after
    # bending adds |M| R_b / I to the tension: a rotating bond breaks in tension too, sooner
    bent = _drive(np.tile([v, 0.0, 0.5], (50000, 1)), dt=dt, sig=sig)
    kb = int(np.argmax(bent[:, 3] >= 0))
    assert bent[kb, 3] == 0 and kb < k
    before = -bent[kb - 1, 0] / area + abs(bent[kb - 1, 2]) * rb / inertia
    assert before < sig
    # shear: |F_s|/A reaches tau
    sheared = _drive(np.tile([0.0, v, 0.0], (50000, 1)), dt=dt, tau=1e4)
    ks_ = int(np.argmax(sheared[:, 3] >= 0))
    before = abs(sheared[ks_ - 1, 1]) / area
    assert sheared[ks_, 3] == 1 and before < 1e4 <= before + KN / 3 * v * dt * (1 + 1e-9)


def test_strengths_are_drawn_from_the_pair_and_the_seed_only():
    spec = BondSpec(at=0.1, normal_stiffness=KN, shear_stiffness=KN, tensile_strength=1e4, tensile_sd=2e3,
                    shear_strength=2e4, shear_sd=0.0, seed=3)
    rng = np.random.default_rng(0)
    a = rng.integers(0, 100000, 20000)
    b = a + rng.integers(1, 50, 20000)
    sig, tau = strengths(a, b, spec)
    sig2, _ = strengths(b[::-1], a[::-1], spec)  # either order, any order of the pairs
    assert np.array_equal(sig, sig2[::-1])
    assert np.all(tau == 2e4)
    assert sig.mean() == pytest.approx(1e4, rel=0.01) and sig.std() == pytest.approx(2e3, rel=0.03)
    assert sig.max() <= 1e4 + 3 * 2e3 and sig.min() >= 1e4 - 3 * 2e3
    other, _ = strengths(a, b, BondSpec(**{**spec.__dict__, "seed": 4}))
    assert not np.array_equal(sig, other)


def _pair_scene(gap, v=(0.0, 0.0), w=(0.0, 0.0)):
    mat = material(density=2000.0, stiffness=1e4, restitution=0.5, friction=0.5)
    return disk_scene([[-(R + gap / 2), 0.0], [R + gap / 2, 0.0]], R, mat,
                      velocities=[[-v[0], -v[1]], [v[0], v[1]]], angular_velocities=list(w), **world())


def _bond_engine():
    from kernels.engine import shared_engine

    return shared_engine(EngineConfig(bonds=True, serial=True, **SMALL))


def _spec(**kw):
    base = dict(at=2e-6, normal_stiffness=KN, shear_stiffness=KN / 3, tensile_strength=1e5, shear_strength=1e5,
                gap=3e-5)
    base.update(kw)
    return BondSpec(**base)


def _period(signal, dt):
    y = signal - signal.mean()
    crossings = np.nonzero(np.diff(np.sign(y)) != 0)[0]
    return 2 * dt * np.mean(np.diff(crossings))


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_bonded_pair_vibrates_at_the_beam_frequencies():
    """Two disks 20 um apart (their contact never closes), bonded: axial mode sqrt(k_n A / m*), bending mode
    sqrt(2 k_n I / I_disk) for equal disks spinning opposite ways."""
    eng = _bond_engine()
    rb, area, inertia = _section()
    m = 4 / 3 * math.pi * R**3 * 2000.0
    for v, w, expected, signal in (
            ((1e-3, 0.0), (0.0, 0.0), 2 * math.pi / math.sqrt(KN * area / (m / 2)), "x"),
            ((0.0, 0.0), (0.2, -0.2), 2 * math.pi / math.sqrt(2 * KN * inertia / (0.4 * m * R**2)), "theta")):
        scene = _pair_scene(2e-5, v, w)
        scene.bonds = _spec()
        eng.load(scene, StepOptions(dt_fraction=0.01))
        samples = []
        for _ in range(600):
            eng.step(2)
            st = eng.state()
            samples.append(st["position"][1, 0] - st["position"][0, 0] if signal == "x" else
                           st["angle"][0] - st["angle"][1])
        assert eng.counters()["bonds_made"] == 1
        assert _period(np.array(samples[5:]), 2 * eng.dt) == pytest.approx(expected, rel=0.01)


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_bonded_bar_has_the_modulus_of_its_bond_stiffness():
    """A free chain of 20 disks, bonded with a 20 um gap, set ringing in its first axial mode: E from the
    period (a free-free bar: T = 2 L / c, c = sqrt(E/rho)) equals k_n times the disk spacing."""
    n, gap = 20, 2e-5
    spacing = 2 * R + gap
    x = (np.arange(n) - (n - 1) / 2) * spacing
    mode = np.cos(math.pi * (x / (n * spacing) + 0.5))  # first free-free mode, antisymmetric
    mat = material(density=2000.0, stiffness=1e4, restitution=0.5, friction=0.5)
    scene = disk_scene(np.column_stack([x, np.zeros(n)]), R, mat,
                       velocities=np.column_stack([2e-4 * mode, np.zeros(n)]), **world())
    scene.bonds = _spec()
    eng = _bond_engine()
    eng.load(scene, StepOptions(dt_fraction=0.01))
    lengths = []
    for _ in range(1500):
        eng.step(4)
        st = eng.state()
        lengths.append(st["position"][-1, 0] - st["position"][0, 0])
    assert eng.counters()["bonds_made"] == n - 1
    period = _period(np.array(lengths[10:]), 4 * eng.dt)
    m = 4 / 3 * math.pi * R**3 * 2000.0
    _, area, _ = _section()
    rho = m / (spacing * area)  # the bar's density: one disk per spacing over the bond's section
    modulus = rho * (2 * n * spacing / period) ** 2
    assert modulus == pytest.approx(KN * spacing, rel=0.05)


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_bond_breaks_in_tension_or_by_its_pair_leaving_the_lists():
    from kernels.bonds import drain

    eng = _bond_engine()
    scene = _pair_scene(1e-5, v=(2.0, 0.0))  # kinetic energy 3x what the bond stores at its strength
    scene.bonds = _spec()
    eng.load(scene, StepOptions(dt_fraction=0.01))
    eng.step(400)
    counts = eng.counters()
    assert counts["bonds_made"] == 1 and counts["bonds_broken_tension"] == 1
    events = drain(eng)
    assert list(events["cause"]) == [0] and events["step"][0] > eng.bond_step
    assert abs(events["position"][0, 0]) < 1e-5 and eng.counters()["bonds_broken_separation"] == 0
    # a bonded disk that leaves the domain leaves the lists: its bond is broken by separation
    scene = _pair_scene(1e-5, v=(1e-3, 0.0))
    scene.domain = (-0.5, -0.5, R + 0.5e-5 + 1e-8, 0.5)
    scene.bonds = _spec()
    eng.load(scene, StepOptions(dt_fraction=0.01))
    eng.step(400)
    counts = eng.counters()
    assert counts["removed"] == 1 and counts["bonds_made"] == 1 and counts["bonds_broken_separation"] == 1
    events = drain(eng)
    assert list(events["cause"]) == [2] and (events["a"][0], events["b"][0]) == (0, 1)


def test_bond_parameters_that_would_stretch_past_the_skin_are_refused():
    assert check(_spec(), 1.2e-3) == []
    problems = dict(check(_spec(tensile_strength=1e6), 1.2e-3))
    assert "tensile_strength" in problems and "skin" in problems["tensile_strength"]
    assert "gap" in dict(check(_spec(gap=5e-4), 1.2e-3))
    eng = _bond_engine()
    scene = _pair_scene(1e-5)
    scene.bonds = _spec(tensile_strength=1e6)
    with pytest.raises(ValueError, match="tensile_strength"):
        eng.load(scene)


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_scene_may_name_the_pairs_to_bond():
    mat = material(density=2000.0, stiffness=1e4, restitution=0.5, friction=0.5)
    scene = disk_scene([[-2 * R, 0.0], [0.0, 0.0], [2 * R, 0.0]], R, mat, **world())
    eng = _bond_engine()
    for pairs, made in ((None, 2), (((2, 1),), 1)):
        scene.bonds = _spec(pairs=pairs)
        eng.load(scene, StepOptions(dt_fraction=0.01))
        eng.step(5)
        assert eng.counters()["bonds_made"] == made
        h = eng.contacts.h_bond.to_numpy()[int(eng.contacts.current[None])]
        assert int(h.sum()) == made and (pairs is None or h[1, 0] == 1.0)
    scene.bonds = _spec(pairs=((0, 2),))  # 2R apart: beyond the skin, not neighbours
    eng.load(scene, StepOptions(dt_fraction=0.01))
    with pytest.raises(ValueError, match=r"bonds.pairs: pebbles \[\(0, 2\)\] are not neighbours"):
        eng.step(5)
