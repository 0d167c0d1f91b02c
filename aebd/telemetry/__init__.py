"""See what aebd sees: live telemetry (Foxglove WebSocket), MCAP recordings, the monitor.

Everything here is opt-in and read-only. The control cycle hands a reference to what it
computed to a :class:`~aebd.telemetry.tap.TelemetryTap` (a bounded drop-oldest queue, one
``None`` check in :meth:`aebd.runtime.cycle.ControlCycle.run` when no tap is set); a
publisher thread turns the records into JSON messages (:mod:`aebd.telemetry.records`) for
the sinks: a Foxglove WebSocket server (``foxglove-sdk``) and an MCAP file (``mcap``).

The libraries are the ``view`` extra (``pip install 'aebd[view]'``); the ECU install has
none of them, and :func:`missing_view` says in one line what is missing.
"""

from __future__ import annotations

import importlib.util
from typing import Final

#: import name -> distribution name of the ``view`` extra's libraries, by feature
VIEW_LIBRARIES: Final[dict[str, dict[str, str]]] = {
    "telemetry": {"foxglove": "foxglove-sdk"},
    "mcap": {"mcap": "mcap"},
    "monitor": {"textual": "textual", "websockets": "websockets"},
    "mf4": {"asammdf": "asammdf"},
}


def missing_view(feature: str, option: str) -> str | None:
    """One line naming what ``option`` needs and is not installed (None: all there)."""
    missing = [
        dist
        for module, dist in VIEW_LIBRARIES[feature].items()
        if importlib.util.find_spec(module) is None
    ]
    if not missing:
        return None
    return (
        f"{option} needs {', '.join(missing)} (the 'view' extra: pip install 'aebd[view]'), "
        "which is not installed"
    )
