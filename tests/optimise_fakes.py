"""A cheap stand-in for `workbench.run.run_design` in optimisation tests: no simulation, metrics from the
design's cell size (qualified peaks at an 11 mm cell), a short sleep so a test can kill a loop mid-way, and a
log line per executed run so a test can see which runs were executed more than once."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

LOG = "OPTIMISE_FAKE_LOG"  # environment variable: the file each executed run appends its folder name to


@dataclass
class FakeResult:
    folder: Path
    metrics: dict
    reused: bool = False


def fake_run(design, folder, video=False, force=False, quiet=True, progress=False):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    log = os.environ.get(LOG)
    if log:
        with open(log, "a", encoding="utf-8") as handle:
            handle.write(folder.name + "\n")
    time.sleep(float(os.environ.get("OPTIMISE_FAKE_SLEEP", "0")))
    p = design.part.parameters
    off = abs(p["cell_length"] - 0.011) * 1000  # mm from the best cell
    noise = (design.run.random_seed % 3) * 0.2
    multiple = min(100.0, 4.0 * max(0.0, p["cell_length"] * 1000 - 11.0) + noise)
    miss = min(100.0, 5.0 * max(0.0, 11.0 - p["cell_length"] * 1000) + noise)
    metrics = {"qualified_index": max(0.0, 100.0 - multiple - miss), "multiple_index": multiple,
               "miss_index": miss, "damage_rate": 0.0, "n_spacings": 100, "mean_torque": 0.002 + 0.0001 * off,
               "random_seed": design.run.random_seed}
    (folder / "metrics.json").write_text(json.dumps(metrics), encoding="utf-8")
    return FakeResult(folder, metrics)


def fake_run_with_web_check(design, folder, video=False, force=False, quiet=True, progress=False):
    """`fake_run`, but the design checks reject long cells on many cells (no web left between them), as the
    cell-wheel generator does; the best cell (11 mm) is valid on 11 cells and not on 12."""
    from workbench.errors import UserError

    p = design.part.parameters
    if p["cell_length"] * 1000 * p["cell_count"] > 125.0:
        raise UserError(f"{folder}: cells leave no material between them; reduce cell_count or cell_length")
    return fake_run(design, folder, video, force, quiet, progress)
