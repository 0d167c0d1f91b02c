"""Perturbed copies of a real Toyota drive (candump -L text): radar-track frames rewritten,
every other line byte for byte the log, and a JSON sidecar that says what changed.

For the phantom-braking tests of the car path (docs/tracks.md, "Consistency"): the RAV4
log's radar bus carries TRACK_A_0..15 (0x210-0x21F: LONG_DIST, LAT_DIST, REL_SPEED, VALID,
NEW_TRACK, COUNTER, CHECKSUM) and TRACK_B_0..15 (0x220-0x22F: REL_ACCEL, SCORE). A
rewritten frame keeps its COUNTER and gets a correct Toyota checksum, so it passes every
receiver check: only the lead-consistency rule can tell it from the log. Times are seconds
from the log's first line. Perturbations (each one JSON object of the sidecar):

- ``glitch``: the first TRACK_A frame of ``slot`` at or after ``t_s`` reports ``gap_m``,
  ``rel_speed_mps``, VALID 1 (its lateral distance kept); ``slot = "lead"``: the nearest
  valid report within 1 m of the axis in the first scan from ``t_s`` (the car ahead);
  ``scans`` (default 1) reports of that slot in a row, the object moving at
  ``rel_speed_mps`` from ``gap_m`` (a consistent ghost);
- ``swap``: from the scan at ``t_s`` on, for ``scans`` scans, slots ``slot`` and ``other``
  exchange their reports (each frame keeps its own COUNTER);
- ``ghost``: the first frame of ``slot`` at or after ``t_s`` reports an object at
  ``gap_m``, ``lat_m`` (left positive, as aebd's selector; the frame carries -lat_m) closing
  at ``rel_speed_mps``, VALID 1, NEW_TRACK 1;
- ``valid_toggle``: from ``t_s`` on, ``scans`` reports of ``slot``, every other one with VALID
  cleared (the first cleared);
- ``hard_brake``: from the first report of ``slot`` at or after ``t_s`` on, that object
  brakes at ``decel_mps2`` to a stop: every slot reporting it then (within 2.5 m and
  1 m/s of ``slot``) is rewritten, TRACK_A with the gap and relative speed of that motion
  against the logged ego speed (SPEED, 0xB4), TRACK_B with its relative acceleration; VALID
  0 once the gap is gone. The sidecar gives ``ttc_below_2s_s``: when TTC* of that motion
  (lead minus ego acceleration, the ego's from its speed over 0.5 s) first falls below 2 s.

``python -m tools.perturb_log IN OUT SPEC.json`` (SPEC: a JSON list of such objects) writes
OUT and OUT.json. :func:`perturb` is the same from Python (the tests use it).
"""

from __future__ import annotations

import argparse
import bisect
import hashlib
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import cantools

from aebd.codec.e2e.toyota import toyota_checksum
from aebd.physics.ttc import ttc_star
from tools.rav4_tracks import (
    ADAS_DBC,
    PT_CHANNEL,
    PT_DBC,
    RADAR_CHANNEL,
    SPEED_ID,
    TRACK_A_COUNT,
    TRACK_A_FIRST,
)

TRACK_B_FIRST: Final = 0x220
SLOTS: Final = TRACK_A_COUNT
#: a slot within these of the braking object's at the start reports the same object
SAME_GAP_M: Final = 2.5
SAME_SPEED_MPS: Final = 1.0
#: the grid of the hard-braking motion (s)
GRID_S: Final = 0.002
KINDS: Final = ("glitch", "swap", "ghost", "valid_toggle", "hard_brake")


class PerturbError(ValueError):
    """A perturbation that cannot be applied to this log (one line, for the CLI)."""


class _Line:
    __slots__ = ("channel", "data", "frame_id", "stamp", "t_s", "text")

    def __init__(self, text: str, t0: float | None) -> None:
        self.text = text
        parts = text.split()
        self.stamp = parts[0] if parts else ""
        self.channel = parts[1] if len(parts) > 1 else ""
        self.frame_id = -1
        self.data = b""
        self.t_s = math.nan
        if len(parts) >= 3 and self.stamp.startswith("(") and "#" in parts[2]:
            ident, _, hexdata = parts[2].partition("#")
            try:
                self.t_s = float(self.stamp[1:-1]) - (t0 or 0.0)
                self.frame_id = int(ident, 16)
                self.data = bytes.fromhex(hexdata)
            except ValueError:
                self.frame_id = -1

    def slot(self, first: int) -> int | None:
        if self.channel == RADAR_CHANNEL and first <= self.frame_id < first + SLOTS:
            return self.frame_id - first
        return None


def _read(path: Path) -> tuple[list[_Line], float]:
    text = path.read_text(encoding="ascii").splitlines(keepends=True)
    t0: float | None = None
    for ln in text:
        head = ln.split(maxsplit=1)[0] if ln.strip() else ""
        if head.startswith("("):
            t0 = float(head[1:-1])
            break
    if t0 is None:
        raise PerturbError(f"{path}: no candump -L frame in it")
    return [_Line(t, t0) for t in text], t0


class _Codec:
    """TRACK_A/B decode and re-encode (COUNTER kept, checksum redone)."""

    def __init__(self) -> None:
        self.adas: Any = cantools.database.load_file(str(ADAS_DBC), strict=False)
        self.pt: Any = cantools.database.load_file(str(PT_DBC), strict=False)

    def decode(self, line: _Line) -> dict[str, float]:
        values: dict[str, Any] = self.adas.decode_message(
            line.frame_id, line.data, decode_choices=False
        )
        return {k: float(v) for k, v in values.items()}

    def _mask(self, msg: Any) -> bytes:
        """The bits the DBC's signals cover (the others are kept as logged)."""
        ones = {s.name: (-1 if s.is_signed else (1 << s.length) - 1) for s in msg.signals}
        return bytes(msg.encode(ones, scaling=False, strict=False))

    def encode(self, line: _Line, values: dict[str, float]) -> str:
        msg = self.adas.get_message_by_frame_id(line.frame_id)
        new = msg.encode(values, scaling=True, strict=False)
        mask = self._mask(msg)
        data = bytearray((o & ~m) | (n & m) for o, n, m in zip(line.data, new, mask, strict=True))
        data[-1] = toyota_checksum(line.frame_id, bytes(data))
        return f"{line.stamp} {line.channel} {line.frame_id:03X}#{data.hex().upper()}\n"


def _changed(line_no: int, line: _Line, before: dict[str, float], after: str) -> dict[str, Any]:
    return {
        "line": line_no + 1,
        "t_s": round(line.t_s, 6),
        "frame_id": f"0x{line.frame_id:03X}",
        "before": line.text.split()[2],
        "after": after.split()[2],
        "logged": {k: round(v, 4) for k, v in before.items()},
    }


def _first_of(lines: Sequence[_Line], slot: int, t_s: float, first: int = TRACK_A_FIRST) -> int:
    for i, ln in enumerate(lines):
        if ln.slot(first) == slot and ln.t_s >= t_s:
            return i
    raise PerturbError(f"no report of slot {slot} at or after {t_s} s")


def _rewrite(
    codec: _Codec, lines: list[_Line], out: list[str], i: int, **values: float
) -> dict[str, Any]:
    line = lines[i]
    before = codec.decode(line)
    text = codec.encode(line, {**before, **values})
    out[i] = text
    return _changed(i, line, before, text)


#: ``slot = "lead"``: a report this near the axis (m) is in the path
IN_PATH_LAT_M: Final = 1.0


def _lead_slot(codec: _Codec, lines: Sequence[_Line], t_s: float) -> int:
    """The slot of the nearest valid in-path report in the scan period from ``t_s``."""
    best: tuple[float, int] | None = None
    for ln in lines:
        if ln.t_s >= t_s + 0.05:
            break
        s = ln.slot(TRACK_A_FIRST)
        if s is None or not ln.t_s >= t_s:
            continue
        v = codec.decode(ln)
        in_path = v["VALID"] and abs(v["LAT_DIST"]) <= IN_PATH_LAT_M
        if in_path and (best is None or v["LONG_DIST"] < best[0]):
            best = (v["LONG_DIST"], s)
    if best is None:
        raise PerturbError(f"no valid in-path report in the scan at {t_s} s")
    return best[1]


def _glitch(codec: _Codec, lines: list[_Line], out: list[str], p: dict[str, Any]) -> list[Any]:
    t_s = float(p["t_s"])
    slot = _lead_slot(codec, lines, t_s) if p["slot"] == "lead" else int(p["slot"])
    gap, rel_v = float(p["gap_m"]), float(p["rel_speed_mps"])
    idx = _reports(lines, slot, t_s, int(p.get("scans", 1)))
    t1 = lines[idx[0]].t_s
    return [
        _rewrite(
            codec,
            lines,
            out,
            i,
            LONG_DIST=gap + rel_v * (lines[i].t_s - t1),
            REL_SPEED=rel_v,
            VALID=1.0,
        )
        for i in idx
    ]


def _ghost(codec: _Codec, lines: list[_Line], out: list[str], p: dict[str, Any]) -> list[Any]:
    i = _first_of(lines, int(p["slot"]), float(p["t_s"]))
    values = {
        "LONG_DIST": float(p["gap_m"]),
        "LAT_DIST": -float(p.get("lat_m", 0.0)),
        "REL_SPEED": float(p["rel_speed_mps"]),
        "VALID": 1.0,
        "NEW_TRACK": 1.0,
    }
    return [_rewrite(codec, lines, out, i, **values)]


def _reports(lines: Sequence[_Line], slot: int, t_s: float, n: int) -> list[int]:
    idx = [i for i, ln in enumerate(lines) if ln.slot(TRACK_A_FIRST) == slot and ln.t_s >= t_s]
    if len(idx) < n:
        raise PerturbError(f"slot {slot} has {len(idx)} reports after {t_s} s, {n} wanted")
    return idx[:n]


def _valid_toggle(
    codec: _Codec, lines: list[_Line], out: list[str], p: dict[str, Any]
) -> list[Any]:
    idx = _reports(lines, int(p["slot"]), float(p["t_s"]), int(p.get("scans", 6)))
    return [_rewrite(codec, lines, out, i, VALID=0.0) for i in idx[::2]]


def _swap(codec: _Codec, lines: list[_Line], out: list[str], p: dict[str, Any]) -> list[Any]:
    n = int(p.get("scans", 1))
    a = _reports(lines, int(p["slot"]), float(p["t_s"]), n)
    b = _reports(lines, int(p["other"]), float(p["t_s"]), n)
    changed: list[Any] = []
    for ia, ib in zip(a, b, strict=True):
        va, vb = codec.decode(lines[ia]), codec.decode(lines[ib])
        keep = ("COUNTER", "CHECKSUM")
        new_a = {k: (va[k] if k in keep else vb[k]) for k in va}
        new_b = {k: (vb[k] if k in keep else va[k]) for k in vb}
        changed.append(_rewrite(codec, lines, out, ia, **new_a))
        changed.append(_rewrite(codec, lines, out, ib, **new_b))
    return changed


class _Ego:
    """The logged ego speed (SPEED, km/h) as a function of time, and its integral."""

    def __init__(self, codec: _Codec, lines: Sequence[_Line]) -> None:
        self.t: list[float] = []
        self.v: list[float] = []
        for ln in lines:
            if ln.channel == PT_CHANNEL and ln.frame_id == SPEED_ID:
                sig: dict[str, Any] = codec.pt.decode_message(
                    SPEED_ID, ln.data, decode_choices=False
                )
                self.t.append(ln.t_s)
                self.v.append(float(sig["SPEED"]) / 3.6)
        if len(self.t) < 2:
            raise PerturbError("no ego speed (SPEED, 0xB4 on can0) in the log")

    def speed(self, t_s: float) -> float:
        k = bisect.bisect_right(self.t, t_s)
        if k <= 0:
            return self.v[0]
        if k >= len(self.t):
            return self.v[-1]
        t0, t1 = self.t[k - 1], self.t[k]
        w = (t_s - t0) / (t1 - t0) if t1 > t0 else 0.0
        return self.v[k - 1] + w * (self.v[k] - self.v[k - 1])

    def accel(self, t_s: float) -> float:
        return (self.speed(t_s + 0.25) - self.speed(t_s - 0.25)) / 0.5


def _hard_brake(
    codec: _Codec, lines: list[_Line], out: list[str], p: dict[str, Any], sidecar: dict[str, Any]
) -> list[Any]:
    slot, decel = int(p["slot"]), float(p["decel_mps2"])
    if not decel > 0.0:
        raise PerturbError("hard_brake: decel_mps2 must be > 0")
    i0 = _first_of(lines, slot, float(p["t_s"]))
    ref = codec.decode(lines[i0])
    if not ref["VALID"]:
        raise PerturbError(f"hard_brake: slot {slot} reports no object at {lines[i0].t_s} s")
    t0, gap0, rel0 = lines[i0].t_s, ref["LONG_DIST"], ref["REL_SPEED"]
    # the slots reporting the same object in that scan (the same burst, within 10 ms)
    slots = {slot}
    for ln in lines:
        s = ln.slot(TRACK_A_FIRST)
        if s is not None and s != slot and abs(ln.t_s - t0) < 0.01:
            v = codec.decode(ln)
            if (
                v["VALID"]
                and abs(v["LONG_DIST"] - gap0) <= SAME_GAP_M
                and abs(v["REL_SPEED"] - rel0) <= SAME_SPEED_MPS
            ):
                slots.add(s)
    ego = _Ego(codec, lines)
    v_lead0 = ego.speed(t0) + rel0
    # the motion on a fine grid: ego position by the trapezoid rule, lead at -decel to a stop
    t_end = max(ln.t_s for ln in lines if ln.t_s == ln.t_s)
    grid: list[tuple[float, float, float, float]] = []  # t, gap, rel speed, rel accel
    t, x_rel, v_e = t0, gap0, ego.speed(t0)
    ttc2 = math.nan
    while t <= t_end + GRID_S:
        v_l = max(v_lead0 - decel * (t - t0), 0.0)
        a_l = -decel if v_l > 0.0 else 0.0
        rel_a = a_l - ego.accel(t)
        grid.append((t, x_rel, v_l - v_e, rel_a))
        if ttc2 != ttc2 and x_rel > 0.0 and ttc_star(x_rel, v_l - v_e, rel_a) < 2.0:
            ttc2 = t
        t_next = t + GRID_S
        v_e_next = ego.speed(t_next)
        v_l_next = max(v_lead0 - decel * (t_next - t0), 0.0)
        x_rel += 0.5 * ((v_l - v_e) + (v_l_next - v_e_next)) * GRID_S
        t, v_e = t_next, v_e_next
    times = [g[0] for g in grid]

    def at(t_s: float) -> tuple[float, float, float]:
        k = min(max(bisect.bisect_right(times, t_s) - 1, 0), len(grid) - 1)
        _t, gap, rel_v, rel_a = grid[k]
        return gap, rel_v, rel_a

    changed: list[Any] = []
    for i, ln in enumerate(lines):
        if not ln.t_s >= t0:
            continue
        sa, sb = ln.slot(TRACK_A_FIRST), ln.slot(TRACK_B_FIRST)
        gap, rel_v, rel_a = at(ln.t_s)
        if sa in slots:
            if gap > 0.0:
                values = {"LONG_DIST": gap, "REL_SPEED": rel_v, "VALID": 1.0, "NEW_TRACK": 0.0}
            else:
                values = {"VALID": 0.0}
            changed.append(_rewrite(codec, lines, out, i, **values))
        elif sb in slots:
            acc = float(max(min(round(rel_a), 63), -64))
            changed.append(_rewrite(codec, lines, out, i, REL_ACCEL=acc))
    sidecar.update(
        {
            "ttc_below_2s_s": None if ttc2 != ttc2 else round(ttc2, 6),
            "hard_brake_start_s": round(t0, 6),
            "hard_brake_slots": sorted(slots),
        }
    )
    return changed


def perturb(source: Path, target: Path, spec: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Write the perturbed copy ``target`` of ``source`` and its sidecar ``target.json``;
    return the sidecar. :class:`PerturbError` for a perturbation that does not apply."""
    lines, t0 = _read(source)
    out = [ln.text for ln in lines]
    codec = _Codec()
    raw = source.read_bytes()
    sidecar: dict[str, Any] = {
        "source": source.name,
        "source_sha256": hashlib.sha256(raw).hexdigest(),
        "source_t0_s": t0,
        "times": "seconds from the source's first line",
        "perturbations": [],
    }
    for p in spec:
        kind = p.get("kind")
        if kind not in KINDS:
            raise PerturbError(f"unknown perturbation kind {kind!r} (one of {', '.join(KINDS)})")
        try:
            if kind == "glitch":
                changed = _glitch(codec, lines, out, p)
            elif kind == "ghost":
                changed = _ghost(codec, lines, out, p)
            elif kind == "swap":
                changed = _swap(codec, lines, out, p)
            elif kind == "valid_toggle":
                changed = _valid_toggle(codec, lines, out, p)
            else:
                changed = _hard_brake(codec, lines, out, p, sidecar)
        except KeyError as err:
            raise PerturbError(f"{kind}: missing {err}") from None
        sidecar["perturbations"].append({**p, "frames": changed})
    sidecar["lines_changed"] = sum(1 for a, b in zip(lines, out, strict=True) if a.text != b)
    sidecar["lines"] = len(lines)
    target.write_text("".join(out), encoding="ascii")
    sidecar["target_sha256"] = hashlib.sha256(target.read_bytes()).hexdigest()
    Path(f"{target}.json").write_text(json.dumps(sidecar, indent=1) + "\n", encoding="utf-8")
    return sidecar


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.perturb_log", description=__doc__)
    parser.add_argument("source", type=Path, help="candump -L log (the RAV4 drive)")
    parser.add_argument("target", type=Path, help="the perturbed copy (and TARGET.json)")
    parser.add_argument("spec", type=Path, help="JSON list of perturbations")
    args = parser.parse_args(argv)
    try:
        spec = json.loads(args.spec.read_text(encoding="utf-8"))
        if not isinstance(spec, list):
            raise PerturbError("the spec must be a JSON list of perturbations")
        side = perturb(args.source, args.target, spec)
    except (OSError, json.JSONDecodeError, PerturbError) as err:
        print(f"perturb_log: {err}", file=sys.stderr)
        return 2
    print(f"{args.target}: {side['lines_changed']} of {side['lines']} lines changed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
