"""``aebd replay LOG --mcap OUT``: the channels, their schemas, and the cycle channel against
the ``--trace`` CSV of the same replay at the same times."""

from __future__ import annotations

import csv
import itertools
import math
from pathlib import Path

import pytest

from aebd.cli import main as aebd_main
from aebd.codec import load_database
from aebd.config import AebdConfig
from aebd.replay.runner import replay_file
from aebd.telemetry.schemas import (
    CAN_TOPIC,
    CYCLE_TOPIC,
    EVENTS_TOPIC,
    RATES_TOPIC,
    SCHEMAS,
)
from aebd.telemetry.tap import CYCLE_PERIOD_US
from tests.telemetry.mcap_read import check_against_schema, read_mcap

pytest.importorskip("mcap")

DATA = Path(__file__).resolve().parents[1] / "data"
DB = load_database()


def _trace(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def replayed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, int]:
    out = tmp_path_factory.mktemp("mcap")
    trace, mcap = out / "full.csv", out / "full.mcap"
    outcome = replay_file(DATA / "paper_full.log.gz", AebdConfig(), DB, trace=trace, mcap=mcap)
    return trace, mcap, outcome.frames_read


def test_the_channels_and_their_json_schemas(replayed: tuple[Path, Path, int]) -> None:
    _, mcap, frames_read = replayed
    messages, schemas = read_mcap(mcap)
    assert {CYCLE_TOPIC, EVENTS_TOPIC, RATES_TOPIC, CAN_TOPIC} <= set(messages)
    for topic, (name, encoding, schema, message_encoding) in schemas.items():
        assert (name, schema) == SCHEMAS[topic]
        assert (encoding, message_encoding) == ("jsonschema", "json")
        for _, msg in messages[topic][:200]:
            check_against_schema(msg, schema, topic)
    # every frame read (inputs, SIM_CLOCK, the logged outputs) and every replayed output
    assert len(messages[CAN_TOPIC]) >= frames_read
    dirs = {m["dir"] for _, m in messages[CAN_TOPIC]}
    assert dirs == {"rx", "tx"}


def test_the_cycle_channel_equals_the_trace_at_the_same_times(
    replayed: tuple[Path, Path, int],
) -> None:
    trace, mcap, _ = replayed
    rows = _trace(trace)
    by_t = {row["t_s"]: row for row in rows}
    cycles = read_mcap(mcap)[0][CYCLE_TOPIC]
    # 50 Hz: one message per 20 ms of the log's clock, plus one at every state change
    bins = {round(float(r["t_s"]) * 1e6) // CYCLE_PERIOD_US for r in rows}
    changes = sum(1 for a, b in itertools.pairwise(rows) if a["state"] != b["state"])
    assert len(cycles) >= len(bins)
    assert len(cycles) <= len(bins) + changes + 1
    for log_time, msg in cycles:
        assert log_time == round(msg["t_s"] * 1e9)
        row = by_t[f"{msg['t_s']:.6f}"]
        assert msg["state"] == row["state"] and msg["mode"] == row["mode"]
        ttc = msg["ttc_star_s"]
        if row["ttc_star_s"] == "inf":
            assert ttc is None
        else:
            assert f"{ttc:.4f}" == row["ttc_star_s"]
        assert f"{msg['command']['p_cmd_mpa']:.3f}" == row["p_cmd_mpa"]
        assert f"{msg['lead']['gap_m']:.3f}" == row["lead_gap_m"]
        assert msg["fault_flags"] == int(row["fault_flags"])
    # every state change of the trace is on the channel, at its time
    on_channel = {(m["t_s"], m["state"]) for _, m in cycles}
    for a, b in itertools.pairwise(rows):
        if a["state"] != b["state"]:
            assert (float(b["t_s"]), b["state"]) in on_channel
    assert {"PARTIAL_RECOVERY", "FULL"} <= {m["state"] for _, m in cycles}


def test_events_are_the_state_changes(replayed: tuple[Path, Path, int]) -> None:
    trace, mcap, _ = replayed
    rows = _trace(trace)
    want = [rows[0]["state"]] + [
        b["state"] for a, b in itertools.pairwise(rows) if a["state"] != b["state"]
    ]
    events = read_mcap(mcap)[0][EVENTS_TOPIC]
    got = [m["state"] for _, m in events if m["kind"] == "state"]
    assert got == want
    assert all(m["text"].startswith("state ") for _, m in events if m["kind"] == "state")


def test_rates_count_the_received_frames(replayed: tuple[Path, Path, int]) -> None:
    _, mcap, _ = replayed
    messages = read_mcap(mcap)[0]
    rates = messages[RATES_TOPIC]
    assert len(rates) >= 5  # a 6 s log, once a second
    (_, before), (_, last) = rates[-2], rates[-1]
    radar = next(m for m in last["messages"] if m["name"] == "RADAR_LEAD")
    assert radar["frames_ok"] > 0 and radar["crc_errors"] == 0
    # the rate is the radar frames received between the two records, per second
    fed = sum(
        1
        for _, m in messages[CAN_TOPIC]
        if m["id"] == 0x120 and m["dir"] == "rx" and before["t_s"] < m["t_s"] <= last["t_s"]
    )
    want = fed / (last["t_s"] - before["t_s"])
    assert want > 0
    assert abs(radar["rate_hz"] - want) <= 0.02 * want
    assert last["telemetry_dropped"] == 0
    assert all(math.isfinite(m["rate_hz"]) for _, r in rates for m in r["messages"])


def test_cli_mcap_and_a_bad_target(tmp_path: Path) -> None:
    out = tmp_path / "x.mcap"
    assert aebd_main(["replay", str(DATA / "paper_partial.log.gz"), "--mcap", str(out)]) == 0
    assert CYCLE_TOPIC in read_mcap(out)[0]
    bad = tmp_path / "no" / "such" / "dir" / "x.mcap"
    assert aebd_main(["replay", str(DATA / "paper_partial.log.gz"), "--mcap", str(bad)]) == 2
