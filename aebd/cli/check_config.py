"""``aebd check-config FILE``: validate a configuration without touching the bus."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from aebd.config import AebdConfig, ConfigError, load_config


def add_subparser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "check-config",
        help="validate a configuration file",
        description="Print OK and a summary (exit 0), or one line per error (exit 2). "
        "With --vehicle, also check the vehicle profile against its DBCs.",
    )
    p.add_argument("file", type=Path, metavar="FILE", nargs="?")
    p.add_argument(
        "--vehicle",
        metavar="NAME|FILE",
        help="a vehicle profile (aebd vehicles lists the shipped ones) to check with its DBCs",
    )
    p.set_defaults(func=_check)


def summary(config: AebdConfig) -> list[str]:
    bus = config.bus
    alg = config.controller.algorithm
    veh = config.controller.vehicle
    return [
        f"bus: interface={bus.interface or '(unset)'} channel={bus.channel or '(unset)'} "
        f"clock={bus.clock} bus_args={dict(bus.bus_args)}",
        f"inputs: radar_period_s={config.inputs.radar_period_s:g}",
        f"runtime: status every {config.runtime.status_period_cycles} cycles, spin margin "
        f"{config.runtime.spin_margin_us} us, realtime_priority="
        f"{config.runtime.realtime_priority}, mlock={config.runtime.mlock}, "
        f"gc_freeze={config.runtime.gc_freeze}, log_level={config.runtime.log_level}, "
        f"trigger={config.runtime.trigger}",
        f"algorithm: ttc_brake_s={alg.ttc_brake_s:g} ttc_emerg_s={alg.ttc_emerg_s:g} "
        f"control_period_s={alg.control_period_s:g} pressure_profile={alg.pressure_profile} "
        f"profile={config.profile}",
        f"vehicle: mass_kg={veh.mass_kg:g} rolling_radius_m={veh.rolling_radius_m:g}",
    ]


def _check(args: argparse.Namespace) -> int:
    if args.file is None and args.vehicle is None:
        print(
            "aebd check-config: error: give a FILE, --vehicle NAME|FILE, or both", file=sys.stderr
        )
        return 2
    status = 0 if args.vehicle is None else _check_vehicle(args.vehicle)
    config = AebdConfig()
    if args.file is not None:
        try:
            config = load_config(args.file)
        except ConfigError as err:
            for line in err.errors:
                print(line, file=sys.stderr)
            return 2
        print(f"OK {args.file}")
        for line in summary(config):
            print(f"  {line}")
    if args.vehicle is not None and status == 0:
        print(f"  {car_estimator(config, args.vehicle)}")
    return status


def car_estimator(config: AebdConfig, vehicle: str) -> str:
    """The lead-state estimator as the car's input stage sets it from ``config`` (a car
    fills in its own defaults for the keys the configuration does not set:
    docs/algorithm.md 10.5)."""
    from aebd.codec import load_database
    from aebd.runtime.vehicle_setup import vehicle_stages
    from aebd.vehicles import load_profile

    stage = vehicle_stages(
        config, load_database(), load_profile(vehicle), transmitting=False, bus_clock=False
    )[0]
    est = stage.core_params(config.controller, config.estimator_keys).estimator
    if not est.active:
        return (
            "estimator on this car: bypassed (the paper's path; the relative acceleration "
            'from the bus, or with mode = "off" from the input stage\'s lead filter)'
        )
    return (
        f"estimator on this car: on, accel_reported={str(est.accel_reported).lower()} "
        f"gap_std_m={est.gap_std_m:g} rel_speed_std_mps={est.rel_speed_std_mps:g} "
        f"latency_s={est.latency_s:g} ego_accel_filter_s={est.ego_accel_filter_s:g} "
        f"partial_max_jerk_mps3={est.partial_max_jerk_mps3:g} "
        f"partial_max_decel_mps2={est.partial_max_decel_mps2:g} (docs/algorithm.md 10.5)"
    )


def _check_vehicle(name_or_path: str) -> int:
    from aebd.cli.vehicles import check_vehicle

    ok_lines, warnings, problems = check_vehicle(name_or_path)
    for line in warnings + problems:
        print(line, file=sys.stderr)
    if problems:
        return 2
    for line in ok_lines:
        print(line)
    return 0
