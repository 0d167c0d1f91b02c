"""Import rules of docs/architecture.md, checked twice: on the source (every import statement)
and at run time (what importing a module actually loads, lazily imported modules included).

- The bus contract (aebd.icd) and the shared physics import nothing but the standard library.
- The control core is pure: no bus, clock, OS, logging or codec imports.
- The codec, the logs and the configuration sit below the runtime and never load the
  controller's runtime; the configuration may use the core's parameter records.
- hil_sim talks to aebd only through the bus: it never imports the controller, neither in
  its source nor at run time.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    package = (
        ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
        if path.is_relative_to(ROOT)
        else ""
    )
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level > 0 and package:
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
            module = f"{base}.{node.module}" if node.module else base
            names.add(module)
    return names


def _sources(package: str, root: Path = ROOT) -> list[Path]:
    target = root / package
    return (
        [target.with_suffix(".py")]
        if target.with_suffix(".py").is_file()
        else sorted(target.rglob("*.py"))
    )


def _matches(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _violations(
    package: str, allowed: tuple[str, ...], forbidden: tuple[str, ...], root: Path = ROOT
) -> list[str]:
    found: list[str] = []
    for path in _sources(package, root):
        for name in sorted(_imports(path)):
            if _matches(name, forbidden) or not _matches(name, allowed):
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
)
#: The standard library a codec, a log module or the configuration may use.
STDLIB_EDGE = (
    *STDLIB_PURE,
    "sys",
    "pathlib",
    "tomllib",
    "gzip",
    "logging",
    "threading",
    "time",
    "re",
    "io",
    "os",
    "contextlib",
    "enum",
    "importlib",
    "heapq",
    "selectors",
    "gc",  # aebd.logs.reader: a malformed MF4's half-made reader goes under a quiet hook
)
#: What only the controller's side may load: hil_sim never, at any time.
CONTROLLER = (
    "aebd.core",
    "aebd.config",
    "aebd.runtime.cycle",
    "aebd.runtime.inputs",
    "aebd.runtime.outputs",
    "aebd.runtime.bus_clock",
    "aebd.runtime.monotonic",
    "aebd.runtime.trigger",
    "aebd.runtime.daemon",
    "aebd.replay",
    "aebd.cli",
)
#: What hil_sim may import of aebd: the contract, the codec, the vehicle profiles, the shared
#: physics, the logs, bus opening and real-time pacing, the telemetry channels' schemas,
#: their file and server sinks and the stream's client.
HIL_SIM_MAY_USE = (
    "aebd.telemetry.schemas",
    "aebd.telemetry.extra",
    "aebd.telemetry.sinks",
    "aebd.telemetry.client",
    "aebd.icd",
    "aebd.codec",
    "aebd.vehicles",
    "aebd.physics",
    "aebd.logs",
    "aebd.runtime.bus",
    "aebd.runtime.pacing",
)


def test_the_contract_is_plain_data() -> None:
    assert _violations("aebd/icd", ("__future__", "enum", "typing"), ()) == []


def test_physics_is_plain_math() -> None:
    allowed = ("__future__", "math", "typing", "dataclasses", "aebd.physics")
    assert _violations("aebd/physics", allowed, ()) == []


def test_core_is_pure() -> None:
    allowed = (*STDLIB_PURE, "aebd.core", "aebd.physics", "aebd.icd")
    forbidden = ("can", "time", "os", "logging", "socket", "aebd.runtime", "aebd.codec")
    assert _violations("aebd/core", allowed, forbidden) == []


@pytest.mark.parametrize(
    ("package", "allowed"),
    [
        (
            "aebd/codec",
            (*STDLIB_EDGE, "cantools", "anycrc", "aebd", "aebd.codec", "aebd.icd", "aebd.physics"),
        ),
        ("aebd/logs", (*STDLIB_EDGE, "can", "aebd.logs", "aebd.icd", "aebd.physics.numeric")),
        (
            "aebd/vehicles",
            (*STDLIB_EDGE, "cantools", "aebd.codec", "aebd.icd", "aebd.physics", "aebd.vehicles"),
        ),
        ("aebd/config_profiles.py", STDLIB_EDGE),
        (
            "aebd/config.py",
            (
                *STDLIB_EDGE,
                "aebd.config_profiles",
                "aebd.core.activation",
                "aebd.core.params",
                "aebd.core.plausibility",
                "aebd.core.lead_consistency",
                "aebd.physics",
            ),
        ),
    ],
)
def test_edges_sit_below_the_runtime(package: str, allowed: tuple[str, ...]) -> None:
    forbidden = ("aebd.runtime", "aebd.replay", "aebd.cli", "hil_sim")
    assert _violations(package, allowed, forbidden) == []


def test_hil_sim_never_imports_the_controller() -> None:
    found: list[str] = []
    for path in _sources("hil_sim"):
        for name in sorted(_imports(path)):
            aebd = name == "aebd" or name.startswith("aebd.")
            if aebd and (_matches(name, CONTROLLER) or not _matches(name, HIL_SIM_MAY_USE)):
                found.append(f"{path.relative_to(ROOT)} imports {name}")
    assert found == []


def test_the_checker_sees_a_violation(tmp_path: Path) -> None:
    """The source rule is able to fail: a core-like package that reads the clock is reported."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "bad.py").write_text(
        "import math\nfrom time import monotonic\n", encoding="utf-8"
    )
    found = _violations("pkg", ("math",), ("time",), root=tmp_path)
    assert found == ["pkg/bad.py imports time", "pkg/bad.py imports time.monotonic"]


# -- run time ---------------------------------------------------------------------------

#: Run in a subprocess: import each module in a forked child of a clean interpreter and print
#: what it loaded that matches the forbidden prefixes (one JSON object per module).
_PROBE = textwrap.dedent(
    """
    import importlib, json, os, sys
    modules, forbidden = json.loads(sys.argv[1]), tuple(json.loads(sys.argv[2]))
    for name in modules:
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            try:
                importlib.import_module(name)
                bad = sorted(m for m in sys.modules
                             if any(m == f or m.startswith(f + ".") for f in forbidden))
                out = {"module": name, "loaded": bad}
            except BaseException as e:
                out = {"module": name, "error": f"{type(e).__name__}: {e}"}
            os.write(w, json.dumps(out).encode())
            os._exit(0)
        os.close(w)
        data = b""
        while chunk := os.read(r, 65536):
            data += chunk
        os.waitpid(pid, 0)
        print(data.decode())
    """
)


def _loaded_at_run_time(
    modules: list[str], forbidden: tuple[str, ...], path: Path = ROOT
) -> list[dict[str, object]]:
    # the installed build under test, or, for a planted package in ``path``, that folder
    env = dict(os.environ) if path == ROOT else {**os.environ, "PYTHONPATH": str(path)}
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(modules), json.dumps(forbidden)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=path,
        check=True,
        env=env,
    )
    return [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]


def _modules(package: str, root: Path = ROOT) -> list[str]:
    names = []
    for path in sorted((root / package).rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__main__":
            continue  # runs the command line
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def test_hil_sim_loads_no_controller_module_at_run_time() -> None:
    results = _loaded_at_run_time(_modules("hil_sim"), CONTROLLER)
    assert len(results) == len(_modules("hil_sim"))
    assert [r for r in results if r.get("loaded") or r.get("error")] == []


def test_the_core_the_contract_and_the_codec_load_no_runtime() -> None:
    """The core loads no bus, codec or clock at run time; the codec and the vehicle
    profiles no controller."""
    core = _loaded_at_run_time(
        ["aebd.icd", "aebd.physics", *_modules("aebd/core")],
        ("can", "cantools", "aebd.codec", "aebd.runtime", "aebd.config", "socket"),
    )
    codec = _loaded_at_run_time(
        [*_modules("aebd/codec"), *_modules("aebd/vehicles")], ("aebd.core", *CONTROLLER)
    )
    assert [r for r in core + codec if r.get("loaded") or r.get("error")] == []


def test_the_run_time_check_sees_a_lazy_import(tmp_path: Path) -> None:
    """The run-time rule is able to fail: a module that loads the core only when imported
    through a function call (invisible to a naive reading) is reported."""
    pkg = tmp_path / "simpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    (pkg / "sneaky.py").write_text(
        "import importlib\n\n\ndef _load():\n    importlib.import_module('aebd.' + 'core')\n"
        "\n\n_load()\n",
        encoding="utf-8",
    )
    (tmp_path / "aebd").symlink_to(ROOT / "aebd")
    results = _loaded_at_run_time(["simpkg.sneaky"], CONTROLLER, path=tmp_path)
    assert results and "aebd.core" in results[0]["loaded"]  # type: ignore[operator]
