"""ControlCycle glue, plausibility and the monotonic loop's bookkeeping (no timing asserts)."""

from __future__ import annotations

import math
import time
import uuid
from pathlib import Path

import can

from aebd.codec import AebBrakeCmd, AebStatus, CanFrame, Encoder, RadarLead, decode, load_database
from aebd.config import AebdConfig
from aebd.core.plausibility import PlausibilityFilter, PlausibilityParams, implausibility
from aebd.core.types import Inputs
from aebd.icd import FaultFlags, fault_names
from aebd.logs import open_log
from aebd.runtime.bus import open_bus
from aebd.runtime.cycle import ControlCycle
from aebd.runtime.monotonic import MonotonicLoop
from aebd.runtime.outputs import ttc_for_status
from aebd.runtime.stop import StopFlag

DB = load_database()
DATA = Path(__file__).resolve().parents[1] / "data"
R = 0.353


def inputs(**kw: object) -> Inputs:
    base: dict[str, object] = dict(
        lead_valid=True,
        gap_m=50.0,
        rel_speed_mps=-2.0,
        rel_accel_mps2=0.0,
        lead_sample_time_s=0.0,
        ego_speed_mps=20.0,
        ego_accel_mps2=0.0,
        brake_pressure_mpa=0.0,
        road_grade_pct=0.0,
        wheel_speeds_radps=(20.0 / R,) * 4,
        drive_torque_nm=100.0,
        accel_pedal_pct=10.0,
        brake_pedal=False,
        aeb_switch_on=True,
    )
    base.update(kw)
    return Inputs(**base)  # type: ignore[arg-type]


def test_ttc_for_status_clips() -> None:
    assert ttc_for_status(math.inf) == 25.5
    assert ttc_for_status(math.nan) == 25.5
    assert ttc_for_status(99.0) == 25.5
    assert ttc_for_status(3.25) == 3.25
    assert ttc_for_status(-1.0) == 0.0


def test_fault_names() -> None:
    assert fault_names(0) == "none"
    assert fault_names(0x81) == "radar_stale|impersonation"


P = PlausibilityParams()


def test_plausibility_checks() -> None:
    assert implausibility(inputs(), 0, R, P) is None
    assert implausibility(inputs(gap_m=-1.0), 0, R, P) == "negative_gap"
    assert implausibility(inputs(gap_m=-1.0, lead_valid=False), 0, R, P) is None
    assert implausibility(inputs(gap_m=math.nan), 0, R, P) == "radar_not_finite"
    assert implausibility(inputs(wheel_speeds_radps=(10.0 / R,) * 4), 0, R, P) == (
        "ego_speed_vs_wheels"
    )
    # within the margin: 1.5 m/s + 10 % of 20 m/s = 3.5 m/s
    assert implausibility(inputs(wheel_speeds_radps=(17.0 / R,) * 4), 0, R, P) is None
    # locked wheels under hard braking are legitimate
    locked = inputs(wheel_speeds_radps=(0.0,) * 4, brake_pressure_mpa=12.0, ego_accel_mps2=-9.0)
    assert implausibility(locked, 0, R, P) is None
    # stale messages are not judged by their old values
    assert (
        implausibility(
            inputs(wheel_speeds_radps=(0.0,) * 4), int(FaultFlags.WHEEL_SPEEDS_STALE), R, P
        )
        is None
    )
    assert implausibility(inputs(accel_pedal_pct=120.0), 0, R, P) == "accel_pedal_out_of_range"
    assert (
        implausibility(inputs(ego_speed_mps=-2.0, wheel_speeds_radps=(0.0,) * 4), 0, R, P)
        == "negative_ego_speed"
    )


def test_plausibility_debounce() -> None:
    f = PlausibilityFilter(PlausibilityParams(debounce_cycles=3))
    verdicts = ["x"] * 3 + [None] * 3 + ["x", None, "x", None]
    seq = [f.update(r, 0.002 * k) for k, r in enumerate(verdicts)]
    # on the 2 ms grid: three consecutive cycles set it, three clear it; glitches ignored
    assert seq == [False, False, True, True, True, False] + [False] * 4


def test_plausibility_debounce_is_time_not_cycles() -> None:
    """On the event-triggered loop's cycles (0.25 ms apart under a flood of samples) the
    bit needs the same 8 ms of implausibility as 5 cycles on the grid, not 5 cycles."""
    f = PlausibilityFilter(PlausibilityParams(debounce_cycles=5))
    times = [0.00025 * k for k in range(40)]
    seq = [f.update("x", t) for t in times]
    first = times[seq.index(True)]
    assert 0.007 <= first <= 0.008 and not any(seq[:5])
    # a slower control period scales it
    g = PlausibilityFilter(PlausibilityParams(debounce_cycles=5), control_period_s=0.01)
    assert [g.update("x", 0.01 * k) for k in range(5)] == [False] * 4 + [True]


def test_shutdown_frames_are_a_zero_command() -> None:
    cycle = ControlCycle(AebdConfig(), DB)
    cycle.run(0.0, True, 0)
    frames = cycle.shutdown_frames()
    cmd = decode(DB, frames[0].arbitration_id, frames[0].data).message
    assert cmd == AebBrakeCmd(pressure_req_mpa=0.0, brake_req_active=False, mode=0)
    assert isinstance(decode(DB, frames[1].arbitration_id, frames[1].data).message, AebStatus)


def test_status_carries_fault_flags_and_overruns_mod_256() -> None:
    cycle = ControlCycle(AebdConfig(), DB)
    frames = cycle.run(0.5, True, 258)
    st = decode(DB, frames[1].arbitration_id, frames[1].data).message
    assert isinstance(st, AebStatus)
    assert st.cycle_overruns == 2
    # the first cycle, nothing received yet: "not yet received" (ICD start-up), STANDBY
    assert st.fault_flags == 0 and st.state == 0 and st.ttc_star_s == 25.5
    frames = cycle.run(0.6, True, 259)  # 100 ms later nothing still: all five stale
    st = decode(DB, frames[1].arbitration_id, frames[1].data).message
    assert isinstance(st, AebStatus) and st.cycle_overruns == 3
    assert st.fault_flags == 0x1F and st.state == 5 and st.ttc_star_s == 25.5


def test_lead_sample_time_is_the_receive_time() -> None:
    """... on the core's clock: seconds since the first time the cycle was given."""
    cycle = ControlCycle(AebdConfig(), DB)
    enc = Encoder(DB)
    f = enc.encode(RadarLead(True, 40.0, -3.0, 0.0))
    cycle.run(1.0, False, 0)
    cycle.on_frame(f, 1.234)
    cycle.run(1.236, False, 0)
    assert cycle.last_inputs is not None and cycle.last_inputs.lead_sample_time_s == 0.234
    assert cycle.core_time_s(1.236) == 0.236
    cycle.reset()  # a new run: a new origin
    assert cycle.core_time_s(7.5) == 0.0 and cycle.core_time_s(7.502) == 0.002


def _outputs_at(offset_us: int) -> tuple[list[float], list[bytes]]:
    """The paper's FULL scenario as aebd recorded it, fed with every time moved by
    ``offset_us``: the core's pressure each cycle and the command frames' bytes."""
    cmd_id = DB.table(AebBrakeCmd).frame_id
    cycle = ControlCycle(AebdConfig(), DB)
    pressures: list[float] = []
    sent: list[bytes] = []
    for f in open_log(DATA / "paper_full_aebd.log.gz"):
        t_s = (round(f.t_s * 1_000_000) + offset_us) / 1_000_000
        if f.is_rx is not False:
            cycle.on_frame(CanFrame(f.arbitration_id, f.data), t_s)
        elif f.arbitration_id == cmd_id:
            sent += [fr.data for fr in cycle.run(t_s, False, 0)]
            assert cycle.last_outputs is not None
            pressures.append(cycle.last_outputs.pressure_req_mpa)
    return pressures, sent


def test_the_outputs_do_not_depend_on_the_clocks_origin() -> None:
    """The same frames at the same intervals give the same outputs, exactly, on a clock
    from 0 (lockstep, an .asc's relative times) and on the daemon's epoch-based monotonic
    clock near 1.8e9 s, whose doubles are 0.24 us apart (the core counts from the run's
    first time, in whole microseconds). Without that the core's pressures differed in the
    sixth decimal and a replayed .asc now and then in a 0.01 MPa step (CI, b10d789)."""
    pressures, sent = _outputs_at(0)
    assert len(pressures) > 2000 and max(pressures) >= 10.0  # the scenario ends in FULL
    epoch_pressures, epoch_sent = _outputs_at(1_766_650_000_123_457)
    assert epoch_pressures == pressures
    assert epoch_sent == sent


def _loop_on_virtual_bus() -> tuple[MonotonicLoop, can.BusABC, can.BusABC]:
    ch = f"aebd-loop-{uuid.uuid4().hex}"
    daemon_bus = open_bus("virtual", ch, {}, None)
    peer = can.Bus(interface="virtual", channel=ch)
    loop = MonotonicLoop(ControlCycle(AebdConfig(), DB), daemon_bus, offset_us=0)
    return loop, daemon_bus, peer


def test_overrun_skips_to_the_next_future_deadline_and_counts_missed_ones() -> None:
    loop, bus, peer = _loop_on_virtual_bus()
    try:
        period = loop.period_ns
        late_deadline = time.monotonic_ns() - 10 * period - period // 2
        nxt = loop.run_once(late_deadline)
        assert nxt > time.monotonic_ns() - period  # the next deadline is not in the past
        assert (nxt - late_deadline) % period == 0  # still on the original grid
        assert loop.overruns >= 10
        assert loop.cycle.counters().overruns == 0  # the status of this cycle was built before
        out = [peer.recv(0.0) for _ in range(2)]
        assert out[0] is not None and out[0].arbitration_id == 0x200
        after_first = loop.overruns
        loop.run_once(nxt)
        assert loop.cycle.counters().overruns == after_first  # what the next status reports
    finally:
        bus.shutdown()
        peer.shutdown()


def test_frames_are_stamped_in_whole_microseconds_on_receipt() -> None:
    loop, bus, peer = _loop_on_virtual_bus()
    try:
        f = Encoder(DB).encode(RadarLead(True, 40.0, -3.0, 0.0))
        peer.send(can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False))
        peer.send(can.Message(arbitration_id=0x7F0, data=bytes(8), is_extended_id=False))
        loop.run_once(time.monotonic_ns())
        t = loop.cycle.monitor.latest_time_s(RadarLead)
        assert t is not None and round(t * 1e6) / 1e6 == t
        assert t <= loop.last_now_s and round(loop.last_now_s * 1e6) / 1e6 == loop.last_now_s
        assert loop.sim_clock_ignored == 1  # a monotonic daemon ignores SIM_CLOCK
    finally:
        bus.shutdown()
        peer.shutdown()


def test_loop_runs_and_stops_with_a_last_zero_command() -> None:
    loop, bus, peer = _loop_on_virtual_bus()
    stop = StopFlag()
    calls: list[int] = []

    def on_cycle(cycles: int, overruns: int) -> None:
        calls.append(cycles)
        if cycles >= 20:
            stop.set()

    loop._on_cycle = on_cycle
    try:
        loop.run(stop)
        frames = []
        while (m := peer.recv(0.0)) is not None:
            frames.append(CanFrame(m.arbitration_id, bytes(m.data)))
        cmds = [f for f in frames if f.arbitration_id == 0x200]
        assert len(cmds) == 21  # 20 cycles + the last words
        last = decode(DB, 0x200, cmds[-1].data).message
        assert last == AebBrakeCmd(0.0, False, 0)
        statuses = [f for f in frames if f.arbitration_id == 0x210]
        # every 20 ms of deadline time (cycles 0 and 10 unless deadlines were skipped), then
        # the last words
        assert abs(len(statuses) - 1 - (20 + loop.overruns) / 10) <= 1
        assert len(statuses) >= 2 + 1
        assert calls == list(range(1, 21))
    finally:
        bus.shutdown()
        peer.shutdown()


def test_a_misbehaving_core_never_stops_the_cycle() -> None:
    from aebd.core.types import Outputs
    from aebd.icd import AebMode, AebState

    def nan_core(params, state, inputs, now_s):  # type: ignore[no-untyped-def]
        return state, Outputs(math.nan, True, AebMode.FULL, AebState.FULL, math.nan, True, "x")

    def raising_core(params, state, inputs, now_s):  # type: ignore[no-untyped-def]
        raise ZeroDivisionError

    core = [nan_core]
    cycle = ControlCycle(AebdConfig(), DB, core_step=lambda *args: core[0](*args))
    frames = cycle.run(0.0, True, 0)
    assert decode(DB, 0x200, frames[0].data).message == AebBrakeCmd(0.0, False, 0)

    core[0] = raising_core
    frames = cycle.run(0.002, True, 0)
    assert decode(DB, 0x200, frames[0].data).message == AebBrakeCmd(0.0, False, 0)
    st = decode(DB, 0x210, frames[1].data).message
    assert isinstance(st, AebStatus) and st.state == AebState.FAULT
    assert cycle.counters().core_errors == 2


def test_reconfigure_takes_controller_params_and_flags_restart_only_settings() -> None:
    from dataclasses import replace

    from aebd.config import BusConfig, InputsConfig, parse_config

    cycle = ControlCycle(AebdConfig(), DB)
    new = parse_config(
        {
            "algorithm": {"ttc_brake_s": 4.0, "ttc_fcw_s": 5.0},
            "plausibility": {"speed_margin_mps": 3.0},
        }
    )
    assert cycle.reconfigure(new) == []
    assert cycle.config.controller.algorithm.ttc_brake_s == 4.0
    assert cycle.config.plausibility.speed_margin_mps == 3.0
    moved = replace(
        new,
        bus=BusConfig(interface="socketcan", channel="can1"),
        inputs=InputsConfig(radar_period_s=0.05),
    )
    notes = cycle.reconfigure(moved)
    assert len(notes) == 2 and all("restart" in n for n in notes)
    assert cycle.config.inputs == InputsConfig()  # the monitor keeps its radar period
    assert cycle.monitor.timeout_s(RadarLead) == 0.02


def test_a_flooded_bus_cannot_starve_the_control_cycle() -> None:
    """A bus that never runs dry (a babbling node): each cycle still runs and sends its
    command after at most MAX_FRAMES_PER_CYCLE frames; the rest waits."""
    from aebd.runtime.drain import DrainBudget
    from aebd.runtime.monotonic import MAX_FRAMES_PER_CYCLE

    loop, bus, peer = _loop_on_virtual_bus()
    loop.drain_budget = DrainBudget(MAX_FRAMES_PER_CYCLE, 10**6)  # the frame limit, not time
    try:
        frame = Encoder(DB).encode(RadarLead(False, 0.0, 0.0, 0.0))
        for _ in range(3 * MAX_FRAMES_PER_CYCLE):
            peer.send(
                can.Message(
                    arbitration_id=frame.arbitration_id, data=frame.data, is_extended_id=False
                )
            )
        loop.run_once(time.monotonic_ns())
        assert loop.cycle.counters().frames_in == MAX_FRAMES_PER_CYCLE
        assert loop.drain_capped == 1
        cmd = peer.recv(1.0)
        assert cmd is not None and cmd.arbitration_id == 0x200  # the cycle ran
        loop.run_once(time.monotonic_ns())
        assert loop.cycle.counters().frames_in == 2 * MAX_FRAMES_PER_CYCLE
    finally:
        bus.shutdown()
        peer.shutdown()
