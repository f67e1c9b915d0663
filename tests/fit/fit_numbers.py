"""The numbers docs/calibration.md section 5 states for the recovery tests, measured:

    python tests/fit/fit_numbers.py [--coverage 100]

The fit of tests/fit/test_fit.py (two 3 s records of far_parameters() at 490 and 480 m/min
from jitcdde, x1, x2 and the force, from the packaged defaults): largest relative error and largest
|error| / standard error over the eight parameters, the residual / noise range, and the
fitted twin's critical thickness and chatter frequency errors at both speeds; with
``--coverage N`` the coverage of tests/fit/test_coverage.py over N seeds.
"""

import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
_HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(_HERE.parents[1]), str(_HERE)]


def report(name, r, truth, speeds, noise):
    from nip_twin.analysis.stability import assess

    rel = max(abs(r.values[n] / getattr(truth, n) - 1) for n in r.free)
    zs = max(abs(r.values[n] - getattr(truth, n)) / r.standard_errors[n] for n in r.free)
    ratios = [rms[q] / noise[q] for rms in r.residual_rms for q in rms]
    dth, dfr = [], []
    for k, v in enumerate(speeds):
        a, b = assess(truth.with_values(speed_mpm=v)), assess(r.operating_points[k])
        dth.append(abs(b.critical_thickness_m / a.critical_thickness_m - 1))
        dfr.append(abs(b.chatter_frequency_Hz - a.chatter_frequency_Hz))
    print(f"{name}: {len(r.free)} free, {r.time_s:.1f} s; largest relative error {rel:.2g}, largest |error|/se "
          f"{zs:.2f}; residual/noise {min(ratios):.4f}..{max(ratios):.4f}; critical thickness error "
          f"{max(dth):.2g} (relative), chatter frequency error {max(dfr):.2g} Hz; verdicts "
          f"{sorted({v.status for v in r.verdicts.values()})}")


def coverage(n_seeds):
    import numpy as np
    from test_coverage import _coverage

    inside, z = _coverage(range(n_seeds))
    print(f"test_coverage over {n_seeds} seeds: {int(inside.sum())} of {inside.size} intervals hold the truth "
          f"({100 * inside.mean():.1f} %; per parameter {inside.reshape(-1, 3).sum(axis=0).tolist()}), standardised "
          f"errors mean {np.mean(z):.3f}, sd {np.std(z):.3f}")


def main():
    import argparse

    import tempfile

    from fit_records import NOISE, STABLE_MPM, TRUTH, UNSTABLE_MPM
    from nip_twin.fit import fit
    from nip_twin.params import NipParameters
    from test_fit import records
    from tests.foreign import jitc

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coverage", type=int, default=0, help="also the coverage over this many seeds")
    args = ap.parse_args()
    base = NipParameters.default().with_values(nominal_force_N=TRUTH.nominal_force_N)
    module = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or tempfile.mkdtemp()))
    report("test_fit", fit(records(module), base), TRUTH, (STABLE_MPM, UNSTABLE_MPM), NOISE)
    if args.coverage:
        coverage(args.coverage)


if __name__ == "__main__":
    main()
