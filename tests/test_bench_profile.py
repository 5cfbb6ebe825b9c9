"""bench.profile_step reads the same settled bed as bench_box2d: the same LAMMPS cache entry and settling."""
from __future__ import annotations

from pathlib import Path

import pytest

from bench import bench_box2d, peer_lammps, profile_step, timing


class _Stop(Exception):
    """Raised in place of reading the data file: the test ends before any engine is built."""


@pytest.mark.parametrize("size", sorted(bench_box2d.SIZES))
def test_profile_step_settles_the_bed_as_bench_box2d_does(monkeypatch, size):
    asked = []

    def prepare_state(deck, tag, variables, ranks=2):
        asked.append((deck, tag, dict(variables)))
        return Path("/nonexistent") / tag / "settled.data"

    def read_data(path):
        raise _Stop(path)

    monkeypatch.setattr(timing, "prepare_state", prepare_state)
    monkeypatch.setattr(peer_lammps, "read_data", read_data)
    with pytest.raises(_Stop):
        bench_box2d.main(["--sizes", str(size), "--no-lammps"])
    with pytest.raises(_Stop):
        profile_step.main(["--size", str(size)])
    assert len(asked) == 2 and asked[0] == asked[1]
    nx, nrows, nsettle = bench_box2d.SIZES[size]
    assert asked[1] == (bench_box2d.DECK, f"box2d_{size}_settle{nsettle}",
                        {"nx": nx, "nrows": nrows, "nsettle": nsettle})
