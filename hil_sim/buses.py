"""Which bus to use: the command line's, or a default one for ``closed-loop`` and ``sweep``.

The default is socketcan ``vcan0`` where that interface exists and AF_CAN sockets work,
else python-can ``udp_multicast`` on this host (``hop_limit=0``) with a fresh IPv6 group and
port per run, so that parallel runs never hear each other.
"""

from __future__ import annotations

import os
import random
import socket
from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class BusSpec:
    interface: str
    channel: str
    bus_args: dict[str, object] = field(default_factory=dict)

    def cli_args(self) -> list[str]:
        """The same bus as ``--interface/--channel/--bus-arg`` for the other program."""
        out = ["--interface", self.interface, "--channel", self.channel]
        for key, value in self.bus_args.items():
            out += ["--bus-arg", f"{key}={value}"]
        return out

    def describe(self) -> str:
        extra = " ".join(f"{k}={v}" for k, v in self.bus_args.items())
        return f"{self.interface}:{self.channel}" + (f" ({extra})" if extra else "")


def vcan0_usable() -> bool:
    if not os.path.exists("/sys/class/net/vcan0"):
        return False
    af_can = getattr(socket, "AF_CAN", None)
    if af_can is None:
        return False
    try:
        s = socket.socket(af_can, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError:
        return False
    try:
        s.bind(("vcan0",))
    except OSError:
        return False
    finally:
        s.close()
    return True


def unique_udp_bus(rng: random.Random | None = None) -> BusSpec:
    r = rng or random.SystemRandom()
    group = f"ff15:7079:7468:6f6e:6465:6d6f:6d63:{r.randrange(1, 0xFFFF):x}"
    return BusSpec("udp_multicast", group, {"port": r.randrange(20000, 60000), "hop_limit": 0})


def default_bus() -> tuple[BusSpec, str]:
    """(bus, why) for a run that spawns its own daemon."""
    if vcan0_usable():
        return BusSpec("socketcan", "vcan0"), "socketcan vcan0 exists and AF_CAN works"
    return unique_udp_bus(), "no usable vcan0 (no AF_CAN or no vcan0): udp_multicast on this host"
