"""Compile aebd's hot modules with mypyc, in place, when their sources changed.

    .venv/bin/python tools/build_native.py [--force] [--clean]

Run by tools/setup.sh. Skips the build when ``aebd/native_build.json`` matches every
source; ``--clean`` removes the compiled modules (pure Python from then on). Without a C
compiler or the Python headers it says so and leaves aebd pure (exit 0): the compiled build
is an accelerator, not a requirement. See docs/performance.md.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ["AEBD_PURE"] = "1"  # this process must not import the build it replaces
sys.path.insert(0, str(ROOT))

from aebd.native import BUILD_INFO, MODULES, changed_since_build  # noqa: E402


def up_to_date() -> bool:
    return changed_since_build() == []


def clean() -> int:
    removed = 0
    for so in (ROOT / "aebd").rglob("*.so"):
        so.unlink()
        removed += 1
    BUILD_INFO.unlink(missing_ok=True)
    shutil.rmtree(ROOT / "build" / "native", ignore_errors=True)
    return removed


def can_compile() -> str | None:
    """Why a build cannot run here, or None."""
    if shutil.which(os.environ.get("CC", "gcc")) is None and shutil.which("cc") is None:
        return "no C compiler (apt-get install gcc)"
    include = sysconfig.get_paths().get("include", "")
    if not (Path(include) / "Python.h").is_file():
        return f"no Python headers in {include} (apt-get install python3-dev)"
    try:
        import mypyc  # noqa: F401
    except ImportError:
        return "mypyc is not installed (pip install mypy)"
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--force", action="store_true", help="rebuild even if up to date")
    ap.add_argument("--clean", action="store_true", help="remove the compiled modules")
    args = ap.parse_args()
    if args.clean:
        print(f"build_native: removed {clean()} compiled modules")
        return 0
    if not args.force and up_to_date():
        print("build_native: compiled modules up to date")
        return 0
    why = can_compile()
    if why is not None:
        print(f"build_native: not compiling, aebd stays pure Python: {why}")
        return 0
    clean()
    print(f"build_native: compiling {len(MODULES)} modules with mypyc (about a minute)")
    env = dict(os.environ, AEBD_MYPYC="1")
    cmd = [
        sys.executable,
        "setup.py",
        "-q",
        "build_ext",
        "--inplace",
        "--build-temp",
        str(ROOT / "build" / "native"),
    ]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        print(f"build_native: mypyc build failed (aebd stays pure Python):\n{tail}")
        clean()
        return 1
    print("build_native: done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
