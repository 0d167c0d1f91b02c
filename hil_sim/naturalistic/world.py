"""An episode as hil_sim's world: the recorded lead, and the ego recorded or driven.

:class:`ReplayWorld` is a :class:`hil_sim.simulation.WorldHook`. The episode is resampled
(linear interpolation) onto the 2 ms tick grid. The recorded follower's position is the
integral of its recorded speed (trapezoids, from 0); the **lead** is where the recording
puts it, the follower's position plus the recorded gap, with the recorded lead speed and
acceleration. So the simulated gap is the recorded one as long as the ego moves as the
human did.

- **Open loop** (``closed=False``): after every tick the ego is set back onto the recorded
  follower (position, speed, acceleration, free-rolling wheels) and the hydraulics to rest:
  aebd's braking acts on nothing, as in shadow mode on a car. The pedals are released.
- **Closed loop** (``closed=True``): the ego is hil_sim's plant, driven by
  :class:`DriverModel`, and aebd's brake requests act on its hydraulics.

**The driver model** tracks the recorded speed profile: the wanted acceleration is the
recorded one (the human's own action, feed-forward) plus a proportional correction of the
speed error the driver saw ``reaction_s`` ago, and of the distance by which he is ahead of
the recorded follower (never behind: a braking's lost distance is not caught up),
``a* = a_rec(t) + kp (v_rec - v)(t - tau) + kx min(x_rec - x, 0)(t - tau)`` (kp 0.8 1/s,
kx 0.5 1/s^2, tau 0.5 s), clamped to [-9, 3] m/s^2. The force it needs on top of drag and
rolling resistance is drive torque when positive (clamped to the torque and power limits of
hil_sim's driver) and brake-pedal pressure when negative (through the car's brake gain); a
pressure under ``pedal_threshold_mpa`` (0.3 MPa, ~0.45 m/s^2) is coasting: it brakes the
plant but the brake-pedal switch stays off. While aebd requests braking the driver lifts off
the accelerator (torque ramped to 0 in 0.3 s, as hil_sim's driver) and keeps only his own
braking; ``reaction_s`` after the request ends he tracks the recorded speed again, so a
braking that cost speed costs distance (a larger gap), never a catch-up. His brake pedal is
on the bus as a car's: aebd's rule inhibits AEB while it is pressed (except in FULL).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from aebd.physics import drag_force_n, rolling_resistance_force_n
from hil_sim.models import driver, hydraulics
from hil_sim.models.lead import LeadState
from hil_sim.models.vehicle import VehicleState
from hil_sim.naturalistic.episode import Episode
from hil_sim.scenario import TICK_S
from hil_sim.simulation import Simulation


@dataclass(frozen=True, slots=True)
class DriverModelParams:
    kp_per_s: float = 0.8
    #: position gain, only where the ego is ahead of the recorded follower (a smaller gap)
    kx_per_s2: float = 0.5
    reaction_s: float = 0.5
    min_accel_mps2: float = -9.0
    max_accel_mps2: float = 3.0
    pedal_threshold_mpa: float = 0.3
    release_ramp_s: float = 0.3


@dataclass(frozen=True, slots=True)
class Trajectories:
    """The episode on the tick grid (lists: indexed per tick)."""

    ego_x_m: list[float]
    ego_v_mps: list[float]
    ego_a_mps2: list[float]
    lead_x_m: list[float]
    lead_v_mps: list[float]
    lead_a_mps2: list[float]

    @property
    def n(self) -> int:
        return len(self.ego_x_m)


def trajectories(ep: Episode) -> Trajectories:
    """``ep`` resampled onto the 2 ms ticks (see the module docstring)."""
    t0 = ep.t_s - ep.t_s[0]
    n = int(ep.duration_s / TICK_S) + 1
    t = np.arange(n) * TICK_S
    v = np.clip(ep.ego_speed_mps, 0.0, None)
    x_rec = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t0))))
    x = np.interp(t, t0, x_rec)
    return Trajectories(
        x.tolist(),
        np.interp(t, t0, v).tolist(),
        np.interp(t, t0, ep.ego_accel_mps2).tolist(),
        (x + np.interp(t, t0, ep.gap_m)).tolist(),
        np.clip(np.interp(t, t0, ep.lead_speed_mps), 0.0, None).tolist(),
        np.interp(t, t0, ep.lead_accel_mps2).tolist(),
    )


class DriverModel:
    """The closed loop's driver (see the module docstring); one per run."""

    def __init__(self, traj: Trajectories, params: DriverModelParams) -> None:
        self.traj = traj
        self.p = params
        self._delay = max(round(params.reaction_s / TICK_S), 0)
        self._errors: deque[float] = deque(maxlen=self._delay + 1)
        self._ahead: deque[float] = deque(maxlen=self._delay + 1)
        self._lift = 1.0  # accelerator factor: 0 lifted off, 1 tracking
        self._resume_tick = -1

    def step(self, sim: Simulation, inputs: driver.DriverInputs, dt_s: float) -> driver.DriverState:
        k = min(sim.tick, self.traj.n - 1)
        v = inputs.speed_mps
        p = self.p
        self._errors.append(self.traj.ego_v_mps[k] - v)
        self._ahead.append(min(self.traj.ego_x_m[k] - sim.ego.position_m, 0.0))
        full = len(self._errors) > self._delay
        seen = self._errors[0] if full else 0.0
        ahead = self._ahead[0] if full else 0.0
        a_want = self.traj.ego_a_mps2[k] + p.kp_per_s * seen + p.kx_per_s2 * ahead
        a_want = min(max(a_want, p.min_accel_mps2), p.max_accel_mps2)
        veh = sim.scenario.plant.vehicle
        grade = inputs.road_grade_pct
        force_n = (
            veh.mass_kg * a_want
            + drag_force_n(v, veh)
            + (rolling_resistance_force_n(v, veh, grade) if v > 0.0 else 0.0)
        )
        ramp = dt_s / p.release_ramp_s if p.release_ramp_s > 0.0 else 1.0
        if inputs.brake_request_active:
            self._resume_tick = sim.tick + self._delay
            self._lift = max(self._lift - ramp, 0.0)
        elif sim.tick >= self._resume_tick:
            self._lift = min(self._lift + ramp, 1.0)
        dparams = sim.scenario.driver
        limit = driver.torque_limit_nm(v, dparams, veh)
        torque = pressure = 0.0
        if force_n >= 0.0:
            torque = min(force_n * veh.rolling_radius_m, limit) * self._lift
        elif v > 0.0:
            pressure = -force_n * veh.rolling_radius_m / veh.brake_torque_nm_per_mpa
        pedal = 100.0 * torque / limit if limit > 0.0 else 0.0
        return driver.DriverState(
            0.0,
            math.inf,
            torque,
            pedal,
            pressure >= p.pedal_threshold_mpa,
            pressure,
            True,
            math.nan,
        )


class ReplayWorld:
    """The episode as the simulation's world (see the module docstring)."""

    def __init__(
        self,
        traj: Trajectories,
        closed: bool,
        params: DriverModelParams | None = None,
    ) -> None:
        self.traj = traj
        self.closed = closed
        self.model = DriverModel(traj, params or DriverModelParams())
        self._released = driver.DriverState()

    def start(self, sim: Simulation) -> None:
        """Put the ego and the lead at the episode's start (before the first tick)."""
        self._place(sim, 0)

    def _place(self, sim: Simulation, k: int) -> None:
        tr = self.traj
        k = min(k, tr.n - 1)
        if not self.closed or k == 0:
            v = tr.ego_v_mps[k]
            w = v / sim.scenario.plant.vehicle.rolling_radius_m
            sim.ego = VehicleState(tr.ego_x_m[k], v, tr.ego_a_mps2[k], w, w)
            sim.accelerometer_mps2 = tr.ego_a_mps2[k]
        sim.lead = LeadState(tr.lead_x_m[k], tr.lead_v_mps[k], tr.lead_a_mps2[k])

    def drive(
        self, sim: Simulation, inputs: driver.DriverInputs, dt_s: float
    ) -> driver.DriverState:
        if not self.closed:
            return self._released
        return self.model.step(sim, inputs, dt_s)

    def move(self, sim: Simulation) -> None:
        self._place(sim, sim.tick)
        if not self.closed:
            sim.hyd = hydraulics.initial_state(sim.scenario.hydraulics)

    def close(self) -> None:
        pass
