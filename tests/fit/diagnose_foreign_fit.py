"""Diagnosis of a foreign rig's fit (not collected by the default tier; run it by path):

    python -m pytest tests/fit/diagnose_foreign_fit.py -q -s          # rig 3; RIG=1 for rig 1

Prints, for the rig's fit from the defaults: each parameter's error in standard errors and
the Mahalanobis distance of the truth (χ² with len(free) degrees of freedom if the covariance
is right); the cost (states solved inside) at the fitted u and at the truth, each after 30
further state solves at fixed u (the states are solved to a tolerance inside each evaluation,
by a chord method: the fit's own cost and the re-solved one differ by that path dependence,
measured 0.6 units before issue 21's fix, ≤ 0.01 after it); and the fit again with the model's history taken
from the noise-free record (does the noisy past bias the fit?)."""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("jitcdde")

from nip_twin.fit import coordinates, fit, solver  # noqa: E402
from nip_twin.params import NipParameters  # noqa: E402

from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: E402,F401
from foreign_fits import KINDS, rig_datasets  # noqa: E402


def _errors(r, truth):
    ut = np.array([coordinates.to_fit(n, getattr(truth, n)) for n in r.free])
    du = r.u - ut
    return np.round(du / np.sqrt(np.diag(r.covariance)), 2), float(du @ np.linalg.solve(r.covariance, du))


class _Held:
    x = cost = None
    nfev, njev, status = 1, 0, 0


def _cost_at(ds, values, monkeypatch):
    """The fit's cost at fixed parameter values: every stage's optimiser replaced by 30 state solves."""
    def held(fun, x0, **kw):
        for _ in range(30):
            res = fun(x0)
        o = _Held()
        o.x, o.cost = np.asarray(x0, float), 0.5 * float(res @ res)
        return o

    with monkeypatch.context() as m:
        m.setattr(solver.optimize, "least_squares", held)
        return fit(ds, NipParameters.default(), undetermined="warn", start=values).cost


def test_diagnose(foreign_record, monkeypatch):  # noqa: F811
    seed = int(os.environ.get("RIG", "3"))
    truths, ds = rig_datasets(foreign_record, seed)
    truth = truths[0]
    r = fit(ds, NipParameters.default(), undetermined="warn")
    z, maha = _errors(r, truth)
    print(f"\nrig {seed}: free {r.free}\n errors / se {z}\n Mahalanobis {maha:.2f} (chi2 dof {len(r.free)})"
          f"\n correlation of the first four\n{np.round(r.correlation[:4, :4], 3)}\n fit's cost {r.cost:.3f}")
    fitted = {n: coordinates.from_fit(n, u) for n, u in zip(r.free, r.u)}
    print(f" cost at fitted u, states re-solved {_cost_at(ds, fitted, monkeypatch):.3f}")
    print(f" cost at the truth, states re-solved {_cost_at(ds, {n: getattr(truth, n) for n in r.free}, monkeypatch):.3f}")
    recs = [foreign_record(kind=k, seed=seed) for k in KINDS]
    orig = solver._RecordPast.__init__

    def clean_past(self, d, op):
        c = recs[next(i for i, x in enumerate(ds) if x is d)].clean
        sig = {q: (np.interp(d.t_s, c["t"] - c["t"][0], c[q]) if q in c else x) for q, x in d.signals.items()}
        orig(self, type(d)(d.t_s, sig, speed_mps=d.speed_mps, thickness_m=d.thickness_m, hold=d.hold,
                           nominal_force_N=d.nominal_force_N, nominal_penetration_m=d.nominal_penetration_m,
                           name=d.name), op)
        self.d = d

    monkeypatch.setattr(solver._RecordPast, "__init__", clean_past)
    rc = fit(ds, NipParameters.default(), undetermined="warn")
    z, maha = _errors(rc, truth)
    print(f" history from the noise-free record: errors / se {z}, Mahalanobis {maha:.2f}, cost {rc.cost:.3f}")
