"""What the monitor shows, from the ICD bus's own frames and from the telemetry channels."""

from __future__ import annotations

from aebd.codec import AebBrakeCmd, AebStatus, Encoder, RadarLead, load_database
from aebd.icd import AebMode, AebState
from aebd.telemetry.monitor_model import MonitorModel
from aebd.telemetry.schemas import EVENTS_TOPIC, RATES_TOPIC

DB = load_database()


def test_the_bus_gives_state_command_lead_events_and_rates() -> None:
    enc = Encoder(DB)
    model = MonitorModel(DB)
    model.source = "bus"
    for k in range(300):  # 3 s: radar every 10 ms, status every 20 ms
        t = k * 0.01
        model.on_frame(*_raw(enc.encode(RadarLead(True, max(12.5, 30.0 - 0.1 * k), -8.0, 0.0))), t)
        if k % 2 == 0:
            state = AebState.FULL if k >= 200 else AebState.STANDBY
            model.on_frame(*_raw(enc.encode(AebStatus(int(state), 1.5, k >= 200, 0, 0))), t)
            cmd = (
                AebBrakeCmd(10.0, True, int(AebMode.FULL))
                if k >= 200
                else AebBrakeCmd(0.0, False, 0)
            )
            model.on_frame(*_raw(enc.encode(cmd)), t)
    lines = model.lines()
    assert lines["state"].startswith("FULL   mode FULL   TTC* 1.50 s") and "FCW" in lines["state"]
    assert lines["command"] == "command: 10.00 MPa (FULL)"
    assert "gap 12.5 m, rel speed -8.00 m/s" in lines["lead"]
    assert [e.split(" s  ", 1)[1] for e in model.events] == [
        "state - -> STANDBY",
        "state STANDBY -> FULL",
    ]
    rates = {name: hz for name, hz, _, _ in model.rates}
    assert abs(rates["RADAR_LEAD"] - 100.0) < 2.0 and abs(rates["AEB_STATUS"] - 50.0) < 2.0
    bad = bytearray(enc.encode(AebStatus(0, 1.0, False, 0, 0)).data)
    bad[0] ^= 0xFF  # the CRC byte no longer matches
    model.on_frame(0x210, bytes(bad), 3.0)
    assert model._errors["AEB_STATUS"] == 1


def _raw(frame: object) -> tuple[int, bytes]:
    return frame.arbitration_id, frame.data  # type: ignore[attr-defined]


def test_the_telemetry_channels_fill_events_and_rates() -> None:
    model = MonitorModel()
    model.on_telemetry(EVENTS_TOPIC, {"t_s": 1.0, "text": "state STANDBY -> FULL at ..."})
    model.on_telemetry(
        RATES_TOPIC,
        {
            "messages": [
                {"name": "RADAR_LEAD", "rate_hz": 50.0, "frames_ok": 500, "crc_errors": 1}
                | {"counter_errors": 2, "dlc_errors": 0}
            ],
            "telemetry_dropped": 3,
            "overruns": 4,
        },
    )
    lines = model.lines()
    assert "state STANDBY -> FULL" in lines["events"]
    assert "RADAR_LEAD" in lines["rates"] and "3 errors" in lines["rates"]
    assert "telemetry dropped: 3" in lines["faults"] and "overruns: 4" in lines["faults"]


def test_rates_close_on_a_silent_bus_too() -> None:
    enc = Encoder(DB)
    model = MonitorModel(DB)
    for k in range(50):  # half a second of radar at 100 Hz, then silence
        model.on_frame(*_raw(enc.encode(RadarLead(True, 20.0, 0.0, 0.0))), k * 0.01)
    model.on_idle(0.9)
    assert model.rates == []
    model.on_idle(1.25)
    assert [(n, round(hz)) for n, hz, _, _ in model.rates] == [("RADAR_LEAD", 40)]
