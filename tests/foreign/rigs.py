"""Random foreign rigs and their records: truth from jitcdde (tests/foreign/jitc.py), not the
project's integrator; written as a mill's rosbags recording by nip_twin.synthetic_plant.

A rig (:func:`draw_rig`, one seed each) is drawn wide around the defaults, as issue 21 asks:
masses and stiffnesses ×U(0.6, 1.4) per roll, roll damping ×logU(0.3, 4) per roll, c_e
×logU(0.5, 2) (so the rolls are never identical). Its operating points are picked with the
project's linear analysis (the rightmost root, :func:`nip_twin.analysis.stability.rightmost`)
over speeds 440..560 m/min at the default 1 mm cover: only the choice of the point uses the
project's code; the trajectory is jitcdde's. The rightmost root must lead the next one by
0.5 1/s and be a nip mode (rolls in antiphase), so that the record of x1 − x2 has a linear
phase at its rate. Where no speed at 1 mm suits, the covers
0.9, 1.1, 0.8, 1.2 mm are tried in turn. Kinds of record (:data:`KINDS`):

* ``growing``: rightmost growth rate in [0.4, 2.5] 1/s (closest to 1.0); a warm-up from a
  1 µm kick grows to ≈ 5 µm and is discarded; the record (4/σ + 2 s, at most 20 s) begins
  mid-growth and grows into saturation;
* ``decaying``: growth rate in [−3, −0.6] 1/s (closest to −1.5); a warm-up of 0.5 s from a
  30 µm kick is discarded; the record (4 s) decays from mid-vibration into the noise;
* ``settled``: the growing point after a warm-up long enough to settle (growth to 5 µm, then
  6/σ s); the record (3 s) sits in the cycle;
* ``decaying_b``: a second decaying point, at least 20 m/min from the first (two operating
  points for a rig that has no unstable one).

Not every rig has every kind: of seeds 0..11, 6 (1, 3, 4, 7, 8, 11) have a growing (and
settled) point, 10 (all but 7 and 9) two decaying ones, rig 9 none; :func:`kinds_available`
says which, ``operating_point`` raises LookupError for the others.

Every signal has noise (0.2 µm displacements, 50 N force, 0.02 g accelerations, as
:func:`nip_twin.synthetic_plant.standard_layout`), under a mill's names and other axes
(:func:`mill_layout`). Beside each record: ``truth.json`` (the parameters, the rightmost
root at the point from the writer, ``generator: jitcdde`` with its tolerances, the noise
levels, the warm-up, the envelope at the record's end) and ``truth.npz`` (the noise-free
signals and the true envelope per cycle, :func:`true_envelope`).

Cost (measured on this machine, 2 shared cores, by process time around :func:`make_record`):
the operating-point scan ≈ 1-2 s CPU per rig and cover (61 roots, cached per process); a
growing record of rig 1 (7.5 s after a 3 s warm-up) 10.4 s CPU in all, of which jitcdde
6.0 s and the rosbags write ≈ 4 s (75 000 messages); a decaying record ≈ 1.1-1.3 s of
jitcdde. jitcdde's steps at atol 1e-12 are the cost (≈ 120 000 steps per simulated second).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from nip_twin.params import NipParameters
from nip_twin.synthetic_plant import Channel, write_plant_recording

from . import jitc

KINDS = ("growing", "decaying", "settled", "decaying_b")
FS_HZ = 2500.0
NOISE = {"displacement_m": 2e-7, "force_N": 50.0, "acceleration_m_per_s2": 0.02 * 9.80665}
SPEEDS_MPM = np.arange(440.0, 561.0, 2.0)
THICKNESSES_MM = (1.0, 0.9, 1.1, 0.8, 1.2)
_TARGET = {"growing": ((0.4, 2.5), 1.0), "decaying": ((-3.0, -0.6), -1.5), "settled": ((0.4, 2.5), 1.0),
           "decaying_b": ((-3.0, -0.6), -1.5)}
_RECORD_S = {"decaying": 4.0, "settled": 3.0, "decaying_b": 4.0}
#: The rightmost root leads the next by at least this [1/s], so that the record has a linear
#: phase at its rate (rig 7 at 550 m/min: rightmost −0.864 1/s at 48 Hz, a roll mode that
#: x1 − x2 barely shows, next −1.228 at 88 Hz, which the record's envelope follows).
ROOT_GAP_PER_S = 0.5
#: The rightmost mode must be a nip mode: |x1 − x2| >= this × max(|x1|, |x2|) in its shape
#: (rolls in antiphase; rig 3 at 506 m/min: rightmost −1.47 1/s at 55 Hz, the rolls nearly in
#: phase, which x1 − x2 hardly shows: its envelope decayed at −2.35, the 98 Hz nip modes').
NIP_MODE_SHARE = 1.0
#: The second decaying point lies at least this far in speed from the first [m/min].
SECOND_POINT_MIN_MPM = 20.0


def draw_rig(seed: int) -> NipParameters:
    """A random rig (module docstring), reproducible from ``seed``."""
    rng = np.random.default_rng([20, 21, int(seed)])
    b = NipParameters.default()

    def logu(lo, hi):
        return math.exp(rng.uniform(math.log(lo), math.log(hi)))

    return b.with_values(
        mass1_kg=b.mass1_kg * rng.uniform(0.6, 1.4), mass2_kg=b.mass2_kg * rng.uniform(0.6, 1.4),
        stiffness1_N_per_m=b.stiffness1_N_per_m * rng.uniform(0.6, 1.4),
        stiffness2_N_per_m=b.stiffness2_N_per_m * rng.uniform(0.6, 1.4),
        damping1_Ns_per_m=b.damping1_Ns_per_m * logu(0.3, 4.0), damping2_Ns_per_m=b.damping2_Ns_per_m * logu(0.3, 4.0),
        relaxation_fraction=b.relaxation_fraction * logu(0.5, 2.0))


@lru_cache(maxsize=None)
def growth_scan(seed: int, thickness_mm: float = 1.0) -> tuple:
    """(speed [m/min], growth rate [1/s], frequency [Hz], the next root's growth rate [1/s],
    the rightmost mode's |x1 − x2| / max(|x1|, |x2|)) over SPEEDS_MPM."""
    from nip_twin.analysis.stability import rightmost

    from nip_twin.model import linear_system

    p = draw_rig(seed).with_values(thickness_mm=thickness_mm)
    out = []
    for v in SPEEDS_MPM:
        q = p.with_values(speed_mpm=float(v))
        r, nxt = (x.value for x in rightmost(q, count=2)[:2])
        # the mode's shape: null vector (x1, x2) of λ²M + λC + K − K_τ e^{−λτ} (docs/model.md (20))
        m, c, k, kt = linear_system(q)
        d = r * r * m + r * c + k - kt * np.exp(-r * q.delay_s)
        x1, x2 = -d[0, 1], d[0, 0]
        y_share = abs(x1 - x2) / max(abs(x1), abs(x2))
        out.append((float(v), float(r.real), float(abs(r.imag) / (2 * math.pi)), float(nxt.real), float(y_share)))
    return tuple(out)


def operating_point(seed: int, kind: str) -> tuple:
    """(the rig at the speed and cover thickness whose rightmost growth rate suits ``kind``,
    that growth rate [1/s]): speeds SPEEDS_MPM at 1 mm, then at THICKNESSES_MM in turn
    (module docstring). Raises LookupError if none does."""
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} must be one of {', '.join(KINDS)}")
    (lo, hi), aim = _TARGET[kind]
    away = None
    if kind == "decaying_b":
        first = operating_point(seed, "decaying")[0]
        away = (first.speed_mps * 60.0, first.thickness_m * 1e3)
    for s_mm in THICKNESSES_MM:
        ok = [(abs(g - aim), v, g) for v, g, _, g_next, y_share in growth_scan(seed, s_mm)
              if lo <= g <= hi and g - g_next >= ROOT_GAP_PER_S and y_share >= NIP_MODE_SHARE
              and (away is None or s_mm != away[1] or abs(v - away[0]) >= SECOND_POINT_MIN_MPM)]
        if ok:
            _, v, g = min(ok)
            return draw_rig(seed).with_values(speed_mpm=v, thickness_mm=s_mm), g
    raise LookupError(f"rig {seed}: no speed in {SPEEDS_MPM[0]:g}..{SPEEDS_MPM[-1]:g} m/min at covers "
                      f"{THICKNESSES_MM} mm has a growth rate in [{lo:g}, {hi:g}] 1/s for a {kind} record")


def kinds_available(seed: int) -> tuple:
    """The kinds of record rig ``seed`` has an operating point for (of seeds 0..11, half have
    no unstable point at all: heavy damping or c_e drawn low keep every speed stable)."""
    out = []
    for kind in KINDS:
        try:
            operating_point(seed, kind)
            out.append(kind)
        except LookupError:
            pass
    return tuple(out)


def mill_layout(seed: int) -> list:
    """A mill's names and axes (varied by seed): force on ``wrench.force.x`` in kN, the
    displacement probes on ``vector.y`` (roll 1) and ``vector.z`` (roll 2) in µm, bearing
    accelerometers in g on ``linear_acceleration.x``, roll 2 mounted upside down."""
    pm = f"/pm{1 + seed % 4}/calender/nip{1 + seed % 2}"
    return [
        Channel(f"{pm}/load_cell", "geometry_msgs/msg/WrenchStamped", {"wrench.force.x": "force"}, "kN",
                noise=NOISE["force_N"] / 1e3),
        Channel(f"{pm}/probes", "geometry_msgs/msg/Vector3Stamped", {"vector.y": "x1", "vector.z": "x2"}, "um",
                noise=NOISE["displacement_m"] * 1e6),
        Channel(f"{pm}/bearing_ds/imu", "sensor_msgs/msg/Imu", {"linear_acceleration.x": "a1"}, "g", noise=0.02),
        Channel(f"{pm}/bearing_ts/imu", "sensor_msgs/msg/Imu", {"linear_acceleration.x": "a2"}, "g", sign=-1.0,
                noise=0.02),
        Channel(f"{pm}/line_speed", "std_msgs/msg/Float64", {"data": "speed"}, "m/min", rate_Hz=1.0),
        Channel(f"{pm}/nip_load", "std_msgs/msg/Float64", {"data": "load"}, "kN", rate_Hz=1.0),
    ]


def true_envelope(t, signal) -> dict:
    """The envelope of a noise-free oscillation, per cycle between successive upward
    crossings of its mean: ``t`` (cycle centre [s]), ``first_harmonic`` (amplitude of the
    cycle's Fourier component at its own frequency: √2 × RMS for a sinusoid, what a
    band-pass envelope measures) and ``half_peak_to_peak``."""
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    # exact crossing times by linear interpolation
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    cen, h1, pp = [], [], []
    for a, b, ta, tb in zip(up[:-1], up[1:], tc[:-1], tc[1:]):
        seg = slice(a + 1, b + 1)
        ts, xs = t[seg], x[seg]
        w = 2 * np.pi / (tb - ta)
        dt = np.gradient(ts)
        c = 2.0 / (tb - ta) * np.sum(xs * np.exp(-1j * w * (ts - ta)) * dt)
        cen.append(0.5 * (ta + tb))
        h1.append(abs(c))
        pp.append(0.5 * (xs.max() - xs.min()))
    return {"t": np.array(cen), "first_harmonic": np.array(h1), "half_peak_to_peak": np.array(pp)}


def _warmup(kind, growth):
    if kind.startswith("decaying"):
        return 0.5, (3e-5, 0.0, -3e-5, 0.0)
    grow = math.log(5.0) / growth + 0.5       # 1 µm -> ≈ 5 µm (after the first revolutions)
    return (grow if kind == "growing" else grow + 6.0 / growth), (1e-6, 0.0, 0.0, 0.0)


def _record_plan(kind, seed, duration_s=None):
    """(params, growth rate, warm-up [s], kick, duration [s]) of rig ``seed``'s record of ``kind``."""
    p, growth = operating_point(seed, kind)
    warm, kick = _warmup(kind, growth)
    if duration_s is not None:
        dur = float(duration_s)
    elif kind == "growing":                  # 5 µm to saturation (≈ 150 µm: e^{3.4}) and 2 s more
        dur = min(20.0, round(4.0 / growth + 2.0, 1))
    else:
        dur = _RECORD_S[kind]
    return p, growth, warm, kick, dur


def foreign_arrays(module, kind: str = "growing", seed: int = 0, duration_s=None) -> tuple:
    """(truth parameters, t [s], {x1, x2 [m], force [N]}) of the same jitcdde run as
    :func:`make_record`'s, with white noise at :data:`NOISE` (its own draw), in SI and without
    the rosbags round trip (about half a growing record's cost: the writer and the reader of
    75 000 messages). For fits of many rigs; :func:`make_record` is the recording."""
    p, growth, warm, kick, dur = _record_plan(kind, seed, duration_s)
    cols = jitc.integrate(module, p, FS_HZ, dur, warmup_s=warm, kick=kick)
    rng = np.random.default_rng([21, KINDS.index(kind), int(seed)])
    sig = {q: cols[q] + rng.normal(0.0, NOISE["displacement_m"], cols[q].size) for q in ("x1", "x2")}
    sig["force"] = cols["force"] + rng.normal(0.0, NOISE["force_N"], cols["force"].size)
    return p, cols["t"], sig


@dataclass(frozen=True)
class ForeignRecord:
    """A foreign record: ``path`` (rosbag2/MCAP directory), ``params`` (the truth), ``kind``,
    ``seed``, ``truth`` (the dict of truth.json), ``clean`` (noise-free signals and the
    envelope, as truth.npz), ``noise`` (sensor noise, SI), ``cpu_s`` (jitcdde's CPU time)."""

    path: Path
    params: NipParameters
    kind: str
    seed: int
    truth: dict
    clean: dict
    noise: dict
    cpu_s: float


def make_record(module, directory, kind: str = "growing", seed: int = 0, duration_s=None) -> ForeignRecord:
    """Integrate the rig ``seed`` at the point for ``kind`` with jitcdde and write its record
    to ``directory/<kind>_<seed>_<duration>s`` (module docstring); one already written there
    is read back instead."""
    p, growth, warm, kick, dur = _record_plan(kind, seed, duration_s)
    path = Path(directory) / f"{kind}_{seed}_{dur:g}s"
    if (path / "truth.npz").exists() and (path / "truth.json").exists():     # written earlier this session
        truth = json.loads((path / "truth.json").read_text())
        if "envelope_end" in truth:
            return ForeignRecord(path, p, kind, int(seed), truth, dict(np.load(path / "truth.npz")), dict(NOISE),
                                 float(truth["jitcdde"]["cpu_s"]))
    cols = jitc.integrate(module, p, FS_HZ, dur, warmup_s=warm, kick=kick)
    env = {q: true_envelope(cols["t"], s) for q, s in
           (("y", cols["x1"] - cols["x2"]), ("x1", cols["x1"]), ("force", cols["force"]))}
    extra = {"kind": kind, "rig_seed": int(seed), "noise": NOISE,
             "envelope_end": {q: {"t_s": float(e["t"][-1]), "first_harmonic": float(e["first_harmonic"][-1]),
                                  "half_peak_to_peak": float(e["half_peak_to_peak"][-1])} for q, e in env.items()}}
    truth = write_jitcdde_recording(path, p, mill_layout(seed), FS_HZ, cols, warm, kick, seed=seed, extra=extra)
    arrays = dict(np.load(path / "truth.npz"))
    for q, e in env.items():
        for k, v in e.items():
            arrays[f"envelope_{q}_{k}"] = v
    np.savez(path / "truth.npz", **arrays)
    return ForeignRecord(path, p, kind, int(seed), truth, arrays, dict(NOISE), float(cols["cpu_s"]))


def write_jitcdde_recording(path, params, layout, fs_Hz, cols, warmup_s, kick, seed=0, extra=None) -> dict:
    """Write the jitcdde run ``cols`` (:func:`tests.foreign.jitc.integrate` at ``params``,
    ``fs_Hz``, after a warm-up of ``warmup_s`` from ``kick`` held over the past) as a plant
    recording under ``layout`` (nip_twin.synthetic_plant.write_plant_recording, its noise
    drawn from ``seed``); ``truth.json`` says the generator, its tolerances, the warm-up and
    the share of samples with the contact open, and holds ``extra``. Returns the truth dict."""
    info = {"generator": "jitcdde", "jitcdde": {"atol": jitc.ATOL, "rtol": jitc.RTOL,
                                               "contact_width_m": jitc.CONTACT_WIDTH_M, "cpu_s": cols["cpu_s"]},
            "warmup_s": warmup_s, "warmup_kick": list(kick),
            "contact_lost_fraction": float(np.mean(cols["force"] == 0.0)), **(extra or {})}
    return write_plant_recording(path, params, layout, float(cols["t"][-1]), fs_Hz, seed=seed,
                                 trajectory={k: cols[k] for k in ("t", "x1", "v1", "x2", "v2", "force")},
                                 truth_extra=info)


def write_jitcdde_plant(module, path, params, layout, duration_s, fs_Hz=FS_HZ, warmup_s=0.3,
                        kick=(2e-5, 0.0, 0.0, 0.0), seed=0) -> dict:
    """A plant recording of ``params`` from jitcdde (not the project's integrator): ``kick``
    held over the past, a warm-up of ``warmup_s`` [s] discarded, so that the record begins
    mid-vibration with a past that is its own vibration, not a constant; then ``duration_s``
    [s] at ``fs_Hz`` written under ``layout`` (:func:`write_jitcdde_recording`). Returns the
    truth dict."""
    cols = jitc.integrate(module, params, fs_Hz, duration_s, warmup_s=warmup_s, kick=kick)
    return write_jitcdde_recording(path, params, layout, fs_Hz, cols, warmup_s, kick, seed=seed)
