"""The optional mypyc build (aebd.native): the guard against stale builds, the source-only
finder, and the explicit ``__init__`` of the hot dataclasses matching their fields."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import aebd.codec.crc
import aebd.core.machine
from aebd import native

REPO = Path(__file__).resolve().parents[1]


def _compiled_build_present() -> bool:
    return native.mode()[0] == "compiled"


def _modes(env: dict[str, str]) -> str:
    code = "import aebd.native as n, aebd.codec.crc as c; print(n.mode()[0], c.COMPILED)"
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    return out.stdout.strip()


def test_aebd_pure_forces_the_sources() -> None:
    assert _modes({"AEBD_PURE": "1"}) == "pure False"


def test_the_mode_says_what_was_loaded() -> None:
    # whatever the build state, native.mode() and what was really imported agree
    compiled = native.mode()[0] == "compiled"
    assert aebd.codec.crc.COMPILED is compiled
    assert native.is_compiled(aebd.core.machine) is compiled


@pytest.mark.skipif(not _compiled_build_present(), reason="no compiled build here")
def test_a_matching_build_is_used() -> None:
    assert _modes({"AEBD_PURE": "0"}) == "compiled True"
    assert native.stale_reason() is None


@pytest.mark.skipif(not _compiled_build_present(), reason="no compiled build here")
def test_a_changed_source_makes_the_build_stale(tmp_path: Path) -> None:
    record = json.loads(native.BUILD_INFO.read_text(encoding="utf-8"))
    record["sources"]["aebd.core.machine"] = "0" * 64  # as if machine.py had been edited
    edited = tmp_path / "native_build.json"
    edited.write_text(json.dumps(record))
    reason = native.stale_reason(edited)
    assert reason is not None and "aebd/core/machine.py changed" in reason
    assert "no readable build record" in (native.stale_reason(tmp_path / "missing.json") or "")


def test_source_only_finder_skips_extension_modules(tmp_path: Path) -> None:
    pkg = tmp_path / "fakepkg_native"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "mod.py").write_text("WHERE = 'source'\n")
    suffix = next(s for s in __import__("importlib.machinery").machinery.EXTENSION_SUFFIXES)
    (pkg / f"mod{suffix}").write_bytes(b"not an ELF file")  # a stale/broken extension
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "from aebd.native import SourceOnly;"
        "use = sys.argv[2] == 'finder';"
        "use and sys.meta_path.insert(0, SourceOnly('fakepkg_native'));"
        "import fakepkg_native.mod as m; print(m.WHERE)"
    )
    run = [sys.executable, "-c", code, str(tmp_path)]
    with_finder = subprocess.run([*run, "finder"], capture_output=True, text=True, cwd=REPO)
    assert with_finder.stdout.strip() == "source", with_finder.stderr
    without = subprocess.run([*run, "plain"], capture_output=True, text=True, cwd=REPO)
    assert without.returncode != 0 and "ImportError" in without.stderr


def _explicit_init_classes() -> list[tuple[str, ast.ClassDef]]:
    found = []
    for module in native.MODULES:
        tree = ast.parse(native.source_path(module).read_text(encoding="utf-8"))
        for node in tree.body:
            if isinstance(node, ast.ClassDef) and any(
                isinstance(d, ast.Call)
                and any(
                    k.arg == "init" and isinstance(k.value, ast.Constant) and not k.value.value
                    for k in d.keywords
                )
                for d in node.decorator_list
            ):
                found.append((f"{module}.{node.name}", node))
    return found


def test_there_are_explicit_inits_to_check() -> None:
    names = {n for n, _ in _explicit_init_classes()}
    assert {"aebd.core.types.Inputs", "aebd.codec.messages.RadarLead"} <= names


@pytest.mark.parametrize("name,node", _explicit_init_classes(), ids=lambda v: str(v)[:60])
def test_explicit_init_sets_every_field_in_order(name: str, node: ast.ClassDef) -> None:
    """A dataclass with ``init=False`` spells its ``__init__`` out (for mypyc): it must take
    the fields in order, with the same defaults, and set each from its own argument."""
    fields = [
        (s.target.id, ast.dump(s.value) if s.value is not None else None)
        for s in node.body
        if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)
    ]
    init = next(s for s in node.body if isinstance(s, ast.FunctionDef) and s.name == "__init__")
    args = [a.arg for a in init.args.args[1:]]
    defaults = [None] * (len(args) - len(init.args.defaults)) + [
        ast.dump(d) for d in init.args.defaults
    ]
    assert list(zip(args, defaults, strict=True)) == fields, name
    sets = [
        (c.args[1].value, c.args[2].id)
        for s in init.body
        if isinstance(s, ast.Expr)
        and isinstance(c := s.value, ast.Call)
        and ast.unparse(c.func) == "object.__setattr__"
        and isinstance(c.args[1], ast.Constant)
        and isinstance(c.args[2], ast.Name)
    ]
    assert sets == [(f, f) for f, _ in fields], name
