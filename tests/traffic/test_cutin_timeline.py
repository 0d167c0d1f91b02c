"""``bench/cutin_timeline.py``: the scan-by-scan table of an injected emergency, from what
its hooks recorded (a hand-made record: the run itself is a campaign run's minute)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import pytest

from aebd.core.tracks import LeadSelection, RadarTrack
from tests.traffic.sumo_required import needs_sumo

pytestmark = needs_sumo  # the bench imports libsumo

BENCH = Path(__file__).resolve().parents[2] / "bench" / "cutin_timeline.py"


def _bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location("cutin_timeline", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["cutin_timeline"] = mod  # (its dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


def test_the_table_shows_truth_report_selection_and_state(
    capsys: pytest.CaptureFixture[str],
) -> None:
    tl = _bench()
    capsys.readouterr()  # (libsumo's import may print a warning)
    rec = tl.Record()
    rec.fired.append((10.0, "cut_in", "cut_in1"))
    truth: dict[str, tuple[float, ...]] = {"cut_in1": (9.0, 3.14, 2.24, -1.44, 2.0, 1.8)}
    rec.truth.append((10.0, truth, None, {"cut_in1": 6}))
    rec.truth.append((10.05, truth, "cut_in1", {}))
    sel = LeadSelection(True, 9.0, -11.0, 0.0, 6, 10.0, "new_lead")
    rec.scans.append((10.0, 22.0, [RadarTrack(6, 9.0, 3.12, -11.0)], sel))
    rec.cycles.append((10.0, "FULL", 0.82, True, 9.0, True))
    rec.cycles.append((10.04, "STANDBY", math.inf, False, 0.0, False))
    tl.report(rec, 0.3, 3.0)
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == ["", "=== cut_in cut_in1 fired at 10.00 s"]
    first, second = lines[2], lines[3]
    assert "x    9.0 y +3.14 edge +2.24 vy -1.44 L2" in first
    assert "slot  6    9.0 +3.12 V-" in first
    assert "sel  6 new_lead" in first and "FULL     ttc  0.82 lv 1 conf 1" in first
    # SUMO's leader now, its slot gone from the radar, the state of the last cycle
    assert "LEAD slot  -" in second and "STANDBY  ttc 99.00 lv 0 conf 0" in second
