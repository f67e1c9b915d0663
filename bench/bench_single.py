"""Single trajectory: nip_twin (fixed-step RK4, numba) against jitcdde at equal accuracy.

    .venv/bin/python bench/bench_single.py [--duration 10] [--json out.json] [--quick]

10 s of the default model at 490 m/min, s = 1 mm, from x1 kicked by 1e-6 m with a constant
past (the initial condition of tests/test_integrator.py), x1 sampled at 1 kHz.
1. Reference: jitcdde at atol 1e-15, rtol 1e-11, max_step 1e-3 s (as the tests).
2. nip_twin at its default step 1e-4 s: wall time (best of N, compiled) and max |x1 − ref|.
3. jitcdde tolerance search: for atol = rtol × scale (scale 1e-3, 1e-6, 1e-9 m), rtol from
   1e-3 down by decades (then half a decade back), the loosest rtol whose max error is at
   most nip_twin's; of these the
   fastest is jitcdde "at equal accuracy", timed best of N. Its C compile time is reported
   separately and is not in the ratio (it is paid once per model, or once per sweep with
   control parameters, bench_ensemble).
"""

from __future__ import annotations

import time

import numpy as np

from _common import KICK, best_of, cli, finish, jitcdde_model, jitcdde_run, row

BENCH = "a. single trajectory"


def main(argv=None):
    ap = cli(__doc__.splitlines()[0], lambda a: a.add_argument("--duration", type=float, default=10.0))
    args = ap.parse_args(argv)
    from nip_twin.integrator import DEFAULT_DT_S, simulate
    from nip_twin.params import NipParameters

    p = NipParameters.default().with_values(speed_mpm=490.0, thickness_mm=1.0)
    dur = args.duration
    every = int(round(1e-3 / DEFAULT_DT_S))
    times = np.arange(1, int(round(dur / 1e-3)) + 1) * 1e-3
    repeat = 2 if args.quick else 5

    t0 = time.perf_counter()
    dde = jitcdde_model(False, p)
    dde.compile_C(simplify=False, verbose=False)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = jitcdde_run(dde, times, 1e-15, 1e-11, max_step=1e-3)
    ref_s = time.perf_counter() - t0

    simulate(p, 0.01, kick_m=KICK)   # compile (or load the numba cache) outside the timing
    tn = best_of(lambda: simulate(p, dur, kick_m=KICK, record_every=every, include_initial=False), repeat)
    nip_s, nip_cpu, s = tn.wall, tn.cpu, tn.out
    assert np.allclose(s.t, times, atol=1e-12) and np.all(s.force > 0)   # smooth regime
    nip_err = float(np.max(np.abs(s.x1 - ref)))

    trials = []
    chosen = None
    for scale in (1e-3, 1e-6, 1e-9):
        for k in range(3, 12):
            rtol = 10.0 ** -k
            tj = best_of(lambda: jitcdde_run(dde, times, rtol * scale, rtol), 1)
            x, wall = tj.out, tj.wall
            err = float(np.max(np.abs(x - ref))) if np.all(np.isfinite(x)) else float("inf")
            trials.append({"atol": rtol * scale, "rtol": rtol, "wall_s": wall, "cpu_s": tj.cpu, "max_err_m": err})
            if err <= nip_err:
                ok = trials[-1]
                if k > 3:   # half a decade looser, between this rtol and the failing one
                    tj = best_of(lambda: jitcdde_run(dde, times, rtol * 10**0.5 * scale, rtol * 10**0.5), 1)
                    x, wall = tj.out, tj.wall
                    err = float(np.max(np.abs(x - ref))) if np.all(np.isfinite(x)) else float("inf")
                    trials.append({"atol": rtol * 10**0.5 * scale, "rtol": rtol * 10**0.5,
                                   "wall_s": wall, "cpu_s": tj.cpu, "max_err_m": err})
                    if err <= nip_err:
                        ok = trials[-1]
                if chosen is None or ok["wall_s"] < chosen["wall_s"]:
                    chosen = ok
                break
    rows = [row(BENCH, f"jitcdde reference (atol 1e-15, rtol 1e-11), {dur:g} s", ref_s, "s",
                note="not in a ratio"),
            row(BENCH, "nip_twin max error vs reference (dt 1e-4 s)", nip_err, "m",
                baseline="kick", baseline_value=KICK, note="x1 at 1 kHz")]
    extra = {"nip_err_m": nip_err, "trials": trials, "compile_s": compile_s}
    if chosen is None:
        rows.append(row(BENCH, "jitcdde at equal accuracy", None, "s",
                        note="no tolerance down to rtol 1e-11 reached nip_twin's error"))
    else:
        tj = best_of(lambda: jitcdde_run(dde, times, chosen["atol"], chosen["rtol"]), max(1, repeat - 2))
        jit_s = min(tj.wall, chosen["wall_s"])
        jit_cpu = min(tj.cpu, chosen["cpu_s"])
        extra["jitcdde_atol"], extra["jitcdde_rtol"] = chosen["atol"], chosen["rtol"]
        rows += [
            row(BENCH, f"jitcdde wall, loosest tolerance reaching it (atol {chosen['atol']:.1e}, "
                f"rtol {chosen['rtol']:.1e}; error {chosen['max_err_m']:.2g} m)", jit_s, "s"),
            row(BENCH, f"nip_twin wall, {dur:g} s simulated", nip_s, "s", baseline="jitcdde at equal accuracy",
                baseline_value=jit_s, ratio=jit_s / nip_s, cpu_ratio=jit_cpu / nip_cpu,
                goal="ratio >= 1 (x faster)", note="ratio = jitcdde time / nip_twin time"),
        ]
    rows.append(row(BENCH, "jitcdde C compile (once per model)", compile_s, "s", note="excluded from the ratio"))
    finish(args, rows, extra)
    print("\njitcdde tolerance search (atol, rtol, wall s, max error m):")
    for t in trials:
        print(f"  {t['atol']:.1e} {t['rtol']:.1e} {t['wall_s']:.3f} {t['max_err_m']:.3g}")


if __name__ == "__main__":
    main()
