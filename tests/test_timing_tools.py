"""``tools.timing.stalls``: the host's stalls of a plain sleeper, counted (a fake clock)."""

from __future__ import annotations

import pytest

import tools.timing as timing


class FakeTime:
    """A clock whose every sleep returns 50 us late, and every tenth 0.3 ms, one 0.6 ms."""

    def __init__(self) -> None:
        self.now_ns = 0
        self.sleeps = 0

    def monotonic_ns(self) -> int:
        return self.now_ns

    def sleep(self, s: float) -> None:
        self.sleeps += 1
        late = 600_000 if self.sleeps == 5 else (300_000 if self.sleeps % 10 == 0 else 50_000)
        self.now_ns += round(s * 1e9) + late


def test_stalls_counts_the_late_wake_ups(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeTime()
    monkeypatch.setattr(timing, "time", fake)
    line = timing.stalls(0.155, sleep_s=0.0015, threshold_s=0.0002)
    n = fake.sleeps
    assert f"{n} times in 0.155 s" in line
    assert f"{n // 10 + 1} more than 0.2 ms late" in line
    assert "1 more than 0.5 ms" in line and "max 600 us" in line and "p50 50 us" in line
