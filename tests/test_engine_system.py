"""Many-body checks: energy and momentum, moving walls, neighbour grid vs brute force, neighbour capacity,
vertex contacts, the domain and the release line (checkpoints and steppers: test_engine_runs.py)."""
import math
import time

import numpy as np
import pytest

from engine_helpers import engine, hex_gas, material, wall, world
from kernels import CapacityError, disk_scene
from kernels.engine import StepOptions, primitive_adjacency
from kernels.scene import ARC


def _energy(eng, k_pp, k_wall, box):
    st = eng.state()
    ke = 0.5 * np.sum(st["mass"] * np.sum(st["velocity"] ** 2, axis=1)) + 0.5 * np.sum(
        st["inertia"] * st["angular_velocity"] ** 2)
    x, r = st["position"], st["radius"]
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    ov = np.triu(np.maximum(r[:, None] + r[None, :] - d, 0.0), 1)
    pe = 0.5 * k_pp * np.sum(ov**2)
    for lo, hi, axis in ((box[0], box[2], 0), (box[1], box[3], 1)):
        low_side, high_side = np.maximum(r - (x[:, axis] - lo), 0), np.maximum(r - (hi - x[:, axis]), 0)
        pe += 0.5 * k_wall * np.sum(low_side ** 2 + high_side ** 2)
    return ke + pe


def test_elastic_gas_in_box_conserves_energy():
    eng = engine("linear")
    rng = np.random.default_rng(3)
    pos, rad, vel = hex_gas(8, 0.02, 0.005, rng, 0.3)
    L = 0.1
    box = (-L, -L, L, L)
    segs = [(-L, -L, L, -L), (L, -L, L, L), (L, L, -L, L), (-L, L, -L, -L)]
    el = dict(restitution=1.0, friction=0.0)
    scene = disk_scene(pos, rad, material(**el), velocities=vel, segments=segs, wall_material=wall(**el), **world())
    eng.load(scene, StepOptions(dt_fraction=0.004))  # 1/250 of t_c: the force kink at first touch is
    energies = []                                     # the only non-symplectic error left
    for _ in range(100):
        eng.step(100)
        energies.append(_energy(eng, 0.5e4, 1e4, box))
    energies = np.array(energies)
    drift = abs(energies[-10:].mean() - energies[:10].mean()) / energies[:10].mean()
    assert drift < 1e-6, drift
    assert eng.counters()["alive"] == len(pos)


def test_momentum_conserved_without_walls():
    eng = engine("linear")
    rng = np.random.default_rng(5)
    pos, rad, vel = hex_gas(10, 0.0098, 0.005, rng, 0.5)  # dense: many contacts from the start
    scene = disk_scene(pos, rad, material(friction=0.4, restitution=0.6), velocities=vel, **world())
    eng.load(scene)
    st = eng.state()
    p0 = np.sum(st["mass"][:, None] * st["velocity"], axis=0)
    eng.step(2000)
    st = eng.state()
    p1 = np.sum(st["mass"][:, None] * st["velocity"], axis=0)
    scale = np.sum(st["mass"]) * 0.5
    assert np.all(np.abs(p1 - p0) < 1e-13 * scale)


def test_rotating_drum_carries_disk_until_friction_limits():
    """A non-rotating disk in a slowly turning drum moves with the wall, then sits where tan(phi) = mu."""
    R, r, mu, omega = 0.1, 0.005, 0.3, 0.5
    motion = np.array([0.0, 0.0, omega, 0.0, 0, 0, 0, 0, 0, 0])
    kw = dict(friction=mu, restitution=0.3)
    scene = disk_scene([[0.0, -R + r * 0.999]], r, material(**kw), arcs=[(0.0, 0.0, R, 0.0, 2 * math.pi)],
                       wall_material=wall(**kw), motion=motion, **world(gravity=(0.0, -9.81)))
    scene.inertia[:] = 1e30  # translation only, so the disk cannot roll
    eng = engine("linear")
    eng.load(scene)
    eng.step(int(0.05 / eng.dt))
    v = eng.state()["velocity"][0]
    assert np.linalg.norm(v) == pytest.approx(omega * R, rel=0.02)  # translating: moves with the wall surface
    # it sticks until the slope angle reaches atan(mu), then slips (and stick-slips around that angle)
    for _ in range(2000):
        eng.step(int(0.0005 / eng.dt))
        if np.linalg.norm(eng.state()["velocity"][0]) < 0.999 * omega * R:
            break
    x = eng.state()["position"][0]
    phi = math.atan2(x[0], -x[1])
    assert phi == pytest.approx(math.atan(mu), rel=0.02)
    loads = eng.loads()
    assert loads["angular_impulse"][0] < 0  # the drive must push against the friction


def test_neighbour_grid_equals_brute_force_polydisperse():
    eng = engine("linear")
    rng = np.random.default_rng(11)
    for trial in range(3):
        n = 700
        rad = rng.uniform(0.001, 0.004, n)  # 1:4
        pos = rng.uniform(-0.08, 0.08, (n, 2))
        scene = disk_scene(pos, rad, material(), **world(domain=(-0.1, -0.1, 0.1, 0.1)))
        eng.load(scene, StepOptions(skin=0.0005 * (trial + 1)))
        eng.step(1)
        skin = 0.0005 * (trial + 1)
        x = eng.state()["position"]
        d = np.linalg.norm(x[:, None] - x[None, :], axis=2)
        reach = rad[:, None] + rad[None, :] + skin
        brute = {(i, j) for i, j in zip(*np.nonzero(np.triu(d < reach, 1)))}
        # the list is built from the positions at the rebuild of step 1, identical to x up to the tiny move
        assert eng.neighbor_pairs() == brute


def test_neighbour_slot_overflow_names_capacity():
    eng = engine("linear")  # 24 slots per pebble
    ring = [[0.0108 * math.cos(a), 0.0108 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 40, endpoint=False)]
    pos = np.array([[0.0, 0.0]] + ring)
    rad = np.array([0.01] + [0.0008] * 40)
    eng.load(disk_scene(pos, rad, material(), **world()))
    with pytest.raises(CapacityError, match="neighbors") as info:
        eng.step(1)
    assert info.value.capacity == "neighbors"


def _brute_force_adjacency(kind, data, body, tol):
    """The definition, pair by pair: per end the lowest other primitive of the body (no full circle) with
    an end closer than tol."""
    k = len(kind)
    ends = np.zeros((k, 2, 2))
    for i in range(k):
        d = data[i]
        if kind[i] == ARC:
            ends[i, 0] = d[0] + d[2] * math.cos(d[3]), d[1] + d[2] * math.sin(d[3])
            ends[i, 1] = d[0] + d[2] * math.cos(d[3] + d[4]), d[1] + d[2] * math.sin(d[3] + d[4])
        else:
            ends[i, 0], ends[i, 1] = d[0:2], d[2:4]
    full = (kind == ARC) & (data[:, 4] >= 2 * math.pi - 1e-12)
    adj = -np.ones((k, 2), dtype=np.int32)
    for i in range(k):
        for e in range(2):
            for j in range(k):
                if j != i and not full[i] and not full[j] and body[j] == body[i] \
                        and np.min(np.linalg.norm(ends[j] - ends[i, e], axis=1)) < tol:
                    adj[i, e] = j
                    break
    return adj


@pytest.mark.parametrize("seed", range(40))
def test_primitive_adjacency_matches_brute_force(seed):
    """Ends on a coarse lattice, so many meet (several at one point, across bodies, at arc ends)."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(0, 40))
    kind = rng.integers(0, 2, k).astype(np.int32)
    data = np.zeros((k, 5))
    data[:, :4] = rng.integers(-2, 3, (k, 4)) * 0.01
    arc = kind == ARC
    data[arc, 2] = 0.01 * rng.integers(1, 3, int(arc.sum()))
    data[arc, 3] = rng.choice([0.0, math.pi / 2, math.pi, -math.pi / 2], int(arc.sum()))
    data[arc, 4] = rng.choice([math.pi / 2, math.pi, 2 * math.pi], int(arc.sum()))
    body = rng.integers(0, 3, k).astype(np.int32)
    data[:, :4] += rng.normal(0.0, 1e-12, (k, 4)) * (rng.random((k, 1)) < 0.3)  # some ends just apart
    tol = 1e-11
    assert np.array_equal(primitive_adjacency(kind, data, body, tol), _brute_force_adjacency(kind, data, body, tol))


def test_primitive_adjacency_of_a_long_polyline_is_fast():
    """20k joined segments (a finely drawn outline): seconds, not the minutes of comparing every pair."""
    n = 20000
    angle = np.linspace(0.0, 2 * math.pi, n + 1)
    pts = np.column_stack([0.05 * np.cos(angle), 0.05 * np.sin(angle)])
    data = np.column_stack([pts[:-1], pts[1:], np.zeros(n)])
    started = time.perf_counter()
    adj = primitive_adjacency(np.zeros(n, np.int32), data, np.zeros(n, np.int32), 5e-11)
    assert time.perf_counter() - started < 20.0
    assert np.array_equal(adj[1:-1], np.column_stack([np.arange(n - 2), np.arange(2, n)]))
    assert list(adj[0]) == [n - 1, 1] and list(adj[-1]) == [n - 2, 0]


def test_vertex_of_a_polyline_gives_one_contact():
    """A disk resting on the joint of two collinear segments, or on a convex corner, feels one contact."""
    r = 0.005
    for segs in ([(-0.1, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1, 0.0)], [(-0.1, -0.1, 0.0, 0.0), (0.0, 0.0, 0.1, -0.1)]):
        scene = disk_scene([[0.0, r * 0.99]], r, material(restitution=0.3), segments=segs,
                           wall_material=wall(restitution=0.3), **world())
        eng = engine("linear")
        eng.load(scene)
        eng.step(1)
        f = eng.state()["peak_force"][0]
        assert f == pytest.approx(1e4 * 0.01 * r, rel=0.02)  # one spring k * overlap, not two


def test_disk_rolls_smoothly_over_polyline_joints():
    """Rolling across the joints of a straight polyline keeps a constant speed (no snag)."""
    r = 0.005
    segs = [(x, 0.0, x + 0.01, 0.0) for x in np.arange(-0.2, 0.2, 0.01)]
    kw = dict(restitution=0.3, friction=0.5)
    scene = disk_scene([[-0.1, r * 0.9995]], r, material(**kw), velocities=[[0.3, 0.0]],
                       angular_velocities=[-0.3 / r], segments=segs, wall_material=wall(**kw),
                       **world(gravity=(0.0, -9.81)))
    eng = engine("linear")
    eng.load(scene)
    speeds = []
    for _ in range(40):
        eng.step(int(0.01 / eng.dt))
        speeds.append(eng.state()["velocity"][0, 0])
    assert np.ptp(speeds[5:]) < 0.003 * 0.3


def test_particles_leaving_domain_are_counted_and_release_line_records():
    scene = disk_scene([[0.0, 0.05], [0.02, 0.05]], 0.004, material(), **world(
        gravity=(0.0, -9.81), domain=(-0.1, -0.1, 0.1, 0.1), release_line=(0.0, -0.05, 0.05)))
    eng = engine("linear")
    eng.load(scene)
    eng.step(int(0.3 / eng.dt))
    ev = eng.drain_events()
    assert list(ev["id"]) == [0, 1] and np.all(np.diff(ev["time"]) >= 0)
    assert ev["time"][0] == pytest.approx(math.sqrt(2 * 0.05 / 9.81), abs=2 * eng.dt)
    eng.step(int(0.2 / eng.dt))
    assert eng.counters()["removed"] == 2 and eng.counters()["alive"] == 0


@pytest.mark.heavy
def test_a_disk_that_leaves_the_domain_pushes_nothing_afterwards():
    """Disk 1 leaves the domain while it still overlaps disk 0: from that step on disk 0 must feel nothing
    (the removal rebuilds the lists in its own step; the contact loops test no alive flag)."""
    scene = disk_scene([[0.0, 0.0], [0.0098, 0.0]], 0.005, material(), velocities=[[0.0, 0.0], [2.0, 0.0]],
                       **world(domain=(-0.1, -0.1, 0.0099, 0.1)))
    eng = engine("linear", "spring")
    eng.load(scene)
    for _ in range(400):
        eng.step(5)
        st = eng.state()
        if not st["alive"][1]:
            break
    assert not st["alive"][1] and eng.counters()["removed"] == 1
    gap = np.linalg.norm(st["position"][1] - st["position"][0])
    assert gap < 0.01  # still overlapping where it left
    v0 = st["velocity"][0].copy()
    assert v0[0] != 0.0  # it felt the contact while both were in (pulled, here: the dashpot of a fast parting)
    eng.step(200)
    assert np.array_equal(eng.state()["velocity"][0], v0)


def test_a_seed_bouncing_across_the_release_line_is_released_once():
    # the floor lies just below the line, so the lively disk crosses it downwards on every bounce
    el = dict(restitution=0.9, friction=0.0)
    scene = disk_scene([[0.0, 0.05]], 0.004, material(**el), segments=[(-0.1, -0.006, 0.1, -0.006)],
                       wall_material=wall(**el), **world(gravity=(0.0, -9.81), domain=(-0.1, -0.1, 0.1, 0.1),
                                                         release_line=(0.0, -0.05, 0.05)))
    eng = engine("linear")
    eng.load(scene)
    heights = []
    for _ in range(300):
        eng.step(int(0.002 / eng.dt))
        heights.append(eng.state()["position"][0, 1])
    heights = np.asarray(heights)
    downward = np.count_nonzero((heights[:-1] > 0.0) & (heights[1:] <= 0.0))
    assert downward >= 2  # it did bounce back over the line
    ev = eng.drain_events()
    assert list(ev["id"]) == [0]
    assert ev["time"][0] == pytest.approx(math.sqrt(2 * 0.05 / 9.81), abs=2 * eng.dt)
