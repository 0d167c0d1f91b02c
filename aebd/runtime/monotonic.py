"""Monotonic clock mode: the control cycle paced at 500 Hz against absolute deadlines.

This is ``[runtime] trigger = "tick"``; the default, ``"radar"``, is this loop plus a cycle
on each radar sample's arrival (:mod:`aebd.runtime.trigger`, a subclass).

* Deadline ``k`` is ``t_start + k * period`` on ``time.monotonic_ns`` (integers: no drift).
  A cycle is: wait for the deadline, drain the bus with non-blocking ``recv(timeout=0)``
  (no notifier thread), run the cycle, send. When a cycle ends after the next deadline
  that deadline is missed: every missed deadline counts one overrun (AEB_STATUS
  CYCLE_OVERRUNS, logs), and the loop goes on at the next future deadline instead of
  bursting to catch up. AEB_STATUS goes out by deadline time, on the first cycle at least
  ``status_period_cycles`` periods (20 ms) after the last one, not on every n-th executed
  cycle (skipped deadlines would stretch it).
* Waiting: sleep, then spin for the last ``spin_margin_ns`` before the deadline
  (:func:`aebd.runtime.pacing.wait_until_ns`); ``spin_margin_us = 0`` sleeps only.
* Time stamps: every received frame is stamped on receipt with the monotonic clock
  (SocketCAN's own timestamps are wall clock). Times given to the cycle are whole
  microseconds plus a fixed integer offset to the epoch taken at start:
  ``now_s = (monotonic_ns // 1000 + epoch_offset_us) / 1e6``. A log written with
  microsecond timestamps therefore holds exactly the ``now_s`` values the cycle used, and a
  replay of that log makes the same decisions bit for bit.
"""

from __future__ import annotations

import logging
import time
from array import array
from collections.abc import Callable

import can

from aebd.codec import CanFrame
from aebd.icd import SIM_CLOCK_ID
from aebd.runtime.busio import BusIO
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.drain import DEFAULT_DRAIN_BUDGET, DrainBudget
from aebd.runtime.echo import EchoFilter
from aebd.runtime.events import log_events
from aebd.runtime.pacing import wait_until_ns
from aebd.runtime.recording import FrameRecorder
from aebd.runtime.stop import StopSignal

log = logging.getLogger("aebd")


def epoch_offset_us(clock_ns: Callable[[], int] = time.monotonic_ns) -> int:
    """Integer microseconds to add to monotonic microseconds to get (about) the epoch."""
    return time.time_ns() // 1000 - clock_ns() // 1000


#: Frames taken off the bus per 2 ms cycle at most (of any kind: foreign and error frames
#: and echoes count too), and microseconds of draining at most (aebd.runtime.drain); the
#: defaults of [runtime] drain_max_frames and drain_max_us.
MAX_FRAMES_PER_CYCLE = DEFAULT_DRAIN_BUDGET.frames
MAX_DRAIN_US = DEFAULT_DRAIN_BUDGET.us


class MonotonicLoop:
    """The 500 Hz real-time loop; see the module docstring."""

    def __init__(
        self,
        cycle: ControlCycle,
        bus: can.BusABC,
        *,
        echo: EchoFilter | None = None,
        recorder: FrameRecorder | None = None,
        transmit: bool = True,
        period_ns: int | None = None,
        spin_margin_ns: int | None = None,
        offset_us: int | None = None,
        on_cycle: Callable[[int, int], None] | None = None,
        trace: array[int] | None = None,
        drain_budget: DrainBudget | None = None,
    ) -> None:
        cfg = cycle.config
        rt = cfg.runtime
        self.drain_budget = drain_budget or DrainBudget(rt.drain_max_frames, rt.drain_max_us)
        self.cycle = cycle
        self.io = BusIO(
            bus, echo if echo is not None else EchoFilter(False), recorder, transmit=transmit
        )
        self.period_ns = period_ns or round(cfg.controller.algorithm.control_period_s * 1e9)
        self.spin_margin_ns = (
            spin_margin_ns if spin_margin_ns is not None else cfg.runtime.spin_margin_us * 1000
        )
        # AEB_STATUS by deadline time, every status_period_cycles periods (20 ms): skipped
        # deadlines must not stretch it (half a period of tolerance for the integer grid).
        self.status_period_ns = max(1, cfg.runtime.status_period_cycles) * self.period_ns
        self._last_status_ns: int | None = None
        self.offset_us = offset_us if offset_us is not None else epoch_offset_us()
        self._on_cycle = on_cycle  # (cycles, overruns) after every cycle: watchdog, reload
        self.trace = trace  # lateness of each cycle start behind its deadline, ns
        self.cycles = 0
        self.overruns = 0
        self.sim_clock_ignored = 0
        self.drain_capped = 0  # cycles that spent their drain budget (frames or time)
        self.last_now_s = 0.0

    def now_s(self, t_ns: int) -> float:
        return (t_ns // 1000 + self.offset_us) / 1_000_000

    def _drain(self) -> None:
        """Hand the frames waiting on the bus to the cycle, within the drain budget.

        Every pending frame is taken off the bus, whether the cycle uses it or not (foreign
        traffic must not pile up), but at most ``drain_budget.frames`` frames in at most
        ``drain_budget.us`` microseconds: without the budget a bus that delivers frames
        faster than they are decoded (a babbling node, a flood, a slow host) would keep the
        loop draining and never run the control cycle. What is left waits for the next
        cycle (or is dropped by the kernel's receive queue, which the counters then show as
        errors: FAULT, not silence).
        """
        io = self.io
        clock = time.monotonic_ns
        io.begin_drain(self.drain_budget)
        frame = io.recv(0.0)
        while frame is not None:
            self._take(frame, clock())
            frame = io.recv(0.0)
        if io.budget_spent:
            self.drain_capped += 1
            if self.drain_capped % 1000 == 1:
                log.warning(
                    "drain budget (%d frames, %d us) spent in one cycle (%d such cycles): "
                    "the rest waits for the next cycle",
                    self.drain_budget.frames,
                    self.drain_budget.us,
                    self.drain_capped,
                )

    def _take(self, frame: CanFrame, t_ns: int) -> None:
        """A received frame, stamped ``t_ns``, recorded and given to the cycle."""
        if frame.arbitration_id == SIM_CLOCK_ID:
            self.sim_clock_ignored += 1  # ICD: a monotonic daemon ignores SIM_CLOCK
            return
        t_s = self.now_s(t_ns)
        self.io.received(frame, t_s)
        self.cycle.on_frame(frame, t_s, frame.channel)

    def run_once(self, deadline_ns: int) -> int:
        """One cycle for ``deadline_ns`` (already reached); return the next deadline."""
        clock = time.monotonic_ns
        period = self.period_ns
        start = clock()
        if self.trace is not None:
            self.trace.append(start - deadline_ns)
        self._drain()
        last = self._last_status_ns
        send_status = last is None or deadline_ns - last >= self.status_period_ns - period // 2
        if send_status:
            self._last_status_ns = deadline_ns
        self._cycle(send_status)
        return self._next_deadline(start, deadline_ns + period)

    def _cycle(self, send_status: bool) -> None:
        """The control cycle at the clock's time now, its frames sent, its events logged."""
        now_s = self.now_s(time.monotonic_ns())
        cycle = self.cycle
        frames = cycle.run(now_s, send_status, self.overruns)
        self.io.send(frames, now_s)
        self.last_now_s = now_s
        self.cycles += 1
        if cycle.has_events:
            log_events(log, cycle.pop_events())

    def _next_deadline(self, start_ns: int, next_deadline: int) -> int:
        """``next_deadline``, or the first one still ahead when the cycle that started at
        ``start_ns`` ended after it (every deadline missed counts one overrun, logged)."""
        period = self.period_ns
        end = time.monotonic_ns()
        if end >= next_deadline:
            missed = (end - next_deadline) // period + 1
            self.overruns += missed
            next_deadline += missed * period
            if self.overruns == missed or self.overruns % 1000 < missed:
                log.warning(
                    "cycle overrun: %d deadline(s) missed (%.3f ms cycle), %d total",
                    missed,
                    (end - start_ns) / 1e6,
                    self.overruns,
                )
        return next_deadline

    def run(self, stop: StopSignal) -> None:
        """Run until ``stop`` is set (checked every cycle), then send the last words."""
        deadline = time.monotonic_ns() + self.period_ns
        on_cycle = self._on_cycle
        while not stop.is_set():
            wait_until_ns(deadline, self.spin_margin_ns)
            deadline = self.run_once(deadline)
            if on_cycle is not None:
                on_cycle(self.cycles, self.overruns)
        self.shutdown()

    def shutdown(self) -> None:
        """Zero command (BRAKE_REQ_ACTIVE 0, mode NONE) and a last status."""
        frames = self.cycle.shutdown_frames()
        self.io.send(frames, self.now_s(time.monotonic_ns()))
