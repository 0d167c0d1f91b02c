"""Open loop: an episode's recorded ego drives the ICD bus; the controller runs in shadow.

The episode is resampled (linear interpolation) onto the sensor frames' times: RADAR_LEAD
(gap, relative speed and acceleration, lead minus ego), WHEEL_SPEEDS (ego speed over the
rolling radius) and EGO_MOTION (ego speed and acceleration; no measured pressure, flat road)
every ``sensor_period_s`` (default 10 ms: real radars report at 20-100 Hz; the ICD's stale
limit of 10 periods of 2 ms is 20 ms), POWERTRAIN (no torque, accelerator released) every
10 ms and DRIVER_INPUT (brake pedal released, AEB switch on) every 20 ms, the pedals being
what an episode does not record. The controller is the campaign's in-process plugin
(:mod:`hil_sim.campaign.controller`) on a :class:`~hil_sim.pairbus.PairBus`, served one
SIM_CLOCK per 2 ms tick in lockstep; what comes back is decoded from its frames
(AEB_BRAKE_CMD every tick, AEB_STATUS every tenth). Nothing it commands acts on anything.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Final

import can
import numpy as np

from aebd.codec import (
    AebBrakeCmd,
    AebDatabase,
    AebStatus,
    DecodeStatus,
    DriverInput,
    EgoMotion,
    Encoder,
    Powertrain,
    RadarLead,
    SimClock,
    WheelSpeeds,
    decode,
    load_database,
)
from aebd.icd import BRAKE_CMD_ID, STATUS_ID, STATUS_TICK_MODULO
from aebd.physics.params import VehicleParams
from hil_sim.campaign.controller import load_controller
from hil_sim.naturalistic.episode import Array, Episode
from hil_sim.pairbus import PairBus

TICK_S: Final = 0.002
PERIOD_US: Final = 2000
POWERTRAIN_TICKS: Final = 5
DRIVER_TICKS: Final = 10


class ShadowError(RuntimeError):
    """One line: the controller did not answer a tick."""


@dataclass(frozen=True, slots=True)
class ShadowRun:
    """What the controller did: per tick (``t_s``, 2 ms) its brake request; per status
    (every tenth tick, ``status_t_s``) its state, warning, TTC* and fault flags."""

    t_s: Array
    pressure_mpa: Array
    active: np.ndarray
    mode: np.ndarray
    status_t_s: Array
    state: np.ndarray
    fcw: np.ndarray
    ttc_s: Array
    fault_flags: np.ndarray


def _msg(data: bytes, arbitration_id: int) -> can.Message:
    return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)


def rolling_radius_m(controller_doc: Mapping[str, object]) -> float:
    """The rolling radius the controller's configuration assumes (its ``[vehicle]``)."""
    vehicle = controller_doc.get("vehicle", {})
    if isinstance(vehicle, Mapping):
        r = vehicle.get("rolling_radius_m")
        if isinstance(r, int | float) and r > 0:
            return float(r)
    return VehicleParams().rolling_radius_m


def run_shadow(
    ep: Episode,
    controller_doc: Mapping[str, object],
    controller: str = "aebd",
    sensor_period_s: float = 0.01,
    db: AebDatabase | None = None,
    progress: Callable[[int], None] | None = None,
) -> ShadowRun:
    """Replay ``ep`` through the controller in shadow (see the module docstring)."""
    db = db or load_database()
    attach = load_controller(controller)
    sim_bus, ctl_bus = PairBus.pair(f"shadow-{ep.name}")
    try:
        pump = attach(ctl_bus, controller_doc)
        return _run(
            ep, db, sim_bus, pump, rolling_radius_m(controller_doc), sensor_period_s, progress
        )
    finally:
        sim_bus.shutdown()
        ctl_bus.shutdown()


def _run(
    ep: Episode,
    db: AebDatabase,
    bus: PairBus,
    pump: Callable[[], None],
    radius_m: float,
    sensor_period_s: float,
    progress: Callable[[int], None] | None,
) -> ShadowRun:
    n = int(ep.duration_s / TICK_S) + 1
    every = max(round(sensor_period_s / TICK_S), 1)
    t = ep.t_s[0] + np.arange(n) * TICK_S
    ts = t[::every]
    gap = np.interp(ts, ep.t_s, ep.gap_m)
    v_ego = np.interp(ts, ep.t_s, ep.ego_speed_mps)
    a_ego = np.interp(ts, ep.t_s, ep.ego_accel_mps2)
    v_rel = np.interp(ts, ep.t_s, ep.lead_speed_mps) - v_ego
    a_rel = np.interp(ts, ep.t_s, ep.lead_accel_mps2) - a_ego
    v_ego = np.clip(v_ego, 0.0, None)
    w = v_ego / radius_m
    enc = Encoder(db)
    sensors = [
        (
            enc.encode(RadarLead(True, float(gap[i]), float(v_rel[i]), float(a_rel[i]))).data,
            enc.encode(WheelSpeeds(float(w[i]), float(w[i]), float(w[i]), float(w[i]))).data,
            enc.encode(EgoMotion(float(v_ego[i]), float(a_ego[i]), 0.0, 0.0)).data,
        )
        for i in range(ts.size)
    ]
    ids = [db.by_class[c].frame_id for c in (RadarLead, WheelSpeeds, EgoMotion)]
    pt_id = db.by_class[Powertrain].frame_id
    drv_id = db.by_class[DriverInput].frame_id
    clock_id = db.by_class[SimClock].frame_id
    p = np.zeros(n)
    active = np.zeros(n, dtype=bool)
    mode = np.zeros(n, dtype=np.int8)
    m = (n + STATUS_TICK_MODULO - 1) // STATUS_TICK_MODULO
    state = np.zeros(m, dtype=np.int8)
    fcw = np.zeros(m, dtype=bool)
    ttc = np.full(m, np.inf)
    flags = np.zeros(m, dtype=np.int16)
    send, recv = bus.send, bus.recv
    for k in range(n):
        if k % every == 0:
            frames = sensors[k // every]
            for j in range(3):
                send(_msg(frames[j], ids[j]))
        if k % POWERTRAIN_TICKS == 0:
            send(_msg(enc.encode(Powertrain(0.0, 0.0)).data, pt_id))
        if k % DRIVER_TICKS == 0:
            send(_msg(enc.encode(DriverInput(False, True)).data, drv_id))
        send(_msg(enc.encode(SimClock(k, PERIOD_US)).data, clock_id))
        pump()
        answered = False
        while (msg := recv(0.0)) is not None:
            res = decode(db, msg.arbitration_id, bytes(msg.data))
            if res.status is not DecodeStatus.OK:
                continue
            out = res.message
            if msg.arbitration_id == BRAKE_CMD_ID and isinstance(out, AebBrakeCmd):
                p[k], active[k], mode[k] = out.pressure_req_mpa, out.brake_req_active, out.mode
                answered = True
            elif msg.arbitration_id == STATUS_ID and isinstance(out, AebStatus):
                s = k // STATUS_TICK_MODULO
                state[s], fcw[s], ttc[s], flags[s] = (
                    out.state,
                    out.fcw,
                    out.ttc_star_s,
                    out.fault_flags,
                )
        if not answered:
            raise ShadowError(f"{ep.name}: the controller did not answer tick {k}")
        if progress is not None:
            progress(k)
    return ShadowRun(
        t - t[0],
        p,
        active,
        mode,
        (t - t[0])[::STATUS_TICK_MODULO],
        state,
        fcw,
        ttc,
        flags,
    )
