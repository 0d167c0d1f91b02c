"""Regenerate the golden logs of ``tests/data/`` on purpose (see docs/logs.md).

Each golden log is an in-process lockstep closed loop: ``hil_sim``'s lockstep runner pumping
aebd's :class:`BusClockServer` over python-can's ``virtual`` bus (a fresh channel per run,
nothing leaves the process). Most are recorded on the simulator's side (per tick the sensor
frames, SIM_CLOCK k and the daemon's AEB_BRAKE_CMD / AEB_STATUS: replayed on the lockstep
clock); ``*_aebd`` ones by the daemon's own recorder (inputs stamped with the tick time, no
SIM_CLOCK, the shutdown frames at the end: replayed on the logged commands). Replaying one with
``aebd replay FILE --compare`` must reproduce every command bit for bit; when a behaviour
change is intended, run this (aebd runs ``[algorithm] profile = "paper"``: the golden logs
are the seed's behaviour), look at the diff of the summaries it prints, and commit.

Usage: ``python tools/regen_golden.py [--out DIR] [--only NAME ...] [--ticks N]``
"""

from __future__ import annotations

import argparse
import gzip
import logging
import sys
import uuid
from dataclasses import dataclass, replace
from pathlib import Path

import can

from aebd.codec import AebStatus, decode, load_database
from aebd.config import profile_config
from aebd.icd import AEBD_RECEIVE_IDS
from aebd.logs import LogError, open_log, open_recorder
from aebd.runtime.bus import open_bus
from aebd.runtime.bus_clock import BusClockServer
from aebd.runtime.cycle import ControlCycle
from hil_sim.lockstep_runner import LockstepOptions, run_lockstep
from hil_sim.scenario import ScenarioError, load_scenario
from hil_sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
DATA_DIR = ROOT / "tests" / "data"


@dataclass(frozen=True, slots=True)
class Golden:
    name: str  # file stem in tests/data
    scenario: str  # hil_sim built-in scenario name or TOML path
    side: str = "sim"  # whose recorder: "sim" (hil_sim's) or "aebd" (BusClockServer's)
    duration_s: float | None = None  # None: the scenario's own


SCENARIOS = DATA_DIR / "scenarios"

#: The golden set: the paper's two scenarios, one of them also from aebd's side, and two
#: more (sensor faults and a slow noisy radar; a cut-in with the driver braking).
GOLDEN: tuple[Golden, ...] = (
    Golden("paper_partial", "paper_partial"),
    Golden("paper_full", "paper_full"),
    Golden("paper_full_aebd", "paper_full", side="aebd"),
    Golden("crc_burst", str(SCENARIOS / "crc_burst.toml")),
    Golden("cut_in", str(SCENARIOS / "cut_in.toml")),
)


def record(golden: Golden, out_dir: Path) -> Path:
    """Run one closed loop in-process and record it to ``out_dir/<name>.log.gz``."""
    scenario = load_scenario(golden.scenario)
    if golden.duration_s is not None:
        scenario = replace(scenario, duration_s=golden.duration_s)
    db = load_database()
    channel = f"aebd-golden-{uuid.uuid4().hex}"
    sim_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    daemon_bus = open_bus("virtual", channel, {}, AEBD_RECEIVE_IDS)
    path = out_dir / f"{golden.name}.log.gz"
    text_path = out_dir / f"{golden.name}.tmp.log"
    recorder = open_recorder(text_path, capacity=1 << 22)
    aebd_side = golden.side == "aebd"
    try:
        server = BusClockServer(
            ControlCycle(profile_config("paper"), db),
            daemon_bus,
            recorder=recorder if aebd_side else None,
        )
        run = run_lockstep(
            Simulation(scenario, db),
            sim_bus,
            LockstepOptions(),
            after_clock=lambda: _pump(server),
            recorder=None if aebd_side else recorder,
        )
        if aebd_side:
            server.shutdown()  # the daemon's last words end its own log
    finally:
        recorder.close()
        sim_bus.shutdown()
        daemon_bus.shutdown()
    if recorder.dropped or recorder.error:
        raise SystemExit(
            f"{path}: recording lost frames ({recorder.dropped} dropped, {recorder.error})"
        )
    if run.error:
        raise SystemExit(f"{golden.name}: {run.error}")
    # gzip without a timestamp in the header: an unchanged run gives identical bytes
    path.write_bytes(gzip.compress(text_path.read_bytes(), compresslevel=9, mtime=0))
    text_path.unlink()
    return path


def _pump(server: BusClockServer) -> None:
    while server.poll(0.0):
        pass


def summary(path: Path) -> str:
    db = load_database()
    states: dict[int, int] = {}
    frames = 0
    for frame in open_log(path):
        frames += 1
        msg = decode(db, frame.arbitration_id, frame.data).message
        if isinstance(msg, AebStatus):
            states[msg.state] = states.get(msg.state, 0) + 1
    return f"{path.name}: {frames} frames, {path.stat().st_size} B, AEB_STATE counts {states}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="directory (tests/data)")
    parser.add_argument("--only", nargs="*", default=None, metavar="NAME")
    parser.add_argument("--verbose", action="store_true", help="show the daemon's log lines")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.ERROR, format="%(name)s: %(message)s"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    for golden in GOLDEN:
        if args.only and golden.name not in args.only:
            continue
        try:
            path = record(golden, args.out)
            print(summary(path))
        except (ScenarioError, LogError) as exc:
            print(f"regen_golden: {golden.name}: {exc}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
