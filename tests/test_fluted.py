"""Outer fluted roller fertiliser meter: generator, bad input through the CLI, dosing indices on synthetic
release series with analytic answers, fertiliser materials, and a short run through the pipeline."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from workbench.analysis.dosing import (
    batch_se, cv_percent, dosing_indices, flow_spectrum, flute_fill_ratio, flute_line, slice_depth, staggered,
    windowed_flow,
)
from workbench.cli import main
from workbench.errors import UserError
from workbench.geometry.generators import generate_part
from workbench.geometry.generators.fluted_roller import flute_pockets, largest_granule
from workbench.materials import get_material, material_info

REPO = Path(__file__).resolve().parents[1]
DESIGN = REPO / "designs" / "fluted_roller_meter.yaml"
FERTILISERS = ["urea", "npk_compound", "potassium_chloride"]


# ------------------------------------------------------------------------------------------- generator
@pytest.mark.parametrize("profile", ["semicircular", "rectangular", "rounded"])
def test_every_profile_gives_one_closed_roller_with_z_flutes(profile):
    from workbench.geometry.checks import closed_outline

    part = generate_part("fluted_roller", {"flute_profile": profile, "flute_count": 8})
    outline = closed_outline(part.body("roller").primitives, "roller")
    assert len(outline) == 1
    pockets, angles = flute_pockets(part.parameters)
    assert len(pockets) == 8 and len(angles) == 8
    radius = part.parameters["roller_diameter"] / 2
    # the roller is the disk less the pockets (closed by their chords) and the rim segments above the chords
    theta = 2 * math.asin(part.parameters["flute_width"] / (2 * radius))
    segments = 8 * 0.5 * radius**2 * (theta - math.sin(theta))
    assert outline[0].area == pytest.approx(math.pi * radius**2 - sum(p.area for p in pockets) - segments,
                                            rel=2e-3)
    assert part.meter.omega < 0  # clockwise
    assert part.body("tongue").primitives[0].radius == pytest.approx(radius + part.parameters["tongue_gap"])


def test_deeper_flutes_hold_more():
    areas = [sum(p.area for p in flute_pockets(generate_part("fluted_roller", {"flute_depth": d}).parameters)[0])
             for d in (0.003, 0.004, 0.005)]
    assert areas[0] < areas[1] < areas[2]


def test_default_tongue_ends_past_the_lowest_point_over_a_wide_outlet():
    # a tongue reaching far up the rising side drags a packed layer along it into an outlet a couple of
    # granules wide, which buffers the flow and smooths the flute pulses away; the default lip sits just past
    # the lowest point and the outlet takes four of the design's 3.5 mm granules abreast
    part = generate_part("fluted_roller", {})
    assert -105 <= math.degrees(part.parameters["tongue_end_angle"]) <= -95
    y, left, right = part.release_line
    assert right - left >= 4 * 0.0035


def test_the_design_feeds_its_hopper_well_below_the_rim():
    # granules fed at the brim of a full hopper are bumped over its walls and fall outside the meter (the
    # run stops: a granule left the domain without crossing the release line); the inlet keeps two granules
    # and more below the rim
    from workbench.config import load_design
    from workbench.scene import part_for_design

    design = load_design(DESIGN)
    part = part_for_design(design)[0]
    rim = max(p[1] for body in part.bodies if body.name == "hopper" for prim in body.primitives
              for p in prim.endpoints)
    top = max(y for _, y in design.granular.inlet.region)
    assert rim - top >= 2 * largest_granule(design.granular)


def test_dxf_round_trip(tmp_path):
    from workbench.cad import export_dxf, import_dxf

    part = generate_part("fluted_roller", {"flute_profile": "rounded"})
    path = export_dxf(part, tmp_path / "fr.dxf")
    bodies, _ = import_dxf(path)
    assert {b.name for b in bodies} >= {"roller", "tongue", "seal", "hopper", "outlet"}


def _design(tmp_path: Path, parameters: dict | None = None, granular: dict | None = None) -> Path:
    data = yaml.safe_load(DESIGN.read_text())
    data["part"]["parameters"].update(parameters or {})
    data["granular"].update(granular or {})
    path = tmp_path / "design.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    return path


@pytest.mark.parametrize("parameters, granular, key, words", [
    ({"flute_depth": "14 mm"}, None, "flute_depth", "deeper than a 50 mm roller allows"),
    ({"tongue_gap": "4 mm"}, None, "tongue_gap", "largest granule"),
    ({"flute_profile": "involute"}, None, "flute_profile", "semicircular"),
    ({}, {"size": {"diameter": "6 mm", "std": "0.2 mm"}}, "tongue_gap", "largest granule (6.8 mm"),
])
def test_bad_input_names_the_key_and_exits_2(tmp_path, capsys, parameters, granular, key, words):
    path = _design(tmp_path, parameters, granular)
    code = main(["geometry", str(path), "--out", str(tmp_path / "out")]) if granular is None else \
        main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-video"])
    message = capsys.readouterr().err
    assert code == 2, message
    assert key in message and words in message and "Traceback" not in message


def test_the_default_design_passes_the_granule_check(tmp_path, capsys):
    assert main(["geometry", str(DESIGN), "--out", str(tmp_path)]) == 0


# -------------------------------------------------------------------------------- dosing, synthetic
def test_windowed_flow_and_cv_of_a_known_series():
    # 10 releases of 1 g per second for 4 s, then windows of 1 s: flow 10 g/s, CV 0
    times = np.arange(0.0, 4.0, 0.1) + 0.05
    flows = windowed_flow(times, np.full(len(times), 1e-3), 0.0, 4.0, 1.0)
    assert flows == pytest.approx(np.full(4, 1e-2))
    assert cv_percent(flows) == pytest.approx(0.0, abs=1e-9)
    # windows alternating 1 and 3 releases: mean 2, sample std sqrt(4/3) -> CV 57.735 %
    times = np.concatenate([[0.5], [1.2, 1.5, 1.8], [2.5], [3.2, 3.5, 3.8]])
    flows = windowed_flow(times, np.ones(len(times)), 0.0, 4.0, 1.0)
    assert flows.tolist() == [1, 3, 1, 3]
    assert cv_percent(flows) == pytest.approx(100 * math.sqrt(4 / 3) / 2)


def _pulsed(rng, rate, f, t1, depth):
    """A Poisson stream of ``rate`` per second whose intensity pulses by ``depth`` at ``f`` Hz, on [0, t1]."""
    n = rng.poisson((1 + depth) * rate * t1)
    cand = np.sort(rng.uniform(0.0, t1, n))
    return cand[rng.uniform(0, 1 + depth, n) < 1 + depth * np.cos(2 * np.pi * f * cand)]


def _even(rng, rate, t1):
    """An even stream, like granules leaving a packed bed one after another: a lattice of ``rate`` per second
    with each release jittered by up to a fifth of the spacing."""
    lattice = np.arange(0.0, t1, 1 / rate)
    return np.sort(lattice + rng.uniform(-0.2, 0.2, len(lattice)) / rate)


def test_flute_line_finds_the_pulse_frequency():
    rng = np.random.default_rng(3)
    f = 5.0  # flutes dump a burst every 0.2 s, spread by 20 ms
    bursts = np.arange(0.0, 20.0, 1 / f)
    times = np.sort(np.concatenate([b + rng.normal(0.0, 0.02, 6) for b in bursts]))
    line = flute_line(times, np.ones(len(times)), 1.0, 19.0, f)
    assert line["frequency"] == pytest.approx(f, abs=1 / 18)
    assert line["prominence"] > line["threshold"] == pytest.approx(math.log(90 / 0.01), abs=0.2)


def test_an_even_stream_has_no_flute_line_though_its_spectrum_rises():
    # granules leaving evenly at 70 /s, no pulsation: the spectrum's largest ordinate overall lies far above
    # the flute frequency (the even stream's power grows toward its granule rate), and the band around
    # z n / 60 shows no line beyond the threshold
    f, t0, t1 = 5.0, 1.0, 9.0
    hits = 0
    for seed in range(20):
        times = _even(np.random.default_rng(seed), 70.0, t1)
        ones = np.ones(len(times))
        line = flute_line(times, ones, t0, t1, f)
        hits += line["prominence"] > line["threshold"]
        freqs, power = flow_spectrum(times, ones, t0, t1, 100.0)
        assert freqs[np.argmax(power)] == pytest.approx(70.0, abs=1.0)
        # binned at 1/16 of the flute period (80 Hz sampling), the 70 Hz line folds to 10 Hz, near the band
        binned = windowed_flow(times, ones, t0, t1, 1 / (16 * f))
        folded = np.abs(np.fft.rfft((binned - binned.mean()) * np.hanning(len(binned)))) ** 2
        assert np.fft.rfftfreq(len(binned), 1 / (16 * f))[np.argmax(folded)] == pytest.approx(10.0, abs=0.5)
    assert hits <= 2


def test_flute_line_needs_granules_per_flute_passage():
    # a Poisson stream pulsing 30 % at 5 Hz over 3 s: at 40 granules/s (8 per flute passage) the line is
    # mostly below the threshold, at 400 /s it passes every time
    f, t0, t1 = 5.0, 1.0, 4.0

    def found(rate, seed):
        times = _pulsed(np.random.default_rng(seed), rate, f, t1, 0.3)
        line = flute_line(times, np.ones(len(times)), t0, t1, f)
        return abs(line["frequency"] - f) <= 1 / (t1 - t0) and line["prominence"] > line["threshold"]

    assert sum(found(40.0, s) for s in range(20)) < 10
    assert all(found(400.0, s) for s in range(20))


def test_batch_se_of_a_poisson_stream():
    # a Poisson stream of 20 releases per batch, 400 batches: relative SE of the mean 1 / sqrt(8000)
    rng = np.random.default_rng(7)
    times = np.sort(rng.uniform(0.0, 40.0, 8000))
    assert batch_se(times, np.ones(len(times)), 0.0, 40.0, 0.1) == pytest.approx(1 / math.sqrt(8000), rel=0.1)
    assert math.isnan(batch_se(times, np.ones(len(times)), 0.0, 0.25, 0.1))


def test_stagger_lowers_the_pulsation_cv_only_of_a_pulsed_stream():
    # the staggered meter against the same two-row split in phase: a stream pulsing 50 % at the flute
    # frequency comes out steadier staggered; one without pulsation the same within counting noise
    f, t1 = 5.0, 41.0
    kwargs = dict(t0=1.0, t1=t1, revolutions=20.0, rpm=30.0, flute_count=10, depth=0.004, working_length=0.03,
                  window=1.0, stagger=0.5)
    rng = np.random.default_rng(11)
    pulsed = _pulsed(rng, 400.0, f, t1, 0.5)
    m = dosing_indices(pulsed, np.full(len(pulsed), 1e-3), **kwargs)
    assert m["pulsation_cv"] < 0.6 * m["pulsation_cv_in_phase"]
    plain = np.sort(rng.uniform(0.0, t1, len(pulsed)))
    m = dosing_indices(plain, np.full(len(plain), 1e-3), **kwargs)
    assert m["pulsation_cv"] == pytest.approx(m["pulsation_cv_in_phase"], rel=0.1)


def test_stagger_by_half_a_pitch_halves_the_pulse_period():
    f = 5.0
    times = np.arange(0.0, 10.0, 1 / f) + 0.01  # one granule per flute passage
    t2, m2 = staggered(times, np.ones(len(times)), 0.5 / f)
    assert np.diff(t2) == pytest.approx(np.full(len(t2) - 1, 0.5 / f))
    assert m2.sum() == pytest.approx(len(times))
    plain = dosing_indices(times, np.full(len(times), 1e-3), t0=1.0, t1=9.0, revolutions=4.0, rpm=30.0,
                           flute_count=10, depth=0.004, working_length=0.03, window=1.0)
    stag = dosing_indices(times, np.full(len(times), 1e-3), t0=1.0, t1=9.0, revolutions=4.0, rpm=30.0,
                          flute_count=10, depth=0.004, working_length=0.03, window=1.0, stagger=0.5)
    assert stag["pulsation_cv"] < plain["pulsation_cv"]
    assert stag["discharge_per_rev"] == pytest.approx(plain["discharge_per_rev"], rel=0.03)


def test_discharge_per_revolution_and_per_metre_bookkeeping():
    # 40 releases of 2 g in 8 s at 30 rpm (4 revolutions): 20 g per rev from the slice, depth 4 mm
    times = np.linspace(1.1, 8.9, 40)
    result = dosing_indices(times, np.full(40, 2e-3), t0=1.0, t1=9.0, revolutions=4.0, rpm=30.0,
                            flute_count=10, depth=0.004, working_length=0.03, window=2.0)
    assert result["discharge_per_rev_per_m"] == pytest.approx(20.0 / 0.004)
    assert result["discharge_per_rev"] == pytest.approx(20.0 / 0.004 * 0.03)
    assert result["mean_flow_rate"] == pytest.approx(80.0 / 8.0 / 0.004 * 0.03)
    assert result["flute_frequency"] == pytest.approx(5.0)
    longer = dosing_indices(times, np.full(40, 2e-3), t0=1.0, t1=9.0, revolutions=4.0, rpm=30.0,
                            flute_count=10, depth=0.004, working_length=0.06, window=2.0)
    assert longer["discharge_per_rev"] == pytest.approx(2 * result["discharge_per_rev"])


def test_slice_depth_is_the_equivalent_diameter():
    rho, d = 1800.0, 0.0035
    masses = np.full(5, rho * math.pi * d**3 / 6)
    assert slice_depth(masses, rho) == pytest.approx(d)


def test_flute_fill_ratio_of_granules_in_one_flute():
    part = generate_part("fluted_roller", {"flute_count": 10})
    pockets, angles = flute_pockets(part.parameters)
    top = pockets[0]  # flute 0 at the top (90 deg); turn it to 0 deg (-90 deg, clockwise)
    c = top.centroid
    r = 0.001
    pos = np.array([[c.x, c.y]])
    turned = -math.pi / 2
    x, y = pos[0]
    pos_turned = np.array([[x * math.cos(turned) - y * math.sin(turned), x * math.sin(turned) + y * math.cos(turned)]])
    ratio = flute_fill_ratio(pos_turned, np.array([r]), pockets, angles, turned, (-0.5, 0.5))
    assert ratio == pytest.approx(math.pi * r * r / top.area)
    assert math.isnan(flute_fill_ratio(pos, np.array([r]), pockets, angles, 0.0, (-3.0, -2.9)))


def test_dosing_rejects_a_standing_roller():
    with pytest.raises(UserError, match="turning roller"):
        dosing_indices(np.zeros(0), np.zeros(0), t0=0.0, t1=1.0, revolutions=0.0, rpm=0.0, flute_count=10,
                       depth=0.004, working_length=0.03, window=0.5)


# ------------------------------------------------------------------------------------------ materials
@pytest.mark.parametrize("name", FERTILISERS)
def test_fertilisers_are_sourced_sized_and_practical(name):
    spec = get_material(name)
    info = material_info(name)
    assert {"density", "size", "shape", "restitution", "friction", "rolling_friction"} <= set(info["source"])
    assert 1200 <= spec.density <= 2100 and math.isfinite(spec.damage_force)
    size = info["size"]
    small = size.get("diameter", size.get("width"))
    mass = spec.density * math.pi * small**3 / 6
    collision_time = math.pi * math.sqrt(0.5 * mass / spec.stiffness)
    assert 5e-5 < collision_time < 1e-3


# ------------------------------------------------------------------------------- pipeline, short run
def test_short_run_reports_dosing_indices(tmp_path):
    import json

    code = main(["run", str(DESIGN), "--out", str(tmp_path), "--quiet", "--no-video",
                 "--set", "run.duration=0.6s", "--set", "analysis.transient=0.3s",
                 "--set", "analysis.flow_window=0.1s"])
    assert code == 0
    metrics = json.loads(next(tmp_path.glob("*/metrics.json")).read_text())
    for key in ("discharge_per_rev", "mean_flow_rate", "flow_cv", "pulsation_peak", "flute_frequency",
                "flute_fill_ratio", "meter_torque"):
        assert key in metrics
    assert "qualified_index" not in metrics  # seed-spacing indices are not a fertiliser meter's
    assert metrics["flute_frequency"] == pytest.approx(5.0)


# ------------------------------------------------------------------------ compare video: the flow strip
def test_flow_strip_under_each_fluted_panel():
    from workbench.compare import flow_series
    from workbench.config import load_design
    from workbench.render.compare import FlowSeries, compose_grid, flow_strip
    from workbench.scene import part_for_design

    series = FlowSeries(tuple(np.arange(0.05, 2.0, 0.1)), 0.5, 2.0)  # 10 releases per second
    centres, rates = series.rates(1.2)
    assert centres.tolist() == [0.25, 0.75] and rates == pytest.approx([10.0, 10.0])
    strip = flow_strip(series, 1.0, 200, 40, 11)
    ink = np.all(strip == (31, 119, 180), axis=2)
    columns = np.flatnonzero(ink.any(axis=0))
    # the curve runs from the first bin's centre (0.25 s) to the second's (0.75 s), x 8 ... 192 spanning 0 ... 2 s
    assert 8 + 184 * 0.25 / 2 - 3 <= columns.min() <= 8 + 184 * 0.25 / 2 + 3
    assert 8 + 184 * 0.75 / 2 - 3 <= columns.max() <= 8 + 184 * 0.75 / 2 + 3
    frames = [np.zeros((60, 200, 3), np.uint8)] * 2
    plain = compose_grid(frames, ["a", "b"], [{}, {}])
    grid = compose_grid(frames, ["a", "b"], [{}, {}], strips=[strip, None])
    assert grid.shape[0] - plain.shape[0] in (40, 41)  # one strip's height (the grid stays even)
    assert np.all(grid == (31, 119, 180), axis=2).any()

    design = load_design(DESIGN)
    flow = flow_series(design, part_for_design(design)[0], Path("no-such-run"))
    assert flow.bin_width == pytest.approx(60 / (10 * 30)) and flow.end == design.run.duration and flow.times == ()
    seeds = load_design(REPO / "designs" / "cell_wheel_meter.yaml")
    assert flow_series(seeds, part_for_design(seeds)[0], Path("no-such-run")) is None


# ------------------------------------------------------------------------------ validation case, setup
def test_validation_runs_are_valid_designs():
    from workbench.scene import part_for_design
    from workbench.validate.fluted import DEPTH_RPM, DEPTH_TURNS, DEPTHS, HIGH_SPEEDS, LOW_SPEEDS, TURNS, meter_design

    for rpm in LOW_SPEEDS + HIGH_SPEEDS:
        design = meter_design(rpm, TURNS)
        assert design.run.duration == pytest.approx(1.0 + TURNS * 60.0 / rpm)
        assert design.analysis.transient == pytest.approx(1.0)
        assert design.granular.inlet.rate >= 4.0 * rpm  # faster than the roller takes: a full hopper
    for depth in DEPTHS:
        design = meter_design(DEPTH_RPM, DEPTH_TURNS, overrides=(f"part.parameters.flute_depth={depth * 1000:g} mm",))
        assert part_for_design(design)[0].parameters["flute_depth"] == pytest.approx(depth)
        assert design.run.duration == pytest.approx(1.0 + DEPTH_TURNS * 60.0 / DEPTH_RPM)
