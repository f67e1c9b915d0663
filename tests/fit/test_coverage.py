"""The reported 95 % intervals cover the truth about 95 % of the time (issue 15 item 7).

Short records (1.5 s at 490 and 480 m/min; x1, x2, force with white noise; a new noise
draw per seed), three free parameters started 5 % off: stiffness1, c_e and the contact
coefficient. Default tier: 10 seeds × 3 parameters = 30 intervals; at a true 95 % coverage
the count inside is ≥ 25 with probability 0.997 (binomial). The slow variant runs 100
seeds (the numbers of docs/calibration.md section 5).
"""

import numpy as np
import pytest

from nip_twin.fit import fit

from fit_records import TRUTH, pair

FREE = ["stiffness1_N_per_m", "relaxation_fraction", "contact_coefficient_N_per_m3"]
START = TRUTH.replace(stiffness1_N_per_m=1.05 * TRUTH.stiffness1_N_per_m, relaxation_fraction=0.0368,
                      contact_coefficient_N_per_m3=0.95 * TRUTH.contact_coefficient_N_per_m3)


def _coverage(seeds):
    inside, z = [], []
    for seed in seeds:
        r = fit(pair(1.5, ("x1", "x2", "force"), seed=100 + seed), START, FREE)
        iv = r.intervals()
        se = r.fit_standard_errors
        for i, n in enumerate(r.free):
            true = getattr(TRUTH, n)
            inside.append(iv[n][0] <= true <= iv[n][1])
            u_true = np.log(true / (1 - true)) if n == "relaxation_fraction" else np.log(true)
            z.append((r.u[i] - u_true) / se[n])
    return np.array(inside), np.array(z)


def test_coverage_over_10_seeds():
    inside, z = _coverage(range(10))
    assert inside.sum() >= 25, (inside.sum(), inside.size)
    assert 0.5 < np.std(z) < 1.5                 # standardised errors ~ N(0, 1): sd of 30 draws ±0.13
    assert abs(np.mean(z)) < 0.6                 # mean of 30 draws: sd 0.18


@pytest.mark.slow
def test_coverage_over_100_seeds():
    inside, z = _coverage(range(100))
    assert inside.sum() >= 0.91 * inside.size, (inside.sum(), inside.size)
    assert 0.8 < np.std(z) < 1.2
