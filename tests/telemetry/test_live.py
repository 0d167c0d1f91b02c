"""``aebd run --telemetry``: a client receives the cycle channel at 50 Hz (counted over the
stream's own timestamps), and a client killed mid-stream changes nothing for the daemon."""

from __future__ import annotations

import pytest

from aebd.telemetry.schemas import CYCLE_TOPIC, RATES_TOPIC
from tests.telemetry.live_daemon import LiveDaemon, client_process

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

WINDOW_NS = 10_000_000_000


@pytest.mark.slow
def test_a_client_gets_the_cycle_channel_at_50_hz_and_a_killed_one_changes_nothing() -> None:
    from aebd.telemetry.client import TelemetryClient

    daemon = LiveDaemon()
    try:
        assert daemon.url.startswith("ws://127.0.0.1:")
        # a client in another process, killed (SIGKILL: no close handshake) mid-stream
        victim = client_process(daemon.url, CYCLE_TOPIC)
        assert victim.stdout is not None and victim.stdout.readline() == b"reading\n"
        victim.kill()
        victim.wait()
        client = TelemetryClient(daemon.url, [CYCLE_TOPIC, RATES_TOPIC])
        cycle_times: list[int] = []
        rates: list[dict[str, int]] = []
        for topic, log_time, msg in client.messages(timeout_s=10.0):
            if topic == RATES_TOPIC:
                rates.append(msg)
                continue
            cycle_times.append(log_time)
            assert msg["state"] == "FAULT"  # no sensors on this bus: stale inputs
            if log_time - cycle_times[0] >= WINDOW_NS:
                break
        client.close()
        assert client.server_info["capabilities"] == []  # no publishing, parameters, services
        in_window = [t for t in cycle_times if t - cycle_times[0] < WINDOW_NS]
        assert 475 <= len(in_window) <= 525, len(in_window)  # 50 Hz +- 5 %
        assert len(rates) >= 9
        assert all(r["telemetry_dropped"] == 0 for r in rates)
        assert rates[-1]["cycles"] > rates[0]["cycles"]
        print(
            f"cycle channel: {len(in_window)} messages in 10 s of stream time; overruns "
            f"{rates[0]['overruns']} -> {rates[-1]['overruns']} over the window"
        )
        assert daemon.proc.poll() is None
    finally:
        code = daemon.stop()
    assert code == 0, daemon.text()
    assert "Traceback" not in daemon.text()
    assert "aebd stopped" in daemon.text()
