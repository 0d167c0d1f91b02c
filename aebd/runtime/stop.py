"""Stopping a loop from a signal handler."""

from __future__ import annotations

import time
from typing import Protocol


class StopSignal(Protocol):
    """What the loops need to know whether to stop (``threading.Event`` fits too)."""

    def is_set(self) -> bool: ...

    def wait(self, timeout: float | None = None) -> bool: ...


class StopFlag:
    """Set from a signal handler; no locks (unlike ``threading.Event``), so it cannot
    deadlock with the interrupted main thread."""

    def __init__(self) -> None:
        self._set = False

    def set(self) -> None:
        self._set = True

    def is_set(self) -> bool:
        return self._set

    def wait(self, timeout: float | None = None) -> bool:
        if not self._set and timeout:
            time.sleep(timeout)
        return self._set
