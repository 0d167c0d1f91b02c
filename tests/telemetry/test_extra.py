"""The ECU install has none of the `view` extra's libraries: aebd imports, runs and replays
without them, and each option that needs one says so in one line (exit 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from aebd.telemetry.extra import VIEW_LIBRARIES

VIEW_MODULES = sorted({m for libs in VIEW_LIBRARIES.values() for m in libs})
DATA = Path(__file__).resolve().parents[1] / "data"

# a child with the view libraries made unimportable, as if not installed
_CHILD = """
import sys
for _m in sys.argv[1].split(","):
    sys.modules[_m] = None
import importlib, pkgutil
import aebd
for m in pkgutil.walk_packages(aebd.__path__, "aebd."):
    # the Textual app itself is imported by `aebd monitor` only, after its check
    if not m.name.endswith(("__main__", "monitor_app")):
        importlib.import_module(m.name)
from aebd.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _without_view(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-P", "-c", _CHILD, ",".join(VIEW_MODULES), *argv],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_aebd_imports_and_replays_without_the_view_extra() -> None:
    r = _without_view("replay", str(DATA / "paper_partial.log.gz"))
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr


def test_each_view_option_without_the_extra_is_one_line() -> None:
    log = str(DATA / "paper_partial.log.gz")
    cases = [
        (
            ["run", "--interface", "virtual", "--channel", "x", "--telemetry", "8765"],
            "foxglove-sdk",
        ),
        (["run", "--interface", "virtual", "--channel", "x", "--record-mcap", "x.mcap"], "mcap"),
        (["replay", log, "--mcap", "x.mcap"], "mcap"),
        (["monitor"], "textual"),
    ]
    for argv, lib in cases:
        r = _without_view(*argv)
        assert r.returncode == 2, (argv, r.stderr)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, (argv, r.stderr)
        assert lib in lines[0] and "aebd[view]" in lines[0], (argv, lines[0])
