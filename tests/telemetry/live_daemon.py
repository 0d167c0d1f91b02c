"""A live ``aebd run --telemetry`` in a subprocess, for the telemetry and monitor tests."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Any

from hil_sim.spawn import AEBD_COMMAND

_URL = re.compile(r"telemetry on (ws://\S+?)(,|$)")


class LiveDaemon:
    """``aebd run ... --telemetry 127.0.0.1:0`` (a free port); :attr:`url` once it serves;
    stderr collected in :attr:`lines`."""

    def __init__(self, *extra: str, clock: str = "monotonic", timeout_s: float = 60.0) -> None:
        env = dict(os.environ)
        env.pop("NOTIFY_SOCKET", None)
        argv = [*AEBD_COMMAND, "run", "--clock", clock, "--telemetry", "127.0.0.1:0", *extra]
        if "--interface" not in extra:
            argv += ["--interface", "virtual", "--channel", f"aebd-tel-{uuid.uuid4().hex}"]
        self.proc = subprocess.Popen(
            argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env
        )
        self.lines: list[str] = []
        self._found = threading.Event()
        self.url = ""
        threading.Thread(target=self._read, daemon=True).start()
        if not self._found.wait(timeout_s):
            self.stop()
            raise AssertionError("aebd did not start its telemetry server:\n" + self.text())

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))
            m = _URL.search(line)
            if m and not self._found.is_set():
                self.url = m.group(1)
                self._found.set()

    def text(self) -> str:
        return "\n".join(self.lines)

    def stop(self, timeout_s: float = 20.0) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        time.sleep(0.1)  # the reader thread takes the last lines
        return int(self.proc.returncode)


def client_process(url: str, topic: str) -> subprocess.Popen[bytes]:
    """Another process reading ``topic`` forever (to be killed mid-stream)."""
    code = (
        "import sys\n"
        "from aebd.telemetry.client import TelemetryClient\n"
        "c = TelemetryClient(sys.argv[1], [sys.argv[2]])\n"
        "for n, _ in enumerate(c.messages()):\n"
        "    if n == 20: print('reading', flush=True)\n"
    )
    return subprocess.Popen(
        [sys.executable, "-P", "-c", code, url, topic],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        cwd=Path(__file__).resolve().parents[2],
    )


def spawn_reading_first_line(argv: list[str]) -> tuple[subprocess.Popen[str], str]:
    """A process whose first line of output says where it serves, and that line."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    return proc, proc.stdout.readline()


def read_stream(url: str, topic: str, into: list[tuple[int, Any]], silence_s: float = 20.0) -> None:
    """Connect (retrying while the server is not up yet) and collect ``(log_time, msg)`` of
    ``topic`` until the server closes or ``silence_s`` pass with nothing."""
    from aebd.telemetry.client import ClientError, TelemetryClient

    end = time.monotonic() + 120.0
    while True:
        try:
            client = TelemetryClient(url, [topic], open_timeout_s=2.0)
            break
        except ClientError:
            if time.monotonic() > end:
                return
            time.sleep(0.1)
    try:
        for _, t_ns, msg in client.messages(timeout_s=silence_s):
            into.append((t_ns, msg))
    except TimeoutError:
        pass
    finally:
        client.close()
