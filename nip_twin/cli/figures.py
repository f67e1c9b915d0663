"""``nip-twin`` sub-commands that draw: chart, bifurcation, report (PNG + JSON beside)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..params import NipParameters, ParameterError
from .args import (InputPath, Number, OutputPath, add_parameter_flags, add_range_flag,
                   check_range_pair, load_parameters, spec_number)
from .analysis import PAPER_SPEEDS_MPM, progress_bar


def _saved_fit(path) -> dict:
    """A saved fit (``nip-twin fit``'s OUT.fit.json): free names, u, covariance, fitted values."""
    import json

    try:
        saved = json.loads(Path(path).read_text())
        for key in ("free", "u", "covariance", "fitted"):
            saved[key]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ParameterError(f"--fit {path}: not a saved fit (nip-twin fit's OUT.fit.json): {exc}") from None
    return saved


def cmd_chart(args) -> int:
    from .. import plots
    from ..atomic import output_files
    from ..fit.result import sample_params
    from .args import require_damping

    if args.fit_samples is not None and not args.fit:
        raise ParameterError("--fit-samples goes with --fit (draws from a saved fit)")
    saved = _saved_fit(args.fit) if args.fit else None
    p = require_damping(load_parameters(args))
    if saved and not args.config:    # the fitted plant; --set and the flags still apply
        changes = dict(args.set or []) | {k: getattr(args, k) for k in ("thickness_mm", "hold")
                                          if getattr(args, k, None) is not None}
        p = NipParameters.from_mapping(saved["fitted"]).with_values(**changes)
    speeds = check_range_pair("--speed-range-mpm", args.speed_range_mpm)
    thicknesses = check_range_pair("--thickness-range-mm", args.thickness_range_mm)
    draws = None
    if saved:
        at = p.replace(**{n: saved["fitted"][n] for n in saved["free"]})
        draws = sample_params(saved["free"], saved["u"], saved["covariance"], at, args.fit_samples or 50)
    with progress_bar(args.n, "chart rows") as bar, output_files(args.out, args.out.with_suffix(".json")) as tmp:
        data = plots.chart_figure(p, tmp[0], speeds, thicknesses, n=args.n, progress=bar.update, draws=draws)
        plots.write_json(tmp[1], data)
    if data.get("aliasing_warning"):
        print(f"nip-twin chart: warning: {data['aliasing_warning']}", file=sys.stderr)
    print(f"wrote {args.out} and {Path(args.out).with_suffix('.json')}")
    return 0


def cmd_bifurcation(args) -> int:
    from .. import plots
    from ..atomic import output_files
    from .analysis import check_root_budget
    from .args import require_damping

    p = require_damping(load_parameters(args))
    check_root_budget(p)           # the diagram's Hopf points and orbits need the rightmost roots
    thicknesses = check_range_pair("--thickness-range-mm", args.thickness_range_mm)
    with progress_bar(args.n, "thicknesses") as bar:
        diagrams = plots.diagrams_for(p, [p.speed_mps * 60], thicknesses, n=args.n,
                                      duration_s=args.duration_s, progress=bar.update)
    with output_files(args.out, args.out.with_suffix(".json")) as tmp:
        plots.write_json(tmp[1], plots.bifurcation_figure(diagrams, tmp[0]))
    print(f"wrote {args.out} and {Path(args.out).with_suffix('.json')}")
    return 0


def cmd_report(args) -> int:
    from .. import plots
    from ..atomic import output_folder
    from .args import require_damping

    p = require_damping(load_parameters(args))
    speeds = PAPER_SPEEDS_MPM
    # written into a temporary folder, moved into --out when every figure is done
    with progress_bar(len(speeds) * args.n + len(speeds) + args.n_chart, "report") as bar, \
            output_folder(args.out, merge=True) as out:
        data = plots.chart_figure(p, out / "chart.png", n=args.n_chart, progress=bar.update)
        plots.write_json(out / "chart.json", data)
        diagrams = plots.diagrams_for(p, speeds, n=args.n, duration_s=args.duration_s, progress=bar.update)
        for name, subset in (("fig3", (480.0, 490.0, 510.0)), ("fig4", (510.0, 520.0, 540.0))):
            data = plots.bifurcation_figure({v: diagrams[v] for v in subset}, out / f"{name}_bifurcation.png",
                                            title=f"{name}: amplitude of x1 vs s (hold {p.hold})")
            plots.write_json(out / f"{name}_bifurcation.json", data)
        data = plots.time_history_figure(p, out / "fig5_time_histories.png", speeds, progress=bar.update)
        plots.write_json(out / "fig5_time_histories.json", data)
    print(f"wrote {args.out}/chart.png, fig3_bifurcation.png, fig4_bifurcation.png, fig5_time_histories.png (+ .json)")
    return 0


def register(sub) -> None:
    speed, thickness = spec_number("speed_mpm"), spec_number("thickness_mm")
    duration = Number(0.0, 3600.0, low_open=True, unit="s")

    sp = sub.add_parser("chart")
    add_parameter_flags(sp, flags=("thickness_mm", "hold"), ignores=("speed_mpm",))
    sp.add_argument("--out", type=OutputPath((".png",)), required=True, help="PNG file (JSON beside it)")
    sp.add_argument("--n", type=Number(2, 2000, integer=True), default=200, help="grid points per axis (default 200)")
    add_range_flag(sp, "--speed-range-mpm", speed,
                   "speed axis [m/min] (default 450 570)", default=[450.0, 570.0])
    add_range_flag(sp, "--thickness-range-mm", thickness,
                   "thickness axis [mm] (default 0.7 1.4)", default=[0.7, 1.4])
    sp.add_argument("--fit", type=InputPath("file"), help="a saved fit (nip-twin fit's OUT.fit.json): the fitted "
                    "plant's chart with its uncertain boundary (5 %% / 95 %% of the draws unstable)")
    sp.add_argument("--fit-samples", dest="fit_samples", type=Number(2, 1000, integer=True),
                    help="draws from the fit for --fit (default 50)")
    sp.set_defaults(func=cmd_chart)

    sp = sub.add_parser("bifurcation")
    add_parameter_flags(sp, flags=("speed_mpm", "hold"), ignores=("thickness_mm",))
    sp.add_argument("--out", type=OutputPath((".png",)), required=True, help="PNG file (JSON beside it)")
    sp.add_argument("--n", type=Number(2, 500, integer=True), default=29, help="thicknesses simulated (default 29)")
    add_range_flag(sp, "--thickness-range-mm", thickness,
                   "thickness axis [mm] (default 0.7 1.4)", default=[0.7, 1.4])
    sp.add_argument("--duration-s", dest="duration_s", type=duration, default=60.0,
                    help="simulated time per run [s] (default 60)")
    sp.set_defaults(func=cmd_bifurcation)

    sp = sub.add_parser("report")
    add_parameter_flags(sp, flags=("thickness_mm", "hold"), ignores=("speed_mpm",))
    sp.add_argument("--out", type=OutputPath(folder=True), required=True, help="output folder (made if missing)")
    sp.add_argument("--n", type=Number(2, 500, integer=True), default=29,
                    help="thicknesses per bifurcation diagram (default 29)")
    sp.add_argument("--n-chart", dest="n_chart", type=Number(2, 2000, integer=True), default=200,
                    help="chart grid per axis (default 200)")
    sp.add_argument("--duration-s", dest="duration_s", type=duration, default=60.0,
                    help="simulated time per run [s] (default 60)")
    sp.set_defaults(func=cmd_report)
