"""Period error and missed deadlines of the monotonic 500 Hz loop (``aebd.runtime.realtime``).

Runs the real :class:`MonotonicLoop` (sleep, then spin for ``--spin-margin-us``; drain; cycle;
send) on an in-process python-can ``virtual`` bus. Unless ``--no-traffic``, the loop's
``on_cycle`` hook plays the sensors' part and puts one tick of sensor frames on the bus
after every cycle (closing lead, so the braking states are exercised), which the next cycle
drains and decodes.

Figures: the interval between consecutive cycle starts minus the 2 ms period (period
error), the lateness of each cycle start behind its deadline, the missed deadlines
(overruns), and the CPU time the process used (the spin's cost).

``--trigger radar`` runs :class:`~aebd.runtime.trigger.RadarTriggeredLoop` instead: the
sensors then come on their own 2 ms grid (at their own phase, as another node's would),
from another process over udp_multicast (hop_limit 0) by default, or with ``--sensors
thread`` from a thread of this process on the virtual bus. The thread shares this
process's GIL: while it encodes and sends, the loop cannot run, and on a quiet machine
that, not the host, made most of the late cycles (2026-12-25: 1,799 of 1,804 gaps above
2.2 ms in 10 min, with the machine's own tail at 124 us max). Each RADAR_LEAD runs a cycle
on arrival, and the figures are the gaps
between consecutive cycle starts (the target: none above 2.2 ms except the host's own
stalls, which the machine's tails printed beside show), the event cycles' lateness behind
their frame's receipt, and the regular cycles' behind their deadline.

    .venv/bin/python bench/bench_period.py [--seconds 60] [--spin-margin-us 200] [--fifo PRIO]
        [--trigger tick|radar] [--sensors process|thread]

Target: 0 missed deadlines over 60 s.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import logging
import os
import subprocess
import sys
import threading
import time
import uuid
from array import array

import can

from aebd import native
from aebd.codec import (
    DriverInput,
    EgoMotion,
    Encoder,
    Powertrain,
    RadarLead,
    WheelSpeeds,
    load_database,
)
from aebd.config import AebdConfig
from aebd.icd import AEBD_RECEIVE_IDS
from aebd.runtime.bus import open_bus
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.monotonic import MonotonicLoop
from aebd.runtime.pacing import wait_until_ns
from aebd.runtime.rt_setup import freeze_gc, set_fifo_priority
from aebd.runtime.stop import StopFlag
from aebd.runtime.trigger import RadarTriggeredLoop
from tools.timing import machine_tail, wake_tail

R_M = 0.353


def _sensors(enc: Encoder, peer: can.BusABC, k: int) -> None:
    """Tick ``k`` of the sensor frames: a lead closing and opening in turn (2 s each way)."""

    def send(msg: object) -> None:
        f = enc.encode(msg)  # type: ignore[arg-type]
        peer.send(can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False))

    phase = k % 2000
    gap = 60.0 - 0.024 * phase if phase < 1000 else 36.0 + 0.012 * (phase - 1000)
    send(RadarLead(True, gap, -12.0 if phase < 1000 else 6.0, 0.0))
    send(WheelSpeeds(*(20.0 / R_M,) * 4))
    send(EgoMotion(20.0, -1.0, 1.0, 0.0))
    if k % 5 == 0:
        send(Powertrain(50.0, 5.0))
    if k % 10 == 0:
        send(DriverInput(False, True))


def _sensor_child(group: str, port: int) -> int:
    """The sensors as another node: their own process, their own 2 ms grid, until killed."""
    gc.freeze()
    enc = Encoder(load_database())
    peer = can.Bus(interface="udp_multicast", channel=group, port=port, hop_limit=0)
    t = time.monotonic_ns() + 777_000
    k = 0
    while True:
        wait_until_ns(t, 0)
        _sensors(enc, peer, k)
        k += 1
        t += 2_000_000


class Record:
    """A preallocated record of ints: ``append`` writes into a buffer sized at the start,
    so no append reallocates (and page-faults) in the loop's window it measures. Past its
    capacity it counts what it drops."""

    __slots__ = ("buf", "dropped", "n")

    def __init__(self, capacity: int) -> None:
        self.buf = array("q", bytes(8 * capacity))
        self.n = 0
        self.dropped = 0

    def append(self, value: int) -> None:
        if self.n < len(self.buf):
            self.buf[self.n] = value
            self.n += 1
        else:
            self.dropped += 1

    def values(self) -> list[int]:
        return self.buf[: self.n].tolist()


def pct(sorted_vals: list[int], q: float) -> float:
    return sorted_vals[min(len(sorted_vals) - 1, round(q * (len(sorted_vals) - 1)))] / 1000.0


GAP_NS = 2_200_000


def _explain_gaps(
    starts: list[int],
    entries: list[int],
    deadlines: list[int],
    walls: list[int],
    cpus: list[int],
    overruns_after: list[int],
    spin_ns: int,
) -> None:
    """Print why each gap above 2.2 ms between two cycle starts happened. Cycle ``i``'s
    wait began at ``entries[i]`` for ``deadlines[i]``; cycle ``i - 1`` started at
    ``starts[i - 1]`` and took ``walls[i - 1]``. One of, in this order:

    - **overrun**: the deadline itself lies more than 2.2 ms after the cycle before's start:
      that cycle ended past its next deadline, which moved on a period (a missed deadline).
      "preempted" when that cycle's wall time was more than twice its thread's CPU time
      (the host stopped the process mid-cycle), else "its own compute";
    - **late into its wait**: the wait began less than the spin margin before its deadline:
      the time between the cycle before's end and the wait (this loop's and the bench's
      bookkeeping, a collection, or the host stopping the process there);
    - **woken late**: the wait began in time (sleeping in the bus's receive, then spinning)
      and the cycle started more than 0.2 ms after the deadline: the host did not run the
      process when its receive timed out; the machine's wake-up tail printed below is the
      same thing measured on a plain sleep.
    """
    n = min(len(starts), len(entries), len(deadlines))
    kinds = {
        "overrun, preempted": 0,
        "overrun, its own compute": 0,
        "late into its wait": 0,
        "woken late": 0,
    }
    for i in range(1, n):
        gap = starts[i] - starts[i - 1]
        if gap <= GAP_NS:
            continue
        d, e = deadlines[i], entries[i]
        if d - starts[i - 1] > GAP_NS:
            wall, cpu = walls[i - 1], cpus[i - 1]
            kind = "overrun, preempted" if wall > 2 * cpu else "overrun, its own compute"
            ran = overruns_after[i - 1] - (overruns_after[i - 2] if i >= 2 else 0)
            why = (
                f"the cycle before took {wall / 1e6:.2f} ms of wall time and {cpu / 1e6:.2f} ms "
                f"of CPU, {ran} deadline(s) missed"
            )
        elif e > d - spin_ns:
            kind = "late into its wait"
            end = starts[i - 1] + walls[i - 1] if i - 1 < len(walls) else starts[i - 1]
            why = f"its wait began {(e - end) / 1e6:.2f} ms after the cycle before ended"
        else:
            kind = "woken late"
            why = (
                f"waiting from {(d - e) / 1e6:.2f} ms before its deadline, woken "
                f"{(starts[i] - d) / 1e6:.2f} ms after it"
            )
        kinds[kind] += 1
        if kind != "woken late" or kinds[kind] <= 10:  # the host's: the first ten
            print(f"    gap {gap / 1e6:.2f} ms before cycle {i}: {kind}: {why}")
    print(
        "    gaps above 2.2 ms by cause: "
        + ", ".join(f"{k} {v}" for k, v in kinds.items())
        + " (woken late and preempted: the host's stalls, as the wake-up tail below)"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--spin-margin-us", type=int, default=200)
    ap.add_argument(
        "--fifo",
        type=int,
        default=0,
        metavar="PRIO",
        help="SCHED_FIFO priority (needs privileges; 0: normal scheduling)",
    )
    ap.add_argument("--gc-freeze", action="store_true", help="as [runtime] gc_freeze")
    ap.add_argument("--no-traffic", action="store_true", help="no sensor frames")
    ap.add_argument("--trigger", choices=("tick", "radar"), default="tick")
    ap.add_argument(
        "--sensors",
        choices=("process", "thread"),
        default="process",
        help="radar: the sensors in another process over udp_multicast (default) or in a "
        "thread of this one on the virtual bus (which shares the GIL)",
    )
    ap.add_argument("--sensor-child", nargs=2, metavar=("GROUP", "PORT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.sensor_child:
        return _sensor_child(args.sensor_child[0], int(args.sensor_child[1]))
    print(native.describe())
    logging.getLogger("aebd").setLevel(logging.ERROR)  # figures below, not log lines

    db = load_database()
    child = None
    if args.trigger == "radar" and args.sensors == "process" and not args.no_traffic:
        b = uuid.uuid4().bytes
        group, port = f"239.{b[0]}.{b[1]}.{max(b[2], 1)}", 40_000 + b[3] * 64 + b[4] % 64
        bus = open_bus("udp_multicast", group, {"hop_limit": 0, "port": port}, AEBD_RECEIVE_IDS)
        peer = None
        child = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), "--sensor-child", group, str(port)]
        )
    else:
        channel = f"bench-period-{uuid.uuid4().hex}"
        bus = open_bus("virtual", channel, {}, AEBD_RECEIVE_IDS)
        peer = can.Bus(interface="virtual", channel=channel)
    enc = Encoder(db)
    cycle = ControlCycle(AebdConfig(), db)
    stop = StopFlag()
    n_cycles = round(args.seconds * 500)
    # every record preallocated: event and regular cycles together stay under 1,000 a
    # second (events at most one per radar sample, 500 a second here)
    cap = round(args.seconds * 1000) + 10_000
    trace = Record(cap)
    starts = Record(cap)  # each cycle's start: the loop's own stamp (radar: status_now's)
    sensor_late = Record(cap)  # the sensor thread's own wake-ups (radar)
    # radar: each cycle's wall and thread-CPU duration, the overrun count after it, and
    # when its wait began and for which deadline (what explains a gap: see the report)
    cycle_wall = Record(cap)
    cycle_cpu = Record(cap)
    overruns_after = Record(cap)
    wait_entry = Record(cap)
    wait_deadline = Record(cap)
    t_stop = [float("inf")]
    n_cycles = n_cycles if args.trigger == "tick" else 1 << 62

    def sensors(k: int) -> None:
        assert peer is not None
        _sensors(enc, peer, k)

    def on_cycle(cycles: int, overruns: int) -> None:
        if args.trigger == "radar":
            overruns_after.append(overruns)
        if cycles >= n_cycles or (args.trigger == "radar" and time.monotonic() >= t_stop[0]):
            stop.set()  # radar: by time (event cycles come on top of the regular ones)
        if not args.no_traffic and args.trigger == "tick":
            sensors(cycles)

    def sensor_thread() -> None:
        """The sensors on their own 2 ms grid (the radar-triggered loop's traffic)."""
        t = time.monotonic_ns() + 777_000  # another phase than the loop's
        k = 0
        while not stop.is_set():
            wait_until_ns(t, 0)
            sensor_late.append(time.monotonic_ns() - t)
            sensors(k)
            k += 1
            t += 2_000_000

    kind = RadarTriggeredLoop if args.trigger == "radar" else MonotonicLoop
    loop = kind(
        cycle,
        bus,
        spin_margin_ns=args.spin_margin_us * 1000,
        on_cycle=on_cycle,
        trace=trace,  # type: ignore[arg-type]  # an array's append, preallocated
    )
    if args.fifo:
        print(set_fifo_priority(args.fifo) or f"SCHED_FIFO priority {args.fifo}")
    if args.gc_freeze:
        freeze_gc()
    else:
        gc.collect()
    cpu0 = time.process_time()
    wall0 = time.monotonic()
    t_stop[0] = wall0 + args.seconds
    # record cycle start times (tick: entering run_once, after the wait; radar: the
    # cycle itself, run_once holds the wait)
    if args.trigger == "tick":
        orig_run_once = loop.run_once

        def run_once(deadline_ns: int) -> int:
            starts.append(time.monotonic_ns())
            return orig_run_once(deadline_ns)

        loop.run_once = run_once  # type: ignore[method-assign]
    else:
        assert isinstance(loop, RadarTriggeredLoop)
        orig_cycle, orig_wait, orig_status = loop._cycle, loop._wait, loop.status_now
        thread_ns, clock = time.thread_time_ns, time.monotonic_ns

        def wait(deadline_ns: int) -> tuple[int, int]:
            wait_entry.append(clock())
            wait_deadline.append(deadline_ns)
            return orig_wait(deadline_ns)

        def status_now(t_ns: int) -> bool:
            starts.append(t_ns)  # run_once's own start stamp, the one its lateness uses
            return orig_status(t_ns)

        def one_cycle(send_status: bool) -> None:
            t0, c0 = clock(), thread_ns()
            orig_cycle(send_status)
            cycle_cpu.append(thread_ns() - c0)
            cycle_wall.append(clock() - t0)

        loop._wait = wait  # type: ignore[method-assign]
        loop.status_now = status_now  # type: ignore[method-assign]
        loop._cycle = one_cycle  # type: ignore[method-assign]
    sender = None
    if args.trigger == "radar" and not args.no_traffic and child is None:
        sender = threading.Thread(target=sensor_thread, daemon=True)
        sender.start()
    loop.run(stop)
    if sender is not None:
        sender.join()
    wall = time.monotonic() - wall0
    cpu = time.process_time() - cpu0
    if child is not None:
        child.kill()
        child.wait()
    bus.shutdown()
    if peer is not None:
        peer.shutdown()

    period = loop.period_ns
    starts_l, trace_l = starts.values(), trace.values()
    intervals = [b - a for a, b in itertools.pairwise(starts_l)]
    errors = sorted(abs(i - period) for i in intervals)
    late = sorted(trace_l)
    print(
        f"bench_period: {loop.cycles} cycles in {wall:.1f} s at {1e9 / period:.0f} Hz, "
        f"trigger {args.trigger}, spin margin {args.spin_margin_us} us, "
        f"{'no traffic' if args.no_traffic else 'with sensor traffic'}, "
        f"pid {os.getpid()}"
    )
    if args.trigger == "tick":
        print(
            f"  period error  p50 {pct(errors, 0.5):7.1f} us  p99 {pct(errors, 0.99):7.1f} us  "
            f"max {errors[-1] / 1000:8.1f} us"
        )
        print(
            f"  start lateness p50 {pct(late, 0.5):6.1f} us  p99 {pct(late, 0.99):7.1f} us  "
            f"max {late[-1] / 1000:8.1f} us"
        )
    else:
        gaps = sorted(intervals)
        events = loop.event_cycles  # type: ignore[attr-defined]
        print(
            f"  gap between cycles p50 {pct(gaps, 0.5):7.1f} us  p99 {pct(gaps, 0.99):7.1f} us"
            f"  p99.9 {pct(gaps, 0.999):7.1f} us  max {gaps[-1] / 1000:8.1f} us; "
            f"{sum(g > 2_200_000 for g in gaps)} above 2.2 ms (target: none but the host's)"
        )
        _explain_gaps(
            starts_l,
            wait_entry.values(),
            wait_deadline.values(),
            cycle_wall.values(),
            cycle_cpu.values(),
            overruns_after.values(),
            args.spin_margin_us * 1000,
        )
        sl = sorted(sensor_late.values())
        if sl:
            print(
                f"  the sensor thread's own wake-ups, the same time: late by p50 "
                f"{pct(sl, 0.5):.0f} us, p99.9 {pct(sl, 0.999):.0f} us, max {sl[-1] / 1000:.0f} us"
            )
        print(
            f"  {events} cycles on a RADAR_LEAD's arrival, {loop.cycles - events} regular; "
            f"lateness behind the frame or deadline p50 {pct(late, 0.5):6.1f} us  p99 "
            f"{pct(late, 0.99):7.1f} us  max {late[-1] / 1000:8.1f} us"
        )
    dropped = sum(r.dropped for r in (trace, starts, cycle_wall, wait_entry, sensor_late))
    if dropped:
        print(f"  (records full: {dropped} values not recorded)")
    print(f"  missed deadlines (overruns): {loop.overruns}   (target 0 over 60 s)")
    print(f"  CPU used: {100.0 * cpu / wall:.0f} % of one core")
    print(f"  {machine_tail(20_000)}")
    print(f"  {wake_tail()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
