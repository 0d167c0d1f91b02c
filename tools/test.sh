#!/usr/bin/env bash
# Set up, then run every check: ruff (lint and format), mypy (strict), pytest (all tests,
# the closed-loop and the real-kernel vcan bench included) against the compiled wheel in
# .venv, then the unit tests and golden logs again against the pure-Python wheel in
# .venv-pure. Fails if any of them fails. The QEMU benches run beside the rest (below).
# Arguments go to the first pytest run (and skip the pure one and the split).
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

# What `pip install .` builds here ("compiled", or "pure: why"): the tests fail unless
# .venv holds exactly that, imported from its site-packages (tests/test_native.py).
# .venv/bin/pytest, not `python -m pytest`: the checkout must not go first on sys.path.
build=$(.venv/bin/python build_backend/aebd_build.py)
# The two QEMU benches (tests/test_vcan_bench.py: the real-kernel vcan bench;
# tests/test_systemd_bench.py: aebd.service under systemd) are an emulated guest each, most
# of their time spent waiting on it: with no arguments they run in a pytest of their own
# beside the rest (the whole run takes about the time of the longer of the two, not the
# sum), their output printed when both are done. With arguments, one pytest run as given.
qemu_tests=(tests/test_vcan_bench.py tests/test_systemd_bench.py)
lint() {  # ruff (lint and format) and mypy, while the QEMU benches already run
    echo "== ruff check"
    .venv/bin/ruff check . || status=1
    echo "== ruff format --check"
    .venv/bin/ruff format --check . || status=1
    echo "== mypy"
    .venv/bin/mypy || status=1
}
qemu_pid=""
if [ $# -eq 0 ]; then
    qemu_dir=$(mktemp -d "${TMPDIR:-/tmp}/aebd-qemu-tests.XXXXXX")
    echo "== pytest, .venv, the QEMU benches (${qemu_tests[*]}): in the background, beside the rest"
    # Its own process group, so that an interrupted test command takes its guests with it.
    # As root, ahead of the rest for the CPU (nice -5): an emulated guest starved of it misses
    # its own deadlines (the unit's watchdog, start-up limits), while the host's tests wait
    # for conditions, not for time (they only run slower).
    boost=()
    [ "$(id -u)" = 0 ] && boost=(nice -n -5)
    setsid "${boost[@]}" .venv/bin/pytest --installed-build="${build%%:*}" --basetemp="$qemu_dir/tmp" \
        "${qemu_tests[@]}" </dev/null >"$qemu_dir/pytest.log" 2>&1 &
    qemu_pid=$!
    trap '[ -n "$qemu_pid" ] && kill -TERM -- "-$qemu_pid" 2>/dev/null' EXIT
    trap 'exit 130' INT TERM
    lint
    echo "== pytest, .venv: $(.venv/bin/aebd --version)"
    .venv/bin/pytest --installed-build="${build%%:*}" "${qemu_tests[@]/#/--ignore=}" || status=1
else
    lint
    echo "== pytest, .venv: $(.venv/bin/aebd --version)"
    .venv/bin/pytest --installed-build="${build%%:*}" "$@" || status=1
fi
if [ $# -eq 0 ] && [ "$build" = compiled ]; then
    # The same code uncompiled: the unit tests and the golden logs (bit for bit) once more.
    echo "== pytest, .venv-pure: $(.venv-pure/bin/aebd --version)"
    .venv-pure/bin/pytest -q -m "not slow" --installed-build=pure \
        tests/codec tests/core tests/runtime tests/logs tests/test_layering.py tests/test_native.py || status=1
elif [ $# -eq 0 ]; then
    echo "== no pure pass: .venv is pure Python already ($build)"
fi
if [ -n "$qemu_pid" ]; then
    wait "$qemu_pid"
    qemu_rc=$?
    echo "== pytest, .venv, the QEMU benches (exit $qemu_rc):"
    cat "$qemu_dir/pytest.log"
    [ $qemu_rc -eq 0 ] || status=1
    qemu_pid=""
    rm -rf "$qemu_dir"
fi
if [ $status -ne 0 ]; then echo "FAILED (ruff, mypy or pytest)"; fi
exit $status
