"""Layering, read from the source with ast: kernels/ (the DEM engine) imports nothing from workbench/ and
never the renderer; the renderer may use kernels.runtime (one Taichi runtime per process) and nothing
else of the engine."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IMPORTERS = ("import_module", "__import__")  # importlib.import_module("x"), __import__("x")


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, root: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in the file (also inside functions), by absolute name:
    relative imports are resolved, ``from a import b`` yields both ``a`` and ``a.b`` (b may be a
    submodule), and string arguments of import_module / __import__ count as imports."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if called in IMPORTERS:
                found.add(node.args[0].value)
    return found


def within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def is_renderer(module: str) -> bool:
    """The rendering side: workbench.render (the rasteriser included) or a module called raster anywhere."""
    return within(module, "workbench.render") or "raster" in module.split(".")


def engine_violations(root: Path) -> list[str]:
    """'file: module' for every import under root/kernels that reaches workbench/ or the renderer."""
    bad = []
    for path in sorted((root / "kernels").rglob("*.py")):
        for module in sorted(imported_modules(path, root)):
            if within(module, "workbench") or is_renderer(module):
                bad.append(f"{path.relative_to(root)}: {module}")
    return bad


def renderer_engine_imports(root: Path) -> list[str]:
    """'file: module' for every import of kernels/ other than kernels.runtime under root/workbench/render."""
    bad = []
    for path in sorted((root / "workbench" / "render").rglob("*.py")):
        for module in sorted(imported_modules(path, root)):
            if within(module, "kernels") and not within(module, "kernels.runtime"):
                bad.append(f"{path.relative_to(root)}: {module}")
    return bad


def test_kernels_import_nothing_from_workbench_and_not_the_renderer():
    assert (ROOT / "kernels").is_dir() and list((ROOT / "kernels").glob("*.py"))
    assert engine_violations(ROOT) == []
    assert not [p for p in (ROOT / "kernels").rglob("*.py") if "raster" in p.stem], "the rasteriser is render code"


def test_the_renderer_uses_only_the_runtime_of_kernels():
    assert "kernels.runtime" in imported_modules(ROOT / "workbench" / "render" / "raster" / "layout.py", ROOT)
    assert renderer_engine_imports(ROOT) == []


def write(root: Path, relative: str, text: str) -> None:
    path = root / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


@pytest.mark.parametrize("source,module", [
    ("from workbench.render import raster\n", "workbench.render.raster"),
    ("import workbench.units\n", "workbench.units"),
    ("def f():\n    from workbench.log import log\n    return log\n", "workbench.log.log"),
    ("import importlib\nraster = importlib.import_module('workbench.render.raster')\n", "workbench.render.raster"),
    ("from . import raster\n", "kernels.raster"),
    ("from .raster import resolve\n", "kernels.raster"),
])
def test_the_checks_find_forbidden_imports_in_every_form(tmp_path, source, module):
    write(tmp_path, "kernels/__init__.py", "")
    write(tmp_path, "kernels/ok.py", "import taichi as ti\nfrom kernels.runtime import ensure_init\n")
    write(tmp_path, "kernels/bad.py", source)
    assert f"kernels/bad.py: {module}" in engine_violations(tmp_path)
    assert not [v for v in engine_violations(tmp_path) if v.startswith("kernels/ok.py")]


def test_the_renderer_check_finds_an_engine_import(tmp_path):
    write(tmp_path, "workbench/render/frame.py", "from kernels.runtime import ensure_init\n")
    assert renderer_engine_imports(tmp_path) == []
    write(tmp_path, "workbench/render/frame.py", "from kernels.engine import Engine\n")
    assert renderer_engine_imports(tmp_path) == ["workbench/render/frame.py: kernels.engine",
                                                 "workbench/render/frame.py: kernels.engine.Engine"]
