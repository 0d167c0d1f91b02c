"""hil_sim on Eclipse SUMO traffic (docs/traffic.md): the optional ``traffic`` extra.

Nothing here imports SUMO: :func:`missing_traffic_extra` says what of the extra is not
installed, and :func:`traffic_extra_problem` gives the one line a user sees without it.
The modules that step SUMO (``hil_sim.traffic.world``) import ``libsumo`` themselves.
"""

from __future__ import annotations

import importlib.util

#: module -> distribution of the ``traffic`` extra (pyproject.toml)
TRAFFIC_EXTRA_MODULES: dict[str, str] = {"sumo": "eclipse-sumo", "libsumo": "libsumo"}


def missing_traffic_extra() -> list[str]:
    """The distributions of the ``traffic`` extra whose module cannot be imported here."""
    out = []
    for module, dist in TRAFFIC_EXTRA_MODULES.items():
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            out.append(dist)
    return out


def traffic_extra_problem() -> str | None:
    """One line when the ``traffic`` extra is missing, else None."""
    missing = missing_traffic_extra()
    if not missing:
        return None
    return (
        f"SUMO traffic needs the traffic extra (no {', '.join(missing)}): "
        "pip install 'aebd[traffic]'"
    )
