"""The latency benchmark's socketcan path on a real kernel vcan0 (issue 28: "the QEMU bench
runs the latency benchmark too"). A bounded run: the path works end to end (probes sent on
vcan0 are answered by the daemon's commands on vcan0); the figures are printed, never
asserted. In the emulated guest they measure the emulator, not the daemon: the real
figures come from ``bench/bench_latency.py --socketcan can0`` on the target host.

It costs minutes in the emulated guest (two Python start-ups there), which the test
command's QEMU chain cannot afford inside its 20-minute budget, so it runs on request:

    python -m tools.vcan_bench run --env AEBD_VCAN_LATENCY=1 -- \
        .venv/bin/pytest tests/vcan/test_latency_socketcan.py

On a host with a kernel vcan0 (no guest) it always runs.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from .vcanlib import START_TIMEOUT_S

pytestmark = [
    pytest.mark.vcan,
    pytest.mark.skipif(
        Path("/run/vcan-bench").is_dir() and not os.environ.get("AEBD_VCAN_LATENCY"),
        reason="costs minutes in the emulated guest: run with --env AEBD_VCAN_LATENCY=1",
    ),
]

ROOT = Path(__file__).resolve().parents[2]
#: in the emulated guest a frame costs ~200 us to decode (see test_daemon_socketcan.py)
SLOW_GUEST = Path("/run/vcan-bench").is_dir()


def test_latency_bench_runs_on_vcan0(tmp_path: Path) -> None:
    argv = [sys.executable, "-u", str(ROOT / "bench" / "bench_latency.py"), "--socketcan",
            "vcan0", "--seconds", "4", "--trigger", "radar"]  # fmt: skip
    if SLOW_GUEST:
        argv += ["--daemon-runtime", "drain_max_us = 50000", "--tail-samples", "500"]
    log = tmp_path / "bench.log"
    with log.open("w") as out:
        proc = subprocess.Popen(argv, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, text=True)
        try:
            rc = proc.wait(timeout=START_TIMEOUT_S + 240.0)  # a hang guard, not a speed limit
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            rc = None
    text = log.read_text()
    print(text)
    assert rc == 0, f"bench_latency exit {rc}:\n{text[-3000:]}"
    head = re.search(r"bench_latency: (\d+) probes over socketcan vcan0", text)
    assert head is not None, text[-3000:]
    assert int(head.group(1)) > 0
    assert re.search(r"RADAR_LEAD -> AEB_BRAKE_CMD\s+p50 [0-9.]+ ms", text), text[-3000:]
