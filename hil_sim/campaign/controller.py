"""The in-process controller of a campaign, found by name at run time.

A controller plugin is a callable ``attach(bus, config_doc) -> pump``: it serves the lockstep
protocol on ``bus`` (a :class:`can.BusABC`), configured by a TOML-like document, and ``pump()``
serves one SIM_CLOCK. Plugins register in the entry-point group ``hil_sim.controllers``
(aebd registers ``aebd = "aebd.runtime.inprocess:attach"``); ``"module:function"`` names one
that is not installed as a plugin. hil_sim knows nothing else of the controller: it never
imports it, it only loads what the name points to, when a campaign runs.

A campaign on a car profile (``vehicle = NAME``) calls ``attach(buses, config_doc,
vehicle=NAME)`` instead, ``buses`` the controller's end of each channel role
(:func:`attach_vehicle`); a plugin without that keyword cannot run one (one line). A pump
with a ``close()`` gets it called when the run ends (:func:`close_pump`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from functools import cache
from importlib.metadata import entry_points
from typing import cast

import can

GROUP = "hil_sim.controllers"
Attach = Callable[[can.BusABC, Mapping[str, object]], Callable[[], None]]


class ControllerLookupError(LookupError):
    """One line: which controller could not be found, and what is there."""


def close_pump(pump: Callable[[], None]) -> None:
    close = getattr(pump, "close", None)
    if callable(close):
        close()


def attach_vehicle(
    attach: Attach, buses: Mapping[str, can.BusABC], config_doc: Mapping[str, object], vehicle: str
) -> Callable[[], None]:
    """The plugin on a car profile's channels (role -> the controller's bus)."""
    try:
        return cast(Callable[..., Callable[[], None]], attach)(buses, config_doc, vehicle=vehicle)
    except TypeError as e:
        if "vehicle" not in str(e):
            raise
        raise ValueError(f"the controller takes no vehicle profile: {e}") from None


def available() -> list[str]:
    return sorted(ep.name for ep in entry_points(group=GROUP))


@cache
def load_controller(name: str = "aebd") -> Attach:
    """The ``attach`` callable of the controller ``name`` (entry point or module:function)."""
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise ControllerLookupError(f"controller {name!r}: cannot load: {e}") from None
    else:
        found = [ep for ep in entry_points(group=GROUP) if ep.name == name]
        if not found:
            have = ", ".join(available()) or "none; reinstall the package: pip install -e ."
            raise ControllerLookupError(
                f"controller {name!r}: no such {GROUP} entry point (installed: {have})"
            )
        obj = found[0].load()
    if not callable(obj):
        raise ControllerLookupError(f"controller {name!r}: {obj!r} is not callable")
    return cast(Attach, obj)
