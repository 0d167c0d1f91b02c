"""``aebd monitor`` as a person uses it: in tmux on a running lockstep bench, keys sent and
the screen captured. The state goes to FULL on screen during paper_full, read from the
telemetry stream and, by a second monitor, from the ICD bus itself; ``p`` pauses, ``c``
clears the events, ``q`` quits with exit 0."""

from __future__ import annotations

import pytest

from tests.telemetry.live_daemon import LiveDaemon
from tools.monitor_bench import TmuxMonitor, bus_args, have_tmux, hil_sim_run

pytest.importorskip("textual")
pytest.importorskip("foxglove")
if not have_tmux():
    pytest.skip("no tmux (tools/setup.sh installs it as root)", allow_module_level=True)


@pytest.mark.slow
def test_the_monitor_shows_full_during_paper_full_and_obeys_its_keys() -> None:
    bus = bus_args()
    daemon = LiveDaemon(*bus, clock="bus")
    monitor = TmuxMonitor(["--telemetry", daemon.url])
    on_bus = TmuxMonitor(bus)  # the same bench, the monitor reading the ICD bus itself
    sim = None
    try:
        first = monitor.wait_for(f"telemetry {daemon.url}", 60.0)
        assert first is not None, monitor.screen()
        assert monitor.wait_for("q quit", 30.0) is not None  # the footer's keys
        assert on_bus.wait_for("q quit", 30.0) is not None
        sim = hil_sim_run("paper_full", bus)
        # the state line (the screen's first) reads FULL at some point, and the events
        # panel keeps the transition
        seen_full = monitor.wait_for("-> FULL", 120.0, poll_s=0.02)
        assert seen_full is not None, monitor.screen()
        bus_full = on_bus.wait_for("state PARTIAL_RECOVERY -> FULL", 60.0, poll_s=0.02)
        assert bus_full is not None, on_bus.screen()
        assert sim.wait(300) == 0, sim.stdout.read() if sim.stdout else ""
        rates = on_bus.wait_for("AEB_STATUS", 30.0)  # rates: over a second of frames
        assert rates is not None and "RADAR_LEAD" in rates, on_bus.screen()
        done = monitor.wait_for("PARTIAL_RELEASE", 30.0)
        assert done is not None and "TTC*" in done
        monitor.keys("p")
        assert monitor.wait_for("PAUSED", 20.0) is not None
        monitor.keys("p")
        monitor.keys("c")
        cleared = monitor.wait_for("(no events yet)", 20.0)
        assert cleared is not None and "-> FULL" not in cleared
        monitor.keys("q")
        assert monitor.wait_for("MONITOR-EXIT=0", 30.0) is not None, monitor.screen()
    finally:
        monitor.close()
        on_bus.close()
        if sim is not None and sim.poll() is None:
            sim.kill()
            sim.wait()
        code = daemon.stop()
    assert code == 0, daemon.text()
