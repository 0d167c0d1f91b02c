"""``[algorithm] profile = "paper"``: the paper's two scenarios command what the seed did.

The SHA-256 of every AEB_BRAKE_CMD payload of the closed loop (the report's
``brake_cmd_sha256``) is the seed's, recorded on the code before the default behaviour
changed (issue 26; ``docs/results.md``). A behaviour change of the paper profile fails here;
if intended, say so in docs/results.md and record the new value.
"""

from __future__ import annotations

import pytest

from tests.closed_loop.harness import run_in_process

PAPER = {"algorithm": {"profile": "paper"}}

#: scenario -> brake_cmd_sha256 of the seed's closed loop (paper's path on the ICD bus)
SEED_SHA256 = {
    "paper_partial": "6ff4fdb9fa152cd633d4603cf5e568e3dc9a6cf984f29ec1176ca4f23e5c46a4",
    "paper_full": "bff1161a7f57521394dc9d49581d4da39d2881488e5682fe3422a9e3a8eae755",
}

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", sorted(SEED_SHA256))
def test_the_paper_profile_commands_the_seeds_brake_commands(name: str) -> None:
    rep = run_in_process(name, PAPER).report
    assert rep["brake_cmd_sha256"] == SEED_SHA256[name], rep["state_sequence"]


def test_a_key_set_beside_the_profile_changes_the_commands() -> None:
    """The pin can fail: the same scenario with one key changed commands differently."""
    doc = {"algorithm": {"profile": "paper", "full_brake_pressure_mpa": 11.0}}
    rep = run_in_process("paper_full", doc).report
    assert rep["brake_cmd_sha256"] != SEED_SHA256["paper_full"]
