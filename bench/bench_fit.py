"""Calibration: fit time for two 30 s records at 2.5 kHz with eight free parameters.

    .venv/bin/python bench/bench_fit.py [--json out.json] [--quick]

Records: the twin at nip_twin.synthetic_plant.far_parameters() at 490 m/min (stable, decays)
and 480 m/min (unstable, grows into a limit cycle), from x1 = 20 µm held over the past, x1,
x2 (0.2 µm noise) and the force (50 N noise) at 2.5 kHz, 75 001 samples each. Free: the
default list with a force signal (both masses, stiffnesses and roll damping, c_e and the
contact coefficient), started at the packaged defaults (only the load, 45 kN, is the
plant's); the segment states solved inside the fit (docs/calibration.md section 2).
Baseline in the same run: one ``simulate()`` of each record (30 s at dt = 1e-4 s, the fit's
final step), i.e. two simulations. Goal: < 10 s wall (issue 21). BLAS threads default to 1 (as bench_batch_estimator.py: with 2 threads on the shared
machine a 417 × 417 eigh took seconds instead of 60 ms). ``--quick``: 10 s records.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from _common import best_of, cli, finish, row  # noqa: E402

BENCH = "i. calibration fit"
FREE = ["mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m",
        "damping2_Ns_per_m", "relaxation_fraction", "contact_coefficient_N_per_m3"]


def _records(duration_s, seed=0):
    import numpy as np

    from nip_twin.fit import Dataset
    from nip_twin.integrator import NipIntegrator
    from nip_twin.synthetic_plant import far_parameters

    noise = {"x1": 0.2e-6, "x2": 0.2e-6, "force": 50.0}
    rng = np.random.default_rng(seed)
    out = []
    for v in (490.0, 480.0):
        p = far_parameters(speed_mpm=v)
        integ = NipIntegrator(p, 1e-4, initial=(2e-5, 0.0, 0.0, 0.0), record_every=4)
        a, b = integ.current_sample(), integ.advance_steps(int(round(duration_s * 2500)) * 4)
        col = {f: np.concatenate([getattr(a, f), getattr(b, f)]) for f in ("t", "x1", "x2", "force")}
        out.append(Dataset(col["t"], {q: col[q] + rng.normal(0, s, col[q].size) for q, s in noise.items()},
                           speed_mps=p.speed_mps, noise=noise, name=f"{v:g} m/min"))
    return out


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    from nip_twin.fit import fit
    from nip_twin.integrator import simulate
    from nip_twin.params import NipParameters
    from nip_twin.synthetic_plant import far_parameters

    duration = 10.0 if args.quick else 30.0
    truth = far_parameters()
    base = NipParameters.default().with_values(nominal_force_N=truth.nominal_force_N)
    records = _records(duration)
    fit(_records(1.0, seed=1), base, FREE)                      # first-call compilation / caches
    ops = [truth.with_values(speed_mpm=v) for v in (490.0, 480.0)]
    sim = best_of(lambda: [simulate(p, duration, kick_m=2e-5, record_every=4) for p in ops], 3)
    res = best_of(lambda: fit(records, base, FREE), 1 if not args.quick else 1)
    r = res.out
    iv = r.intervals()
    inside = sum(iv[n][0] <= getattr(truth, n) <= iv[n][1] for n in FREE)
    worst = max(abs(r.values[n] / getattr(truth, n) - 1) for n in FREE)
    stages = "; ".join(f"{s['segments']}/{s['step_s'] * 1e3:g} ms: {s['nfev']} ev, {s['time_s']:.1f} s"
                       if "nfev" in s else f"starts {s['time_s']:.1f} s" for s in r.stages)
    note = (f"{len(records[0].t_s)} samples × 3 signals × 2 records; {inside}/{len(FREE)} truths inside the 95 % "
            f"intervals, largest error {worst:.2g}; {r.nfev} residual and {r.njev} Jacobian evaluations "
            f"({stages}); simulated samples at the end {r.stages[-1]['simulated_samples']}")
    rows = [row(BENCH, f"fit, 2 × {duration:g} s at 2.5 kHz, {len(FREE)} free (wall)", res.wall, "s",
                "simulate() of both records (dt 1e-4 s)", sim.wall, goal="value < 10 s",
                cpu_ratio=res.cpu / sim.cpu, note=note)]
    finish(args, rows)


if __name__ == "__main__":
    main()
