"""The harmonic-balance equations of the delayed nip and the periodic orbit they solve for
(:class:`Balance`, :class:`Orbit`); the method is described in :mod:`.orbits` (module
docstring) and docs/analysis.md "Periodic orbits". Its own module so that :mod:`.floquet`
(which linearises about an :class:`Orbit`) and :mod:`.orbits` (which solves for one and
then asks :mod:`.floquet` for its multipliers) both import it without an import circle."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import CE, DAMP, FSCALE, TWO_R, contact_force, pack
from ..params import NipParameters

__all__ = ["PARAMETERS", "PARAMETER_WEIGHT", "DEFAULT_HARMONICS", "Balance", "Orbit"]

#: Continuation parameters: name -> SI attribute of NipParameters.
PARAMETERS = {"thickness": "thickness_m", "speed": "speed_mps"}
#: Scale of the free parameter among the unknowns: p/(PARAMETER_WEIGHT p_c), so that a 10 %
#: change of the parameter weighs like an amplitude change of δ0 in the arclength.
PARAMETER_WEIGHT = 0.1
#: Default number of harmonics K (docs/analysis.md "Periodic orbits": convergence table).
DEFAULT_HARMONICS = 32


def _grid_size(harmonics: int) -> int:
    """AFT grid M_t: a power of two ≥ 16 K (the force has harmonics above K; their aliases),
    and at least 512."""
    return max(512, 1 << int(math.ceil(math.log2(16 * harmonics))))


def _force_partials(delta, delta_tau, pv, active):
    """(∂N/∂δ, ∂N/∂δ_τ, ∂N/∂δ') [N/m, N/m, N s/m]; 0 where the contact carries no load."""
    g = 1.5 * pv[FSCALE] * pv[TWO_R] * active
    return (g * np.sqrt(pv[TWO_R] * np.maximum(delta, 0.0)),
            -pv[CE] * g * np.sqrt(pv[TWO_R] * np.maximum(delta_tau, 0.0)),
            pv[DAMP] * active)


def _roll_polys(p: NipParameters):
    return ((p.mass1_kg, p.damping1_Ns_per_m, p.stiffness1_N_per_m),
            (p.mass2_kg, p.damping2_Ns_per_m, p.stiffness2_N_per_m))


class Balance:
    """The harmonic-balance equations of one parameter family (see the module docstring).

    ``base``: parameters; ``parameter``: "thickness" or "speed" (the free one), scaled by
    ``p_ref`` [m or m/s]; ``y_ref`` [m] and ``n_ref`` [N] scale y and the residual; ``grid``:
    AFT points per period M_t (default a power of two ≥ 16 K, at least 512).
    Coefficient vector c (length 2K + 1): [c_0, a_1, b_1, …, a_K, b_K] of u = y/y_ref.
    """

    def __init__(self, base: NipParameters, parameter: str, harmonics: int, y_ref: float, n_ref: float,
                 p_ref: float, grid: int | None = None):
        if parameter not in PARAMETERS:
            raise ValueError(f"parameter = {parameter!r} must be one of {', '.join(PARAMETERS)}")
        if not (isinstance(harmonics, int) and 2 <= harmonics <= 2000):
            raise ValueError(f"harmonics = {harmonics!r} must be an integer in [2, 2000]")
        self.base, self.parameter, self.attr = base, parameter, PARAMETERS[parameter]
        self.K, self.y_ref, self.n_ref, self.p_ref = harmonics, y_ref, n_ref, p_ref
        self.nt = _grid_size(harmonics) if grid is None else int(grid)
        if self.nt < 4 * harmonics + 2:
            raise ValueError(f"grid = {grid!r} must be at least 4 K + 2 = {4 * harmonics + 2} points")
        k = np.arange(1, harmonics + 1)
        th = 2 * np.pi * np.arange(self.nt) / self.nt
        self.kk = np.repeat(k, 2)                                 # harmonic of each a/b entry
        e = np.empty((self.nt, 2 * harmonics + 1))
        e[:, 0] = 1.0
        e[:, 1::2] = np.cos(np.outer(th, k))
        e[:, 2::2] = np.sin(np.outer(th, k))
        self.E = e
        self.proj = e.T * np.r_[1.0, np.full(2 * harmonics, 2.0)][:, None] / self.nt
        self._cache: dict[float, tuple] = {}

    # ------------------------------------------------------------ coefficient algebra
    def rotate(self, c, phi):
        """Coefficients of u(θ − φ)."""
        a, b = c[1::2], c[2::2]
        cs, sn = np.cos(self.kk[::2] * phi), np.sin(self.kk[::2] * phi)
        out = np.empty_like(c)
        out[0] = c[0]
        out[1::2], out[2::2] = a * cs - b * sn, a * sn + b * cs
        return out

    def dtheta(self, c):
        """Coefficients of du/dθ."""
        out = np.zeros_like(c)
        k = self.kk[::2]
        out[1::2], out[2::2] = k * c[2::2], -k * c[1::2]
        return out

    def params_at(self, value: float) -> NipParameters:
        return self.base.replace(**{self.attr: float(value)})

    def constants(self, value: float):
        """(params, pv, δ0, N0, τ, D_k) at parameter ``value`` [SI]; cached."""
        hit = self._cache.get(value)
        if hit is None:
            p = self.params_at(value)
            if len(self._cache) > 64:
                self._cache.clear()
            hit = (p, pack(p), p.penetration_m, p.static_force_N, p.delay_s, _roll_polys(p))
            self._cache[value] = hit
        return hit

    def dynamic_stiffness(self, omega, polys):
        """(D(i k ω), dD/dω) for k = 0 … K (complex arrays) [N/m, N s/m]."""
        sig = 1j * omega * np.arange(self.K + 1)
        (m1, c1, k1), (m2, c2, k2) = polys
        p1, p2 = m1 * sig**2 + c1 * sig + k1, m2 * sig**2 + c2 * sig + k2
        d1, d2 = 2 * m1 * sig + c1, 2 * m2 * sig + c2
        dd = (d1 * p2**2 + d2 * p1**2) / (p1 + p2) ** 2 * 1j * np.arange(self.K + 1)
        return p1 * p2 / (p1 + p2), dd

    def _linear(self, dk, c):
        """Real form of D_k Y_k (Y = (a − i b)/2) on the coefficient vector c."""
        out = np.empty_like(c)
        out[0] = dk[0].real * c[0]
        al, be = dk[1:].real, dk[1:].imag
        a, b = c[1::2], c[2::2]
        out[1::2], out[2::2] = al * a + be * b, al * b - be * a
        return out

    def _linear_matrix(self, dk):
        n = 2 * self.K + 1
        m = np.zeros((n, n))
        m[0, 0] = dk[0].real
        i = np.arange(1, n, 2)
        m[i, i] = m[i + 1, i + 1] = dk[1:].real
        m[i, i + 1], m[i + 1, i] = dk[1:].imag, -dk[1:].imag
        return m

    # ------------------------------------------------------------ the equations
    def samples(self, c, omega, value):
        """(δ, δ_τ, δ', N) on the AFT grid [m, m, m/s, N]."""
        _, pv, d0, _, tau, _ = self.constants(value)
        ys = self.y_ref
        delta = d0 + ys * (self.E @ c)
        delta_tau = d0 + ys * (self.E @ self.rotate(c, omega * tau))
        rate = ys * omega * (self.E @ self.dtheta(c))
        return delta, delta_tau, rate, contact_force(delta, delta_tau, rate, pv)

    def residual(self, c, omega, value, jacobian=False):
        """R/N_ref (length 2K + 1); with ``jacobian``: also ∂R/∂c (matrix) and ∂R/∂ω (vector)."""
        _, pv, d0, n0, tau, polys = self.constants(value)
        delta, delta_tau, rate, force = self.samples(c, omega, value)
        dk, ddk = self.dynamic_stiffness(omega, polys)
        fk = self.proj @ force
        fk[0] -= n0
        r = (self.y_ref * self._linear(dk, c) + fk) / self.n_ref
        if not jacobian:
            return r
        ga, gb, gc = _force_partials(delta, delta_tau, pv, force > 0.0)
        ys = self.y_ref
        ctau = self.rotate(c, omega * tau)
        e_tau = np.empty_like(self.E)             # basis sampled at θ − ωτ
        e_tau[:, 0] = 1.0
        phi = omega * tau * self.kk[::2]
        cs, sn = np.cos(phi), np.sin(phi)
        e_tau[:, 1::2] = self.E[:, 1::2] * cs + self.E[:, 2::2] * sn
        e_tau[:, 2::2] = self.E[:, 2::2] * cs - self.E[:, 1::2] * sn
        e_th = np.zeros_like(self.E)
        k = self.kk[::2]
        e_th[:, 1::2], e_th[:, 2::2] = -k * self.E[:, 2::2], k * self.E[:, 1::2]
        dn_dc = ys * (ga[:, None] * self.E + gb[:, None] * e_tau + (gc * omega)[:, None] * e_th)
        jc = (ys * self._linear_matrix(dk) + self.proj @ dn_dc) / self.n_ref
        dn_dw = ys * (gb * (self.E @ (-tau * self.dtheta(ctau))) + gc * (self.E @ self.dtheta(c)))
        jw = (ys * self._linear(ddk, c) + self.proj @ dn_dw) / self.n_ref
        return r, jc, jw

    def residual_dp(self, c, omega, value, rel=1e-7):
        """∂R/∂(value/p_ref) by a central difference."""
        h = rel * self.p_ref
        return (self.residual(c, omega, value + h) - self.residual(c, omega, value - h)) * self.p_ref / (2 * h)

    # ------------------------------------------------------------ packing of unknowns
    # x = [c without b_1 (2K), ω/ω_ref, value/p_ref]
    def unpack(self, x, omega_ref):
        c = np.insert(x[:-2], 2, 0.0)
        return c, x[-2] * omega_ref, x[-1] * self.p_ref

    def pack_x(self, c, omega, value, omega_ref):
        return np.r_[np.delete(c, 2), omega / omega_ref, value / self.p_ref]

    def full(self, x, omega_ref):
        """(R, J) with J = ∂R/∂x, shape (2K + 1, 2K + 2)."""
        c, omega, value = self.unpack(x, omega_ref)
        r, jc, jw = self.residual(c, omega, value, jacobian=True)
        jac = np.column_stack([np.delete(jc, 2, axis=1), jw * omega_ref, self.residual_dp(c, omega, value)])
        return r, jac


# ---------------------------------------------------------------------------- the orbit
@dataclass
class Orbit:
    """One periodic orbit (SI). ``coefficients``: [c_0, a_1, b_1, …] of y/y_ref with y = x1 − x2;
    x1 and x2 follow harmonic by harmonic (module docstring). Amplitudes are half peak-to-peak
    over the period (as :func:`nip_twin.analysis.bifurcation.settled_amplitude` measures x1);
    ``contact_loss_fraction`` is the fraction of the period with N = 0. ``multipliers``: the
    nontrivial Floquet multipliers found (largest |μ| first), ``trivial_multiplier`` the one
    of the phase (its distance from 1 measures the discretisation error); ``exponents`` the
    nontrivial Floquet exponents λ [1/s] (μ = e^{λT}, Im λ in (−ω/2, ω/2])."""

    params: NipParameters
    parameter: str
    coefficients: np.ndarray
    y_ref_m: float
    omega: float
    residual: float
    harmonics: int
    grid: int = 512
    amplitude_x1_m: float = math.nan
    amplitude_x2_m: float = math.nan
    amplitude_y_m: float = math.nan
    amplitude_force_N: float = math.nan
    mean_y_m: float = math.nan
    contact_loss_fraction: float = math.nan
    multipliers: np.ndarray = field(default_factory=lambda: np.array([], dtype=complex))
    trivial_multiplier: complex = complex("nan")
    exponents: np.ndarray = field(default_factory=lambda: np.array([], dtype=complex))

    @property
    def thickness_m(self) -> float:
        return self.params.thickness_m

    @property
    def speed_mps(self) -> float:
        return self.params.speed_mps

    @property
    def period_s(self) -> float:
        return 2 * math.pi / self.omega

    @property
    def frequency_Hz(self) -> float:
        return self.omega / (2 * math.pi)

    @property
    def max_multiplier(self) -> float:
        """Largest nontrivial |μ| (NaN if not computed)."""
        return float(np.max(np.abs(self.multipliers))) if len(self.multipliers) else math.nan

    @property
    def stable(self) -> bool | None:
        """Every nontrivial |μ| < 1 (None if the multipliers were not computed)."""
        return None if not len(self.multipliers) else bool(self.max_multiplier < 1.0)

    def _harmonics_xy(self):
        """Complex harmonics k = 0 … K (x = Re Σ_k Z_k e^{ikωt}, one-sided) of x1, x2, y [m]."""
        c = self.coefficients
        yk = np.r_[c[0], c[1::2] - 1j * c[2::2]] * self.y_ref_m
        sig = 1j * self.omega * np.arange(self.harmonics + 1)
        (m1, c1, k1), (m2, c2, k2) = _roll_polys(self.params)
        p1, p2 = m1 * sig**2 + c1 * sig + k1, m2 * sig**2 + c2 * sig + k2
        return yk * p2 / (p1 + p2), -yk * p1 / (p1 + p2), yk

    def evaluate(self, t_s) -> dict[str, np.ndarray]:
        """x1, v1, x2, v2, y [m, m/s] at times ``t_s`` [s] (the orbit, t = 0 at the y-maximum phase)."""
        t = np.asarray(t_s, dtype=float)
        k = np.arange(self.harmonics + 1)
        ph = np.exp(1j * self.omega * np.multiply.outer(t, k))
        out = {}
        for name, z in zip(("x1", "x2", "y"), self._harmonics_xy()):
            out[name] = np.real(ph @ z)
            if name != "y":
                out["v" + name[1]] = np.real(ph @ (1j * self.omega * k * z))
        out["y_rate"] = out["v1"] - out["v2"]
        return out

    def force(self, t_s) -> np.ndarray:
        """Contact force N(t) [N] on the orbit."""
        t = np.asarray(t_s, dtype=float)
        p = self.params
        now, past = self.evaluate(t), self.evaluate(t - p.delay_s)
        d0 = p.penetration_m
        return contact_force(d0 + now["y"], d0 + past["y"], now["y_rate"], pack(p))

    def sampled(self, samples: int = 2048) -> dict[str, np.ndarray]:
        """x1, v1, x2, v2, y, y_rate and the force N on ``samples`` equidistant points of one
        period (t_n = n T/samples), by inverse FFT."""
        k = np.arange(self.harmonics + 1)
        out = {}
        for name, z in zip(("x1", "x2", "y"), self._harmonics_xy()):
            for key, zz in ((name, z), ("v" + name[1] if name != "y" else "y_rate", 1j * self.omega * k * z)):
                spec = np.zeros(samples // 2 + 1, dtype=complex)
                spec[:len(zz)] = zz * samples / 2
                spec[0] *= 2
                out[key] = np.fft.irfft(spec, samples)
        # y(t − τ): the same harmonics rotated by e^{−ikωτ}
        zy = self._harmonics_xy()[2] * np.exp(-1j * k * self.omega * self.params.delay_s)
        spec = np.zeros(samples // 2 + 1, dtype=complex)
        spec[:len(zy)] = zy * samples / 2
        spec[0] *= 2
        y_tau = np.fft.irfft(spec, samples)
        d0 = self.params.penetration_m
        out["force"] = contact_force(d0 + out["y"], d0 + y_tau, out["y_rate"], pack(self.params))
        return out

    def measure(self, samples: int = 2048) -> None:
        """Fill the amplitudes, mean and contact-loss fraction from ``samples`` points per period."""
        v = self.sampled(samples)
        half = lambda a: 0.5 * float(np.max(a) - np.min(a))  # noqa: E731
        self.amplitude_x1_m, self.amplitude_x2_m, self.amplitude_y_m = half(v["x1"]), half(v["x2"]), half(v["y"])
        self.amplitude_force_N = half(v["force"])
        self.mean_y_m = float(np.mean(v["y"]))
        self.contact_loss_fraction = float(np.mean(~(v["force"] > 0.0)))

    def as_dict(self) -> dict:
        return {"thickness_m": self.thickness_m, "speed_mps": self.speed_mps, "hold": self.params.hold,
                "frequency_Hz": self.frequency_Hz, "period_s": self.period_s,
                "amplitude_x1_m": self.amplitude_x1_m, "amplitude_x2_m": self.amplitude_x2_m,
                "amplitude_y_m": self.amplitude_y_m, "amplitude_force_N": self.amplitude_force_N,
                "mean_y_m": self.mean_y_m, "contact_loss_fraction": self.contact_loss_fraction,
                "max_multiplier": self.max_multiplier, "stable": self.stable,
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
                "harmonics": self.harmonics, "residual": self.residual}
