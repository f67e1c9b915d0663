"""``nip-twin`` sub-commands on recordings: replay against the twin, bag info, bag recover."""

from __future__ import annotations

import json
import sys

from ..params import NipParameters, ParameterError
from .args import InputPath, Number, OutputPath, TopicName


def cmd_replay(args) -> int:
    """Offline replay of a recording against the twin (nip_twin.twin_replay)."""
    from ..twin_replay import format_report, plot_replay, replay_against_twin, residuals_table

    base = NipParameters.from_yaml(args.config) if args.config else None
    if args.table:
        if args.json or args.plot or args.topics or args.kick_m is not None:
            raise ParameterError("--table takes only BAG paths (and --config), not --json, --plot, "
                                 "--topics or --kick-m")
        print(residuals_table(args.path, base_params=base))
        return 0
    if len(args.path) != 1:
        raise ParameterError(f"{len(args.path)} recordings given: replay takes one BAG (or --table for several)")
    rep, traces = replay_against_twin(args.path[0], base_params=base, topics=args.topics,
                                      kick_m=args.kick_m, keep_traces=True)
    if args.plot:
        plot_replay(rep, traces, args.plot)
    print(json.dumps(rep.as_dict(), indent=2) if args.json else format_report(rep))
    if args.plot and not args.json:
        print(f"wrote {args.plot}")
    return 0


def cmd_bag_info(args) -> int:
    """Topics, types, message counts, offered QoS and problems of a recording."""
    from ..bags import BagReader

    info = BagReader(args.path).info()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{info['path']}: {'complete' if info['complete'] else 'INCOMPLETE'} bag, "
          f"{len(info['files'])} file(s): {', '.join(info['files'])}")
    for name, t in sorted(info["topics"].items()):
        qos = ", ".join(f"{q.get('reliability', '?')}/{q.get('durability', '?')}" for q in t["offered_qos"])
        print(f"  {name:32s} {t['msgtype']:40s} {t['count']:8d} messages"
              + (f"  (QoS {qos})" if qos else ""))
    for p in info["problems"]:
        print(f"problem: {p}")
    return 0


def cmd_bag_recover(args) -> int:
    """Rewrite an unfinished/truncated recording as a complete bag."""
    from ..bags import recover

    dst, n, problems = recover(args.src, args.dst)
    for p in problems:
        print(f"note: {p}", file=sys.stderr)
    print(f"recovered {n} messages into {dst}")
    return 0


def register(sub) -> None:
    bag_path = InputPath("any")

    sp = sub.add_parser("replay", help="replay a recording (bag) against the twin: residuals, regime")
    sp.add_argument("path", nargs="+", type=bag_path,
                    help="rosbag2 directory (MCAP) or .mcap file (several with --table)")
    sp.add_argument("--table", action="store_true",
                    help="markdown table of the residuals of each BAG, all topics and force only (docs/bags.md)")
    sp.add_argument("--config", type=InputPath("file"), help="twin parameters (default: packaged); the "
                    "operating point comes from the recording's operating_point messages when present")
    sp.add_argument("--topics", nargs="+", type=TopicName(), help="use only these topics (e.g. a force topic)")
    sp.add_argument("--kick-m", dest="kick_m", type=Number(-0.05, 0.05, low_open=True, high_open=True, unit="m"),
                    help="force-only recordings: initial x1 of the twin [m] (default: the x1 whose contact "
                    "force equals the first recorded force)")
    sp.add_argument("--json", action="store_true", help="JSON output (SI)")
    sp.add_argument("--plot", type=OutputPath((".png",)), help="write a figure (PNG)")
    sp.set_defaults(func=cmd_replay)

    bag = sub.add_parser("bag", help="recordings: info, recovery").add_subparsers(dest="bag_command",
                                                                                  required=True)
    sp = bag.add_parser("info", help="topics, types, counts, QoS and problems of a recording")
    sp.add_argument("path", type=bag_path, help="rosbag2 directory (MCAP) or .mcap file")
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_bag_info)
    sp = bag.add_parser("recover", help="rewrite an unfinished/truncated recording as a complete bag")
    sp.add_argument("src", type=bag_path, help="the recording (read, not modified)")
    sp.add_argument("dst", nargs="?", type=OutputPath(folder=True),
                    help="the new bag (default SRC-recovered; must not exist)")
    sp.set_defaults(func=cmd_bag_recover)
