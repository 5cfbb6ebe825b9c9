"""Contact laws as declared parts: the registry, the derived tables, and a law added by one module."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from kernels import EngineConfig, MaterialSpec
from kernels.laws import BUILTIN, KINDS, LawError, composition, law, law_table, material_params

ROOT = Path(__file__).resolve().parents[1]


def test_every_builtin_law_declares_what_the_engine_derives():
    for kind in KINDS:
        for name in BUILTIN[kind]:
            one = law(kind, name)
            assert one.kind == kind and one.name == name
            assert all(p.name in material_params() for p in one.params)
    comp = composition("hysteretic", "spring", "spring")
    assert comp.history == ("ft", "roll", "dmax")
    assert comp.columns == ("stiffness", "restitution", "tangential_ratio", "friction", "rolling_friction")


def test_material_spec_fields_are_the_declared_parameters():
    fields = [f for f in MaterialSpec.__dataclass_fields__ if f not in ("name", "extra")]
    assert sorted(fields) == sorted(material_params())
    for name, param in material_params().items():
        assert getattr(MaterialSpec("m"), name) == param.default


def test_unknown_names_and_modules_are_clear_errors():
    with pytest.raises(LawError, match="normal law 'hertzz' unknown; use one of linear, hertz, hysteretic"):
        EngineConfig(normal="hertzz")
    with pytest.raises(LawError, match="cannot be imported"):
        law("normal", "tests.support.no_such_law")
    with pytest.raises(LawError, match="declares a normal law"):
        law("rolling", "tests.support.pull_off_law")


def test_the_docs_table_of_laws_is_the_generated_one():
    text = (ROOT / "docs" / "laws.md").read_text(encoding="utf-8")
    assert law_table() in text, "docs/laws.md: paste kernels.laws.law_table() between the markers"


def test_pull_off_law_mixes_its_own_parameter():
    comp = composition("tests.support.pull_off_law")
    a = MaterialSpec("a", stiffness=2e4, extra={"pull_off_force": 0.3})
    b = MaterialSpec("b", stiffness=2e4)  # the declared default, 0
    table = comp.pair_table([a, b], {}, 2 / 7, 0.5, set())
    col = comp.columns.index("pull_off")
    assert table[0, 0, col] == 0.3 and table[0, 1, col] == 0.0


def _two_disk_design(tmp_path: Path, parameters: dict) -> Path:
    # two maize disks (k_n = 2e4 N/m each, so 1e4 N/m between them) overlapping 0.15 mm, no gravity
    design = {
        "name": "pull_off",
        "part": {"generator": "box", "parameters": {"width": "40 mm", "height": "40 mm"}},
        "granular": {"material": "maize", "shape": "disk", "size": {"diameter": "5 mm"},
                     "particles": [{"position": [f"{x} mm", "20 mm"], "radius": "2.5 mm"} for x in (-2.425, 2.425)]},
        "run": {"duration": "0.03 s", "gravity": [0, 0], "checkpoint_interval": "0.03 s",
                "contact": {"normal": "tests.support.pull_off_law", "parameters": parameters}},
        "analysis": {"transient": "0 s"}, "output": {"video": False, "fps": 100},
    }
    path = tmp_path / "pull_off.yaml"
    path.write_text(yaml.safe_dump(design), encoding="utf-8")
    return path


@pytest.mark.heavy  # builds engine kernels of its own (a minute or more on a cold cache)
def test_a_law_module_in_the_tests_runs_from_a_design_and_settles_at_the_pull_off_overlap(tmp_path):
    from workbench.config.loading import load_design
    from workbench.run import run_design

    design = load_design(_two_disk_design(tmp_path, {"pull_off_force": "1 N"}))
    assert design.run.contact.parameters == {"pull_off_force": 1.0}
    folder = run_design(design, tmp_path / "run", video=False, quiet=True).folder
    with np.load(folder / "state_final.npz") as state:
        x = state["position"]
    overlap = 5e-3 - float(np.linalg.norm(x[1] - x[0]))
    assert overlap == pytest.approx(1.0 / 1e4, rel=1e-6)  # k_n delta = F_0


def test_a_parameter_the_laws_do_not_declare_names_the_key(tmp_path):
    from workbench.config.loading import load_design
    from workbench.errors import UserError

    with pytest.raises(UserError) as caught:
        load_design(_two_disk_design(tmp_path, {"pull_of_force": "1 N"}))
    assert "pull_of_force" in str(caught.value) and "pull_off_force" in str(caught.value)
