#!/usr/bin/env bash
# Set up, then run every check: ruff (lint), mypy (strict), pytest (all tests, the
# closed-loop and the real-kernel vcan bench included) on the compiled build, then the unit
# tests and golden logs again in pure Python. Fails if any of them fails.
set -uo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh || exit 1

# The real-kernel SocketCAN bench (tests/test_vcan_bench.py) needs QEMU and a Debian kernel
# where the host has no vcan; as root, install and cache them first (a few seconds when cached).
if [ "$(id -u)" = 0 ]; then
    echo "== vcan bench setup"
    .venv/bin/python -m tools.vcan_bench setup || echo "vcan bench setup failed (its tests will say why)"
fi

status=0
echo "== ruff check"
.venv/bin/ruff check . || status=1
echo "== ruff format --check"
.venv/bin/ruff format --check . || status=1
echo "== mypy"
.venv/bin/mypy || status=1
echo "== pytest ($(.venv/bin/python -c 'import aebd.native as n; print("%s: %s" % n.mode())'))"
.venv/bin/python -m pytest "$@"
rc=$?
if [ $rc -ne 0 ]; then status=1; fi
if [ $# -eq 0 ] && .venv/bin/python -c 'import aebd.native as n, sys; sys.exit(n.mode()[0] != "compiled")'; then
    # The same code uncompiled: the unit tests and the golden logs (bit for bit) once more.
    echo "== pytest, pure Python (AEBD_PURE=1): codec, core, runtime, logs"
    AEBD_PURE=1 .venv/bin/python -m pytest -q -m "not slow" tests/codec tests/core tests/runtime tests/logs tests/test_layering.py || status=1
fi
if [ $status -ne 0 ]; then echo "FAILED (ruff, mypy or pytest)"; fi
exit $status
