"""Pure plant models of the simulator: each is ``step(state, inputs, dt_s) -> state``."""
