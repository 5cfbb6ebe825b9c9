"""Luding's elasto-plastic adhesive normal law (kernels/laws/normal_luding.py) against its branches, its
pull-off force and the energy a load-unload cycle loses; in the engine: a hanging pair, a design run."""

import numpy as np
import pytest
import yaml

from engine_helpers import engine, material, wall, world
from kernels import disk_scene
from kernels.engine import StepOptions
from kernels.laws import composition

K1, K2, KC = 5e3, 2.5e4, 1.5e4  # N/m: loading, unloading, adhesion


_KERNEL = []


def _kernel():
    """One Taichi kernel that takes a contact through a sequence of overlaps (compiled once)."""
    if not _KERNEL:
        import taichi as ti

        from kernels.laws import common, compile_devices, normal_luding
        from kernels.runtime import ensure_init

        ensure_init()
        compile_devices([common, normal_luding])

        @ti.kernel
        def run(d: ti.types.ndarray(), out: ti.types.ndarray(), k1: float, k2: float, kc: float, v_n: float,
                zeta: float, m_eff: float):
            for _ in range(1):  # one thread: the history is carried from one overlap to the next
                dmax = 0.0
                for i in range(d.shape[0]):
                    if d[i] > 0.0:
                        f, kt, ct, h = normal_luding.contact(d[i], v_n, 1e-3, m_eff, k1, k2, kc, zeta, 0.25, 0.5,
                                                             dmax)
                        dmax = h
                        out[i, 0] = f
                        out[i, 2] = kt
                        out[i, 3] = ct
                    else:
                        dmax = 0.0
                        out[i, 0] = 0.0
                    out[i, 1] = dmax

        _KERNEL.append(run)
    return _KERNEL[0]


def _drive(overlaps, k1=K1, k2=K2, kc=KC, v_n=0.0, zeta=0.0, m_eff=1e-3):
    """F_n, d_max, k_t and c_t of one contact taken through ``overlaps`` in order by the law's device
    function (a non-positive overlap ends the contact, as the engine's pair phase does: its history starts
    afresh)."""
    d = np.asarray(overlaps, float)
    out = np.zeros((len(d), 4))
    _kernel()(d, out, k1, k2, kc, v_n, zeta, m_eff)
    return out


def _f_min(d_max, k1=K1, k2=K2, kc=KC):
    return -kc * (k2 - k1) / (k2 + kc) * d_max


def test_loading_unloading_and_adhesive_branches_point_by_point():
    dm = 1e-4
    d0 = (1 - K1 / K2) * dm
    d_min = (K2 - K1) / (K2 + KC) * dm
    path = [0.25 * dm, 0.5 * dm, dm,  # virgin loading
            0.9 * dm, d0, d_min,  # unloading on k2: through zero at d0 to the pull-off point
            0.95 * dm, dm, 1.2 * dm,  # reloading on k2 up to d_max, then virgin loading again
            0.4 * dm]  # adhesive branch after the new maximum 1.2 dm
    out = _drive(path)
    f, dmax = out[:, 0], out[:, 1]
    for i in range(3):
        assert f[i] == pytest.approx(K1 * path[i], rel=1e-12) and dmax[i] == path[i]
    assert f[3] == pytest.approx(K2 * (0.9 * dm - d0), rel=1e-12)
    assert f[4] == pytest.approx(0.0, abs=1e-12 * K1 * dm)
    assert f[5] == pytest.approx(_f_min(dm), rel=1e-12) and dmax[5] == dm
    assert f[6] == pytest.approx(K2 * (0.95 * dm - d0), rel=1e-12)
    assert f[7] == pytest.approx(K1 * dm, rel=1e-12)
    assert f[8] == pytest.approx(K1 * 1.2 * dm, rel=1e-12) and dmax[8] == pytest.approx(1.2 * dm, rel=1e-15)
    # 0.4 dm lies past the pull-off point of d_max = 1.2 dm: on -kc d, and d_max moves with it
    assert 0.4 * dm < (K2 - K1) / (K2 + KC) * 1.2 * dm
    assert f[9] == pytest.approx(-KC * 0.4 * dm, rel=1e-12)
    assert dmax[9] == pytest.approx((K2 + KC) / (K2 - K1) * 0.4 * dm, rel=1e-12)
    assert out[0, 2] == pytest.approx(0.25 * K1)  # k_t = (k_t/k_n) k1


def test_pull_off_force_is_the_most_tensile_force_after_loading():
    for dm in (2e-5, 1e-4):
        for k2, kc in ((K2, KC), (2 * K1, 0.5 * K1), (10 * K1, 3 * K1)):
            unload = np.linspace(dm, 0.0, 4001)[1:]  # unloading all the way
            out = _drive(np.concatenate([np.linspace(0, dm, 200)[1:], unload]), k2=k2, kc=kc)
            tail = out[199:, 0]
            assert tail.min() == pytest.approx(_f_min(dm, k2=k2, kc=kc), rel=1e-3)
            at = unload[np.argmin(tail)]
            assert at == pytest.approx((k2 - K1) / (k2 + kc) * dm, rel=1e-3)


def test_no_adhesion_without_plasticity_and_none_without_kc():
    dm = 1e-4
    up, down = np.linspace(0, dm, 50)[1:], np.linspace(dm, 0, 50)[1:-1]
    elastic = _drive(np.concatenate([up, down]), k2=K1)  # k2 = k1: elastic, kc never reached
    assert np.allclose(elastic[:, 0], K1 * np.concatenate([up, down]), rtol=1e-12)
    plastic = _drive(np.concatenate([up, down]), kc=0.0)  # Walton-Braun: never in tension
    assert plastic[:, 0].min() == 0.0


def test_energy_lost_per_cycle_equals_the_area_between_the_branches():
    dm = 1e-4
    for k2, kc in ((K2, KC), (2 * K1, 0.0), (8 * K1, 4 * K1)):
        d0 = (1 - K1 / k2) * dm
        d_min = (k2 - K1) / (k2 + kc) * dm
        grid = np.linspace(0.0, dm, 20001)
        path = np.concatenate([grid[1:], grid[::-1][1:-1]])  # load 0 -> dm, unload dm -> 0 (apart)
        f = _drive(path, k2=k2, kc=kc)[:, 0]
        dd = np.diff(np.concatenate([[0.0], path, [0.0]]))
        forces = np.concatenate([[0.0], f, [0.0]])
        work_in = np.sum(0.5 * (forces[1:] + forces[:-1]) * dd)  # work done on the contact over the cycle
        # loading area - (the k2 triangle above zero - the tension area under it and the adhesive tail)
        expected = (K1 * dm**2 / 2 - k2 * (dm - d0) ** 2 / 2 + k2 * (d0 - d_min) ** 2 / 2 + kc * d_min**2 / 2)
        assert work_in == pytest.approx(expected, rel=2e-3)
        plastic = K1 * dm**2 / 2 * (1 - K1 / k2)  # Walton-Braun's loss: the area between k1 and k2
        assert work_in > plastic if kc > 0 else work_in == pytest.approx(plastic, rel=1e-9)


def test_dashpot_uses_the_unloading_stiffness():
    zeta, m_eff, v_n = 0.3, 2e-3, -0.1
    out = _drive([1e-5], v_n=v_n, zeta=zeta, m_eff=m_eff)
    c_n = 2 * zeta * np.sqrt(m_eff * K2)
    assert out[0, 0] == pytest.approx(K1 * 1e-5 - c_n * v_n, rel=1e-12)
    assert out[0, 3] == pytest.approx(0.5 * c_n, rel=1e-12)


def test_pair_table_mixes_k2_in_series_and_takes_the_smaller_adhesion():
    comp = composition("luding", "spring", "spring")
    assert comp.history == ("ft", "roll", "dmax")
    soil = material(stiffness=2e4, unloading_ratio=5.0, adhesion_ratio=2.0)
    other = material(stiffness=1e4, unloading_ratio=3.0, adhesion_ratio=0.5)
    steel = wall(stiffness=1e6)
    table = comp.pair_table([soil, other, steel], {}, 2 / 7, 0.5, {2})
    col = {c: comp.columns.index(c) for c in comp.columns}
    k1 = 2e4 * 1e4 / 3e4
    assert table[0, 1, col["unloading_stiffness"]] == pytest.approx(1e5 * 3e4 / 1.3e5)
    assert table[0, 1, col["adhesion_stiffness"]] == pytest.approx(0.5 * k1)
    assert table[0, 2, col["unloading_stiffness"]] == pytest.approx(1e5)  # the particle's own at a wall
    assert table[0, 2, col["adhesion_stiffness"]] == 0.0  # steel declares no adhesion
    row = table[0, 0]
    t_c = comp.collision_time(row, 1e-3, 1e-3, 1.0)
    assert t_c == pytest.approx(np.pi / np.sqrt(5e4 / 1e-3 * (1 - row[col["damping_ratio"]] ** 2)))


def _hanging_pair(pull: float):
    """Disk A (5 mm) rests on the edges of a 6 mm slit; disk B (2 mm) hangs under it by adhesion alone, its
    weight ``pull`` times the pull-off force of the overlap it started at (the walls do not adhere).
    Returns B's final overlap with A and its vertical velocity."""
    d_i = 1e-6
    soil = material(density=1000.0, stiffness=1e4, unloading_ratio=5.0, adhesion_ratio=3.0, restitution=0.05,
                    friction=0.3)
    k1 = 5e3
    f_min = _f_min(d_i, k1=k1, k2=5 * k1, kc=3 * k1)
    m_b = 4 / 3 * np.pi * 0.002**3 * 1000.0
    g = pull * abs(f_min) / m_b
    y_a = np.sqrt(0.005**2 - 0.003**2)
    pos = [[0.0, y_a], [0.0, y_a - (0.007 - d_i)]]
    scene = disk_scene(pos, [0.005, 0.002], soil, segments=[(-0.03, 0.0, -0.003, 0.0), (0.003, 0.0, 0.03, 0.0)],
                       wall_material=wall(stiffness=1e4, restitution=0.05, friction=0.3),
                       **world(gravity=(0.0, -g)))
    eng = engine("luding")
    eng.load(scene, StepOptions(dt_fraction=0.05))
    eng.step(int(0.01 / eng.dt))
    st = eng.state()
    gap = np.linalg.norm(st["position"][0] - st["position"][1]) - 0.007
    return -gap, st["velocity"][1, 1]


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_hanging_pair_holds_below_the_pull_off_force_and_parts_above_it():
    overlap, v = _hanging_pair(0.85)
    assert overlap > 0.0 and abs(v) < 1e-6
    overlap, v = _hanging_pair(1.15)
    assert overlap < 0.0 and v < 0.0


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_design_chooses_luding_and_its_material_parameters(tmp_path):
    from workbench.config.loading import load_design
    from workbench.run import run_design

    # two maize disks (k1 = 1e4 N/m between them) overlapping 0.15 mm at rest: the first contact loads on
    # k1, the pair springs back on k2 = 5 k1 and, bound by adhesion, settles where that branch gives zero force
    design = {
        "name": "luding_pair",
        "part": {"generator": "box", "parameters": {"width": "40 mm", "height": "40 mm"}},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"},
                     "overrides": {"unloading_ratio": 5, "adhesion_ratio": 2, "restitution": 0.3},
                     "particles": [{"position": [f"{x} mm", "20 mm"], "radius": "2.5 mm"} for x in (-2.425, 2.425)]},
        "run": {"duration": "0.03 s", "gravity": [0, 0], "checkpoint_interval": "0.03 s",
                "contact": {"normal": "luding"}},
        "analysis": {"transient": "0 s"}, "output": {"video": False, "fps": 100},
    }
    path = tmp_path / "luding.yaml"
    path.write_text(yaml.safe_dump(design), encoding="utf-8")
    loaded = load_design(path)
    assert loaded.run.contact.normal == "luding"
    folder = run_design(loaded, tmp_path / "run", video=False, quiet=True).folder
    with np.load(folder / "state_final.npz") as state:
        x = state["position"]
    overlap = 5e-3 - float(np.linalg.norm(x[1] - x[0]))
    assert overlap == pytest.approx((1 - 1 / 5) * 1.5e-4, rel=1e-6)


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_coulomb_and_rolling_limits_use_the_normal_force_clipped_at_zero():
    """The tangential and rolling laws see F_n as for any normal law: a contact in net tension (on the
    adhesive branch) slides and rolls without resistance, a compressed one is capped at mu F_n."""
    import taichi as ti

    eng = engine("luding", "spring")
    soil = material(stiffness=1e4, unloading_ratio=5.0, adhesion_ratio=3.0, friction=0.4, rolling_friction=0.1,
                    restitution=1.0)
    eng.load(disk_scene([[0.0, 0.0], [0.1, 0.0]], 0.005, soil, **world()))
    out = np.zeros(3)

    @ti.kernel
    def probe(overlap: float, dmax: float, out: ti.types.ndarray()):
        f_n, f_t, m_roll, history = eng._contact(0, 0, overlap, 0.0, 5.0, 50.0, 2.5e-3, 1e-3, 1e-9,
                                                 [0.0, 0.0, dmax], 1e-3)
        out[0] = f_n
        out[1] = f_t
        out[2] = m_roll

    k1 = 5e3
    probe(0.3e-4, 1e-4, out)  # below the pull-off point of d_max = 1e-4: adhesive branch
    assert out[0] == pytest.approx(-3 * k1 * 0.3e-4) and out[1] == 0.0 and out[2] == 0.0
    probe(1e-4, 0.0, out)  # virgin loading: compressed, sliding at the cap
    assert out[0] == pytest.approx(k1 * 1e-4)
    assert abs(out[1]) == pytest.approx(0.4 * out[0]) and abs(out[2]) == pytest.approx(0.1 * 2.5e-3 * out[0])
