"""Events from a shadow run: a hand-made run (exact starts, kinds, context) and a real one
(a synthetic emergency through the controller on the ICD bus)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from aebd.icd import AebState
from hil_sim.naturalistic.campaign import run_episode, totals
from hil_sim.naturalistic.episode import Episode
from hil_sim.naturalistic.events import find_events, summarize
from hil_sim.naturalistic.shadow import ShadowRun, run_shadow
from hil_sim.naturalistic.synth import synthesize, write_episode


def _episode(duration_s: float = 10.0) -> Episode:
    t = np.arange(0.0, duration_s + 1e-9, 0.1)
    ego_accel = np.where((t >= 4.0) & (t < 5.0), -3.0, 0.0)
    return Episode(
        "hand",
        t,
        30.0 - 2.0 * t,  # closing at 2 m/s
        np.full_like(t, 20.0),
        ego_accel,
        np.full_like(t, 18.0),
        np.full_like(t, -1.0),
    )


def _run(
    states: dict[float, int], fcw_on: tuple[float, float], duration_s: float = 10.0
) -> ShadowRun:
    n = int(duration_s / 0.002) + 1
    t = np.arange(n) * 0.002
    st_t = t[::10]
    state = np.zeros(st_t.size, dtype=np.int8)
    for start, code in sorted(states.items()):
        state[st_t >= start - 1e-9] = code
    active = np.isin(state, (1, 2, 3)).repeat(10)[:n]
    fcw = (st_t >= fcw_on[0] - 1e-9) & (st_t < fcw_on[1] - 1e-9)
    return ShadowRun(
        t,
        np.where(active, 1.5, 0.0),
        active,
        np.zeros(n, dtype=np.int8),
        st_t,
        state,
        fcw,
        np.full(st_t.size, 4.5),
        np.zeros(st_t.size, dtype=np.int16),
    )


def test_event_starts_and_context() -> None:
    run = _run(
        {
            0.2: AebState.PARTIAL_RECOVERY,
            0.3: 0,
            3.0: 1,
            3.5: 2,
            3.6: 1,
            4.0: 0,
            6.0: 3,
            7.0: 4,
            8.0: 5,
            9.0: 0,
        },
        (2.9, 4.5),
    )
    ep = _episode()
    events = find_events(ep, run)
    kinds = [(e.kind, e.t_s) for e in events]
    # The partial braking at 0.2 s is in the first 0.5 s: left out; the new plan at 3.6 s
    # (from PARTIAL_RELEASE) is the same braking, not a new one.
    assert kinds == [
        ("FCW", 2.9),
        ("PARTIAL", 3.0),
        ("FULL", 6.0),
        ("INHIBITED", 7.0),
        ("FAULT", 8.0),
    ]
    fcw, partial, full = events[0], events[1], events[2]
    assert fcw.duration_s == pytest.approx(1.6)
    assert partial.duration_s == pytest.approx(1.0)
    assert partial.gap_m == pytest.approx(24.0)
    assert partial.rel_speed_mps == pytest.approx(-2.0)
    assert partial.rel_accel_mps2 == pytest.approx(-1.0)
    # 24 - 2 t - t^2/2 = 0: t = -2 + sqrt(4 + 48) = 5.211
    assert partial.true_ttc_s == pytest.approx(-2.0 + math.sqrt(52.0))
    assert partial.const_speed_ttc_s == pytest.approx(12.0)
    # The human braked at 3 m/s^2 from 4.0 s: within 2 s of 3.0 s, not of 6.0 s.
    assert partial.agreed and partial.human_min_accel_2s_mps2 == pytest.approx(-3.0)
    assert not full.agreed and full.human_min_accel_2s_mps2 == pytest.approx(0.0)
    assert partial.peak_pressure_mpa == pytest.approx(1.5)
    assert not partial.opening
    row = summarize(ep, run, events)
    assert (row["n_partial"], row["n_partial_agreed"], row["n_full"], row["n_fcw"]) == (1, 1, 1, 1)
    # Active: 0.2-0.3, 3.0-4.0, 6.0-7.0 s.
    assert row["braking_s"] == pytest.approx(2.1, abs=0.005)


def test_totals_rates() -> None:
    rows = [
        {
            "status": "ok",
            "duration_s": 1800.0,
            "distance_km": 40.0,
            "braking_s": 9.0,
            "cpu_s": 60.0,
        },
        {
            "status": "ok",
            "duration_s": 1800.0,
            "distance_km": 60.0,
            "braking_s": 0.0,
            "cpu_s": 60.0,
        },
        {"status": "error", "episode": "bad"},
    ]
    events = [
        {"kind": "PARTIAL", "agreed": True},
        {"kind": "PARTIAL", "agreed": False},
        {"kind": "FCW", "agreed": False},
    ]
    s = totals(rows, events)
    assert (s["episodes"], s["errors"], s["hours"], s["km"]) == (3, 1, 1.0, 100.0)
    assert (
        s["partial"],
        s["partial_agreed"],
        s["partial_per_h"],
        s["partial_unagreed_per_100km"],
    ) == (2, 1, 2.0, 1.0)
    assert s["fcw_per_100km"] == 1.0 and s["full"] == 0
    assert s["braking_share"] == pytest.approx(9.0 / 3600.0)
    assert s["x_realtime_per_cpu"] == 30.0


#: The seed's behaviour (its activation included): FULL only on TTC* < 2 s.
SEED = {"algorithm": {"profile": "paper"}}
#: The activation gate, opted in (off by default: docs/algorithm.md 11).
GATED = {"activation": {"enabled": True}}


def test_emergency_through_the_controller() -> None:
    """The lead brakes hard to a stop: aebd (the seed's activation) warns, brakes and goes
    FULL, and the human (who brakes hard too) agrees with each; the frames went through the
    real codec. With the activation gate (opted in) it still warns and brakes, agreed."""
    ep = synthesize("cut_out")
    run = run_shadow(ep, SEED)
    assert run.t_s.size == int(ep.duration_s / 0.002) + 1
    events = find_events(ep, run)
    kinds = {e.kind for e in events}
    assert {"FCW", "PARTIAL", "FULL"} <= kinds
    assert all(e.agreed for e in events)
    full = next(e for e in events if e.kind == "FULL")
    assert full.ttc_star_s <= 2.0 and full.peak_pressure_mpa == pytest.approx(12.0)
    assert not np.any(run.state == AebState.FAULT)
    gated = find_events(ep, run_shadow(ep, GATED))
    assert {"FCW", "PARTIAL"} <= {e.kind for e in gated}
    assert all(e.agreed for e in gated)


def test_the_gate_quiets_stop_and_go() -> None:
    """A queue that stops and starts: the seed brakes where the driver did not (and goes
    FULL at 3 m/s); the activation gate stays quiet."""
    ep = synthesize("stop_and_go")
    seed = find_events(ep, run_shadow(ep, SEED))
    assert any(e.kind == "PARTIAL" and not e.agreed for e in seed)
    assert any(e.kind == "FULL" for e in seed)
    assert find_events(ep, run_shadow(ep, GATED)) == []


def test_quiet_following_has_no_events() -> None:
    ep = synthesize("follow")
    events = find_events(ep, run_shadow(ep, GATED))
    assert events == []


def test_bad_episode_is_an_error_row(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("nope\n", encoding="utf-8")
    res = run_episode(bad, {})
    assert res.row["status"] == "error" and "header" in res.row["error"] and res.events == []
    good = run_episode(write_episode(tmp_path / "ok.csv", synthesize("opening")), {})
    assert good.row["status"] == "ok" and good.row["cpu_s"] > 0
