"""Records of the twin far from the defaults for the fit's tests (no ROS).

Two generators: with ``module`` (the compiled jitcdde module of tests/foreign/jitc.py, not
the project's integrator) the run starts from ``initial`` held over the past revolution and
its first ``warmup_s`` are discarded, so that the record begins mid-vibration with its own
past (issue 26 item 1: the accuracy tests of tests/fit/test_fit.py); without it, the way
nip_twin.synthetic_plant makes its recordings (NipIntegrator at dt = 1e-4 s, every 4th step
kept: 2.5 kHz, from ``initial`` held over the past revolution: the identifiability and
hypothesis tests, which check structure, not accuracy). Accelerations from the equations of
motion; white noise of the standard layout's levels on every signal.
"""

import numpy as np

from nip_twin.fit import Dataset
from nip_twin.integrator import NipIntegrator
from nip_twin.synthetic_plant import far_parameters

#: Noise std per signal [SI]: 0.2 µm, 50 N, 0.02 g (synthetic_plant.standard_layout).
NOISE = {"x1": 0.2e-6, "x2": 0.2e-6, "y": 0.2e-6, "force": 50.0, "a1": 0.196, "a2": 0.196}
STABLE_MPM, UNSTABLE_MPM = 490.0, 480.0
TRUTH = far_parameters()
SCALE8 = ("mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m",
          "damping2_Ns_per_m", "relaxation_fraction", "contact_coefficient_N_per_m3")


def clean(params, duration_s, fs_Hz=2500.0, initial=(2e-5, 0.0, 0.0, 0.0), module=None, warmup_s=0.0):
    if module is not None:
        from tests.foreign import jitc

        cols = jitc.integrate(module, params, fs_Hz, duration_s, warmup_s=warmup_s, kick=initial)
        s = {f: cols[f] for f in ("t", "x1", "x2", "v1", "v2", "force")}
    else:
        if warmup_s:
            raise ValueError("a warm-up needs the jitcdde module")
        every = 4
        integ = NipIntegrator(params, dt_s=1.0 / (fs_Hz * every), initial=initial, record_every=every)
        first = integ.current_sample()
        run = integ.advance_steps(int(round(duration_s * fs_Hz)) * every)
        s = {f: np.concatenate([getattr(first, f), getattr(run, f)]) for f in ("t", "x1", "x2", "v1", "v2", "force")}
    p = params
    dn = s["force"] - p.static_force_N
    s["a1"] = (-p.damping1_Ns_per_m * s["v1"] - p.stiffness1_N_per_m * s["x1"] - dn) / p.mass1_kg
    s["a2"] = (-p.damping2_Ns_per_m * s["v2"] - p.stiffness2_N_per_m * s["x2"] + dn) / p.mass2_kg
    s["y"] = s["x1"] - s["x2"]
    return s


def dataset(speed_mpm, duration_s, quantities, seed, truth=TRUTH, noise_given=True, **kw):
    p = truth.with_values(speed_mpm=speed_mpm)
    s = clean(p, duration_s, **kw)
    rng = np.random.default_rng(seed)
    sig = {q: s[q] + rng.normal(0.0, NOISE[q], s[q].size) for q in quantities}
    return Dataset(s["t"], sig, speed_mps=p.speed_mps, noise={q: NOISE[q] for q in quantities} if noise_given else {},
                   name=f"{speed_mpm:g} m/min")


def pair(duration_s, quantities, seed, **kw):
    """A stable (490 m/min) and an unstable (480 m/min) record."""
    return [dataset(STABLE_MPM, duration_s, quantities, 2 * seed, **kw),
            dataset(UNSTABLE_MPM, duration_s, quantities, 2 * seed + 1, **kw)]
