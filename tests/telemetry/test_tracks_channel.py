"""The tracks channel on the real RAV4 excerpt: one message per radar scan, the selected
track and every remembered one with its corridor verdict."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from aebd.codec import load_database
from aebd.config import AebdConfig
from aebd.core.tracks import TrackSelectorParams
from aebd.replay.runner import replay_file
from aebd.telemetry.schemas import SCHEMAS, TRACKS_TOPIC
from aebd.vehicles import load_profile
from tests.telemetry.mcap_read import check_against_schema, read_mcap
from tools.rav4_tracks import RAV4_LOG, read_scans, run_selector

pytest.importorskip("mcap")


def test_every_scan_with_its_selection_and_verdicts(tmp_path: Path) -> None:
    mcap = tmp_path / "rav4.mcap"
    replay_file(
        RAV4_LOG, AebdConfig(), load_database(), vehicle=load_profile("toyota_rav4_2017"), mcap=mcap
    )
    tracks = read_mcap(mcap)[0][TRACKS_TOPIC]
    schema = SCHEMAS[TRACKS_TOPIC][1]
    for _, msg in tracks[:50]:
        check_against_schema(msg, schema, TRACKS_TOPIC)
    assert len(tracks) == 400  # 20 s of 20 Hz scans (tests/tracks/test_rav4_excerpt.py)
    verdicts: Counter[str] = Counter()
    for _, msg in tracks:
        selected = [t for t in msg["tracks"] if t["selected"]]
        if msg["lead_valid"]:
            assert [t["track_id"] for t in selected] == [msg["lead_track_id"]]
            assert selected[0]["in_corridor"] and selected[0]["confirmed"]
        else:
            assert selected == []
        verdicts.update(t["verdict"] for t in msg["tracks"])
    # the roadside and the other lanes are outside the corridor; the lead is in it
    assert verdicts["outside corridor"] > verdicts["lead"] > 350
    # the same selections as the selector run on its own over the same scans
    results, _ = run_selector(read_scans(RAV4_LOG), TrackSelectorParams())
    want = [r.selection.track_id for r in results if r.selection.lead_valid]
    got = [m["lead_track_id"] for _, m in tracks if m["lead_valid"]]
    assert got == want
