"""The identical-rolls hypothesis (nip_twin/fit/hypotheses.py) against the χ² closed forms,
with a stand-in for the second fit: the tests behind its mutation score (docs/RELIABILITY.md
"Mutation testing").

The likelihood-ratio test's p-values are checked against the χ² survival functions written
out (1 dof: erfc √(Λ/2); 2: e^(−Λ/2); 3: erfc √(Λ/2) + √(2Λ/π) e^(−Λ/2)), its verdict at
its exact threshold (p = level holds), and the tied fit's request — which names are tied,
from which start (the geometric mean of the pair), with which options — against a stand-in
``solver.fit`` that records its call and returns a result of chosen cost (the real fit takes
tens of seconds). No fixture beyond pytest's monkeypatch (well under a second).
"""
import math

import numpy as np
import pytest
from scipy.special import erfc

from nip_twin.fit import hypotheses as H
from nip_twin.fit import solver
from nip_twin.fit.coordinates import to_fit
from nip_twin.fit.identifiability import Verdict
from nip_twin.fit.result import FitResult
from nip_twin.params import NipParameters


def chi2_sf(x, k):
    if k == 1:
        return erfc(math.sqrt(x / 2))
    if k == 2:
        return math.exp(-x / 2)
    return erfc(math.sqrt(x / 2)) + math.sqrt(2 * x / math.pi) * math.exp(-x / 2)


def result(values, cost):
    base = NipParameters.default()
    free = tuple(values)
    u = np.array([to_fit(n, values[n]) for n in free])
    return FitResult(free=free, u=u, covariance=np.eye(len(free)), base=base, params=base, operating_points=[],
                     initial_states=[], residual_rms=[], noise=[], singular_values=np.ones(len(free)),
                     singular_vectors=np.eye(len(free)), verdicts={n: Verdict("determined", 0.0) for n in free},
                     cost=cost, n_residuals=10, nfev=1, njev=1, time_s=0.0, stages=[], modal_start={}, start_u=u)


class StandIn:
    """solver.fit's stand-in: records (datasets, base, free, start, kw), returns cost ``cost``."""

    def __init__(self, cost):
        self.cost, self.calls = cost, []

    def __call__(self, datasets, base, free, start=None, **kw):
        self.calls.append((datasets, base, list(free), dict(start), kw))
        return result({n: 0.5 for n in free}, self.cost)


FREE = {"mass1_kg": 4000.0, "mass2_kg": 9000.0, "stiffness1_N_per_m": 2e8, "stiffness2_N_per_m": 8e8,
        "damping1_Ns_per_m": 1e4, "damping2_Ns_per_m": 4e4, "relaxation_fraction": 0.02}


def test_all_three_pairs_tied(monkeypatch):
    fake = StandIn(cost=103.0)
    monkeypatch.setattr(solver, "fit", fake)
    free = result(FREE, cost=100.0)
    t = H.compare_identical_rolls(free, ["d1", "d2"], max_nfev=5)
    (datasets, base, tied_free, start, kw), = fake.calls
    assert datasets == ["d1", "d2"] and base is free.base
    assert tied_free == ["mass1_kg=mass2_kg", "stiffness1_N_per_m=stiffness2_N_per_m",
                         "damping1_Ns_per_m=damping2_Ns_per_m", "relaxation_fraction"]
    assert start["mass1_kg=mass2_kg"] == pytest.approx(6000.0, rel=1e-12)
    assert start["stiffness1_N_per_m=stiffness2_N_per_m"] == pytest.approx(4e8, rel=1e-12)
    assert start["damping1_Ns_per_m=damping2_Ns_per_m"] == pytest.approx(2e4, rel=1e-12)
    assert start["relaxation_fraction"] == pytest.approx(0.02, rel=1e-12)
    assert kw == {"max_nfev": 5, "undetermined": "warn"}
    assert (t.name, t.dof, t.level) == ("identical rolls", 3, 0.05)
    assert t.statistic == pytest.approx(6.0, rel=1e-12)
    assert t.p_value == pytest.approx(chi2_sf(6.0, 3), rel=1e-10)
    assert t.tied.cost == 103.0 and t.holds                  # p = 0.112
    assert t.text() == ("identical rolls (one mass, stiffness and damping): likelihood ratio 6 on 3 degrees of "
                        "freedom, p = 0.112: the records do not tell the rolls apart: the identical-rolls fit is "
                        "proposed")


def test_one_pair_and_the_caller_s_options(monkeypatch):
    fake = StandIn(cost=110.0)
    monkeypatch.setattr(solver, "fit", fake)
    values = {"stiffness2_N_per_m": 8e8, "mass1_kg": 4000.0, "stiffness1_N_per_m": 2e8}
    t = H.compare_identical_rolls(result(values, cost=100.0), ["d"], level=0.01, undetermined="raise")
    tied_free, start, kw = fake.calls[0][2:]
    # the tie takes the pair's place at its first member; the unpaired mass stays
    assert tied_free == ["mass1_kg", "stiffness1_N_per_m=stiffness2_N_per_m"]
    assert start == pytest.approx({"mass1_kg": 4000.0, "stiffness1_N_per_m=stiffness2_N_per_m": 4e8}, rel=1e-12)
    assert kw == {"undetermined": "raise"}
    assert t.dof == 1 and t.statistic == pytest.approx(20.0, rel=1e-12)
    assert t.p_value == pytest.approx(chi2_sf(20.0, 1), rel=1e-9)
    assert not t.holds
    assert t.text().endswith("likelihood ratio 20 on 1 degrees of freedom, p = 7.74e-06: the rolls differ")


def test_a_tied_fit_lower_than_the_free_one_gives_zero(monkeypatch):
    """Λ = max(0, 2 ΔC): a tied fit that found a lower cost (a better minimum) is no evidence."""
    monkeypatch.setattr(solver, "fit", StandIn(cost=99.0))
    t = H.compare_identical_rolls(result({"mass1_kg": 1.0, "mass2_kg": 1.0, "damping1_Ns_per_m": 1.0,
                                          "damping2_Ns_per_m": 2.0}, cost=100.0), [])
    assert t.statistic == 0.0 and t.dof == 2 and t.p_value == 1.0 and t.holds


def test_nothing_to_tie():
    with pytest.raises(ValueError, match=r"^the fit frees no roll pair \(mass1/mass2, stiffness1/2, damping1/2\): "
                                         r"nothing to tie$"):
        H.compare_identical_rolls(result({"mass1_kg": 1.0, "stiffness2_N_per_m": 1.0}, 1.0), [])


def test_verdict_at_the_level():
    """holds ⇔ p ≥ level: at p = level exactly it holds; just below it does not."""
    tied = result({"mass1_kg": 1.0}, 0.0)
    lam = 7.814727903251178                      # χ²₃'s 95 % quantile
    p = chi2_sf(lam, 3)
    assert p == pytest.approx(0.05, rel=1e-12)
    assert H.HypothesisTest("h", lam, 3, 0.05, 0.05, tied).holds
    assert not H.HypothesisTest("h", lam, 3, 0.05 - 1e-12, 0.05, tied).holds
    assert H.HypothesisTest("h", lam, 3, 0.05 + 1e-12, 0.05, tied).holds


def test_roll_pairs():
    assert H.ROLL_PAIRS == (("mass1_kg", "mass2_kg"), ("stiffness1_N_per_m", "stiffness2_N_per_m"),
                            ("damping1_Ns_per_m", "damping2_Ns_per_m"))
