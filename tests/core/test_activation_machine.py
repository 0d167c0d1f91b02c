"""The activation gate in the state machine: where it stops a zone from starting, where it
lets it start, and that it never ends one (tables of inputs; the seed's table is
test_machine_table.py)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from aebd.core import ControllerParams
from aebd.core.activation import ActivationParams
from aebd.icd import AebState
from tests.core.machine_helpers import PARAMS as SEED
from tests.core.machine_helpers import Runner, mk

GATED = ControllerParams(activation=ActivationParams(enabled=True))  # opted in


def _state(params: ControllerParams, inputs_list: list, ticks: int = 50) -> tuple[AebState, bool]:
    r = Runner(params)
    out = None
    for inputs in inputs_list:
        out = r.run(inputs, ticks)
    assert out is not None
    return out.state, out.fcw


def test_the_gate_is_opt_in() -> None:
    assert GATED.activation.enabled
    assert not SEED.activation.enabled
    assert not ControllerParams().activation.enabled  # the default: off (docs/algorithm.md 11)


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
    # 20 m closing at 9 m/s: TTC* 2.2 s, 9^2/(2 x 6.5) = 6.2 m/s^2 after reacting: warn.
    assert _state(GATED, [mk(-9.0, gap=20.0)])[1]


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
