"""The twin's response at a record's samples.

A run is a parameter set (at the record's operating point), a state (x1, v1, x2, v2) at its
first sample and the DDE's past before it (the record's own, :mod:`nip_twin.history`, or the
state held over the past revolution). It runs in :class:`nip_twin.integrator.NipIntegrator`
on a step that divides the sample period (``record_every`` steps per sample), so the model
is read at the record's own sample times. Quantities (docs/model.md): x1, x2, y = x1 − x2,
v1, v2, the total contact force N (eqs. (7)-(8)) and the accelerations from the equations of
motion (11)-(12), a1 = (−c1 v1 − k1 x1 − (N − N0)) / m1, a2 = (−c2 v2 − k2 x2 + (N − N0)) / m2.
"""

from __future__ import annotations

import numpy as np

from ..integrator import DEFAULT_DT_S, NipIntegrator, Samples, sample_step
from ..params import NipParameters

__all__ = ["rest_value", "segment_response"]


def rest_value(quantity: str, params: NipParameters) -> float:
    """The quantity at the static equilibrium (N0 for the force, 0 for the deviations)."""
    return params.static_force_N if quantity == "force" else 0.0


def _quantities(s, params_list, quantities, n_samples: int) -> dict:
    """quantity -> (n_candidates, n_samples) from integrator samples of shape (n, samples)."""
    out = {}
    for q in quantities:
        if q in ("x1", "x2", "v1", "v2"):
            out[q] = getattr(s, q)[:, :n_samples]
        elif q == "y":
            out[q] = (s.x1 - s.x2)[:, :n_samples]
        elif q == "force":
            out[q] = s.force[:, :n_samples]
        elif q in ("a1", "a2"):
            i = q[1]
            m = np.array([getattr(p, f"mass{i}_kg") for p in params_list])[:, None]
            k = np.array([getattr(p, f"stiffness{i}_N_per_m") for p in params_list])[:, None]
            c = np.array([getattr(p, f"damping{i}_Ns_per_m") for p in params_list])[:, None]
            dn = s.force - np.array([p.static_force_N for p in params_list])[:, None]
            x, v = getattr(s, "x" + i), getattr(s, "v" + i)
            sign = -1.0 if i == "1" else 1.0
            out[q] = ((-c * v - k * x + sign * dn) / m)[:, :n_samples]
        else:  # pragma: no cover - guarded by Dataset
            raise ValueError(q)
    return out


def segment_response(params: NipParameters, initial, past, n_samples: int, sample_period_s: float, quantities,
                     max_step_s: float = DEFAULT_DT_S) -> dict:
    """One candidate's quantities at n_samples samples from the state ``initial`` (x1, v1, x2,
    v2) at the first, with ``past`` the DDE's history before it (a callable of
    :class:`NipIntegrator`, e.g. :meth:`MeasuredPast.at`, or "constant"). quantity -> (n,)."""
    dt, every = sample_step(sample_period_s, max_step_s)
    integ = NipIntegrator(params, dt, initial=initial, past=past, record_every=every)
    first = integ.current_sample()
    run = integ.advance_steps((n_samples - 1) * every)
    # only the fields the quantities read (x1, v1, x2, v2, force), the rest left empty
    used = ("x1", "v1", "x2", "v2", "force")
    s = Samples(**{f: (np.concatenate([getattr(first, f), getattr(run, f)])[None, :] if f in used else None)
                   for f in Samples.__dataclass_fields__})
    return {q: v[0] for q, v in _quantities(s, [params], quantities, n_samples).items()}
