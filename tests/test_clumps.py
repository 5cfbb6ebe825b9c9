"""Multi-disk clumps (seed shapes) in the engine: rigid-body dynamics checked against conservation laws and
simple mechanics."""
import math

import numpy as np
import pytest

from engine_helpers import engine, material, wall, world
from kernels.scene import Scene
from workbench.seeds import make_template, mass_properties


def clump_scene(templates, positions, angles, mat, *, velocities=None, spins=None, segments=(), wmat=None, **kw):
    n = len(templates)
    masses, inertias, owners, offsets, radii = [], [], [], [], []
    for i, t in enumerate(templates):
        m, inertia = mass_properties(t, mat.density, "sphere")
        masses.append(m)
        inertias.append(inertia)
        owners += [i] * len(t.radii)
        offsets.append(t.offsets)
        radii.append(t.radii)
    k = len(segments)
    return Scene(
        position=np.asarray(positions, float),
        velocity=np.zeros((n, 2)) if velocities is None else np.asarray(velocities, float),
        angle=np.asarray(angles, float), angular_velocity=np.zeros(n) if spins is None else np.asarray(spins, float),
        mass=np.array(masses), inertia=np.array(inertias), material=np.zeros(n, np.int32),
        pebble_owner=np.array(owners, np.int32), pebble_offset=np.concatenate(offsets),
        pebble_radius=np.concatenate(radii), prim_kind=np.zeros(k, np.int32),
        prim_data=np.array([list(s) + [0.0] for s in segments], float).reshape(k, 5),
        prim_body=np.zeros(k, np.int32), body_motion=np.zeros((1, 10)), body_material=np.array([1], np.int32),
        body_names=["walls"], materials=[mat, wmat or wall()], **world(**kw))


def _angular_momentum(eng):
    st = eng.state()
    x, v, m = st["position"], st["velocity"], st["mass"]
    return float(np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])) + np.sum(st["inertia"] * st["angular_velocity"]))


@pytest.mark.heavy
def test_colliding_clumps_conserve_momentum_and_angular_momentum():
    wheat = make_template("wheat", 0.007, 0.0035)
    scene = clump_scene([wheat, wheat], [[-0.006, 0.001], [0.006, -0.001]], [0.3, 1.9],
                        material(friction=0.5, restitution=0.5), velocities=[[0.5, 0.0], [-0.5, 0.0]],
                        spins=[5.0, -3.0])
    eng = engine("linear")
    eng.load(scene)
    l0 = _angular_momentum(eng)
    st = eng.state()
    p0 = np.sum(st["mass"][:, None] * st["velocity"], axis=0)
    eng.step(int(0.03 / eng.dt))
    st = eng.state()
    assert eng.state()["peak_force"].max() > 0  # they did collide
    assert np.allclose(np.sum(st["mass"][:, None] * st["velocity"], axis=0), p0, atol=1e-15)
    assert _angular_momentum(eng) == pytest.approx(l0, rel=1e-9, abs=1e-15)


def test_free_clump_spins_steadily_and_pebbles_follow():
    rice = make_template("rice", 0.008, 0.003)
    scene = clump_scene([rice], [[0.0, 0.0]], [0.0], material(), spins=[10.0])
    eng = engine("linear")
    eng.load(scene)
    eng.step(1000)
    st = eng.state()
    assert st["angular_velocity"][0] == 10.0
    theta = st["angle"][0]
    c, s = math.cos(theta), math.sin(theta)
    expected = np.column_stack([c * rice.offsets[:, 0] - s * rice.offsets[:, 1],
                                s * rice.offsets[:, 0] + c * rice.offsets[:, 1]])
    assert np.allclose(eng.pebbles()["position"], expected, atol=1e-12)


def test_elongated_clump_lies_flat():
    wheat = make_template("wheat", 0.008, 0.003)
    floor = [(-0.2, 0.0, 0.2, 0.0)]
    kw = dict(friction=0.5, restitution=0.3)
    scene = clump_scene([wheat], [[0.0, 0.006]], [math.radians(70.0)], material(**kw), segments=floor,
                        wmat=wall(**kw), gravity=(0.0, -9.81))
    eng = engine("linear")
    eng.load(scene)
    eng.step(int(1.0 / eng.dt))
    st = eng.state()
    lean = abs(math.remainder(st["angle"][0], math.pi))
    assert lean < math.radians(3.0)  # long axis horizontal: resting on its side, not its tip
    assert abs(st["angular_velocity"][0]) < 1e-2
    assert st["position"][0, 1] < 0.0025  # the centroid sits low


def test_ellipse_clump_rolls_down_incline_slower_than_a_disk():
    theta = math.radians(15.0)
    d = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    incline = [(*(-0.5 * d), *(0.5 * d))]
    kw = dict(friction=0.6, restitution=0.3, density=1200.0)
    soy = make_template("soybean", 0.008, 0.006)
    mat = material(**kw)
    m_soy, _ = mass_properties(soy, mat.density, "sphere")
    r_disk = (m_soy / (4.0 / 3.0 * math.pi * mat.density)) ** (1.0 / 3.0)  # disk of equal mass
    disk = make_template("disk", 2 * r_disk)
    travelled = []
    for t, h in ((soy, 0.003), (disk, r_disk)):
        scene = clump_scene([t], [n * (h + 1e-4)], [0.0], mat, segments=incline, wmat=wall(**kw),
                            gravity=(0.0, -9.81))
        eng = engine("linear")
        eng.load(scene)
        eng.step(int(0.4 / eng.dt))
        travelled.append(float(-(eng.state()["position"][0]).dot(d)))
    assert travelled[1] > 0.05  # the disk rolled well down
    assert travelled[0] < 0.8 * travelled[1]
