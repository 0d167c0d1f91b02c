"""``[runtime] trigger = "radar"``: the monotonic loop runs a cycle on the radar's arrival.

With ``trigger = "tick"`` (:class:`~aebd.runtime.monotonic.MonotonicLoop`) a radar sample
waits for the next 2 ms deadline: 0-2 ms of latency for nothing. :class:`RadarTriggeredLoop`
instead blocks in the bus's receive, with the time left to its next deadline as the timeout,
takes each frame as it comes (stamped on receipt, as in the tick loop), and:

* runs a control cycle **at once** when the frame that completes a radar sample has been
  taken (the input stage's :attr:`~aebd.runtime.cycle.ControlCycle.radar_samples` moved):
  an accepted RADAR_LEAD on the ICD bus, the frame that closes a scan of a track radar
  (Toyota: the last TRACK_A slot, or the first slot of the next scan), an SCC11 (Kona);
* runs the **regular** cycle when ``period`` (2 ms) has passed since the last cycle without
  one: two cycles are never more than one period apart (plus the host's wake-up
  lateness). The last ``spin_margin_us`` before a deadline are spun in ``recv(0)``, as the
  tick loop spins before its deadline;
* keeps AEB_STATUS on its own time grid: every ``status_period_cycles`` periods (20 ms), the
  grid instant is a deadline of its own, and the first cycle at or after it sends the
  status (an event cycle just after it, or the regular one on it): the status period is
  the tick loop's, whatever the radar's phase (``status_period_cycles = 1``: a status with
  every cycle, as the tick loop sends);
* bounds the event cycles: a sample completed sooner than ``period / 8`` (0.25 ms, one
  frame's time on a 500 kbit/s bus) after the last event cycle waits until then (no radar
  completes two samples within one frame time; a babbling node that forges them costs at
  most 4,000 cycles a second, a quarter of a core at 60 us), counted in
  ``events_deferred``;
* takes at most ``drain_max_frames`` frames off the bus between two cycles (the tick loop's
  budget per cycle; the time budget is not needed: the deadline is checked after every
  frame), then sleeps to the deadline. Before each cycle it takes what is already waiting
  (nothing, normally: frames are taken as they come; after a stall of the process the
  cycle runs on the newest frames, not once per stale sample of the backlog).

The core takes ``now_s`` and is written for any cycle times (its timers, plans and ramps
are in seconds; ``tests/runtime/test_trigger.py`` runs it on jittered and event-timed
steps). Overruns are counted as in the tick loop: a cycle that ends after its next deadline
misses it. The bus clock (``--clock bus``, lockstep) does not use this module: its commands
are unchanged, bit for bit.
"""

from __future__ import annotations

import time
from typing import Any

import can

from aebd.runtime.cycle import ControlCycle
from aebd.runtime.drain import DrainBudget
from aebd.runtime.monotonic import MonotonicLoop
from aebd.runtime.pacing import wait_until_ns
from aebd.runtime.stop import StopSignal

#: Event cycles come at most this often (a fraction of the period): see the docstring.
MIN_EVENT_INTERVAL_PERIODS = 0.125
#: What a cycle of :class:`RadarTriggeredLoop` is for: its deadline (or the status grid's
#: instant), a radar sample's arrival, a sample that came too soon after the last event.
REGULAR, EVENT, DEFERRED = 0, 1, 2
#: The drain's time budget is not used between event cycles (1 s never runs out).
_NO_TIME_BUDGET_US = 1_000_000


class RadarTriggeredLoop(MonotonicLoop):
    """The monotonic loop with event-triggered cycles; see the module docstring."""

    def __init__(self, cycle: ControlCycle, bus: can.BusABC, **kwargs: Any) -> None:
        super().__init__(cycle, bus, **kwargs)
        self._interval_budget = DrainBudget(self.drain_budget.frames, _NO_TIME_BUDGET_US)
        #: event cycles at most this often (ns): a sample completed sooner waits until then
        self.min_event_interval_ns = round(self.period_ns * MIN_EVENT_INTERVAL_PERIODS)
        self._last_event_ns: int | None = None
        self.status_due_ns: int | None = None  # the status grid's next instant (ns)
        self.event_cycles = 0  # cycles run on a radar sample's arrival
        self.events_deferred = 0  # samples that came sooner than the minimum interval

    def status_now(self, t_ns: int) -> bool:
        """Whether the cycle at ``t_ns`` sends AEB_STATUS (the status grid: see above; a
        status period of one cycle: every cycle, event cycles too)."""
        if self.status_period_ns <= self.period_ns:
            return True
        due = self.status_due_ns
        if due is not None and t_ns < due:
            return False
        period = self.status_period_ns
        due = t_ns + period if due is None or t_ns - due >= period else due + period
        self.status_due_ns = due
        return True

    def _wait(self, deadline_ns: int) -> tuple[int, int]:
        """Take frames as they come until ``deadline_ns`` or a complete radar sample:
        (the instant the cycle is for, :data:`REGULAR`, :data:`EVENT` or :data:`DEFERRED`)."""
        io = self.io
        cycle = self.cycle
        clock = time.monotonic_ns
        spin = self.spin_margin_ns
        status_due = self.status_due_ns
        target = deadline_ns if status_due is None else min(deadline_ns, status_due)
        last_event = self._last_event_ns
        earliest = None if last_event is None else last_event + self.min_event_interval_ns
        samples = cycle.radar_samples
        kind = REGULAR
        io.begin_drain(self._interval_budget)
        while True:
            remaining = target - clock()
            if remaining <= 0:
                self._catch_up()
                return target, kind
            if io.budget_spent:
                self.drain_capped += 1
                wait_until_ns(target, spin)
                return target, kind
            frame = io.recv((remaining - spin) * 1e-9 if remaining > spin else 0.0)
            if frame is None:
                continue
            t_ns = clock()
            self._take(frame, t_ns)
            if cycle.radar_samples == samples:
                continue
            if earliest is None or t_ns >= earliest:
                self._catch_up()
                return t_ns, EVENT
            samples = cycle.radar_samples
            self.events_deferred += 1
            if earliest < target:
                target = earliest
                kind = DEFERRED

    def _catch_up(self) -> None:
        """Take what is already waiting (nothing, but after a stall of this process: then
        the cycle runs on the newest frames, not one stale sample after the other, and the
        echo filter sees our own frames back before it forgets them)."""
        io = self.io
        clock = time.monotonic_ns
        frame = io.recv(0.0)
        while frame is not None:
            self._take(frame, clock())
            frame = io.recv(0.0)

    def run_once(self, deadline_ns: int) -> int:
        """Wait for a radar sample or ``deadline_ns``, run that cycle; the next deadline."""
        at_ns, kind = self._wait(deadline_ns)
        start = time.monotonic_ns()
        if self.trace is not None:  # behind the sample's arrival, or the deadline if earlier
            self.trace.append(start - min(at_ns, deadline_ns))
        if kind != REGULAR:
            self._last_event_ns = at_ns
            self.event_cycles += kind == EVENT
        self._cycle(self.status_now(start))
        return self._next_deadline(start, at_ns + self.period_ns)

    def run(self, stop: StopSignal) -> None:
        """Run until ``stop`` is set (checked every cycle), then send the last words."""
        deadline = time.monotonic_ns() + self.period_ns
        on_cycle = self._on_cycle
        while not stop.is_set():
            deadline = self.run_once(deadline)
            if on_cycle is not None:
                on_cycle(self.cycles, self.overruns)
        self.shutdown()


def monotonic_loop(cycle: ControlCycle, bus: can.BusABC, **kwargs: Any) -> MonotonicLoop:
    """The monotonic clock's loop for ``cycle``'s ``[runtime] trigger``."""
    if cycle.config.runtime.trigger == "radar":
        return RadarTriggeredLoop(cycle, bus, **kwargs)
    return MonotonicLoop(cycle, bus, **kwargs)
