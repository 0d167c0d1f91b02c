"""Plant formulas shared by the controller's planner and the simulator (pure, stdlib only)."""

from aebd.physics.loads import axle_loads_n, drag_force_n, rolling_resistance_force_n
from aebd.physics.tyre import braking_force_n, peak_slip, slip_for_braking_force

__all__ = [
    "axle_loads_n",
    "braking_force_n",
    "drag_force_n",
    "peak_slip",
    "rolling_resistance_force_n",
    "slip_for_braking_force",
]
