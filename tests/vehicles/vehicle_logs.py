"""Reading the shipped real-car logs (candump -L, gzip) with their channel names, and
finding the project's shared whole drives (not shipped) where the machine has them."""

from __future__ import annotations

import gzip
import os
from collections.abc import Iterator
from pathlib import Path

import can

DATA = Path(__file__).resolve().parents[1] / "data" / "vehicles"
KONA_LOG = (
    DATA / "hyundai_kona_ev_2019" / "kona_ev_2019_pcan_ccan_power_off_on_ready_off.candump.log.gz"
)
RAV4_LOG = DATA / "toyota_rav4_2017" / "rav4_2017_drive_excerpt_20s.candump.log.gz"
#: the whole real drives are not shipped: the project's shared vehicle data, in the folder
#: :data:`LOGS_ENV` names (``<car>/<file>`` in it), else beside the checkout or one of its
#: parent folders (``shared/vehicles/logs/<car>/<file>``)
SHARED_LOGS = ("shared", "vehicles", "logs")
#: where a checkout that is not beside the shared data (a fresh clone under /tmp,
#: ``tools/fresh_clone.sh``) finds it
LOGS_ENV = "AEBD_VEHICLE_LOGS"


def shared_logs_dir(start: Path) -> Path | None:
    """The shared logs folder for a checkout at ``start``: :data:`LOGS_ENV`, else the first
    ``shared/vehicles/logs`` in ``start`` or its parents; None where there is none."""
    given = os.environ.get(LOGS_ENV)
    if given:
        return Path(given) if Path(given).is_dir() else None
    for folder in (start, *start.parents):
        path = folder.joinpath(*SHARED_LOGS)
        if path.is_dir():
            return path
    return None


def shared_vehicle_log(car: str, name: str) -> Path | None:
    """The shared real-car log ``car/name`` (see :func:`shared_logs_dir`), or None where
    this machine has none (a test then skips, saying so)."""
    folder = shared_logs_dir(Path(__file__).resolve().parents[2])
    path = folder / car / name if folder is not None else None
    return path if path is not None and path.is_file() else None


def frames(path: Path) -> Iterator[tuple[float, str, int, bytes]]:
    """(time s, channel, id, payload) of every frame."""
    with gzip.open(path, "rt") as text:
        for msg in can.CanutilsLogReader(text):
            yield msg.timestamp, str(msg.channel), msg.arbitration_id, bytes(msg.data)
