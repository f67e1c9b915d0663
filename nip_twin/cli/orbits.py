"""``nip-twin orbits``: a branch of periodic orbits (limit cycles) from a Hopf point, by
harmonic balance and pseudo-arclength continuation (nip_twin.analysis.continuation;
docs/analysis.md "Periodic orbits"), stable and unstable, with its folds."""

from __future__ import annotations

from ..atomic import save_figure
from ..params import ParameterError
from .args import (Number, OutputPath, add_json_flag, add_parameter_flags, add_range_flag,
                   check_range_pair, load_parameters, require_damping, spec_number)
from .output import AMPLITUDE, dumps, number


def _branch(args, p):
    """The Hopf point nearest the request and its branch in thickness or speed."""
    from ..analysis.continuation import continue_branch
    from ..analysis.normal_form import HopfPointNotFound, normal_form
    from ..analysis.stability import speed_crossings, speed_window_mps
    from .analysis import _hopf_point_near

    from .analysis import check_root_budget

    if args.near_mpm is not None:                     # continuation in speed at this thickness
        if args.near_mm is not None or args.range_mm:
            raise ParameterError("--near-mpm (a branch in speed) and --near-mm/--range-mm (in thickness): give one")
        if args.speed_mpm is not None:
            raise ParameterError("--near-mpm (a branch in speed) and --speed-mpm: the branch's speeds are found, "
                                 "not set; give --near-mpm")
        lo, hi = check_range_pair("--range-mpm", args.range_mpm) if args.range_mpm else \
            tuple(60.0 * v for v in speed_window_mps(args.near_mpm / 60.0))
        if not lo <= args.near_mpm <= hi:
            raise ParameterError(f"--near-mpm {args.near_mpm:g} is outside --range-mpm {lo:g} {hi:g}: the branch "
                                 "starts from the crossing nearest --near-mpm inside the range")
        check_root_budget(p.with_values(speed_mpm=lo), "--near-mpm", given_mpm=args.near_mpm)
        cross = speed_crossings(p, lo / 60.0, hi / 60.0)
        if not cross:
            raise HopfPointNotFound(f"no crossing in speed in [{lo:g}, {hi:g}] m/min at "
                                    f"s = {p.thickness_m * 1e3:g} mm")
        c = min(cross, key=lambda c: abs(c.value - args.near_mpm / 60.0))
        hopf = normal_form(p.replace(speed_mps=c.value), p.thickness_m)
        return hopf, continue_branch(p, hopf, parameter="speed", range_=(lo / 60.0, hi / 60.0),
                                     max_points=args.points, harmonics=args.harmonics)
    if args.range_mpm:
        raise ParameterError("--range-mpm goes with --near-mpm (a branch in speed)")
    if args.near_mm is not None and args.thickness_mm is not None:
        raise ParameterError("--near-mm and --thickness-mm: the branch's thicknesses are found, not set; "
                             "give --near-mm")
    check_root_budget(p)
    near = (args.near_mm if args.near_mm is not None else p.thickness_m * 1e3) * 1e-3
    hopf = _hopf_point_near(p, near, "--near-mm" if args.near_mm is not None else "--thickness-mm")
    s_c = hopf.critical_thickness_m
    lo, hi = (x * 1e-3 for x in check_range_pair("--range-mm", args.range_mm)) if args.range_mm else \
        (0.7 * s_c, 1.3 * s_c)
    if not lo < s_c < hi:
        raise ParameterError(f"--range-mm {lo * 1e3:g} {hi * 1e3:g} does not contain the crossing at "
                             f"{s_c * 1e3:.5f} mm")
    return hopf, continue_branch(p, hopf, parameter="thickness", range_=(lo, hi), max_points=args.points,
                                 harmonics=args.harmonics)


def _plot(branch, hopf, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    thick = branch.parameter == "thickness"
    scale, unit = (1e3, "mm") if thick else (60.0, "m/min")
    v = branch.values * scale
    a = branch.amplitude_x1_m * 1e6
    st = branch.stable
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    for i in range(len(v) - 1):
        ax.plot(v[i:i + 2], a[i:i + 2], "-" if st[i] and st[i + 1] else "--",
                color="#1f77b4" if st[i] and st[i + 1] else "#d62728", lw=1.5)
    pair = [bool(st[i] and st[i + 1]) for i in range(len(v) - 1)]
    if any(pair):
        ax.plot([], [], "-", color="#1f77b4", label="stable orbit")
    if not all(pair):
        ax.plot([], [], "--", color="#d62728", label="unstable orbit")
    if thick:   # the normal form r = sqrt(-g1 (h - h_c) / g2), on its side
        h = 1.0 / branch.values
        r2 = -hopf.g1 * (h - hopf.critical_inverse_thickness_per_m) / hopf.g2
        ok = r2 > 0
        ax.plot(v[ok], np.sqrt(r2[ok]) * 1e6, ":", color="#555", label="normal form")
    for f in branch.folds:
        ax.plot(f.value * scale, f.orbit.amplitude_x1_m * 1e6, "ko", ms=5)
    if branch.folds:
        ax.plot([], [], "ko", ms=5, label="fold")
    ax.set_xlabel(f"{'cover thickness' if thick else 'speed'} [{unit}]")
    ax.set_ylabel("amplitude of x1 (half peak-to-peak) [µm]")
    at = (f"{hopf.speed_mps * 60:g} m/min, s_c = {hopf.critical_thickness_m * 1e3:.4f} mm" if thick
          else f"s = {hopf.critical_thickness_m * 1e3:g} mm, v_c = {hopf.speed_mps * 60:.1f} m/min")
    ax.set_title(f"periodic orbits from the {hopf.kind} Hopf point\n{at}, hold {hopf.hold}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def _in_user_units(reason: str) -> str:
    """The continuation's stop reason (nip_twin.analysis.continuation: "... thickness =
    0.000722489", "speed = 9.94456", SI) with the value in mm or m/min."""
    import re

    def user(m):
        name, value = m.group(1), float(m.group(2))
        return f"{name} = {value * 1e3:.5g} mm" if name == "thickness" else f"{name} = {value * 60:.5g} m/min"

    return re.sub(r"\b(thickness|speed) = ([-+0-9.eE]+)", user, reason)


def cmd_orbits(args) -> int:
    from .analysis import stepped_outside

    p = require_damping(load_parameters(args))
    try:
        hopf, branch = _branch(args, p)
    except ParameterError as exc:
        if str(exc).startswith("--"):          # a refusal of the command line itself
            raise
        raise stepped_outside(p, exc) from None
    if args.plot:
        _plot(branch, hopf, args.plot)
    if args.json:
        print(dumps(branch.as_dict()))
        return 0
    thick = branch.parameter == "thickness"
    print(f"branch in {branch.parameter} from the {hopf.kind} Hopf point at "
          + (f"s_c = {hopf.critical_thickness_m * 1e3:.5f} mm, {number(hopf.speed_mps * 60)} m/min"
             if thick else f"{hopf.speed_mps * 60:.4f} m/min, s = {number(p.thickness_m * 1e3)} mm")
          + f" ({number(hopf.chatter_frequency_Hz)} Hz; hold {p.hold})")
    print(f"orbits: {len(branch.orbits)}")
    print(f"stopped: {_in_user_units(branch.stop_reason)}")
    print(f"({AMPLITUDE} over the period)")
    print("| s [mm] | speed [m/min] | x1 amplitude [µm] | force amplitude [kN] | f [Hz] | contact lost [%] "
          "| max Floquet |μ| | stable |")
    print("|---|---|---|---|---|---|---|---|")
    for r in branch.table():
        print(f"| {r['thickness_m'] * 1e3:.5f} | {r['speed_mps'] * 60:.3f} | {number(r['amplitude_x1_m'] * 1e6)} | "
              f"{number(r['amplitude_force_N'] / 1e3)} | {number(r['frequency_Hz'])} | "
              f"{100 * r['contact_loss_fraction']:.1f} | {r['max_multiplier']:.5f} | {'yes' if r['stable'] else 'no'} |")
    for f in branch.folds:
        where = f"{f.value * 1e3:.5f} mm" if thick else f"{f.value * 60:.4f} m/min"
        print(f"fold at {where}: x1 amplitude {number(f.orbit.amplitude_x1_m * 1e6)} µm, contact lost "
              f"{100 * f.orbit.contact_loss_fraction:.1f} % of the period")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def register(sub) -> None:
    thickness, speed = spec_number("thickness_mm"), spec_number("speed_mpm")
    sp = sub.add_parser("orbits")
    add_parameter_flags(sp)
    sp.add_argument("--near-mm", dest="near_mm", type=thickness,
                    help="branch in thickness from the crossing nearest this [mm] (default: --thickness-mm)")
    add_range_flag(sp, "--range-mm", thickness,
                   "thickness range of the branch [mm] (default ±30 %% of the crossing)")
    sp.add_argument("--near-mpm", dest="near_mpm", type=speed,
                    help="instead: branch in speed from the crossing nearest this speed [m/min], at --thickness-mm")
    add_range_flag(sp, "--range-mpm", speed,
                   "speed range of the branch [m/min] (default ±15 %% of --near-mpm)")
    sp.add_argument("--points", type=Number(1, 1000, integer=True), default=50, help="most orbits (default 50)")
    sp.add_argument("--harmonics", type=Number(4, 128, integer=True), default=32,
                    help="harmonics of the balance (default 32)")
    add_json_flag(sp)
    sp.add_argument("--plot", type=OutputPath((".png",)), help="write the branch as a figure (PNG)")
    sp.set_defaults(func=cmd_orbits)

