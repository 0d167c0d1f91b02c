"""Built-in standard test grids as data: their cells (scenario documents) and their rules.

Every number below carries its source; ``verified`` on a cell says whether all the numbers of
its scenario and its rule were found in a document's text (``docs/campaigns.md``: what was read,
where, and what was not found). Documents read (text extractions of the PDFs, in public
repositories; the PDFs' URLs and SHA-256 as those extractions give them):

* [TP] Euro NCAP, *Test Protocol - AEB Car-to-Car systems*, version 4.3.1 (February 2024,
  implementation 2023), https://cdn.euroncap.com/cars/assets/euro_ncap_aeb_c2c_test_protocol_v431_532926aad1.pdf
  (sha256 71683795...). 8.2.2.1: CCRs AEB 10-50 km/h, 8.2.2.2: CCRm AEB 30-80 km/h, both in
  5 km/h steps; 8.2.2.3: CCRb "at a fixed speed of 50km/h for both VUT and GVT with all
  combinations of -2 and -6m/s2 acceleration and 12 and 40m headway", T0 = 1 s before the GVT
  decelerates, the deceleration "reached within 1.0 second"; 4.1.1: T0 = TTC 4 s.
* [SA] Euro NCAP, *Assessment Protocol - Safety Assist - Collision Avoidance*, version 10.4.1
  (February 2024), https://cdn.euroncap.com/cars/assets/euro_ncap_assessment_protocol_sa_collision_avoidance_v1041_fafe1dd418.pdf
  (sha256 91122577...). 3.3: CCRm's GVT at 20 km/h ("an 80km/h test speed with a 20km/h GVT
  speed"); 3.3.1: CCRs and CCRb judged by Vimpact (the VUT's own speed at impact), CCRm by
  Vrel_impact; 3.3.2: colour per test point, green 1.000 / yellow 0.750 / orange 0.500 / brown
  0.250 / red 0.000, "CCRb tests are considered to be equivalent to a CCRs test with a 50km/h
  VUT test speed", the bands of that row in words (green 0 <= v < 5, yellow 5 <= v < 15, orange
  15 <= v < 30, brown 30 <= v < 40, red 40 <= v km/h), and the points per test speed. The bands
  of the other rows are a figure (no numbers in the text): here they are BeamNG's
  ``beamng_ncap`` transcription of Safety Assist v9.1 (Nov 2021) 6.1.3, NOT verified (searched
  again for a text of them, 2026-12-17, none found: docs/campaigns.md says where; another
  project's measurement of the v10.4 figures agrees for CCRs 25-50 and CCRm 30-80 km/h).
* [R152] UN Regulation No. 152 (AEBS for M1 and N1), as quoted from the Official Journal text
  (OJ L 2024/2497, consolidated up to Supplement 3 to the 02 series,
  https://eur-lex.europa.eu/eli/reg/2024/2497/oj/eng) and as an OCR of the original version
  (E/ECE/TRANS/505/Rev.3/Add.151, R152e.pdf): the 5.2.1.4 table is in both and agrees; the
  other paragraphs are in the quotation (the OCR's summary agrees with them). 5.2.1.1: the
  collision warning "shall be triggered at the latest 0.8 seconds before the start of emergency
  braking"; 5.2.1.2: emergency braking demand at least 5.0 m/s2; 5.2.1.4: the table "Maximum
  relative Impact Speed (km/h) for M1 vehicles", stationary and moving target, maximum mass /
  mass in running order; its footnote: between two listed relative speeds the next higher one's
  value applies; 6.5: the moving target at 20 km/h.

Simulation start: both documents start the judged window at TTC 4 s; a real test approaches from
far away. The runs here start at ``START_TTC_S`` (7 s: before the controller's 6 s warning
threshold) and last ``START_TTC_S + 3 s`` (long enough to stop): a project choice.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

START_TTC_S = 7.0
TAIL_S = 3.0
KPH = 1.0 / 3.6

#: [SA] 3.3.2: the colour's share of a test point's points.
NCAP_COLOUR_SCORE = {"green": 1.0, "yellow": 0.75, "orange": 0.5, "brown": 0.25, "red": 0.0}
Bands = tuple[tuple[float, str], ...]  # (impact speed km/h below which, colour), best first
#: [SA] 3.3.2, the 50 km/h CCRs row in the text (also CCRb's): verified.
_CCRS_50_BANDS: Bands = ((5.0, "green"), (15.0, "yellow"), (30.0, "orange"), (40.0, "brown"))
#: The other rows: beamng_ncap's transcription of Safety Assist v9.1 6.1.3. NOT verified.
_CCRS_BANDS: dict[int, Bands] = {
    10: ((1.0, "green"),),
    15: ((1.0, "green"),),
    20: ((1.0, "green"),),
    25: ((5.0, "green"), (15.0, "orange")),
    30: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange")),
    35: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange")),
    40: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange"), (35.0, "brown")),
    45: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange"), (35.0, "brown")),
    50: _CCRS_50_BANDS,
}
_CCRM_BANDS: dict[int, Bands] = {
    30: ((5.0, "green"),),
    35: ((5.0, "green"),),
    40: ((5.0, "green"), (15.0, "orange")),
    45: ((5.0, "green"), (15.0, "orange")),
    50: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange")),
    55: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange")),
    60: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange"), (35.0, "brown")),
    65: ((5.0, "green"), (15.0, "yellow"), (25.0, "orange"), (35.0, "brown")),
    70: ((5.0, "green"), (15.0, "yellow"), (30.0, "orange"), (40.0, "brown")),
    75: ((5.0, "green"), (15.0, "yellow"), (30.0, "orange"), (45.0, "brown")),
    80: ((5.0, "green"), (20.0, "yellow"), (35.0, "orange"), (50.0, "brown")),
}
#: [SA] 3.3.2, points per test speed (AEB): CCRs, CCRm; CCRb 4 x 1; each scenario 1.0 point.
_CCRS_POINTS = {10: 1.0, 15: 2.0, 20: 2.0, 25: 2.0, 30: 2.0, 35: 2.0, 40: 1.0, 45: 1.0, 50: 1.0}
_CCRM_POINTS = {v: (1.0 if v <= 60 else 2.0) for v in range(30, 81, 5)}
_CCRB_POINTS = 1.0
_NCAP_SCENARIO_POINTS = {"CCRs": 1.0, "CCRm": 1.0, "CCRb": 1.0}
_CCRM_TARGET_KPH = 20.0  # [SA] 3.3
_CCRB_SPEED_KPH = 50.0  # [TP] 8.2.2.3
_CCRB_HEADWAYS_M = (12.0, 40.0)
_CCRB_DECELS_MPS2 = (-2.0, -6.0)
_CCRB_DECEL_START_S = 1.0  # [TP] 8.2.2.3: T0 is 1 s before the GVT decelerates
_CCRB_JERK_MPS3 = 12.0  # project choice: -6 m/s2 reached in 0.5 s ([TP]: within 1.0 s)
_NCAP_REF = "Euro NCAP SA Collision Avoidance v10.4.1 3.3.2"
_NCAP_UNVERIFIED = "beamng_ncap's reading of SA v9.1 6.1.3; NOT verified"

#: [R152] 5.2.1.4, M1: relative speed km/h -> maximum relative impact speed km/h,
#: (stationary: maximum mass, mass in running order), moving target (both masses).
_R152_M1_TABLE: dict[int, tuple[float, float, float | None]] = {
    10: (0.0, 0.0, 0.0),
    15: (0.0, 0.0, 0.0),
    20: (0.0, 0.0, 0.0),
    25: (0.0, 0.0, 0.0),
    30: (0.0, 0.0, 0.0),
    35: (0.0, 0.0, 0.0),
    40: (0.0, 0.0, 0.0),
    42: (10.0, 0.0, None),
    45: (15.0, 15.0, None),
    50: (25.0, 25.0, None),
    55: (30.0, 30.0, None),
    60: (35.0, 35.0, None),
}
_R152_STATIONARY_KPH = (20, 42, 45, 50, 55, 60)
_R152_MOVING_EGO_KPH = (30, 35, 40, 45, 50, 55, 60)
_R152_TARGET_KPH = 20.0  # [R152] 6.5
_R152_WARNING_S = 0.8  # [R152] 5.2.1.1
_R152_REF = "UN R152 5.2.1.1 / 5.2.1.4"


@dataclass(frozen=True, slots=True)
class Verdict:
    score: float  # 0..1
    passed: bool
    rule: str  # the rule, in words, for the report's table, with its source or "NOT verified"


@dataclass(frozen=True, slots=True)
class Cell:
    grid: str  # e.g. "CCRs"
    label: str  # e.g. "CCRs 50 km/h"
    doc: dict[str, Any]  # the scenario document
    judge: Callable[[dict[str, Any]], Verdict] = field(compare=False)
    x: float = 0.0  # for the report's table (e.g. VUT speed)
    y: float = 0.0
    points: float = 1.0  # the protocol's points for this test point
    verified: bool = False  # every number of the cell and its rule found in a document


@dataclass(frozen=True, slots=True)
class Standard:
    name: str
    title: str
    source: str
    cells: tuple[Cell, ...]
    not_covered: tuple[str, ...]
    grid_points: dict[str, float] | None = None  # each grid's weight in the total score

    @property
    def verified(self) -> bool:
        return all(c.verified for c in self.cells)

    def score(self, rows: Iterable[dict[str, Any]]) -> tuple[float, dict[str, float]]:
        """(total, per grid): each grid's points-weighted mean of its cells' scores, the total
        weighted by ``grid_points`` (Euro NCAP SA 3.3.2), or by the cells' points without."""
        points = {c.label: c.points for c in self.cells}
        num: dict[str, float] = {}
        den: dict[str, float] = {}
        for r in rows:
            g, w = str(r["grid"]), points.get(str(r["cell"]), 1.0)
            num[g] = num.get(g, 0.0) + w * float(r.get("score") or 0.0)
            den[g] = den.get(g, 0.0) + w
        per_grid = {g: num[g] / den[g] for g in num if den[g] > 0}
        weight = self.grid_points or den
        total_w = sum(weight.get(g, 0.0) for g in per_grid)
        total = sum(weight.get(g, 0.0) * s for g, s in per_grid.items())
        return (total / total_w if total_w else 0.0), per_grid


def _ccr_doc(
    label: str,
    ego_kph: float,
    lead_kph: float,
    gap_m: float | None = None,
    brake: tuple[float, float] | None = None,
) -> dict[str, Any]:
    closing = (ego_kph - lead_kph) * KPH
    if gap_m is None:
        gap_m = round(closing * START_TTC_S, 3)
        duration = START_TTC_S + TAIL_S
    else:
        duration = 8.0
    doc: dict[str, Any] = {
        "name": label.replace(" ", "_").replace("/", "_"),
        "description": label,
        "duration_s": duration,
        "ego": {"speed_kph": float(ego_kph)},
        "lead": {"speed_kph": float(lead_kph), "gap_m": gap_m},
    }
    if brake is not None:
        start_s, accel = brake
        doc["lead"]["jerk_mps3"] = _CCRB_JERK_MPS3
        doc["lead"]["segments"] = [{"start_s": start_s, "accel_mps2": accel}]
        doc["duration_s"] = round(start_s + lead_kph * KPH / -accel + TAIL_S, 3)
    return doc


def _bands_judge(bands: Bands, metric: str, source: str) -> Callable[[dict[str, Any]], Verdict]:
    """Euro NCAP colour of one test point from ``metric`` (km/h); red at or above the last."""
    text = ", ".join(f"<{t:g} {c}" for t, c in bands)
    name = "Vimpact" if metric == "impact_vut_speed_kph" else "Vrel_impact"
    rule = f"colour by {name} [km/h] {text}, else red ({source})"

    def judge(row: dict[str, Any]) -> Verdict:
        value = row.get(metric, row.get("impact_speed_kph"))
        impact = float(value or 0.0)
        colour = next((c for t, c in bands if impact < t), "red")
        score = NCAP_COLOUR_SCORE[colour]
        return Verdict(score, score >= 1.0, rule)

    return judge


def euro_ncap_ccr() -> Standard:
    cells: list[Cell] = []
    for v, bands in _CCRS_BANDS.items():
        label = f"CCRs {v} km/h"
        ok = bands is _CCRS_50_BANDS
        judge = _bands_judge(bands, "impact_vut_speed_kph", _NCAP_REF if ok else _NCAP_UNVERIFIED)
        doc = _ccr_doc(label, v, 0.0)
        cells.append(Cell("CCRs", label, doc, judge, v, 0, _CCRS_POINTS[v], ok))
    for v, bands in _CCRM_BANDS.items():
        label = f"CCRm {v} km/h"
        judge = _bands_judge(bands, "impact_speed_kph", _NCAP_UNVERIFIED)
        doc = _ccr_doc(label, v, _CCRM_TARGET_KPH)
        cells.append(Cell("CCRm", label, doc, judge, v, _CCRM_TARGET_KPH, _CCRM_POINTS[v]))
    ccrb = _bands_judge(_CCRS_50_BANDS, "impact_vut_speed_kph", _NCAP_REF + ", as CCRs 50 km/h")
    for gap in _CCRB_HEADWAYS_M:
        for decel in _CCRB_DECELS_MPS2:
            label = f"CCRb {gap:g} m {decel:g} m/s2"
            speed = _CCRB_SPEED_KPH
            doc = _ccr_doc(label, speed, speed, gap, brake=(_CCRB_DECEL_START_S, decel))
            cells.append(Cell("CCRb", label, doc, ccrb, gap, decel, _CCRB_POINTS, True))
    return Standard(
        name="euro_ncap_ccr",
        title="Euro NCAP AEB Car-to-Car Rear (CCRs, CCRm, CCRb)",
        source=(
            "Euro NCAP Test Protocol - AEB Car-to-Car systems v4.3.1 (Feb 2024) 8.2.2; "
            "Assessment Protocol - Safety Assist - Collision Avoidance v10.4.1 (Feb 2024) 3.3. "
            "The colour bands other than CCRs 50 km/h and CCRb are a figure in the protocol, "
            "here as beamng_ncap transcribes Safety Assist v9.1: NOT verified"
        ),
        cells=tuple(cells),
        not_covered=(
            "lateral overlap (-75 %, -50 %, +50 %, +75 %): a longitudinal model has 100 % only; "
            "the protocol double-counts 100 % among five overlaps, here it is the only one",
            "the FCW tests (CCRs 55-80 km/h with the driver braking after the warning) and the "
            "driver's reaction to the warning (human factors)",
            "the manufacturer's grid prediction, the verification tests, their correction factor "
            "and the 2 km/h impact-speed tolerance",
            "CCFtap, CCCscp and head-on scenarios, pedestrians, cyclists, motorcyclists",
            "the target's realism (radar cross-section of the soft target), lighting, weather",
        ),
        grid_points=dict(_NCAP_SCENARIO_POINTS),
    )


def r152_max_impact_kph(rel_kph: float, moving: bool) -> float | None:
    """[R152] 5.2.1.4 for M1, the stricter of the two masses; between listed relative speeds
    the next higher one's value; None where the table has no value (no requirement)."""
    for v, (laden, running, mov) in _R152_M1_TABLE.items():
        if rel_kph <= v + 1e-9:
            return mov if moving else min(laden, running)
    return None


def _r152_judge(max_impact_kph: float) -> Callable[[dict[str, Any]], Verdict]:
    rule = (
        f"impact <= {max_impact_kph:g} km/h and warning >= {_R152_WARNING_S:g} s before "
        f"emergency braking ({_R152_REF})"
    )

    def judge(row: dict[str, Any]) -> Verdict:
        impact = float(row.get("impact_speed_kph") or 0.0)
        lead = row.get("warning_lead_s")
        warned = lead is not None and float(lead) >= _R152_WARNING_S
        ok = impact <= max_impact_kph + 1e-9 and warned
        return Verdict(1.0 if ok else 0.0, ok, rule)

    return judge


def _r152_cell(grid: str, ego_kph: int, lead_kph: float) -> Cell:
    label = f"R152 {grid} {ego_kph} km/h"
    limit = r152_max_impact_kph(ego_kph - lead_kph, moving=lead_kph > 0)
    if limit is None:  # pragma: no cover - every cell here is a speed the table lists
        raise ValueError(f"{label}: no maximum impact speed in R152's table")
    doc = _ccr_doc(label, ego_kph, lead_kph)
    return Cell(grid, label, doc, _r152_judge(limit), ego_kph, lead_kph, 1.0, True)


def un_r152() -> Standard:
    cells = [_r152_cell("stationary", v, 0.0) for v in _R152_STATIONARY_KPH]
    cells += [_r152_cell("moving", v, _R152_TARGET_KPH) for v in _R152_MOVING_EGO_KPH]
    return Standard(
        name="un_r152",
        title="UN R152 AEBS, M1 car-to-car (stationary and moving target)",
        source=(
            "UN Regulation No. 152 (AEBS for M1/N1) 5.2.1.1 (warning at the latest 0.8 s "
            "before emergency braking), 5.2.1.4 (maximum relative impact speeds, M1; the "
            "stricter of the two mass columns), 6.5 (target at 20 km/h); checked against the "
            "Official Journal text (OJ L 2024/2497) as quoted, and an OCR of the original "
            "version: see docs/campaigns.md"
        ),
        cells=tuple(cells),
        not_covered=(
            "the warning's modes (acoustic, haptic, optical) and the driver's reaction",
            "the pedestrian and bicycle scenarios, N1 vehicles' own table",
            "the two mass conditions: one vehicle, judged by the stricter column",
            "false-reaction tests (robustness against objects that are not a target)",
            "the test-run repetition and tolerance rules of the test procedure",
        ),
    )


STANDARDS: dict[str, Callable[[], Standard]] = {"euro_ncap_ccr": euro_ncap_ccr, "un_r152": un_r152}
