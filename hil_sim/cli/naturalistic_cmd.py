"""``hil_sim naturalistic run | synth``: real car-following episodes through aebd in shadow.

``run EPISODES``: every episode of the folder (docs/naturalistic.md) on the ICD bus, open
loop, one Dask task per episode; prints the table of events per hour and per 100 km and
writes ``OUT/episodes.parquet``, ``events.parquet``, ``summary.json``, ``report.html``.
The controller's configuration is the campaign file's ``[aebd]`` tables (default
``hil_sim/campaigns/naturalistic.toml``), then ``--config FILE`` (an aebd TOML), then each
``--set SECTION.KEY=VALUE`` (a TOML value). ``synth DIR`` writes synthetic episodes.

Exit codes: 0 done; 1 an episode failed; 2 usage, campaign or episode-folder error.
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path
from typing import Any

from hil_sim.cli.common import EXIT_FAIL, EXIT_OK, EXIT_USAGE, err

CAMPAIGNS = Path(__file__).resolve().parent.parent / "campaigns"
DEFAULT_CAMPAIGN = "naturalistic"
CAMPAIGN_KEYS = frozenset(
    {
        "name",
        "description",
        "controller",
        "profile",
        "loop",
        "sensor_period_s",
        "aebd",
    }
)
LOOPS = ("open", "closed")


def add_subparser(sub: Any) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "naturalistic", help="replay real car-following episodes through aebd in shadow"
    )
    nsub = p.add_subparsers(dest="naturalistic_command", metavar="ACTION")
    run = nsub.add_parser("run", help="every episode of a folder, open loop on the ICD bus")
    run.add_argument("episodes", type=Path, metavar="EPISODES", help="folder (or one file)")
    run.add_argument("--out", type=Path, metavar="DIR", help="default: campaign_out/NAME")
    run.add_argument("--campaign", metavar="FILE|NAME", default=DEFAULT_CAMPAIGN)
    run.add_argument("--config", type=Path, metavar="FILE", help="an aebd configuration")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="one controller setting (TOML value), e.g. activation.enabled=false",
    )
    run.add_argument(
        "--profile",
        metavar="NAME",
        help="vehicle profile: icd (default), toyota (radar tracks), kona (SCC11)",
    )
    run.add_argument(
        "--loop",
        choices=LOOPS,
        help="open (default): aebd in shadow; closed: the plant, a driver model, aebd brakes",
    )
    run.add_argument(
        "--every",
        type=int,
        default=1,
        metavar="N",
        help="every N-th episode in name order only (a subset of a large set)",
    )
    run.add_argument("--workers", type=int, metavar="N", help="0: in this process, no Dask")
    run.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler")
    run.add_argument("--no-report", action="store_true", help="do not write report.html")
    run.set_defaults(func=_run)
    syn = nsub.add_parser("synth", help="write synthetic episodes (one per kind) to DIR/pairs")
    syn.add_argument("dir", type=Path, metavar="DIR")
    syn.add_argument("--seed", type=int, default=0)
    syn.set_defaults(func=_synth)


def load_campaign(name: str) -> dict[str, Any]:
    """The campaign file (a path, or a shipped name); ValueError (one line) if bad."""
    path = Path(name)
    if not path.is_file():
        path = CAMPAIGNS / f"{name}.toml"
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise ValueError(f"{name}: cannot read the campaign: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not TOML: {e}") from None
    for key in doc:
        if key not in CAMPAIGN_KEYS:
            raise ValueError(
                f"{path}: {key}: unknown key (allowed: {', '.join(sorted(CAMPAIGN_KEYS))})"
            )
    if not isinstance(doc.get("aebd", {}), dict):
        raise ValueError(f"{path}: aebd: must be tables of the controller's configuration")
    doc.setdefault("name", path.stem)
    return doc


def apply_setting(doc: dict[str, Any], setting: str) -> None:
    """``SECTION.KEY=VALUE`` into ``doc`` (ValueError, one line, if malformed)."""
    key, eq, text = setting.partition("=")
    parts = key.strip().split(".")
    if not eq or len(parts) < 2 or not all(parts):
        raise ValueError(f"--set {setting}: expected SECTION.KEY=VALUE")
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()  # a bare word: a string
    table = doc
    for part in parts[:-1]:
        nxt = table.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ValueError(f"--set {setting}: {part} is not a table")
        table = nxt
    table[parts[-1]] = value


def controller_doc(args: argparse.Namespace, campaign: dict[str, Any]) -> dict[str, Any]:
    doc: dict[str, Any] = {k: dict(v) for k, v in campaign.get("aebd", {}).items()}
    if args.config is not None:
        try:
            extra = tomllib.loads(args.config.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as e:
            raise ValueError(f"{args.config}: cannot read the configuration: {e}") from None
        for section, table in extra.items():
            if isinstance(table, dict):
                doc.setdefault(section, {}).update(table)
    for setting in args.set:
        apply_setting(doc, setting)
    return doc


def loop_spec(args: argparse.Namespace, campaign: dict[str, Any]) -> Any:
    """The run's :class:`LoopSpec` from the options, then the campaign file; ValueError
    (one line) on a bad profile or loop."""
    from hil_sim.naturalistic.campaign import LoopSpec
    from hil_sim.naturalistic.loop import profile_name

    profile = str(args.profile or campaign.get("profile", "icd"))
    profile_name(profile)
    loop = str(args.loop or campaign.get("loop", "open"))
    if loop not in LOOPS:
        raise ValueError(f"loop = {loop!r}: must be one of {', '.join(LOOPS)}")
    return LoopSpec(
        profile,
        loop == "closed",
        str(campaign.get("controller", "aebd")),
        float(campaign.get("sensor_period_s", 0.01)),
    )


def _check(doc: dict[str, Any], spec: Any) -> None:
    """Validate the configuration (and the car plugin) once, here (one line), before any
    episode runs."""
    from hil_sim.campaign.controller import load_controller
    from hil_sim.naturalistic.loop import profile_name
    from hil_sim.pairbus import PairBus

    a, b = PairBus.pair("preflight")
    try:
        load_controller(spec.controller)(b, doc)
    finally:
        a.shutdown()
        b.shutdown()
    name = profile_name(spec.profile)
    if name != "icd":
        from aebd.vehicles import load_profile

        vehicle = load_profile(name)
        pairs = {role: PairBus.pair(f"preflight-{role}") for role in vehicle.channels}
        try:
            pump = load_controller(spec.controller)(
                {r: p[1] for r, p in pairs.items()},  # type: ignore[arg-type]
                doc,
                vehicle=name,  # type: ignore[call-arg]
            )
            close = getattr(pump, "close", None)
            if callable(close):
                close()
        finally:
            for x, y in pairs.values():
                x.shutdown()
                y.shutdown()


def format_table(summary: dict[str, Any]) -> str:
    from hil_sim.naturalistic.events import KINDS

    lines = [
        f"{summary['episodes']} episodes, {summary['hours']:.2f} h, {summary['km']:.1f} km; "
        f"braking {summary['braking_s']:.1f} s "
        f"({100 * summary['braking_share']:.3f} % of the time)",
        "| event | count | per hour | per 100 km | human agreed | not agreed per 100 km |",
        "|---|---|---|---|---|---|",
    ]
    for kind in KINDS:
        k = kind.lower()
        lines.append(
            f"| {kind} | {summary[k]} | {summary[f'{k}_per_h']} | {summary[f'{k}_per_100km']} "
            f"| {summary[f'{k}_agreed']} | {summary[f'{k}_unagreed_per_100km']} |"
        )
    return "\n".join(lines)


def format_comfort(c: dict[str, Any]) -> str:
    """The closed loop's set row against the human's own run (comfort.comfort_totals)."""
    return "\n".join(
        [
            f"closed loop: {c['episodes']} episodes, {c['collisions']} collisions, aebd braked "
            f"in {c['episodes_braked']} ({c['aeb_braking_s']} s); smallest gap "
            f"{c['min_gap_m']} m (human {c['human_min_gap_m']} m), largest speed loss "
            f"{c['max_speed_loss_mps']} m/s",
            "| comfort | closed loop max | human max | closed loop median | human median |",
            "|---|---|---|---|---|",
            *(
                f"| {label} | {c[f'{k}_max']} | {c[f'human_{k}_max']} | {c[f'{k}_median']} "
                f"| {c[f'human_{k}_median']} |"
                for label, k in (
                    ("peak jerk, m/s^3 (episode)", "peak_jerk_mps3"),
                    ("peak decel, m/s^2 (episode)", "peak_decel_mps2"),
                    ("peak jerk, m/s^3 (aebd brakings)", "braking_peak_jerk_mps3"),
                    ("peak decel, m/s^2 (aebd brakings)", "braking_peak_decel_mps2"),
                )
            ),
        ]
    )


def _run(args: argparse.Namespace) -> int:
    from hil_sim.naturalistic.campaign import run_naturalistic
    from hil_sim.naturalistic.episode import EpisodeError

    try:
        campaign = load_campaign(args.campaign)
        doc = controller_doc(args, campaign)
        spec = loop_spec(args, campaign)
        if args.every < 1:
            raise ValueError(f"--every {args.every}: must be at least 1")
        _check(doc, spec)
    except (ValueError, LookupError) as e:
        err(str(e).splitlines()[0] if str(e) else type(e).__name__)
        return EXIT_USAGE
    out = args.out or Path("campaign_out") / str(campaign["name"])
    try:
        summary = run_naturalistic(
            args.episodes,
            out,
            doc,
            spec,
            workers=args.workers,
            scheduler=args.scheduler,
            every=args.every,
        )
    except EpisodeError as e:
        err(str(e))
        return EXIT_USAGE
    print(format_table(summary))
    if "comfort" in summary:
        print(format_comfort(summary["comfort"]))
    print(
        f"replay: {summary['cpu_s']:.1f} CPU s for {summary['hours'] * 3600:.0f} s of driving "
        f"({summary['x_realtime_per_cpu']}x real time per CPU), wall {summary['wall_s']} s "
        f"on {summary['workers'] or 'no'} workers; "
        f"{summary['episodes_per_cpu_s']} episodes per CPU s; results in {out}"
    )
    if not args.no_report:
        from hil_sim.naturalistic.report import write_report

        print(f"report: {write_report(out)}")
    return EXIT_FAIL if summary["errors"] else EXIT_OK


def _synth(args: argparse.Namespace) -> int:
    from hil_sim.naturalistic.synth import write_set

    for path in write_set(args.dir, seed=args.seed):
        print(path)
    return EXIT_OK
