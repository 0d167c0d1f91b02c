"""Fuzz campaign: a million invalid frames against the daemon; prints what it did.

    .venv/bin/python bench/bench_fuzz.py [--frames 1000000] [--per-tick 8] [--seed 1]
    .venv/bin/python bench/bench_fuzz.py --vehicle toyota_rav4_2017|hyundai_kona_ev_2019
        [--seconds 300] [--seed 1]

``--vehicle``: the car path instead (issue 23, :mod:`tests.fuzz.vehicle_campaign`): aebd on
the car's profile in lockstep in process, a steady following, one genuine frame in five
preceded by an invalid one aimed at its message (checksum-valid garbage in the radar's
track or SCC11 frames, truncated frames, counter jumps: :mod:`hil_sim.hostile_vehicle`) and
foreign ids at 2,000 frames/s on every channel, for ``--seconds`` of bus time; then clean
traffic until STANDBY without faults. Printed: frames by kind, ticks answered, brake
commands (any is caused by frames a consistent world could not produce), samples the
lead-consistency rule did not take, ticks without a lead, fault bits, recovery, wall time,
RSS.

The daemon (``BusClockServer`` with the ICD's receive filters, which ``BusIO`` applies
itself) and a simulator side share an in-process PairBus, in lockstep: per 2 ms tick the
genuine ICD traffic of a steady following at 50 m (no threat: any brake request is caused
by invalid data), ``--per-tick`` invalid frames of every kind of :mod:`hil_sim.hostile`
mixed in, then SIM_CLOCK. After the campaign, clean traffic until the daemon is back in
STANDBY without faults.

Printed: invalid frames tried (per kind), genuine frames, ticks sent and answered (one
AEB_BRAKE_CMD each), brake requests (from invalid data), exceptions, the highest rx error
count, the fault bits seen, the ticks to recover, the wall time and the RSS at start and
end.
"""

from __future__ import annotations

import argparse
import logging
import resource
import time
from typing import Any

import can

from aebd.codec import (
    AebBrakeCmd,
    Encoder,
    SimClock,
    decode,
    load_database,
)
from aebd.config import AebdConfig
from aebd.icd import AEBD_RECEIVE_IDS, AebState, fault_names
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from hil_sim.hostile import HostileNode
from hil_sim.pairbus import PairBus
from tests.fuzz.vehicle_campaign import Campaign as CarCampaign
from tools import steady_following

DB = load_database()


def _rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class _LineCounter(logging.Handler):
    """Counts the daemon's log lines by level instead of printing them."""

    def __init__(self) -> None:
        super().__init__()
        self.lines: dict[str, int] = {}
        self.chars = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.lines[record.levelname] = self.lines.get(record.levelname, 0) + 1
        self.chars += len(record.getMessage()) + len(record.levelname) + 2


class Campaign:
    def __init__(self, seed: int) -> None:
        self.sim, self.daemon = PairBus.pair("fuzz")
        self.daemon.set_filters(
            [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in AEBD_RECEIVE_IDS]
        )
        self.cycle = ControlCycle(AebdConfig(), DB)
        self.server = BusClockServer(self.cycle, self.daemon)
        self.enc = Encoder(DB)
        self.node = HostileNode(DB, seed)
        self.k = 0
        self.hostile = self.genuine = self.answered = self.brakes = self.errors = 0
        self.max_error_count = 0
        self.flags_seen = 0

    def _send(self, frame: Any) -> None:
        self.sim.send(
            can.Message(arbitration_id=frame.arbitration_id, data=frame.data, is_extended_id=False)
        )

    def tick(self, per_tick: int) -> None:
        k = self.k
        msgs = steady_following.due(k)
        node = self.node
        for i, msg in enumerate(msgs):
            frame = self.enc.encode(msg)
            self._send(frame)
            self.genuine += 1
            if per_tick:
                node.observe(frame)
                for _ in range(per_tick // len(msgs) + (i < per_tick % len(msgs))):
                    self.sim.send(node.frame()[1])
                    self.hostile += 1
        self._send(self.enc.encode(SimClock(k, 2000)))
        self.k += 1
        try:
            for _ in range(100):  # a spent drain budget returns early: poll again
                if self.server.poll(0.0):
                    break
        except Exception:  # counted and printed: the daemon must never raise
            self.errors += 1
        while (m := self.sim.recv(0.0)) is not None:
            answer = decode(DB, m.arbitration_id, bytes(m.data)).message
            if isinstance(answer, AebBrakeCmd):
                self.answered += 1
                if answer.brake_req_active or answer.pressure_req_mpa > 0.0:
                    self.brakes += 1
        self.flags_seen |= self.cycle.fault_flags

    def clean(self) -> bool:
        out = self.cycle.last_outputs
        return out is not None and out.state is AebState.STANDBY and self.cycle.fault_flags == 0


def _vehicle(car: str, seconds: float, seed: int, counter: _LineCounter) -> None:
    c = CarCampaign(car, seed)
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    c.run(0.5, on=False)
    out = c.bench.cycle.last_outputs
    assert out is not None and out.state is AebState.STANDBY, "did not settle"
    chunk = 10.0
    done = 0.0
    while done < seconds:
        c.run(min(chunk, seconds - done), on=True)
        done += chunk
        print(f"  {min(done, seconds):>6.0f} s of bus time, {c.brakes} brake commands", flush=True)
    recover = 0
    while recover < 5000:
        out = c.bench.cycle.last_outputs
        if out is not None and out.state is AebState.STANDBY and c.bench.cycle.fault_flags == 0:
            break
        c.run(0.002, on=False)
        recover += 1
    wall = time.perf_counter() - t0
    made = c.node.made
    ticks = round((0.5 + seconds) / 0.002) + recover
    print(f"vehicle {car}, seed {seed}: {seconds:.0f} s of bus time under attack")
    print("invalid frames: " + ", ".join(f"{k} {n}" for k, n in sorted(made.items())))
    roles = len(c.bench.profile.channels)
    print(f"  ({made['foreign_id'] / seconds:,.0f} foreign frames/s over {roles} channel(s))")
    print(f"ticks: {ticks}, answered: {c.answered}")
    print(f"brake commands from invalid data: {c.brakes}")
    print(f"samples the lead-consistency rule did not take: {c.rejected()}")
    print(f"ticks without a lead while under attack: {c.lead_lost}")
    print(f"fault bits seen: {c.flags_seen:#04x} ({fault_names(c.flags_seen)})")
    state = "STANDBY, no faults" if recover < 5000 else "NOT recovered"
    print(f"recovery after the campaign: {recover} ticks ({recover * 2} ms), {state}")
    print(f"daemon log lines: {sum(counter.lines.values())}")
    print(f"wall time: {wall:.1f} s; RSS: {rss0:.1f} MB at start, {_rss_mb():.1f} MB at the end")
    c.bench.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1_000_000, help="invalid frames to send")
    ap.add_argument("--per-tick", type=int, default=8, help="invalid frames per 2 ms tick")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--vehicle", help="fuzz this car profile's path instead (issue 23)")
    ap.add_argument("--seconds", type=float, default=300.0, help="--vehicle: bus time (s)")
    args = ap.parse_args()
    counter = _LineCounter()
    aebd_log = logging.getLogger("aebd")
    aebd_log.addHandler(counter)
    aebd_log.setLevel(logging.INFO)
    aebd_log.propagate = False
    if args.vehicle:
        _vehicle(args.vehicle, args.seconds, args.seed, counter)
        return
    c = Campaign(args.seed)
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    for _ in range(50):
        c.tick(0)
    assert c.clean(), "the daemon did not settle before the campaign"
    ticks0 = c.k
    next_report = 100_000
    while c.hostile < args.frames:
        c.tick(args.per_tick)
        stats = c.cycle.monitor.stats()
        c.max_error_count = max([c.max_error_count] + [m.error_count for m in stats.messages])
        if c.hostile >= next_report:
            print(
                f"  {c.hostile:>9} invalid frames, {c.k} ticks, {c.brakes} brake requests",
                flush=True,
            )
            next_report += 100_000
    campaign_ticks = c.k - ticks0
    recover = 0
    while not c.clean() and recover < 5000:
        c.tick(0)
        recover += 1
    wall = time.perf_counter() - t0
    print(f"invalid frames tried: {c.hostile} ({args.per_tick} per tick, seed {args.seed})")
    print("  by kind: " + ", ".join(f"{k} {n}" for k, n in sorted(c.node.made.items())))
    print(f"genuine frames: {c.genuine}")
    print(
        f"ticks sent: {c.k} ({campaign_ticks} in the campaign, {campaign_ticks * 0.002:.0f} s "
        f"of bus time), answered: {c.answered}"
    )
    print(f"brake requests from invalid data: {c.brakes}")
    print(f"exceptions: {c.errors}")
    print(f"highest rx error count: {c.max_error_count}")
    print(f"fault bits seen: {c.flags_seen:#04x} ({fault_names(c.flags_seen)})")
    print(
        f"recovery after the campaign: {recover} ticks ({recover * 2} ms), "
        f"{'STANDBY, no faults' if c.clean() else 'NOT recovered'}"
    )
    print(
        f"daemon log lines: {sum(counter.lines.values())} ({counter.chars / 1024:.0f} KB): "
        + ", ".join(f"{k} {n}" for k, n in sorted(counter.lines.items()))
    )
    io = c.server.io
    print(
        f"BusIO: {io.rx_frames} used, {io.foreign_frames} foreign, {io.error_frames} error "
        f"frames, {io.malformed_frames} malformed, {io.bus_errors} bus errors"
    )
    print(f"wall time: {wall:.1f} s ({(c.hostile + c.genuine) / wall:,.0f} frames/s)")
    print(f"RSS: {rss0:.1f} MB at start, {_rss_mb():.1f} MB at the end")
    c.sim.shutdown()
    c.daemon.shutdown()


if __name__ == "__main__":
    main()
