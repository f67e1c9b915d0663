"""Ensemble throughput: a sweep of 1000 operating points (40 speeds × 25 thicknesses).

    .venv/bin/python bench/bench_ensemble.py [--duration 1] [--jitcdde-atol A --jitcdde-rtol R]
                                             [--jitcdde-points 8] [--json out.json] [--quick]

Each point: the default model at that speed (480–540 m/min) and thickness (0.8–1.2 mm),
``--duration`` s from x1 kicked by 1e-6 m (constant past), samples at 1 kHz. Figures are
nip-steps per second (members × steps of 1e-4 s per wall second):
* ``simulate_ensemble`` back ends "numba" (the default), "numba-parallel" and "numpy";
* the single-trajectory path (``simulate`` once per point) — the baseline of the speed-up;
* jitcdde once per point at the tolerance that matches nip_twin's accuracy (bench_single's
  result, passed by bench/run; defaults below), compiled once with the parameters as control
  parameters (compile time reported, not in the ratio); timed on ``--jitcdde-points`` points
  spread over the grid and extrapolated to the 1000 (the note says so).
The "numpy" back end runs a quarter of the duration (its cost per step is constant), stated in
its note.
"""

from __future__ import annotations

import time

import numpy as np

from _common import KICK, best_of, cli, finish, jitcdde_model, jitcdde_run, row

BENCH = "b. ensemble, 1000 points"


def _args(ap):
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--jitcdde-atol", type=float, default=1e-12)
    ap.add_argument("--jitcdde-rtol", type=float, default=1e-9)
    ap.add_argument("--jitcdde-points", type=int, default=8)


def main(argv=None):
    args = cli(__doc__.splitlines()[0], _args).parse_args(argv)
    from nip_twin.integrator import DEFAULT_DT_S, simulate, simulate_ensemble
    from nip_twin.params import NipParameters

    p0 = NipParameters.default()
    speeds = np.linspace(480.0, 540.0, 40)
    thick = np.linspace(0.8, 1.2, 25)
    pts = [p0.with_values(speed_mpm=float(v), thickness_mm=float(s)) for v in speeds for s in thick]
    n = len(pts)
    dur = args.duration
    steps = int(round(dur / DEFAULT_DT_S))
    every = 10
    repeat = 1 if args.quick else 3

    # compile / load caches outside the timings
    for b in ("numba", "numba-parallel"):
        simulate_ensemble(pts[:4], 0.01, kick_m=KICK, record_every=every, backend=b)
    simulate(pts[0], 0.01)

    def single():
        return [simulate(p, dur, kick_m=KICK, record_every=every) for p in pts]

    ts = best_of(single, 1)
    single_s, single_cpu, single_out = ts.wall, ts.cpu, ts.out
    single_rate = n * steps / single_s
    rows = [row(BENCH, f"single-trajectory path: simulate() per point, {dur:g} s each", single_rate,
                "nip-steps/s", note=f"{single_s:.2f} s wall, {single_cpu:.2f} s CPU")]

    results = {}
    for b in ("numba", "numba-parallel"):
        te = best_of(lambda: simulate_ensemble(pts, dur, kick_m=KICK, record_every=every, backend=b), repeat)
        results[b] = te.out
        serial = b == "numba"
        if serial:
            ens_cpu = te.cpu
        rows.append(row(BENCH, f'simulate_ensemble backend="{b}"', n * steps / te.wall, "nip-steps/s",
                        baseline="single-trajectory path", baseline_value=single_rate,
                        cpu_ratio=single_cpu / te.cpu if serial else None,
                        note=f"{te.wall:.2f} s wall, {te.cpu:.2f} s CPU" + ("" if serial else " (all threads)")))
    dur_np = dur / 4
    tn = best_of(lambda: simulate_ensemble(pts, dur_np, kick_m=KICK, record_every=every, backend="numpy"), 1)
    out_np = tn.out
    work_np = n * int(round(dur_np / DEFAULT_DT_S))
    rows.append(row(BENCH, 'simulate_ensemble backend="numpy"', work_np / tn.wall,
                    "nip-steps/s", baseline="single-trajectory path", baseline_value=single_rate,
                    cpu_ratio=(work_np / tn.cpu) / (n * steps / single_cpu),
                    note=f"{dur_np:g} s per point, {tn.wall:.2f} s wall, {tn.cpu:.2f} s CPU"))
    # The back ends compute the same numbers (tests/test_integrator_paths.py); check here too.
    k = out_np.x1.shape[1]
    agree = max(float(np.max(np.abs(results["numba"].x1[:, :k] - out_np.x1))),
                float(np.max(np.abs(results["numba"].x1 - np.stack([s.x1 for s in single_out])))))

    t0 = time.perf_counter()
    dde = jitcdde_model(True, max_delay=1.05 * max(p.delay_s for p in pts))
    dde.compile_C(simplify=False, verbose=False)
    compile_s = time.perf_counter() - t0
    times = np.arange(1, int(round(dur / 1e-3)) + 1) * 1e-3
    sub = [pts[i] for i in np.linspace(0, n - 1, args.jitcdde_points).round().astype(int)]
    jitcdde_run(dde, times[:5], args.jitcdde_atol, args.jitcdde_rtol, params=sub[0])
    tj = best_of(lambda: [jitcdde_run(dde, times, args.jitcdde_atol, args.jitcdde_rtol, params=p) for p in sub], 1)
    errs = [float(np.max(np.abs(x - single_out[pts.index(p)].x1[1:]))) for x, p in zip(tj.out, sub)]
    jit_s = tj.wall / len(sub) * n
    jit_cpu = tj.cpu / len(sub) * n
    jit_rate = n * steps / jit_s
    rows.append(row(BENCH, f"jitcdde once per point (atol {args.jitcdde_atol:.1e}, rtol {args.jitcdde_rtol:.1e})",
                    jit_rate, "nip-steps/s (equivalent)", baseline="single-trajectory path",
                    baseline_value=single_rate, cpu_ratio=single_cpu / jit_cpu,
                    note=f"timed on {len(sub)} points, extrapolated to {n}: {jit_s:.0f} s; "
                         f"compile once {compile_s:.1f} s, not included"))
    best = max(r["value"] for r in rows[1:3])
    rows.append(row(BENCH, "best nip_twin ensemble vs jitcdde per point", best, "nip-steps/s",
                    baseline="jitcdde per point", baseline_value=jit_rate, cpu_ratio=jit_cpu / ens_cpu,
                    note='CPU ratio: backend "numba"'))
    extra = {"backend_max_abs_diff_x1_m": agree, "jitcdde_vs_nip_max_diff_m": max(errs),
             "jitcdde_compile_s": compile_s}
    finish(args, rows, extra)
    print(f"\nback ends vs single path, max |Δx1| = {agree:.3g} m; "
          f"jitcdde vs nip_twin on the subset, max |Δx1| = {max(errs):.3g} m")


if __name__ == "__main__":
    main()
