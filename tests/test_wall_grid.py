"""The wall-candidate search through per-body grids of primitives (kernels/wall_grid.py, kernels/wall_search.py):
it finds exactly the primitives that testing every primitive finds, in the same order, so runs stay bit for bit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from engine_helpers import material, wall
from kernels import EngineConfig, disk_scene, wall_grid
from kernels.scene import ARC, SEGMENT


def distances(kind, data, p):
    """Distance of point p to each primitive (segments, counter-clockwise or clockwise arcs, full circles)."""
    a, b = data[:, 0:2], data[:, 2:4]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    seg = np.linalg.norm(p - (a + t[:, None] * ab), axis=1)
    c, r = data[:, 0:2], data[:, 2]
    start = np.where(data[:, 4] < 0, data[:, 3] + data[:, 4], data[:, 3])
    sweep = np.abs(data[:, 4])
    u = p - c
    rel = np.mod(np.arctan2(u[:, 1], u[:, 0]) - start, 2 * math.pi)
    on = (sweep >= 2 * math.pi - 1e-12) | (rel <= sweep)
    ends = [c + r[:, None] * np.column_stack([np.cos(e), np.sin(e)]) for e in (start, start + sweep)]
    arc = np.where(on, np.abs(np.linalg.norm(u, axis=1) - r),
                   np.minimum(*(np.linalg.norm(p - e, axis=1) for e in ends)))
    return np.where(np.asarray(kind) == SEGMENT, seg, arc)


def candidates(grid, b, p, reach):
    """The ids in the cells of body b's grid that the kernel visits for a pebble at p (body frame)."""
    nx, ny, first = grid["dims"][b]
    h, o = grid["h"][b], grid["origin"][b]
    ext = reach + wall_grid.MARGIN * h
    lo, hi = (p - ext - o) / h, (p + ext - o) / h
    if nx == 0 or hi[0] < 0 or hi[1] < 0 or lo[0] >= nx or lo[1] >= ny:
        return set()
    i0 = np.floor(np.maximum(lo, 0)).astype(int)
    i1 = np.floor(np.minimum(hi, [nx - 1, ny - 1])).astype(int)
    assert np.all(i1 - i0 <= 2), "a reach box spans more than the 3 x 3 cells the kernel merges"
    found = set()
    for iy in range(i0[1], i1[1] + 1):
        for ix in range(i0[0], i1[0] + 1):
            c = first + iy * nx + ix
            ids = grid["ids"][grid["start"][c]:grid["start"][c] + grid["count"][c]]
            assert np.all(np.diff(ids) > 0), "a cell's ids must ascend"
            found |= set(ids.tolist())
    return found


def random_primitives(rng, k, size=0.01):
    kind = rng.integers(0, 2, k)
    a = rng.uniform(-0.1, 0.1, (k, 2))
    length, angle = rng.exponential(size, k), rng.uniform(0, 2 * math.pi, k)
    data = np.zeros((k, 5))
    data[:, 0:2] = a
    data[:, 2] = np.where(kind == SEGMENT, a[:, 0] + length * np.cos(angle), rng.exponential(size, k))
    data[:, 3] = np.where(kind == SEGMENT, a[:, 1] + length * np.sin(angle), angle)
    data[:, 4] = np.where(kind == SEGMENT, 0.0, rng.uniform(-7.0, 7.0, k))  # clockwise, partial and full arcs
    data[:4, 0:3] = [[0.0, 0.0, 0.15], [0.01, 0.0, 0.002], [0.0, 0.0, 0.0], [0.02, 0.01, 0.0]]
    kind[:2], kind[2:4] = ARC, SEGMENT  # a large and a small circle, a point segment and a long segment
    data[:2, 3:5] = [[0.3, 2 * math.pi], [0.0, 2 * math.pi]]
    data[3, 2:4] = [-0.12, 0.09]
    return kind, data


@pytest.mark.parametrize("seed", [1, 2])
def test_the_cells_near_a_pebble_hold_every_primitive_within_its_reach(seed):
    rng = np.random.default_rng(seed)
    k, bodies, reach = 400, 3, 0.004
    kind, data = random_primitives(rng, k)
    body = rng.integers(0, bodies, k)
    grid = wall_grid.build(kind, data, body, bodies, reach, wall_grid.cells_for(k, bodies), wall_grid.entries_for(k))
    assert len(grid["ids"]) <= wall_grid.entries_for(k) and len(grid["start"]) <= wall_grid.cells_for(k, bodies)
    near = 0
    for p in rng.uniform(-0.17, 0.17, (400, 2)):
        within = distances(kind, data, p) < reach
        for b in range(bodies):
            want = set(np.flatnonzero(within & (body == b)).tolist())
            got = candidates(grid, b, p, reach)
            assert want <= got, f"point {p}, body {b}: primitives {want - got} missed"
            assert all(body[i] == b for i in got)
            near += len(want)
    assert near > 100  # the points were near many primitives


def test_a_body_grid_coarsens_until_it_fits_its_share():
    # a long thin ring of many tiny segments and one huge segment: fine cells would need far more entries
    n = 2000
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    pts = 0.2 * np.column_stack([np.cos(t), np.sin(t)])
    data = np.zeros((n + 1, 5))
    data[:n, 0:2], data[:n, 2:4] = pts, np.roll(pts, -1, axis=0)
    data[n, 0:4] = [-1.0, -1.0, 1.0, 1.0]
    kind, body = np.zeros(n + 1, int), np.zeros(n + 1, int)
    reach = 1e-4
    grid = wall_grid.build(kind, data, body, 1, reach, wall_grid.cells_for(n + 1, 1), wall_grid.entries_for(n + 1))
    nx, ny, _first = grid["dims"][0]
    assert grid["h"][0] > wall_grid.smallest_cell(reach)  # coarsened
    assert nx * ny <= 4 * (n + 1) + 1 and len(grid["ids"]) <= 8 * (n + 1)
    rng = np.random.default_rng(3)
    near = 0
    for p in np.concatenate([pts[rng.integers(0, n, 300)] * (1 + rng.uniform(-1e-3, 1e-3, (300, 1))),
                             rng.uniform(-1.0, 1.0, (100, 2))]):
        want = set(np.flatnonzero(distances(kind, data, p) < reach).tolist())
        assert want <= candidates(grid, 0, p, reach)
        near += len(want)
    assert near > 300
    with pytest.raises(ValueError, match="wall grids need more"):
        wall_grid.build(kind, data, body, 1, 1e-4, 10, 10)


def wheel_scene(slots_scene=False):
    """Disks falling into a fixed box with a funnel of short segments onto a turning, shaking wheel of short
    segments and arcs (two moving bodies' worth of small primitives, their ids interleaved)."""
    rng = np.random.default_rng(11)
    kinds, data, owner = [], [], []
    m = 240
    th = np.linspace(0, 2 * math.pi, m + 1)
    r = 0.03 * (1 + 0.06 * np.sin(12 * th))
    rim = np.column_stack([r * np.cos(th), r * np.sin(th)])
    for i in range(m):
        kinds.append(SEGMENT)
        data.append([*rim[i], *rim[i + 1], 0.0])
        owner.append(1)
        if i % 6 == 0:  # cell bumps: arcs on the rim, both turning senses
            kinds.append(ARC)
            data.append([*rim[i], 0.003, th[i], math.pi if i % 12 else -math.pi])
            owner.append(1)
    kinds.append(ARC)
    data.append([0.0, 0.0, 0.006, 0.0, 2 * math.pi])  # the hub, a full circle
    owner.append(1)
    box = [(-0.08, -0.06, 0.08, -0.06), (-0.08, -0.06, -0.08, 0.12), (0.08, -0.06, 0.08, 0.12)]
    funnel = np.linspace(-0.08, -0.012, 60)
    for x0, x1 in zip(funnel[:-1], funnel[1:]):
        box += [(x0, 0.06 - 0.5 * (x0 + 0.08), x1, 0.06 - 0.5 * (x1 + 0.08))]
        box += [(-x0, 0.06 - 0.5 * (x0 + 0.08), -x1, 0.06 - 0.5 * (x1 + 0.08))]
    for j, s in enumerate(box):  # the fixed body's primitives between the wheel's
        at = min(len(kinds), 4 * j)
        kinds.insert(at, SEGMENT)
        data.insert(at, [*s, 0.0])
        owner.insert(at, 0)
    ring = rng.uniform(0, 2 * math.pi, 100)  # seeds around the rim and along the funnel, near the walls
    along = rng.uniform(-0.075, -0.015, 60) * rng.choice([-1.0, 1.0], 60)
    pos = np.concatenate([0.0375 * np.column_stack([np.cos(ring), np.sin(ring)]),
                          np.column_stack([along, 0.063 - 0.5 * (0.08 - np.abs(along))])])
    scene = disk_scene(pos, rng.uniform(0.0015, 0.002, 160), material(friction=0.3),
                       wall_material=wall(friction=0.3), segments=[(0, 0, 1, 0)], gravity=(0.0, -9.81),
                       velocities=rng.normal(0, 0.5, (160, 2)), domain=(-0.1, -0.1, 0.1, 0.15), dt=1e-5)
    scene.prim_kind = np.array(kinds, np.int32)
    scene.prim_data = np.array(data, float)
    scene.prim_body = np.array(owner, np.int32)
    scene.body_motion = np.array([[0.0] * 10, [0.0, 0.0, 40.0, 0.0, 0.0, 0.0, 0.002, 0.001, 20.0, 0.3]])
    scene.body_material = np.array([1, 1], np.int32)
    return scene


def lists_over_steps(eng, scene, all_primitives: int, launches: int, steps: int):
    eng.load(scene)
    eng.bounds.wall_search_all[None] = all_primitives
    seen = []
    for _ in range(launches):
        eng.step(steps)
        cur = int(eng.contacts.current[None])
        seen.append((int(eng.contacts.n_rebuilds[None]), eng.contacts.wcount.to_numpy()[cur],
                     eng.contacts.wlist.to_numpy()[cur], eng.contacts.hw_ft.to_numpy()[cur]))
    state = eng.save_state()
    return seen, state


@pytest.mark.heavy
def test_wall_lists_through_the_grids_equal_testing_every_primitive_on_a_turning_wheel():
    from kernels.engine import shared_engine

    scene = wheel_scene()
    eng = shared_engine(EngineConfig(particles=256, primitives=512, bodies=2, materials=2, neighbors=12,
                                     wall_neighbors=16, cells=1 << 12, serial=True))
    grid_lists, grid_state = lists_over_steps(eng, scene, 0, 60, 40)
    assert eng.bounds.wg_dims.to_numpy()[:, 0].min() > 2  # both bodies binned in several cells
    all_lists, all_state = lists_over_steps(eng, scene, 1, 60, 40)
    rebuilds = set()
    for (na, ca, la, fa), (nb, cb, lb, fb) in zip(grid_lists, all_lists):
        assert na == nb
        np.testing.assert_array_equal(ca, cb)
        mask = np.arange(la.shape[1])[None, :] < ca[:, None]
        np.testing.assert_array_equal(la[mask], lb[mask])
        np.testing.assert_array_equal(fa[mask], fb[mask])
        rebuilds.add(na)
    for name in grid_state:
        np.testing.assert_array_equal(grid_state[name], all_state[name], err_msg=name)
    counts = np.array([c for _n, c, _l, _f in grid_lists])
    assert len(rebuilds) > 20 and counts.max() >= 3 and np.count_nonzero(counts) > 600
    hit = np.concatenate([lst[np.arange(lst.shape[1])[None, :] < c[:, None]] for _n, c, lst, _f in grid_lists])
    assert set(np.asarray(scene.prim_body)[hit].tolist()) == {0, 1}  # pebbles met both bodies


@pytest.mark.heavy
def test_wall_slot_overflow_reports_the_same_count_through_the_grids():
    from kernels.engine import shared_engine
    from kernels.fields import CapacityError

    scene = wheel_scene()
    eng = shared_engine(EngineConfig(particles=256, primitives=512, bodies=2, materials=2, neighbors=12,
                                     wall_neighbors=2, cells=1 << 12, serial=True))
    seen = []
    for all_primitives in (0, 1):
        eng.load(scene)
        eng.bounds.wall_search_all[None] = all_primitives
        with pytest.raises(CapacityError) as err:
            for _ in range(200):
                eng.step(20)
        cur = int(eng.contacts.current[None])
        seen.append((eng.step_count, int(eng.contacts.overflow_walls[None]), str(err.value),
                     eng.contacts.wcount.to_numpy()[cur], eng.contacts.wlist.to_numpy()[cur]))
    (s0, o0, m0, c0, l0), (s1, o1, m1, c1, l1) = seen
    assert (s0, o0, m0) == (s1, o1, m1) and o0 > 2
    np.testing.assert_array_equal(c0, c1)
    mask = np.arange(l0.shape[1])[None, :] < c0[:, None]
    np.testing.assert_array_equal(l0[mask], l1[mask])
