"""How long the state FULL takes from the bus to ``aebd monitor``'s screen, on a lockstep
bench (issue 27's target: within 0.5 s of wall time).

    .venv/bin/python bench/bench_monitor.py [--runs N] [--scenario paper_full] [--screen FILE]
        [--bus]

``aebd run --clock bus --telemetry`` on a fresh udp_multicast group, ``aebd monitor`` in a
detached tmux session reading its stream (``--bus``: reading the ICD bus itself instead),
and ``hil_sim run --lockstep``. This process listens on the same group: the wall time of
the first AEB_STATUS with AEB_STATE FULL is the bus time; tmux's screen is captured every
10 ms and the first capture whose state line reads FULL is the screen time. Prints each
run's latency and the worst. ``--screen FILE``: the screen (text) captured then.
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

from aebd.codec import AebStatus, decode, load_database
from aebd.icd import STATUS_ID, AebState
from aebd.runtime.bus import open_bus, parse_bus_args
from tests.telemetry.live_daemon import LiveDaemon
from tools.monitor_bench import TmuxMonitor, bus_args, hil_sim_run


def _bus_full_time(bus_cli: list[str], out: list[float], stop: threading.Event) -> None:
    i = bus_cli.index
    extra = [bus_cli[k + 1] for k, a in enumerate(bus_cli) if a == "--bus-arg"]
    bus = open_bus(
        bus_cli[i("--interface") + 1], bus_cli[i("--channel") + 1], parse_bus_args(extra), None
    )
    db = load_database()
    try:
        while not stop.is_set() and not out:
            msg = bus.recv(0.05)
            if msg is None or msg.arbitration_id != STATUS_ID:
                continue
            m = decode(db, msg.arbitration_id, bytes(msg.data)).message
            if isinstance(m, AebStatus) and m.state == AebState.FULL:
                out.append(time.monotonic())
    finally:
        bus.shutdown()


def one_run(scenario: str, via_bus: bool, screen_file: Path | None) -> float:
    bus = bus_args()
    daemon = LiveDaemon(*bus, clock="bus")
    args = bus if via_bus else ["--telemetry", daemon.url]
    monitor = TmuxMonitor(args)
    stop = threading.Event()
    bus_time: list[float] = []
    listener = threading.Thread(target=_bus_full_time, args=(bus, bus_time, stop))
    sim = None
    try:
        if monitor.wait_for("q quit", 60.0) is None:
            raise SystemExit("bench_monitor: the monitor did not start:\n" + monitor.screen())
        listener.start()
        time.sleep(0.5)
        sim = hil_sim_run(scenario, bus)
        end = time.monotonic() + 120.0
        screen_time = None
        screen = ""
        while time.monotonic() < end:
            screen = monitor.screen()
            first = screen.lstrip().split("\n", 1)[0]
            if first.startswith("FULL"):
                screen_time = time.monotonic()
                break
            time.sleep(0.01)
        if screen_time is None or not bus_time:
            raise SystemExit("bench_monitor: FULL never seen:\n" + screen)
        if screen_file is not None:
            screen_file.write_text(screen, encoding="utf-8")
        sim.wait(300)
        return screen_time - bus_time[0]
    finally:
        stop.set()
        if listener.is_alive():
            listener.join(5)
        monitor.close()
        if sim is not None and sim.poll() is None:
            sim.kill()
            sim.wait()
        daemon.stop()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--scenario", default="paper_full")
    ap.add_argument("--screen", type=Path, metavar="FILE")
    ap.add_argument("--bus", action="store_true", help="the monitor reads the ICD bus itself")
    args = ap.parse_args(argv)
    source = "the ICD bus" if args.bus else "the telemetry stream"
    lat = []
    for k in range(args.runs):
        dt = one_run(args.scenario, args.bus, args.screen if k == 0 else None)
        lat.append(dt)
        print(f"run {k + 1}: FULL on the bus -> on screen ({source}): {dt * 1000:.0f} ms")
    print(
        f"bench_monitor: {args.runs} runs of {args.scenario}, worst {max(lat) * 1000:.0f} ms, "
        f"best {min(lat) * 1000:.0f} ms (target: within 500 ms)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
