"""Dosing indices of a fertiliser meter (outer fluted roller): discharge per revolution, flow rate and its
steadiness, pulsation at the flute passing frequency, flute fill, drive loads (numpy only).

Discharged mass is measured like the seed meters' releases: every granule crossing the part's release line
downward is one release (`workbench.simulation.Sensors.releases`), weighed by its mass.

2D bookkeeping. The section is a slice one granule thick: its depth ``h`` is the mean volume-equivalent
diameter of the granules, (6 m / (pi rho))^(1/3) (a layer of spheres at the 2D packing's ~0.82 area fraction
in a slot one diameter deep fills ~0.55 of its volume, the poured bulk fraction of granular fertilisers).
Rates per metre of working length are the slice's divided by ``h``; the meter's are those times
``working_length``. The same holds for the drive torque and power of the roller.

Steadiness. Flow is the mass released in consecutive windows of ``window`` seconds after the transient,
divided by the window; its coefficient of variation (sample std, ddof = 1, over the mean) is the analogue
of the total-discharge stability CV (总排肥量稳定性变异系数) of the Chinese drill test standards, which
repeat fixed-duration collections. Confirmed: GB/T 9478-2005 is 谷物条播机 试验方法 (test methods for
drills sowing in lines, modified from ISO 7256-2:1984), and the fertiliser counterparts of ISO are
ISO 5690-1:1985 (full-width distributors) and ISO 5690-2:1984 (distributors in lines, a drill's fertiliser
meters); all three are test methods and set no limit. The limit applied here, at most 7.8 % for fertiliser
(``STABILITY_CV_LIMIT``), and the row-consistency limit of 13 % (各行排肥量一致性变异系数, comparing the rows
of a drill, which one meter cannot give) are the values commonly quoted for the Chinese quality-evaluation
standards (NY/T 1003-2006 施肥机械质量评价技术规范 is the one usually named); neither the values nor the
standard carrying them could be confirmed, so treat the limit as unconfirmed. ``pulsation_cv``
uses windows of a quarter of a flute passing period 60 / (z n): it sees the pulses the flutes make, which
long windows average away; with few granules per window much of it is counting noise. A poured granular
stream is not a Poisson one (granules leave a packed bed one after another, more evenly than at random),
so a Poisson estimate of that noise overstates it and cannot be subtracted; the flute pulsation is judged
instead against references that carry the same noise (below).

Pulsation spectrum. The periodogram of the mass flow is taken from the releases themselves (`flow_spectrum`;
binning first would alias the granule rate into the band). A granular stream's spectrum is not flat: an even
stream has little power at low frequencies and approaches the counting level above its granule rate, so the
largest ordinate of the whole spectrum says nothing about the flutes. `flute_line` looks in a band of +-50 %
around z n / 60 (below the second harmonic) for the largest ordinate and its prominence, that power over the
mean power of the band less the five bins around the peak; for a spectrum without a line the ordinates are
about exponentially distributed, so the largest of N band bins exceeds ln(N / 0.01) times the mean with about
1 % chance: that is ``pulsation_line_threshold``, the prominence a real line must pass.

Discharge per revolution carries a standard error ``discharge_per_rev_se`` from batch means: the mass of
each whole flute period of the record, their standard deviation over the square root of their number,
scaled to g/rev (it takes the batches as independent, which an evenly flowing bed is at least).

Staggered flutes (``stagger`` s > 0): two rows of half the working length, the second turned s pitches
behind; its discharge is the section's delayed by s / (z n) seconds. Each release then counts half its
mass at its time and half at the delayed time; the indices use [transient + delay, end], where both rows
contribute. Splitting each release into two halves lowers a windowed CV by counting alone, so the staggered
meter is compared with the same split done in phase (``pulsation_cv_in_phase``: the second row a whole
number of pitches behind, which is what straight flutes on two rows are): only the flutes' pulsation makes
the two differ.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.errors import UserError

DOSING_GENERATORS = ("fluted_roller",)
STABILITY_CV_LIMIT = 7.8  # %, total fertiliser discharge stability CV as commonly quoted (unconfirmed)
STABILITY_LABEL = "flow CV over windows (stability CV limit 7.8 %, as commonly quoted; unconfirmed)"


def slice_depth(masses: np.ndarray, density: float) -> float:
    """Depth (m) of the 2D slice: the mean volume-equivalent diameter of the granules."""
    masses = np.asarray(masses, dtype=float).reshape(-1)
    if len(masses) == 0 or not density > 0:
        raise UserError("the dosing analysis needs granules with a positive density (kg/m^3)")
    return float(np.mean((6.0 * masses / (math.pi * density)) ** (1.0 / 3.0)))


def staggered(times: np.ndarray, masses: np.ndarray, delay: float) -> tuple[np.ndarray, np.ndarray]:
    """Releases of two rows: each release half at its time and half ``delay`` later (delay 0: unchanged)."""
    times = np.asarray(times, dtype=float).reshape(-1)
    masses = np.asarray(masses, dtype=float).reshape(-1)
    if delay <= 0:
        return times, masses
    order = np.argsort(np.concatenate([times, times + delay]), kind="stable")
    return np.concatenate([times, times + delay])[order], np.concatenate([0.5 * masses, 0.5 * masses])[order]


def windowed_flow(times: np.ndarray, masses: np.ndarray, t0: float, t1: float, window: float) -> np.ndarray:
    """Mass flow (mass per second) in each whole window of ``window`` s from ``t0`` up to ``t1``."""
    if not window > 0:
        raise UserError(f"the flow window must be a positive time, got {window!r}; set analysis.flow_window")
    count = int(math.floor((t1 - t0) / window + 1e-9))
    if count < 1:
        return np.zeros(0)
    edges = t0 + window * np.arange(count + 1)
    mass, _ = np.histogram(np.asarray(times, dtype=float), bins=edges, weights=np.asarray(masses, dtype=float))
    return mass / window


def cv_percent(values: np.ndarray) -> float:
    """Coefficient of variation in % (sample std, ddof = 1); NaN for fewer than 2 values or a zero mean."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2 or not np.mean(values) > 0:
        return float("nan")
    return 100.0 * float(np.std(values, ddof=1) / np.mean(values))


def flow_spectrum(times: np.ndarray, masses: np.ndarray, t0: float, t1: float,
                  f_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Power spectrum of the mass flow over [t0, t1], taken from the releases themselves: the Fourier sum
    of the masses at their times under a Hann taper, at the frequencies k / (t1 - t0) for k = 2 ... up to
    ``f_max`` (where the taper's own transform vanishes, so the mean flow leaves nothing; a slow drift of
    the hopper level leaks only into the lowest few). (frequencies in Hz; power in kg^2.) Binning the
    releases first would fold every frequency above the bins' Nyquist into the band below it: a stream of
    a granule every 1/r s carries a line at r that aliases to |r - k / bin| (why this sum is used)."""
    times = np.asarray(times, dtype=float).reshape(-1)
    masses = np.asarray(masses, dtype=float).reshape(-1)
    span = t1 - t0
    keep = (times >= t0) & (times < t1)
    count = int(math.floor(f_max * span + 1e-9))
    if span <= 0 or count < 2:
        return np.zeros(0), np.zeros(0)
    freqs = np.arange(2, count + 1) / span
    phase = (times[keep] - t0) / span
    weight = masses[keep] * np.sin(np.pi * phase) ** 2  # Hann taper
    power = np.empty(len(freqs))
    for lo in range(0, len(freqs), 256):  # in blocks: frequencies x releases stays small
        arg = np.exp(-2j * np.pi * np.outer(freqs[lo:lo + 256], times[keep] - t0))
        power[lo:lo + 256] = np.abs(arg @ weight) ** 2
    return freqs, power


def flute_line(times: np.ndarray, masses: np.ndarray, t0: float, t1: float, f0: float,
               half_band: float = 0.5) -> dict[str, float]:
    """The flow spectrum's line near ``f0`` (Hz): ``frequency`` of the largest ordinate within
    (1 +- half_band) f0, its ``prominence`` (that power over the mean power of the band without the five
    bins around it) and the ``threshold`` a noise-only band's largest ordinate passes with about 1 %
    chance, ln(N / 0.01) for N band bins. NaN values when the record is too short for the band."""
    nan = {"frequency": float("nan"), "prominence": float("nan"), "threshold": float("nan")}
    freqs, power = flow_spectrum(times, masses, t0, t1, (1 + half_band) * f0)
    if len(freqs) == 0:
        return nan
    band = np.flatnonzero((freqs >= (1 - half_band) * f0) & (freqs <= (1 + half_band) * f0))
    if len(band) < 8 or not np.any(power[band] > 0):
        return nan
    top = band[np.argmax(power[band])]
    rest = band[np.abs(band - top) > 2]
    floor = float(np.mean(power[rest]))
    return {"frequency": float(freqs[top]), "prominence": float(power[top] / floor) if floor > 0 else float("inf"),
            "threshold": math.log(len(band) / 0.01)}


def batch_se(times: np.ndarray, masses: np.ndarray, t0: float, t1: float, period: float) -> float:
    """Relative standard error of the mean mass flow over [t0, t1] from batch means: the mass of each whole
    ``period`` (a flute period), std (ddof = 1) over sqrt(count) over their mean; NaN below 3 batches."""
    batches = windowed_flow(times, masses, t0, t1, period)
    if len(batches) < 3 or not batches.mean() > 0:
        return float("nan")
    return float(np.std(batches, ddof=1) / math.sqrt(len(batches)) / batches.mean())


def dosing_indices(times: np.ndarray, masses: np.ndarray, *, t0: float, t1: float, revolutions: float,
                   rpm: float, flute_count: int, depth: float, working_length: float, window: float,
                   stagger: float = 0.0) -> dict[str, float]:
    """The dosing indices of releases (``times`` s, ``masses`` kg) of one 2D slice between ``t0`` and ``t1``.

    ``revolutions`` the roller made in [t0, t1], its speed ``rpm``, ``flute_count`` z, slice ``depth`` (m),
    ``working_length`` (m), flow ``window`` (s), ``stagger`` (flute pitches). Masses in the result are in g.
    """
    if not (rpm > 0 and flute_count >= 1):
        raise UserError(f"the dosing analysis needs a turning roller (got {rpm!r} rpm) with at least one flute")
    flute_hz = flute_count * rpm / 60.0
    delay = stagger / flute_hz
    start = t0 + delay
    if t1 - start <= 0:
        raise UserError(f"no time left to analyse after the transient ({t0:g} s); run longer")
    quarter = 0.25 / flute_hz
    single_t, single_m = np.asarray(times, dtype=float).reshape(-1), np.asarray(masses, dtype=float).reshape(-1)
    # the same two-row split with the rows in phase (a whole number of pitches apart): straight flutes
    whole = math.ceil(stagger - 1e-12) / flute_hz if stagger > 0 else 0.0
    in_phase = staggered(single_t, single_m, whole)
    times, masses = staggered(single_t, single_m, delay)
    span = (t1 - start) / (t1 - t0)  # share of the revolutions inside the analysed interval
    inside = (times >= start) & (times < t1)
    grams = 1000.0 * float(np.sum(masses[inside]))
    per_metre = grams / depth
    revs = revolutions * span
    duration = t1 - start
    flows = windowed_flow(times, masses, start, t1, window)
    line = flute_line(times, masses, start, t1, flute_hz)
    common = max(start, t0 + whole)  # both pulsation CVs over the interval where all their rows contribute
    per_rev = per_metre * working_length / revs if revs > 0 else float("nan")
    return {
        "granules_discharged": int(np.count_nonzero((single_t >= start) & (single_t < t1))),
        "slice_depth": depth,
        "revolutions": revs,
        "discharge_per_rev_per_m": per_metre / revs if revs > 0 else float("nan"),  # g / (rev m)
        "discharge_per_rev": per_rev,  # g / rev
        "discharge_per_rev_se": per_rev * batch_se(times, masses, start, t1, 1.0 / flute_hz),
        "flow_rate_per_m": per_metre / duration,  # g / (s m)
        "mean_flow_rate": per_metre * working_length / duration,  # g / s
        "flow_window": window,
        "flow_windows": int(len(flows)),
        "flow_cv": cv_percent(flows),
        "flow_cv_limit": STABILITY_CV_LIMIT,
        "pulsation_cv": cv_percent(windowed_flow(times, masses, common, t1, quarter)),
        "pulsation_cv_in_phase": cv_percent(windowed_flow(*in_phase, common, t1, quarter)),
        "flute_frequency": flute_hz,
        "pulsation_peak": line["frequency"],
        "pulsation_peak_ratio": line["frequency"] / flute_hz,
        "pulsation_prominence": line["prominence"],
        "pulsation_line_threshold": line["threshold"],
    }


def flute_fill_ratio(position: np.ndarray, radius: np.ndarray, pockets: list, angles: tuple[float, ...],
                     turned: float, sector: tuple[float, float]) -> float:
    """Share of the flutes' area covered by granules (disk areas of the granules whose centre lies in a
    flute) for the flutes whose centre lies in ``sector`` (lo, hi) rad, world angles, with the roller
    turned by ``turned`` rad from its drawn pose; NaN when no flute is in the sector."""
    import shapely
    from shapely import affinity

    lo, hi = sector
    p = np.asarray(position, dtype=float).reshape(-1, 2)
    r = np.asarray(radius, dtype=float).reshape(-1)
    covered = area = 0.0
    for pocket, angle in zip(pockets, angles):
        where = math.atan2(math.sin(angle + turned), math.cos(angle + turned))
        if not lo <= where <= hi:
            continue
        poly = affinity.rotate(pocket, turned, origin=(0.0, 0.0), use_radians=True)
        inside = shapely.contains_xy(poly, p[:, 0], p[:, 1])
        covered += float(np.sum(math.pi * r[inside] ** 2))
        area += poly.area
    return covered / area if area > 0 else float("nan")


def dosing_metrics(sim) -> tuple[dict[str, float | int], list[str]]:
    """The dosing indices of a finished fluted-roller Simulation, plus the meter's drive torque and power
    (from the slice's, scaled by working_length / slice depth) when the run has time-series rows."""
    from workbench.geometry.generators.fluted_roller import flute_pockets

    design, info, eng = sim.design, sim.info, sim.engine
    v = info.part.parameters
    st = eng.state()
    warnings: list[str] = []
    transient, end = design.analysis.transient, sim.time
    roller = info.part.body("roller").motion
    rpm = abs(roller.omega) * 60.0 / (2 * math.pi)
    revolutions = abs(roller.angle(end) - roller.angle(transient)) / (2 * math.pi)
    depth = slice_depth(st["mass"], info.seed_material.density)
    ids = np.array([r[1] for r in sim.sensors.releases], dtype=int)
    times = np.array([r[0] for r in sim.sensors.releases], dtype=float)
    masses = st["mass"][ids] if len(ids) else np.zeros(0)
    m: dict[str, float | int] = dosing_indices(
        times, masses, t0=transient, t1=end, revolutions=revolutions, rpm=rpm, flute_count=v["flute_count"],
        depth=depth, working_length=v["working_length"], window=design.analysis.flow_window,
        stagger=v["stagger"])
    m.update(roller_rpm=rpm, flute_count=v["flute_count"], working_length=v["working_length"])
    if m["flow_windows"] < 3:
        warnings.append(f"the flow CV rests on {m['flow_windows']} windows of {m['flow_window']:g} s; run "
                        "longer or shorten analysis.flow_window")
    pockets, angles = flute_pockets(v)
    alive = st["alive"].astype(bool)
    m["flute_fill_ratio"] = flute_fill_ratio(st["position"][alive], st["radius"][alive], pockets, angles,
                                             roller.angle(end), (v["tongue_end_angle"], 0.0))
    rows = sim.sensors.rows
    if rows:
        keep = [r for r in rows if r["time"] >= transient] or rows
        scale = v["working_length"] / depth
        m["meter_torque"] = scale * float(np.mean([r["roller.torque"] for r in keep]))
        m["meter_power"] = scale * float(np.mean([r["roller.power"] for r in keep]))
    return m, warnings


# rows for the end-of-run table (key, label, unit, format), shown when present
DOSING_TABLE = (
    ("discharge_per_rev", "discharge per revolution", "g/rev", "{:.3g}"),
    ("discharge_per_rev_per_m", "discharge per rev per metre", "g/(rev m)", "{:.4g}"),
    ("mean_flow_rate", "mean flow rate", "g/s", "{:.3g}"),
    ("flow_cv", "flow CV (stability; 7.8 % limit unconfirmed)", "%", "{:.1f}"),
    ("pulsation_cv", "pulsation CV (1/4 flute period)", "%", "{:.1f}"),
    ("pulsation_peak", "flow spectrum peak near z n/60", "Hz", "{:.2f}"),
    ("pulsation_prominence", "  its prominence (a line needs > threshold)", "", "{:.1f}"),
    ("pulsation_line_threshold", "  prominence threshold (1 % false alarm)", "", "{:.1f}"),
    ("flute_frequency", "flute passing frequency z n/60", "Hz", "{:.2f}"),
    ("flute_fill_ratio", "flute fill ratio", "", "{:.2f}"),
    ("meter_torque", "meter drive torque", "N m", "{:.3g}"),
    ("meter_power", "meter drive power", "W", "{:.3g}"),
)

__all__ = ["DOSING_GENERATORS", "DOSING_TABLE", "STABILITY_CV_LIMIT", "batch_se", "cv_percent", "dosing_indices",
           "dosing_metrics", "flow_spectrum", "flute_fill_ratio", "flute_line", "slice_depth", "staggered",
           "windowed_flow"]
