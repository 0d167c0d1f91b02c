"""Shared pieces of the campaign tests: tiny campaign files (a few short runs each)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent


@pytest.fixture(scope="session", autouse=True)
def _campaign_extra() -> None:
    """The campaign tests need the ``campaign`` extra (Dask, pyarrow): fail, do not skip."""
    missing = [m for m in ("distributed", "pyarrow") if importlib.util.find_spec(m) is None]
    if missing:
        pytest.fail(f"missing {', '.join(missing)}: run bash tools/setup.sh")


def write_campaign(tmp: Path, body: str, name: str = "tiny") -> Path:
    path = tmp / f"{name}.toml"
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


def campaign_run_cmd(path: Path, out: Path, *args: str) -> list[str]:
    """``hil_sim campaign run PATH --out OUT ARGS`` in this interpreter."""
    return [sys.executable, "-m", "hil_sim", "campaign", "run", str(path), "--out", str(out), *args]


def run_campaign_cli(
    path: Path, out: Path, *args: str, timeout_s: float = 900.0
) -> subprocess.CompletedProcess[str]:
    """:func:`campaign_run_cmd` run to its end from the repository, its output captured."""
    return subprocess.run(
        campaign_run_cmd(path, out, *args),
        capture_output=True,
        text=True,
        timeout=timeout_s,
        cwd=ROOT,
    )


#: Four short runs (3 s of simulated time each): 2 grid points x 2 seeded draws.
TINY = """
    name = "tiny"
    seed = 11
    scenarios = ["stationary_target"]
    samples = 2
    keep_traces = "failed"

    [[axis]]
    key = "duration_s"
    values = [3.0]

    [[axis]]
    key = "ego.speed_kph"
    values = [40.0, 60.0]

    [[axis]]
    key = "radar.noise_gap_m"
    dist = "uniform"
    low = 0.0
    high = 0.3

    [[criterion]]
    metric = "collision"
    op = "=="
    value = false
"""
