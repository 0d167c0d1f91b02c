"""The engine on Dask: same results on one worker and on two, a separate scheduler, a worker
killed mid-campaign, Ctrl-C and --resume, error rows. Campaigns are a few short runs."""

from __future__ import annotations

import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from hil_sim.campaign.engine import run_campaign
from hil_sim.campaign.runs import expand
from hil_sim.campaign.spec import load_campaign
from hil_sim.campaign.store import read_rows_table
from hil_sim.campaign.worker import VOLATILE
from tests.campaign import gated
from tests.campaign.cluster import Cluster
from tests.campaign.conftest import (
    ROOT,
    TINY,
    campaign_run_cmd,
    run_campaign_cli,
    write_campaign,
)

pytestmark = pytest.mark.slow


def _run(path: Path, out: Path, **kw: Any) -> Any:
    spec = load_campaign(str(path))
    runs = expand(spec)
    return run_campaign(spec, runs, out, path.read_text(), **kw), runs


def _table(out: Path) -> list[dict[str, Any]]:
    rows = pq.read_table(out / "results.parquet").to_pylist()
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _table_with_workers(out: Path) -> list[dict[str, Any]]:
    return list(pq.read_table(out / "results.parquet").to_pylist())


def test_one_worker_and_two_give_the_same_table(tmp_path: Path) -> None:
    path = write_campaign(tmp_path, TINY)
    s1, runs = _run(path, tmp_path / "one", workers=1)
    s2, _ = _run(path, tmp_path / "two", workers=2)
    assert (s1.workers, s2.workers) == (1, 2)
    one, two = _table(tmp_path / "one"), _table(tmp_path / "two")
    assert [r["run_id"] for r in one] == [r.run_id for r in runs]
    assert one == two  # every metric and the brake commands' SHA-256, bit for bit
    assert all(r["status"] == "ok" and len(r["brake_cmd_sha256"]) == 64 for r in one)
    assert len({r["brake_cmd_sha256"] for r in one}) == len(one)  # the draws differ


def test_a_separate_scheduler_and_a_worker_killed_mid_campaign(tmp_path: Path) -> None:
    body = TINY.replace("samples = 2", "samples = 4").replace("values = [3.0]", "values = [4.0]")
    path = write_campaign(tmp_path, body)
    cluster = Cluster(tmp_path, 2)
    killed: list[int] = []

    def on_row(row: dict[str, Any]) -> None:
        if not killed:  # the first row is in: both workers are busy with the next runs
            killed.append(cluster.kill_worker(1))

    try:
        summary, runs = _run(path, tmp_path / "out", scheduler=cluster.address, on_row=on_row)
    finally:
        cluster.stop()
    rows = _table(tmp_path / "out")
    assert killed and summary.workers == 2
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in runs)  # each once
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    # The run the killed worker was running went to the other worker and finished there.
    pids = {r["worker"].rsplit(":", 1)[1] for r in _table_with_workers(tmp_path / "out")}
    assert str(killed[0]) != "" and pids - {str(killed[0])}


def test_the_command_line_on_a_separate_scheduler(tmp_path: Path) -> None:
    path = write_campaign(tmp_path, TINY)
    cluster = Cluster(tmp_path, 1)
    try:
        proc = run_campaign_cli(path, tmp_path / "out", "--scheduler", cluster.address)
    finally:
        cluster.stop()
    assert proc.returncode == 0, proc.stderr
    assert "4 runs: 4 ran" in proc.stdout and "on 1 workers" in proc.stdout
    assert proc.stderr == ""  # not a terminal: no progress bar, no log lines
    assert (tmp_path / "out" / "report.html").is_file()


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupt_then_resume_completes_without_rerunning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Ctrl-C at a defined point, whatever the machine's speed: the gated controller lets the
    # first run finish (its row is stored at once) and holds the other five at their first
    # tick until the gate opens, which is after the interrupt.
    gate = tmp_path / "gate"
    gate.mkdir()
    # The plugin on a path of its own: the checkout must not go on the campaign's sys.path
    # (it would shadow the installed aebd and hil_sim).
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    shutil.copy(gated.__file__, plugins / "aebd_test_gated.py")
    monkeypatch.setenv("PYTHONPATH", str(plugins))
    body = TINY.replace("samples = 2", "samples = 3").replace(
        "seed = 11", 'seed = 11\ncontroller = "aebd_test_gated:attach"'
    )
    path = write_campaign(tmp_path, body)
    out = tmp_path / "out"
    cmd = campaign_run_cmd(path, out, "--workers", "1", "--no-report")
    monkeypatch.setenv(gated.ENV, str(gate))  # for every campaign process and its workers
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C must reach it even where this test runs in a shell's background job, which
        # starts with SIGINT ignored (POSIX), an ignoring that children inherit.
        preexec_fn=_sigint_default,
    )
    hang = time.monotonic() + 600.0  # a guard against a hang, not a speed limit
    while not list((out / "parts").glob("part-*.parquet")):
        if proc.poll() is not None:
            raise AssertionError(f"ended before the first row: {proc.communicate()}")
        if time.monotonic() > hang:
            proc.kill()
            raise AssertionError(f"no row in 600 s: {proc.communicate()}")
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=300)  # a guard against a hang, not a speed limit
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f"no exit 300 s after Ctrl-C: {proc.communicate()}") from None
    assert proc.returncode == 130, err
    assert "--resume" in err
    first = {r["run_id"]: r for r in read_rows_table(out).to_pylist()}
    assert len(first) == 1, first
    (gate / "open").touch()
    again = run_campaign_cli(path, out, "--workers", "1", "--no-report")
    assert again.returncode == 2 and "already holds campaign results" in again.stderr
    resumed = run_campaign_cli(path, out, "--workers", "1", "--no-report", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(first)} already stored" in resumed.stdout
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == 6 and len({r["run_id"] for r in rows}) == 6
    for r in rows:  # what was stored before Ctrl-C was not run again (same wall time, pid)
        if r["run_id"] in first:
            assert (r["run_wall_s"], r["worker"]) == (
                first[r["run_id"]]["run_wall_s"],
                first[r["run_id"]]["worker"],
            )


def test_errors_and_timeouts_are_rows_never_dropped(tmp_path: Path) -> None:
    body = TINY.replace("seed = 11", 'seed = 11\ncontroller = "tests.campaign.faulty:attach"')
    path = write_campaign(tmp_path, body)
    summary, runs = _run(path, tmp_path / "out", workers=1)
    rows = _table(tmp_path / "out")
    assert len(rows) == len(runs) == summary.errors
    assert all(r["status"] == "error" and "faulty_pump" in r["traceback"] for r in rows)
    slow = write_campaign(
        tmp_path, TINY.replace("seed = 11", "seed = 11\ntime_limit_s = 0.001"), "slow"
    )
    summary, runs = _run(slow, tmp_path / "slow", workers=1)
    rows = _table(tmp_path / "slow")
    assert [r["status"] for r in rows] == ["timeout"] * len(runs)


def test_no_log_lines_from_the_runs_when_not_a_terminal(tmp_path: Path) -> None:
    """The controller logs its FAULT as a warning; in a campaign that is data, not a line."""
    path = write_campaign(
        tmp_path,
        """
        scenarios = ["fault_radar_silence"]
        [[axis]]
        key = "duration_s"
        values = [4.0]
        [[criterion]]
        metric = "fault_flags_seen"
        op = ">"
        value = 0
        """,
    )
    proc = run_campaign_cli(path, tmp_path / "out", "--workers", "1", "--no-report")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    (row,) = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert row["fault_flags_seen"] > 0 and "FAULT" in row["states_seen_json"]


def test_ctrl_c_while_the_cluster_closes_is_an_interrupted_campaign(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C after the last run, while the cluster closes: every run is stored and the
    campaign says interrupted (130 on the command line), not a bare KeyboardInterrupt."""
    import hil_sim.campaign.engine as engine

    path = write_campaign(tmp_path, TINY)
    spec = load_campaign(str(path))
    runs = expand(spec)
    real_client = engine._client

    def client_whose_close_is_interrupted(*args: Any) -> Any:
        client, cluster, n = real_client(*args)
        real_close = client.close
        pressed: list[bool] = []

        def close(*a: Any, **k: Any) -> None:
            real_close(*a, **k)
            if not pressed:  # once: a finaliser closes the client again later
                pressed.append(True)
                raise KeyboardInterrupt

        monkeypatch.setattr(client, "close", close)
        return client, cluster, n

    monkeypatch.setattr(engine, "_client", client_whose_close_is_interrupted)
    out = tmp_path / "out"
    with pytest.raises(engine.CampaignInterruptedError) as err:
        engine.run_campaign(spec, runs, out, path.read_text(encoding="utf-8"), workers=1)
    assert err.value.done == err.value.total == len(runs)
    assert len(pq.read_table(out / "results.parquet").to_pylist()) == len(runs)
