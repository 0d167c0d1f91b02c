"""The core on irregular cycle times (issue 28): the event-triggered loop runs a cycle on each
radar sample's arrival and a regular one when 2 ms passed without one, so the cycles are
no longer on a 2 ms grid. Every timer, plan and ramp of the core is in seconds of ``now_s``:
a 0.5 s recovery plan lasts 0.5 s, a 2 s release ramp 2 s, the pressure follows the same
curve in time and no faster, whatever the cycle times.

Each case runs one open-loop scene (the lead's motion a function of time, the radar on its
2 ms grid) through a :class:`ControlCycle` three ways: on the 2 ms grid (the reference),
event-timed (each RADAR_LEAD arrives 0-1.5 ms late and runs a cycle at once, plus the
regular cycle 2 ms after the last one), and jittered (cycles 0.2-2 ms apart at random).
"""

from __future__ import annotations

import bisect
import functools
import itertools
import json
import random
from collections.abc import Callable

import pytest

from aebd.codec import (
    CanFrame,
    DriverInput,
    EgoMotion,
    Encoder,
    Message,
    Powertrain,
    RadarLead,
    WheelSpeeds,
    load_database,
)
from aebd.config import parse_config
from aebd.core.types import Outputs
from aebd.runtime.cycle import ControlCycle

DB = load_database()
R = 0.353
TICK_S = 0.002
#: how far a state change may move: the radar's lateness (1.5 ms) plus one grid step
TRANSITION_TOL_S = 0.0035

#: how far the requested pressure may be from the grid run's at the same instant. Measured
#: (seed 28): 0.0007-0.005 MPa for the plan and the release; 0.05-0.06 MPa (3 % of 1.9 MPa)
#: for the chained plans under a lead braking at 6 m/s^2 (paper path), where shifting the
#: grid by 0.3-0.6 ms moves them by only 0.002-0.003 MPa. It is the plan's starting TTC
#: slope (TTC* differenced over two samples; held at -1 s/s the difference is 0.007 MPa):
#: an open point for the core (docs/performance.md, issue 28), bounded here
PRESSURE_TOL_MPA = 0.1

Lead = Callable[[float], tuple[float, float, float]]  # t -> gap, rel speed, rel accel


def braking_to_full(t: float) -> tuple[float, float, float]:
    """The lead brakes at 6 m/s^2 from 0.5 s on: partial braking, then FULL."""
    tb = max(0.0, t - 0.5)
    return 40.0 - 3.0 * tb * tb, -6.0 * tb, -6.0 if t > 0.5 else 0.0


def braking_then_away(t: float) -> tuple[float, float, float]:
    """The lead brakes for 0.4 s, then pulls away: a 0.5 s recovery plan, the release."""
    if t < 0.5:
        return 30.0, 0.0, 0.0
    if t < 0.9:
        tb = t - 0.5
        return 30.0 - 3.0 * tb * tb, -6.0 * tb, -6.0
    g0, v0, tb = 30.0 - 3.0 * 0.16, -2.4, t - 0.9
    v = v0 + 6.0 * tb
    if v < 3.0:
        return g0 + v0 * tb + 3.0 * tb * tb, v, 6.0
    t3 = (3.0 - v0) / 6.0
    return g0 + v0 * t3 + 3.0 * t3 * t3 + 3.0 * (tb - t3), 3.0, 0.0


Run = list[tuple[float, Outputs]]


def run(lead: Lead, cycle_times: list[float], radar_late_s: list[float], doc: dict) -> Run:  # type: ignore[type-arg]
    enc = Encoder(DB)
    cycle = ControlCycle(parse_config(doc, source="<test>"), DB)
    frames: list[tuple[float, int, Message]] = []
    for k in range(round(cycle_times[-1] / TICK_S) + 1):
        t = k * TICK_S
        frames.append((t + radar_late_s[k], 0, RadarLead(True, *lead(t))))
        frames.append((t + 0.0001, 1, WheelSpeeds(*(20.0 / R,) * 4)))
        frames.append((t + 0.0001, 2, EgoMotion(20.0, 0.0, 0.0, 0.0)))
        if k % 5 == 0:
            frames.append((t + 0.0001, 3, Powertrain(50.0, 5.0)))
        if k % 10 == 0:
            frames.append((t + 0.0001, 4, DriverInput(False, True)))
    frames.sort(key=lambda f: (f[0], f[1]))
    out: Run = []
    i = 0
    for tc in cycle_times:
        while i < len(frames) and frames[i][0] <= tc:
            f = enc.encode(frames[i][2])
            cycle.on_frame(CanFrame(f.arbitration_id, bytes(f.data)), frames[i][0])
            i += 1
        cycle.run(tc, True, 0)
        assert cycle.last_outputs is not None
        out.append((tc, cycle.last_outputs))
    return out


@functools.cache
def reference(lead: Lead, seconds: float, doc_json: str) -> Run:
    """The 2 ms grid's run (once per case)."""
    return run(lead, *grid(seconds), json.loads(doc_json))


def grid(seconds: float) -> tuple[list[float], list[float]]:
    n = round(seconds / TICK_S)
    return [TICK_S * k + 0.001 for k in range(1, n)], [0.0] * (n + 2)


def event_timed(seconds: float, rng: random.Random) -> tuple[list[float], list[float]]:
    """A cycle on each sample's arrival (0-1.5 ms late), the regular one 2 ms after the last."""
    n = round(seconds / TICK_S)
    late = [rng.uniform(0.0, 0.0015) for _ in range(n + 2)]
    times: list[float] = []
    last = 0.0
    for k in range(n):
        arrival = TICK_S * k + late[k]
        while arrival - last > TICK_S:
            last += TICK_S
            times.append(last)
        times.append(arrival)
        last = arrival
    return times[1:], late


def jittered(seconds: float, rng: random.Random) -> tuple[list[float], list[float]]:
    times = list(itertools.accumulate(rng.uniform(0.0002, TICK_S) for _ in range(40_000)))
    n = round(seconds / TICK_S)
    return [t for t in times if t < seconds - TICK_S], [0.0] * (n + 2)


def segments(out: Run) -> list[tuple[str, float]]:
    """(state, start time) of each run of one state."""
    segs: list[tuple[str, float]] = []
    for t, o in out:
        if not segs or segs[-1][0] != o.state.name:
            segs.append((o.state.name, t))
    return segs


def pressure_at(ref: Run, t: float) -> float:
    """The reference's requested pressure at ``t``, linearly between its cycles."""
    times = [r[0] for r in ref]
    j = min(max(bisect.bisect_right(times, t) - 1, 0), len(ref) - 2)
    (t0, a), (t1, b) = ref[j], ref[j + 1]
    w = (t - t0) / (t1 - t0)
    return a.pressure_req_mpa * (1.0 - w) + b.pressure_req_mpa * w


def max_change(out: Run, window_s: float = TICK_S) -> float:
    """The largest change of the requested pressure within ``window_s`` inside one state
    (MPa): "no faster" measured per 2 ms, so that a step the command makes by design (a
    plan from rest starts at its lag compensation, docs/algorithm.md 10.6) counts as the
    step it is, not as a rate that grows as the cycle before it shortens."""
    best = 0.0
    for i, (ta, a) in enumerate(out):
        for tb, b in out[i + 1 :]:
            if tb - ta > window_s + 1e-9 or b.state is not a.state:
                break
            best = max(best, abs(b.pressure_req_mpa - a.pressure_req_mpa))
    return best


CASES = [
    pytest.param(braking_then_away, 3.2, {}, id="plan-and-release"),
    pytest.param(braking_then_away, 3.2, {"estimator": {"mode": "filter"}}, id="filtered"),
    # the seed's path (profile = "paper"): partial braking, then FULL on TTC* < 2 s. In the
    # default configuration the first plan already needs more than partial braking can give
    # (docs/algorithm.md 10.3's partial_max rule): FULL at once, no partial segment to time.
    pytest.param(braking_to_full, 2.4, {"algorithm": {"profile": "paper"}}, id="partial-to-full"),
]

#: Known, not fixed: none. (Until 2026-12-25 the filtered case on jittered cycles was a
#: strict xfail, put down to a plan's start extrapolated as if the last two cycles were
#: control_period_s apart. That was real (machine._extrapolated now uses the cycles' times:
#: the worst pressure difference went from 0.0011 to 0.0009 MPa) but not what failed: the
#: check divided the plan's designed start step, 0.05 MPa, by a 1.7 ms cycle. It now
#: measures the largest change per 2 ms.)
KNOWN: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize(("lead", "seconds", "doc"), CASES)
@pytest.mark.parametrize("timing", ["event", "jitter"])
def test_timers_plans_and_ramps_last_the_same_seconds(
    lead: Lead,
    seconds: float,
    doc: dict,  # type: ignore[type-arg]
    timing: str,
    request: pytest.FixtureRequest,
) -> None:
    case = (timing, request.node.callspec.id.split("-", 1)[1])
    if case in KNOWN:
        request.node.add_marker(pytest.mark.xfail(strict=True, reason=KNOWN[case]))
    ref = reference(lead, seconds, json.dumps(doc))
    rng = random.Random(28)
    times, late = event_timed(seconds, rng) if timing == "event" else jittered(seconds, rng)
    out = run(lead, times, late, doc)
    want, got = segments(ref), segments(out)
    assert [s for s, _ in got] == [s for s, _ in want]
    assert len(want) >= 3  # the scene brakes: a plan and a release, or partial then FULL
    for (_, t_want), (_, t_got) in zip(want[1:], got[1:], strict=True):
        assert abs(t_got - t_want) <= TRANSITION_TOL_S
    # each state lasts as long: the 0.5 s plan, the 2 s release
    for k in range(1, len(want) - 1):
        dur_want = want[k + 1][1] - want[k][1]
        dur_got = got[k + 1][1] - got[k][1]
        assert abs(dur_got - dur_want) <= TRANSITION_TOL_S, want[k][0]
    # the same pressure curve in time (away from the state changes), and no faster
    changes = [t for _, t in want[1:]]
    far = [(t, o) for t, o in out if all(abs(t - c) > 0.005 for c in changes)]
    worst = max(abs(o.pressure_req_mpa - pressure_at(ref, t)) for t, o in far)
    assert worst <= PRESSURE_TOL_MPA
    assert max_change(out) <= 1.05 * max_change(ref) + 0.001
