"""The lanes stepper: n steps in one launch, run by several CPU threads (lanes) that each take a share of
every phase and meet at a spin barrier between phases (kernels/lane_choice.py picks the lane count)."""
import taichi as ti

from kernels.fields import (BAR_ABORT, BAR_ALLOWANCE, BAR_COUNT, BAR_GEN, BAR_LIMIT, BAR_PATIENCE, BAR_SPUN,
                            BAR_STOP, MAX_LANES)

LANE_CHUNK = 512  # iterations per chunk of Taichi's CPU range-for (its minimum; see _step_lanes)
SPIN_LIMIT = 1 << 30  # barrier polls before a lane gives up (tens of seconds: a lane that never started)
STOP_NONE = 2147483647  # the stop word's base: it holds STOP_NONE - the step to stop at (see _lanes_go_on)
SPUN_CAP = 1 << 29  # a lane's polls in a launch saturate here, so two of them still fit an i32


@ti.func
def span(n, lane, lanes):
    """Lane ``lane``'s share [lo, hi) of range(n) in ``lanes`` equal contiguous parts (lane 0 of 1: all)."""
    return lane * n // lanes, (lane + 1) * n // lanes

@ti.data_oriented
class LanesMixin:

    @ti.kernel
    def _step_lanes(self, step0: ti.i32, dt: float, n: ti.i32, lanes: ti.i32):
        """n steps in one launch run by ``lanes`` CPU threads at once, each on its share of every phase.

        Taichi's CPU backend hands a range-for out in chunks of LANE_CHUNK iterations to its pool threads, so
        the first iteration of chunk c is lane c, and the other iterations of the chunk do nothing. The lanes
        meet at a spin barrier (``_barrier``) after every phase, far cheaper than the thread-pool hand-off of
        each parallel loop of the parallel stepper. Needs ``lanes`` pool
        threads that run at the same time: a CPU only, and no more lanes than the runtime's threads (the
        engine checks both; a barrier that waits too long aborts the launch instead of hanging).

        A lane cannot sleep in a kernel, so one that waits spins, taking a core from whatever the lane it
        waits for needs it to run (on a loaded host, that lane). A lane whose polls at the barriers in this
        launch pass the patience word plus the allowance word per step done asks every lane to stop before
        the next step (``_lanes_go_on``); the host runs the rest on fewer lanes (Engine.step)."""
        for i in range(LANE_CHUNK * lanes):
            if i % LANE_CHUNK == 0:
                lane = i // LANE_CHUNK
                self.lanes.barrier[self._spun_word(lane)] = 0
                for k in range(n):
                    if self.lanes.barrier[BAR_ABORT] == 0:
                        if self._lanes_go_on(lane, lanes, step0 + k + 1, k):
                            self._advance((step0 + k + 1) * dt, dt, step0 + k + 1, lane, lanes, True, k == 0,
                                          k < n - 1)

    @ti.kernel
    def _set_lane_modes(self, lanes: ti.i32):
        """The gather modes (``pmode``) of the current lists for ``lanes`` lanes, as a rebuild on that many
        lanes sets them: the lanes stepper may run on fewer lanes for a while (Engine.step), and a pebble
        summed in the pair phase on one lane may have an owner in another lane's share on two. Any modes
        suit one lane, and the sums are all clear between steps, so this changes no result. One serial loop:
        a parallel one waits for a second pool thread, which a busy host may not run for a scheduler slice."""
        p = self.pebble.n_pebbles[None]
        ti.loop_config(serialize=True)
        for q in range(p):
            lane = ((q + 1) * lanes - 1) // p  # the lane whose _span holds q
            lo = lane * p // lanes
            self.contacts.pmode[q] = 0
            first = ti.raw_div(self.contacts.rlist[q, 0], self.contacts.nlist.shape[2])
            if self.contacts.rcount[q] == 0 or first >= lo:
                self.contacts.pmode[q] = 1

    @ti.func
    def _spun_word(self, lane):
        return BAR_SPUN + 16 * ti.min(lane, MAX_LANES - 1)

    @ti.func
    def _lanes_go_on(self, lane, lanes, step, k):
        """Whether the lanes run step ``step`` (the k-th of the launch): not once a lane has asked them to stop
        before it. The stop word holds STOP_NONE minus the earliest step asked for (0: none): a lane asks at the
        start of a step for the next one, so every lane has seen the request when it reaches that step (the
        asker reaches a barrier first), and all stop at the same step."""
        stop = STOP_NONE - ti.atomic_add(self.lanes.barrier[BAR_STOP], 0)
        go = step < stop
        if go and lanes > 1:
            words = ti.static(self.lanes.barrier)
            allowed = ti.cast(words[BAR_PATIENCE], ti.i64) + ti.cast(words[BAR_ALLOWANCE], ti.i64) * k
            if ti.cast(self.lanes.barrier[self._spun_word(lane)], ti.i64) > allowed:
                ti.atomic_max(self.lanes.barrier[BAR_STOP], STOP_NONE - (step + 1))
        return go

    @ti.func
    def _barrier(self, lane, lanes):
        """All ``lanes`` lanes of ``_step_lanes`` arrive before any leaves (sense by generation count).

        Taichi's atomics are sequentially consistent, so the stores a lane made before the barrier are seen
        by every lane after it. A lane adds the polls it waited to its word (for ``_lanes_go_on``). A lane that
        waits more than SPIN_LIMIT polls (the limit word, set by Engine.load) sets the abort word: the launch
        then ends early and the host raises, rather than spinning forever on a lane that never started."""
        g = ti.atomic_add(self.lanes.barrier[BAR_GEN], 0)
        if ti.atomic_add(self.lanes.barrier[BAR_COUNT], 1) == lanes - 1:
            ti.atomic_sub(self.lanes.barrier[BAR_COUNT], lanes)
            ti.atomic_add(self.lanes.barrier[BAR_GEN], 1)
        else:
            spins = 0
            words = ti.static(self.lanes.barrier)
            while ti.atomic_add(words[BAR_GEN], 0) == g and ti.atomic_add(words[BAR_ABORT], 0) == 0:
                spins += 1
                if spins > self.lanes.barrier[BAR_LIMIT]:
                    ti.atomic_max(self.lanes.barrier[BAR_ABORT], 1)
            word = self._spun_word(lane)  # only this lane writes it: a plain load and store (no `+=`)
            self.lanes.barrier[word] = ti.min(self.lanes.barrier[word], SPUN_CAP) + ti.min(spins, SPUN_CAP)

    @ti.func
    def _sync(self, lane, lanes, sync: ti.template()):
        if ti.static(sync):
            self._barrier(lane, lanes)
