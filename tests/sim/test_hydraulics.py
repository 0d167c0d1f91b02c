from __future__ import annotations

import math

import pytest

from hil_sim.models import hydraulics
from hil_sim.models.hydraulics import HydraulicsInputs, HydraulicsParams

DT = 0.002


def _run(params: HydraulicsParams, inputs: HydraulicsInputs, ticks: int) -> list[float]:
    s = hydraulics.initial_state(params)
    out = []
    for _ in range(ticks):
        s = hydraulics.step(s, inputs, DT, params)
        out.append(s.pressure_mpa)
    return out


def test_step_reaches_63_percent_at_the_time_constant() -> None:
    params = HydraulicsParams(time_constant_s=0.06)
    p = _run(params, HydraulicsInputs(10.0, True), 100)
    k_tau = round(0.06 / DT) - 1  # value after 30 ticks
    assert p[k_tau] == pytest.approx(10.0 * (1.0 - math.exp(-1.0)), rel=1e-9)
    assert p[-1] == pytest.approx(10.0 * (1.0 - math.exp(-100 * DT / 0.06)), rel=1e-9)


def test_inactive_request_means_zero() -> None:
    assert max(_run(HydraulicsParams(), HydraulicsInputs(10.0, False), 50)) == 0.0


def test_driver_pressure_is_the_max_of_the_two() -> None:
    params = HydraulicsParams(time_constant_s=0.0)
    assert _run(params, HydraulicsInputs(3.0, True, 5.0), 2)[-1] == 5.0
    assert _run(params, HydraulicsInputs(7.0, True, 5.0), 2)[-1] == 7.0


def test_clamped_to_the_system_maximum() -> None:
    params = HydraulicsParams(time_constant_s=0.0, max_pressure_mpa=20.0)
    assert _run(params, HydraulicsInputs(30.0, True), 3)[-1] == 20.0


def test_transport_delay_in_ticks() -> None:
    params = HydraulicsParams(time_constant_s=0.0, delay_ticks=5)
    p = _run(params, HydraulicsInputs(4.0, True), 8)
    assert p[:5] == [0.0] * 5 and p[5] == 4.0


def test_rate_limit() -> None:
    params = HydraulicsParams(time_constant_s=0.0, rate_limit_mpa_per_s=100.0)
    p = _run(params, HydraulicsInputs(10.0, True), 60)
    assert p[0] == pytest.approx(0.2)
    assert p[49] == pytest.approx(10.0) and p[48] < 10.0
