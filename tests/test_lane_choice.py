"""The lanes stepper's choice of lane count (kernels/lane_choice.py) on a fake clock: launches bounded in time,
fresh probes of the other lane count, windowed step times, holds that grow while a choice is confirmed and
with what stops and lost probes cost, and a choice that goes on across loads."""
from __future__ import annotations

import pytest

from kernels.lane_choice import HOLD_MAX, HOLD_MIN, LAUNCH, MARGIN, PROBE, PROBE_SHARE, WINDOW, LaneChoice


class Host:
    """A fake clock and a fake engine: each launch advances the clock by its steps times the step time of
    its lane count on this host (``per``), and the choice records it."""

    def __init__(self, lanes: int, per: dict[int, float]):
        self.now = 0.0
        self.per = dict(per)
        self.choice = LaneChoice(lanes, clock=self.clock)
        self.ran: list[tuple[int, int]] = []
        self.probe_lost = 0.0  # what the probes took beyond the time of the faster lane count

    def clock(self) -> float:
        return self.now

    def load(self) -> None:
        """A scene loaded into the engine: a new choice that goes on from the one before."""
        self.choice = LaneChoice(self.choice.most, clock=self.clock, after=self.choice)

    def launch(self, steps: int, stop_after: int | None = None) -> tuple[int, int]:
        lanes, steps = self.choice.next(steps)
        probe = self.choice.probing is not None
        done = steps if stop_after is None or lanes == 1 else min(steps, stop_after)
        seconds = done * self.per[lanes]
        self.now += seconds
        self.choice.record(lanes, done, seconds, stopped=done < steps)
        self.ran.append((lanes, done))
        if probe:
            self.probe_lost += done * (self.per[lanes] - min(self.per.values()))
        return lanes, done

    def run(self, seconds: float, **kw) -> dict[int, float]:
        """Launches of many steps for ``seconds`` of fake time: the time spent on each lane count."""
        spent: dict[int, float] = {}
        end = self.now + seconds
        self.lost = 0.0  # what the launches took beyond the time of the faster lane count
        while self.now < end:
            lanes, done = self.launch(10**6, **kw)
            spent[lanes] = spent.get(lanes, 0.0) + done * self.per[lanes]
            self.lost += done * (self.per[lanes] - min(self.per.values()))
        return spent


def test_the_first_launch_is_not_timed_and_the_launches_last_about_LAUNCH_seconds():
    host = Host(2, {1: 1e-3, 2: 0.6e-3})
    host.launch(100)  # it may compile: whatever it takes, it is not a step time (it sizes the next launches)
    assert host.choice.step_time(2) is None
    host.run(5.0)
    assert host.choice.step_time(2) == pytest.approx(0.6e-3)
    for lanes, steps in host.ran[1:]:  # the lanes' launches LAUNCH s, the probes of one lane PROBE s at their rate
        assert steps * 0.6e-3 <= (LAUNCH if lanes == 2 else PROBE) + 1e-9


def test_one_lane_is_timed_regularly_and_taken_when_more_lanes_are_not_faster():
    # two lanes run without ever spinning past their budget, but a busy host makes them slower than one
    host = Host(2, {1: 1e-3, 2: 1.3e-3})
    host.launch(10)
    spent = host.run(20.0)
    probes = [r for r in host.ran if r[0] == 1]
    assert probes, "no one-lane launch: nothing to compare the lanes with"
    assert host.choice.lanes == 1
    assert spent[1] > 0.9 * 20.0 and host.lost < 0.02 * 20.0  # the lanes ran the first hold and the probes only


def test_probes_grow_rare_while_the_choice_is_confirmed_and_cost_little():
    host = Host(2, {1: 1e-3, 2: 0.6e-3})  # an idle host: two lanes clearly faster
    host.launch(10)
    spent = host.run(60.0)
    assert host.choice.lanes == 2 and host.choice.hold == HOLD_MAX
    assert spent[1] < 0.02 * 60.0 and host.lost < 0.01 * 60.0  # a few probes of one lane, ever rarer
    assert host.choice.probes < 20


def test_more_lanes_must_be_MARGIN_faster_to_be_kept():
    host = Host(2, {1: 1e-3, 2: (1.0 - 0.5 * MARGIN) * 1e-3})
    host.launch(10)
    host.run(3.0)
    assert host.choice.lanes == 1
    host = Host(2, {1: 1e-3, 2: (1.0 - 2.0 * MARGIN) * 1e-3})
    host.launch(10)
    host.run(3.0)
    assert host.choice.lanes == 2


def test_a_host_that_becomes_busy_or_free_is_followed_within_a_hold():
    host = Host(2, {1: 1e-3, 2: 0.6e-3})
    host.launch(10)
    host.run(30.0)
    assert host.choice.lanes == 2
    host.per[2] = 1.5e-3  # busy: no spin stop, the lanes are just slow
    host.run(HOLD_MAX + 2 * LAUNCH)
    assert host.choice.lanes == 1
    host.per[2] = 0.6e-3  # free again: the lanes come back within the hold reached meanwhile
    host.run(HOLD_MAX + 2 * LAUNCH)
    assert host.choice.lanes == 2


def test_a_stop_halves_the_lanes_and_a_probe_that_stops_doubles_the_hold():
    host = Host(2, {1: 1e-3, 2: 0.6e-3})
    host.launch(10)
    assert host.launch(1000, stop_after=5) == (2, 5)  # a lane spun past its budget
    assert host.choice.lanes == 1 and host.choice.hold == HOLD_MIN and host.choice.stops == 1
    host.run(HOLD_MIN)
    lanes, done = host.launch(1000, stop_after=3)  # the probe of two lanes: stopped again
    assert (lanes, done) == (2, 3) and host.choice.lanes == 1 and host.choice.hold == 2 * HOLD_MIN
    assert host.choice.stops == 2


def test_the_step_time_is_the_mean_over_the_window():
    now = [0.0]
    choice = LaneChoice(2, clock=lambda: now[0])
    choice.record(2, 10, 1.0, stopped=False)  # untimed (the first)
    choice.record(2, 100, 0.1, stopped=False)
    now[0] += 0.5 * WINDOW
    choice.record(2, 100, 0.3, stopped=False)
    assert choice.step_time(2) == pytest.approx(0.4 / 200)
    now[0] += 0.75 * WINDOW  # the first timed launch is out of the window now
    assert choice.step_time(2) == pytest.approx(0.3 / 100)
    now[0] += 10 * WINDOW  # the latest launch stays, however old
    assert choice.step_time(2) == pytest.approx(0.3 / 100)
    assert choice.step_time(1) is None


def test_one_lane_engine_never_probes():
    host = Host(1, {1: 1e-3})
    host.run(20.0)
    assert host.choice.probes == 0 and {lanes for lanes, _ in host.ran} == {1}


def test_a_launch_that_compiled_is_not_timed_and_timed_ones_come_before_the_next_probe():
    host = Host(2, {1: 1e-3, 2: 1.3e-3})
    host.launch(10)
    host.launch(1000, stop_after=5)  # the lanes stop: one lane from here on
    lanes, steps = host.choice.next(100)
    host.now += 10.0  # the first launch of the serial kernel compiles it: 10 s, and the engine says so
    host.choice.record(lanes, steps, 10.0, stopped=False, timed=False)
    assert lanes == 1 and host.choice.step_time(1) is None
    host.run(3 * HOLD_MIN)  # timed launches of one lane, then a probe of two lanes: slower than one
    assert host.choice.step_time(1) == pytest.approx(1e-3)
    assert host.choice.lanes == 1 and (2, 50) in host.ran[3:]


@pytest.mark.heavy
def test_one_lane_of_a_lanes_engine_runs_the_serial_kernel_bit_for_bit():
    from kernels.fields import BAR_PATIENCE
    from test_lanes import gas_scene, lanes_engine, state_hash

    scene = gas_scene(20)
    one = lanes_engine(1, 2048)
    one.load(scene)
    one.step(600)
    two = lanes_engine(2, 2048)
    two.load(scene)
    two.lanes.barrier[BAR_PATIENCE] = 0  # every poll is too many: a launch on two lanes stops after a step
    kernels = []
    for name in ("_step_many", "_step_lanes"):
        kernel = getattr(two, name)
        setattr(two, name, lambda *args, _k=kernel, _n=name: (kernels.append((_n, args[3] if _n == "_step_lanes"
                                                                               else 1)), _k(*args))[1])
    try:
        for _ in range(6):
            two.step(100)
    finally:
        for name in ("_step_many", "_step_lanes"):
            delattr(two, name)
    assert two.step_count == 600 and ("_step_many", 1) in kernels
    assert all(lanes > 1 for name, lanes in kernels if name == "_step_lanes")
    assert state_hash(two) == state_hash(one)


def test_a_stop_or_a_lost_probe_holds_long_enough_that_such_losses_cost_PROBE_SHARE_of_the_time():
    # a loaded host: two lanes stop after two steps, each of which waits scheduler slices for the other lane
    host = Host(2, {1: 2e-3, 2: 50e-3})
    host.launch(10, stop_after=2)  # the first launch: on both lanes, and stopped
    host.run(10.0, stop_after=2)
    lost = 2 * (50e-3 - 2e-3)  # by each probe of two lanes
    assert host.choice.lanes == 1 and host.choice.hold >= lost / PROBE_SHARE - 1e-9
    assert host.probe_lost <= 1.5 * PROBE_SHARE * 10.0  # (doubling from HOLD_MIN alone: 5 probes, 5 %)


def test_one_lane_runs_until_the_next_probe_in_one_launch():
    host = Host(2, {1: 1e-3, 2: 1.3e-3})  # busy: two lanes are slower than one (and never stop)
    host.launch(10)
    host.run(30.0)
    one = [steps for lanes, steps in host.ran if lanes == 1]
    assert host.choice.lanes == 1 and sum(one) * 1e-3 > 0.9 * 30.0
    assert len(one) <= host.choice.probes + 3  # a launch a hold (LAUNCH-long ones: over a hundred)


def test_a_load_goes_on_from_the_choice_before_it():
    host = Host(2, {1: 2e-3, 2: 50e-3})
    host.launch(10, stop_after=2)
    host.run(20.0, stop_after=2)
    lanes, hold, since = host.choice.lanes, host.choice.hold, host.choice.since
    assert lanes == 1 and hold > 1.0
    host.load()
    assert host.launch(1000, stop_after=2) == (2, 2)  # the first launch after a load: on all lanes, stopped
    assert (host.choice.lanes, host.choice.hold, host.choice.since) == (lanes, hold, since)
    probes = host.choice.probes
    for _ in range(20):  # short runs of 500 steps (a second), one scene each: probes as rare as in one run
        host.load()
        left = 500
        while left:
            left -= host.launch(left, stop_after=2)[1]
        probes += host.choice.probes
    assert probes <= 3  # (a fresh hold at each load: a probe of two lanes in each run)
    host.per[2] = 1e-3  # the host is free again: the first launch after a load does not stop
    host.load()
    host.launch(1000)
    assert host.choice.lanes == 2 and host.choice.hold == HOLD_MIN


def test_a_probe_that_compiled_compares_nothing_and_the_next_launch_probes_again():
    host = Host(2, {1: 1e-3, 2: 0.6e-3})
    host.launch(10)
    host.launch(100)
    host.now += HOLD_MIN
    lanes, steps = host.choice.next(1000)
    assert lanes == 1 and host.choice.probing == 1
    host.now += 10.0  # the probe's launch compiled the serial kernel
    host.choice.record(lanes, steps, 10.0, stopped=False, timed=False)
    assert host.choice.lanes == 2 and host.choice.next(1000)[0] == 1 and host.choice.probing == 1


def test_a_load_keeps_the_hold_of_all_lanes_confirmed_before_it():
    host = Host(2, {1: 1e-3, 2: 0.6e-3})  # an idle host: two lanes clearly faster
    host.launch(10)
    host.run(60.0)
    hold, since = host.choice.hold, host.choice.since
    assert host.choice.lanes == 2 and hold == HOLD_MAX
    host.load()
    assert host.launch(1000)[0] == 2 and (host.choice.lanes, host.choice.hold, host.choice.since) == (2, hold, since)
