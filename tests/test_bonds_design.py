"""run.bonds in a design: a bonded cohesive box of seeds runs and checkpoints its bonds."""
import numpy as np
import pytest
import yaml


@pytest.mark.heavy
def test_a_design_makes_bonds_at_its_time_and_checkpoints_them(tmp_path):
    from workbench.config.loading import load_design
    from workbench.run import run_design

    design = {
        "name": "bonded_box",
        "part": {"generator": "box", "parameters": {"width": "40 mm", "height": "40 mm"}},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"},
                     "overrides": {"unloading_ratio": 3, "adhesion_ratio": 0.5}, "particles": [
                         {"position": [f"{x} mm", f"{y} mm"], "radius": "2.5 mm"} for x, y in
                         [(-12.5 + 5 * i, 20.0) for i in range(6)]
                         + [(-10 + 5 * i, 20 + 2.5 * 3**0.5) for i in range(5)]]},
        "run": {"duration": "0.04 s", "gravity": [0, 0], "checkpoint_interval": "0.04 s",
                "contact": {"normal": "luding"},
                "bonds": {"at": "0.02 s", "normal_stiffness": "5 GPa/m", "shear_stiffness": "2 GPa/m",
                          "tensile_strength": {"mean": "100 kPa", "sd": "20 kPa"}, "shear_strength": "100 kPa",
                          "gap": "0.05 mm"}},
        "analysis": {"transient": "0 s"}, "output": {"video": False, "fps": 100},
    }
    path = tmp_path / "bonded.yaml"
    path.write_text(yaml.safe_dump(design), encoding="utf-8")
    loaded = load_design(path)
    assert loaded.run.bonds.normal_stiffness == 5e9 and loaded.run.bonds.tensile_strength.sd == 2e4
    folder = run_design(loaded, tmp_path / "run", video=False, quiet=True).folder
    with np.load(folder / "checkpoint.npz") as state:
        counts = state["bond_counts"]
        bonded = int(np.count_nonzero(state["h_bond"][int(state["current"])]))
    assert counts[3] == 5 + 4 + 10  # two touching rows of 6 and 5 disks: every touching pair
    assert bonded == counts[3] - counts[:3].sum()


def _pairs_design(tmp_path, pairs_text):
    from workbench.config.loading import load_design

    (tmp_path / "pairs.csv").write_text(pairs_text, encoding="utf-8")
    design = {
        "name": "pairs", "part": {"generator": "box", "parameters": {"width": "40 mm", "height": "40 mm"}},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"}, "particles": [
            {"position": [f"{-5 + 5 * i} mm", "20 mm"], "radius": "2.5 mm"} for i in range(3)]},
        "run": {"duration": "0.01 s", "gravity": [0, 0], "checkpoint_interval": "0.01 s",
                "bonds": {"at": "0.001 s", "normal_stiffness": "5 GPa/m", "shear_stiffness": "2 GPa/m",
                          "tensile_strength": "100 kPa", "shear_strength": "100 kPa", "pairs_file": "pairs.csv"}},
        "analysis": {"transient": "0 s"}, "output": {"video": False, "fps": 100},
    }
    path = tmp_path / "pairs.yaml"
    path.write_text(yaml.safe_dump(design), encoding="utf-8")
    return load_design(path)


def test_a_pairs_file_names_the_bonds_and_a_bad_one_names_its_line(tmp_path):
    from workbench.errors import UserError
    from workbench.scene import build_scene

    scene, _ = build_scene(_pairs_design(tmp_path, "# a, b\n1,2\n"))
    assert scene.bonds.pairs == ((1, 2),)
    for text, words in (("0;1\n", "line 1 is '0;1'"), ("0,1\n2,7\n", "line 2 pairs 2 and 7"), ("1,1\n", "must differ")):
        with pytest.raises(UserError, match="run.bonds.pairs_file") as caught:
            build_scene(_pairs_design(tmp_path, text))
        assert words in str(caught.value) and "pairs.csv" in str(caught.value)
