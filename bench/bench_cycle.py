"""Compute time of one control cycle, decode of the inputs and encode of the outputs included.

A cycle here is what the daemon does between receiving and sending at 500 Hz: feed the
tick's sensor frames (RADAR_LEAD, WHEEL_SPEEDS, EGO_MOTION every tick; POWERTRAIN every 5th,
DRIVER_INPUT every 10th) to ``ControlCycle.on_frame`` (CRC, counter, decode, bookkeeping),
then ``ControlCycle.run`` (inputs, plausibility, ``core.step``, encode AEB_BRAKE_CMD and
every 10th tick AEB_STATUS). No bus I/O. The scenario closes on a braking lead so that the
braking states (recovery planning) are measured too, then releases, repeatedly.

    .venv/bin/python bench/bench_cycle.py [--cycles N] [--fifo PRIO] [--filter] [--gc-freeze]
        [--repeat N]

``--repeat N``: the same cycles N times, each from a fresh ControlCycle; besides the first
pass's figures, each cycle's fastest of the N passes, whose tail is the code's own (a
cycle's work is the same every pass; an interrupt is not). The last line times a fixed bit
of arithmetic: the tail this machine adds to anything short (on the 2-core development VM,
p99.9 about 55 us on 4.3 us of work, however quiet).

``--telemetry``: the same cycles again with the telemetry tap as the cycle's observer, its
publisher thread serving a Foxglove WebSocket server on 127.0.0.1, and a client in another
process subscribed and reading the cycle channel (issue 27: p99.9 at most 5 us above the
pass without; the `view` extra).

``--filter``: with the lead-state estimator in the loop (issue 15: the radar declared noisy,
0.05 m / 0.05 m/s / 0.1 m/s^2, 20 ms late; the same frames).

Target: p99.9 <= 200 us (pure), <= 100 us compiled.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
import uuid
from dataclasses import replace
from typing import Any

import can

from aebd import native
from aebd.codec import (
    AebDatabase,
    CanFrame,
    DriverInput,
    EgoMotion,
    Encoder,
    Powertrain,
    RadarLead,
    SimClock,
    WheelSpeeds,
    load_database,
)
from aebd.config import AebdConfig
from aebd.core import step
from aebd.core.params import LeadEstimatorParams
from aebd.icd import AEBD_RECEIVE_IDS
from aebd.runtime.bus import open_bus
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle, CoreStep
from aebd.runtime.rt_setup import freeze_gc, set_fifo_priority
from tools.timing import fastest_per_cycle, machine_tail, percentile_us

R_M = 0.353


def _frames(enc: Encoder, k: int) -> list[CanFrame]:
    """A lead braking in front of us every 2000 ticks (4 s): gap shrinking, then opening."""
    phase = k % 2000
    rel_mps = -12.0 if phase < 1000 else 6.0
    gap_m = (
        60.0
        + rel_mps * 0.002 * (phase if phase < 1000 else phase - 1000)
        - (0.0 if phase < 1000 else 24.0)
    )
    v = 20.0
    out = [
        enc.encode(RadarLead(True, max(gap_m, 1.0), rel_mps, 0.0)),
        enc.encode(WheelSpeeds(*(v / R_M,) * 4)),
        enc.encode(EgoMotion(v, -1.0, 1.0, 0.0)),
    ]
    if k % 5 == 0:
        out.append(enc.encode(Powertrain(50.0, 5.0)))
    if k % 10 == 0:
        out.append(enc.encode(DriverInput(False, True)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=50_000)
    ap.add_argument(
        "--fifo",
        type=int,
        default=0,
        metavar="PRIO",
        help="run under SCHED_FIFO at PRIO (needs privileges; 0: no)",
    )
    ap.add_argument("--filter", action="store_true", help="lead-state estimator on (issue 15)")
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="run the cycles N times; also print each cycle's fastest pass (the code's tail)",
    )
    ap.add_argument(
        "--gc-freeze",
        action="store_true",
        help="as the daemon with [runtime] gc_freeze = true: collect, freeze, no automatic GC",
    )
    ap.add_argument(
        "--telemetry",
        action="store_true",
        help="also time the cycles with live telemetry served to a connected client",
    )
    args = ap.parse_args(argv)
    print(native.describe())
    config = AebdConfig()
    if args.filter:
        est = LeadEstimatorParams(
            gap_std_m=0.05, rel_speed_std_mps=0.05, rel_accel_std_mps2=0.1, latency_s=0.02
        )
        config = replace(config, controller=replace(config.controller, estimator=est))
        print("lead-state estimator on (0.05 m, 0.05 m/s, 0.1 m/s^2, 20 ms)")
    if args.fifo:
        warning = set_fifo_priority(args.fifo)
        print(warning or f"SCHED_FIFO priority {args.fifo}")
    db = load_database()
    enc = Encoder(db)
    script = [_frames(enc, k) for k in range(args.cycles)]
    gc.collect()
    if args.gc_freeze:
        freeze_gc()
        print("garbage collector frozen and off in the loop ([runtime] gc_freeze)")
    passes = [_one_pass(config, db, script) for _ in range(max(1, args.repeat))]
    times, step_times, states = passes[0]
    print(
        f"bench_cycle: {len(times)} cycles (decode + step + encode), states seen: "
        f"{', '.join(sorted(states))}"
    )
    _print(sorted(times), "(target p99.9 <= 200 us pure, <= 100 us compiled)")
    print("  of which aebd.core.step alone:")
    _print(sorted(step_times), "")
    if len(passes) > 1:
        # The same cycles again, from a fresh ControlCycle: each cycle's cost is
        # deterministic, an interrupt or a neighbour's time slice is not, so the fastest of
        # the passes per cycle is the code's own cost and its tail the code's own tail.
        best = fastest_per_cycle([p[0] for p in passes])
        print(f"  each cycle's fastest of {len(passes)} passes (the code's own tail):")
        _print(sorted(best), "(target p99.9 <= 100 us compiled)")
    if args.telemetry:
        _telemetry_passes(config, db, script, passes, max(1, args.repeat))
    print(f"  {machine_tail()}")
    poll = _lockstep_poll_times(db, script)
    print(
        "bench_cycle: the daemon's share of an in-process lockstep tick: "
        "BusClockServer.poll on a python-can virtual bus (recv + cycle + send)"
    )
    _print(poll, "(aim ~50 us)")
    return 0


def _telemetry_passes(
    config: AebdConfig,
    db: AebDatabase,
    script: list[list[CanFrame]],
    bare: list[tuple[list[int], list[int], set[str]]],
    repeat: int,
) -> None:
    """The passes again with the tap, the publisher thread and a reading client."""
    import subprocess
    import sys
    import threading

    from aebd.telemetry.live import Telemetry

    tel = Telemetry("127.0.0.1:0", None)
    assert tel.server is not None
    url = f"ws://127.0.0.1:{tel.server.port}"
    code = (
        "import sys\n"
        "from aebd.telemetry.client import TelemetryClient\n"
        "c = TelemetryClient(sys.argv[1], ['/aebd/cycle', '/aebd/rates'])\n"
        "n = 0\n"
        "for _ in c.messages():\n"
        "    n += 1\n"
        "    if n == 1: print('reading', flush=True)\n"
    )
    client = subprocess.Popen(
        [sys.executable, "-P", "-c", code, url], stdout=subprocess.PIPE, text=True
    )
    try:
        tel.publisher.start()
        warm = ControlCycle(config, db)
        warm.observer = tel.tap
        assert client.stdout is not None
        ready = threading.Event()
        out = client.stdout

        def wait_reading() -> None:
            out.readline()
            ready.set()

        threading.Thread(target=wait_reading, daemon=True).start()
        k = 0
        while not ready.is_set():  # cycles until the client is subscribed and reading
            if client.poll() is not None:
                raise SystemExit("bench_cycle: the telemetry client exited")
            warm.run(k * 0.002, False, 0)
            k += 1
            time.sleep(0.002)
        passes = [_one_pass(config, db, script, tel.tap) for _ in range(repeat)]
        print(
            f"bench_cycle --telemetry: the same cycles, the tap observing, its publisher "
            f"thread serving {url} to a client in another process reading the cycle channel "
            f"({tel.publisher.messages} messages published, {tel.tap.dropped} dropped)"
        )
        print("  without telemetry (first pass):")
        _print(sorted(bare[0][0]), "")
        print("  with telemetry and a client (first pass):")
        _print(sorted(passes[0][0]), "(target: p99.9 at most 5 us above)")
        if repeat > 1:
            print(f"  each cycle's fastest of {repeat} passes, without / with:")
            _print(sorted(fastest_per_cycle([p[0] for p in bare])), "")
            _print(sorted(fastest_per_cycle([p[0] for p in passes])), "")
    finally:
        client.kill()
        client.wait()
        tel.close()


def _one_pass(
    config: AebdConfig,
    db: AebDatabase,
    script: list[list[CanFrame]],
    observer: Any = None,
) -> tuple[list[int], list[int], set[str]]:
    """Every cycle of ``script`` through a fresh ControlCycle: the cycle times (ns, in
    order), the core step's times, the states seen. ``observer``: the cycle's (telemetry)."""
    timed_step, step_times = _timed_core_step()
    cycle = ControlCycle(config, db, core_step=timed_step)
    cycle.observer = observer
    clock = time.perf_counter_ns
    times = [0] * len(script)
    states: set[str] = set()
    for k, frames in enumerate(script):
        now_s = k * 0.002
        t0 = clock()
        for f in frames:
            cycle.on_frame(f, now_s)
        cycle.run(now_s, k % 10 == 0, 0)
        t1 = clock()
        times[k] = t1 - t0
        out = cycle.last_outputs
        if out is not None:
            states.add(out.state.name)
        cycle.pop_events()
    return times, step_times, states


def _timed_core_step() -> tuple[CoreStep, list[int]]:
    """The core step wrapped in a stopwatch (given to the cycle as its ``core_step``), to
    tell the core's share from the glue's; and the list it fills."""
    clock = time.perf_counter_ns
    times: list[int] = []

    def timed(*args: Any) -> Any:
        t0 = clock()
        out = step(*args)
        times.append(clock() - t0)
        return out

    return timed, times


def _print(times: list[int], target: str) -> None:
    print(
        f"  p50 {percentile_us(times, 0.5):7.1f} us   p99 {percentile_us(times, 0.99):7.1f} us   "
        f"p99.9 {percentile_us(times, 0.999):7.1f} us   max {times[-1] / 1000:7.1f} us   "
        f"mean {statistics.fmean(times) / 1000:6.1f} us   {target}"
    )


def _lockstep_poll_times(db: AebDatabase, script: list[list[CanFrame]]) -> list[int]:
    channel = f"bench-cycle-{uuid.uuid4().hex}"
    sim = can.Bus(interface="virtual", channel=channel)
    daemon_bus = open_bus("virtual", channel, {}, AEBD_RECEIVE_IDS)
    server = BusClockServer(ControlCycle(AebdConfig(), db), daemon_bus)
    enc = Encoder(db)
    clock = time.perf_counter_ns
    times: list[int] = []
    gc.collect()
    for k, frames in enumerate(script):
        for f in [*frames, enc.encode(SimClock(k, 2000))]:
            sim.send(
                can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
            )
        t0 = clock()
        server.poll(0.0)
        times.append(clock() - t0)
        while sim.recv(0.0) is not None:
            pass
    sim.shutdown()
    daemon_bus.shutdown()
    times.sort()
    return times


if __name__ == "__main__":
    raise SystemExit(main())
