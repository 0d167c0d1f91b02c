"""Spawning ``aebd run`` as a separate process (``sys.executable -m aebd``) and stopping it."""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, TextIO

from hil_sim.buses import BusSpec, VehicleBusSpec

if TYPE_CHECKING:
    from hil_sim.scenario import Scenario

#: How the daemon is started: this interpreter's installed aebd. ``-P`` keeps the working
#: directory (a checkout, say) off the front of sys.path, where its aebd/ sources would be
#: imported instead of the installed (compiled) build.
AEBD_COMMAND: Final = (sys.executable, "-P", "-m", "aebd")


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise ValueError(f"cannot write {v!r} to TOML")


def to_toml(doc: dict[str, Any]) -> str:
    """Tables of scalars (one level, plus nested tables one deeper) as TOML text."""
    lines: list[str] = []
    for section, table in doc.items():
        if not isinstance(table, dict):
            lines.insert(0, f"{section} = {_toml_value(table)}")
            continue
        lines.append(f"[{section}]")
        sub: list[tuple[str, dict[str, Any]]] = []
        for key, value in table.items():
            if isinstance(value, dict):
                sub.append((key, value))
            else:
                lines.append(f"{key} = {_toml_value(value)}")
        for key, value in sub:
            lines.append(f"[{section}.{key}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


def merged_config(base: dict[str, Any], overrides: dict[str, dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for section, table in overrides.items():
        out.setdefault(section, {}).update(table)
    return out


def controller_config(
    scenario: Scenario, base: dict[str, Any], icd_radar: bool = True
) -> dict[str, Any]:
    """aebd's configuration document for a run of ``scenario``: on the ICD bus
    (``icd_radar``) the simulator's declaration of its radar (``[estimator]``,
    :meth:`Scenario.radar_declaration`), then ``base`` (the user's), then the scenario's own
    ``[aebd.*]`` tables, each over the one before. A car profile's radar is the car's (its
    input stage's defaults, docs/algorithm.md 10.5): nothing is declared."""
    first = {"estimator": scenario.radar_declaration()} if icd_radar else {}
    return merged_config(merged_config(first, base), scenario.aebd_config_doc())


def aebd_run_args(bus: BusSpec | VehicleBusSpec, clock: str, vehicle: str | None) -> list[str]:
    """``aebd run``'s arguments (after ``run``) for ``bus``; with a car profile
    ``--vehicle NAME|FILE --transmit`` and one ``--channel-map ROLE=CHANNEL`` per role."""
    args = ["--clock", clock]
    if vehicle is not None:
        args += ["--vehicle", vehicle, "--transmit"]
    return args + bus.cli_args()


class Daemon:
    """``aebd run --clock CLOCK`` on ``bus``; stderr goes to ``log_path``."""

    def __init__(
        self,
        bus: BusSpec | VehicleBusSpec,
        clock: str,
        log_path: Path,
        config_doc: dict[str, Any] | None = None,
        config_path: Path | None = None,
        vehicle: str | None = None,
        extra: tuple[str, ...] = (),
    ) -> None:
        """``config_doc`` is written to ``config_path`` (kept: what the daemon ran with), or
        to a temporary file removed by :meth:`stop`. ``vehicle``: a car profile (name or
        file) and ``bus`` its channels. ``extra``: more ``aebd run`` arguments."""
        self.log_path = log_path
        cmd = [*AEBD_COMMAND, "run", *aebd_run_args(bus, clock, vehicle), *extra]
        self._cfg_path: Path | None = None
        if config_doc:
            if config_path is None:
                with tempfile.NamedTemporaryFile(
                    "w", suffix=".toml", prefix="aebd-", delete=False
                ) as cfg:
                    cfg.write(to_toml(config_doc))
                self._cfg_path = Path(cfg.name)
                config_path = self._cfg_path
            else:
                config_path.write_text(to_toml(config_doc), encoding="utf-8")
            cmd += ["--config", str(config_path)]
        self.cmd = cmd
        self._log: TextIO = log_path.open("w", encoding="utf-8")
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT
        )

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout_s: float = 10.0) -> str | None:
        """SIGTERM and wait; None if it exited cleanly (code 0), else what went wrong."""
        problem: str | None = None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                problem = f"aebd did not exit within {timeout_s:.0f} s of SIGTERM: killed"
        code = self.proc.returncode
        if problem is None and code != 0:
            problem = f"aebd exited with code {code} (see {self.log_path})"
        self._log.close()
        if self._cfg_path is not None:
            self._cfg_path.unlink(missing_ok=True)
        return problem

    def tail(self, n: int = 5) -> str:
        try:
            lines = self.log_path.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(lines[-n:])
