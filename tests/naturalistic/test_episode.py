"""The naturalistic format: reading, its one-line errors, folders, the synthetic generator."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from hil_sim.naturalistic.episode import COLUMNS, EpisodeError, episode_files, read_episode
from hil_sim.naturalistic.synth import KINDS, synthesize, write_episode, write_set

HEADER = ",".join(COLUMNS)


def test_written_episode_reads_back(tmp_path: Path) -> None:
    ep = synthesize("follow", seed=3, gap_noise_m=0.5)
    back = read_episode(write_episode(tmp_path / "a.csv.gz", ep))
    assert back.name == "a"
    for field in ("t_s", "gap_m", "ego_speed_mps", "ego_accel_mps2", "lead_speed_mps"):
        np.testing.assert_allclose(getattr(back, field), getattr(ep, field), atol=6e-4)
    assert back.duration_s == pytest.approx(ep.duration_s)
    # The trapezoid of the follower's speed: its mean speed times the duration, within 1 %.
    mean_kmps = float(np.mean(ep.ego_speed_mps)) / 1000.0
    assert back.distance_km == pytest.approx(mean_kmps * ep.duration_s, rel=0.01)
    assert back.distance_km > 1.5


def test_synthetic_kinds_are_plausible_and_seeded() -> None:
    for kind in KINDS:
        ep = synthesize(kind)
        assert ep.t_s.size > 100
        assert np.all(np.diff(ep.t_s) > 0)
        assert ep.gap_m.min() > 0.5, kind  # nobody crashes in the synthetic set either
        assert ep.ego_speed_mps.min() >= 0.0
    a = synthesize("follow", seed=1, gap_noise_m=0.3)
    b = synthesize("follow", seed=2, gap_noise_m=0.3)
    assert not np.array_equal(a.gap_m, b.gap_m)
    np.testing.assert_array_equal(a.gap_m, synthesize("follow", seed=1, gap_noise_m=0.3).gap_m)
    with pytest.raises(ValueError, match="unknown synthetic episode kind"):
        synthesize("crash")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty file"),
        ("t,gap\n1,2\n", "header must be exactly"),
        (f"{HEADER}\n0,5,1,0,1,0,\n", "1 samples"),
        (f"{HEADER}\n0,5,1,0,1,0,\n0.1,x,1,0,1,0,\n", "row 3: gap_m 'x' is not a number"),
        (f"{HEADER}\n0,5,1,0,1,0,\n0.1,nan,1,0,1,0,\n", "row 3: gap_m nan outside"),
        (f"{HEADER}\n0,5,1,0,1,0,\n0.1,-1,1,0,1,0,\n", "row 3: gap_m -1.0 outside"),
        (f"{HEADER}\n0,5,1,0,1,0,\n0,5,1,0,1,0,\n", "row 3: t_s does not increase"),
        (f"{HEADER}\n0,5,1,0,1,0\n", "row 2: 6 fields, expected 7"),
    ],
)
def test_bad_files_are_one_line_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(EpisodeError, match=message) as info:
        read_episode(path)
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(str(path))


def test_unreadable_gzip_is_an_episode_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv.gz"
    path.write_bytes(gzip.compress(b"t_s")[:-4])
    with pytest.raises(EpisodeError, match="cannot read"):
        read_episode(path)


def test_folders(tmp_path: Path) -> None:
    files = write_set(tmp_path, ("follow", "opening"))
    (tmp_path / "index.csv").write_text("file\n", encoding="utf-8")
    (tmp_path / "pairs" / "notes.txt").write_text("x", encoding="utf-8")
    assert episode_files(tmp_path) == sorted(files)
    assert episode_files(files[0]) == [files[0]]
    (tmp_path / "empty").mkdir()
    with pytest.raises(EpisodeError, match="no episodes"):
        episode_files(tmp_path / "empty")
    with pytest.raises(EpisodeError, match="no such file"):
        episode_files(tmp_path / "missing")
