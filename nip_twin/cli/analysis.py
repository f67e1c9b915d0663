"""``nip-twin`` sub-commands of the model at an operating point: params, simulate,
calibration, normal-form, check-normal-form, stability, predict."""

from __future__ import annotations

import json
import math
import sys

from ..atomic import output_file
from ..params import NipParameters, ParameterError
from .args import (Number, OutputPath, add_json_flag, add_parameter_flags, add_range_flag,
                   check_range_pair, load_parameters, require_damping, spec_number)
from .output import AMPLITUDE, dumps, human, number, print_human

PAPER_SPEEDS_MPM = (480.0, 490.0, 510.0, 520.0, 540.0)
CALIBRATION_THICKNESSES_MM = (0.9, 1.0, 1.1)
#: Output columns of ``simulate`` (.npz keys = .csv column names; SI, unit-suffixed).
SIMULATE_COLUMNS = ("t_s", "x1_m", "x2_m", "v1_mps", "v2_mps", "delta_m", "force_N", "contact_lost")


def progress_bar(total: int, desc: str):
    """A tqdm bar on stderr (off where stderr is not a terminal)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", disable=None, file=sys.stderr)


def _print_mapping(values: dict, indent: str = "") -> None:
    for k, v in values.items():
        print(f"{indent}{k:32s} {v:.6g}" if isinstance(v, float) else f"{indent}{k:32s} {v}")


def cmd_params(args) -> int:
    p = load_parameters(args)
    out = {"parameters": p.to_mapping(), "derived": p.derived()}
    if args.json:
        print(dumps(out))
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
    import numpy as np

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
    with output_file(out) as tmp:
        if out.suffix.lower() == ".npz":
            np.savez(tmp, **cols, parameters=json.dumps(p.to_mapping()))
        else:
            np.savetxt(tmp, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols),
                       comments="", fmt=["%.6f"] + ["%.10e"] * 6 + ["%d"])
    tail = s.x1[s.t >= s.t[-1] - min(1.0, s.t[-1] / 2)]
    amp = 0.5 * float(np.ptp(tail))          # the amplitude measure of every output
    print(f"wrote {out}: {len(s.t)} samples at {number(1.0 / (every * dt))} Hz over {number(s.t[-1])} s")
    print(f"speed: {number(p.speed_mps * 60)} m/min")
    print(f"cover thickness: {number(p.thickness_m * 1e3)} mm")
    print(f"amplitude of x1 over the last {number(min(1.0, s.t[-1] / 2))} s: {number(amp * 1e6)} µm "
          "(half peak-to-peak)")
    print(f"contact lost: {int(s.contact_lost.sum())} of {len(s.t)} samples")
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
    p = require_damping(load_parameters(args))
    rows = calibration_table(p)
    if args.json:
        print(dumps(rows))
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
    import numpy as np

    out = {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in hp.as_dict().items()}
    out["amplitude_x1_coefficient_m"] = math.sqrt(abs(hp.g1 / hp.g2))  # r = coeff * sqrt(|h − h_c|)
    return out


#: Most Chebyshev nodes a command's rightmost-root computations may need here: the
#: eigenproblem is 4N x 4N (docs/analysis.md "Slow speeds": `stability` took 3 s of CPU at
#: N = 294, 11 s at N = 482).
ROOT_NODES_BUDGET = 400


def _nodes_needed(p) -> int:
    from ..analysis.roots import nodes_required, spectral_bound
    from ..model import first_order_system

    a0, a1 = first_order_system(p)
    return nodes_required(spectral_bound(a0, a1, p.delay_s, 0.0), p.delay_s)


def check_root_budget(p, flag: str = "--speed-mpm", given_mpm: float | None = None) -> None:
    """Refuse, in one line and at once, a speed whose delay τ = L/v is too long for the
    spectral rightmost roots (nip_twin.analysis.roots: N grows with |λ| τ) within
    :data:`ROOT_NODES_BUDGET`; names the lowest speed that fits (bisection on the speed).

    ``p``: the parameters at the slowest speed the command computes; ``given_mpm``: the
    user's value of ``flag`` where that slowest speed is a fixed fraction of it (a search
    down to 85 % of it), so the lowest value of ``flag`` that fits is scaled alike."""
    n = _nodes_needed(p)
    if n <= ROOT_NODES_BUDGET:
        return
    v = p.speed_mps * 60
    given = v if given_mpm is None else given_mpm
    lowest = math.ceil(lowest_speed_mpm(p) * given / v)
    searched = "" if given_mpm is None else f" (searched down to {number(v)} m/min)"
    raise ParameterError(
        f"{flag} {number(given)}{searched}: the delay τ = {number(p.delay_s)} s at {number(v)} m/min needs {n} "
        f"Chebyshev nodes for verified rightmost roots (at most {ROOT_NODES_BUDGET} here: minutes per point "
        f"beyond); this runs from {flag} {lowest} up at these parameters; `nip-twin chart --speed-range-mpm "
        f"10 {lowest}` draws the stability at lower speeds (closed form)")


def lowest_speed_mpm(p) -> float:
    """The lowest speed [m/min] (at ``p``'s other parameters) whose rightmost roots fit
    :data:`ROOT_NODES_BUDGET` (N falls with the speed: bisection to 1e-9 of the range)."""
    spec = spec_number("speed_mpm")
    lo, hi = spec.low, spec.high
    if _nodes_needed(p.with_values(speed_mpm=lo)) <= ROOT_NODES_BUDGET:
        return lo
    for _ in range(32):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _nodes_needed(p.with_values(speed_mpm=mid)) > ROOT_NODES_BUDGET else (lo, mid)
    return hi


def stepped_outside(p, exc: ParameterError) -> ParameterError:
    """A parameter refused inside the core's computation at an allowed point (a Newton or
    finite-difference step past the end of a range): the point and the refusal, in one line."""
    return ParameterError(f"at {number(p.speed_mps * 60)} m/min, s = {number(p.thickness_m * 1e3)} mm the "
                          f"computation stepped outside the allowed parameters ({exc}); a point further "
                          "inside the range works")


def _crossings_text(lo_mm, hi_mm, where) -> str:
    return f"no crossing (Hopf point) in [{number(lo_mm)}, {number(hi_mm)}] mm {where}"


def _normal_form_table(args, p) -> int:
    from ..analysis.normal_form import normal_form
    from ..analysis.stability import thickness_crossings

    lo, hi = check_range_pair("--range-mm", args.range_mm)
    rows = []
    speeds = [p.speed_mps * 60] if args.speed_mpm is not None else list(PAPER_SPEEDS_MPM)
    for v in speeds:
        q = p.with_values(speed_mpm=v)
        check_root_budget(q)
        for c in thickness_crossings(q, lo * 1e-3, hi * 1e-3):
            d = _normal_form_dict(normal_form(q, c.value))
            d["speed_mps"] = v / 60.0
            rows.append(d)
    if args.json:
        print(dumps(rows))
        return 0
    where = "at " + ", ".join(f"{v:g}" for v in speeds) + " m/min"
    if not rows:
        print(_crossings_text(lo, hi, where) + f" (hold {p.hold})")
        return 0
    print(f"Hopf points for s in [{lo:g}, {hi:g}] mm (hold {p.hold}); r = amplitude of x1, "
          "r' = g1 (h − h_c) r + g2 r³ with h = 1/s")
    print("| speed [m/min] | s_c [mm] | f_c [Hz] | g1 [(1/s) m] | g2 [1/(s m²)] | kind | unstable side |")
    print("|---|---|---|---|---|---|---|")
    for d in rows:
        print(f"| {d['speed_mps'] * 60:g} | {d['critical_thickness_m'] * 1e3:.5f} | {d['chatter_frequency_Hz']:.3f} | "
              f"{d['g1']:.5g} | {d['g2']:.5g} | {d['kind']} | {d['unstable_side']} |")
    return 0


def _print_hopf_point(d: dict) -> None:
    """A Hopf point and its normal form, one quantity per line in the user's units."""
    print(f"speed:                      {number(d['speed_mps'] * 60)} m/min")
    print(f"critical thickness s_c:     {d['critical_thickness_m'] * 1e3:.5f} mm")
    print(f"chatter frequency f_c:      {number(d['chatter_frequency_Hz'])} Hz")
    print(f"kind:                       {d['kind']} (unstable on the {d['unstable_side']} side)")
    print(f"hold:                       {d['hold']}")
    print("normal form r' = g1 (h − h_c) r + g2 r³, θ' = ω_c + g4 r² (r: amplitude of x1 [m], h = 1/s):")
    print(f"  g1 = Re dλ/dh:            {number(d['g1'], 5)} (1/s)·m")
    print(f"  g2 = Re c1:               {number(d['g2'], 5)} 1/(s·m²)")
    print(f"  g4 = Im c1:               {number(d['g4'], 5)} 1/(s·m²) (the cycle's frequency shift with amplitude)")
    print(f"  amplitude of x1:          {number(d['amplitude_x1_coefficient_m'] * 1e6)} µm × sqrt(|h − h_c| [1/m]) "
          "(half peak-to-peak)")
    print(f"ratio |x1 − x2| / |x1|:     {number(d['ratio_y_to_x1'])}")
    print(f"ratio |x2| / |x1|:          {number(d['ratio_x2_to_x1'])}")
    print(f"force per x1:               {number(d['force_per_x1_N_per_m'] * 1e-6)} N/µm")
    print(f"residual of the crossing:   {d['residual']:.1e}")


def _hopf_point_near(p, near_m, flag: str):
    """The Hopf point nearest ``near_m`` [m], or a one-line reason naming the crossings there."""
    from ..analysis.normal_form import HopfPointNotFound, normal_form
    from ..analysis.stability import thickness_crossings

    spec = spec_number("thickness_mm")
    try:
        return normal_form(p, near_m)
    except HopfPointNotFound:
        lo, hi = max(0.5 * near_m * 1e3, spec.low), min(1.5 * near_m * 1e3, spec.high)
        cross = thickness_crossings(p, lo * 1e-3, hi * 1e-3)
        where = f"at {number(p.speed_mps * 60)} m/min"
        if not cross:
            raise ParameterError(f"{flag} {number(near_m * 1e3)}: " + _crossings_text(lo, hi, where)) from None
        near = sorted(cross, key=lambda c: abs(c.value - near_m))[:3]
        raise ParameterError(
            f"{flag} {number(near_m * 1e3)}: the search from there found no crossing (Hopf point); the nearest "
            f"crossings {where}: " + ", ".join(f"{c.value * 1e3:.5f} mm" for c in near)
            + f" (give one of them to {flag})") from None


def cmd_normal_form(args) -> int:
    p = require_damping(load_parameters(args))
    if args.thickness_mm is not None and (args.near_mm is not None or args.range_mm):
        raise ParameterError("--thickness-mm with --near-mm/--range-mm: the Hopf point's thickness is "
                             "found, not set; give --near-mm (or --thickness-mm alone: the crossing nearest it)")
    if args.range_mm:
        if args.near_mm is not None:
            raise ParameterError("--near-mm and --range-mm: give one of them")
        return _normal_form_table(args, p)
    check_root_budget(p)
    near = (args.near_mm if args.near_mm is not None else p.thickness_m * 1e3) * 1e-3
    flag = "--near-mm" if args.near_mm is not None else "--thickness-mm"
    out = _normal_form_dict(_hopf_point_near(p, near, flag))
    if args.json:
        print(dumps(out))
    else:
        _print_hopf_point(out)
    return 0


#: Crossings listed one per line by `stability` (more: the nearest ones and a count).
MAX_CROSSINGS_LISTED = 12


def cmd_stability(args) -> int:
    from ..analysis.stability import assess, speed_window_mps

    p = require_damping(load_parameters(args))
    spec = spec_number("thickness_mm")
    if args.range_mm:
        lo, hi = check_range_pair("--range-mm", args.range_mm)
    else:   # half to one and a half times the thickness, inside the allowed thicknesses
        s_mm = p.thickness_m * 1e3
        lo, hi = max(0.5 * s_mm, spec.low), min(1.5 * s_mm, spec.high)
    check_root_budget(p)
    vlo, vhi = speed_window_mps(p.speed_mps)
    if _nodes_needed(p.with_values(speed_mpm=vlo * 60)) > ROOT_NODES_BUDGET:
        vlo = lowest_speed_mpm(p) / 60.0      # the search starts where the roots fit (shown as its bound)
    a = assess(p, thickness_range_m=(lo * 1e-3, hi * 1e-3), speed_range_mps=(vlo, vhi))
    out = a.as_dict()
    out["speed_mps"] = p.speed_mps
    out["thickness_m"] = p.thickness_m
    if args.json:
        print(dumps(out))
        return 0
    lam = complex(a.rightmost_root_real_per_s, a.rightmost_root_imag_rad_per_s)
    print(f"operating point: {number(p.speed_mps * 60)} m/min, s = {number(p.thickness_m * 1e3)} mm (hold {p.hold})")
    print(f"linear stability: {'STABLE' if a.stable else 'UNSTABLE'}")
    print(f"rightmost root: {lam.real:+.4f} {lam.imag:+.3f}i 1/s ({number(a.rightmost_root_frequency_Hz)} Hz), "
          f"residual {a.rightmost_residual:.1e}")
    cross = sorted(a.thickness_crossings, key=lambda c: abs(c["value"] - p.thickness_m))
    shown = sorted(cross[:MAX_CROSSINGS_LISTED], key=lambda c: c["value"])
    print(f"critical thicknesses in [{number(lo)}, {number(hi)}] mm: {len(cross) or 'none'}"
          + (f" (the {len(shown)} nearest {number(p.thickness_m * 1e3)} mm below; all with --json)"
             if len(cross) > len(shown) else ""))
    for c in shown:
        side = "thinner" if c["direction"] < 0 else "thicker"
        print(f"  s_c = {c['value'] * 1e3:.5f} mm at {number(c['frequency_Hz'])} Hz: unstable on its {side} side")

    def end(x, bound):
        return f"{x * 60:.1f}" + (" (search bound)" if abs(x - bound) <= 1e-12 * bound else "")

    print(f"stable speed windows in [{vlo * 60:.1f}, {vhi * 60:.1f}] m/min: "
          + (", ".join(f"{end(w[0], vlo)} - {end(w[1], vhi)}" for w in a.stable_speed_windows_mps) or "none"))
    nearest = a.nearest_stable_speed_mps
    print("nearest stable speed: " + (f"{nearest * 60:.1f} m/min" if math.isfinite(nearest)
                                       else f"none in [{vlo * 60:.1f}, {vhi * 60:.1f}] m/min"))
    return 0


def cmd_check_normal_form(args) -> int:
    from ..analysis.bifurcation import check_normal_form

    p = require_damping(load_parameters(args))
    check_root_budget(p)
    with progress_bar(len(args.distances), "distances") as bar:
        out = check_normal_form(p, args.near_mm * 1e-3, tuple(args.distances), progress=bar.update)
    if args.json:
        print(dumps(out))
        return 0
    hp = out["hopf_point"]
    print(f"{p.speed_mps * 60:g} m/min, s_c = {hp['critical_thickness_m'] * 1e3:.5f} mm, {hp['kind']}; "
          f"x1: {AMPLITUDE}")
    print("| distance from h_c | s [mm] | normal form x1 [µm] | simulation x1 [µm] | error |")
    print("|---|---|---|---|---|")
    for r in out["rows"]:
        print(f"| {r['distance'] * 100:g} % | {r['thickness_m'] * 1e3:.5f} | {number(r['predicted_x1_m'] * 1e6)} | "
              f"{number(r['simulated_x1_m'] * 1e6)} | {r['relative_error'] * 100:+.1f} % |")
    return 0


def _print_orbit(o: dict, indent: str = "  ") -> None:
    print(f"{indent}from the crossing at {number(o['crossing_m'] * 1e3, 5)} mm ({o['kind']}): "
          + ", ".join(f"{n} {t}" for n, t in (human(k, v) for k, v in o.items()
                                              if k not in ("crossing_m", "kind") and not isinstance(v, str))))


_PREDICT_LABELS = {"stable": "linearly stable", "growth_rate_per_s": "growth rate of the rightmost root",
                   "angular_frequency_rad_per_s": "frequency of the rightmost root",
                   "critical_thickness_m": "nearest critical thickness",
                   "chatter_frequency_Hz": "chatter frequency there", "thickness_m": "cover thickness"}


def cmd_predict(args) -> int:
    """The monitor's prediction at an operating point (nip_twin.prediction.predict)."""
    from ..analysis.normal_form import HopfPointNotFound
    from ..analysis.stability import SPEED_WINDOW_FRACTION, speed_window_mps
    from ..prediction import predict
    from ..web_marks import for_params

    p = require_damping(load_parameters(args))
    spec = spec_number("speed_mpm")
    v, up = p.speed_mps * 60, 1.0 + SPEED_WINDOW_FRACTION
    if up * v > spec.high:
        raise ParameterError(f"--speed-mpm {number(v)}: predict searches the stable speeds within "
                             f"±{100 * SPEED_WINDOW_FRACTION:g} % (up to {number(up * v)} m/min), beyond the allowed "
                             f"{spec.high:g} m/min: at most {number(spec.high / up)} m/min here (`nip-twin stability` "
                             "searches a range cut at the allowed speeds)")
    check_root_budget(p.with_values(speed_mpm=60.0 * speed_window_mps(p.speed_mps)[0]), given_mpm=v)
    try:
        out = predict(p).as_dict()
    except HopfPointNotFound as exc:
        raise ParameterError(f"{str(exc).split(';')[0]}: no prediction of the limit cycle at these parameters; "
                             "`nip-twin stability` lists the crossings") from None
    except ParameterError as exc:
        raise stepped_outside(p, exc) from None
    marks = for_params(p, out["chatter_frequency_Hz"])     # barring at the chatter frequency
    out["web_marks_at_chatter"] = marks.as_dict() if args.json else marks.describe()
    if args.json:
        print(dumps(out))
        return 0
    lists = {k: v for k, v in out.items() if isinstance(v, (tuple, list))}
    print_human({k: v for k, v in out.items() if k not in lists}, labels=_PREDICT_LABELS)
    for k, items in lists.items():      # orbits at the point, branches tried: one per line
        print(f"{k.replace('_', ' ')}:" + ("" if items else " none"))
        for item in items:
            _print_orbit(item) if isinstance(item, dict) else print(f"  {item}")
    print(f"({AMPLITUDE} over the period)")
    return 0


def register(sub) -> None:
    thickness = spec_number("thickness_mm")

    sp = sub.add_parser("params")
    add_parameter_flags(sp)
    add_json_flag(sp)
    sp.set_defaults(func=cmd_params)

    sp = sub.add_parser("simulate")
    add_parameter_flags(sp)
    sp.add_argument("--duration-s", dest="duration_s", type=Number(0.0, 3600.0, low_open=True, unit="s"),
                    required=True, help="simulated time [s]")
    sp.add_argument("--kick-m", dest="kick_m", type=Number(-0.05, 0.05, low_open=True, high_open=True, unit="m"),
                    default=1e-6, help="initial displacement of roll 1 (constant past) [m], default 1e-6; "
                    "|kick| < the thickness")
    sp.add_argument("--dt-s", dest="dt_s", type=Number(1e-7, 1e-3, unit="s"),
                    help="integration step [s] (default 1e-4, allowed 1e-7 .. 1e-3)")
    sp.add_argument("--sample-rate-hz", dest="sample_rate_hz", type=Number(0.0, 1e7, low_open=True, unit="Hz"),
                    default=1000.0, help="output sample rate [Hz]: 1/dt divided by a whole number, default 1000")
    sp.add_argument("--out", type=OutputPath((".npz", ".csv")), required=True,
                    help="output file, .npz or .csv (columns " + ", ".join(SIMULATE_COLUMNS) + ")")
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("calibration")
    add_parameter_flags(sp, flags=("hold",), ignores=("speed_mpm", "thickness_mm"))
    add_json_flag(sp)
    sp.set_defaults(func=cmd_calibration)

    sp = sub.add_parser("normal-form")
    add_parameter_flags(sp)
    sp.add_argument("--near-mm", dest="near_mm", type=thickness,
                    help="look for the crossing nearest this thickness [mm] (default: --thickness-mm)")
    add_range_flag(sp, "--range-mm", thickness,
                   "instead: every crossing in this range, at --speed-mpm or at the paper's five speeds")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_normal_form)

    sp = sub.add_parser("check-normal-form")
    add_parameter_flags(sp, flags=("speed_mpm", "hold"), ignores=("thickness_mm",))
    sp.add_argument("--near-mm", dest="near_mm", type=thickness, required=True, help="crossing nearest this [mm]")
    sp.add_argument("--distances", type=Number(0.0, 0.5, low_open=True), nargs="+", default=[0.01, 0.02, 0.05],
                    help="relative distances (h − h_c)/h_c on the cycle's side, in (0, 0.5]")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_check_normal_form)

    sp = sub.add_parser("stability")
    add_parameter_flags(sp)
    add_range_flag(sp, "--range-mm", thickness,
                   "thickness range searched for crossings [mm] (default: half to one and a half times "
                   "--thickness-mm)")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_stability)

    sp = sub.add_parser("predict")
    add_parameter_flags(sp)
    add_json_flag(sp)
    sp.set_defaults(func=cmd_predict)

