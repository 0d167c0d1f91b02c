"""The HTML report in a real headless browser (Debian's chromium): it loads without errors,
every figure decodes and renders, the grid table is coloured by pass/fail."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from tests.campaign.conftest import run_campaign_cli, write_campaign

pytestmark = pytest.mark.slow

SMALL_GRID = """
    name = "small_grid"
    seed = 5
    standard = "euro_ncap_ccr"
    cells = ["CCRs 20 km/h", "CCRb 12 m -6 m/s2"]
    keep_traces = "failed"

    [[criterion]]
    name = "gap_over_2m"
    metric = "min_gap_m"
    op = ">"
    value = 2.0

    # the seed's activation: CCRs 20 km/h stops 1.37 m short, a failed run for the report
    # (with the activation gate, the default since issue 24, it stops 4.9 m short)
    [aebd.activation]
    enabled = false
"""
PASS_RGB = (0xB7, 0xE4, 0xB0)
PARTIAL_RGB = (0xFB, 0xE7, 0xA1)


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("no chromium: run bash tools/setup.sh as root (Debian package chromium)")
    return exe


def _browser(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [
            _chromium(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
            "--disable-extensions",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,  # a guard against a hang, not a speed limit
    )


def _body_marks(page: Path) -> dict[str, str]:
    dom = _browser("--virtual-time-budget=10000", "--dump-dom", page.as_uri()).stdout
    body = re.search(r"<body([^>]*)>", dom)
    assert body is not None, dom[:500]
    return dict(re.findall(r'data-([a-z]+)="([^"]*)"', body.group(1)))


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("report")
    path = write_campaign(tmp, SMALL_GRID)
    out = tmp / "out"
    proc = run_campaign_cli(path, out, "--workers", "2")
    assert proc.returncode == 3, proc.stderr  # CCRs 20 km/h stops 1.37 m short: not > 2 m
    assert len(list((out / "runs").glob("*.png"))) == 1  # the failed run's figure only
    return out / "report.html"


def test_the_page_loads_and_every_figure_renders(report: Path) -> None:
    marks = _body_marks(report)
    ok, total = (int(x) for x in marks["figures"].split("/"))
    assert total >= 5 and ok == total, marks  # trade-off-free: heat maps, histograms, 2 runs
    assert marks["errors"] == "0"
    text = report.read_text(encoding="utf-8")
    assert "Euro NCAP AEB Car-to-Car Rear" in text and "cannot cover" in text
    assert "CCRs 20 km/h" in text and "score 100.0 %" in text


def test_the_check_fails_on_a_broken_figure(report: Path, tmp_path: Path) -> None:
    broken = tmp_path / "broken.html"
    text = report.read_text(encoding="utf-8")
    broken.write_text(text.replace("base64,iVBOR", "base64,AAAAA", 1), encoding="utf-8")
    ok, total = (int(x) for x in _body_marks(broken)["figures"].split("/"))
    assert ok == total - 1


def test_a_screenshot_shows_the_coloured_table(report: Path, tmp_path: Path) -> None:
    shot = tmp_path / "shot.png"
    proc = _browser("--window-size=1280,1600", f"--screenshot={shot}", report.as_uri())
    assert shot.is_file(), proc.stderr
    px = (np.asarray(image.imread(shot))[..., :3] * 255).round().astype(int)
    assert px.shape[0] >= 1000 and px.shape[1] == 1280
    colours = {tuple(c) for c in px.reshape(-1, 3)[::7]}
    assert len(colours) > 100  # text, tables and figures, not a blank page
    for rgb in (PASS_RGB, PARTIAL_RGB):
        assert np.any(np.all(np.abs(px - np.array(rgb)) <= 2, axis=-1)), rgb


def test_a_heat_map_with_no_finite_value_is_left_out_not_a_traceback() -> None:
    """Traffic hours have no minimum gap and, without a collision, no impact speed: the
    whole 20-run traffic_highway campaign's report once ended in an IndexError here."""
    from hil_sim.campaign import figures
    from hil_sim.campaign.report import _heatmap_section

    nan = float("nan")
    assert figures.heatmap([1.0, 2.0], [3.0, 4.0], [nan, nan], "x", "y", "t") is None
    assert figures.heatmap([1.0, 2.0], [3.0, 4.0], [5.0, nan], "x", "y", "t") is not None
    rows = [
        {"status": "ok", "ego_speed_kph": 100.0, "lead_decel_mps2": d, "min_gap_m": nan}
        for d in (0.0, 0.0)
    ]
    assert _heatmap_section(rows, "") == ""
