"""Car-following episodes in the project's naturalistic format (docs/naturalistic.md).

One episode per CSV file (``.csv`` or ``.csv.gz``), a header of exactly :data:`COLUMNS`, one
row per sample in SI units: ``t_s`` strictly increasing; ``gap_m`` bumper to bumper;
``ego`` is the follower (the car aebd would be in); ``lead_length_m`` may be empty. A folder
of episodes is every such file in it or in its ``pairs/`` sub-folder, in name order.

:func:`read_episode` never raises anything but :class:`EpisodeError` (one line: the file,
the row, the reason).
"""

from __future__ import annotations

import csv
import gzip
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

COLUMNS: Final[tuple[str, ...]] = (
    "t_s",
    "gap_m",
    "ego_speed_mps",
    "ego_accel_mps2",
    "lead_speed_mps",
    "lead_accel_mps2",
    "lead_length_m",
)
#: The numeric columns that must be present in every row.
REQUIRED: Final = COLUMNS[:6]
#: Plausible bounds of each required column (a value outside: an error naming the row).
BOUNDS: Final[dict[str, tuple[float, float]]] = {
    "t_s": (-1e6, 1e7),
    "gap_m": (0.0, 400.0),
    "ego_speed_mps": (-1.0, 100.0),
    "ego_accel_mps2": (-20.0, 20.0),
    "lead_speed_mps": (-1.0, 100.0),
    "lead_accel_mps2": (-20.0, 20.0),
}
MIN_SAMPLES: Final = 2

Array = npt.NDArray[np.float64]


class EpisodeError(ValueError):
    """One line: ``FILE: [row N: ]REASON``."""


@dataclass(frozen=True, slots=True)
class Episode:
    """One leader-follower episode: arrays of equal length, time from the file."""

    name: str
    t_s: Array
    gap_m: Array
    ego_speed_mps: Array
    ego_accel_mps2: Array
    lead_speed_mps: Array
    lead_accel_mps2: Array

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def distance_km(self) -> float:
        """The follower's distance (trapezoidal integral of its speed)."""
        v = np.clip(self.ego_speed_mps, 0.0, None)
        return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(self.t_s))) / 1000.0


def _open_text(path: Path) -> io.TextIOBase:
    if path.name.endswith(".gz"):
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8", newline="")
    return open(path, encoding="utf-8", newline="")


def read_episode(path: Path) -> Episode:
    """The episode in ``path``; :class:`EpisodeError` if it is not one."""
    path = Path(path)
    try:
        with _open_text(path) as f:
            rows = list(csv.reader(f))
    except (OSError, EOFError, UnicodeDecodeError, csv.Error) as e:
        raise EpisodeError(f"{path}: cannot read: {e}") from None
    if not rows:
        raise EpisodeError(f"{path}: empty file")
    header = tuple(c.strip() for c in rows[0])
    if header != COLUMNS:
        raise EpisodeError(f"{path}: header must be exactly {','.join(COLUMNS)}")
    data = np.empty((len(rows) - 1, len(REQUIRED)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(COLUMNS):
            raise EpisodeError(f"{path}: row {i + 2}: {len(row)} fields, expected {len(COLUMNS)}")
        for j, name in enumerate(REQUIRED):
            try:
                value = float(row[j])
            except ValueError:
                raise EpisodeError(
                    f"{path}: row {i + 2}: {name} {row[j]!r} is not a number"
                ) from None
            lo, hi = BOUNDS[name]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise EpisodeError(f"{path}: row {i + 2}: {name} {value} outside [{lo}, {hi}]")
            data[i, j] = value
    if len(data) < MIN_SAMPLES:
        raise EpisodeError(f"{path}: {len(data)} samples, at least {MIN_SAMPLES} needed")
    dt = np.diff(data[:, 0])
    if np.any(dt <= 0.0):
        k = int(np.flatnonzero(dt <= 0.0)[0])
        raise EpisodeError(f"{path}: row {k + 3}: t_s does not increase")
    name = path.name.removesuffix(".gz").removesuffix(".csv")
    return Episode(name, *(np.ascontiguousarray(data[:, j]) for j in range(len(REQUIRED))))


def episode_files(folder: Path) -> list[Path]:
    """The episodes of ``folder`` (or of its ``pairs/``), in name order; a single file is
    itself. :class:`EpisodeError` if there are none."""
    folder = Path(folder)
    if folder.is_file():
        return [folder]
    if not folder.is_dir():
        raise EpisodeError(f"{folder}: no such file or folder")
    found: list[Path] = []
    for where in (folder, folder / "pairs"):
        if where.is_dir():
            found.extend(
                p for p in where.iterdir() if p.name.endswith((".csv", ".csv.gz")) and p.is_file()
            )
    found = sorted(p for p in found if p.name != "index.csv")
    if not found:
        raise EpisodeError(f"{folder}: no episodes (*.csv, *.csv.gz, here or in pairs/)")
    return found
