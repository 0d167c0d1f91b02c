"""A lockstep bench with ``aebd monitor`` in tmux: ``aebd run --clock bus --telemetry`` on a
fresh udp_multicast group (hop_limit=0), the monitor in a detached tmux session reading
its stream, and ``hil_sim run --lockstep`` driving a scenario. Used by
tests/telemetry/test_monitor_tmux.py (keys sent, screen captured) and
bench/bench_monitor.py (how long FULL takes from the bus to the screen).
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

from hil_sim.spawn import AEBD_COMMAND


def bus_args() -> list[str]:
    r = random.SystemRandom()
    group = f"ff15:7079:7468:6f6e:6465:6d6f:6d63:{r.randrange(1, 0xFFFF):x}"
    return [
        *("--interface", "udp_multicast", "--channel", group),
        *("--bus-arg", f"port={r.randrange(20000, 60000)}", "--bus-arg", "hop_limit=0"),
    ]


def have_tmux() -> bool:
    return shutil.which("tmux") is not None


class TmuxMonitor:
    """``aebd monitor ARGS`` in a detached tmux session of ``width`` x ``height``."""

    def __init__(self, args: list[str], width: int = 110, height: int = 48) -> None:
        self.session = f"aebd-monitor-{uuid.uuid4().hex[:8]}"
        env = {**os.environ, "TERM": "xterm-256color"}
        argv = " ".join([*AEBD_COMMAND, "monitor", *args])
        subprocess.run(
            [
                *("tmux", "new-session", "-d", "-s", self.session),
                *("-x", str(width), "-y", str(height)),
                f"{argv}; echo MONITOR-EXIT=$?; sleep 600",
            ],
            check=True,
            env=env,
        )

    def screen(self) -> str:
        out = subprocess.run(
            ["tmux", "capture-pane", "-p", "-t", self.session],
            capture_output=True,
            text=True,
            check=False,
        )
        return out.stdout

    def keys(self, *keys: str) -> None:
        subprocess.run(["tmux", "send-keys", "-t", self.session, *keys], check=True)

    def wait_for(self, text: str, timeout_s: float, poll_s: float = 0.05) -> str | None:
        """The screen once it shows ``text`` (None: not within ``timeout_s``)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            screen = self.screen()
            if text in screen:
                return screen
            time.sleep(poll_s)
        return None

    def close(self) -> None:
        subprocess.run(["tmux", "kill-session", "-t", self.session], check=False)


def hil_sim_run(scenario: str, bus: list[str], *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [
            *(sys.executable, "-P", "-m", "hil_sim", "run", "--scenario", scenario, *bus),
            *("--lockstep", "--startup-timeout", "30", *extra),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
    )
