"""The aebd runtime: bus opening, the control-cycle glue, clocks, pacing, sd_notify, signals.

Submodules are imported explicitly (``from aebd.runtime.bus import open_bus``): this package's
``__init__`` imports nothing, so that ``hil_sim`` can use :mod:`aebd.runtime.bus` without
pulling in the controller.
"""
