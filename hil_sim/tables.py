"""Tables of many reports (sweep) and the side-by-side with the paper's numbers."""

from __future__ import annotations

from typing import Any

COLUMNS: tuple[tuple[str, str], ...] = (
    ("scenario", "scenario"),
    ("collision", "collision"),
    ("min_gap_m", "min gap [m]"),
    ("min_ttc_star_s", "min TTC* [s]"),
    ("first_partial_s", "partial from [s]"),
    ("first_brake_request_s", "pressure from [s]"),
    ("first_full_s", "FULL from [s]"),
    ("partial_first_pressure_s", "partial to pressure [s]"),
    ("pressure_at_full_mpa", "pressure at FULL [MPa]"),
    ("partial_pressure_share", "partial pressing share"),
    ("full_release_s", "FULL off [s]"),
    ("gap_lost_full_m", "gap lost FULL [m]"),
    ("peak_decel_mps2", "peak decel [m/s²]"),
    ("peak_jerk_mps3", "peak jerk [m/s³]"),
    ("rms_jerk_mps3", "RMS jerk [m/s³]"),
    ("pressure_rate_reversals", "dP/dt reversals"),
    ("peak_partial_pressure_rate_mpaps", "peak partial dP/dt [MPa/s]"),
    ("fault_flags_seen", "fault flags"),
    ("expectations_met", "expectations"),
)

#: The paper's figures (section 3, Fig. 11 and 12), as (label, scenario, report key, value).
PAPER: tuple[tuple[str, str, str, str], ...] = (
    (
        "partial braking starts (state PARTIAL_RECOVERY)",
        "paper_partial",
        "first_partial_s",
        "~2.5 s",
    ),
    ("first brake pressure request", "paper_partial", "first_brake_request_s", "~2.5 s"),
    (
        "partial start to first pressure [s]",
        "paper_partial",
        "partial_first_pressure_s",
        "~0 (from TTC* < TTC_brake, Fig. 11 (c))",
    ),
    ("full braking in the partial scenario", "paper_partial", "first_full_s", "none"),
    (
        "ego peak deceleration (lead: 2.55 m/s²)",
        "paper_partial",
        "peak_decel_mps2",
        "well below the lead's",
    ),
    ("peak jerk [m/s³]", "paper_partial", "peak_jerk_mps3", "below the step baseline's"),
    (
        "partial braking starts (state PARTIAL_RECOVERY)",
        "paper_full",
        "first_partial_s",
        "just after 0.5 s",
    ),
    ("first brake pressure request", "paper_full", "first_brake_request_s", "just after 0.5 s"),
    (
        "partial start to first pressure [s]",
        "paper_full",
        "partial_first_pressure_s",
        "~0 (a force, too small: 3.2)",
    ),
    (
        "brake pressure when FULL starts [MPa]",
        "paper_full",
        "pressure_at_full_mpa",
        "> 0, insufficient (3.2, Fig. 12 (c))",
    ),
    (
        "share of PARTIAL_RECOVERY commanding pressure",
        "paper_full",
        "partial_pressure_share",
        "-",
    ),
    ("full braking starts", "paper_full", "first_full_s", "~0.4 s after partial"),
    ("partial braking before full", "paper_full", "full_after_partial_s", "~0.4 s"),
    ("full braking released", "paper_full", "full_release_s", "~2.31 s"),
    ("gap lost during full braking", "paper_full", "gap_lost_full_m", "~2.4 m"),
    (
        "smallest TTC* within 1 s after full braking",
        "paper_full",
        "ttc_min_after_full_s",
        "dips, then rises (pitch)",
    ),
    ("... at [s]", "paper_full", "ttc_min_after_full_at_s", "shortly after 2.31 s"),
    ("ego peak deceleration [m/s²]", "paper_full", "peak_decel_mps2", "-"),
    ("peak jerk [m/s³]", "paper_full", "peak_jerk_mps3", "-"),
    ("collision", "paper_full", "collision", "no"),
    ("full braking after partial", "paper_full_grippy_tyre", "full_after_partial_s", "~0.4 s"),
    ("full braking released", "paper_full_grippy_tyre", "full_release_s", "~2.31 s"),
    ("gap lost during full braking", "paper_full_grippy_tyre", "gap_lost_full_m", "~2.4 m"),
    ("collision", "paper_full_grippy_tyre", "collision", "no"),
)

#: The earlier plant (no ABS, no pitch: quasi-static load transfer; tree of 2026-12-13, the
#: same controller), kept for comparison: (scenario, report key) -> value as printed then.
EARLIER_PLANT: dict[tuple[str, str], str] = {
    ("paper_partial", "first_partial_s"): "2.4",
    ("paper_partial", "first_brake_request_s"): "2.4",
    ("paper_partial", "first_full_s"): "-",
    ("paper_partial", "peak_decel_mps2"): "1.78",
    ("paper_partial", "peak_jerk_mps3"): "4.35",
    ("paper_full", "first_partial_s"): "0.54",
    ("paper_full", "first_brake_request_s"): "1.04",
    ("paper_full", "first_full_s"): "1.04",
    ("paper_full", "full_after_partial_s"): "0.5",
    ("paper_full", "full_release_s"): "3.18",
    ("paper_full", "gap_lost_full_m"): "3.25",
    ("paper_full", "ttc_min_after_full_s"): "2.5",
    ("paper_full", "ttc_min_after_full_at_s"): "3.36",
    ("paper_full", "peak_decel_mps2"): "9.58",
    ("paper_full", "peak_jerk_mps3"): "148",
    ("paper_full", "collision"): "no",
    ("paper_full_grippy_tyre", "full_after_partial_s"): "0.348",
    ("paper_full_grippy_tyre", "full_release_s"): "2.74",
    ("paper_full_grippy_tyre", "gap_lost_full_m"): "2.18",
    ("paper_full_grippy_tyre", "collision"): "no",
}

#: A scenario's ABS-off twin (same file with ``[abs] enabled = false``).
ABS_OFF_SUFFIX = "_abs_off"


def cell(value: Any, digits: int = 3) -> str:
    """A report value as a table cell: ``-`` for none, yes/no, ``digits`` significant."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 100 else f"{value:.0f}"
    return str(value)


_cell = cell


def _expect_cell(rep: dict[str, Any]) -> str:
    if rep.get("error"):
        return "ERROR"
    bad = [k for k, e in rep.get("expectations", {}).items() if not e["met"]]
    return "met" if not bad else "NOT met: " + ", ".join(bad)


def sweep_table(reports: list[dict[str, Any]], markdown: bool) -> str:
    header = [label for _, label in COLUMNS]
    rows = []
    for rep in reports:
        row = []
        for key, _ in COLUMNS:
            if key == "expectations_met":
                row.append(_expect_cell(rep))
            elif key == "fault_flags_seen":
                row.append(f"0x{rep.get(key, 0):02x}")
            else:
                row.append(_cell(rep.get(key)))
        rows.append(row)
    return _render(header, rows, markdown)


def _abs_pair(
    by_name: dict[str, dict[str, Any]], scenario: str
) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """(ABS on, ABS off) reports of a scenario: its ``*_abs_off`` twin, or the scenario
    itself where it has ABS off."""
    rep = by_name.get(scenario)
    twin = by_name.get(scenario + ABS_OFF_SUFFIX)
    on = rep if rep is not None and rep.get("abs_enabled", True) else None
    off = twin if twin is not None else (rep if on is None else None)
    return on, off


def paper_table(
    reports: list[dict[str, Any]],
    markdown: bool,
    profile_reports: list[dict[str, Any]] | None = None,
    profile: str = "paper",
) -> str:
    """The paper's figures against ours with ABS on and off and against the earlier plant;
    with ``profile_reports`` (the same scenarios under ``[algorithm] profile = profile``),
    two more columns for that configuration, side by side with the first."""
    by_name = {r["scenario"]: r for r in reports}
    other = {r["scenario"]: r for r in profile_reports or []}
    rows = []
    for label, scenario, key, paper in PAPER:
        on, off = _abs_pair(by_name, scenario)
        if on is None and off is None:
            continue
        row = [scenario, label, paper]
        pairs = [(on, off)] + ([_abs_pair(other, scenario)] if profile_reports else [])
        for a, b in pairs:
            row += [
                _cell(a.get(key)) if a is not None else "",
                _cell(b.get(key)) if b is not None else "",
            ]
        rows.append([*row, EARLIER_PLANT.get((scenario, key), "")])
    if not rows:
        return ""
    header = ["scenario", "figure", "paper", "ABS on", "ABS off"]
    if profile_reports:
        header = [
            *header[:3],
            "default, ABS on",
            "default, ABS off",
            f"{profile}, ABS on",
            f"{profile}, ABS off",
        ]
    return _render([*header, "earlier plant"], rows, markdown)


def baseline_table(pairs: list[tuple[dict[str, Any], dict[str, Any]]], markdown: bool) -> str:
    """The cubic pressure profile against the step baseline on the same scenarios."""
    rows = []
    for cubic, step in pairs:
        rows.append(
            [
                cubic["scenario"],
                _cell(cubic.get("peak_jerk_mps3")),
                _cell(step.get("peak_jerk_mps3")),
                _cell(cubic.get("rms_jerk_mps3")),
                _cell(step.get("rms_jerk_mps3")),
                _cell(cubic.get("peak_decel_mps2")),
                _cell(step.get("peak_decel_mps2")),
                _cell(cubic.get("min_gap_m")),
                _cell(step.get("min_gap_m")),
            ]
        )
    header = [
        "scenario",
        "peak jerk cubic",
        "peak jerk step",
        "RMS jerk cubic",
        "RMS jerk step",
        "peak decel cubic",
        "peak decel step",
        "min gap cubic",
        "min gap step",
    ]
    return _render(header, rows, markdown)


def _render(header: list[str], rows: list[list[str]], markdown: bool) -> str:
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [
        max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)
    ]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    return "\n".join([fmt.format(*header)] + [fmt.format(*r) for r in rows])
