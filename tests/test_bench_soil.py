"""The soil bench (bench/bench_soil.py): one small settled bin timed unbonded, cohesive and bonded."""
import json

import pytest


@pytest.mark.heavy
@pytest.mark.timeout(900)  # three engines to compile, cold
def test_soil_bench_times_the_three_soils_on_one_settled_bin(tmp_path):
    from bench import bench_soil

    bench_soil.main(["--sizes", "500", "--steps", "20", "--repeats", "2", "--settle", "100", "--stepper", "serial",
                     "--out", str(tmp_path), "--name", "soil_smoke"])
    payload = json.loads((tmp_path / "soil_smoke.json").read_text())
    (size,) = payload["sizes"]
    rows = {r["soil"]: r for r in size["rows"]}
    assert list(rows) == ["linear", "luding", "bonds"]
    assert size["particles"] == 500 and size["touching"] > 1.0  # a dense bed: most disks touch two or more
    for r in rows.values():
        assert len(r["rates"]) == 2 and all(rate > 0 for rate in r["rates"]) and r["stepper"] == "serial"
        # cost over linear's, round by round (the soils back to back), and their median
        rounds = [lin / rate for lin, rate in zip(rows["linear"]["rates"], r["rates"])]
        assert r["cost_ratio_rounds"] == pytest.approx(rounds) and r["cost_ratio"] == pytest.approx(sum(rounds) / 2)
    assert rows["linear"]["cost_ratio"] == 1.0
    assert rows["luding"]["target"] == 1.2 and rows["bonds"]["target"] == 1.6
    # every touching pair of the settled bin bonded at the second step, and none broken while it sits
    assert size["bonds"]["bonds_made"] >= size["particles"]
    assert sum(v for k, v in size["bonds"].items() if k.startswith("bonds_broken")) == 0
    table = (tmp_path / "soil_smoke.md").read_text()
    assert "| 500 | bonds | serial | 20 |" in table and "Load average" in table
