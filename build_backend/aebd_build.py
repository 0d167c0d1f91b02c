"""aebd's PEP 517 build backend: setuptools, with the hot modules compiled by mypyc.

    pip install .                  # compiled wheel where a C compiler and Python.h are found
    pip wheel . -C pure=true       # pure-Python wheel, on purpose (also: pure=1, pure=yes)
    pip install -e .               # editable: always the plain sources

``pyproject.toml`` names this module as the backend (``backend-path = ["build_backend"]``);
``setup.py`` asks it for its ``ext_modules``. A wheel is compiled unless ``-C pure=true`` is
given or the machine cannot compile, in which case one line on stderr says why (``pip -v``
shows it; ``aebd --version`` says what was installed). A failed compilation on a machine
that can compile fails the build: it never falls back silently. Nothing here is imported at
run time: the installed package is either compiled or not, and no switch changes that.
"""

from __future__ import annotations

import os
import shutil
import sys
import sysconfig
import tempfile
import tomllib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from setuptools import build_meta as _setuptools
from setuptools.build_meta import (
    build_sdist,
    get_requires_for_build_editable,
    get_requires_for_build_sdist,
    prepare_metadata_for_build_editable,
    prepare_metadata_for_build_wheel,
)

__all__ = [
    "build_editable",
    "build_sdist",
    "build_wheel",
    "get_requires_for_build_editable",
    "get_requires_for_build_sdist",
    "get_requires_for_build_wheel",
    "prepare_metadata_for_build_editable",
    "prepare_metadata_for_build_wheel",
]

ROOT = Path(__file__).resolve().parents[1]

#: The modules mypyc compiles: the per-frame and per-cycle path of the daemon, the replay,
#: the codec the simulator shares, and the simulator's per-tick path (its models, sensors,
#: trace and lockstep runner; docs/performance.md). One group: hil_sim's modules use the
#: shared library in ``aebd/`` and call aebd's compiled code natively.
#: Package ``__init__`` modules are not compiled: mypyc sets a compiled package's
#: ``__path__`` one ``aebd/`` too deep, so a submodule the ``__init__`` does not import itself
#: would not be found (seen with aebd.core.plausibility).
MODULES: tuple[str, ...] = (
    "aebd.icd",
    "aebd.codec.crc",
    "aebd.codec.database",
    "aebd.codec.decoder",
    "aebd.codec.encoder",
    "aebd.codec.frame",
    "aebd.codec.messages",
    "aebd.codec.monitor",
    "aebd.codec.e2e.base",
    "aebd.codec.e2e.icd",
    "aebd.codec.e2e.toyota",
    "aebd.codec.e2e.hyundai",
    "aebd.codec.e2e.honda",
    "aebd.codec.e2e.track",
    "aebd.core.activation",
    "aebd.core.checks",
    "aebd.core.ego_plan",
    "aebd.core.lead",
    "aebd.core.lead_consistency",
    "aebd.core.lead_estimator",
    "aebd.core.lead_filter",
    "aebd.core.machine",
    "aebd.core.params",
    "aebd.core.plausibility",
    "aebd.core.profiles",
    "aebd.core.recovery",
    "aebd.core.state",
    "aebd.core.tracks",
    "aebd.core.ttc",
    "aebd.core.types",
    "aebd.logs.reader",
    "aebd.physics.loads",
    "aebd.physics.numeric",
    "aebd.physics.params",
    "aebd.physics.ttc",
    "aebd.physics.tyre",
    "aebd.replay.compare",
    "aebd.replay.engine",
    "aebd.replay.trace",
    "aebd.runtime.cycle",
    "aebd.runtime.inputs",
    "aebd.runtime.outputs",
    "aebd.runtime.vehicle_inputs",
    "aebd.runtime.vehicle_outputs",
    "aebd.vehicles.bits",
    "aebd.vehicles.codec",
    "aebd.vehicles.receiver",
    "hil_sim.lockstep_runner",
    "hil_sim.models.abs",
    "hil_sim.models.driver",
    "hil_sim.models.hydraulics",
    "hil_sim.models.lead",
    "hil_sim.models.suspension",
    "hil_sim.models.vehicle",
    "hil_sim.models.wheels",
    "hil_sim.runlog",
    "hil_sim.sensors.faults",
    "hil_sim.sensors.radar",
    "hil_sim.sensors.tracks",
    "hil_sim.simulation",
    "hil_sim.trace",
    "hil_sim.traffic.ego_driver",
)

#: mypyc's shared library for the group: ``aebd/_native__mypyc.<abi>.so``.
GROUP_NAME = "aebd._native"

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("", "0", "false", "no", "off")

# Set by build_wheel for the setup.py run it makes (in this process), read by setup_kwargs:
# (a fresh directory for the intermediate files, whether to compile).
_building: tuple[Path, bool] | None = None


def source_path(module: str) -> Path:
    """``aebd.core.machine`` -> ``<checkout>/aebd/core/machine.py``."""
    *package, name = module.split(".")
    return ROOT.joinpath(*package, name + ".py")


def compile_requires() -> list[str]:
    """What the wheel build needs on top of setuptools to compile: mypy (mypyc), as the
    ``test`` extra pins it, and the project's dependencies, so that mypyc sees the library
    types ``mypy --strict`` checks against (both read from pyproject.toml)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    mypy = [r for r in project["optional-dependencies"]["test"] if r.startswith("mypy")]
    return [*mypy, *project["dependencies"]]


def pure_requested(config_settings: Mapping[str, Any] | None) -> bool:
    """``-C pure=true`` (or 1, yes, on); a value that is not a boolean is an error."""
    value = (config_settings or {}).get("pure", "")
    text = str(value[-1] if isinstance(value, list) and value else value).strip().lower()
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise ValueError(f"aebd build: -C pure={value!r}: expected true or false")


def cannot_compile() -> str | None:
    """Why this machine cannot build the compiled modules, or None."""
    compiler = (os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        return f"no C compiler ({compiler}; Debian: apt-get install gcc)"
    include = sysconfig.get_paths().get("include", "")
    if not (Path(include) / "Python.h").is_file():
        return f"no Python headers in {include} (Debian: apt-get install python3-dev)"
    return None


def why_pure(config_settings: Mapping[str, Any] | None) -> str | None:
    """Why this wheel is built pure, or None when it is compiled."""
    if pure_requested(config_settings):
        return "pure build requested (-C pure=true)"
    return cannot_compile()


def _why_pure_or_exit(config_settings: Mapping[str, Any] | None) -> str | None:
    """:func:`why_pure`; a bad ``-C pure=`` ends the build with one line, no traceback."""
    try:
        return why_pure(config_settings)
    except ValueError as err:
        print(err, file=sys.stderr, flush=True)
        raise SystemExit(1) from None


def _say(line: str) -> None:
    print(f"aebd build: {line}", file=sys.stderr, flush=True)


def _own_settings_removed(config_settings: dict[str, Any] | None) -> dict[str, Any] | None:
    if config_settings is None:
        return None
    return {k: v for k, v in config_settings.items() if k != "pure"}


def get_requires_for_build_wheel(config_settings: dict[str, Any] | None = None) -> list[str]:
    requires: list[str] = _setuptools.get_requires_for_build_wheel(
        _own_settings_removed(config_settings)
    )
    if _why_pure_or_exit(config_settings) is None:
        requires += compile_requires()
    return requires


@contextmanager
def _building_wheel(compile_modules: bool) -> Iterator[None]:
    """While building: mypyc and setuptools put their intermediate files in a fresh
    directory, so that no module of an earlier build (compiled or not) slips into the wheel
    from a reused ``build/``."""
    global _building
    # Under the checkout's build/ and named relative to it: setuptools refuses absolute
    # paths for the C sources mypyc generates.
    (ROOT / "build").mkdir(exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="aebd-wheel-", dir=ROOT / "build")).relative_to(ROOT)
    _building = (work, compile_modules)
    try:
        yield
    finally:
        _building = None
        shutil.rmtree(ROOT / work, ignore_errors=True)


def build_wheel(
    wheel_directory: str,
    config_settings: dict[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    reason = _why_pure_or_exit(config_settings)
    if reason is None:
        _say(f"compiling {len(MODULES)} modules with mypyc (a minute or two)")
    else:
        _say(f"building pure Python: {reason}")
    with _building_wheel(reason is None):
        name: str = _setuptools.build_wheel(
            wheel_directory, _own_settings_removed(config_settings), metadata_directory
        )
    return name


def build_editable(
    wheel_directory: str,
    config_settings: dict[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    _say("editable install: the sources run as they are, nothing is compiled")
    name: str = _setuptools.build_editable(
        wheel_directory, _own_settings_removed(config_settings), metadata_directory
    )
    return name


def setup_kwargs() -> dict[str, Any]:
    """The arguments setup.py passes to ``setuptools.setup``: while :func:`build_wheel`
    runs, a private build directory and (unless pure) the mypyc extension modules; nothing
    for the other hooks (metadata, sdist, editable)."""
    if _building is None:
        return {}
    work, compile_modules = _building
    kwargs: dict[str, Any] = {"options": {"build": {"build_base": str(work / "setuptools")}}}
    if compile_modules:
        from mypyc.build import mypycify

        paths = [str(source_path(m).relative_to(ROOT)) for m in MODULES]
        kwargs["ext_modules"] = list(
            mypycify(paths, opt_level="3", group_name=GROUP_NAME, target_dir=str(work / "mypyc"))
        )
    return kwargs


if __name__ == "__main__":  # tools/test.sh: which build `pip install .` makes on this machine
    why = cannot_compile()
    print("compiled" if why is None else f"pure: {why}")
