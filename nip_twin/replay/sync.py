"""The twin kept synchronised with the plant: restarted from the measured history every
revolution, it predicts one revolution ahead; the prediction error is the innovation
(issue 20 item 2; docs/bags.md "The twin runs with the plant").

Why a restart and not a state observer: the delayed model's state is a function over one
delay (docs/model.md eq. (10)); a recording holds that function (the displacements over the
last revolution), so the twin can be put exactly where the plant is without a gain to tune,
and the one-revolution-ahead error then measures the model alone -- an observer's correction
would hide a wrong model in its gain. One revolution is the horizon at which the delayed term
sees only measured history: the prediction over (t_k, t_k + τ] uses the recorded
y(t − τ) ∈ [t_k − τ, t_k], never its own output.

At each restart ``t_k`` (``t_k = t_0 + k τ``, ``t_0`` one revolution plus half an envelope
window into the record):

* the rolls' state (x1, v1, x2, v2) at ``t_k`` from the local least-squares fit of each
  displacement over :data:`STATE_PERIODS` periods centred on ``t_k``
  (:func:`nip_twin.replay.measure.local_fit`: an offset, a trend and three harmonics whose
  amplitudes may change linearly; value and derivative at ``u = 0``): noise-filtered, and exact
  for a vibration at one frequency with its harmonics; then refined by least squares
  (:func:`nip_twin.history.refine_state`, :data:`REFINE_ITERATIONS` Gauss-Newton step): the
  twin from that state and the recorded past fitted to the record over the same half window
  after t_k the local fit already reads (no record further ahead). The refinement is what
  makes a record with other modes than the dominant one right: after a kick, the roll mode
  (48 Hz, strong in x1 and x2, weak in x1 − x2, on the decaying point of
  tests/ros/test_plant_live.py) and the delay modes beside the nip mode (±1/τ) are not in
  the one-frequency fit, and the state missed them by 2 % of the signal in the first
  revolutions (innovation 5.9e-7 m against 7.1e-8 m of noise, still 1.24e-7 m averaged at the
  record's end); refined, the first revolution is at the noise (7.5e-8 m). Four parameters
  fitted to the first 2 of the revolution's ≈ 16 periods lower its mean square by ≈ 4/533
  of the noise's (0.75 %);
* the past y = x1 − x2 over [t_k − τ, t_k]: the recorded revolution as the delayed model's
  history (:func:`nip_twin.history.history_from_record`: zero-phase noise filter, cubic
  spline on the integrator's grid), its filter allowed half a state window past t_k and no
  refinement (the refinement would fit the start to the revolution being predicted);
* the twin (:class:`~nip_twin.integrator.NipIntegrator`) runs one revolution from there at the
  parameters in force at ``t_k``; recorded minus predicted y over (t_k, t_k + τ] is the
  innovation.

The innovation's RMS against the sensor noise of y (out of band,
:func:`nip_twin.replay.measure.noise_std`; with :data:`RESTART_RESOLUTION` of the signal
added in quadrature, the restart's own resolution on a noise-free record) is the
**innovation ratio**: ≈ 1 when the twin is
right (the recorded y is the prediction plus its noise; the state fit adds its own, small,
error), far above when the model's dynamics differ from the plant's. Above
:data:`MISMATCH_RATIO` the report says "model mismatch".

The **free run** (:func:`free_run`): the twin started from the recorded first revolution
(:func:`nip_twin.history.history_from_record`, its start state refined over one delay) and
left alone to the record's end; its residual (recorded − twin) says how long the twin alone
follows the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..integrator import NipIntegrator, sample_step
from .measure import local_fit, noise_std

__all__ = ["SyncResult", "synchronised_twin", "predict_revolution", "restart_state", "free_run", "MISMATCH_RATIO", "STATE_PERIODS"]

#: Window of the restart-state fit [periods of the dominant frequency].
STATE_PERIODS = 4.0
#: Relative resolution of a restart: the refined state's own error on a noise-free record, as
#: a fraction of the revolution's RMS of y, added in quadrature to the sensor noise to make
#: the floor the innovation is compared with. Measured per revolution (largest): 8.1e-5 on the
#: far rig's kicked decaying point of tests/ros/test_plant_live.py (its truth.npz), 7.3e-5 and
#: 3.4e-5 on the project's sample bags (noise-free simulator records, a kick's several modes
#: at the start), ≤ 1.3e-5 on the noise-free jitcdde records of rig 1 (tests/foreign); 3.7x the
#: largest. (It was 3e-3 while the state was the one-frequency fit alone, ≤ 1.4e-3 then: at
#: large amplitudes it, not the noise, made the floor, and a right twin read 0.6x.)
RESTART_RESOLUTION = 3e-4
#: Gauss-Newton iterations of the restart state against the record over the half state window
#: after t_k (one: the decaying point of tests/ros/test_plant_live.py reads the same
#: innovation to 3 digits with two), and the fewest samples there it is done on.
REFINE_ITERATIONS = 1
REFINE_MIN_SAMPLES = 16
#: Innovation RMS above this many sensor-noise RMS is "model mismatch" (a right twin reads
#: 1.0-1.3 on the foreign records of tests/test_replay.py; a 2 % stiffness error already ~10).
MISMATCH_RATIO = 2.0


@dataclass
class SyncResult:
    """One-revolution-ahead prediction of the twin restarted from the record (SI, m)."""

    revolutions: int                      # restarts made
    horizon_s: float                      # one revolution (delay τ at the first restart)
    innovation_rms_m: float               # RMS of recorded − predicted y over all revolutions
    noise_std_m: float                    # the sensor noise of y per sample (out of band)
    innovation_ratio: float               # innovation_rms / floor_rms
    model_mismatch: bool                  # innovation_ratio > MISMATCH_RATIO
    floor_rms_m: float = math.nan         # sqrt(noise² + (RESTART_RESOLUTION × RMS y)²) over the revolutions
    per_revolution_rms_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    window_s: tuple = (math.nan, math.nan)   # span of the predicted samples
    note: str = ""


def _fit_at(t, x, t_k, frequency_Hz):
    half = 0.5 * STATE_PERIODS / frequency_Hz
    i0, i1 = np.searchsorted(t, [t_k - half, t_k + half])
    return local_fit(t[i0:i1], x[i0:i1], t_k, frequency_Hz)[0]


def _value_rate(coef, w, ratio=lambda s: 1.0):
    """x(0), x'(0) of the local fit's model (harmonics k = 1..3), each harmonic multiplied by
    ``ratio(i k ω)`` (1: the fitted signal itself)."""
    value = coef[0] * ratio(0.0) + 0j
    rate = coef[1] * ratio(0.0) + 0j
    for k in range(1, 4):
        a, b, da, db = coef[2 + 4 * (k - 1): 6 + 4 * (k - 1)]
        r = ratio(1j * k * w)
        z, dz = a - 1j * b, da - 1j * db          # x_k(u) = Re[(z + dz u) e^{i k w u}]
        value += r * z
        rate += r * (1j * k * w * z + dz)
    return float(value.real), float(rate.real)


def restart_state(t, t_k, frequency_Hz, params, x1=None, x2=None, y=None):
    """The rolls' state (x1, v1, x2, v2) at ``t_k`` from the record (module docstring): from
    both displacements, or from x1 − x2 alone with the split the contact force drives,
    X1 = Y P2/(P1 + P2), X2 = −Y P1/(P1 + P2) harmonic by harmonic (P_i(s) = m_i s² + c_i s +
    k_i; the rolls' free motion, which the force does not drive, assumed decayed)."""
    w = 2 * math.pi * frequency_Hz
    if x1 is not None and x2 is not None:
        return (*_value_rate(_fit_at(t, x1, t_k, frequency_Hz), w), *_value_rate(_fit_at(t, x2, t_k, frequency_Hz), w))
    p = params
    p1 = lambda s: p.mass1_kg * s * s + p.damping1_Ns_per_m * s + p.stiffness1_N_per_m  # noqa: E731
    p2 = lambda s: p.mass2_kg * s * s + p.damping2_Ns_per_m * s + p.stiffness2_N_per_m  # noqa: E731
    coef = _fit_at(t, y, t_k, frequency_Hz)
    return (*_value_rate(coef, w, lambda s: p2(s) / (p1(s) + p2(s))),
            *_value_rate(coef, w, lambda s: -p1(s) / (p1(s) + p2(s))))


def predict_revolution(t, k, n, params, frequency_Hz, x1=None, x2=None, y=None, accel1=None, accel2=None):
    """The twin restarted from the record at sample ``k`` (time ``t[k]``) and run ``n``
    samples ahead: its x1 − x2 at ``t[k+1 .. k+n]`` (module docstring); from bearing
    accelerations (``accel1``, ``accel2`` [m/s²], both displacements and ``y`` None) its
    a1 − a2 there (docs/model.md (11)-(12)). The record must reach half a state window past
    ``t[k]`` and one delay (and 30 ms) before it; with accelerations the integration's edge
    (:func:`nip_twin.history.accel_margin_s`) more on each side."""
    from ..history import accel_margin_s, history_from_record, refine_state, twin_signals

    t_k = float(t[k])
    half = 0.5 * STATE_PERIODS / frequency_Hz
    accel = accel1 is not None and accel2 is not None and x1 is None and y is None
    # accelerations: the band integration's edge kept off the history on both sides (1.5x: the
    # history estimates its own dominant frequency)
    edge = 1.5 * accel_margin_s(frequency_Hz) + 0.05 if accel else 0.0
    ahead = max(half, edge)
    a = max(int(np.searchsorted(t, t_k - params.delay_s - 0.03 - edge)), 0)
    b = min(int(np.searchsorted(t, t_k + ahead)) + 1, t.size)
    if accel:
        sig = dict(accel1=accel1[a:b], accel2=accel2[a:b])
    else:
        sig = dict(x1=x1[a:b], x2=x2[a:b]) if x1 is not None and x2 is not None else dict(y=y[a:b])
    hist = history_from_record(t[a:b], params, start_s=t_k, lookahead_s=ahead, refine_s=0.0, **sig)
    dt, every = sample_step(float(t[1] - t[0]))
    state = hist.initial if accel else restart_state(t, t_k, frequency_Hz, params, x1, x2, y)
    m = min(int(np.searchsorted(t, t_k + half, side="right")), k + 1 + n) - (k + 1)
    if m >= REFINE_MIN_SAMPLES:
        w = slice(k + 1, k + 1 + m)
        meas = (dict(a1=accel1[w], a2=accel2[w]) if accel else
                dict(x1=x1[w], x2=x2[w]) if "x1" in sig else dict(y=y[w]))
        state = refine_state(params, 1.0 / float(t[1] - t[0]), state, hist.past, meas,
                             iterations=REFINE_ITERATIONS + (1 if accel else 0))
    integ = NipIntegrator(params, dt_s=dt, initial=state, past=hist.past, record_every=every)
    out = integ.advance_steps(n * every)
    if accel:
        got = twin_signals(out, params)
        return got["a1"][:n] - got["a2"][:n]
    return out.x1[:n] - out.x2[:n]


def synchronised_twin(t, x1, x2, sample_rate_Hz: float, params, frequency_Hz: float,
                      params_at=None, band_Hz=(20.0, 300.0), y=None, accel1=None, accel2=None) -> SyncResult:
    """Restart the twin from the record every revolution, predict one revolution ahead
    (module docstring). ``t`` [s] uniform at ``sample_rate_Hz``, ``x1``, ``x2`` [m] (or both
    None and ``y`` = x1 − x2: the state split as :func:`restart_state` says; or all three
    None and the bearing accelerations ``accel1``, ``accel2`` [m/s²]: the history and the
    start state integrated in the band, :func:`nip_twin.history.history_from_record`, the
    state refined against the accelerations, the innovation that of a1 − a2, reported in
    displacement terms: divided by (2π ``frequency_Hz``)², the ratio unchanged);
    ``params_at(t) -> NipParameters`` the operating point in force at t (default: ``params``
    throughout); ``frequency_Hz``: the record's dominant frequency (the state fit's)."""
    t = np.asarray(t, dtype=float)
    accel = None
    if x1 is not None and x2 is not None:
        x1 = np.asarray(x1, dtype=float)
        x2 = np.asarray(x2, dtype=float)
        y = x1 - x2
    elif y is None and accel1 is not None and accel2 is not None:
        x1 = x2 = None
        accel = dict(accel1=np.asarray(accel1, dtype=float), accel2=np.asarray(accel2, dtype=float))
        y = accel["accel1"] - accel["accel2"]          # the compared quantity: a1 − a2
    else:
        x1 = x2 = None
        y = np.asarray(y, dtype=float)
    fs = float(sample_rate_Hz)
    s_y = noise_std(y, fs, band_Hz)
    params_at = params_at or (lambda _t: params)
    tau0 = params_at(t[0]).delay_s
    if not (math.isfinite(frequency_Hz) and frequency_Hz > 0):
        return SyncResult(0, tau0, math.nan, s_y, math.nan, False, note="no dominant frequency: no prediction")
    half_fit = 0.5 * STATE_PERIODS / frequency_Hz
    if accel is not None:
        from ..history import accel_margin_s

        half_fit = max(half_fit, 1.5 * accel_margin_s(frequency_Hz) + 0.05)
    k = int(math.ceil((tau0 + half_fit + 0.03) * fs)) + (int(math.ceil(half_fit * fs)) if accel is not None else 0)
    if k >= t.size - 2:
        return SyncResult(0, tau0, math.nan, s_y, math.nan, False,
                          note="the record is shorter than one revolution and a state window: no prediction")
    errs, per_rev, floor2 = [], [], []
    first_k = k
    while k < t.size - 1:
        p = params_at(t[k])
        n = min(int(round(p.delay_s * fs)), t.size - 1 - k)
        if n < 1 or t[k] + half_fit > t[-1]:
            break
        e = y[k + 1:k + 1 + n] - (predict_revolution(t, k, n, p, frequency_Hz, **accel) if accel is not None
                                  else predict_revolution(t, k, n, p, frequency_Hz, x1, x2, y))
        errs.append(e)
        per_rev.append(math.sqrt(float(np.mean(e * e))))
        floor2.append(s_y ** 2 + (RESTART_RESOLUTION * float(np.std(y[k + 1:k + 1 + n]))) ** 2)
        k += n
    if not errs:
        return SyncResult(0, tau0, math.nan, s_y, math.nan, False, note="no full revolution to predict")
    e = np.concatenate(errs)
    rms = math.sqrt(float(np.mean(e * e)))
    lens = np.array([q.size for q in errs], dtype=float)
    floor = math.sqrt(float(np.sum(np.array(floor2) * lens) / np.sum(lens)))
    ratio = rms / floor if floor > 0 else math.inf
    per_rev = np.array(per_rev)
    note = ""
    if accel is not None:             # in displacement terms at the nip frequency (the ratio is the same)
        to_m = 1.0 / (2 * math.pi * frequency_Hz) ** 2
        rms, s_y, floor, per_rev = rms * to_m, s_y * to_m, floor * to_m, per_rev * to_m
        note = (f"from the bearing accelerations: the innovation of a1 − a2, in displacement terms (divided by "
                f"(2π·{frequency_Hz:.2f} Hz)²)")
    return SyncResult(len(errs), tau0, rms, s_y, ratio, floor_rms_m=floor, model_mismatch=bool(ratio > MISMATCH_RATIO),
                      per_revolution_rms_m=per_rev, window_s=(float(t[first_k + 1]), float(t[first_k + e.size])),
                      note=note)


def free_run(hist, params, sample_rate_Hz: float, n_samples: int, changes=()):
    """The twin from the recorded history ``hist`` (:class:`nip_twin.history.RecordedHistory`)
    left alone for ``n_samples`` samples after its start, switching parameters at sample
    indices (``changes`` = ``[(k, NipParameters)]``, k counted from the record's first sample,
    as :func:`nip_twin.integrator.simulate_sampled`). Returns (samples on the record's times
    ``hist.start_s + (i + 1)/fs``, notes of changes not applied)."""
    from ..history import twin_from_history
    from ..integrator import advance_with_changes, concatenate_samples

    integ = twin_from_history(hist, params, sample_rate_Hz)
    parts, notes = advance_with_changes(integ, sample_rate_Hz, n_samples,
                                        [(k - hist.start_index, q) for k, q in changes], t0_s=hist.start_s)
    return (concatenate_samples(parts) if parts else None), notes
