"""Plot an MCAP recording headless (matplotlib, Agg): what aebd believed (the cycle channel)
beside the plant's truth (``/hil_sim/truth``, when the file has it).

    .venv/bin/python tools/plot_mcap.py RUN.mcap OUT.png

Panels: TTC* (capped at 25.5 s) and the state; the pressure requested (p_cmd) beside the
plant's brake pressure; the gap aebd used beside the true gap; the ego speed believed
beside the true one. Prints one line per channel: its message count and time span.
docs/see-it.md's figure is this script on ``hil_sim closed-loop --scenario paper_full
--mcap`` (the paper's Fig. 12 run).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from aebd.icd import AebState

CYCLE = "/aebd/cycle"
TRUTH = "/hil_sim/truth"


def read_channels(path: Path) -> dict[str, list[dict[str, Any]]]:
    """topic -> the decoded JSON messages, in log-time order."""
    from mcap.reader import make_reader

    out: dict[str, list[dict[str, Any]]] = defaultdict(list)
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                out[channel.topic].append(json.loads(message.data))
    return dict(out)


def plot(channels: dict[str, list[dict[str, Any]]], out: Path, title: str = "") -> int:
    """Write the figure; the number of cycle messages plotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cyc = channels.get(CYCLE, [])
    truth = channels.get(TRUTH, [])
    if not cyc:
        raise SystemExit(f"plot_mcap: no {CYCLE} channel in the file")
    t = [m["t_s"] for m in cyc]
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax = axes[0]
    ax.plot(t, [m["ttc_star_capped_s"] for m in cyc], label="TTC* (aebd)")
    ax.set_ylabel("TTC* [s]")
    ax.set_ylim(0, 10)
    ax2 = ax.twinx()
    ax2.step(t, [AebState[m["state"]].value for m in cyc], where="post", color="C3", lw=1)
    ax2.set_yticks([s.value for s in AebState], [s.name for s in AebState], fontsize=7)
    ax.legend(loc="upper right")
    tt = [m["t_s"] for m in truth]
    # panel: aebd's series (step or line), then the truth's (key, style, label) beside it
    panels: list[tuple[str, list[float], bool, list[tuple[str, str, str]]]] = [
        (
            "pressure [MPa]",
            [m["command"]["p_cmd_mpa"] for m in cyc],
            True,
            [("pressure_mpa", "-", "brake pressure (plant)")],
        ),
        ("gap [m]", [m["lead"]["gap_m"] for m in cyc], False, [("gap_m", "--", "gap (truth)")]),
        (
            "speed [m/s]",
            [m["ego"]["speed_mps"] for m in cyc],
            False,
            [
                ("ego_speed_mps", "--", "ego speed (truth)"),
                ("lead_speed_mps", ":", "lead speed (truth)"),
            ],
        ),
    ]
    for ax, (ylabel, belief, step, truths) in zip(axes[1:], panels, strict=True):
        name = ylabel.split(" [")[0]
        if step:
            ax.step(t, belief, where="post", label="p_cmd (aebd)")
        else:
            ax.plot(t, belief, label=f"{'ego speed' if name == 'speed' else name} (aebd)")
        for key, style, label in truths if truth else []:
            ax.plot(tt, [m[key] for m in truth], style, label=label)
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper right")
    axes[3].set_xlabel("t [s]")
    fig.suptitle(title or "aebd MCAP recording")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return len(cyc)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else "")
    ap.add_argument("mcap", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--title", default="")
    args = ap.parse_args(argv)
    channels = read_channels(args.mcap)
    for topic, msgs in sorted(channels.items()):
        span = f"{msgs[0]['t_s']:.3f} to {msgs[-1]['t_s']:.3f} s" if msgs else "-"
        print(f"{topic}: {len(msgs)} messages, {span}")
    n = plot(channels, args.out, args.title or args.mcap.name)
    print(f"plot_mcap: {n} cycle messages plotted to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
