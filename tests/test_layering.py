"""Import rules of docs/architecture.md, checked on the source (not by importing it).

- The control core is pure: no bus, clock, OS or logging imports.
- The shared plant physics imports nothing but math and the parameter records.
- hil_sim talks to aebd only through the bus: it never imports the controller.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _sources(package: str, root: Path = ROOT) -> list[Path]:
    return sorted((root / package).rglob("*.py"))


def _violations(
    package: str, allowed: tuple[str, ...], forbidden: tuple[str, ...], root: Path = ROOT
) -> list[str]:
    found: list[str] = []
    for path in _sources(package, root):
        for name in sorted(_imports(path)):
            top_ok = any(name == a or name.startswith(a + ".") for a in allowed)
            bad = any(name == f or name.startswith(f + ".") for f in forbidden)
            if bad or not top_ok:
                found.append(f"{path.relative_to(root)} imports {name}")
    return found


STDLIB_PURE = (
    "__future__",
    "math",
    "dataclasses",
    "enum",
    "typing",
    "collections",
    "functools",
    "itertools",
    "bisect",
    "numpy",
)


def test_core_is_pure() -> None:
    allowed = (*STDLIB_PURE, "aebd.core", "aebd.physics")
    forbidden = ("can", "time", "os", "logging", "socket", "aebd.runtime", "aebd.codec")
    assert _violations("aebd/core", allowed, forbidden) == []


def test_physics_is_plain_math() -> None:
    allowed = ("__future__", "math", "typing", "aebd.physics", "aebd.core.params")
    assert _violations("aebd/physics", allowed, ()) == []


def test_hil_sim_never_imports_the_controller() -> None:
    if not _sources("hil_sim"):
        pytest.skip("hil_sim has no sources yet")
    forbidden_in_aebd = (
        "aebd.core.machine",
        "aebd.core.recovery",
        "aebd.runtime.cycle",
        "aebd.runtime.lockstep",
        "aebd.runtime.realtime",
        "aebd.runtime.daemon",
        "aebd.replay",
    )
    found: list[str] = []
    allowed_aebd = (
        "aebd.codec",
        "aebd.physics",
        "aebd.core.params",
        "aebd.core.types",
        "aebd.logs",
        "aebd.runtime.bus",
    )
    for path in _sources("hil_sim"):
        for name in sorted(_imports(path)):
            if name == "aebd" or name.startswith("aebd."):
                ok = any(name == a or name.startswith(a + ".") for a in allowed_aebd)
                bad = any(name == f or name.startswith(f + ".") for f in forbidden_in_aebd)
                if bad or not ok:
                    found.append(f"{path.relative_to(ROOT)} imports {name}")
    assert found == []


def test_the_checker_sees_a_violation(tmp_path: Path) -> None:
    """The rule is able to fail: a core-like package that reads the clock is reported."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "bad.py").write_text(
        "import math\nfrom time import monotonic\n", encoding="utf-8"
    )
    found = _violations("pkg", ("math",), ("time",), root=tmp_path)
    assert found == ["pkg/bad.py imports time", "pkg/bad.py imports time.monotonic"]
