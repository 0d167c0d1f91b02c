"""setuptools entry point: pure Python by default; ``AEBD_MYPYC=1`` compiles aebd's hot
modules (aebd.native.MODULES) with mypyc.

    AEBD_MYPYC=1 pip install .            # a compiled install (needs gcc, Python headers)
    .venv/bin/python tools/build_native.py  # the same, in place, for a checkout

Everything else (metadata, dependencies) is in pyproject.toml. The compiled build also
writes ``aebd/native_build.json`` (the SHA-256 of every compiled source), which
``aebd.native.guard`` checks at import; see docs/performance.md.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

from setuptools import setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("AEBD_PURE", "1")  # importing aebd.native here must not load a build

from aebd.native import GROUP_NAME, MODULES, source_hash, source_path  # noqa: E402


class _BuildWithRecord(build_ext):
    """build_ext that also writes the build record beside the compiled modules."""

    def run(self) -> None:
        super().run()
        record = {"sources": {m: source_hash(source_path(m)) for m in MODULES}}
        target = ROOT / "aebd" if self.inplace else Path(self.build_lib) / "aebd"
        target.mkdir(parents=True, exist_ok=True)
        (target / "native_build.json").write_text(json.dumps(record, indent=1) + "\n")


def _ext_modules() -> list[Any]:
    if os.environ.get("AEBD_MYPYC", "") in ("", "0"):
        return []
    from mypyc.build import mypycify

    paths = [str(source_path(m).relative_to(ROOT)) for m in MODULES]
    return list(mypycify(paths, opt_level="3", group_name=GROUP_NAME))


setup(ext_modules=_ext_modules(), cmdclass={"build_ext": _BuildWithRecord})
