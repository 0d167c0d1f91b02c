"""See what aebd sees: live telemetry (Foxglove WebSocket), MCAP recordings, the monitor.

Everything here is opt-in and read-only. The control cycle hands a reference to what it
computed to a :class:`~aebd.telemetry.tap.TelemetryTap` (a bounded drop-oldest queue, one
``None`` check in :meth:`aebd.runtime.cycle.ControlCycle.run` when no tap is set); a
publisher thread turns the records into JSON messages (:mod:`aebd.telemetry.records`) for
the sinks: a Foxglove WebSocket server (``foxglove-sdk``) and an MCAP file (``mcap``).

The libraries are the ``view`` extra (``pip install 'aebd[view]'``); the ECU install has
none of them, and :func:`missing_view` says in one line what is missing.
"""

from aebd.telemetry.extra import VIEW_LIBRARIES, missing_view

__all__ = ["VIEW_LIBRARIES", "missing_view"]
