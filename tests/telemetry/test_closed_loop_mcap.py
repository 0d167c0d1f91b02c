"""``hil_sim closed-loop --scenario paper_full --mcap FILE``: aebd's cycle channel at 50 Hz
plus every state change, the raw frames and the plant's truth in one file; read back, the
cycle channel's TTC* and p_cmd equal the ``--trace`` CSV of the same run (aebd's recorded
frames replayed) at the same times. With ``--telemetry`` the same run is served live too:
aebd's cycle channel and the simulator's truth, each message equal to the file's."""

from __future__ import annotations

import csv
import itertools
import socket
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest

from aebd.logs import SyncWriter, open_writer
from aebd.telemetry.schemas import CAN_TOPIC, CYCLE_TOPIC, EVENTS_TOPIC, SCHEMAS, TRUTH_TOPIC
from aebd.telemetry.tap import CYCLE_PERIOD_US
from tests.telemetry.live_daemon import read_stream, spawn_reading_first_line
from tests.telemetry.mcap_read import check_against_schema, read_mcap

pytest.importorskip("mcap")


def _frames_to_candump(frames: list[dict[str, object]], path: Path) -> None:
    writer = SyncWriter(open_writer(path))
    for f in frames:
        t_s, fid, data = float(f["t_s"]), int(str(f["id"])), bytes.fromhex(str(f["data"]))
        (writer.rx if f["dir"] == "rx" else writer.tx)(fid, data, t_s)
    writer.close()


def _two_free_ports() -> int:
    """A port p with p + 1 free too (aebd's server and the truth's)."""
    for _ in range(50):
        with socket.socket() as a, socket.socket() as b:
            a.bind(("127.0.0.1", 0))
            p = a.getsockname()[1]
            try:
                b.bind(("127.0.0.1", p + 1))
            except OSError:
                continue
            return int(p)
    raise AssertionError("no two free ports side by side")


@pytest.mark.slow
def test_paper_full_mcap_matches_the_trace_of_the_same_run(tmp_path: Path) -> None:
    mcap = tmp_path / "out" / "paper_full.mcap"
    mcap.parent.mkdir()
    port = _two_free_ports()
    run, first = spawn_reading_first_line(
        [
            *(sys.executable, "-P", "-m", "hil_sim", "closed-loop", "--scenario", "paper_full"),
            *("--out", str(tmp_path / "out"), "--no-plot", "--mcap", str(mcap)),
            *("--telemetry", f"127.0.0.1:{port}"),
        ]
    )
    assert run.stdout is not None
    assert first.startswith(f"telemetry: aebd on ws://127.0.0.1:{port}, truth on "), first
    live: dict[str, list[tuple[int, Any]]] = {CYCLE_TOPIC: [], TRUTH_TOPIC: []}
    readers = [
        threading.Thread(target=read_stream, args=(f"ws://127.0.0.1:{p}", topic, live[topic]))
        for p, topic in ((port, CYCLE_TOPIC), (port + 1, TRUTH_TOPIC))
    ]
    for r in readers:
        r.start()
    out = first + run.stdout.read()
    assert run.wait(600) == 0, out
    for r in readers:
        r.join(60)
    assert f"mcap: {mcap}" in out
    assert not (tmp_path / "out" / "paper_full.aebd.mcap").exists()  # merged, removed
    messages, schemas = read_mcap(mcap)
    assert {CYCLE_TOPIC, EVENTS_TOPIC, CAN_TOPIC, TRUTH_TOPIC} <= set(messages)
    # live, both servers sent what the file holds (a client may have joined late)
    for topic, got in live.items():
        recorded = dict(messages[topic])
        assert len(got) >= 100, topic
        assert all(recorded[t] == msg for t, msg in got), topic
    for topic, (name, _, schema, _) in schemas.items():
        assert (name, schema) == SCHEMAS[topic]
        check_against_schema(messages[topic][0][1], schema, topic)
    assert len(messages[TRUTH_TOPIC]) == 300  # 6 s at 50 Hz
    # aebd's recorded frames, replayed with --trace and the configuration the daemon ran
    # with (the simulator's radar declared in it): the same run's CSV
    log = tmp_path / "aebd.log"
    _frames_to_candump([m for _, m in messages[CAN_TOPIC]], log)
    trace = tmp_path / "trace.csv"
    ran_with = tmp_path / "out" / "paper_full.aebd.toml"
    rep = subprocess.run(
        [
            *(sys.executable, "-P", "-m", "aebd", "replay", str(log), "--trace", str(trace)),
            *("--config", str(ran_with)),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert rep.returncode == 0, rep.stdout + rep.stderr
    with trace.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    by_t = {row["t_s"]: row for row in rows}
    cycles = messages[CYCLE_TOPIC]
    bins = {round(float(r["t_s"]) * 1e6) // CYCLE_PERIOD_US for r in rows}
    assert len(bins) <= len(cycles)
    compared = 0
    for _, msg in cycles:
        row = by_t.get(f"{msg['t_s']:.6f}")
        assert row is not None, msg["t_s"]
        ttc = msg["ttc_star_s"]
        assert (ttc is None) == (row["ttc_star_s"] == "inf")
        if ttc is not None:
            assert f"{ttc:.4f}" == row["ttc_star_s"]
        assert f"{msg['command']['p_cmd_mpa']:.3f}" == row["p_cmd_mpa"]
        assert msg["state"] == row["state"]
        compared += 1
    assert compared == len(cycles) >= 300
    changes = [
        (float(b["t_s"]), b["state"])
        for a, b in itertools.pairwise(rows)
        if a["state"] != b["state"]
    ]
    on_channel = {(m["t_s"], m["state"]) for _, m in cycles}
    assert changes and all(c in on_channel for c in changes)
    assert {"PARTIAL_RECOVERY", "FULL"} <= {s for _, s in changes}
