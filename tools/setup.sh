#!/usr/bin/env bash
# Set up everything aebd needs on a fresh Debian machine:
#   - as root, the Debian packages: systemd (systemd-analyze, for the tests), gcc (mypyc);
#   - .venv: the project installed as a compiled wheel, with its [sim,test] extras (what
#     `pip install .` builds: build_backend/aebd_build.py compiles the hot modules with
#     mypyc wherever a C compiler and the Python headers are found, docs/performance.md);
#   - .venv-pure: the same as a pure-Python wheel (`-C pure=true`), for the pure test pass;
#   - each venv keeps the wheel it installed in VENV/wheel/ (the systemd bench installs it).
# Neither install is editable: the tests run what a wheel installs, not the checkout.
# Safe to run again: a venv's wheel is rebuilt only when a source changed (the stamp in
# the venv holds a hash of everything that goes into the wheel).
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
    command -v chromium >/dev/null 2>&1 || missing+=(chromium)  # the campaign report's browser test
    command -v tmux >/dev/null 2>&1 || missing+=(tmux)  # aebd monitor's test (tests/telemetry)
    if [ ${#missing[@]} -gt 0 ]; then
        echo "setup: apt-get install ${missing[*]}"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    fi
fi

# Compiled modules built in place by the former tools/build_native.py: Python would load
# them, not the sources beside them, wherever the checkout is on sys.path.
stale=$(find aebd -name '*.so' 2>/dev/null | wc -l)
if [ "$stale" -gt 0 ] || [ -e aebd/native_build.json ]; then
    echo "setup: removing $stale compiled modules built in place (builds are wheels now)"
    find aebd -name '*.so' -delete
    rm -f aebd/native_build.json
fi

# A hash of what goes into the wheel: the packages, the DBC, the build files.
sources_hash() {
    {
        find aebd hil_sim dbc build_backend -type f ! -path '*/__pycache__/*' ! -name '*.pyc' \
            ! -name '*.so' -print0 | LC_ALL=C sort -z | xargs -0 sha256sum
        sha256sum pyproject.toml setup.py README.md
    } | sha256sum | cut -d' ' -f1
}

# install_wheel VENV KIND [PIP_WHEEL_OPTIONS...]: build the wheel, install it with extras.
install_wheel() {
    local venv=$1 kind=$2
    shift 2
    local have="" stamp="$venv/.aebd-wheel" want
    # (a compiler that appears later, apt-get install gcc say, makes a compiled one due)
    want="$kind $(sources_hash) $(command -v cc gcc | tr '\n' ' ')"
    if [ ! -x "$venv/bin/python" ]; then
        echo "setup: creating $venv"
        "$PY" -m venv "$venv"
        "$venv/bin/python" -m pip install -q --upgrade pip
    fi
    # The repository's tools and test helpers (tools.*, tests.*) import in this venv through
    # a .pth file naming a folder with links to just those two: it goes AFTER site-packages
    # and holds no aebd/ or aebd.egg-info, so aebd and hil_sim stay the installed wheel,
    # never the checkout's sources (tests/test_native.py checks it).
    mkdir -p "$venv/checkout"
    ln -sfn "$PWD/tools" "$venv/checkout/tools"
    ln -sfn "$PWD/tests" "$venv/checkout/tests"
    "$venv/bin/python" - "$PWD/$venv/checkout" <<'PY'
import sys, sysconfig, pathlib
pathlib.Path(sysconfig.get_path("purelib"), "aebd-checkout-tools.pth").write_text(sys.argv[1] + "\n")
PY
    [ -f "$stamp" ] && have=$(cat "$stamp")
    if [ "$have" = "$want" ] && compgen -G "$venv/wheel/aebd-*.whl" >/dev/null; then
        return 0
    fi
    local dist log wheel
    dist=$(mktemp -d)
    log="$venv/.aebd-wheel.log"
    echo "setup: $venv: building the $kind wheel (pip wheel . $*)"
    if ! "$venv/bin/python" -m pip wheel -v --no-deps -w "$dist" "$@" . >"$log" 2>&1; then
        tail -n 30 "$log" >&2
        echo "setup: building the wheel failed (whole log: $log)" >&2
        rm -rf "$dist"
        return 1
    fi
    grep -o 'aebd build: .*' "$log" | sed "s|^|setup: |" || true
    wheel=$(ls "$dist"/aebd-*.whl)
    "$venv/bin/python" -m pip uninstall -q -y aebd 2>/dev/null || true
    "$venv/bin/python" -m pip install -q "${wheel}[sim,test,campaign,traffic,view]"
    # The wheel is kept beside the venv: the systemd bench installs this very wheel into an
    # environment of its own, as an integrator would (tests/systemd, docs/daemon.md).
    rm -rf "$venv/wheel"
    mkdir -p "$venv/wheel"
    mv "$wheel" "$venv/wheel/"
    rm -rf "$dist"
    echo "$want" >"$stamp"
}

install_wheel .venv compiled
install_wheel .venv-pure pure -C pure=true
echo "setup: ready: .venv/bin/aebd, .venv/bin/hil_sim"
echo "setup: .venv:      $(.venv/bin/aebd --version)"
echo "setup: .venv-pure: $(.venv-pure/bin/aebd --version)"
