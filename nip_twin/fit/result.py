"""The result of a fit: values, uncertainty, identifiability, and the parameter file."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..params import NipParameters
from . import coordinates

__all__ = ["FitResult", "sample_u", "sample_params", "consistent"]

_Z95 = 1.959963984540054


def consistent(p: NipParameters) -> NipParameters:
    """p with the held quantity's partner set to its derived value (the nominal penetration
    δ0 under ``hold: load``, the static force N0 under ``hold: penetration``), so that a
    parameter file read with the other hold gives the same nip."""
    if p.hold == "load":
        return p.replace(nominal_penetration_m=p.penetration_m)
    return p.replace(nominal_force_N=p.static_force_N)


def sample_u(u, covariance, n: int, seed: int = 0) -> np.ndarray:
    """n draws (n, p) of fit coordinates from the normal N(u, covariance)."""
    rng = np.random.default_rng(seed)
    cov = np.asarray(covariance, dtype=float)
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    a = v * np.sqrt(np.clip(w, 0.0, None))
    return np.asarray(u, dtype=float) + rng.standard_normal((n, len(u))) @ a.T


def sample_params(free, u, covariance, at: NipParameters, n: int, seed: int = 0) -> list:
    """n parameter sets: ``at`` with the ``free`` parameters drawn from N(u, covariance) in
    fit coordinates; draws outside the parameters' ranges are redrawn. Also what a saved
    fit (``nip-twin fit``'s OUT.fit.json: free, u, covariance) is sampled with."""
    out, k = [], 0
    while len(out) < n and k < 20:
        for ui in sample_u(u, covariance, 2 * (n - len(out)) + 4, seed + 7919 * k):
            try:
                out.append(coordinates.apply(at, free, ui))
            except ValueError:
                continue
            if len(out) == n:
                break
        k += 1
    return out


@dataclass
class FitResult:
    """What :func:`nip_twin.fit.fit` found.

    free: the fitted parameter names; u: their values in fit coordinates (ln, or logit for
    c_e); covariance: of u (the parameter block, initial states marginalised); params: the
    base with the fitted values (the base's operating point); operating_points: the fitted
    parameters at each record's operating point; initial_states: fitted (x1, v1, x2, v2) per
    record, at the record's sample ``start_samples[r]`` (one delay in where the record's own
    past is the model's history, else 0); residual_rms / noise: per record, quantity -> RMS of
    the residual / the measured (out-of-band) noise std the residuals are whitened by [SI];
    unexplained: (record, quantity, residual RMS, noise) of every signal whose residual exceeds
    ``EXPLAINED_RATIO`` times its noise (verdicts are then "no verdict"); equation_error: the
    equation-error start (its sign problems name a signal recorded with the wrong sign); singular_values, singular_vectors (columns, in the order of ``free``): of the scaled
    Jacobian with the initial states projected out (identifiability.py); verdicts: name ->
    Verdict ("no verdict" for all when a signal is unexplained); combinations: where a
    parameter is not determined, the combinations Σ d_i ln p_i the records do fix (dicts with
    "coefficients", "value", "half_width" (95 %), "text"); cost: ½ Σ whitened residual²; stages: the horizon stages (solver.py);
    decrement: the Gauss–Newton decrement at the end, ½ |P r|² (P the projection on the
    Jacobian's columns: half the squared length of the step still to go, in standard errors;
    above ``STOPPED_SHORT`` the fit did not converge and no verdict is "determined")."""

    free: tuple
    u: np.ndarray
    covariance: np.ndarray
    base: NipParameters
    params: NipParameters
    operating_points: list
    initial_states: list
    residual_rms: list
    noise: list
    singular_values: np.ndarray
    singular_vectors: np.ndarray
    verdicts: dict
    cost: float
    n_residuals: int
    nfev: int
    njev: int
    time_s: float
    stages: list
    modal_start: dict
    start_u: np.ndarray
    start_samples: list = field(default_factory=list)
    equation_error: object = None
    unexplained: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    combinations: list = field(default_factory=list)
    decrement: float = float("nan")

    # ------------------------------------------------------------------ values
    @property
    def values(self) -> dict:
        """name -> fitted value [SI = file units]."""
        return {n: coordinates.from_fit(n, u) for n, u in zip(self.free, self.u)}

    @property
    def fit_standard_errors(self) -> dict:
        """name -> standard error in fit coordinates (≈ relative standard error)."""
        return {n: math.sqrt(max(self.covariance[i, i], 0.0)) for i, n in enumerate(self.free)}

    @property
    def standard_errors(self) -> dict:
        """name -> standard error of the value [SI] (delta method from the fit coordinate)."""
        se = self.fit_standard_errors
        return {n: coordinates.derivative_of_value(n, u) * se[n] for n, u in zip(self.free, self.u)}

    def intervals(self, level: float = 0.95) -> dict:
        """name -> (low, high) [SI]: the normal interval in fit coordinates, mapped back (so
        positive parameters stay positive and c_e stays in (0, 1))."""
        from scipy.special import ndtri

        if not 0 < level < 1:
            raise ValueError(f"level = {level!r} must be in (0, 1)")
        z = float(ndtri(0.5 + 0.5 * level))
        se = self.fit_standard_errors
        return {n: (coordinates.from_fit(n, u - z * se[n]), coordinates.from_fit(n, u + z * se[n]))
                for n, u in zip(self.free, self.u)}

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the fitted parameters (order of ``free``)."""
        d = np.sqrt(np.clip(np.diag(self.covariance), 1e-300, None))
        return self.covariance / np.outer(d, d)

    @property
    def relative_singular_values(self) -> np.ndarray:
        s = np.asarray(self.singular_values)
        return s / s.max() if s.size and s.max() > 0 else s

    # ------------------------------------------------------------------ sampling
    def sample_u(self, n: int, seed: int = 0) -> np.ndarray:
        """n draws (n, p) of the fit coordinates from the normal N(u, covariance)."""
        return sample_u(self.u, self.covariance, n, seed)

    def sample_params(self, n: int, seed: int = 0, at: NipParameters | None = None) -> list:
        """n parameter sets drawn from the fit's distribution, at the operating point of
        ``at`` (default: the base's); draws outside the parameters' ranges are redrawn."""
        return sample_params(self.free, self.u, self.covariance, self.params if at is None else at, n, seed)

    # ------------------------------------------------------------------ output
    def summary(self) -> dict:
        """JSON-able summary: values, standard errors, 95 % intervals, correlation, verdicts,
        residual RMS and singular values."""
        iv = self.intervals()
        return {
            "free": list(self.free),
            "values": self.values,
            "standard_errors": self.standard_errors,
            "intervals_95": {n: list(v) for n, v in iv.items()},
            "correlation": self.correlation.tolist(),
            "verdicts": {n: v.as_dict() for n, v in self.verdicts.items()},
            "relative_singular_values": self.relative_singular_values.tolist(),
            "residual_rms": self.residual_rms,
            "noise": self.noise,
            "initial_states": [list(map(float, z)) for z in self.initial_states],
            "start_samples": [int(a) for a in self.start_samples],
            "unexplained": [{"record": n, "signal": q, "residual_rms": v, "noise": s}
                            for n, q, v, s in self.unexplained],
            "cost": self.cost, "n_residuals": self.n_residuals, "nfev": self.nfev, "njev": self.njev,
            "time_s": self.time_s, "stages": self.stages, "warnings": list(self.warnings),
            "determined_combinations": list(self.combinations), "decrement": self.decrement,
        }

    def to_parameter_file(self, path, node_name: str = "/**", at: NipParameters | None = None) -> Path:
        """Write the fitted parameters as a ROS 2 parameter file (``/**: ros__parameters``),
        every name of config/nip.yaml, at the base's operating point (or that of ``at``), with
        the fit's values, 95 % intervals and verdicts as comments above. Read back by
        :meth:`NipParameters.from_yaml`; the simulator, monitor and replay nodes take it as
        ``--params-file``."""
        p = consistent(self.params if at is None else coordinates.apply(at, self.free, self.u))
        iv = self.intervals()
        lines = ["# nip_twin fitted parameters (nip_twin.fit; method: docs/calibration.md)"]
        for n, v in self.values.items():
            lo, hi = iv[n]
            verdict = self.verdicts.get(n)
            lines.append(f"#   {n} = {v:.6g}  95 % interval [{lo:.6g}, {hi:.6g}]"
                         + (f"  {verdict.status}" if verdict else ""))
        body = yaml.safe_dump({node_name: {"ros__parameters": p.to_mapping()}}, sort_keys=False)
        path = Path(path)
        path.write_text("\n".join(lines) + "\n" + body)
        return path
