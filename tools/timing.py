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


def stalls(seconds: float, sleep_s: float = 0.0015, threshold_s: float = 0.0002) -> str:
    """The host's stalls of a plain sleeper, over ``seconds``: how often ``time.sleep``
    returns more than ``threshold_s`` late (one line). Run beside or right after a loop's
    benchmark, at the loop's priority, over a comparable time: the rare stalls that a
    benchmark's gaps blame on the host are too rare for :func:`wake_tail`'s one second."""
    clock = time.monotonic_ns
    period_ns, limit_ns = round(sleep_s * 1e9), round(threshold_s * 1e9)
    late: list[int] = []
    t_end = clock() + round(seconds * 1e9)
    while clock() < t_end:
        t0 = clock()
        time.sleep(sleep_s)
        late.append(clock() - t0 - period_ns)
    late.sort()
    over = [x for x in late if x > limit_ns]
    far = sum(x > 5 * limit_ns // 2 for x in over)
    return (
        f"a {sleep_s * 1e3:g} ms sleep, {len(late)} times in {seconds:g} s: late by p50 "
        f"{percentile_us(late, 0.5):.0f} us, p99.9 {percentile_us(late, 0.999):.0f} us, max "
        f"{late[-1] / 1000:.0f} us; {len(over)} more than {threshold_s * 1e3:g} ms late "
        f"({len(over) / seconds:.2f} a second), {far} more than {threshold_s * 2.5e3:g} ms"
    )


def main(argv: list[str] | None = None) -> int:
    """``python -m tools.timing --stalls SECONDS [--fifo PRIO]``: :func:`stalls`."""
    import argparse

    ap = argparse.ArgumentParser(description="the host's stalls of a plain sleeper")
    ap.add_argument("--stalls", type=float, default=60.0, metavar="SECONDS")
    ap.add_argument("--fifo", type=int, default=0, metavar="PRIO", help="SCHED_FIFO priority")
    args = ap.parse_args(argv)
    if args.fifo:
        from aebd.runtime.rt_setup import set_fifo_priority

        print(set_fifo_priority(args.fifo) or f"SCHED_FIFO priority {args.fifo}")
    print(stalls(args.stalls))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
