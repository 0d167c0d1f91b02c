"""One-page Markdown summary of the main job: the paper's two scenarios in both
configurations, against the paper's numbers, and where each number comes from.

    python -m tools.paper_summary OUT_DIR > OUT_DIR/summary.md

reads ``OUT_DIR/{paper_partial,paper_full}.json`` (the default configuration) and
``OUT_DIR/paper/{paper_partial,paper_full}.json`` (``[algorithm] profile = "paper"``, the
seed's behaviour), the reports ``hil_sim closed-loop`` writes (tools/main-job.sh).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from hil_sim.tables import PAPER, cell

SCENARIOS = ("paper_partial", "paper_full")
#: the paper's own statements the table's "paper" column summarises
SOURCES = {
    "paper_partial": "section 3.1 and Fig. 11 of the paper (partial braking only)",
    "paper_full": "section 3.2 and Fig. 12 of the paper (partial, then full braking)",
}
#: issue 26's acceptance on the default configuration: (scenario, key, test, text)
ACCEPTANCE: tuple[tuple[str, str, str, str], ...] = (
    ("paper_full", "partial_first_pressure_s", "<= 0.1", "pressure within 0.1 s of partial"),
    ("paper_full", "first_full_s", "<= seed", "FULL no later than the seed's"),
    ("paper_full", "collision", "== False", "no collision"),
    ("paper_full", "full_release_s", "~ 2.31 +- 0.5", "FULL released near the paper's"),
    ("paper_full", "gap_lost_full_m", "~ 2.4 +- 1.0", "gap lost near the paper's"),
    ("paper_partial", "peak_jerk_mps3", "<= 2.5", "peak jerk (10 Hz low-pass)"),
    ("paper_partial", "first_full_s", "is None", "no FULL"),
    ("paper_partial", "first_partial_s", "~ 2.5 +- 0.2", "partial braking near the paper's"),
)


def _cell(value: Any) -> str:
    return cell(value, 4)


def _met(value: Any, test: str, seed: Any = None) -> bool:
    """Whether ``value`` passes ``test``; ``"<= seed"`` compares with ``seed``, the same
    key of the ``profile = "paper"`` run (not met where that run is missing)."""
    if test == "<= seed":
        return value is not None and seed is not None and float(value) <= float(seed) + 1e-9
    if test == "is None":
        return value is None
    if test == "== False":
        return value is False
    if value is None:
        return False
    if test.startswith("<="):
        return float(value) <= float(test[2:]) + 1e-9
    centre, tol = (float(x) for x in test[1:].split("+-"))
    return abs(float(value) - centre) <= tol + 1e-9


def _load(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def summary(out: Path) -> str:
    default = {s: _load(out / f"{s}.json") for s in SCENARIOS}
    seed = {s: _load(out / "paper" / f"{s}.json") for s in SCENARIOS}
    lines = [
        "# The paper's scenarios: default configuration and the seed's (`profile = \"paper\"`)",
        "",
        "Made by `bash tools/main-job.sh` (`python -m tools.paper_summary OUT`). Every figure",
        "of the two right-hand columns is a key of a JSON report `hil_sim closed-loop` wrote",
        f"(`{out}/SCENARIO.json`: default; `{out}/paper/SCENARIO.json`: `[algorithm] profile =",
        '"paper"`, the seed\'s behaviour), named in the column "report key"; how each is',
        "computed is in `hil_sim/report.py`'s docstring. The paper's column summarises the",
        "paper's text and figures (" + "; ".join(f"{k}: {v}" for k, v in SOURCES.items()) + ").",
        "",
        "| scenario | figure | paper | default | profile paper | report key |",
        "|---|---|---|---|---|---|",
    ]
    for label, scenario, key, paper in PAPER:
        if scenario not in SCENARIOS:
            continue
        a, b = default.get(scenario), seed.get(scenario)
        lines.append(
            f"| {scenario} | {label} | {paper} | {_cell(a.get(key)) if a else 'not run'} | "
            f"{_cell(b.get(key)) if b else 'not run'} | `{key}` |"
        )
    lines += [
        "",
        "## Issue 26's acceptance (default configuration)",
        "",
        "| scenario | criterion | report key | value | met |",
        "|---|---|---|---|---|",
    ]
    for scenario, key, test, text in ACCEPTANCE:
        rep, seed_rep = default.get(scenario), seed.get(scenario)
        value = rep.get(key) if rep else None
        seed_value = seed_rep.get(key) if seed_rep else None
        ok = rep is not None and _met(value, test, seed_value)
        shown = test.replace("seed", f"the seed's {_cell(seed_value)}")
        verdict = "yes" if ok else "NO"
        lines.append(f"| {scenario} | {text} ({shown}) | `{key}` | {_cell(value)} | {verdict} |")
    lines += ["", "## Brake commands (SHA-256 of every AEB_BRAKE_CMD payload)", ""]
    for s in SCENARIOS:
        a, b = default.get(s), seed.get(s)
        lines.append(
            f"- {s}: default `{(a or {}).get('brake_cmd_sha256', '-')}`, "
            f"paper `{(b or {}).get('brake_cmd_sha256', '-')}`"
        )
    lines += [
        "",
        "The seed's values are pinned in `tests/closed_loop/test_profiles.py`.",
        "",
        "## Figures",
        "",
    ]
    for s in SCENARIOS:
        lines.append(f"- {s}: default `{out}/{s}.png`, paper profile `{out}/paper/{s}.png`")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m tools.paper_summary OUT_DIR", file=sys.stderr)
        return 2
    out = Path(argv[0])
    if not (out / "paper_full.json").is_file() and not (out / "paper_partial.json").is_file():
        print(f"paper_summary: no reports in {out} (run tools/main-job.sh)", file=sys.stderr)
        return 2
    sys.stdout.write(summary(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
