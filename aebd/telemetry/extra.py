"""The ``view`` extra's libraries, and the one line that says which are missing."""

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
