"""`workbench propose REQUIREMENTS.yaml`: from design requirements to ranked candidate designs.

    folder = propose_command("designs/requirements/maize_14cm.yaml", out=Path("proposals/maize_14cm"), run=1)

For each candidate the folder holds ``<name>/design.yaml`` (valid input to `workbench run`), ``<name>.dxf``
and ``<name>.png`` (as `workbench geometry` writes them) and ``rationale.md`` listing every rule applied
with its inputs, outputs and source; ``ranking.md`` sums them up. ``run=N`` simulates the top N candidates
(``duration``: a short run by default, ``None`` for each design's own length) and adds their indices.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from workbench.errors import UserError
from workbench.propose.candidates import Candidate, propose
from workbench.propose.rationale import ranking_markdown, rationale_markdown
from workbench.propose.requirements import CROPS, Requirements, load_requirements

SHORT_RUN = "5 s"
RUN_METRICS = ("qualified_index", "multiple_index", "miss_index", "gbt_qualified_index", "precision",
               "n_spacings", "cells_empty", "cells_passed", "damage_rate", "mean_torque")


def write_candidate(candidate: Candidate, folder: Path) -> dict[str, Path]:
    """The candidate's design.yaml, checked by loading and building it (seeds fewer if the hopper cannot
    hold them), its DXF and PNG."""
    from workbench.cad.dxf_export import export_dxf
    from workbench.config import load_design
    from workbench.geometry.preview import render_preview
    from workbench.scene import part_for_design, build_scene

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "design.yaml"
    while True:
        path.write_text(_header(candidate) + yaml.safe_dump(candidate.design, sort_keys=False, allow_unicode=True),
                        encoding="utf-8")
        design = load_design(path, command_line=False)
        try:
            build_scene(design)
            break
        except UserError as error:
            count = candidate.design["granular"]["count"]
            if "fill region holds only" not in str(error) or count <= 10:
                raise UserError(f"candidate {candidate.name} does not build ({error}); the rules gave a design "
                                "the generator rejects: report it with the requirements file") from None
            candidate.design["granular"]["count"] = max(10, count * 2 // 3)
            for rule in candidate.rules:
                if rule.name == "simulation_setup":
                    rule.outputs["granular.count"] = str(candidate.design["granular"]["count"])
    part, _ = part_for_design(design)
    return {"design": path, "dxf": export_dxf(part, folder / f"{candidate.name}.dxf"),
            "png": render_preview(part, folder / f"{candidate.name}.png", title=candidate.name)}


def _header(candidate: Candidate) -> str:
    return (f"# Proposed by `workbench propose` (candidate {candidate.rank}); the rules behind every value are in "
            "rationale.md.\n# Run it with: workbench run design.yaml\n")


def run_candidate(path: Path, out: Path, duration: str | None, quiet: bool) -> dict:
    from workbench.config import load_design
    from workbench.run import run_design, run_folder

    overrides = [f"run.duration={duration}"] if duration else []
    design = load_design(path, overrides, command_line=False)
    result = run_design(design, run_folder(design, out), video=False, quiet=True, progress=not quiet)
    metrics = dict(result.metrics)
    metrics["folder"] = str(result.folder)
    metrics["duration"] = design.run.duration
    return metrics


def propose_command(requirements_path: Path, out: Path | None = None, run: int = 0,
                    duration: str | None = SHORT_RUN, quiet: bool = False) -> Path:
    """Write the candidates of ``requirements_path`` into ``out`` (default ``proposals/<name>``), run the top
    ``run`` of them, and return the folder."""
    from workbench.log import quiet_taichi

    if run < 0:
        raise UserError(f"--run must be 0 or more, got {run}")
    requirements = load_requirements(requirements_path)
    folder = Path(out) if out is not None else Path.cwd() / "proposals" / requirements.name
    candidates = propose(requirements)
    written = {c.name: write_candidate(c, folder / c.name) for c in candidates}
    results: dict[str, dict] = {}
    with quiet_taichi(quiet):
        for candidate in candidates[:run]:
            if not quiet:
                print(f"running {candidate.name} ({duration or 'its own run.duration'}) ...")
            results[candidate.name] = run_candidate(written[candidate.name]["design"], folder / "runs", duration,
                                                    quiet)
    for candidate in candidates:
        text = rationale_markdown(requirements, candidate, written[candidate.name], results.get(candidate.name))
        (folder / candidate.name / "rationale.md").write_text(text, encoding="utf-8")
    (folder / "ranking.md").write_text(ranking_markdown(requirements, candidates, results), encoding="utf-8")
    if not quiet:
        for candidate in candidates:
            line = (f"{candidate.rank}. {candidate.name}: D {candidate.diameter * 1000:.0f} mm, {candidate.cells} "
                    f"cells, {candidate.rpm:.3g} rpm, v_p {candidate.peripheral:.3g} m/s")
            metrics = results.get(candidate.name)
            if metrics:
                line += (f"  ->  qualified {_pct(metrics.get('qualified_index'))}, multiple "
                         f"{_pct(metrics.get('multiple_index'))}, miss {_pct(metrics.get('miss_index'))} "
                         f"({metrics.get('n_spacings')} spacings, {metrics['duration']:g} s)")
            print(line)
        print(f"candidates: {folder}\nranking:    {folder / 'ranking.md'}")
    else:
        print(folder)
    return folder


def _pct(value: object) -> str:
    return f"{value:.1f} %" if isinstance(value, (int, float)) else "–"


__all__ = ["CROPS", "Requirements", "load_requirements", "propose", "propose_command"]
