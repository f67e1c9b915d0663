"""Periodic orbits: a 50-orbit branch by continuation, against one 10 s simulation.

    .venv/bin/python bench/bench_orbits.py [--json out.json] [--quick] [--table]

Baseline: one ``simulate()`` of 10 s of the default model (490 m/min, s = 1 mm, step 1e-4 s,
compiled), measured in the same run.
* ``continue_branch`` at 480 m/min, hold penetration, from the supercritical Hopf point near
  1.0338 mm towards thinner covers (into contact loss, 0.7 mm at most, arclength step ≤ 0.06):
  50 orbits (K = 32 harmonics, AFT grid 512), each with its Floquet multipliers (Hill matrix,
  tracked) — goal < 2 s;
* one ``monodromy_multipliers`` call (the global check) on an orbit of that branch.

``--table`` prints instead the tables of docs/analysis.md "Periodic orbits": convergence in
the number of harmonics and in the AFT grid (an orbit in contact, one with contact loss, the
speed fold of the default parameters), and the orbit beside the normal form and the settled
simulation at 1, 2, 5, 10 % from the 480 m/min edges under both holds (≈ 1 min).
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # tiny dense matrices: threads only cost

from _common import best_of, cli, finish, row  # noqa: E402

BENCH = "e. periodic orbits"


def _branch(max_points=50):
    from nip_twin.analysis.continuation import continue_branch
    from nip_twin.analysis.normal_form import normal_form
    from nip_twin.params import NipParameters

    p = NipParameters.default().with_values(speed_mpm=480.0, hold="penetration")
    hp = normal_form(p, 1.0338e-3)
    return lambda: continue_branch(p, hp, max_points=max_points, range_=(0.7e-3, 1.2e-3), max_step=0.06)


def main(argv=None):
    ap = cli(__doc__.splitlines()[0], lambda a: a.add_argument("--table", action="store_true",
                                                               help="print the docs tables instead"))
    args = ap.parse_args(argv)
    if args.table:
        tables()
        return
    from nip_twin.analysis.floquet import monodromy_multipliers
    from nip_twin.integrator import simulate
    from nip_twin.params import NipParameters

    repeat = 2 if args.quick else 4
    p = NipParameters.default()
    simulate(p, 0.1)                                  # compile
    base = best_of(lambda: simulate(p, 10.0), repeat)
    rows = [row(BENCH, "simulate() 10 s, default model (baseline)", base.wall, "s")]
    run = _branch()
    run()                                             # warm caches (numba force kernel)
    tb = best_of(run, repeat)
    br = tb.out
    n = len(br.orbits)
    rows.append(row(BENCH, f"continue_branch: {n} orbits with Floquet multipliers", tb.wall, "s",
                    baseline="one simulate() 10 s", baseline_value=base.wall, goal="< 2 s",
                    cpu_ratio=tb.cpu / base.cpu,
                    note=f"{1e3 * br.thickness_m[0]:.4f} → {1e3 * br.thickness_m[-1]:.4f} mm, "
                         f"x1 up to {1e6 * br.amplitude_x1_m.max():.0f} µm, contact loss up to "
                         f"{100 * br.contact_loss_fraction.max():.0f} %, all stable: {bool(br.stable.all())}"))
    orb = br.orbits[n // 2]
    tm = best_of(lambda: monodromy_multipliers(orb), max(1, repeat - 1))
    rows.append(row(BENCH, "monodromy_multipliers (global check), one orbit", tm.wall, "s",
                    baseline="one simulate() 10 s", baseline_value=base.wall,
                    note=f"|μ|max {abs(tm.out[0][0]):.5f} vs Hill {orb.max_multiplier:.5f}"))
    finish(args, rows, {"branch": br.as_dict()})


def tables():
    import numpy as np

    from nip_twin.analysis.bifurcation import settled_amplitude
    from nip_twin.analysis.continuation import continue_branch
    from nip_twin.analysis.normal_form import normal_form
    from nip_twin.analysis.orbits import orbit_at_amplitude, orbit_start, periodic_orbit
    from nip_twin.analysis.stability import speed_crossings
    from nip_twin.integrator import NipIntegrator
    from nip_twin.params import NipParameters

    pen = NipParameters.default().with_values(speed_mpm=480.0, hold="penetration")
    hp = normal_form(pen, 1.0338e-3)
    print("### Convergence in K (480 m/min, hold penetration, branch of 1.0338 mm)\n")
    print("| fundamental of y [δ0] | contact lost [% of period] | K | AFT grid | amplitude of x1 [µm] | rel. change | s [mm] |")
    print("|---|---|---|---|---|---|---|")
    for a in (0.6, 1.6):
        ref = None
        rows = []
        for k, g in ((4, 512), (8, 512), (16, 512), (32, 512), (32, 2048), (64, 2048), (128, 4096), (256, 8192)):
            o, _ = orbit_at_amplitude(pen, hp, a, harmonics=k, grid=g, floquet=False)
            rows.append((k, g, o))
        ref = rows[-1][2].amplitude_x1_m
        for k, g, o in rows:
            d = abs(o.amplitude_x1_m / ref - 1)
            print(f"| {a} | {100 * o.contact_loss_fraction:.1f} | {k} | {g} | {1e6 * o.amplitude_x1_m:.6f} | "
                  f"{d:.1e} | {1e3 * o.thickness_m:.7f} |")
    print("\n(rel. change: against the last row, K = 256, grid 8192.)\n")

    p = NipParameters.default()
    cr = speed_crossings(p, 8.0, 9.0)
    hs = normal_form(p.replace(speed_mps=cr[1].value), 1e-3)
    print("### Speed fold of the default parameters (hold load, 1 mm; branch of the subcritical Hopf "
          f"point at {60 * cr[1].value:.4f} m/min)\n")
    print("| K | AFT grid | fold speed [m/min] | x1 at the fold [µm] | contact lost [%] | |μ|max at the fold |")
    print("|---|---|---|---|---|---|")
    for k, g in ((32, 512), (32, 1024), (32, 2048), (32, 4096), (48, 4096)):
        br = continue_branch(p, hs, parameter="speed", max_points=30, range_=(7.3, 9.3), harmonics=k, grid=g)
        for f in br.folds:
            print(f"| {k} | {g} | {60 * f.value:.7f} | {1e6 * f.orbit.amplitude_x1_m:.3f} | "
                  f"{100 * f.orbit.contact_loss_fraction:.1f} | {f.orbit.max_multiplier:.5f} |")

    print("\n### Folds in the default parameters' range (hold load; 490 m/min in 0.7–1.4 mm, 1 mm in "
          "480–540 m/min)\n")
    print("| parameter | Hopf point | kind | orbits | end of branch | folds | stability changes |")
    print("|---|---|---|---|---|---|---|")
    from nip_twin.analysis.stability import thickness_crossings

    for c in thickness_crossings(p, 0.7e-3, 1.4e-3):
        h = normal_form(p, c.value)
        br = continue_branch(p, h, max_points=80, range_=(0.7e-3, 1.4e-3))
        _scan_row("thickness", f"{1e3 * h.critical_thickness_m:.5f} mm", h, br, 1e3, "mm")
    at_default = []
    for c in speed_crossings(p, 8.0, 9.0):
        h = normal_form(p.replace(speed_mps=c.value), 1e-3)
        br = continue_branch(p, h, parameter="speed", max_points=80, range_=(7.3, 9.3))
        _scan_row("speed", f"{60 * c.value:.4f} m/min", h, br, 60.0, "m/min")
        at_default += [(60 * c.value, r) for r in br.at(p.speed_mps)]
    print(f"\nOrbits at the default operating point ({60 * p.speed_mps:g} m/min, 1 mm; Branch.at):\n")
    print("| branch from [m/min] | x1 [µm] | force swing [kN] | f [Hz] | contact lost [%] | |μ|max | stable |")
    print("|---|---|---|---|---|---|---|")
    for v, r in at_default:
        print(f"| {v:.4f} | {1e6 * r['amplitude_x1_m']:.1f} | {1e-3 * r['amplitude_force_N']:.1f} | "
              f"{r['frequency_Hz']:.3f} | {100 * r['contact_loss_fraction']:.1f} | {r['max_multiplier']:.4f} | "
              f"{r['stable']} |")

    print("\n### The orbit beside the normal form and the simulation (480 m/min)\n")
    print("| hold | edge s_c [mm] | kind | μ | s [mm] | normal form x1 [µm] | orbit x1 [µm] | simulation x1 [µm] "
          "| orbit/sim − 1 | normal form/sim − 1 | orbit |μ|max | stable | contact lost [%] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for hold, edges in (("penetration", (1.0338e-3, 0.9662e-3)), ("load", (1.0513e-3, 0.9501e-3))):
        q = NipParameters.default().with_values(speed_mpm=480.0, hold=hold)
        for edge in edges:
            h = normal_form(q, edge)
            br = continue_branch(q, h, max_points=50, range_=(0.75e-3, 1.2e-3))
            for mu in (0.01, 0.02, 0.05, 0.10):
                s = 1.0 / (h.critical_inverse_thickness_per_m * (1 + mu))
                i = int(np.argmin(np.abs(br.thickness_m - s)))
                o = periodic_orbit(br.orbits[i].params.replace(thickness_m=s), br.orbits[i])
                nf = float(h.amplitude_x1_m(s))
                if h.kind == "supercritical":
                    sim, _ = settled_amplitude(o.params, nf, 60.0, tail_s=2.0, dt_s=1e-4,
                                               omega=2 * math.pi * h.chatter_frequency_Hz)
                    simtxt, rel = f"{1e6 * sim:.4f} (settled)", f"{o.amplitude_x1_m / sim - 1:+.1e}"
                    nfrel = f"{nf / sim - 1:+.3f}"
                else:
                    ends = []
                    for sc in (0.99, 1.01):
                        ini, past = orbit_start(o, sc)
                        smp = NipIntegrator(o.params, 1e-4, initial=ini, past=past).advance(30.0)
                        tail = smp.t > 29.0
                        ends.append(0.5 * (smp.x1[tail].max() - smp.x1[tail].min()) / o.amplitude_x1_m)
                    simtxt = f"0.99× → {ends[0]:.2f}×, 1.01× → {ends[1]:.2f}×"
                    rel, nfrel = "(bracketed to 1 %)", f"{nf / o.amplitude_x1_m - 1:+.3f} (vs orbit)"
                print(f"| {hold} | {1e3 * h.critical_thickness_m:.5f} | {h.kind} | {mu:.2f} | {1e3 * s:.5f} | "
                      f"{1e6 * nf:.4f} | {1e6 * o.amplitude_x1_m:.4f} | {simtxt} | {rel} | {nfrel} | "
                      f"{o.max_multiplier:.5f} | {o.stable} | {100 * o.contact_loss_fraction:.1f} |")


def _scan_row(name, where, h, br, scale, unit):
    st = br.stable
    changes = [f"{scale * br.values[i]:.4f} → {'stable' if st[i] else 'unstable'}"
               for i in range(1, len(st)) if st[i] != st[i - 1]]
    folds = [f"{scale * f.value:.6f} {unit} (x1 {1e6 * f.orbit.amplitude_x1_m:.1f} µm, contact lost "
             f"{100 * f.orbit.contact_loss_fraction:.0f} %)" for f in br.folds]
    print(f"| {name} | {where} | {h.kind} | {len(br.orbits)} | {scale * br.values[-1]:.4f} {unit}, x1 "
          f"{1e6 * br.amplitude_x1_m[-1]:.0f} µm ({br.stop_reason}) | {'; '.join(folds) or 'none'} | "
          f"{', '.join(changes) or 'none'} |")


if __name__ == "__main__":
    main()
