"""``nip-twin``: command line of the numerical core (no ROS needed).

Sub-commands::

    nip-twin params [--config F] [--json]
    nip-twin simulate --speed-mpm V --thickness-mm S --duration-s T [--kick-m X] --out run.npz|run.csv
    nip-twin calibration [--config F] [--json]     # rightmost roots at the paper's speeds
    nip-twin normal-form --speed-mpm V [--near-mm S] [--json]
    nip-twin stability --speed-mpm V [--thickness-mm S] [--json]
    nip-twin chart --out chart.png
    nip-twin bifurcation --speed-mpm V --out fig.png
    nip-twin report --out DIR
    nip-twin check-normal-form --speed-mpm V --near-mm S [--distances 0.01 0.02 0.05]
    nip-twin predict --speed-mpm V [--thickness-mm S] [--json]   # the monitor's prediction
    nip-twin replay BAG [--json] [--plot out.png]   # recording vs twin (docs/bags.md)
    nip-twin replay --table BAG [BAG ...]            # markdown table of the residuals
    nip-twin bag info BAG [--json]                   # topics, types, counts, QoS, problems
    nip-twin bag recover SRC [DST]                   # unfinished/truncated bag -> complete bag

Errors in parameters, and unreadable recordings, print one line naming the parameter, its
value and the allowed range (or the file and its problem), and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from .params import NipParameters, ParameterError

PAPER_SPEEDS_MPM = (480.0, 490.0, 510.0, 520.0, 540.0)
CALIBRATION_THICKNESSES_MM = (0.9, 1.0, 1.1)


def _load(args) -> NipParameters:
    p = NipParameters.from_yaml(args.config) if args.config else NipParameters.default()
    changes = {}
    for name in ("speed_mpm", "thickness_mm", "hold"):
        value = getattr(args, name, None)
        if value is not None:
            changes[name] = value
    for item in getattr(args, "set", None) or []:
        key, sep, raw = item.partition("=")
        if not sep:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE")
        changes[key] = raw if key in ("hold", "contact_law") else _number(key, raw)
    return p.with_values(**changes) if changes else p


def _number(key: str, raw: str) -> float:
    try:
        return float(raw)
    except ValueError:
        raise ParameterError(f"parameter '{key}' = {raw!r} is not a number") from None


def _common(sub: argparse.ArgumentParser, operating_point: bool = True) -> None:
    sub.add_argument("--config", type=Path, help="ROS 2 parameter file (default: packaged config/nip.yaml)")
    if operating_point:
        sub.add_argument("--speed-mpm", dest="speed_mpm", type=float, help="surface speed [m/min]")
        sub.add_argument("--thickness-mm", dest="thickness_mm", type=float, help="cover thickness [mm]")
        sub.add_argument("--hold", choices=("load", "penetration"), help="what a thickness change holds")
    sub.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override any parameter by its file name (repeatable)")


def cmd_params(args) -> int:
    p = _load(args)
    out = {"parameters": p.to_mapping(), "derived": p.derived()}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for section, values in out.items():
            print(f"[{section}]")
            for k, v in values.items():
                print(f"  {k:32s} {v:.6g}" if isinstance(v, float) else f"  {k:32s} {v}")
    return 0


def cmd_simulate(args) -> int:
    from .integrator import DEFAULT_DT_S, simulate

    p = _load(args)
    if not (math.isfinite(args.duration_s) and 0 < args.duration_s <= 3600):
        raise ParameterError(f"--duration-s = {args.duration_s!r} is out of range: allowed (0, 3600] s")
    if not math.isfinite(args.kick_m) or abs(args.kick_m) >= p.thickness_m:
        raise ParameterError(f"--kick-m = {args.kick_m!r} is out of range: allowed |kick| < thickness "
                             f"{p.thickness_m:g} m")
    dt = args.dt_s or DEFAULT_DT_S
    every = max(1, int(round(1.0 / (args.sample_rate_hz * dt))))
    s = simulate(p, args.duration_s, kick_m=args.kick_m, dt_s=dt, record_every=every)
    cols = {"t": s.t, "x1": s.x1, "x2": s.x2, "v1": s.v1, "v2": s.v2, "delta": s.delta, "N": s.force,
            "contact_lost": s.contact_lost.astype(np.int8)}
    out = Path(args.out)
    if out.suffix == ".npz":
        np.savez(out, **cols, parameters=json.dumps(p.to_mapping()))
    elif out.suffix == ".csv":
        header = "t_s,x1_m,x2_m,v1_mps,v2_mps,delta_m,N_N,contact_lost"
        np.savetxt(out, np.column_stack(list(cols.values())), delimiter=",", header=header, comments="",
                   fmt=["%.6f"] + ["%.10e"] * 6 + ["%d"])
    else:
        raise ParameterError(f"--out {out}: the file name must end in .npz or .csv")
    amp = float(np.max(np.abs(s.x1[s.t >= s.t[-1] - min(1.0, s.t[-1] / 2)])))
    print(f"wrote {out}: {len(s.t)} samples over {s.t[-1]:g} s at {p.speed_mps * 60:g} m/min, "
          f"s = {p.thickness_m * 1e3:g} mm; max |x1| over the last second {amp:.4g} m; "
          f"contact lost in {int(s.contact_lost.sum())} samples")
    return 0


def calibration_table(p: NipParameters) -> list[dict]:
    """Rightmost characteristic root at the paper's speeds and s = 0.9, 1.0, 1.1 mm."""
    from .analysis.roots import rightmost_roots
    from .model import first_order_system

    rows = []
    for s_mm in CALIBRATION_THICKNESSES_MM:
        for v in PAPER_SPEEDS_MPM:
            q = p.with_values(speed_mpm=v, thickness_mm=s_mm)
            a0, a1 = first_order_system(q)
            root = rightmost_roots(a0, a1, q.delay_s, count=2)[0]
            rows.append({"thickness_mm": s_mm, "speed_mpm": v, "delay_s": q.delay_s,
                         "static_force_N": q.static_force_N,
                         "growth_rate_per_s": root.value.real,
                         "frequency_Hz": abs(root.value.imag) / (2 * math.pi),
                         "residual": root.residual, "stable": root.value.real < 0})
    return rows


def cmd_calibration(args) -> int:
    p = _load(args)
    rows = calibration_table(p)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"Rightmost characteristic root Re λ [1/s] / frequency [Hz]; hold = {p.hold}, "
          f"N0 = {p.static_force_N / 1e3:.1f} kN at {p.thickness_m * 1e3:g} mm")
    print("| s [mm] | " + " | ".join(f"{v:g} m/min" for v in PAPER_SPEEDS_MPM) + " |")
    print("|---|" + "---|" * len(PAPER_SPEEDS_MPM))
    for s_mm in CALIBRATION_THICKNESSES_MM:
        cells = [f"{r['growth_rate_per_s']:+.3f} / {r['frequency_Hz']:.2f}"
                 + ("" if r["stable"] else " **U**") for r in rows if r["thickness_mm"] == s_mm]
        print(f"| {s_mm:g} | " + " | ".join(cells) + " |")
    return 0


def _normal_form_dict(hp) -> dict:
    out = {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in hp.as_dict().items()}
    out["critical_thickness_mm"] = hp.critical_thickness_m * 1e3
    out["amplitude_x1_coefficient_m"] = math.sqrt(abs(hp.g1 / hp.g2))  # r = coeff * sqrt(|h − h_c|)
    return out


def cmd_normal_form_table(args, p) -> int:
    from .analysis.normal_form import normal_form
    from .analysis.stability import thickness_crossings

    lo, hi = args.range_mm
    rows = []
    speeds = [p.speed_mps * 60] if args.speed_mpm is not None else list(PAPER_SPEEDS_MPM)
    for v in speeds:
        q = p.with_values(speed_mpm=v)
        for c in thickness_crossings(q, lo * 1e-3, hi * 1e-3):
            d = _normal_form_dict(normal_form(q, c.value))
            d["speed_mpm"] = v
            rows.append(d)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"Hopf points for s in [{lo:g}, {hi:g}] mm (hold {p.hold}); r = amplitude of x1, "
          "r' = g1 (h − h_c) r + g2 r³")
    print("| speed [m/min] | s_c [mm] | f_c [Hz] | g1 [(1/s) m] | g2 [1/(s m²)] | kind | unstable side |")
    print("|---|---|---|---|---|---|---|")
    for d in rows:
        print(f"| {d['speed_mpm']:g} | {d['critical_thickness_mm']:.5f} | {d['chatter_frequency_Hz']:.3f} | "
              f"{d['g1']:.5g} | {d['g2']:.5g} | {d['kind']} | {d['unstable_side']} |")
    return 0


def cmd_normal_form(args) -> int:
    from .analysis.normal_form import normal_form

    p = _load(args)
    if args.range_mm:
        return cmd_normal_form_table(args, p)
    near = (args.near_mm if args.near_mm is not None else p.thickness_m * 1e3) * 1e-3
    out = _normal_form_dict(normal_form(p, near))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v:.6g}" if isinstance(v, float) else f"{k:32s} {v}")
    return 0


def cmd_stability(args) -> int:
    from .analysis.stability import assess

    p = _load(args)
    lo, hi = args.range_mm if args.range_mm else (0.5 * p.thickness_m * 1e3, 1.5 * p.thickness_m * 1e3)
    if not 0 < lo < hi:
        raise ParameterError(f"--range-mm {lo:g} {hi:g}: need 0 < low < high")
    a = assess(p, thickness_range_m=(lo * 1e-3, hi * 1e-3))
    out = a.as_dict()
    out["speed_mpm"] = p.speed_mps * 60
    out["thickness_mm"] = p.thickness_m * 1e3
    out["critical_thickness_mm"] = a.critical_thickness_m * 1e3
    out["nearest_stable_speed_mpm"] = a.nearest_stable_speed_mps * 60
    out["stable_speed_windows_mpm"] = [[x * 60 for x in w] for w in a.stable_speed_windows_mps]
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    lam = complex(a.rightmost_root_real_per_s, a.rightmost_root_imag_rad_per_s)
    print(f"{out['speed_mpm']:g} m/min, s = {out['thickness_mm']:g} mm (hold {p.hold}): "
          f"{'STABLE' if a.stable else 'UNSTABLE'}, rightmost root {lam.real:+.4f} {lam.imag:+.3f}i 1/s "
          f"({lam.imag / 2 / math.pi:.2f} Hz), residual {a.rightmost_residual:.1e}")
    print(f"crossings in thickness [{lo:g}, {hi:g}] mm:")
    for c in a.thickness_crossings:
        side = "thinner unstable" if c["direction"] < 0 else "thicker unstable"
        print(f"  s_c = {c['value'] * 1e3:.5f} mm at {c['frequency_Hz']:.3f} Hz ({side} next to it)")
    print("stable speed windows [m/min]: " + ", ".join(f"{a_:.1f}-{b_:.1f}" for a_, b_ in out["stable_speed_windows_mpm"]))
    print(f"nearest stable speed: {out['nearest_stable_speed_mpm']:.1f} m/min")
    return 0


def _bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", disable=None, file=sys.stderr)


def cmd_chart(args) -> int:
    from . import plots

    p = _load(args)
    with _bar(args.n, "chart rows") as bar:
        data = plots.chart_figure(p, Path(args.out), tuple(args.speed_range_mpm), tuple(args.thickness_range_mm),
                                  n=args.n, progress=bar.update)
    plots.write_json(Path(args.out).with_suffix(".json"), data)
    print(f"wrote {args.out} and {Path(args.out).with_suffix('.json')}")
    return 0


def cmd_bifurcation(args) -> int:
    from . import plots

    p = _load(args)
    with _bar(args.n, "thicknesses") as bar:
        diagrams = plots.diagrams_for(p, [p.speed_mps * 60], tuple(args.thickness_range_mm), n=args.n,
                                      duration_s=args.duration_s, progress=bar.update)
    data = plots.bifurcation_figure(diagrams, Path(args.out))
    plots.write_json(Path(args.out).with_suffix(".json"), data)
    print(f"wrote {args.out} and {Path(args.out).with_suffix('.json')}")
    return 0


def cmd_report(args) -> int:
    from . import plots

    p = _load(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    speeds = PAPER_SPEEDS_MPM
    with _bar(len(speeds) * args.n + len(speeds) + args.n_chart, "report") as bar:
        data = plots.chart_figure(p, out / "chart.png", n=args.n_chart, progress=bar.update)
        plots.write_json(out / "chart.json", data)
        diagrams = plots.diagrams_for(p, speeds, n=args.n, duration_s=args.duration_s, progress=bar.update)
        for name, subset in (("fig3", (480.0, 490.0, 510.0)), ("fig4", (510.0, 520.0, 540.0))):
            data = plots.bifurcation_figure({v: diagrams[v] for v in subset}, out / f"{name}_bifurcation.png",
                                            title=f"{name}: amplitude of x1 vs s (hold {p.hold})")
            plots.write_json(out / f"{name}_bifurcation.json", data)
        data = plots.time_history_figure(p, out / "fig5_time_histories.png", speeds, progress=bar.update)
        plots.write_json(out / "fig5_time_histories.json", data)
    print(f"wrote {out}/chart.png, fig3_bifurcation.png, fig4_bifurcation.png, fig5_time_histories.png (+ .json)")
    return 0


def cmd_check_normal_form(args) -> int:
    from .analysis.bifurcation import check_normal_form

    p = _load(args)
    with _bar(len(args.distances), "distances") as bar:
        out = check_normal_form(p, args.near_mm * 1e-3, tuple(args.distances), progress=bar.update)
    if args.json:
        print(json.dumps(out, indent=2, default=float))
        return 0
    hp = out["hopf_point"]
    print(f"{p.speed_mps * 60:g} m/min, s_c = {hp['critical_thickness_m'] * 1e3:.5f} mm, {hp['kind']}")
    print("| distance from h_c | s [mm] | normal form x1 [m] | simulation x1 [m] | error |")
    print("|---|---|---|---|---|")
    for r in out["rows"]:
        print(f"| {r['distance'] * 100:g} % | {r['thickness_m'] * 1e3:.5f} | {r['predicted_x1_m']:.4e} | "
              f"{r['simulated_x1_m']:.4e} | {r['relative_error'] * 100:+.1f} % |")
    return 0


def cmd_predict(args) -> int:
    """The monitor's prediction at an operating point (nip_twin.monitor.predict)."""
    from .monitor import predict

    out = predict(_load(args)).as_dict()
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


def cmd_replay(args) -> int:
    """Offline replay of a recording against the twin (nip_twin.twin_replay)."""
    from .twin_replay import format_report, plot_replay, replay_against_twin, residuals_table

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
    from .bags import BagReader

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
    from .bags import recover

    dst, n, problems = recover(args.src, args.dst)
    for p in problems:
        print(f"note: {p}", file=sys.stderr)
    print(f"recovered {n} messages into {dst}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="nip-twin", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)

    sp = sub.add_parser("params", help="print all parameters and derived quantities")
    _common(sp)
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_params)

    sp = sub.add_parser("simulate", help="integrate the nonlinear model from a small perturbation")
    _common(sp)
    sp.add_argument("--duration-s", dest="duration_s", type=float, required=True, help="simulated time [s]")
    sp.add_argument("--kick-m", dest="kick_m", type=float, default=1e-6,
                    help="initial displacement of roll 1 (constant past) [m], default 1e-6")
    sp.add_argument("--dt-s", dest="dt_s", type=float, help="integration step [s] (default 1e-4)")
    sp.add_argument("--sample-rate-hz", dest="sample_rate_hz", type=float, default=1000.0,
                    help="output sample rate [Hz], default 1000")
    sp.add_argument("--out", required=True, help="output file, .npz or .csv")
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("calibration", help="rightmost roots at the paper's speeds, s = 0.9/1.0/1.1 mm")
    _common(sp, operating_point=False)
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_calibration)

    sp = sub.add_parser("normal-form", help="Hopf point nearest a thickness and its normal form")
    _common(sp)
    sp.add_argument("--near-mm", dest="near_mm", type=float,
                    help="look for the crossing nearest this thickness [mm] (default: --thickness-mm)")
    sp.add_argument("--range-mm", dest="range_mm", type=float, nargs=2, metavar=("LOW", "HIGH"),
                    help="instead: every crossing in this range, at --speed-mpm or at the paper's five speeds")
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_normal_form)

    sp = sub.add_parser("check-normal-form", help="normal-form cycle amplitude vs direct simulation")
    _common(sp)
    sp.add_argument("--near-mm", dest="near_mm", type=float, required=True, help="crossing nearest this [mm]")
    sp.add_argument("--distances", type=float, nargs="+", default=[0.01, 0.02, 0.05],
                    help="relative distances (h − h_c)/h_c on the cycle's side")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_check_normal_form)

    sp = sub.add_parser("stability", help="rightmost roots, all critical thicknesses, stable speeds")
    _common(sp)
    sp.add_argument("--range-mm", dest="range_mm", type=float, nargs=2, metavar=("LOW", "HIGH"),
                    help="thickness range searched for crossings [mm] (default 0.5 s .. 1.5 s)")
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_stability)

    sp = sub.add_parser("chart", help="stability lobes over speed x thickness (PNG + JSON)")
    _common(sp, operating_point=False)
    sp.add_argument("--out", required=True, help="PNG file")
    sp.add_argument("--n", type=int, default=200, help="grid points per axis (default 200)")
    sp.add_argument("--speed-range-mpm", nargs=2, type=float, default=[450.0, 570.0])
    sp.add_argument("--thickness-range-mm", nargs=2, type=float, default=[0.7, 1.4])
    sp.set_defaults(func=cmd_chart)

    sp = sub.add_parser("bifurcation", help="amplitude vs thickness: simulation and normal form (PNG + JSON)")
    _common(sp)
    sp.add_argument("--out", required=True, help="PNG file")
    sp.add_argument("--n", type=int, default=29, help="thicknesses simulated (default 29)")
    sp.add_argument("--thickness-range-mm", nargs=2, type=float, default=[0.7, 1.4])
    sp.add_argument("--duration-s", dest="duration_s", type=float, default=60.0, help="simulated time per run")
    sp.set_defaults(func=cmd_bifurcation)

    sp = sub.add_parser("report", help="the paper's Figs. 3-5 and the chart (PNG + JSON) into a folder")
    _common(sp)
    sp.add_argument("--out", required=True, help="output folder")
    sp.add_argument("--n", type=int, default=29, help="thicknesses per bifurcation diagram")
    sp.add_argument("--n-chart", dest="n_chart", type=int, default=200, help="chart grid per axis")
    sp.add_argument("--duration-s", dest="duration_s", type=float, default=60.0)
    sp.set_defaults(func=cmd_report)
    sp = sub.add_parser("predict", help="the monitor's prediction: stability, margins, limit cycle")
    _common(sp)
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_predict)

    sp = sub.add_parser("replay", help="replay a recording (bag) against the twin: residuals, regime")
    sp.add_argument("path", nargs="+", help="rosbag2 directory (MCAP) or .mcap file (several with --table)")
    sp.add_argument("--table", action="store_true",
                    help="markdown table of the residuals of each BAG, all topics and force only (docs/bags.md)")
    sp.add_argument("--config", type=Path, help="twin parameters (default: packaged); the operating "
                    "point comes from the recording's operating_point messages when present")
    sp.add_argument("--topics", nargs="+", help="use only these topics (e.g. a force topic)")
    sp.add_argument("--kick-m", dest="kick_m", type=float,
                    help="force-only recordings: initial x1 of the twin [m] (default 1e-6)")
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.add_argument("--plot", help="write a figure (PNG)")
    sp.set_defaults(func=cmd_replay)

    bag = sub.add_parser("bag", help="recordings: info, recovery").add_subparsers(dest="bag_command",
                                                                                  required=True)
    sp = bag.add_parser("info", help="topics, types, counts, QoS and problems of a recording")
    sp.add_argument("path", help="rosbag2 directory (MCAP) or .mcap file")
    sp.add_argument("--json", action="store_true", help="JSON output")
    sp.set_defaults(func=cmd_bag_info)
    sp = bag.add_parser("recover", help="rewrite an unfinished/truncated recording as a complete bag")
    sp.add_argument("src", help="the recording (read, not modified)")
    sp.add_argument("dst", nargs="?", help="the new bag (default SRC-recovered; must not exist)")
    sp.set_defaults(func=cmd_bag_recover)
    return ap


def main(argv: list[str] | None = None) -> int:
    from .bags import BagError

    args = build_parser().parse_args(argv)
    name = " ".join(x for x in (args.command, getattr(args, "bag_command", None)) if x)
    try:
        return args.func(args)
    except (ParameterError, ValueError, BagError) as exc:
        print(f"nip-twin {name}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
