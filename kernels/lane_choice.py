"""How many lanes the next launch of a lanes engine runs (host side of the lanes stepper, no Taichi).

A lane of ``LanesMixin._step_lanes`` (kernels/lanes.py) that waits for another one spins: it cannot sleep
inside a kernel. On a host whose cores are busy with other work, the lane it waits for may not be running at
all, and the spinning lane takes the core it needs, so the lanes can end up slower than one thread. Every
lane count gives the same results bit for bit, so the choice changes the speed only. The rules:

- The first launch after construction or a load runs on all lanes. A load goes on from the choice of the
  scene before (``after``): the host did not change with the scene. So when that choice ran fewer lanes and
  the first launch stops (the host is still busy), the lanes, hold and next probe are those of before the
  load; when it does not stop, all lanes run from there as after a switch.
- A launch on one lane runs until the next probe is due (as long as the caller asks for), as the serial
  stepper's launches do; one on more lanes lasts at most LAUNCH seconds (at its rate), so the choice is
  revisited that often.
- The step time of each lane count is the mean over its launches of the last WINDOW seconds. The first launch
  after construction or a load, and any the engine says compiled a kernel, are not timed (they stand in only
  while no timed launch of that lane count exists); a probe waits for a timed launch of the current choice.
  A launch on a lane count without a step time yet is sized at the slowest step time of the others.
- After ``hold`` seconds on one lane count, one launch of PROBE seconds runs the other one (half or twice the
  lanes): fewer lanes are timed while more run, so the comparison is as fresh as the hold, and more lanes are
  tried again while fewer run. The lanes are kept, or taken, only when they are MARGIN faster per step than
  fewer lanes; otherwise fewer lanes run (they leave cores to the rest of the host). A probe that confirms the
  current choice doubles the hold (up to HOLD_MAX), so probes cost little once the host is steady; a switch
  starts again from HOLD_MIN. A probe that compiled a kernel compares nothing: the next launch probes again.
- The kernel itself stops a launch when a lane has spun past its budget (``_lanes_go_on``): the next launches
  then run on half the lanes at once; a probe of more lanes that stops or loses counts as a stop too.
- On a loaded host a launch on more lanes costs far more than its steps (a step whose lanes wait for a lane
  the host does not run takes many scheduler slices, and a launch stops only between steps), however short
  it is meant to be. So whatever a stop or a losing probe cost beyond fewer lanes' time for its steps, the
  hold after it is at least that loss over PROBE_SHARE (up to HOLD_MAX): such losses take at most about
  PROBE_SHARE of the time.
"""
from __future__ import annotations

import time
from collections import deque
from typing import Callable

HOLD_MIN = 0.25  # s on one lane count after a switch before the other is probed (doubling while it loses)
HOLD_MAX = 16.0  # s: the longest hold, so a host that became free (or busy) is noticed soon
PROBE = 0.05  # s: the length of a probe launch on the other lane count (at the current count's rate)
PROBE_SHARE = 0.02  # the most of the time that stops and lost probes may cost (their loss sets the hold)
LAUNCH = 0.25  # s: the longest launch on more than one lane
WINDOW = 1.0  # s of the latest launches on one lane count that its step time is the mean of
MARGIN = 0.03  # more lanes must be this much faster per step than fewer to be kept (fewer free cores)


class LaneChoice:
    def __init__(self, lanes: int, clock: Callable[[], float] = time.perf_counter,
                 after: LaneChoice | None = None):
        self.most = max(1, int(lanes))
        self.clock = clock
        self.lanes = self.most  # lanes of the next launch unless a probe is due
        self.hold = HOLD_MIN
        self.since = clock()  # when the current choice was last switched to or confirmed
        self.resume: tuple[int, float, float] | None = None  # (lanes, hold, since) of before the load
        if after is not None and after.most == self.most and after.clock == clock:
            self.hold, self.since = after.hold, after.since
            if after.lanes < self.most:
                self.resume = after.lanes, after.hold, after.since
        self.probing: int | None = None  # lanes of the launch handed out, if it is a probe
        self.first = True  # no launch recorded yet
        self.untimed: dict[int, float] = {}  # lanes -> seconds per step of its latest untimed launch
        self.launches: dict[int, deque[tuple[float, int, float]]] = {}  # lanes -> (when, steps, seconds)
        self.stops = 0  # launches cut short and probes of more lanes lost so far (for benches and tests)
        self.probes = 0  # probe launches handed out so far

    def next(self, steps: int) -> tuple[int, int]:
        """(lanes, steps) of the next launch of up to ``steps`` steps."""
        self.probing = None
        if self.most == 1:
            return 1, steps
        per = self._time(self.lanes)
        if per is None:  # no step time of this lane count yet: the slowest of the others
            per = max((t for t in map(self._time, {*self.launches, *self.untimed}) if t is not None), default=None)
        wait = self.since + self.hold - self.clock()
        if not self.first and wait <= 0.0 and self.step_time(self.lanes) is not None:
            self.probing = self._other()
            self.probes += 1
            return self.probing, _steps(steps, PROBE, per)
        return self.lanes, _steps(steps, wait if self.lanes == 1 and wait > 0.0 else LAUNCH, per)

    def record(self, lanes: int, steps: int, seconds: float, stopped: bool, timed: bool = True) -> None:
        """A launch on ``lanes`` lanes ran ``steps`` steps in ``seconds``; ``stopped``: the kernel cut it short;
        ``timed``: False for a launch that compiled a kernel."""
        now = self.clock()
        probe, self.probing = self.probing == lanes, None
        mine = self._time(self.lanes)  # the current choice's time before this launch counts
        timed, self.first = timed and not self.first, False
        if timed and steps > 0:
            self.launches.setdefault(lanes, deque()).append((now, steps, seconds))
        elif steps > 0:
            self.untimed[lanes] = seconds / steps
        resume, self.resume = self.resume, None
        if lanes > 1 and stopped and resume is not None:  # still busy: as before the load
            self.stops += 1
            self.lanes, self.hold, self.since = resume
            return
        if resume is not None:  # the first launch on all lanes did not stop: they run from here
            self._switch(self.most, now, HOLD_MIN, 0.0)
            return
        if lanes > 1 and stopped:  # a lane spun past its budget
            self.stops += 1
            fewer = max(1, lanes // 2)
            base = self._time(fewer)
            lost = seconds - steps * base if base is not None else 0.0
            self._switch(fewer, now, 2.0 * self.hold if probe else HOLD_MIN, lost)
            return
        if not probe or not timed or steps <= 0 or mine is None:
            return
        theirs = seconds / steps
        more_wins = theirs < (1.0 - MARGIN) * mine if lanes > self.lanes else mine < (1.0 - MARGIN) * theirs
        if (lanes > self.lanes) == more_wins:  # the probed lane count is the better one
            self._switch(lanes, now, HOLD_MIN, 0.0)
        else:
            if lanes > self.lanes:  # a probe of more lanes lost
                self.stops += 1
            self._switch(self.lanes, now, 2.0 * self.hold, seconds - steps * mine)

    def step_time(self, lanes: int) -> float | None:
        """Seconds per step on ``lanes`` lanes: the mean over its launches of the last WINDOW seconds (at
        least its latest launch), or None before any launch of it was timed."""
        got = self.launches.get(lanes)
        if not got:
            return None
        now = self.clock()
        while len(got) > 1 and now - got[0][0] > WINDOW:
            got.popleft()
        steps = sum(s for _, s, _ in got)
        return sum(t for _, _, t in got) / steps if steps else None

    def _time(self, lanes: int) -> float | None:
        got = self.step_time(lanes)
        return got if got is not None else self.untimed.get(lanes)

    def _other(self) -> int:
        return max(1, self.lanes // 2) if self.lanes == self.most else min(self.most, 2 * self.lanes)

    def _switch(self, lanes: int, now: float, hold: float, lost: float) -> None:
        """Run ``lanes`` lanes from now on for ``hold`` seconds, or long enough that ``lost`` (what the launch
        just recorded cost beyond the time of the lanes that run now) is PROBE_SHARE of it, up to HOLD_MAX."""
        self.hold = min(HOLD_MAX, max(hold, lost / PROBE_SHARE))
        self.lanes = lanes
        self.since = now


def _steps(steps: int, seconds: float, per: float | None) -> int:
    """``steps``, cut to about ``seconds`` at ``per`` seconds a step when that is known (at least one)."""
    if per is None or per <= 0.0:
        return steps
    return max(1, min(steps, int(seconds / per)))
