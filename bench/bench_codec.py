"""Codec speed: encode, decode and RxMonitor.on_frame per frame, median and p99 in microseconds.

Run: ``.venv/bin/python bench/bench_codec.py [--n 20000]``. Each call is timed on its own with
``perf_counter_ns`` (so the figures include ~0.1 us of timer overhead); cantools' own
decode/encode are timed the same way for comparison. Prints figures, asserts nothing.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from collections.abc import Callable

from aebd import native
from aebd.codec import (
    AebBrakeCmd,
    AebStatus,
    DriverInput,
    EgoMotion,
    Encoder,
    Message,
    Powertrain,
    RadarLead,
    RxMonitor,
    WheelSpeeds,
    decode,
    load_database,
)

SENSORS: tuple[Message, ...] = (
    RadarLead(True, 42.3, -5.5, 1.25),
    WheelSpeeds(50.1, 50.2, 49.9, 50.0),
    EgoMotion(17.5, -0.3, 0.8, 1.5),
    Powertrain(420.0, 12.5),
    DriverInput(False, True),
)


def timed_us(fn: Callable[[], object], n: int) -> list[float]:
    clock = time.perf_counter_ns
    out = []
    for _ in range(n):
        t0 = clock()
        fn()
        out.append((clock() - t0) / 1000.0)
    return out


def report(name: str, samples_us: list[float]) -> None:
    samples_us.sort()
    p99 = samples_us[int(0.99 * (len(samples_us) - 1))]
    print(
        f"{name:<34} median {statistics.median(samples_us):7.2f} us   p99 {p99:7.2f} us"
        f"   max {samples_us[-1]:8.2f} us   (n={len(samples_us)})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=20000, help="calls per figure")
    n = parser.parse_args().n
    print(native.describe())

    db = load_database()
    enc = Encoder(db)
    cmd = AebBrakeCmd(3.2, True, 1)
    status = AebStatus(1, 2.5, True, 0, 0)
    report("encode AEB_BRAKE_CMD", timed_us(lambda: enc.encode(cmd), n))
    report("encode AEB_STATUS", timed_us(lambda: enc.encode(status), n))
    radar = SENSORS[0]
    report("encode RADAR_LEAD", timed_us(lambda: enc.encode(radar), n))

    frame = enc.encode(radar)
    fid, data = frame.arbitration_id, frame.data
    report("decode RADAR_LEAD", timed_us(lambda: decode(db, fid, data), n))
    wheel = enc.encode(SENSORS[1])
    report("decode WHEEL_SPEEDS", timed_us(lambda: decode(db, wheel.arbitration_id, wheel.data), n))
    bad = bytes((data[0] ^ 0xFF,)) + data[1:]
    report("decode RADAR_LEAD bad CRC", timed_us(lambda: decode(db, fid, bad), n))

    report(
        "cantools decode RADAR_LEAD",
        timed_us(lambda: db.dbc.decode_message(fid, data, decode_choices=False), n),
    )
    values = db.dbc.decode_message(fid, data, decode_choices=False)
    report("cantools encode RADAR_LEAD", timed_us(lambda: db.dbc.encode_message(fid, values), n))

    # on_frame over a realistic stream: the sensor frames in rotation, counters advancing
    stream = [enc.encode(m) for _ in range(15) for m in SENSORS]
    mon = RxMonitor(db)
    frames = itertools.cycle(stream)
    now = [0.0]

    def one() -> None:
        f = next(frames)
        now[0] += 0.0005
        mon.on_frame(f.arbitration_id, f.data, now[0])

    report("RxMonitor.on_frame (sensor mix)", timed_us(one, n))
    report("RxMonitor.fault_flags", timed_us(lambda: mon.fault_flags(now[0]), n))
    s = mon.stats().of(RadarLead)
    print(f"  (RADAR_LEAD: {s.frames_ok} accepted, {s.counter_errors} counter errors)")

    # one 2 ms cycle's receive work: 4 sensor frames, fault flags, latest values
    enc2, mon2 = Encoder(db), RxMonitor(db)
    cycles = itertools.cycle([[enc2.encode(m) for m in SENSORS[:4]] for _ in range(15)])
    t = [0.0]

    def control_cycle_rx() -> None:
        t[0] += 0.002
        for f in next(cycles):
            mon2.on_frame(f.arbitration_id, f.data, t[0])
        mon2.fault_flags(t[0])
        mon2.latest(RadarLead)

    report("cycle: 4 x on_frame + flags", timed_us(control_cycle_rx, max(1, n // 4)))
    s = mon2.stats().of(RadarLead)
    print(f"  (RADAR_LEAD: {s.frames_ok} accepted, {s.counter_errors} counter errors)")


if __name__ == "__main__":
    main()
