"""A structural hypothesis the records can test: identical rolls (one mass, support stiffness
and damping for both), by a likelihood ratio.

Both fits whiten the residuals by the same measured noise (dataset.py), so the cost
C = ½ Σ r² is the negative log-likelihood up to a constant and the likelihood-ratio
statistic of the nested hypothesis is Λ = 2 (C_identical − C_free), χ² with 3 degrees of
freedom (three parameters tied) where the hypothesis holds (Wilks). The hypothesis is
proposed when its p-value P(χ²₃ > Λ) is at least ``level`` (default 0.05): the data then do
not tell the rolls apart, and the tied fit's parameters are the better determined ones.
"""

from __future__ import annotations

from dataclasses import dataclass

from scipy import stats

from . import coordinates
from .result import FitResult

__all__ = ["ROLL_PAIRS", "HypothesisTest", "compare_identical_rolls"]

ROLL_PAIRS = (("mass1_kg", "mass2_kg"), ("stiffness1_N_per_m", "stiffness2_N_per_m"),
              ("damping1_Ns_per_m", "damping2_Ns_per_m"))


@dataclass
class HypothesisTest:
    """statistic: Λ = 2 (C_tied − C_free); dof; p_value; holds: p ≥ level; tied: the fit
    under the hypothesis."""

    name: str
    statistic: float
    dof: int
    p_value: float
    level: float
    tied: FitResult

    @property
    def holds(self) -> bool:
        return self.p_value >= self.level

    def text(self) -> str:
        verdict = ("the records do not tell the rolls apart: the identical-rolls fit is proposed"
                   if self.holds else "the rolls differ")
        return (f"identical rolls (one mass, stiffness and damping): likelihood ratio {self.statistic:.3g} on "
                f"{self.dof} degrees of freedom, p = {self.p_value:.3g}: {verdict}")


def compare_identical_rolls(result: FitResult, datasets, level: float = 0.05, **fit_kw) -> HypothesisTest:
    """Fit the records again with each roll pair of ``result.free`` tied, from the mean of the
    free fit's pair (in fit coordinates), and compare the costs."""
    from .solver import fit

    free = list(result.free)
    pairs = [p for p in ROLL_PAIRS if p[0] in free and p[1] in free]
    if not pairs:
        raise ValueError("the fit frees no roll pair (mass1/mass2, stiffness1/2, damping1/2): nothing to tie")
    values = result.values
    tied_free, start = [], {}
    for n in free:
        pair = next((p for p in pairs if n in p), None)
        if pair is None:
            tied_free.append(n)
            start[n] = values[n]
        elif n == pair[0]:
            name = coordinates.tie(*pair)
            tied_free.append(name)
            start[name] = float((values[pair[0]] * values[pair[1]]) ** 0.5)
    fit_kw.setdefault("undetermined", "warn")
    tied = fit(datasets, result.base, tied_free, start=start, **fit_kw)
    lam = max(0.0, 2.0 * (tied.cost - result.cost))
    dof = len(pairs)
    return HypothesisTest("identical rolls", lam, dof, float(stats.chi2.sf(lam, dof)), level, tied)
