"""bench/bench_latency.py, bounded: the ICD path over udp_multicast answers its probes and
prints its figures (never asserted: the machine is noisy), and a kernel channel that this
host lacks is a one-line error, not a traceback."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench" / "bench_latency.py"


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    res = subprocess.run(
        [sys.executable, str(BENCH), "--tail-samples", "200", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,  # a guard against a hang, not a speed limit
        check=False,
    )
    print(res.stdout, res.stderr[-2000:], sep="\n")
    return res


@pytest.mark.slow
def test_icd_path_answers_probes() -> None:
    res = _bench("--seconds", "2", "--trigger", "radar")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    head = re.search(
        r"bench_latency: (\d+) probes over udp_multicast \((\d+) unanswered\)", res.stdout
    )
    assert head is not None, res.stdout
    assert int(head.group(1)) > 0
    assert re.search(r"RADAR_LEAD -> AEB_BRAKE_CMD\s+p50 [0-9.]+ ms\s+p99 [0-9.]+ ms", res.stdout)


def test_missing_kernel_channel_is_one_line() -> None:
    res = _bench("--socketcan", "nosuchcan9", "--seconds", "1")
    assert res.returncode == 2
    assert "Traceback" not in res.stdout + res.stderr
    last = res.stdout.strip().splitlines()[-1]
    assert last.startswith("bench_latency: cannot open the bus: "), last


def test_socketcan_is_for_the_icd_path_only() -> None:
    res = _bench("--socketcan", "vcan0", "--path", "toyota", "--seconds", "1")
    assert res.returncode == 2
    assert res.stdout.strip().splitlines()[-1].startswith("bench_latency: --socketcan is for")
