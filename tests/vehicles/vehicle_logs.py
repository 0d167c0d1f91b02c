"""Reading the shipped real-car logs (candump -L, gzip) with their channel names."""

from __future__ import annotations

import gzip
from collections.abc import Iterator
from pathlib import Path

import can

DATA = Path(__file__).resolve().parents[1] / "data" / "vehicles"
KONA_LOG = (
    DATA / "hyundai_kona_ev_2019" / "kona_ev_2019_pcan_ccan_power_off_on_ready_off.candump.log.gz"
)
RAV4_LOG = DATA / "toyota_rav4_2017" / "rav4_2017_drive_excerpt_20s.candump.log.gz"
#: the whole real drives are not shipped: the project's shared vehicle data, beside the
#: checkout or one of its parent folders (``shared/vehicles/logs/<car>/<file>``)
SHARED_LOGS = ("shared", "vehicles", "logs")


def shared_vehicle_log(car: str, name: str) -> Path | None:
    """The shared real-car log ``car/name`` (see :data:`SHARED_LOGS`), or None where this
    machine has none (a test then skips, saying so)."""
    here = Path(__file__).resolve().parents[2]
    for folder in (here, *here.parents):
        path = folder.joinpath(*SHARED_LOGS, car, name)
        if path.is_file():
            return path
    return None


def frames(path: Path) -> Iterator[tuple[float, str, int, bytes]]:
    """(time s, channel, id, payload) of every frame."""
    with gzip.open(path, "rt") as text:
        for msg in can.CanutilsLogReader(text):
            yield msg.timestamp, str(msg.channel), msg.arbitration_id, bytes(msg.data)
