"""The nip model in jitcdde: an integrator that is not the project's, for foreign records.

The same equations as docs/model.md eqs. (7), (8), (11)-(13), written again here from the
document (not from nip_twin.model), in symengine for jitcdde (an adaptive Bogacki-Shampine
3(2) DDE solver with its own Hermite past, compiled to C). The contact-loss force (8) is

    δ+ = (δ + |δ|)/2,   N_raw = S ((2R δ+)^{3/2} − c_e (2R δ_τ+)^{3/2}) + D δ',
    N = (N_raw + |N_raw|)/2 · conditional(δ > 0)

with jitcdde's ``conditional`` (a tanh step of width ``CONTACT_WIDTH_M``: the force is
switched off when the rolls separate, whatever the damping term says) and the clip at 0 as
the exact |·| kink (no fractional power of a negative number is formed).

All rig parameters and the delay are control parameters, so the C module is compiled ONCE
(:func:`compiled_module`, cached in a directory) and each rig costs only its integration.
Measured on this machine (2 cores shared with other jobs, ``python -m tests.foreign.jitc``):
compile 8.5 s CPU in Python plus gcc, 40-90 s wall, once per session; integration ≈ 0.3 s
CPU per simulated second at 2.5 kHz output in the smooth regime (a 6.5 s growing run 3.0 s,
a 4.5 s decaying run 1.1-1.3 s), more with contact loss (atol 1e-12, rtol 1e-9).
"""

from __future__ import annotations

import hashlib
import math
import time
import warnings
from pathlib import Path

import numpy as np

#: Order of the control parameters (SI; S = L h F_U [N/m³], D = L h c_nip [N s/m], two_r = 2R).
CONTROL = ("m1", "m2", "k1", "k2", "c1", "c2", "d0", "two_r", "S", "ce", "D", "N0", "tau")
#: Largest delay the compiled module can take [s] (C = 1.728 m at >= 250 m/min).
MAX_DELAY_S = 0.45
#: Width of the contact switch [m]: 1e-12 m, six orders below any penetration here.
CONTACT_WIDTH_M = 1e-12
#: Integration tolerances (x in m, v in m/s): 1e-12 is 2e-5 of the 0.2 µm sensor noise.
ATOL, RTOL = 1e-12, 1e-9
_VERSION = "2"


def _symbols():
    import symengine

    return [symengine.Symbol(n) for n in CONTROL]


def _equations():
    from jitcdde import t, y
    from jitcxde_common import conditional

    m1, m2, k1, k2, c1, c2, d0, two_r, S, ce, D, N0, tau = _symbols()
    delta = d0 + y(0) - y(2)
    delta_tau = d0 + y(0, t - tau) - y(2, t - tau)
    dp = (delta + abs(delta)) / 2                 # max(δ, 0)
    dtp = (delta_tau + abs(delta_tau)) / 2
    # u^{3/2} as (u²)^{3/4}: the compiler's fast arithmetic may leave δ + |δ| at −1e-20, and a
    # fractional power of that is NaN
    raw = S * (((two_r * dp) ** 2) ** 0.75 - ce * ((two_r * dtp) ** 2) ** 0.75) + D * (y(1) - y(3))
    force = (raw + abs(raw)) / 2 * conditional(delta, 0, 0, 1, width=CONTACT_WIDTH_M)
    return [y(1), (-c1 * y(1) - k1 * y(0) - (force - N0)) / m1,
            y(3), (-c2 * y(3) - k2 * y(2) + (force - N0)) / m2]


def compiled_module(directory) -> Path:
    """Path of the compiled C module in ``directory`` (compiled there if absent)."""
    from jitcdde import jitcdde

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    key = hashlib.sha1(f"{_VERSION}{CONTROL}{MAX_DELAY_S}{CONTACT_WIDTH_M}".encode()).hexdigest()[:10]
    found = sorted(directory.glob(f"nip_foreign_{key}*.so"))
    if found:
        return found[0]
    dde = jitcdde(_equations(), control_pars=_symbols(), max_delay=MAX_DELAY_S, verbose=False)
    dde.compile_C(simplify=False, verbose=False)
    return Path(dde.save_compiled(str(directory / f"nip_foreign_{key}.so"), overwrite=True))


def control_values(params) -> list[float]:
    """The control parameters of a NipParameters, in the order of :data:`CONTROL`."""
    p = params
    return [p.mass1_kg, p.mass2_kg, p.stiffness1_N_per_m, p.stiffness2_N_per_m, p.damping1_Ns_per_m,
            p.damping2_Ns_per_m, p.penetration_m, 2.0 * p.equivalent_radius_m, p.force_scale_N_per_m3,
            p.relaxation_fraction, p.nip_damping_total_Ns_per_m, p.static_force_N, p.delay_s]


def contact_force(params, x1, v1, x2, v2, y_tau):
    """docs/model.md eq. (8) in numpy (the force of the samples; independent of nip_twin.model)."""
    p = params
    delta = p.penetration_m + x1 - x2
    delta_tau = p.penetration_m + y_tau
    two_r = 2.0 * p.equivalent_radius_m
    a3 = (two_r * np.maximum(delta, 0.0)) ** 1.5
    a3_tau = (two_r * np.maximum(delta_tau, 0.0)) ** 1.5
    raw = p.force_scale_N_per_m3 * (a3 - p.relaxation_fraction * a3_tau) + p.nip_damping_total_Ns_per_m * (v1 - v2)
    return np.where(delta > 0.0, np.maximum(raw, 0.0), 0.0)


def integrate(module: Path, params, fs_Hz: float, duration_s: float, warmup_s: float = 0.0,
              kick=(1e-6, 0.0, 0.0, 0.0)) -> dict:
    """Samples at ``fs_Hz`` over ``duration_s`` [s] after a discarded warm-up of ``warmup_s``.

    The run starts from ``kick`` (x1, v1, x2, v2) held over the past revolution; with a
    warm-up the record then begins mid-vibration, its own past being the vibration before
    it (not a constant). Returns columns t (from 0 at the record's start), x1, v1, x2, v2,
    y_tau (x1 − x2 one delay earlier: Hermite interpolation of the samples with y' = v1 − v2,
    scipy), force (eq. (8)), and ``cpu_s`` (process time of the integration).
    """
    from jitcdde import jitcdde
    from scipy.interpolate import CubicHermiteSpline

    tau = params.delay_s
    if tau > MAX_DELAY_S:
        raise ValueError(f"delay {tau:g} s exceeds the compiled module's max_delay {MAX_DELAY_S:g} s")
    c0 = time.process_time()
    dde = jitcdde(n=4, module_location=str(module), control_pars=_symbols(), max_delay=MAX_DELAY_S,
                  verbose=False)
    dde.constant_past(list(map(float, kick)), time=0.0)
    dde.set_parameters(*control_values(params))
    dde.set_integration_parameters(atol=ATOL, rtol=RTOL, max_step=1e-3, first_step=1e-5, min_step=1e-14)
    dde.adjust_diff()
    # samples from one delay before the record's start (for y_tau), then the record
    n_pre = int(math.ceil(tau * fs_Hz)) + 2
    n = int(round(duration_s * fs_Hz)) + 1
    t_rec0 = max(warmup_s, n_pre / fs_Hz) if warmup_s > 0 else n_pre / fs_Hz
    times = t_rec0 + (np.arange(-n_pre, n)) / fs_Hz
    times = times[times > dde.t]
    with warnings.catch_warnings():
        # "target time is smaller than the current time": a sample inside jitcdde's last
        # step, read from its Hermite interpolant (as intended at 2.5 kHz output)
        warnings.simplefilter("ignore", UserWarning)
        states = np.array([dde.integrate(T) for T in times])
    cpu = time.process_time() - c0
    x1, v1, x2, v2 = states.T
    spline = CubicHermiteSpline(times, x1 - x2, v1 - v2)
    rec = times >= t_rec0 - 0.5 / fs_Hz
    tr = times[rec]
    y_tau = spline(tr - tau)
    cols = {"t": tr - tr[0], "x1": x1[rec], "v1": v1[rec], "x2": x2[rec], "v2": v2[rec], "y_tau": y_tau}
    cols["force"] = contact_force(params, cols["x1"], cols["v1"], cols["x2"], cols["v2"], y_tau)
    cols["cpu_s"] = cpu
    return cols


if __name__ == "__main__":  # measure compile and integration times
    import tempfile

    from nip_twin.params import NipParameters

    d = tempfile.mkdtemp()
    c0 = time.process_time()
    w0 = time.time()
    mod = compiled_module(d)
    print(f"compile: {time.process_time() - c0:.1f} s CPU, {time.time() - w0:.1f} s wall")
    for v, label in ((480.0, "growing"), (490.0, "settled cycle near 133 µm")):
        p = NipParameters.default().with_values(speed_mpm=v)
        kick = (1.3e-4, 0, -1.3e-4, 0) if v == 490.0 else (1e-6, 0, 0, 0)
        r = integrate(mod, p, 2500.0, 2.0, warmup_s=1.0, kick=kick)
        print(f"{label}: {r['cpu_s'] / 3.0:.2f} s CPU per simulated second, "
              f"contact lost {np.mean(r['force'] == 0):.2%}")
