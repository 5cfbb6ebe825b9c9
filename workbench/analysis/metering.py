"""Seed-spacing quality of a precision meter, by two labelled definitions, plus stalls and per-cell fill.

The meter drops seeds at release times t_i; with forward speed v the in-row spacings are
x_i = v (t_{i+1} - t_i), N of them. X_ref is the theoretical spacing 60 v / (n z) (wheel speed n in rpm,
z cells). Both definitions sort spacings into the same classes (ISO 7256-1:1984 "Sowing equipment -- Test
methods -- Part 1: Single seed drills (precision drills)"; Kachman and Smith 1995, "Alternative measures of
accuracy in plant spacing for planters using single seed metering", Transactions of the ASAE 38(2):379-387,
summarised e.g. by Iowa State University Extension, "Plant uniformity measurements",
https://crops.extension.iastate.edu/encyclopedia/plant-uniformity-measurements):
multiples x <= 0.5 X_ref, qualified (singles) 0.5 X_ref < x <= 1.5 X_ref, misses x > 1.5 X_ref, where a miss
spacing in (k - 0.5, k + 0.5] X_ref holds k - 1 skipped seeds (single, double, triple skips).

ISO 7256-1 spacing shares (``qualified_index``, ``multiple_index``, ``miss_index``; Kachman and Smith's A,
D, M and C) -- each class as a share of the N measured spacings:

* n1 = #(x <= 0.5 X_ref): multiple index D = 100 n1 / N
* n2 = #(x > 1.5 X_ref): miss index M = 100 n2 / N
* n' = #(0.5 X_ref < x <= 1.5 X_ref): quality-of-feed (qualified) index A = 100 - D - M = 100 n' / N
* precision C = 100 s2 / X_ref, s2 the sample standard deviation (ddof = 1) of the n' qualified spacings.

One long gap is one spacing, so a meter that stops for many cell intervals loses one spacing of N: a 3.9 s
stall of a 72-cell run moves A by a few percent only.

GB/T 6973-2005 "单粒(精密)播种机试验方法" (Testing methods of single seed drills (precision drills), a
modified adoption of ISO 7256-1:1984) reports 合格指数 (qualified), 重播指数 (multiple) and 漏播指数 (miss)
against the theoretical number of spacings N' (理论粒距数) of the sampled row length rather than the
measured N (``gbt_qualified_index``, ``gbt_multiple_index``, ``gbt_miss_index``):

* N' = round(L / X_ref), L the analysed row length: v (t_end - transient) when the end of the run is known,
  else the span from the first to the last release
* multiples D' = 100 n1 / N' (n1 as above)
* misses M' = 100 m / N', m the skipped seeds: k - 1 for every gap of about k X_ref (k = round(x / X_ref),
  x > 1.5 X_ref); the gaps from the start of the window to the first release and from the last release to
  the end count as gaps too (a workbench convention: the window ends stand in for seeds), so each end adds
  at most one seed of error
* qualified A' = 100 - D' - M' (not below 0)
* the coefficient of variation of the qualified spacings, s2 / mean(qualified), as ``cv_qualified``
  (变异系数; labelled ``CV_LABEL``).

With no gap and no multiple both definitions give A = 100 %; they part as soon as the meter skips several
cells in a row, and a stall -- a gap longer than ``stall_factor`` X_ref (default 3) -- is listed with its
start time and duration (``stalls``). Fewer spacings than ``min_spacings`` (ISO 7256-1 asks for 250) add a
warning with the Wilson 95 % interval of the qualified share.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from workbench.errors import UserError
from workbench.geometry import MeterInfo

CV_LABEL = "CV of qualified spacings (Chinese-paper convention)"
ISO_LABEL = "ISO 7256-1 spacing shares (of the N measured spacings)"
GBT_LABEL = "GB/T 6973 (against the theoretical number of spacings N')"
STALL_FACTOR = 3.0  # a gap longer than this many X_ref is a stall


@dataclass(frozen=True)
class Stall:
    """No release for ``duration`` s from ``start`` s; ``open``: the run ended before a seed came again."""

    start: float
    duration: float
    missed: int  # seeds the gap holds (k - 1 for a gap of about k X_ref)
    open: bool = False

    def text(self) -> str:
        end = "until the end" if self.open else f"to {self.start + self.duration:.2f} s"
        return f"{self.duration:.2f} s from {self.start:.2f} s {end} (~{self.missed} seeds missed)"


@dataclass
class MeteringResult:
    n_releases: int  # releases after the transient
    n_spacings: int  # N
    x_ref: float  # m
    qualified_index: float  # A, %  (ISO 7256-1: share of the N spacings)
    multiple_index: float  # D, %
    miss_index: float  # M, %
    precision: float  # C = s(qualified)/X_ref, %
    cv_qualified: float  # s(qualified)/mean(qualified), % -- CV_LABEL
    mean_spacing: float  # m, mean of all spacings
    warnings: list[str] = field(default_factory=list)
    per_cell: dict | None = None  # cell_fill_stats result when the meter geometry was given
    n_theoretical: int = 0  # N', theoretical spacings in the analysed row length
    missed_seeds: int = 0  # m, seeds the gaps hold
    gbt_qualified_index: float = float("nan")  # A', % of N'
    gbt_multiple_index: float = float("nan")  # D', % of N'
    gbt_miss_index: float = float("nan")  # M', % of N'
    qualified_interval: tuple[float, float] = (float("nan"), float("nan"))  # Wilson 95 % interval of A, %
    stalls: list[Stall] = field(default_factory=list)
    stall_factor: float = STALL_FACTOR

    @property
    def stalled(self) -> bool:
        return bool(self.stalls)


def theoretical_spacing(forward_speed: float, wheel_rpm: float, cell_count: int) -> float:
    """X_ref = 60 v / (n z) in m, for forward speed v (m/s), wheel speed n (rpm) and z cells."""
    if not (forward_speed > 0 and wheel_rpm != 0 and cell_count >= 1):
        raise UserError("theoretical spacing needs forward_speed > 0 m/s, a non-zero wheel speed (rpm) and at "
                        f"least one cell; got v = {forward_speed!r}, n = {wheel_rpm!r}, z = {cell_count!r}")
    return 60.0 * forward_speed / (abs(wheel_rpm) * cell_count)


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (in %) of a share of ``successes`` in ``n`` trials; NaNs for n = 0."""
    if n <= 0:
        return float("nan"), float("nan")
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return 100.0 * max(0.0, centre - half), 100.0 * min(1.0, centre + half)


def _skipped(gaps: np.ndarray, x_ref: float) -> np.ndarray:
    """Seeds a gap of length x holds: round(x / X_ref) - 1 for x > 1.5 X_ref, else 0."""
    return np.where(gaps > 1.5 * x_ref, np.rint(gaps / x_ref) - 1, 0).astype(np.int64)


def metering_indices(release_times: np.ndarray, forward_speed: float, x_ref: float, transient: float = 0.0,
                     min_spacings: int = 250, meter: MeterInfo | None = None,
                     t_end: float | None = None, stall_factor: float = STALL_FACTOR) -> MeteringResult:
    """Both sets of indices of the releases at or after ``transient`` (and, given ``t_end``, up to it).

    See the module docstring for the definitions. ``t_end`` (the end of the run, or the time of a video
    frame for running values) closes the analysed window: releases after it are ignored and the gap up to
    it counts for the GB/T indices and the stalls. Warns when fewer than ``min_spacings`` spacings back the
    indices and when the meter stalled. Given ``meter``, ``per_cell`` holds `cell_fill_stats`.
    """
    if not (forward_speed > 0 and x_ref > 0):
        raise UserError(f"metering analysis needs forward_speed > 0 m/s and x_ref > 0 m, got {forward_speed!r} "
                        f"and {x_ref!r}; check run.forward_speed and the meter speed")
    if not stall_factor > 1.5:
        raise UserError(f"stall_factor = {stall_factor!r}: a stall must be longer than a miss spacing; "
                        "use more than 1.5 (X_ref), e.g. 3")
    times = np.sort(np.asarray(release_times, dtype=float).reshape(-1))
    times = times[times >= transient]
    if t_end is not None:
        times = times[times <= t_end]
    spacings = forward_speed * np.diff(times)
    n = len(spacings)
    warnings: list[str] = []
    multiple = spacings <= 0.5 * x_ref
    miss = spacings > 1.5 * x_ref
    qualified = spacings[~multiple & ~miss]
    if n == 0:
        d = m = a = float("nan")
    else:
        d, m = 100.0 * multiple.sum() / n, 100.0 * miss.sum() / n
        a = 100.0 - d - m
    interval = wilson_interval(len(qualified), n)
    if n < min_spacings:
        shown = (f" (qualified index {a:.1f} %, 95 % interval {interval[0]:.1f}-{interval[1]:.1f} %)" if n else "")
        warnings.append(f"few spacings: N = {n} < {min_spacings}, indices uncertain{shown}; run longer for "
                        f">= {min_spacings} spacings")
    if len(qualified) >= 2:
        s2 = float(np.std(qualified, ddof=1))
        precision, cv = 100.0 * s2 / x_ref, 100.0 * s2 / float(np.mean(qualified))
    else:
        precision = cv = float("nan")
        if n:
            warnings.append(f"only {len(qualified)} qualified spacing(s): precision and CV are undefined")

    # GB/T 6973: against the theoretical number of spacings of the analysed row length
    x_ref_time = x_ref / forward_speed
    window_start = transient
    gap_starts, gaps = list(times[:-1]), list(spacings)  # gaps as (start time, length in m)
    open_gap = [False] * n
    if t_end is not None:
        length = forward_speed * (t_end - transient)
        if len(times):
            gap_starts = [window_start] + gap_starts + [float(times[-1])]
            gaps = [forward_speed * (times[0] - window_start)] + gaps + [forward_speed * (t_end - times[-1])]
            open_gap = [False] + open_gap + [True]
        else:
            gap_starts, gaps, open_gap = [window_start], [length], [True]
    else:
        length = float(forward_speed * (times[-1] - times[0])) if len(times) >= 2 else 0.0
    gap_array = np.asarray(gaps, dtype=float)
    skipped = _skipped(gap_array, x_ref)
    if t_end is not None and not len(times):
        skipped = np.array([int(round(length / x_ref))])  # no seed at all: every theoretical seed was missed
    n_theory = int(round(length / x_ref)) if length > 0 else 0
    missed = int(skipped.sum())
    if n_theory > 0:
        gd, gm = 100.0 * int(multiple.sum()) / n_theory, 100.0 * missed / n_theory
        ga = max(0.0, 100.0 - gd - gm)
    else:
        gd = gm = ga = float("nan")
    stalls = [Stall(float(s), float(g / forward_speed), int(k), bool(o))
              for s, g, k, o in zip(gap_starts, gap_array, skipped, open_gap) if g > stall_factor * x_ref]
    if stalls:
        longest = max(stalls, key=lambda st: st.duration)
        warnings.append(
            f"meter stalled: {len(stalls)} gap(s) over {stall_factor:g} X_ref ({stall_factor * x_ref_time:.2f} s), "
            f"longest {longest.text()}; the ISO 7256-1 shares count each gap as one miss spacing, the GB/T 6973 "
            f"indices count the {missed} missed seeds")

    per_cell = None
    if meter is not None:
        end = t_end if t_end is not None else (float(times[-1]) if len(times) else transient)
        per_cell = cell_fill_stats(release_times, meter, transient, end)
    return MeteringResult(
        n_releases=len(times), n_spacings=n, x_ref=float(x_ref), qualified_index=float(a), multiple_index=float(d),
        miss_index=float(m), precision=precision, cv_qualified=cv,
        mean_spacing=float(np.mean(spacings)) if n else float("nan"), warnings=warnings, per_cell=per_cell,
        n_theoretical=n_theory, missed_seeds=missed, gbt_qualified_index=float(ga), gbt_multiple_index=float(gd),
        gbt_miss_index=float(gm), qualified_interval=interval, stalls=stalls, stall_factor=float(stall_factor),
    )


class RunningIndices:
    """The indices of the releases up to a time ``t`` (``at(t)``), for videos that show them as they form.

    ``at(t)`` is None before the transient ends (no index is defined yet)."""

    def __init__(self, release_times, forward_speed: float, x_ref: float, transient: float = 0.0,
                 meter: MeterInfo | None = None, stall_factor: float = STALL_FACTOR):
        self.times = np.sort(np.asarray(release_times, dtype=float).reshape(-1))
        self.forward_speed, self.x_ref, self.transient = forward_speed, x_ref, transient
        self.meter, self.stall_factor = meter, stall_factor

    def at(self, t: float) -> MeteringResult | None:
        if t <= self.transient:
            return None
        return metering_indices(self.times[self.times <= t], self.forward_speed, self.x_ref, self.transient,
                                min_spacings=0, meter=self.meter, t_end=t, stall_factor=self.stall_factor)


def cell_passage_times(meter: MeterInfo, t_start: float, t_end: float,
                       wheel_angle: Callable[[float], float] | None = None) -> np.ndarray:
    """Sorted times in [t_start, t_end] at which any cell centre passes the discharge angle.

    A cell at angle a_k (t = 0) is at a_k + theta(t), theta the integral of omega: ``wheel_angle`` when
    given (e.g. ``Motion.angle`` with a spin-up ramp), else omega t.
    """
    if meter.omega == 0 and wheel_angle is None:
        raise UserError(f"meter body {meter.wheel_body!r} does not rotate (omega = 0): no cell ever passes "
                        "the discharge point; give the wheel a speed")
    period = 2 * math.pi / max(abs(meter.omega), 1e-12)
    # omega t is linear: its two end points interpolate exactly; a ramped angle is sampled finely
    samples = 2 if wheel_angle is None else max(2, int(math.ceil((t_end - t_start) / period * 720)) + 1)
    t = np.linspace(t_start, t_end, samples)
    theta = np.array([wheel_angle(x) for x in t]) if wheel_angle else meter.omega * t
    sign = 1.0 if theta[-1] >= theta[0] else -1.0
    theta = sign * theta  # increasing
    passages = []
    for a in meter.cell_angles:
        # cell angle a + sign*theta' == discharge (mod 2 pi)  <=>  theta' = sign*(discharge - a) + 2 pi m
        base = sign * (meter.discharge_angle - a)
        m = np.arange(math.ceil((theta[0] - base) / (2 * math.pi)), math.floor((theta[-1] - base) / (2 * math.pi)) + 1)
        passages.append(np.interp(base + 2 * math.pi * m, theta, t))
    return np.sort(np.concatenate(passages)) if passages else np.zeros(0)


def cell_fill_stats(release_times: np.ndarray, meter: MeterInfo, transient: float, t_end: float,
                    wheel_angle: Callable[[float], float] | None = None) -> dict:
    """Count cells that released 0, 1 or 2+ seeds between ``transient`` and ``t_end``.

    Seeds reach the release line a fall time after their cell passes the discharge angle. The fall time
    is estimated (modulo the cell interval, which leaves the counts unchanged) as the circular median of
    each release's lag behind the latest passage; every release is then assigned to the passage nearest
    (release time - fall time). Only passages whose seeds land inside [transient, t_end] are counted.
    """
    times = np.sort(np.asarray(release_times, dtype=float).reshape(-1))
    times = times[(times >= transient) & (times <= t_end)]
    lead = 2 * math.pi / max(abs(meter.omega), 1e-12)  # one turn of history covers any fall time modulo cells
    passages = cell_passage_times(meter, max(0.0, transient - lead), t_end, wheel_angle)
    if len(passages) < 2:
        return {"empty": 0, "single": 0, "multiple": 0, "cells_passed": 0, "fall_time_offset": float("nan")}
    offset = 0.0
    if len(times):
        prev = np.clip(np.searchsorted(passages, times, side="right") - 1, 0, len(passages) - 2)
        interval = passages[prev + 1] - passages[prev]
        phase = 2 * math.pi * (times - passages[prev]) / interval  # lag as an angle within the interval
        centre = math.atan2(np.mean(np.sin(phase)), np.mean(np.cos(phase)))
        relative = np.angle(np.exp(1j * (phase - centre)))  # in (-pi, pi] around the centre
        offset_phase = (centre + float(np.median(relative))) % (2 * math.pi)
        offset = offset_phase / (2 * math.pi) * float(np.median(np.diff(passages)))
    shifted = times - offset
    right = np.clip(np.searchsorted(passages, shifted), 1, len(passages) - 1)
    nearest = np.where(shifted - passages[right - 1] <= passages[right] - shifted, right - 1, right)
    counted = (passages + offset >= transient) & (passages + offset <= t_end)
    seeds_per_passage = np.bincount(nearest, minlength=len(passages))[counted]
    return {
        "empty": int(np.sum(seeds_per_passage == 0)),
        "single": int(np.sum(seeds_per_passage == 1)),
        "multiple": int(np.sum(seeds_per_passage >= 2)),
        "cells_passed": int(len(seeds_per_passage)),
        "fall_time_offset": float(offset),
    }


def damage_rate(peak_force: np.ndarray, threshold: float) -> float:
    """Percentage of seeds whose peak contact force exceeds ``threshold`` (N); NaN when there are no seeds."""
    forces = np.asarray(peak_force, dtype=float).reshape(-1)
    if not threshold > 0:
        raise UserError(f"damage threshold must be a positive force in N, got {threshold!r}; "
                        "set the seed material's damage_force")
    if len(forces) == 0:
        return float("nan")
    return 100.0 * float(np.sum(forces > threshold)) / len(forces)


__all__ = ["CV_LABEL", "GBT_LABEL", "ISO_LABEL", "MeteringResult", "RunningIndices", "STALL_FACTOR", "Stall",
           "cell_fill_stats", "cell_passage_times", "damage_rate", "metering_indices", "theoretical_spacing",
           "wilson_interval"]
