"""End-to-end latency: a radar sample sent by another process -> the command computed from it.

Starts ``aebd run`` (monotonic clock) as a subprocess on private udp_multicast groups
(hop_limit 0), or for the ICD path on a kernel SocketCAN channel as on a real host
(``--socketcan vcan0``; the QEMU vcan bench runs it there, tests/vcan), with AEB_STATUS on
every cycle, and plays the car's sensors from this process at their periods, on a
consistent lead 2 m/s slower than the ego at 20 m/s:

* ``--path icd`` (the ICD bus): RADAR_LEAD, wheels and ego motion at 500 Hz. Every 20-40 ms
  (sent at once, off the 2 ms grid, so at a random phase against the daemon's loop) the
  probe moves the lead's gap between 20.0 and 20.8 m, a step the lead-consistency check
  accepts (its gap tolerance is 1 m): TTC* moves between 10.0 and 10.4 s. The latency of
  a probe is from the send of its RADAR_LEAD to the arrival of the AEB_BRAKE_CMD of the
  cycle whose AEB_STATUS first shows the new TTC* (the command precedes the status).
* ``--path toyota`` (the RAV4 profile, ``--transmit``): its powertrain messages, and a scan
  of the 16 TRACK_A slots every 40-60 ms (at a random phase), the lead in slot 0; every
  third scan is a probe (the gap moves between 20.0 and 20.8 m). A car has no AEB_STATUS
  on the monotonic clock (``aebd.runtime.vehicle_outputs``), so the latency is from the
  send of the scan's last TRACK_A to the arrival of the next command frame: the cycle that
  ran on the scan, or (rarely, and only making the figure smaller) one that had started
  just before the scan arrived.

Both instants are taken here, on one clock. Where the tail goes: each probe slower than
``--slow-ms`` is put down to this process (for at least half of the probe's time its loop
did not run: preempted or paused, so its time stamps are late), to the daemon's loop (the
commands, one per cycle, stopped for more than 3 ms around it), to the daemon's decision
(its cycles ran, but the answer came more than two periods plus 1 ms after the probe) or
otherwise to the transport and the daemon's wake-up. The daemon's cycle gaps (between the commands'
arrivals) and the machine's own tails are printed beside the figures: a fixed piece of
arithmetic timed 20,000 times (``tools.timing.machine_tail``) and how late a 0.5 ms sleep
wakes (2,000 times), which is what a blocked daemon waits for. This process runs with its
garbage collector frozen, so that its own collections are not in the figures.

    .venv/bin/python bench/bench_latency.py [--path icd|toyota] [--seconds 20]
        [--trigger tick|radar] [--daemon-fifo PRIO] [--fifo PRIO] [--busy]
    .venv/bin/python bench/bench_latency.py --socketcan vcan0 [...]   # a kernel channel
    .venv/bin/python bench/bench_latency.py --transport [--seconds 10] [--fifo PRIO]

``--transport`` measures the transport alone: one frame to a process that sends it back at
once and the round trip, every 2 ms (both ends at ``--fifo``).

``--busy``: a second process spins on the other core for the run (the acceptance's "other
core busy"). Targets (issue 28): ICD p99 <= 0.5 ms without SCHED_FIFO on an otherwise idle
machine, <= 1.0 ms with the other core busy; Toyota scan end -> command p99 <= 0.7 ms.
"""

from __future__ import annotations

import argparse
import bisect
import gc
import itertools
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import can

from aebd import native
from aebd.codec import AebStatus, decode
from aebd.icd import STATUS_ID
from aebd.runtime.inputs import EXACT_ICD_RADAR
from aebd.runtime.rt_setup import set_fifo_priority
from tools.latency_sensors import Icd, Toyota
from tools.timing import machine_tail, wake_tail
from tools.udp_daemon import random_group

PERIOD_NS = 2_000_000
#: this process's loop not running for longer than this is a stall of its own (ns)
BENCH_STALL_NS = 500_000
#: commands (one per daemon cycle) further apart than this: the daemon's loop stalled (ns)
DAEMON_GAP_NS = 3_000_000
#: how long the daemon may take to send its first command (an emulated guest: tens of s)
START_LIMIT_S = 180.0


def pct(sorted_vals: Sequence[float], q: float) -> float:
    return sorted_vals[min(len(sorted_vals) - 1, round(q * (len(sorted_vals) - 1)))]


@dataclass(slots=True)
class Probe:
    sent_ns: int
    want_ttc_s: float  # ICD: the TTC* the probe makes; nan: the next command (Toyota)


@dataclass(slots=True)
class Record:
    """What the run saw: probe latencies, this loop's stalls, every command's arrival."""

    latencies: list[tuple[int, int]] = field(default_factory=list)  # (sent, answered) ns
    stalls: list[tuple[int, int]] = field(default_factory=list)
    commands: list[int] = field(default_factory=list)
    lost: int = 0


def measure(path: Icd | Toyota, proc: subprocess.Popen[str], seconds: float) -> Record:
    """Play the sensors and probes for ``seconds`` (after 2 s of settling)."""
    clock = time.monotonic_ns
    db = path.db
    rec = Record()
    buses = path.buses()
    status_bus = buses[0]
    probe: Probe | None = None
    next_probe_ns = clock() + 2_000_000_000  # let the daemon start and settle
    next_send_ns = clock()
    last_cmd_ns: int | None = None
    cycle_id: int | None = None
    t_end = clock() + int((seconds + 2.0) * 1e9)
    last_iter = clock()
    started = False  # the clock starts at the daemon's first command (a slow start waits)
    give_up_ns = clock() + int(START_LIMIT_S * 1e9)
    while proc.poll() is None:
        now = clock()
        if now - last_iter > BENCH_STALL_NS:
            rec.stalls.append((last_iter, now))
        last_iter = now
        if not started:
            if last_cmd_ns is not None:
                started = True
                next_probe_ns = now + 2_000_000_000
                t_end = now + int((seconds + 2.0) * 1e9)
                rec.commands.clear()
            elif now >= give_up_ns:
                break
            else:
                next_probe_ns = t_end = now + 2_000_000_000
        if now >= t_end:
            break
        may_probe = probe is None and now >= next_probe_ns
        if may_probe and path.probe_ready(now):
            sent, want = path.probe(clock)
            probe = Probe(sent, want)
        path.background(now, may_probe)
        if now >= next_send_ns:
            path.tick()
            next_send_ns += PERIOD_NS
            if next_send_ns < now:
                next_send_ns = now + PERIOD_NS
        for bus in buses:
            m = bus.recv(0.0001 if bus is status_bus else 0.0)
            if m is None:
                continue
            t_rx = clock()
            if path.is_own(m.arbitration_id, bytes(m.data)):
                continue
            if path.is_command(bus, m.arbitration_id):
                last_cmd_ns = t_rx
                if cycle_id is None:
                    cycle_id = m.arbitration_id  # one frame of each cycle's command
                if m.arbitration_id == cycle_id:
                    rec.commands.append(t_rx)
                if probe is not None and probe.want_ttc_s != probe.want_ttc_s:
                    rec.latencies.append((probe.sent_ns, t_rx))  # Toyota: the next command
                    probe = None
            elif bus is status_bus and m.arbitration_id == STATUS_ID:
                st = decode(db, STATUS_ID, bytes(m.data)).message
                if not isinstance(st, AebStatus):
                    continue
                if probe is None or last_cmd_ns is None or last_cmd_ns < probe.sent_ns:
                    continue
                if abs(st.ttc_star_s - probe.want_ttc_s) < 0.15:
                    rec.latencies.append((probe.sent_ns, last_cmd_ns))
                    probe = None
                    next_probe_ns = clock() + random.randint(20_000_000, 40_000_000)
        if probe is not None and clock() - probe.sent_ns > 200_000_000:
            rec.lost += 1
            probe = None
    return rec


def attribute(rec: Record, slow_ns: int) -> dict[str, list[float]]:
    """The probes slower than ``slow_ns`` by where their time went (see the docstring)."""
    out: dict[str, list[float]] = {
        "bench": [],
        "daemon loop": [],
        "cycles ran, answer later": [],
        "transport/wake-up": [],
    }
    cmds = rec.commands
    for sent, got in rec.latencies:
        lat = got - sent
        if lat <= slow_ns:
            continue
        stalled = sum(max(0, min(b, got) - max(a, sent)) for a, b in rec.stalls)
        i = bisect.bisect_left(cmds, sent - PERIOD_NS)
        j = bisect.bisect_right(cmds, got)
        gaps = [b - a for a, b in itertools.pairwise(cmds[i:j])]
        if 2 * stalled >= lat:
            out["bench"].append(lat / 1e6)
        elif gaps and max(gaps) > DAEMON_GAP_NS:
            out["daemon loop"].append(lat / 1e6)
        elif lat > 2 * PERIOD_NS + 1_000_000:
            out["cycles ran, answer later"].append(lat / 1e6)
        else:
            out["transport/wake-up"].append(lat / 1e6)
    return out


def _echo(group: str, port: int, seconds: float, fifo: int) -> int:
    """The transport's far end: every frame 0x100 back as 0x101 (``--echo``)."""
    if fifo:
        set_fifo_priority(fifo)
    bus = can.Bus(interface="udp_multicast", channel=group, port=port, hop_limit=0)
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        m = bus.recv(0.1)
        if m is not None and m.arbitration_id == 0x100:
            bus.send(can.Message(arbitration_id=0x101, data=m.data, is_extended_id=False))
    bus.shutdown()
    return 0


def transport(seconds: float, fifo: int) -> list[float]:
    """Round trips of one frame to an echoing process and back (ms), every 2 ms."""
    group, port = random_group()
    bus = can.Bus(interface="udp_multicast", channel=group, port=port, hop_limit=0)
    argv = [sys.executable, "-P", __file__, "--echo", f"{group}:{port}:{seconds + 3}"]
    child = subprocess.Popen([*argv, "--fifo", str(fifo)])
    clock = time.monotonic_ns
    rtts: list[float] = []
    try:
        time.sleep(1.0)
        t_end = clock() + int(seconds * 1e9)
        k = 0
        while clock() < t_end and child.poll() is None:
            k += 1
            data = k.to_bytes(4, "little")
            t0 = clock()
            bus.send(can.Message(arbitration_id=0x100, data=data, is_extended_id=False))
            while clock() - t0 < 100_000_000:
                m = bus.recv(0.05)
                if m is not None and m.arbitration_id == 0x101 and bytes(m.data) == data:
                    rtts.append((clock() - t0) / 1e6)
                    break
            time.sleep(0.002)
    finally:
        child.kill()
        child.wait()
        bus.shutdown()
    return sorted(rtts)


def _spinner() -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--path", choices=("icd", "toyota"), default="icd")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument(
        "--trigger",
        choices=("tick", "radar"),
        default=None,
        help="[runtime] trigger for the daemon (default: the daemon's own default)",
    )
    ap.add_argument(
        "--daemon-fifo",
        type=int,
        default=0,
        metavar="PRIO",
        help="[runtime] realtime_priority for the daemon (0: none)",
    )
    ap.add_argument(
        "--fifo",
        type=int,
        default=0,
        metavar="PRIO",
        help="SCHED_FIFO priority for this (sensor) process (0: none)",
    )
    ap.add_argument(
        "--socketcan",
        metavar="CHANNEL",
        help="the ICD path on a kernel SocketCAN channel (vcan0, can0) instead of udp_multicast",
    )
    ap.add_argument(
        "--daemon-runtime",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="another [runtime] setting for the daemon, TOML value (repeatable)",
    )
    ap.add_argument(
        "--tail-samples",
        type=int,
        default=20_000,
        metavar="N",
        help="samples of the machine's own tails (fewer on an emulated guest)",
    )
    ap.add_argument("--busy", action="store_true", help="a second process spins meanwhile")
    ap.add_argument("--mlock", action="store_true", help="[runtime] mlock = true (pre-faulted)")
    ap.add_argument("--slow-ms", type=float, default=1.0, help="the tail attributed (ms)")
    ap.add_argument(
        "--gaps",
        default="20.0,20.8",
        metavar="A,B",
        help="the probe's two gaps (m); the old probe was 20,40 (a new object each step)",
    )
    ap.add_argument(
        "--no-lead-consistency",
        action="store_true",
        help="[lead_consistency] enabled = false for the daemon",
    )
    ap.add_argument(
        "--transport",
        action="store_true",
        help="only the transport: round trips to an echoing process (no daemon)",
    )
    ap.add_argument("--echo", help=argparse.SUPPRESS)  # GROUP:PORT:SECONDS, the far end
    args = ap.parse_args(argv)
    if args.echo:
        group, port, secs = args.echo.rsplit(":", 2)
        return _echo(group, int(port), float(secs), args.fifo)
    print(native.describe())
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (1 and 5 min)")
    print(machine_tail(args.tail_samples))
    print(wake_tail(max(10, args.tail_samples // 10)))
    if args.fifo:
        print(set_fifo_priority(args.fifo) or f"sensor process SCHED_FIFO {args.fifo}")
    if args.transport:
        rtt = transport(args.seconds, args.fifo)
        if not rtt:
            print("bench_latency --transport: no round trip came back")
            return 1
        print(
            f"bench_latency --transport: {len(rtt)} round trips over udp_multicast (python-can,"
            f" both ends SCHED_FIFO {args.fifo or 'off'}): p50 {pct(rtt, 0.5):.3f} ms  p99 "
            f"{pct(rtt, 0.99):.3f} ms  p99.9 {pct(rtt, 0.999):.3f} ms  max {rtt[-1]:.3f} ms "
            "(two hops: one hop is about half)"
        )
        return 0
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as cfg:
        cfg.write(
            f"[runtime]\nstatus_period_cycles = 1\nrealtime_priority = "
            f"{args.daemon_fifo}\ngc_freeze = true\nmlock = {str(args.mlock).lower()}\n"
            + (f'trigger = "{args.trigger}"\n' if args.trigger else "")
            + "".join(f"{kv}\n" for kv in args.daemon_runtime)
            + ("[lead_consistency]\nenabled = false\n" if args.no_lead_consistency else "")
            # the probe's radar is exact and says so (aebd's default assumes a real one,
            # whose estimator would smooth the probe's step over several samples)
            + ("[estimator]\n" + "".join(f"{k} = {v}\n" for k, v in EXACT_ICD_RADAR.items()))
        )
    a, b = (float(x) for x in args.gaps.split(","))
    if args.socketcan and args.path != "icd":
        print("bench_latency: --socketcan is for --path icd only (a car needs its channels)")
        return 2
    try:
        path: Icd | Toyota = (
            Icd(cfg.name, (a, b), args.socketcan)
            if args.path == "icd"
            else Toyota(cfg.name, (a, b))
        )
    except (OSError, can.CanError) as e:
        os.unlink(cfg.name)
        print(f"bench_latency: cannot open the bus: {e}")
        return 2
    spinner = _spinner() if args.busy else None
    proc = subprocess.Popen(path.argv, stderr=subprocess.PIPE, text=True)
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        rec = measure(path, proc, args.seconds)
    finally:
        gc.enable()
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        if spinner is not None:
            spinner.kill()
            spinner.wait()
        path.close()
        os.unlink(cfg.name)
    err = proc.stderr.read() if proc.stderr else ""
    if not rec.latencies:
        print("bench_latency: no probe answered; daemon said:\n" + err)
        return 1
    started = [line for line in err.splitlines() if "aebd started" in line]
    lat = sorted((b - a) / 1e6 for a, b in rec.latencies)
    print(
        f"bench_latency: {len(lat)} probes over "
        f"{f'socketcan {args.socketcan}' if args.socketcan else 'udp_multicast'} "
        f"({rec.lost} unanswered), "
        f"path {args.path}, daemon trigger {args.trigger or 'default'}, daemon SCHED_FIFO "
        f"{args.daemon_fifo or 'off'}{', other core busy' if args.busy else ''}"
    )
    if started:
        print(f"  daemon: {started[0].split('aebd started: ', 1)[-1]}")
    stopped = [line for line in err.splitlines() if "aebd stopped" in line]
    if stopped:
        print(f"  daemon: {stopped[0].split('aebd stopped: ', 1)[-1]}")
    faults = [
        line.split("reason=", 1)[-1].split()[0] for line in err.splitlines() if "-> FAULT" in line
    ]
    if faults:  # a probe during a FAULT (stale inputs: this process stalled) waits it out
        kinds = ", ".join(f"{k} x{faults.count(k)}" for k in sorted(set(faults)))
        print(f"  daemon went to FAULT {len(faults)} times ({kinds})")
    print(
        f"  {path.name}  p50 {pct(lat, 0.5):.3f} ms  p99 {pct(lat, 0.99):.3f} ms  "
        f"p99.9 {pct(lat, 0.999):.3f} ms  max {lat[-1]:.3f} ms  mean "
        f"{statistics.fmean(lat):.3f} ms"
    )
    gaps = sorted(b - a for a, b in itertools.pairwise(rec.commands))
    if gaps:
        print(
            f"  daemon cycle gaps (commands' arrivals): p50 {pct(gaps, 0.5) / 1e6:.3f} ms, "
            f"p99 {pct(gaps, 0.99) / 1e6:.3f} ms, max {gaps[-1] / 1e6:.3f} ms, "
            f"{sum(g > 2_200_000 for g in gaps)} above 2.2 ms of {len(gaps)}"
        )
    stall_ms = sorted((b - a) / 1e6 for a, b in rec.stalls)
    print(
        f"  this process's own stalls > {BENCH_STALL_NS / 1e6:g} ms: {len(stall_ms)}"
        + (f" (max {stall_ms[-1]:.1f} ms)" if stall_ms else "")
    )
    where = attribute(rec, round(args.slow_ms * 1e6))
    slow = sum(len(v) for v in where.values())
    print(f"  probes slower than {args.slow_ms:g} ms: {slow} of {len(lat)}, by where:")
    for what, vals in where.items():
        if vals:
            print(
                f"    {what:25s} {len(vals):4d}  median {statistics.median(vals):.2f} ms  "
                f"max {max(vals):.2f} ms"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
