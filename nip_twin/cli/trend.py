"""``nip-twin trend BAG... | FOLDER``: recordings of days or weeks against time, and when the
margin reaches zero (nip_twin.trend; docs/monitor.md, "The trend")."""

from __future__ import annotations

from pathlib import Path

from ..jsonout import dumps
from ..params import ParameterError
from .args import InputPath, OutputPath, add_json_flag, add_parameter_flags, load_parameters


def _recordings(paths) -> list[Path]:
    """Each BAG as given; a FOLDER that is not itself a bag: the bags (folders with a
    metadata.yaml, or .mcap files) directly inside it, by name."""
    out = []
    for p in paths:
        if p.is_dir() and not (p / "metadata.yaml").exists() and not any(p.glob("*.mcap")):
            inside = sorted(q for q in p.iterdir()
                            if (q.is_dir() and (q / "metadata.yaml").exists()) or q.suffix == ".mcap")
            if not inside:
                raise ParameterError(f"{p}: neither a recording nor a folder of recordings")
            out += inside
        else:
            out.append(p)
    return out


def cmd_trend(args) -> int:
    """Per recording: time, operating point, growth rate, amplitude, frequency, mark spacing,
    the twin's margin (and a fit's parameters); a forecast where the margin shrinks steadily."""
    from .. import trend

    base = load_parameters(args)
    paths = _recordings(args.paths)
    fits = [trend.load_fit(f) for f in (args.fit or [])]
    if fits and len(fits) != len(paths):
        raise ParameterError(f"--fit given {len(fits)} time(s) for {len(paths)} recording(s): "
                             "give one saved fit per recording, in the same order")
    points = [trend.trend_point(p, base, fits[i] if fits else None) for i, p in enumerate(paths)]
    fcs = trend.forecasts(points)
    if args.plot:
        trend.plot_trend(points, fcs, args.plot)
    if args.json:
        print(dumps({"recordings": [p.as_dict() for p in sorted(points, key=lambda p: p.time_s)],
                     "forecasts": [f.as_dict() for f in fcs]}))
    else:
        print(trend.format_table(points, fcs))
    return 0


def register(sub) -> None:
    sp = sub.add_parser("trend")
    sp.add_argument("paths", metavar="BAG", nargs="+", type=InputPath("any"),
                    help="recordings (rosbag2 folders or .mcap files), or a folder holding them")
    add_parameter_flags(sp, flags=(), ignores=("speed_mpm", "thickness_mm"))
    sp.add_argument("--fit", action="append", type=InputPath("file"), metavar="X.fit.json",
                    help="a saved fit (nip-twin fit's OUT.fit.json) per recording, in order (repeat): "
                    "the twin is the fitted one and its parameters are reported with 95 %% intervals")
    add_json_flag(sp)
    sp.add_argument("--plot", type=OutputPath((".png",)), help="figure against time (PNG)")
    sp.set_defaults(func=cmd_trend)
