"""Real-time soak: the daemon on its monotonic clock against ICD traffic plus foreign frames.

    .venv/bin/python bench/bench_soak.py [--seconds 600] [--foreign-rate 2000]
        [--stall-every 0] [--stall-ms 200] [--rss-every 30] [--daemon-arg ARG ...]

``aebd run --clock monotonic`` runs as a child process on ``udp_multicast`` (a random
group and port, ``hop_limit=0``: nothing leaves the host). A sender in this process keeps
the ICD's rates on absolute 2 ms deadlines (RADAR_LEAD, WHEEL_SPEEDS, EGO_MOTION every
2 ms, POWERTRAIN 10 ms, DRIVER_INPUT 20 ms; a steady following at 50 m, no threat) and
adds ``--foreign-rate`` frames/s the daemon does not use (unknown standard ids and
extended ids). With ``--stall-every S`` the sender stops all sensor frames for
``--stall-ms`` every S seconds (a stalled sender). A listener process records every
AEB_BRAKE_CMD and AEB_STATUS.

Printed: the daemon's RSS over time (every ``--rss-every`` s), the gaps between AEB_STATUS
frames as received (p50, p99, max, how many over 20 and 25 ms), the overruns (from
CYCLE_OVERRUNS), the statuses in FAULT and the fault bits seen, brake requests, the
sender's own lateness, and with stalls the time from silence to the first FAULT status and
from the sensors' return to the first STANDBY status. udp_multicast may lose a datagram
now and then: a lost status shows as one 40 ms gap.

With ``--vehicle NAME`` (issue 23) the daemon runs on that car's profile (``aebd run
--vehicle NAME --clock monotonic --transmit``, one udp_multicast group per channel role):
the sender keeps each of the car's messages at its own period (a steady following, the lead
at 60 m: no threat), puts an invalid frame of :mod:`hil_sim.hostile_vehicle` before one
genuine frame in ``1 / --hostile-rate`` (checksum-valid garbage in the radar's track or
SCC11 frames, truncated frames, counter jumps) and adds ``--foreign-rate`` foreign frames/s
on *every* channel. A car sends no AEB_STATUS in real time: printed are the daemon's RSS,
the car's command frames received (their gaps) and the brake requests among them (any is
caused by invalid frames).
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing as mp
import os
import random
import signal
import subprocess
import tempfile
import time
from multiprocessing.connection import Connection
from pathlib import Path

import can

from aebd.codec import (
    AebBrakeCmd,
    AebStatus,
    Encoder,
    decode,
    load_database,
)
from aebd.icd import fault_names
from aebd.vehicles import load_profile
from aebd.vehicles.codec import ProfileCodec
from hil_sim.hostile_vehicle import CarHostileNode
from tests.runtime.vehicle_bench import World, due_messages, periods_ticks, sensor_values
from tools import steady_following
from tools.udp_daemon import aebd_run_argv, random_group

DB = load_database()
PERIOD_NS = 2_000_000


def _rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def _listen(group: str, port: int, ids: list[int], stop_at: float, conn: Connection) -> None:
    """Child process: record (monotonic time, id, payload) of the ``ids`` until stop_at."""
    bus = can.Bus(
        interface="udp_multicast",
        channel=group,
        port=port,
        hop_limit=0,
        can_filters=[{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids],
    )
    out: list[tuple[float, int, bytes]] = []
    try:
        while time.monotonic() < stop_at:
            try:
                m = bus.recv(0.05)
            except can.CanError:
                continue
            if m is not None and not m.is_extended_id and m.arbitration_id in ids:
                out.append((time.monotonic(), m.arbitration_id, bytes(m.data)))
    finally:
        bus.shutdown()
    conn.send(out)
    conn.close()


def _pace(deadline_ns: int, late_ns: list[int]) -> float:
    """Sleep until the tick's absolute deadline (or note how late it is); the time (s)."""
    now_ns = time.monotonic_ns()
    if deadline_ns > now_ns:
        time.sleep((deadline_ns - now_ns) / 1e9)
    else:
        late_ns.append(now_ns - deadline_ns)
    return time.monotonic()


def _note_rss(pid: int, rss: list[tuple[float, float]], t_s: float, show: bool) -> None:
    """The daemon's RSS at ``t_s`` (s from the start) into ``rss``, printed if ``show``."""
    mb = _rss_mb(pid)
    if mb is not None:
        rss.append((t_s, mb))
        if show:
            print(f"  t={t_s:6.0f} s  daemon RSS {mb:.1f} MB", flush=True)


def _stop(
    proc: subprocess.Popen[bytes], parent: Connection, listener: mp.Process
) -> list[tuple[float, int, bytes]]:
    """The listener's records; the daemon stopped (SIGTERM, killed after 10 s)."""
    records: list[tuple[float, int, bytes]] = (
        parent.recv() if listener.is_alive() or parent.poll(5.0) else []
    )
    listener.join(5.0)
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10.0)
    except subprocess.TimeoutExpired:
        proc.kill()
    return records


def _vehicle_soak(args: argparse.Namespace) -> None:
    profile = load_profile(args.vehicle)
    car = ProfileCodec(profile)
    roles = sorted(profile.channels)
    _, port = random_group()
    groups = {role: random_group()[0] for role in roles}
    tx_role = next(iter({profile.messages[o.message].channel for o in profile.outputs.values()}))
    tx_ids = sorted(i for r, i in car.output_ids() if r == tx_role)
    tmp = Path(tempfile.mkdtemp(prefix="aebd-soak-"))
    config = tmp / "aebd.toml"
    config.write_text('[runtime]\nlog_level = "warning"\n')
    daemon_log = (tmp / "aebd.stderr").open("w")
    cmd = [*aebd_run_argv(groups[roles[0]], port), "--vehicle", args.vehicle, "--transmit"]
    cmd += ["--config", str(config), "--clock", "monotonic", "--bus-arg", "hop_limit=0"]
    for role in roles:
        cmd += ["--channel-map", f"{role}={groups[role]}"]
    proc = subprocess.Popen([*cmd, *args.daemon_arg], stdout=subprocess.DEVNULL, stderr=daemon_log)
    time.sleep(3.0)
    start = time.monotonic()
    stop_at = start + args.seconds
    parent, child = mp.Pipe(duplex=False)
    listener = mp.Process(
        target=_listen,
        args=(groups[tx_role], port, tx_ids, stop_at + 0.5, child),
        daemon=True,
    )
    listener.start()
    buses = {
        r: can.Bus(interface="udp_multicast", channel=groups[r], port=port, hop_limit=0)
        for r in roles
    }
    node = CarHostileNode(ProfileCodec(profile), args.seed, args.hostile_rate)
    world = World(lead_gap_m=60.0)
    periods = periods_ticks(profile)
    values = sensor_values(profile, world)
    per_tick = args.foreign_rate * PERIOD_NS / 1e9
    foreign_due = 0.0
    rss: list[tuple[float, float]] = []
    next_rss = start
    late_ns: list[int] = []
    sent = hostile = 0
    t0 = time.monotonic_ns()
    k = 0
    print(
        f"soak: {args.vehicle}, {args.seconds:g} s, foreign {args.foreign_rate}/s on each of "
        f"{len(roles)} channel(s), hostile rate {args.hostile_rate}, daemon pid {proc.pid}",
        flush=True,
    )

    def send(role: str, frame_id: int, data: bytes) -> None:
        buses[role].send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    try:
        while True:
            now = _pace(t0 + k * PERIOD_NS, late_ns)
            if now >= stop_at or proc.poll() is not None:
                break
            for name, role, frame_id, track in due_messages(car, world, periods, k):
                data = car.encode_sensor(name, values, track=track).data
                for bad in node.precede(role, frame_id, data):
                    send(*bad)
                    hostile += 1
                send(role, frame_id, data)
                sent += 1
            foreign_due += per_tick
            while foreign_due >= 1.0:
                foreign_due -= 1.0
                for role in roles:
                    send(*node.foreign(role))
            if now >= next_rss:
                _note_rss(proc.pid, rss, now - start, True)
                next_rss += args.rss_every
            k += 1
    finally:
        _note_rss(proc.pid, rss, time.monotonic() - start, False)
        records = _stop(proc, parent, listener)
        for bus in buses.values():
            bus.shutdown()
        daemon_log.close()
    steady = [(t, i, d) for t, i, d in records if start + 1.0 <= t <= stop_at]
    brakes = 0
    gaps_ms: list[float] = []
    for frame_id in tx_ids:
        times = [t for t, i, _d in steady if i == frame_id]
        gaps_ms += [(b - a) * 1e3 for a, b in itertools.pairwise(times)]
    for _t, i, d in records:
        decoded = car.decode_command(tx_role, i, d)
        if decoded is not None and (decoded.active or decoded.pressure_mpa > 0.0):
            brakes += 1
    print(
        f"sender: {sent} genuine frames, {hostile} invalid ({dict(node.made)}), "
        f"late ticks {len(late_ns)}, max late {max(late_ns, default=0) / 1e6:.1f} ms"
    )
    print("daemon RSS (MB): " + ", ".join(f"{t:.0f} s {r:.1f}" for t, r in rss))
    print(
        f"command frames received: {len(records)} ({len(tx_ids)} ids); gaps p50 "
        f"{_pct(gaps_ms, 0.5):.2f} ms, p99 {_pct(gaps_ms, 0.99):.2f} ms, max "
        f"{max(gaps_ms, default=0):.2f} ms"
    )
    print(f"brake requests: {brakes}")
    tail = (tmp / "aebd.stderr").read_text().strip().splitlines()
    print(
        f"daemon exit {proc.returncode}; stderr lines: {len(tail)}"
        + (f"; last: {tail[-1]}" if tail else "")
    )


def _pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--foreign-rate", type=int, default=2000, help="foreign frames/s")
    ap.add_argument("--stall-every", type=float, default=0.0, help="s between sender stalls")
    ap.add_argument("--stall-ms", type=float, default=200.0)
    ap.add_argument("--rss-every", type=float, default=30.0)
    ap.add_argument("--daemon-arg", action="append", default=[], help="extra aebd run arg")
    ap.add_argument("--vehicle", help="soak this car profile's path instead (issue 23)")
    ap.add_argument("--hostile-rate", type=float, default=0.2, help="--vehicle: invalid/genuine")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    if args.vehicle:
        _vehicle_soak(args)
        return

    group, port = random_group()
    tmp = Path(tempfile.mkdtemp(prefix="aebd-soak-"))
    config = tmp / "aebd.toml"
    config.write_text('[runtime]\nlog_level = "warning"\n')
    daemon_log = (tmp / "aebd.stderr").open("w")
    cmd = aebd_run_argv(
        group, port, "--config", str(config), "--clock", "monotonic", *args.daemon_arg
    )
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=daemon_log)
    time.sleep(3.0)  # interpreter and imports before the first deadline
    start = time.monotonic()
    stop_at = start + args.seconds
    parent, child = mp.Pipe(duplex=False)
    listener = mp.Process(
        target=_listen, args=(group, port, [0x200, 0x210], stop_at + 0.5, child), daemon=True
    )
    listener.start()

    bus = can.Bus(interface="udp_multicast", channel=group, port=port, hop_limit=0)
    enc = Encoder(DB)
    foreign_ids = [0x300, 0x3A5, 0x400, 0x555, 0x6FF]
    per_tick = args.foreign_rate * PERIOD_NS / 1e9
    foreign_due = 0.0
    rss: list[tuple[float, float]] = []
    next_rss = start
    stalls: list[tuple[float, float]] = []  # (silence start, resume), monotonic s
    stall_until = 0.0
    next_stall = start + args.stall_every if args.stall_every > 0 else float("inf")
    late_ns: list[int] = []
    sent = foreign = 0
    t0 = time.monotonic_ns()
    k = 0
    print(
        f"soak: {args.seconds:g} s, foreign {args.foreign_rate}/s, daemon pid {proc.pid}, "
        f"group {group}:{port}",
        flush=True,
    )
    try:
        while True:
            now = _pace(t0 + k * PERIOD_NS, late_ns)
            if now >= stop_at:
                break
            if proc.poll() is not None:
                print(f"daemon exited with {proc.returncode}", flush=True)
                break
            if now >= next_stall:
                stall_until = now + args.stall_ms / 1000
                stalls.append((now, stall_until))
                next_stall += args.stall_every
            msgs = [] if now < stall_until else steady_following.due(k)
            for m in msgs:
                f = enc.encode(m)
                bus.send(
                    can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
                )
                sent += 1
            foreign_due += per_tick
            while foreign_due >= 1.0:
                foreign_due -= 1.0
                if foreign % 2:
                    fm = can.Message(
                        arbitration_id=random.choice(foreign_ids),
                        data=os.urandom(8),
                        is_extended_id=False,
                    )
                else:
                    fm = can.Message(
                        arbitration_id=random.randint(0x800, 0x1FFFFFFF),
                        data=os.urandom(8),
                        is_extended_id=True,
                    )
                bus.send(fm)
                foreign += 1
            if now >= next_rss:
                _note_rss(proc.pid, rss, now - start, True)
                next_rss += args.rss_every
            k += 1
    finally:
        _note_rss(proc.pid, rss, time.monotonic() - start, False)
        records = _stop(proc, parent, listener)
        bus.shutdown()
        daemon_log.close()

    statuses: list[tuple[float, AebStatus]] = []
    cmds: list[AebBrakeCmd] = []
    for t, i, d in records:
        msg = decode(DB, i, d).message
        if isinstance(msg, AebStatus):
            statuses.append((t, msg))
        elif isinstance(msg, AebBrakeCmd):
            cmds.append(msg)
    brakes = sum(1 for c in cmds if c.brake_req_active)
    # skip the start-up (inputs stale until the first frames) and the shutdown frames
    steady = [(t, s) for t, s in statuses if start + 1.0 <= t <= stop_at]
    gaps_ms = [(b[0] - a[0]) * 1e3 for a, b in itertools.pairwise(steady)]
    overruns = 0
    for (_, a), (_, b) in itertools.pairwise(steady):
        overruns += (b.cycle_overruns - a.cycle_overruns) % 256
    in_stall = [any(s0 <= t <= s1 + 0.2 for s0, s1 in stalls) for t, _ in steady]
    faults = [s for (_, s), st in zip(steady, in_stall, strict=True) if s.state == 5 and not st]
    flags = 0
    for _, s in steady:
        flags |= s.fault_flags
    print(
        f"sender: {sent} ICD frames, {foreign} foreign frames in {args.seconds:g} s "
        f"({foreign / args.seconds:.0f}/s); late ticks {len(late_ns)}, max late "
        f"{max(late_ns, default=0) / 1e6:.1f} ms"
    )
    print("daemon RSS (MB): " + ", ".join(f"{t:.0f} s {r:.1f}" for t, r in rss))
    print(
        f"AEB_STATUS received: {len(statuses)}; gaps p50 {_pct(gaps_ms, 0.5):.2f} ms, "
        f"p99 {_pct(gaps_ms, 0.99):.2f} ms, max {max(gaps_ms, default=0):.2f} ms, "
        f"> 20.5 ms: {sum(g > 20.5 for g in gaps_ms)}, > 25 ms: {sum(g > 25 for g in gaps_ms)}"
    )
    print(f"overruns (CYCLE_OVERRUNS): {overruns}")
    print(
        f"statuses in FAULT outside stalls: {len(faults)} of {len(steady)}; fault bits seen "
        f"{flags:#04x} ({fault_names(flags)})"
    )
    print(f"AEB_BRAKE_CMD received: {len(cmds)}, brake requests: {brakes}")
    for s0, s1 in stalls:
        fault_t = next((t for t, s in steady if t >= s0 and s.state == 5), None)
        back_t = next(
            (t for t, s in steady if t >= s1 and s.state == 0 and s.fault_flags == 0), None
        )
        print(
            f"  stall at {s0 - start:7.1f} s: FAULT after "
            f"{'-' if fault_t is None else f'{(fault_t - s0) * 1e3:.0f} ms'}, STANDBY "
            f"{'-' if back_t is None else f'{(back_t - s1) * 1e3:.0f} ms'} after the return"
        )
    tail = (tmp / "aebd.stderr").read_text().strip().splitlines()
    print(
        f"daemon exit {proc.returncode}; stderr lines: {len(tail)}"
        + (f"; last: {tail[-1]}" if tail else "")
    )


if __name__ == "__main__":
    main()
