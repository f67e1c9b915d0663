"""``nip-twin`` sub-commands of the model at an operating point: params, simulate,
calibration, normal-form, check-normal-form, stability, predict."""

from __future__ import annotations

import json
import math

import numpy as np

from ..params import NipParameters, ParameterError
from .args import (Number, OutputPath, add_json_flag, add_parameter_flags, add_range_flag,
                   check_range_pair, load_parameters, spec_number)

PAPER_SPEEDS_MPM = (480.0, 490.0, 510.0, 520.0, 540.0)
CALIBRATION_THICKNESSES_MM = (0.9, 1.0, 1.1)
#: Output columns of ``simulate`` (.npz keys = .csv column names; SI, unit-suffixed).
SIMULATE_COLUMNS = ("t_s", "x1_m", "x2_m", "v1_mps", "v2_mps", "delta_m", "force_N", "contact_lost")


def _print_mapping(values: dict, indent: str = "") -> None:
    for k, v in values.items():
        print(f"{indent}{k:32s} {v:.6g}" if isinstance(v, float) else f"{indent}{k:32s} {v}")


def cmd_params(args) -> int:
    p = load_parameters(args)
    out = {"parameters": p.to_mapping(), "derived": p.derived()}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for section, values in out.items():
        print(f"[{section}]")
        _print_mapping(values, "  ")
    return 0


def _record_every(sample_rate_hz: float, dt: float) -> int:
    """Steps per output sample: the rate must be the step rate divided by a whole number."""
    steps = 1.0 / (sample_rate_hz * dt)
    every = round(steps)
    if every < 1 or abs(steps - every) > 1e-9 * steps:
        rate = 1.0 / dt
        options = ", ".join(f"{rate / k:g}" for k in (1, 2, 4, 5, 10) if rate / k <= rate)
        raise ParameterError(f"--sample-rate-hz {sample_rate_hz:g} is not the step rate 1/dt = {rate:g} Hz "
                             f"divided by a whole number: use e.g. {options} Hz (or change --dt-s)")
    return every


def cmd_simulate(args) -> int:
    from ..integrator import DEFAULT_DT_S, simulate

    p = load_parameters(args)
    if abs(args.kick_m) >= p.thickness_m:
        raise ParameterError(f"--kick-m {args.kick_m:g} is out of range: allowed |kick| < the thickness "
                             f"{p.thickness_m:g} m")
    dt = DEFAULT_DT_S if args.dt_s is None else args.dt_s
    every = _record_every(args.sample_rate_hz, dt)
    s = simulate(p, args.duration_s, kick_m=args.kick_m, dt_s=dt, record_every=every)
    cols = dict(zip(SIMULATE_COLUMNS, (s.t, s.x1, s.x2, s.v1, s.v2, s.delta, s.force,
                                       s.contact_lost.astype(np.int8))))
    out = args.out
    if out.suffix.lower() == ".npz":
        np.savez(out, **cols, parameters=json.dumps(p.to_mapping()))
    else:
        np.savetxt(out, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols),
                   comments="", fmt=["%.6f"] + ["%.10e"] * 6 + ["%d"])
    amp = float(np.max(np.abs(s.x1[s.t >= s.t[-1] - min(1.0, s.t[-1] / 2)])))
    print(f"wrote {out}: {len(s.t)} samples at {1.0 / (every * dt):g} Hz over {s.t[-1]:g} s at "
          f"{p.speed_mps * 60:g} m/min, s = {p.thickness_m * 1e3:g} mm; max |x1| over the last second "
          f"{amp:.4g} m; contact lost in {int(s.contact_lost.sum())} samples")
    return 0


def calibration_table(p: NipParameters) -> list[dict]:
    """Rightmost characteristic root at the paper's speeds and s = 0.9, 1.0, 1.1 mm."""
    from ..analysis.roots import rightmost_roots
    from ..model import first_order_system

    rows = []
    for s_mm in CALIBRATION_THICKNESSES_MM:
        for v in PAPER_SPEEDS_MPM:
            q = p.with_values(speed_mpm=v, thickness_mm=s_mm)
            a0, a1 = first_order_system(q)
            root = rightmost_roots(a0, a1, q.delay_s, count=2)[0]
            rows.append({"thickness_m": s_mm * 1e-3, "speed_mps": v / 60.0, "delay_s": q.delay_s,
                         "static_force_N": q.static_force_N,
                         "growth_rate_per_s": root.value.real,
                         "frequency_Hz": abs(root.value.imag) / (2 * math.pi),
                         "residual": root.residual, "stable": bool(root.value.real < 0)})
    return rows


def cmd_calibration(args) -> int:
    p = load_parameters(args)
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
                 + ("" if r["stable"] else " **U**") for r in rows if abs(r["thickness_m"] - s_mm * 1e-3) < 1e-12]
        print(f"| {s_mm:g} | " + " | ".join(cells) + " |")
    return 0


def _normal_form_dict(hp) -> dict:
    out = {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in hp.as_dict().items()}
    out["amplitude_x1_coefficient_m"] = math.sqrt(abs(hp.g1 / hp.g2))  # r = coeff * sqrt(|h − h_c|)
    return out


def _normal_form_table(args, p) -> int:
    from ..analysis.normal_form import normal_form
    from ..analysis.stability import thickness_crossings

    lo, hi = check_range_pair("--range-mm", args.range_mm)
    rows = []
    speeds = [p.speed_mps * 60] if args.speed_mpm is not None else list(PAPER_SPEEDS_MPM)
    for v in speeds:
        q = p.with_values(speed_mpm=v)
        for c in thickness_crossings(q, lo * 1e-3, hi * 1e-3):
            d = _normal_form_dict(normal_form(q, c.value))
            d["speed_mps"] = v / 60.0
            rows.append(d)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"Hopf points for s in [{lo:g}, {hi:g}] mm (hold {p.hold}); r = amplitude of x1, "
          "r' = g1 (h − h_c) r + g2 r³")
    print("| speed [m/min] | s_c [mm] | f_c [Hz] | g1 [(1/s) m] | g2 [1/(s m²)] | kind | unstable side |")
    print("|---|---|---|---|---|---|---|")
    for d in rows:
        print(f"| {d['speed_mps'] * 60:g} | {d['critical_thickness_m'] * 1e3:.5f} | {d['chatter_frequency_Hz']:.3f} | "
              f"{d['g1']:.5g} | {d['g2']:.5g} | {d['kind']} | {d['unstable_side']} |")
    return 0


def cmd_normal_form(args) -> int:
    from ..analysis.normal_form import normal_form

    p = load_parameters(args)
    if args.range_mm:
        if args.near_mm is not None:
            raise ParameterError("--near-mm and --range-mm: give one of them")
        return _normal_form_table(args, p)
    near = (args.near_mm if args.near_mm is not None else p.thickness_m * 1e3) * 1e-3
    out = _normal_form_dict(normal_form(p, near))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print_mapping(out)
    return 0


def cmd_stability(args) -> int:
    from ..analysis.stability import assess
    from .args import _BY_NAME

    p = load_parameters(args)
    spec = _BY_NAME["thickness_mm"]
    if args.range_mm:
        lo, hi = check_range_pair("--range-mm", args.range_mm)
    else:   # 0.5 s .. 1.5 s, inside the allowed thicknesses
        s_mm = p.thickness_m * 1e3
        lo, hi = max(0.5 * s_mm, spec.low), min(1.5 * s_mm, spec.high)
    a = assess(p, thickness_range_m=(lo * 1e-3, hi * 1e-3))
    out = a.as_dict()
    out["speed_mps"] = p.speed_mps
    out["thickness_m"] = p.thickness_m
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    lam = complex(a.rightmost_root_real_per_s, a.rightmost_root_imag_rad_per_s)
    print(f"{p.speed_mps * 60:g} m/min, s = {p.thickness_m * 1e3:g} mm (hold {p.hold}): "
          f"{'STABLE' if a.stable else 'UNSTABLE'}, rightmost root {lam.real:+.4f} {lam.imag:+.3f}i 1/s "
          f"({a.rightmost_root_frequency_Hz:.2f} Hz), residual {a.rightmost_residual:.1e}")
    print(f"crossings in thickness [{lo:g}, {hi:g}] mm:")
    for c in a.thickness_crossings:
        side = "thinner unstable" if c["direction"] < 0 else "thicker unstable"
        print(f"  s_c = {c['value'] * 1e3:.5f} mm at {c['frequency_Hz']:.3f} Hz ({side} next to it)")
    vlo, vhi = a.speed_search_range_mps

    def end(x, bound):
        return f"{x * 60:.1f}" + (" (search bound)" if abs(x - bound) <= 1e-12 * bound else "")

    print(f"stable speed windows in [{vlo * 60:.1f}, {vhi * 60:.1f}] m/min: "
          + (", ".join(f"{end(w[0], vlo)} - {end(w[1], vhi)}" for w in a.stable_speed_windows_mps) or "none"))
    print(f"nearest stable speed: {a.nearest_stable_speed_mps * 60:.1f} m/min")
    return 0


def cmd_check_normal_form(args) -> int:
    from ..analysis.bifurcation import check_normal_form
    from .figures import progress_bar

    p = load_parameters(args)
    with progress_bar(len(args.distances), "distances") as bar:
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
    from ..monitor import predict
    from ..web_marks import for_params

    params = load_parameters(args)
    out = predict(params).as_dict()
    marks = for_params(params, out["chatter_frequency_Hz"])     # barring at the chatter frequency
    out["web_marks_at_chatter"] = marks.as_dict() if args.json else marks.describe()
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            if isinstance(v, tuple):     # orbits at the point, branches tried: one per line
                print(f"{k}:" + "".join(f"\n  {item}" for item in v))
            else:
                print(f"{k}: {v}")
    return 0


def register(sub) -> None:
    thickness = spec_number("thickness_mm")

    sp = sub.add_parser("params", help="print all parameters and derived quantities")
    add_parameter_flags(sp)
    add_json_flag(sp)
    sp.set_defaults(func=cmd_params)

    sp = sub.add_parser("simulate", help="integrate the nonlinear model from a small perturbation")
    add_parameter_flags(sp)
    sp.add_argument("--duration-s", dest="duration_s", type=Number(0.0, 3600.0, low_open=True, unit="s"),
                    required=True, help="simulated time [s]")
    sp.add_argument("--kick-m", dest="kick_m", type=Number(-0.05, 0.05, low_open=True, high_open=True, unit="m"),
                    default=1e-6, help="initial displacement of roll 1 (constant past) [m], default 1e-6; "
                    "|kick| < the thickness")
    sp.add_argument("--dt-s", dest="dt_s", type=Number(1e-7, 1e-3, unit="s"),
                    help="integration step [s] (default 1e-4; at most a quarter of the delay)")
    sp.add_argument("--sample-rate-hz", dest="sample_rate_hz", type=Number(0.0, 1e7, low_open=True, unit="Hz"),
                    default=1000.0, help="output sample rate [Hz]: 1/dt divided by a whole number, default 1000")
    sp.add_argument("--out", type=OutputPath((".npz", ".csv")), required=True,
                    help="output file, .npz or .csv (columns " + ", ".join(SIMULATE_COLUMNS) + ")")
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("calibration", help="rightmost roots at the paper's speeds, s = 0.9/1.0/1.1 mm")
    add_parameter_flags(sp, flags=("hold",), ignores=("speed_mpm", "thickness_mm"))
    add_json_flag(sp)
    sp.set_defaults(func=cmd_calibration)

    sp = sub.add_parser("normal-form", help="Hopf point nearest a thickness and its normal form")
    add_parameter_flags(sp)
    sp.add_argument("--near-mm", dest="near_mm", type=thickness,
                    help="look for the crossing nearest this thickness [mm] (default: --thickness-mm)")
    add_range_flag(sp, "--range-mm", thickness,
                   "instead: every crossing in this range, at --speed-mpm or at the paper's five speeds")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_normal_form)

    sp = sub.add_parser("check-normal-form", help="normal-form cycle amplitude vs direct simulation")
    add_parameter_flags(sp)
    sp.add_argument("--near-mm", dest="near_mm", type=thickness, required=True, help="crossing nearest this [mm]")
    sp.add_argument("--distances", type=Number(0.0, 0.5, low_open=True), nargs="+", default=[0.01, 0.02, 0.05],
                    help="relative distances (h − h_c)/h_c on the cycle's side, in (0, 0.5]")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_check_normal_form)

    sp = sub.add_parser("stability", help="rightmost roots, all critical thicknesses, stable speeds")
    add_parameter_flags(sp)
    add_range_flag(sp, "--range-mm", thickness,
                   "thickness range searched for crossings [mm] (default 0.5 s .. 1.5 s)")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_stability)

    sp = sub.add_parser("predict", help="the monitor's prediction: stability, margins, limit cycle")
    add_parameter_flags(sp)
    add_json_flag(sp)
    sp.set_defaults(func=cmd_predict)

