"""Parameters of the controller: the algorithm constants, and the set of all parameters.

The vehicle (Table 1) and the tyre curve are physical facts that the simulator needs too;
they live in :mod:`aebd.physics.params`.

Every parameter set is a frozen dataclass validated on construction; an invalid value raises
:class:`ParameterError` naming the field, the value and the reason. Defaults are the paper's
values where the paper gives one; the others are documented in ``docs/algorithm.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from aebd.core.activation import ActivationParams
from aebd.physics.params import (
    ParameterError,
    TyreParams,
    VehicleParams,
    finite_fields,
    positive,
    require,
)

PressureProfile = Literal["cubic", "step"]
EstimatorMode = Literal["auto", "filter", "off"]


@dataclass(frozen=True, slots=True)
class AlgorithmParams:
    """Constants of the braking algorithm (section 2 of the paper)."""

    ttc_brake_s: float = 5.0
    ttc_emerg_s: float = 2.0
    ttc_fcw_s: float = 6.0  # forward collision warning; not in the paper
    fcw_min_on_s: float = 1.0
    control_period_s: float = 0.002
    recovery_time_s: float = 0.5
    release_time_s: float = 2.0
    hydraulic_time_constant_s: float = 0.06
    full_brake_pressure_mpa: float = 12.0
    max_pressure_mpa: float = 25.0
    lead_history_s: float = 0.2  # window of the second-order lead-acceleration fit
    lead_accel_min_mps2: float = -12.0  # clamp of the extrapolated lead acceleration
    lead_accel_max_mps2: float = 5.0
    ttc_max_s: float = 25.5  # TTC* reported as at least this means "no collision predicted"
    stop_aware_ttc: bool = False
    bounded_lead_fit: bool = True  # False: the paper's literal extrapolation (docs/algorithm.md)
    # a braking ramp of the lead in progress goes on for as long again (docs/algorithm.md 3.2)
    lead_braking_ramp: bool = True
    pressure_profile: PressureProfile = "cubic"  # "step": the paper's stiff baseline
    accel_pedal_override_pct: float = 90.0  # kick-down that inhibits AEB
    ego_solver_steps: int = 24  # fixed RK4 steps over the recovery window (even: Simpson)

    def __post_init__(self) -> None:
        s = "algorithm"
        finite_fields(s, self)
        positive(
            s,
            self,
            (
                "ttc_brake_s",
                "ttc_emerg_s",
                "control_period_s",
                "recovery_time_s",
                "release_time_s",
                "full_brake_pressure_mpa",
                "max_pressure_mpa",
                "lead_history_s",
                "ttc_max_s",
            ),
        )
        require(
            s,
            "ttc_emerg_s",
            self.ttc_emerg_s,
            self.ttc_emerg_s < self.ttc_brake_s,
            "must be < ttc_brake_s",
        )
        require(
            s,
            "ttc_fcw_s",
            self.ttc_fcw_s,
            self.ttc_fcw_s > self.ttc_brake_s,
            "must be > ttc_brake_s (the warning comes before any braking)",
        )
        require(s, "fcw_min_on_s", self.fcw_min_on_s, self.fcw_min_on_s >= 0.0, "must be >= 0")
        require(
            s,
            "hydraulic_time_constant_s",
            self.hydraulic_time_constant_s,
            self.hydraulic_time_constant_s >= 0.0,
            "must be >= 0",
        )
        require(
            s,
            "recovery_time_s",
            self.recovery_time_s,
            self.recovery_time_s >= 2.0 * self.control_period_s,
            "must be at least two control periods",
        )
        require(
            s,
            "release_time_s",
            self.release_time_s,
            self.release_time_s >= 2.0 * self.control_period_s,
            "must be at least two control periods",
        )
        require(
            s,
            "full_brake_pressure_mpa",
            self.full_brake_pressure_mpa,
            self.full_brake_pressure_mpa <= self.max_pressure_mpa,
            "must be <= max_pressure_mpa",
        )
        require(
            s,
            "max_pressure_mpa",
            self.max_pressure_mpa,
            self.max_pressure_mpa <= 25.0,
            "must be <= 25 (the AEB_BRAKE_CMD range)",
        )
        require(
            s,
            "lead_accel_min_mps2",
            self.lead_accel_min_mps2,
            self.lead_accel_min_mps2 < 0.0 < self.lead_accel_max_mps2,
            "must be < 0 < lead_accel_max_mps2",
        )
        require(
            s,
            "accel_pedal_override_pct",
            self.accel_pedal_override_pct,
            0.0 < self.accel_pedal_override_pct <= 100.0,
            "must be in (0, 100]",
        )
        require(
            s,
            "ego_solver_steps",
            self.ego_solver_steps,
            isinstance(self.ego_solver_steps, int) and 4 <= self.ego_solver_steps <= 10000,
            "must be an integer in [4, 10000]",
        )
        if self.pressure_profile not in ("cubic", "step"):
            raise ParameterError(
                f"{s}.pressure_profile", self.pressure_profile, "must be 'cubic' or 'step'"
            )


@dataclass(frozen=True, slots=True)
class LeadEstimatorParams:
    """The radar as the lead-state estimator sees it (``[estimator]``; docs/algorithm.md 10).

    - ``mode``: ``"auto"`` filters unless the radar is declared exact (all three standard
      deviations 0, ``latency_s`` 0, acceleration reported): then the raw samples are used as
      before (the paper's path, bit for bit). ``"filter"`` always filters (a zero standard
      deviation then stands for the ICD resolution); ``"off"`` never does.
    - ``latency_s``: assumed age of a RADAR_LEAD sample when it is received (s). The ICD
      frame carries no timestamp: a sample received at ``lead_sample_time_s`` is dated
      ``lead_sample_time_s - latency_s``. 0 for the ICD bus (the simulator's default radar).
    - ``gap_std_m``, ``rel_speed_std_mps``, ``rel_accel_std_mps2``: one-sigma white noise of
      one sample (the filter's measurement noise); 0 = exact.
    - ``accel_reported``: false for radars that report no relative acceleration (tracks):
      the field is then ignored and the acceleration estimated from gap and speed.
    - ``jerk_psd_m2ps5``: spectral density of the lead's white jerk (m^2/s^5), the one knob
      trading lag for noise.
    - ``init_accel_std_mps2``: how much an acceleration guess at a (re)start is trusted.
    - ``restart_gap_m``: a gap innovation larger than this is another object (a cut-in):
      the filter restarts from the sample.
    - ``max_sample_interval_s``: samples further apart restart the filter.
    - ``slope_window_s``: 0 (default): the TTC profile's initial slope (``TTC'(t0)``,
      section 2.2.1) is the estimate's own, -1 s/s (both accelerations held at t0, as
      ``P'(t0) = 0`` holds the ego's); > 0: the slope of the estimated TTC* over the last
      1/2 to 1 of this window (s), the paper's measured slope made noise-robust.
    - The next four act on every path, the raw samples of an exact radar included (issue 26;
      ``[algorithm] profile = "paper"`` turns them off, docs/algorithm.md 10.6).
    - ``partial_max_decel_mps2``: a recovery plan whose end pressure means more ego
      deceleration than this (``4 G P / (m r)``) starts FULL at once (reason
      ``recovery>partial_max``); 0: off. All paths.
    - ``drive_torque_feedforward``: true (default): a recovery plan's cubic is the planned
      *net* wheel torque ``4 G P - T_s`` (Eq. 8) and each cycle's command uses the drive
      torque on the bus instead of the plan's t0 value, so a driver lifting off the
      accelerator does not add to the planned deceleration (docs/algorithm.md 10.4);
      false: ``T_s`` held at its t0 value, the paper's. All paths.
      ``drive_torque_rate_filter_s``: time constant of the low-pass on the drive torque's
      rate, which the command's lag compensation needs (``tau_h dT_s/dt / (4 G)``).
    - ``partial_max_jerk_mps3``: jerk budget of partial braking (m/s^3): a recovery plan's
      pressure rate is held to ``j m r / (4 G)`` (Table 1's car: 1.6 MPa/s at 2.5) while it
      rises, by stretching its cubic to the same end value; the plan itself, its end value
      (the FULL rule above), falling plans and FULL are unchanged; 0: off. All paths.
    - ``rate_continuous_plans``: true (default): a new plan starts from the desired pressure
      extrapolated (Eq. 11) *and its rate* (``P'(0) = r0`` instead of 0), so neither the
      command nor the pressure rate steps at a plan boundary; false: from the command
      extrapolated with ``P'(0) = 0``. All paths.
    - ``ego_accel_filter_s``: time constant (s) of a first-order low-pass on the ego's
      measured acceleration wherever the estimator uses it (the ego's motion at a sample's
      date, and ``a_lead - ego_accel`` for TTC*); 0 (default): as measured (the ICD's
      EGO_ACCEL). A car's longitudinal accelerometer carries the road and the body's pitch:
      the RAV4's ACCEL_X jumps by up to 3 m/s^2 between two 20 ms samples
      (docs/algorithm.md 10.5), and a car profile's input stage sets it
      (:data:`aebd.runtime.vehicle_inputs.CAR_EGO_ACCEL_FILTER_S`) where this is 0.
    """

    mode: EstimatorMode = "auto"
    latency_s: float = 0.0
    gap_std_m: float = 0.0
    rel_speed_std_mps: float = 0.0
    rel_accel_std_mps2: float = 0.0
    accel_reported: bool = True
    jerk_psd_m2ps5: float = 1.0
    init_accel_std_mps2: float = 1.0
    restart_gap_m: float = 3.0
    max_sample_interval_s: float = 0.5
    slope_window_s: float = 0.0
    partial_max_decel_mps2: float = 6.0
    drive_torque_feedforward: bool = True
    drive_torque_rate_filter_s: float = 0.05
    partial_max_jerk_mps3: float = 2.5
    rate_continuous_plans: bool = True
    ego_accel_filter_s: float = 0.0

    def __post_init__(self) -> None:
        s = "estimator"
        finite_fields(s, self)
        if self.mode not in ("auto", "filter", "off"):
            raise ParameterError(f"{s}.mode", self.mode, "must be 'auto', 'filter' or 'off'")
        require(s, "latency_s", self.latency_s, 0.0 <= self.latency_s <= 0.2, "must be in [0, 0.2]")
        for name in ("gap_std_m", "rel_speed_std_mps", "rel_accel_std_mps2"):
            value = getattr(self, name)
            require(s, name, value, 0.0 <= value <= 10.0, "must be in [0, 10]")
        positive(
            s,
            self,
            ("jerk_psd_m2ps5", "init_accel_std_mps2", "restart_gap_m", "max_sample_interval_s"),
        )
        require(
            s,
            "partial_max_decel_mps2",
            self.partial_max_decel_mps2,
            self.partial_max_decel_mps2 >= 0.0,
            "must be >= 0 (0: off)",
        )
        require(
            s,
            "drive_torque_rate_filter_s",
            self.drive_torque_rate_filter_s,
            0.0 <= self.drive_torque_rate_filter_s <= 1.0,
            "must be in [0, 1]",
        )
        require(
            s,
            "partial_max_jerk_mps3",
            self.partial_max_jerk_mps3,
            self.partial_max_jerk_mps3 >= 0.0,
            "must be >= 0 (0: off)",
        )
        require(
            s,
            "ego_accel_filter_s",
            self.ego_accel_filter_s,
            0.0 <= self.ego_accel_filter_s <= 1.0,
            "must be in [0, 1]",
        )
        require(
            s,
            "slope_window_s",
            self.slope_window_s,
            0.0 <= self.slope_window_s <= 1.0,
            "must be in [0, 1]",
        )

    @property
    def active(self) -> bool:
        """Whether :func:`aebd.core.step` filters the lead (see ``mode``)."""
        if self.mode == "auto":
            return not (
                self.gap_std_m == 0.0
                and self.rel_speed_std_mps == 0.0
                and self.rel_accel_std_mps2 == 0.0
                and self.latency_s == 0.0
                and self.accel_reported
            )
        return self.mode == "filter"


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Everything :func:`aebd.core.step` needs, read once and never mutated."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    tyre: TyreParams = field(default_factory=TyreParams)
    algorithm: AlgorithmParams = field(default_factory=AlgorithmParams)
    estimator: LeadEstimatorParams = field(default_factory=LeadEstimatorParams)
    activation: ActivationParams = field(default_factory=ActivationParams)
