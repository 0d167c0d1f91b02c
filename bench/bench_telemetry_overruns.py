"""Does a telemetry client cost the daemon deadlines? (issue 27: "the daemon's deadline-miss
count does not change" with a client reading the cycle channel.)

    .venv/bin/python bench/bench_telemetry_overruns.py [--pairs N] [--window-s S]

One ``aebd run --clock monotonic --telemetry`` on a virtual bus (no sensors: FAULT, the
cycle runs all the same). This process reads the 1 Hz rates channel throughout (the
daemon's own cycle and overrun counters). Windows alternate: without a cycle-channel
client, then with one in another process reading the 50 Hz cycle channel; ``--pairs``
pairs of ``--window-s`` each. Prints every window's cycles and missed deadlines, the totals
per 10,000 cycles without and with, and the difference with its Poisson spread: on a noisy
machine the host's own stalls make the misses, and a difference within the spread is "no
change". A figure, not a test: these machines are noisy.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from typing import Any

from aebd.telemetry.schemas import CYCLE_TOPIC, RATES_TOPIC
from tests.telemetry.live_daemon import LiveDaemon, client_process


def _read_rates(url: str, into: list[tuple[float, int, int]], stop: threading.Event) -> None:
    from aebd.telemetry.client import TelemetryClient

    client = TelemetryClient(url, [RATES_TOPIC])
    try:
        for _, _, msg in client.messages(timeout_s=10.0):
            into.append((time.monotonic(), int(msg["cycles"]), int(msg["overruns"])))
            if stop.is_set():
                break
    finally:
        client.close()


def _at(rates: list[tuple[float, int, int]], t: float) -> tuple[int, int]:
    """(cycles, overruns) of the first rates message at or after wall time ``t``."""
    while True:
        for when, cycles, overruns in list(rates):
            if when >= t:
                return cycles, overruns
        time.sleep(0.2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=3, help="without/with window pairs (3)")
    ap.add_argument("--window-s", type=float, default=10.0, help="seconds per window (10)")
    args = ap.parse_args()
    daemon = LiveDaemon()
    rates: list[tuple[float, int, int]] = []
    stop = threading.Event()
    reader = threading.Thread(target=_read_rates, args=(daemon.url, rates, stop), daemon=True)
    reader.start()
    rows: list[dict[str, Any]] = []
    try:
        time.sleep(2.0)  # start-up's own misses are not a window's
        for pair in range(args.pairs):
            for client_on in (False, True):
                client = None
                if client_on:
                    client = client_process(daemon.url, CYCLE_TOPIC)
                    assert client.stdout is not None
                    client.stdout.readline()  # "reading": it has its stream
                t0 = time.monotonic()
                c0, o0 = _at(rates, t0)
                time.sleep(args.window_s)
                c1, o1 = _at(rates, time.monotonic())
                if client is not None:
                    client.kill()
                    client.wait()
                rows.append(
                    {"pair": pair, "client": client_on, "cycles": c1 - c0, "missed": o1 - o0}
                )
                r = rows[-1]
                print(
                    f"window {len(rows):2d}  client {'on ' if client_on else 'off'}  "
                    f"cycles {r['cycles']:6d}  missed deadlines {r['missed']:5d}",
                    flush=True,
                )
    finally:
        stop.set()
        code = daemon.stop()
    if code != 0:
        print(f"aebd exited {code}:\n{daemon.text()[-2000:]}")
        return 1
    sums = {
        on: (sum(r["cycles"] for r in rows if r["client"] is on),
             sum(r["missed"] for r in rows if r["client"] is on))
        for on in (False, True)
    }  # fmt: skip
    per = {on: 1e4 * m / c if c else math.nan for on, (c, m) in sums.items()}
    # the two counts' difference against its Poisson standard deviation, per 10,000 cycles
    spread = 1e4 * math.sqrt(sum(m / (c * c) for c, m in sums.values() if c))
    print(
        f"missed per 10,000 cycles: without a client {per[False]:.2f} "
        f"({sums[False][1]} in {sums[False][0]}), with {per[True]:.2f} "
        f"({sums[True][1]} in {sums[True][0]}); difference {per[True] - per[False]:+.2f} "
        f"+- {spread:.2f} (1 sigma, Poisson)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
