"""One simulated world: ego plant, lead, driver, hydraulics and sensors, advanced tick by tick.

Per tick the master pressure (hydraulics) goes through the ABS to the wheel cylinders, the
vehicle is stepped on the axle loads of the suspension, and the suspension on the vehicle's new
tyre forces (explicit coupling: the body modes, 1.2-1.35 Hz, are slow against the 2 ms tick).
EGO_MOTION carries the master pressure and the tilted accelerometer's reading.

``Simulation`` is the glue of the pure models (no bus, no clock). Per tick ``k``:
:meth:`sensor_frames` gives the frames due at ``t = k * 2 ms`` (encoded with the shared codec,
faults injected), :meth:`on_command` stores the controller's answer, and :meth:`advance`
moves the world to tick ``k + 1``. The command received at tick ``k`` takes effect from tick
``k + 1`` on (ICD lockstep): the interval ``[k, k+1]`` still runs on the previous command.
"""

from __future__ import annotations

from typing import Protocol

from aebd.codec import (
    AebBrakeCmd,
    AebDatabase,
    CanFrame,
    DriverInput,
    EgoMotion,
    Encoder,
    Powertrain,
    WheelSpeeds,
    load_database,
)
from aebd.physics import axle_loads_n
from hil_sim.models import abs as abs_model
from hil_sim.models import driver, hydraulics, lead, suspension, vehicle
from hil_sim.scenario import TICK_S, Scenario
from hil_sim.sensors.faults import FaultInjector
from hil_sim.sensors.radar import LeadTruth, Radar
from hil_sim.trace import Trace

POWERTRAIN_EVERY = 5  # 10 ms
DRIVER_INPUT_EVERY = 10  # 20 ms
NO_COMMAND = AebBrakeCmd(0.0, False, 0)


class WorldHook(Protocol):
    """A world that moves the lead and drives the ego instead of the scenario's script
    (SUMO traffic: :mod:`hil_sim.traffic.simulation`)."""

    def drive(
        self, sim: Simulation, inputs: driver.DriverInputs, dt_s: float
    ) -> driver.DriverState: ...

    def move(self, sim: Simulation) -> None: ...

    def close(self) -> None: ...


class Simulation:
    def __init__(self, scenario: Scenario, db: AebDatabase | None = None) -> None:
        sc = scenario
        self.scenario = sc
        self.db = db if db is not None else load_database()
        self.encoder = Encoder(self.db)
        self.faults = FaultInjector(self.encoder, sc.faults)
        self.radar = Radar(sc.radar, TICK_S)
        self.tick = 0
        self._n_ticks = sc.n_ticks  # asked every tick (``finished``): computed once
        self.ego = vehicle.initial_state(sc.ego_speed_mps, sc.plant)
        self.lead = lead.LeadState(sc.gap_m, sc.lead_speed_mps, 0.0)
        self.lead_visible = sc.lead_present and sc.cut_in is None
        self.hyd = hydraulics.initial_state(sc.hydraulics)
        self.driver = driver.initial_state(sc.driver, sc.plant.vehicle, sc.road_grade_pct)
        self.abs = abs_model.IDLE
        veh = sc.plant.vehicle
        self.body = suspension.equilibrium(
            self.driver.drive_torque_nm / veh.rolling_radius_m, sc.plant.suspension, veh
        )
        self._body_tick = suspension.body_tick(sc.plant.suspension, veh, TICK_S)
        self._static_loads_n = axle_loads_n(0.0, veh, sc.road_grade_pct)
        self.accelerometer_mps2 = self._accelerometer()
        self.active_cmd = NO_COMMAND
        self.pending_cmd = NO_COMMAND
        self.collision = False
        self.impact_speed_mps = 0.0
        self.trace = Trace()
        self.trace_every = 1  # a long traffic run keeps every n-th tick only
        self.world: WorldHook | None = None
        self.yaw_rate_radps = 0.0  # a straight road, unless a world says otherwise
        self.steering_angle_rad = 0.0

    @property
    def t_s(self) -> float:
        return self.tick * TICK_S

    @property
    def gap_m(self) -> float:
        return self.lead.position_m - self.ego.position_m

    @property
    def finished(self) -> bool:
        return self.collision or self.tick >= self._n_ticks

    def _accelerometer(self) -> float:
        """EGO_ACCEL: the body-fixed accelerometer (tilted with the body's pitch)."""
        plant = self.scenario.plant
        if not plant.suspension.enabled:
            return self.ego.accel_mps2
        return suspension.accelerometer_mps2(
            self.ego.accel_mps2, self.body, plant.vehicle.gravity_mps2
        )

    def lead_truth(self) -> LeadTruth:
        """What a radar would see of the lead at the current tick (ego to lead, truth)."""
        ego = self.ego
        ld = self.lead
        return LeadTruth(
            self.lead_visible,
            self.gap_m,
            ld.speed_mps - ego.speed_mps,
            ld.accel_mps2 - ego.accel_mps2,
        )

    def sensor_frames(self) -> list[CanFrame]:
        """Frames due at the current tick, in the order RADAR, ESC, ECM, BCM."""
        k = self.tick
        t = self.t_s
        ego = self.ego
        out: list[CanFrame] = []
        radar_msg = self.radar.measure(k, self.lead_truth())
        enc = self.faults.encode
        if radar_msg is not None and (f := enc(radar_msg, t)) is not None:
            out.append(f)
        wf, wr = ego.omega_front_radps, ego.omega_rear_radps
        if (f := enc(WheelSpeeds(wf, wf, wr, wr), t)) is not None:
            out.append(f)
        em = EgoMotion(
            ego.speed_mps,
            self.accelerometer_mps2,
            self.hyd.pressure_mpa,
            self.scenario.road_grade_pct,
        )
        if (f := enc(em, t)) is not None:
            out.append(f)
        if k % POWERTRAIN_EVERY == 0:
            pt = Powertrain(self.driver.drive_torque_nm, self.driver.accel_pedal_pct)
            if (f := enc(pt, t)) is not None:
                out.append(f)
        if k % DRIVER_INPUT_EVERY == 0:
            di = DriverInput(self.driver.brake_pedal, self.driver.aeb_switch_on)
            if (f := enc(di, t)) is not None:
                out.append(f)
        return out

    def on_command(self, cmd: AebBrakeCmd) -> None:
        """The controller's answer for the current tick; effective from the next tick."""
        self.pending_cmd = cmd

    def advance(self) -> None:
        """Move the world from tick k to k + 1 on the command in effect."""
        sc = self.scenario
        t = self.t_s
        cmd = self.active_cmd
        abs0 = self.abs
        p_front0 = abs0.pressure_mpa(abs0.front)
        p_rear0 = abs0.pressure_mpa(abs0.rear)
        if self.tick % self.trace_every == 0:
            self._record(t, cmd, p_front0, p_rear0)
        dt = TICK_S
        plant = sc.plant
        veh = plant.vehicle
        inputs = driver.DriverInputs(t, self.ego.speed_mps, cmd.brake_req_active, sc.road_grade_pct)
        world = self.world
        if world is None:
            self.driver = driver.step(self.driver, inputs, dt, sc.driver, veh)
        else:
            self.driver = world.drive(self, inputs, dt)
        self._advance_plant(cmd, abs0, p_front0, p_rear0)
        if world is None:
            self.lead = lead.step(self.lead, t, dt, sc.lead)
            self.tick += 1
        else:
            self.tick += 1
            world.move(self)
        if sc.cut_in is not None and not self.lead_visible and self.t_s >= sc.cut_in.time_s:
            self.lead_visible = True
            self.lead = lead.LeadState(
                self.ego.position_m + sc.cut_in.gap_m,
                self.lead.speed_mps,
                self.lead.accel_mps2,
                self.lead.segment,
                self.lead.segment_done,
            )
        if self.lead_visible and self.gap_m <= 0.0:
            self.collision = True
            self.impact_speed_mps = self.ego.speed_mps - self.lead.speed_mps
        self.active_cmd = self.pending_cmd

    def _record(self, t: float, cmd: AebBrakeCmd, p_front0: float, p_rear0: float) -> None:
        self.trace.record(
            t,
            self.ego,
            self.lead,
            self.gap_m,
            self.lead_visible,
            cmd,
            self.hyd.pressure_mpa,
            self.driver,
            p_front0,
            p_rear0,
            self.body,
            self.accelerometer_mps2,
        )

    def _advance_plant(
        self, cmd: AebBrakeCmd, abs0: abs_model.AbsState, p_front0: float, p_rear0: float
    ) -> None:
        """Hydraulics, ABS, vehicle and body over one tick."""
        sc = self.scenario
        dt = TICK_S
        plant = sc.plant
        veh = plant.vehicle
        self.hyd = hydraulics.step(
            self.hyd,
            hydraulics.HydraulicsInputs(
                cmd.pressure_req_mpa, cmd.brake_req_active, self.driver.driver_pressure_mpa
            ),
            dt,
            sc.hydraulics,
        )
        ego = self.ego
        self.abs = abs_model.step(
            abs0,
            self.hyd.pressure_mpa,
            ego.speed_mps,
            ego.omega_front_radps,
            ego.omega_rear_radps,
            dt,
            plant.abs,
            veh.rolling_radius_m,
        )
        ab = self.abs
        body_on = plant.suspension.enabled
        self.ego = vehicle.step(
            ego,
            vehicle.VehicleInputs(
                self.driver.drive_torque_nm,
                0.5 * (p_front0 + ab.pressure_mpa(ab.front)),
                sc.road_grade_pct,
                0.5 * (p_rear0 + ab.pressure_mpa(ab.rear)),
                suspension.loads_on_n(self._static_loads_n, self.body) if body_on else None,
            ),
            dt,
            plant,
        )
        if body_on:
            self.body = suspension.advance(
                self.body, self.ego.fx_front_n + self.ego.fx_rear_n, self._body_tick
            )
        self.accelerometer_mps2 = self._accelerometer()
