"""A design's bonds against its built scene: the pairs a file names, and the bond strengths against the skin
of the neighbour lists (a bond must not stretch past the skin before it breaks)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from kernels.scene import Scene
from workbench.config import Design
from workbench.errors import UserError

def bond_pairs(design: Design, pebbles: int) -> tuple[tuple[int, int], ...]:
    """The pebble pairs of ``run.bonds.pairs_file`` (CSV "a,b" per line, '#' comments), checked."""
    base = design.source_path.parent if design.source_path is not None else Path.cwd()
    path = (base / design.run.bonds.pairs_file).resolve()
    key = "run.bonds.pairs_file"
    try:
        rows = [line.split("#")[0].strip() for line in path.read_text(encoding="utf-8").splitlines()]
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"{key}: cannot read {path} ({error}); give a CSV file of pebble id pairs a,b",
                        file=str(design.source_path or "")) from None
    pairs = []
    for number, row in enumerate(rows, 1):
        if not row:
            continue
        cells = [c.strip() for c in row.split(",")]
        if len(cells) != 2 or not all(c.isdigit() for c in cells):
            raise UserError(f"{key}: line {number} is {row!r}; write two pebble ids a,b (whole numbers)",
                            file=str(path))
        a, b = int(cells[0]), int(cells[1])
        if a == b or max(a, b) >= pebbles:
            raise UserError(f"{key}: line {number} pairs {a} and {b}; ids must differ and lie below the scene's "
                            f"{pebbles} pebbles", file=str(path))
        pairs.append((a, b))
    return tuple(pairs)


def check_bonds(design: Design, scene: Scene) -> None:
    """A design's bonds against its scene: their pairs file, and their stretch at strength must fit the
    neighbour lists' skin."""
    if scene.bonds is None or not scene.n_pebbles:
        return
    from kernels.bonds import check

    if design.run.bonds.pairs_file is not None:
        scene.bonds = replace(scene.bonds, pairs=bond_pairs(design, scene.n_pebbles))

    skin = 0.6 * float(scene.pebble_radius.min())  # StepOptions' default skin (engine_config too)
    problems = check(scene.bonds, skin)
    if problems:
        key, text = problems[0]
        raise UserError(f"run.bonds.{key}: {text}", file=str(design.source_path or ""),
                        problems=[f"run.bonds.{k}: {t}" for k, t in problems[1:]] or None)
