"""The control core: TTC*, cubic profiles, recovery planning and the zone state machine.

Pure functions of (params, state, inputs, now_s); no clock, bus or logging here.
"""

from aebd.core.machine import step
from aebd.core.params import (
    AlgorithmParams,
    ControllerParams,
    ParameterError,
    TyreParams,
    VehicleParams,
)
from aebd.core.state import ControllerState, initial_state
from aebd.core.ttc import ttc_star, ttc_star_stop_aware
from aebd.core.types import FAULT_STATE_MASK, AebMode, AebState, FaultFlags, Inputs, Outputs

__all__ = [
    "FAULT_STATE_MASK",
    "AebMode",
    "AebState",
    "AlgorithmParams",
    "ControllerParams",
    "ControllerState",
    "FaultFlags",
    "Inputs",
    "Outputs",
    "ParameterError",
    "TyreParams",
    "VehicleParams",
    "initial_state",
    "step",
    "ttc_star",
    "ttc_star_stop_aware",
]
