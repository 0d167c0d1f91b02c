#!/usr/bin/env bash
# Set up everything aebd needs on a fresh Debian machine: a venv in .venv with the project
# (editable) and its test extras, the mypyc-compiled hot modules (tools/build_native.py),
# plus the Debian packages the tests use (systemd for
# systemd-analyze). Safe to run again: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
    echo "setup: need Python >= 3.11 (found: $("$PY" --version 2>&1 || echo none))" >&2
    exit 1
fi

if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    missing=()
    command -v systemd-analyze >/dev/null 2>&1 || missing+=(systemd)
    command -v gcc >/dev/null 2>&1 || missing+=(gcc)  # for the compiled build (mypyc)
    if [ ${#missing[@]} -gt 0 ]; then
        echo "setup: apt-get install ${missing[*]}"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    fi
fi

if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv"
    "$PY" -m venv .venv
fi
stamp=.venv/.aebd-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    echo "setup: pip install -e '.[test]'"
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -e '.[test]'
    touch "$stamp"
fi
# The compiled accelerator (mypyc, docs/performance.md): rebuilt only when a compiled
# module's source changed; AEBD_PURE=1 skips it (and makes aebd ignore an existing build).
if [ "${AEBD_PURE:-0}" = "0" ]; then
    .venv/bin/python tools/build_native.py || echo "setup: compiled build failed; aebd runs pure Python"
fi
echo "setup: ready (.venv/bin/aebd, .venv/bin/hil_sim; $(.venv/bin/python -c 'import aebd.native as n; print("%s: %s" % n.mode())'))"
