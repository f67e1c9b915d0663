"""``nip-twin`` sub-commands on recordings: replay against the twin, bag info, bag recover."""

from __future__ import annotations

import sys

from ..jsonout import dumps
from ..params import NipParameters, ParameterError
from .args import (InputPath, Number, OutputPath, TopicName, add_json_flag, add_parameter_flags, add_range_flag,
                   check_range_pair, load_parameters)


class SignalSelection(TopicName):
    """``TOPIC:FIELD`` (``TOPIC:-FIELD`` negated): a topic name and a field path
    (nip_twin.bags.selection.FieldRef)."""

    __name__ = "TOPIC:FIELD"

    def __call__(self, text: str) -> str:
        import argparse

        from ..signals import SignalError
        from ..bags.selection import FieldRef

        topic, sep, _ = text.partition(":")
        try:
            if not sep:
                raise SignalError(f"{text!r} is not TOPIC:FIELD (e.g. /plant/nip/force:wrench.force.z)")
            super().__call__(topic)
            FieldRef.parse(text)
        except (SignalError, argparse.ArgumentTypeError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    def bad_values(self) -> list[str]:
        return ["", "/plant/nip/force", "/plant/nip/force:", ":wrench.force.z", "/9lives:data",
                "/plant/nip/force:wrench..z", "/plant/nip/force:--x"]


#: The plant-selection flags of ``replay`` (dest names), and what they are given to.
_SELECTION = ("signal", "x1", "x2", "force", "unit", "sign", "force_unit", "force_sign", "speed",
              "speed_unit", "load", "load_unit", "time", "sample_rate_Hz")


def selection_from_args(args):
    """The plant selection of the command line, or None (the choice by type)."""
    from ..bags.selection import Selection

    given = {k: getattr(args, k) for k in _SELECTION if getattr(args, k, None) is not None}
    if not (given.keys() & {"signal", "x1", "force"}):
        if "x2" in given:
            raise ParameterError("--x2 goes with --x1 (roll 1's signal: the replay analyses x1 - x2)")
        if given:
            flags = ", ".join("--" + k.replace("_", "-").replace("-Hz", "-hz") for k in sorted(given))
            raise ParameterError(f"{flags}: {'it selects' if len(given) == 1 else 'they select'} nothing without "
                                 "a signal: give --signal, --x1 or --force too (without any of them the "
                                 "signals are chosen by type)")
        return None
    for k in ("sign", "force_sign"):
        if k in given:
            given[k] = float(given[k])
    return Selection(**given)


def cmd_replay(args) -> int:
    """Offline replay of a recording against the twin (nip_twin.replay: the project's own
    recordings chosen by type, or a plant recording read by a selection; one code path)."""
    from ..replay import replay_plant, replay_recording
    from ..replay.figures import plot_replay, residuals_table

    sel = selection_from_args(args)
    changes = {k: getattr(args, k) for k in ("speed_mpm", "thickness_mm", "hold") if getattr(args, k) is not None}
    if sel is not None and sel.speed and "speed_mpm" in changes:
        raise ParameterError("--speed-mpm and --speed both given: the speed comes from one of them")
    base = load_parameters(args) if (args.config or args.set or changes) else None
    if args.table:
        if sel is not None or args.json or args.plot or args.topics:
            raise ParameterError("--table takes only BAG paths (and --config), not a plant selection, --json, "
                                 "--plot or --topics")
        print(residuals_table(args.path, base_params=base))
        return 0
    if sel is not None:
        if args.topics:
            raise ParameterError("a plant selection (--signal/--x1/--force) takes no --topics")
        run = lambda q, traces=False: replay_plant(_one(args.path), sel, base_params=q,  # noqa: E731
                                                   keep_traces=traces)
    else:
        run = lambda q, traces=False: replay_recording(_one(args.path), base_params=q,  # noqa: E731
                                                       topics=args.topics, keep_traces=traces)
    rep, traces = run(base, True)
    if args.plot:
        plot_replay(rep, traces, args.plot)
    other = _compare(args, run)
    _print_replay(args, rep, other)
    if args.plot and not args.json:
        print(f"wrote {args.plot}")
    return 0


def _compare(args, replay):
    """The same replay with the --compare parameters (e.g. the default twin beside a fitted
    one): (label, report), or None."""
    if args.compare is None:
        return None
    if args.compare == "default":
        return "the default parameters", replay(NipParameters.default())
    return str(args.compare), replay(NipParameters.from_yaml(args.compare))


_RESIDUALS = ("innovation_ratio", "model_mismatch", "rms_x1_residual_m", "rms_force_residual_N", "twin_amplitude",
              "twin_growth_rate_per_s", "predicted_growth_rate_per_s")


def _print_replay(args, rep, other) -> None:
    from ..replay import format_report

    if args.json:
        out = rep.as_dict()
        if other is not None:
            out["compared_with"] = {"parameters": other[0], **{k: getattr(other[1], k, None) for k in _RESIDUALS}}
        print(dumps(out))
        return
    print(format_report(rep))
    if other is not None:
        label, o = other
        print(f"beside the twin of {label}:")
        for k in _RESIDUALS:
            a, b = getattr(rep, k, None), getattr(o, k, None)
            if isinstance(a, bool) or isinstance(b, bool):
                print(f"  {k:30s} {str(a):>12s}  (this twin)   {str(b):>12s}  ({label})")
            elif a is not None and b is not None:
                print(f"  {k:30s} {a:12.5g}  (this twin)   {b:12.5g}  ({label})")


def _one(paths):
    if len(paths) != 1:
        raise ParameterError(f"{len(paths)} recordings given: replay takes one BAG (or --table for several)")
    return paths[0]


def cmd_inspect(args) -> int:
    """Topics, types, counts, rates, numeric fields (range, nip-band share), a suggestion."""
    from ..bags.inspect import format_inspection, inspect_recording

    band = check_range_pair("--band-hz", args.band_hz) if args.band_hz else (20.0, 300.0)
    info = inspect_recording(args.path, band_Hz=band)
    print(dumps(info) if args.json else format_inspection(info))
    return 0


def cmd_bag_info(args) -> int:
    """Topics, types, message counts, offered QoS and problems of a recording."""
    from ..bags import BagReader
    from ..bags.gaps import format_gaps

    reader = BagReader(args.path)
    info = reader.info()
    info["complete"], why = completeness(reader, info)
    info["incomplete_because"] = why
    if args.json:
        print(dumps(info))
        return 0
    print(f"{info['path']}: {'complete' if info['complete'] else 'INCOMPLETE'} bag, "
          f"{len(info['files'])} file(s): {', '.join(info['files'])}")
    for name, t in sorted(info["topics"].items()):
        qos = ", ".join(f"{q.get('reliability', '?')}/{q.get('durability', '?')}" for q in t["offered_qos"])
        print(f"  {name:32s} {t['msgtype']:40s} {t['count']:8d} messages"
              + (f"  (QoS {qos})" if qos else ""))
    print("\n".join(format_gaps(args.path)))
    for p in info["problems"]:
        print(f"problem: {p}")
    for w in why:
        print(f"incomplete: {w}")
    return 0


def completeness(reader, info: dict) -> tuple[bool, list[str]]:
    """Whether a recording read is a complete bag, and why not: a metadata.yaml (closed by
    its writer), no problem while reading (a truncated or damaged .mcap), and as many
    messages of each topic as metadata.yaml states (an .mcap cut short or swapped keeps its
    metadata.yaml)."""
    why = []
    if not reader.complete:
        why.append("no metadata.yaml: the recording was not closed" if reader.path.is_dir()
                   else "a bare .mcap file (no metadata.yaml)")
    if info["problems"]:
        why.append(f"{len(info['problems'])} problem(s) while reading (below)")
    meta = (reader.metadata or {}).get("rosbag2_bagfile_information", {})
    stated = {t.get("topic_metadata", {}).get("name"): t.get("message_count")
              for t in meta.get("topics_with_message_count") or [] if isinstance(t, dict)}
    for name, count in sorted(stated.items()):
        got = info["topics"].get(name, {}).get("count", 0)
        if isinstance(count, int) and count != got:
            why.append(f"{name}: {got} messages read, metadata.yaml states {count}")
    return not why, why


def cmd_bag_recover(args) -> int:
    """Rewrite an unfinished/truncated recording as a complete bag."""
    from ..bags import recover

    dst, n, problems = recover(args.src, args.dst)
    for p in problems:
        print(f"note: {p}", file=sys.stderr)
    print(f"recovered {n} messages into {dst}")
    return 0


def add_selection_flags(sp) -> None:
    """The plant selection of ``replay`` (nip_twin.bags.selection; docs/bags.md)."""
    from ..bags.selection import ROLE_UNITS, TIME_CHOICES

    g = sp.add_argument_group("plant selection (any message type: TOPIC:FIELD, TOPIC:-FIELD negated; "
                              "without --signal/--x1/--force the signals are chosen by type). A field's unit "
                              "defaults to SI (m, m/s, N), as a ROS message's fields are (REP-103); say "
                              "--unit/--speed-unit/--load-unit for anything else. Flags and parameters that "
                              "carry their unit in the name (--speed-mpm, speed_mpm) use that unit")
    sel = SignalSelection()
    g.add_argument("--signal", type=sel, help="the one signal: a force (--unit N/kN) or roll 1's displacement, "
                   "velocity or acceleration (--unit m ... g)")
    g.add_argument("--x1", type=sel, help="roll 1's displacement (velocity, acceleration) in --unit")
    g.add_argument("--x2", type=sel, help="roll 2's, same unit: the replay analyses x1 - x2")
    g.add_argument("--unit", choices=ROLE_UNITS["signal"], help="unit of --signal/--x1/--x2 (default m; N for a "
                   "--signal whose field or type says force)")
    g.add_argument("--sign", choices=("1", "-1"), help="multiplies --signal/--x1/--x2 (default 1)")
    g.add_argument("--force", type=sel, help="the contact force")
    g.add_argument("--force-unit", dest="force_unit", choices=ROLE_UNITS["force"], help="default N")
    g.add_argument("--force-sign", dest="force_sign", choices=("1", "-1"), help="default 1")
    g.add_argument("--speed", type=sel, help="the surface speed (a change applies from its stamp)")
    g.add_argument("--speed-unit", dest="speed_unit", choices=ROLE_UNITS["speed"], help="default m/s (SI, as the field's)")
    g.add_argument("--load", type=sel, help="the nominal nip force N0 (a change applies from its stamp)")
    g.add_argument("--load-unit", dest="load_unit", choices=ROLE_UNITS["load"], help="default N (SI, as the field's)")
    g.add_argument("--time", choices=TIME_CHOICES, help="header: header.stamp; log: the recording's log time; "
                   "auto (default): the stamp where the messages have one")
    g.add_argument("--sample-rate-hz", dest="sample_rate_Hz", type=Number(0.0, 1e6, low_open=True, unit="Hz"),
                   help="the configured rate; the measured one must be within 2 %%")


class _CompareArg(InputPath):
    """A parameter file, or ``default`` (the packaged parameters)."""

    def __init__(self) -> None:
        super().__init__("file")
        self.__name__ = "parameter file or 'default'"

    def __call__(self, text: str):
        return "default" if text == "default" else super().__call__(text)


def register(sub) -> None:
    bag_path = InputPath("any")

    sp = sub.add_parser("replay")
    sp.add_argument("path", nargs="+", type=bag_path,
                    help="rosbag2 directory (MCAP) or .mcap file (several with --table)")
    sp.add_argument("--table", action="store_true",
                    help="markdown table of the residuals of each BAG, all topics and force only (docs/bags.md)")
    add_parameter_flags(sp)
    sp.add_argument("--topics", nargs="+", type=TopicName(), help="use only these topics (e.g. a force topic)")
    sp.add_argument("--json", action="store_true", help="JSON output (SI)")
    sp.add_argument("--plot", type=OutputPath((".png",)), help="write a figure (PNG)")
    sp.add_argument("--compare", type=_CompareArg(), metavar="FILE|default",
                    help="also replay against the twin of these parameters (a parameter file, or 'default') "
                    "and print its residuals beside (e.g. a fitted twin against the default one)")
    add_selection_flags(sp)
    sp.set_defaults(func=cmd_replay)

    sp = sub.add_parser("inspect")
    sp.add_argument("path", type=bag_path, help="rosbag2 directory (MCAP) or .mcap file")
    add_range_flag(sp, "--band-hz", Number(0.0, 1e5, low_open=True, unit="Hz"), "the nip-mode band (default 20 300 Hz)")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_inspect)

    bag = sub.add_parser("bag").add_subparsers(dest="bag_command",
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
