"""Timing helpers the benchmarks share: percentiles, the machine's own tail, and each
cycle's fastest of several passes.

A cycle's work is the same in every pass over the same inputs; an interrupt, a hypervisor's
pause or a neighbour's time slice is not. So the fastest of N passes per cycle is the code's
own cost, and the tail of those minima the code's own tail, while the first pass's tail is
what this machine gave it. :func:`machine_tail` shows the second by itself: a fixed piece of
arithmetic timed many times (on the 2-core development VM, p99.9 about 50 us on 4 us of
work however quiet the machine is).
"""

from __future__ import annotations

import time
from collections.abc import Sequence


def percentile_us(sorted_ns: Sequence[int], q: float) -> float:
    """The ``q`` quantile (nearest rank) of sorted nanoseconds, in microseconds."""
    i = min(len(sorted_ns) - 1, max(0, round(q * (len(sorted_ns) - 1))))
    return sorted_ns[i] / 1000.0


def fastest_per_cycle(passes: Sequence[Sequence[int]]) -> list[int]:
    """Each cycle's fastest time over the passes (all of the same length), in order."""
    return [min(ts) for ts in zip(*passes, strict=True)]


def machine_tail(n: int = 50_000) -> str:
    """What the machine alone adds to a short computation's tail, as one line."""
    clock = time.perf_counter_ns
    times = [0] * n
    for k in range(n):
        t0 = clock()
        acc = 0
        for i in range(150):
            acc += i * i
        times[k] = clock() - t0
    times.sort()
    return (
        f"the machine's own tail (fixed arithmetic, {n} times): p50 "
        f"{percentile_us(times, 0.5):.1f} us, p99.9 {percentile_us(times, 0.999):.1f} us, "
        f"max {times[-1] / 1000:.1f} us"
    )


def wake_tail(n: int = 2000, sleep_s: float = 0.0005) -> str:
    """How late ``time.sleep(sleep_s)`` returns (what a blocked loop waits for), one line."""
    clock = time.monotonic_ns
    late = [0] * n
    for k in range(n):
        t0 = clock()
        time.sleep(sleep_s)
        late[k] = clock() - t0 - round(sleep_s * 1e9)
    late.sort()
    return (
        f"the machine's wake-up tail ({sleep_s * 1e3:g} ms sleep, {n} times): late by p50 "
        f"{percentile_us(late, 0.5):.0f} us, p99 {percentile_us(late, 0.99):.0f} us, p99.9 "
        f"{percentile_us(late, 0.999):.0f} us, max {late[-1] / 1000:.0f} us"
    )
