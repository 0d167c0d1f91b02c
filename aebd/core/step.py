"""Entry point of the control core: :func:`step` and :func:`initial_state`."""

from aebd.core.machine import step
from aebd.core.state import ControllerState, initial_state

__all__ = ["ControllerState", "initial_state", "step"]
