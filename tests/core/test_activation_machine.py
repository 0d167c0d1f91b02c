"""The activation gate in the state machine: where it stops a zone from starting, where it
lets it start, and that it never ends one (tables of inputs; the seed's table is
test_machine_table.py)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from aebd.core import ControllerParams, Inputs
from aebd.core.activation import ActivationParams, activation_gate
from aebd.icd import AebState
from tests.core.machine_helpers import PARAMS as SEED
from tests.core.machine_helpers import Runner, mk

GATED = ControllerParams(activation=ActivationParams(enabled=True))  # the default


def _state(params: ControllerParams, inputs_list: list, ticks: int = 50) -> tuple[AebState, bool]:
    r = Runner(params)
    out = None
    for inputs in inputs_list:
        out = r.run(inputs, ticks)
    assert out is not None
    return out.state, out.fcw


def test_the_gate_is_the_default() -> None:
    assert GATED.activation.enabled
    assert not SEED.activation.enabled
    assert ControllerParams().activation.enabled  # docs/algorithm.md 11 (issue 24)


@pytest.mark.parametrize(
    ("name", "inputs", "seed", "gated"),
    [
        # 30 m/s, 50 m, closing at 11 m/s: TTC* 4.5 s, 1.2 m/s^2 needed (+ the delay):
        # a driver's ordinary braking. The seed brakes, the gate does not.
        ("mild_closing", mk(-11.0), AebState.PARTIAL_RECOVERY, AebState.STANDBY),
        # Closing at 30 m/s on 50 m: TTC* 1.7 s and 9 m/s^2 or more needed: FULL both.
        ("emergency", mk(-30.0), AebState.FULL, AebState.FULL),
        # Opening at 1 m/s while the lead eases off at 1 m/s^2: TTC* 4.6 s through the
        # relative acceleration alone; stopping behind where the lead stops needs 1 m/s^2.
        ("opening", mk(1.0, rel_a=-1.0, gap=6.0), AebState.PARTIAL_RECOVERY, AebState.STANDBY),
    ],
)
def test_zone_starts(name: str, inputs: object, seed: AebState, gated: AebState) -> None:
    assert _state(SEED, [inputs])[0] == seed, name
    assert _state(GATED, [inputs])[0] == gated, name


def test_warning_tied_to_the_reaction_time() -> None:
    # TTC* 5.6 s at 50 m closing at 9 m/s: after 1.5 s of reaction, 36.5 m to lose 9 m/s is
    # about 1.1 m/s^2: no warning with the gate; the seed warns (TTC* < 6 s).
    assert _state(SEED, [mk(-9.0)]) == (AebState.STANDBY, True)
    assert _state(GATED, [mk(-9.0)]) == (AebState.STANDBY, False)
    # 20 m closing at 9 m/s: TTC* 2.2 s, 9^2/(2 x 6.5) = 6.2 m/s^2 after reacting: warn,
    # once that has held fcw_confirm_s (0.3 s; 0.4 s run)
    assert not _state(GATED, [mk(-9.0, gap=20.0)], ticks=140)[1]
    assert _state(GATED, [mk(-9.0, gap=20.0)], ticks=200)[1]


def test_the_gate_never_ends_a_full_braking() -> None:
    """FULL holds on its own exit rules: a lead that stops needing it does not end it."""
    state, _ = _state(GATED, [mk(-30.0), mk(-11.0)])
    assert state == AebState.FULL


def test_low_speed_stop_and_go_is_quiet() -> None:
    """3 m/s, braking gently (0.5 m/s^2), 5 m behind a lead at 0.5 m/s braking at 1 m/s^2:
    TTC* 1.7 s with the relative acceleration; stopping behind the lead needs 1 m/s^2."""
    slow = mk(-2.5, gap=5.0, rel_a=-0.5)
    slow = replace(
        slow, ego_speed_mps=3.0, ego_accel_mps2=-0.5, wheel_speeds_radps=(3.0 / 0.353,) * 4
    )
    assert _state(SEED, [slow])[0] == AebState.FULL
    assert _state(GATED, [slow]) == (AebState.STANDBY, False)


def test_thresholds_are_read() -> None:
    strict = replace(GATED, activation=ActivationParams(enabled=True, full_min_decel_mps2=15.0))
    assert _state(strict, [mk(-30.0)])[0] == AebState.PARTIAL_RECOVERY


def test_a_lead_braking_ramp_in_progress_is_predicted_to_go_on() -> None:
    """The gate decides on the lead's predicted motion (docs/algorithm.md 11): 18 m behind
    a lead at 30 m/s whose deceleration builds up sample after sample to 1.6 m/s^2
    (TTC* under 5 s from 1.44 m/s^2). Held at its present level, stopping behind it needs
    about 1.6 m/s^2: no braking; going on for as long again (to 2.9-3.2 m/s^2), 2.6-2.9
    m/s^2: partial braking. A lead that holds 1.6 m/s^2 (no ramp) stays quiet."""
    ramp = [mk(0.0, gap=18.0, rel_a=-0.08 * k) for k in range(1, 21)]
    r = Runner(GATED)
    r.run(mk(0.0, gap=18.0), 10)
    states = [r.tick(inputs).state for inputs in ramp]
    assert states[-1] == AebState.PARTIAL_RECOVERY
    assert _state(GATED, [mk(0.0, gap=18.0, rel_a=-1.6)])[0] == AebState.STANDBY
    assert _state(SEED, [mk(0.0, gap=18.0, rel_a=-1.6)])[0] == AebState.PARTIAL_RECOVERY


def _at_10mps(inputs: Inputs, ego_accel_mps2: float = 0.0) -> Inputs:
    return replace(
        inputs,
        ego_speed_mps=10.0,
        ego_accel_mps2=ego_accel_mps2,
        wheel_speeds_radps=(10.0 / 0.353,) * 4,
    )


def test_aebds_pressure_after_full_is_its_own_braking() -> None:
    """After FULL's exit (a step to 0) the brakes still hold FULL's pressure for a while:
    the ego's deceleration is aebd's, not the driver's, so the gate projects the ego without
    it (docs/algorithm.md 10.7 and 11). 10 m/s, 17 m behind a lead 0.2 m/s faster braking
    3 m/s^2 harder than the ego's 6 m/s^2: with the ego's 6 m/s^2 counted as the driver's
    the gate would stay shut."""
    again = _at_10mps(mk(0.2, gap=17.0, rel_a=-3.0), -6.0)
    r = Runner(GATED)
    r.run(_at_10mps(mk(-2.0, gap=30.0)), 10)
    assert r.run(_at_10mps(mk(-9.0, gap=10.0)), 200).state is AebState.FULL
    assert r.tick(_at_10mps(mk(1.0), -9.0)).state is AebState.STANDBY
    assert r.state.pressure_1_mpa > 1.0
    assert r.run(again, 5).state is AebState.PARTIAL_RECOVERY
    # the same inputs from a STANDBY with no pressure of aebd's: the driver's braking
    assert _state(GATED, [again], 5)[0] == AebState.STANDBY


def test_the_present_acceleration_variant_misses_the_ramp() -> None:
    """``predicted_lead = false`` (the first calibration): the ramp of the test above is
    taken at its present level and the gate stays shut."""
    present = replace(GATED, activation=replace(GATED.activation, predicted_lead=False))
    r = Runner(present)
    r.run(mk(0.0, gap=18.0), 10)
    states = [r.tick(mk(0.0, gap=18.0, rel_a=-0.08 * k)).state for k in range(1, 21)]
    assert states[-1] == AebState.STANDBY


def test_the_warning_decides_on_the_present_acceleration() -> None:
    """The braking zones commit to a plan made on the predicted lead; a warning commits to
    nothing, so it takes the lead as it is (docs/algorithm.md 11): 25 m behind the ramp of
    the test above, TTC* 5.6 s (the warning's band, not partial braking's). After a 1.5 s
    reaction the predicted ramp would need 3.5 m/s^2 (a warning), the present acceleration
    1.7 m/s^2 (none)."""
    r = Runner(GATED)
    r.run(mk(0.0, gap=25.0), 10)
    outs = [r.tick(mk(0.0, gap=25.0, rel_a=-0.08 * k)) for k in range(1, 21)]
    assert 5.0 < outs[-1].ttc_star_s < 6.0
    assert not any(o.fcw for o in outs) and outs[-1].state == AebState.STANDBY
    predicted = activation_gate(GATED.activation, True, 25.0, 0.0, -3.2, 30.0, 0.0, False)
    present = activation_gate(GATED.activation, True, 25.0, 0.0, -1.6, 30.0, 0.0, False)
    assert predicted.fcw and not present.fcw


def test_a_confirmed_warning_needs_its_test_to_hold_without_a_break() -> None:
    """``fcw_confirm_s``: TTC* and the warning's test must hold that long, unbroken, before
    the warning rises (the default 0.3 s); 0 warns at once. A dip shorter than it warns not."""
    warn, clear = mk(-9.0, gap=20.0), mk(-5.0)  # TTC* 2.2 s, 6.2 m/s^2 after reacting; clear
    assert GATED.activation.fcw_confirm_s == 0.3
    r = Runner(GATED)
    r.run(clear, 50)
    dip = [r.tick(warn).fcw for _ in range(100)]  # 0.2 s of the test, then clear again
    assert not any(dip)
    r.run(clear, 50)
    held = [r.tick(warn).fcw for _ in range(200)]
    assert not any(held[:149]) and all(held[150:])  # from 0.3 s on (150 cycles of 2 ms)
    at_once = Runner(replace(GATED, activation=replace(GATED.activation, fcw_confirm_s=0.0)))
    at_once.run(clear, 50)
    assert at_once.tick(warn).fcw
    # the seed's activation (gate off) warns at once whatever fcw_confirm_s says
    seed = replace(SEED, activation=replace(SEED.activation, fcw_confirm_s=0.3))
    seed_runner = Runner(seed)
    seed_runner.run(clear, 50)
    assert seed_runner.tick(mk(-9.0)).fcw
