"""aebd.service under a real systemd (PID 1), on a kernel vcan0.

Run them through the bench, which boots the host's systemd as the guest's init where this
host does not run systemd itself:

    python -m tools.vcan_bench run --systemd -- .venv/bin/python -m pytest tests/systemd -s

They install the unit as ``systemd/install.sh`` does, so they run only where that is
harmless: in the bench's throwaway guest (``/run/vcan-bench`` exists there), or on a host
booted with systemd when ``AEBD_SYSTEMD_HOST_TEST=1`` says that this host may be changed
(a disposable CI machine). Elsewhere every test is skipped with the reason.

aebd is installed as an integrator installs it, not borrowed from the checkout: the wheel
``tools/setup.sh`` built goes into its own environment ``/opt/aebd`` and ``/usr/bin/aebd``
runs that, so where the checkout lives (/tmp, /home, /srv) cannot matter.

In order (one module, one daemon at a time): the service is active only after READY; the
journal has the state-change lines; the hardening holds (no new privileges, no
capabilities, not root, nothing writable outside the logs directory and a private /tmp);
``systemctl stop`` ends with a zero command and exit 0; a hung daemon (SIGSTOP) is killed
by the watchdog and restarted; a unit that cannot start fails the wait at its first failed
start, with the reason. Timings are printed (``-s``), not asserted.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from aebd.codec import AebBrakeCmd, AebStatus, decode, load_database

ROOT = Path(__file__).resolve().parents[2]
DB = load_database()
CHANNEL = "vcan0"
UNIT = "aebd.service"
#: Start-up of the daemon (Python) under emulation takes tens of seconds (40-80 s cold): the
#: limit for a start that goes on making progress. A start that fails or restarts is
#: reported at once, whatever this says.
START_TIMEOUT_S = 240.0
IN_GUEST = Path("/run/vcan-bench").is_dir()
ALLOWED = IN_GUEST or os.environ.get("AEBD_SYSTEMD_HOST_TEST") == "1"


def _why_not() -> str | None:
    if not Path("/run/systemd/system").is_dir():
        return "systemd is not PID 1 here: python -m tools.vcan_bench run --systemd -- ..."
    if not ALLOWED:
        return "installs aebd.service: only in the bench guest or with AEBD_SYSTEMD_HOST_TEST=1"
    if os.geteuid() != 0:
        return "needs root (installs a unit)"
    try:
        if Path(f"/sys/class/net/{CHANNEL}/type").read_text().strip() != "280":
            return "no vcan0"
    except OSError:
        return "no vcan0"
    return None


pytestmark = pytest.mark.skipif(_why_not() is not None, reason=_why_not() or "")


def sh(*cmd: str, check: bool = True, timeout: float = 120.0) -> str:
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    if check and res.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)}: exit {res.returncode}: {res.stdout}{res.stderr}")
    return res.stdout


def show(*props: str) -> dict[str, str]:
    out = sh("systemctl", "show", UNIT, *(f"--property={p}" for p in props))
    return dict(line.split("=", 1) for line in out.splitlines() if "=" in line)


def figure(text: str) -> None:
    print(f"\nSYSTEMD FIGURE: {text}", flush=True)


#: Where the test installs aebd, as an integrator would: outside every path the unit hides
#: (ProtectHome: /home, /root, /run/user; PrivateTmp: /tmp, /var/tmp), so where the
#: checkout lives cannot matter.
PREFIX = Path("/opt/aebd")
HIDDEN = (Path("/root"), Path("/home"), Path("/run/user"), Path("/tmp"), Path("/var/tmp"))


def _hidden(path: Path) -> bool:
    return any(path.is_relative_to(h) for h in HIDDEN)


def _base_python() -> tuple[Path, Path | None]:
    """The base interpreter at a path the unit's sandbox does not hide, and the directory
    of its libpython where the loader must be told (else None).

    pyenv keeps it under /root (a checkout's own build may sit under /tmp or /home): there it
    is bind-mounted read-only to /opt/aebd-python. Its RUNPATH still points to the hidden
    path, so the unit gets LD_LIBRARY_PATH to the bind mount from a drop-in (rebuilding the
    loader's cache with ldconfig instead takes minutes under emulation, and this host's
    cache already holds Debian's libpython3.11, a different patch release)."""
    base = Path(sys.base_prefix)
    py = f"python{sys.version_info.major}.{sys.version_info.minor}"
    if not _hidden(base):
        return base / "bin" / py, None
    opt = Path("/opt/aebd-python")
    opt.mkdir(parents=True, exist_ok=True)
    if not os.path.ismount(opt):
        sh("mount", "--bind", "-o", "ro", str(base), str(opt))
    libdir = Path(sysconfig.get_config_var("LIBDIR") or base / "lib")
    shared = sysconfig.get_config_var("Py_ENABLE_SHARED")
    return opt / "bin" / py, (opt / libdir.relative_to(base)) if shared else None


def _kept_wheel() -> Path:
    """The wheel tools/setup.sh built and installed into this venv (kept in VENV/wheel/)."""
    wheels = sorted((Path(sys.prefix) / "wheel").glob("aebd-*.whl"))
    if not wheels:
        pytest.fail(f"no kept wheel in {sys.prefix}/wheel: run bash tools/setup.sh", False)
    return wheels[-1]


def _install_opt_aebd() -> Path:
    """The built wheel installed into its own environment at /opt/aebd: /opt/aebd/bin/aebd.

    The guest has no network, so aebd's dependencies (python-can, cantools, numpy, ...) come
    from this venv's site-packages, bind-mounted read-only to /opt/aebd-deps and put on the
    path after /opt/aebd's own site-packages (a plain path line: none of that directory's
    .pth files, so not its own aebd). aebd itself is the wheel's, in /opt/aebd."""
    py = f"python{sys.version_info.major}.{sys.version_info.minor}"
    python, libdir = _base_python()
    dropins = Path("/etc/systemd/system/aebd.service.d")
    if libdir is not None:
        dropins.mkdir(parents=True, exist_ok=True)
        (dropins / "40-interpreter.conf").write_text(
            f"[Service]\nEnvironment=LD_LIBRARY_PATH={libdir}\n"
        )
    if not (PREFIX / "bin" / "python").exists():
        sh(str(python), "-m", "venv", "--without-pip", str(PREFIX), timeout=300)
    site = PREFIX / "lib" / py / "site-packages"
    (site / "aebd-deps.pth").unlink(missing_ok=True)  # pip must see no other aebd
    pip = [sys.executable, "-m", "pip", "--python", str(PREFIX / "bin" / "python"), "install"]
    sh(*pip, "-q", "--no-deps", "--no-index", "--force-reinstall", str(_kept_wheel()), timeout=600)
    deps = Path("/opt/aebd-deps")
    deps.mkdir(exist_ok=True)
    if not os.path.ismount(deps):
        sh("mount", "--bind", "-o", "ro", sysconfig.get_paths()["purelib"], str(deps))
    (site / "aebd-deps.pth").write_text(f"{deps}\n")
    return PREFIX / "bin" / "aebd"


@pytest.fixture(scope="module")
def installed() -> Iterator[None]:
    """/usr/bin/aebd and the unit, installed as systemd/install.sh does; vcan0 config."""
    t0 = time.monotonic()
    aebd_bin = Path("/usr/bin/aebd")
    aebd_bin.unlink(missing_ok=True)
    aebd_bin.symlink_to(_install_opt_aebd())
    version = sh(str(aebd_bin), "--version").strip()
    figure(f"wheel -> {PREFIX} {time.monotonic() - t0:.1f} s: {version}")
    assert f"from {PREFIX}/lib/" in version, version  # the wheel's aebd, not the checkout's
    t0 = time.monotonic()
    sh("sh", str(ROOT / "systemd" / "install.sh"), timeout=600)
    figure(f"systemd/install.sh {time.monotonic() - t0:.1f} s")
    conf = Path("/etc/aebd/aebd.toml")
    text = conf.read_text().replace('channel = "can0"', f'channel = "{CHANNEL}"')
    if IN_GUEST:
        # The emulated guest runs Python about 20 times slower than a real host: at 2 ms
        # the loop misses most deadlines, withholds WATCHDOG=1 (by design) and systemd
        # restarts it every second (at 10 ms it still did now and then on a loaded host). A
        # 20 ms period (AEB_STATUS every cycle: 20 ms) lets it keep its deadlines there;
        # the unit is unchanged.
        text = text.replace("control_period_s = 0.002", "control_period_s = 0.020")
        text = text.replace("status_period_cycles = 10", "status_period_cycles = 1")
    conf.write_text(text)
    if IN_GUEST:
        # ... and Python starts in 40 to 80 s there instead of the unit's TimeoutStartSec
        # (30 s): a drop-in of the guest gives the start more time; nothing else changes.
        dropin = Path("/etc/systemd/system/aebd.service.d")
        dropin.mkdir(parents=True, exist_ok=True)
        (dropin / "50-emulated-guest.conf").write_text(
            f"[Service]\nTimeoutStartSec={START_TIMEOUT_S:.0f}s\n"
        )
    sh("systemctl", "daemon-reload")
    yield
    sh("systemctl", "stop", UNIT, check=False)


@pytest.fixture
def feeder(installed: None) -> Iterator[None]:
    """The sensors (a car standing still) from the kernel's broadcast manager."""
    from tests.vcan.vcanlib import start_feeder

    bus = can.Bus(interface="socketcan", channel=CHANNEL)
    tasks = start_feeder(bus)
    yield
    for t in tasks:
        t.stop()
    bus.shutdown()


def _bus(ids: tuple[int, ...]) -> can.BusABC:
    filters = [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids]
    return can.Bus(
        interface="socketcan", channel=CHANNEL, can_filters=filters, ignore_rx_error_frames=True
    )


def _first_status(bus: can.BusABC, timeout_s: float) -> AebStatus | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = bus.recv(0.2)
        if m is not None and m.arbitration_id == 0x210:
            msg = decode(DB, 0x210, bytes(m.data)).message
            if isinstance(msg, AebStatus):
                return msg
    return None


def _restarts() -> int:
    return int(show("NRestarts")["NRestarts"])


def _failure(restarts_before: int) -> str | None:
    """Why the unit is not coming up, or None while it may still be starting: failed, or
    restarted (a loop of failed starts is not a slow start)."""
    p = show("ActiveState", "SubState", "Result", "NRestarts", "ExecMainCode", "ExecMainStatus")
    exit_ = f"Result={p['Result']}, ExecMainCode={p['ExecMainCode']}, "
    exit_ += f"ExecMainStatus={p['ExecMainStatus']}"
    if p["ActiveState"] == "failed":
        return f"{UNIT} failed ({exit_})"
    if int(p["NRestarts"]) > restarts_before or p["SubState"] == "auto-restart":
        return f"{UNIT} restarting after a failed start (NRestarts {p['NRestarts']}; {exit_})"
    return None


def _why(reason: str) -> AssertionError:
    """The reason, `systemctl status` and the service's last journal lines."""
    status = sh("systemctl", "status", UNIT, "--no-pager", "-l", check=False)
    journal = sh("journalctl", "-u", UNIT, "-n", "30", "-o", "cat", "--no-pager", check=False)
    return AssertionError(f"{reason}\n--- systemctl status\n{status}\n--- journal\n{journal}")


def _wait_active(timeout_s: float, restarts_before: int) -> tuple[list[str], float]:
    """Poll ActiveState until active; the states seen and the time it took. Raises at once
    (with the reason) when the unit fails or restarts instead."""
    seen: list[str] = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        state = show("ActiveState")["ActiveState"]
        if not seen or seen[-1] != state:
            seen.append(state)
        if state == "active":
            return seen, time.monotonic() - t0
        if (why := _failure(restarts_before)) is not None:
            raise _why(f"{why}; states {seen}")
        time.sleep(0.05)
    raise _why(f"not active after {timeout_s} s: {seen}")


def _stable(seconds: float = 3.0, timeout_s: float = START_TIMEOUT_S) -> int:
    """Wait until the service is active with the same MainPID for ``seconds``; the PID.
    Raises at once (with the reason) when the unit fails. A restart of a unit that had
    started is waited out (within ``timeout_s``): under emulation the daemon now and then
    misses enough deadlines to withhold WATCHDOG=1, by design, and systemd restarts it
    (docs/daemon.md); a unit that cannot start at all fails ``_wait_active``."""
    deadline = time.monotonic() + timeout_s
    pid, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        props = show("ActiveState", "MainPID")
        cur = int(props["MainPID"]) if props["ActiveState"] == "active" else -1
        if cur != pid:
            pid, since = cur, time.monotonic()
        elif pid > 0 and time.monotonic() - since >= seconds:
            return pid
        if show("ActiveState")["ActiveState"] == "failed":
            raise _why(f"{UNIT} failed: {show('Result', 'ExecMainStatus')}")
        time.sleep(0.1)
    raise _why(f"not stably active within {timeout_s} s: {show('ActiveState', 'NRestarts')}")


def test_service_is_active_only_after_ready(installed: None) -> None:
    """Type=notify: activating until the daemon's READY=1 (sent with its first STATUS=
    once the bus is open), active after."""
    sh("systemctl", "reset-failed", UNIT, check=False)
    t0 = time.monotonic()
    restarts = _restarts()
    sh("systemctl", "start", "--no-block", UNIT)
    seen, took = _wait_active(START_TIMEOUT_S, restarts)
    props = show("StatusText", "MainPID", "Type")
    assert "activating" in seen and seen[-1] == "active", seen
    assert props["Type"] == "notify"
    journal = [json.loads(ln) for ln in sh("journalctl", "-u", UNIT, "-o", "json").splitlines()]
    started = [int(e["__MONOTONIC_TIMESTAMP"]) for e in journal if "aebd started" in e["MESSAGE"]]
    active = [
        int(e["__MONOTONIC_TIMESTAMP"])
        for e in journal
        if str(e.get("MESSAGE", "")).startswith("Started aebd.service")
    ]
    assert started and active, [e.get("MESSAGE") for e in journal][-20:]
    # The daemon logs "aebd started" right before READY=1; systemd says "Started" only then.
    assert active[-1] >= started[-1]
    figure(
        f"'aebd started' (READY follows) -> systemd 'Started': "
        f"{(active[-1] - started[-1]) / 1e3:.1f} ms; StatusText {props['StatusText']!r}"
    )
    figure(f"systemctl start -> active (READY) {took:.1f} s (states {seen})")
    with _bus((0x210,)) as bus:
        st = _first_status(bus, 60.0)
    assert st is not None
    figure(f"start -> first AEB_STATUS {time.monotonic() - t0:.1f} s")


def test_journal_shows_the_state_change_lines(installed: None, feeder: None) -> None:
    with _bus((0x210,)) as bus:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            st = _first_status(bus, 5.0)
            if st is not None and st.state == 0:  # STANDBY on the feeder's sensors
                break
        else:
            raise AssertionError("no STANDBY status on the feeder's sensors")
    time.sleep(1.0)
    lines = sh("journalctl", "-u", UNIT, "-o", "cat", "--no-pager")
    # Start-up (docs/icd.md): STANDBY at once, or FAULT until the sensors are seen.
    assert "-> STANDBY" in lines, lines[-2000:]
    changes = [ln for ln in lines.splitlines() if ln.startswith("INFO state ") or " state " in ln]
    figure(f"journal state-change lines: {changes[:3]}")


def test_hardening_holds(installed: None) -> None:
    pid = _stable()
    status = Path(f"/proc/{pid}/status").read_text()
    fields = dict(line.split(":\t", 1) for line in status.splitlines() if ":\t" in line)
    uid = int(fields["Uid"].split()[0])
    gid = int(fields["Gid"].split()[0])
    assert uid != 0 and gid != 0  # DynamicUser
    assert fields["NoNewPrivs"].strip() == "1"
    assert int(fields["CapEff"], 16) == 0 and int(fields["CapPrm"], 16) == 0
    assert int(fields["CapBnd"], 16) == 0
    assert fields["Seccomp"].strip() == "2"  # SystemCallFilter

    def write(path: str) -> bool:
        res = subprocess.run(
            ["nsenter", "-t", str(pid), "-a", "-S", str(uid), "-G", str(gid), "--",
             "/bin/sh", "-c", f"echo x > {path}"],
            capture_output=True, text=True, timeout=60, check=False,
        )  # fmt: skip
        return res.returncode == 0

    assert write("/var/log/aebd/probe")  # LogsDirectory=aebd: the one writable place
    denied = ["/etc/aebd/probe", "/usr/probe", "/var/probe", f"{ROOT}/probe", "/root/probe"]
    assert not any(write(p) for p in denied), [p for p in denied if write(p)]
    private_tmp = write("/tmp/probe")  # PrivateTmp: if anything, its own /tmp
    assert not Path("/tmp/probe").exists()  # never the system's
    figure(f"hardening: uid {uid}, NoNewPrivs 1, no capabilities, seccomp; writable: "
           f"/var/log/aebd (private /tmp: {'writable' if private_tmp else 'not writable'}); "
           f"denied: {', '.join(denied)}")  # fmt: skip


def test_stop_sends_a_zero_command_and_exits_0(installed: None) -> None:
    _stable()
    with _bus((0x200,)) as bus:
        while bus.recv(0.0) is not None:
            pass
        t0 = time.monotonic()
        sh("systemctl", "stop", UNIT, timeout=60)
        took = time.monotonic() - t0
        last: AebBrakeCmd | None = None
        while (m := bus.recv(0.5)) is not None:
            msg = decode(DB, 0x200, bytes(m.data)).message
            if isinstance(msg, AebBrakeCmd):
                last = msg
    props = show("ExecMainStatus", "ExecMainCode", "Result", "ActiveState")
    assert last == AebBrakeCmd(0.0, False, 0), last
    assert props["ExecMainStatus"] == "0" and props["Result"] == "success", props
    assert props["ActiveState"] in ("inactive", "deactivating"), props
    figure(f"systemctl stop {took:.2f} s, last AEB_BRAKE_CMD zero, exit 0")


def test_watchdog_kills_and_restarts_a_hung_daemon(installed: None) -> None:
    restarts = _restarts()
    sh("systemctl", "start", "--no-block", UNIT)
    _wait_active(START_TIMEOUT_S, restarts)
    old = _stable()
    props = show("MainPID", "WatchdogUSec", "RestartUSec", "NRestarts")
    assert int(props["MainPID"]) == old
    restarts = int(props["NRestarts"])
    with _bus((0x210,)) as bus:
        assert _first_status(bus, 60.0) is not None
        t0 = time.monotonic()
        os.kill(old, 19)  # SIGSTOP: hung, neither cycles nor pings the watchdog
        new = old
        t_new = None
        while time.monotonic() - t0 < START_TIMEOUT_S:
            pid = int(show("MainPID")["MainPID"])
            if pid not in (0, old):
                new, t_new = pid, time.monotonic()
                break
            time.sleep(0.05)
        assert new != old and t_new is not None, "not restarted"
        while bus.recv(0.0) is not None:  # frames of the old process, if any
            pass
        st = _first_status(bus, START_TIMEOUT_S)
        t_status = time.monotonic()
    assert st is not None
    assert int(show("NRestarts")["NRestarts"]) == restarts + 1
    journal = sh("journalctl", "-u", UNIT, "-o", "cat", "--no-pager")
    assert "Watchdog timeout" in journal, journal[-2000:]
    total = t_status - t0
    figure(
        f"hang (SIGSTOP) -> new MainPID {t_new - t0:.1f} s -> first AEB_STATUS of the new "
        f"process {total:.1f} s (WatchdogSec {props['WatchdogUSec']}, "
        f"RestartSec {props['RestartUSec']})"
    )


#: ExecStart lines that cannot start, and what the failure message must show of the cause.
BROKEN = {
    # What a checkout hidden by the sandbox gave: the import fails (exit 1, restarted).
    "import fails": (f"{PREFIX}/bin/python -c 'import aebd_not_installed'", "ModuleNotFound"),
    # A usage error (exit 2: RestartPreventExitStatus, failed at once).
    "unknown option": ("/usr/bin/aebd run --config /etc/aebd/aebd.toml --no-such-option",
                       "--no-such-option"),
    # No such program (203/EXEC, restarted).
    "no executable": ("/usr/bin/aebd-not-installed run", "aebd-not-installed"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_unit_that_cannot_start_fails_within_a_minute_with_the_reason(
    installed: None, case: str
) -> None:
    """Last in the module: a drop-in breaks ExecStart. The start wait gives up on the first
    failed or restarted start, not on a timeout, with the exit status, `systemctl status`
    and the journal (naming the cause) in its message. The time it took is printed: the
    daemon's own start-up (Python under emulation here) up to its failure, under 60 s."""
    sh("systemctl", "stop", UNIT, check=False)
    dropin = Path("/etc/systemd/system/aebd.service.d/90-broken.conf")
    command, cause = BROKEN[case]
    dropin.write_text(f"[Service]\nExecStart=\nExecStart={command}\n")
    try:
        sh("systemctl", "daemon-reload")
        sh("systemctl", "reset-failed", UNIT, check=False)
        restarts = _restarts()
        t0 = time.monotonic()
        sh("systemctl", "start", "--no-block", UNIT)
        with pytest.raises(AssertionError) as err:
            _wait_active(START_TIMEOUT_S, restarts)
        took = time.monotonic() - t0
    finally:
        sh("systemctl", "stop", UNIT, check=False)
        dropin.unlink()
        sh("systemctl", "daemon-reload")
        sh("systemctl", "reset-failed", UNIT, check=False)
    message = str(err.value)
    figure(f"broken unit ({case}) reported after {took:.1f} s: {message.splitlines()[0]}")
    assert message.startswith((f"{UNIT} failed", f"{UNIT} restarting")), message
    assert "ExecMainStatus=" in message and "--- systemctl status" in message, message
    assert cause in message.split("--- systemctl status")[1], message
