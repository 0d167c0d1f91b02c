"""A controller plugin that holds every run but the campaign's first at a gate.

The first run to tick (in any worker process) creates ``$AEBD_TEST_GATE_DIR/first`` and
runs as usual; every later run waits at its first tick until ``$AEBD_TEST_GATE_DIR/open``
exists. (The claim is made at the first tick, not at attach: the engine attaches once in
the campaign's own process to validate the configuration, and never ticks that one.)
So a test can interrupt a campaign at a defined point, with exactly one run stored and the
others in flight, whatever the machine's speed (tests/campaign/test_engine.py)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import can

from aebd.runtime.inprocess import attach as aebd_attach

ENV = "AEBD_TEST_GATE_DIR"


def _first(gate_dir: Path) -> bool:
    try:
        os.close(os.open(gate_dir / "first", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def attach(bus: can.BusABC, config_doc: Mapping[str, object]) -> Callable[[], None]:
    pump = aebd_attach(bus, config_doc)
    gate_dir = Path(os.environ[ENV])
    waiting: list[bool] = []

    def gated_pump() -> None:
        if not waiting:
            waiting.append(not _first(gate_dir))
        while waiting[0]:
            if (gate_dir / "open").exists():
                waiting[0] = False
            else:
                time.sleep(0.05)
        pump()

    return gated_pump
