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


def pct(sorted_vals: list[int], q: float) -> float:
    return sorted_vals[min(len(sorted_vals) - 1, round(q * (len(sorted_vals) - 1)))] / 1000.0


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
    trace: array[int] = array("q")
    starts: array[int] = array("q")
    sensor_late: array[int] = array("q")  # the sensor thread's own wake-ups (radar)
    # radar: each cycle's wall and thread-CPU duration, and the overrun count after it
    # (what explains a gap the spin does not: the cycle before it ran past its deadline)
    cycle_wall: array[int] = array("q")
    cycle_cpu: array[int] = array("q")
    overruns_after: array[int] = array("q")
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
        cycle, bus, spin_margin_ns=args.spin_margin_us * 1000, on_cycle=on_cycle, trace=trace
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
        orig_cycle = loop._cycle

        thread_ns = time.thread_time_ns

        def one_cycle(send_status: bool) -> None:
            t0, c0 = time.monotonic_ns(), thread_ns()
            starts.append(t0)
            orig_cycle(send_status)
            cycle_cpu.append(thread_ns() - c0)
            cycle_wall.append(time.monotonic_ns() - t0)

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
    intervals = [b - a for a, b in itertools.pairwise(starts)]
    errors = sorted(abs(i - period) for i in intervals)
    late = sorted(trace)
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
        # every cycle appends its lateness (trace, in run_once) then its start (_cycle)
        spun_late = sum(
            1
            for i in range(1, len(starts))
            if starts[i] - starts[i - 1] > 2_200_000 and trace[i] > args.spin_margin_us * 1000
        )
        print(
            f"    of those, {spun_late} began more than the spin margin behind their deadline: "
            "the loop was spinning and the host did not run it (the host's stalls)"
        )
        # the others: the cycle before ended after its next deadline (an overrun)?
        for i in range(1, min(len(starts), len(overruns_after), len(cycle_wall))):
            gap = starts[i] - starts[i - 1]
            if gap <= 2_200_000 or trace[i] > args.spin_margin_us * 1000:
                continue
            ran_over = overruns_after[i - 1] > (overruns_after[i - 2] if i >= 2 else 0)
            print(
                f"    gap {gap / 1e6:.2f} ms before cycle {i}: the cycle before took "
                f"{cycle_wall[i - 1] / 1e6:.2f} ms of wall time and "
                f"{cycle_cpu[i - 1] / 1e6:.2f} ms of its thread's CPU"
                + (
                    ", no deadline missed"
                    if not ran_over
                    else " and ran past its next deadline: "
                    + (
                        "the host did not run it mid-cycle (wall far above CPU)"
                        if cycle_wall[i - 1] > 2 * cycle_cpu[i - 1]
                        else "its own compute"
                    )
                )
            )
        sl = sorted(sensor_late)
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
    print(f"  missed deadlines (overruns): {loop.overruns}   (target 0 over 60 s)")
    print(f"  CPU used: {100.0 * cpu / wall:.0f} % of one core")
    print(f"  {machine_tail(20_000)}")
    print(f"  {wake_tail()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
