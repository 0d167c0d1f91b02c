"""Named configurations (``[algorithm] profile = NAME``): the one table of their overrides.

A profile is a set of configuration keys with the values it gives them, applied by
:func:`aebd.config.parse_config` *under* the file: a key the file sets explicitly wins, every
other key of the profile replaces the built-in default. ``"default"`` is the built-in
defaults themselves (no overrides), so ``AebdConfig()`` is the default profile.

``"paper"`` is the seed's behaviour, kept for reproduction (issue 26): with it the paper's
two scenarios (``hil_sim`` ``paper_partial`` and ``paper_full``) command bit for bit what
they did before the default behaviour changed (``brake_cmd_sha256``,
``tests/closed_loop/test_profiles.py``). Each of its rows is a key whose default changed
since the seed, with the seed's value; a change of a default that the paper's scenarios see
adds its row here (issue 24's ``activation.enabled = false`` is one).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Final

#: profile name -> section -> key -> value (TOML values, as the file would give them)
PROFILES: Final[Mapping[str, Mapping[str, Mapping[str, object]]]] = {
    "default": {},
    "paper": {
        # The raw radar samples whatever the radar (the paper's path, docs/algorithm.md 1-9):
        # no lead-state estimator, so none of the filtered path's comfort shaping (10.4).
        "estimator": {"mode": "off"},
    },
}

DEFAULT_PROFILE: Final = "default"


def profile_names() -> tuple[str, ...]:
    return tuple(PROFILES)


def with_profile(doc: Mapping[str, object], name: str) -> dict[str, object]:
    """``doc`` with the profile's keys filled in where ``doc`` does not set them.

    Only tables are merged (a section that is not a table is left for the parser to
    report). ``name`` must be a key of :data:`PROFILES`.
    """
    out: dict[str, object] = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in doc.items()}
    for section, table in PROFILES[name].items():
        given = out.get(section)
        if given is None:
            out[section] = dict(table)
        elif isinstance(given, dict):
            for key, value in table.items():
                given.setdefault(key, value)
    return out
