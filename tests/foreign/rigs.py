"""Random foreign rigs and their records: truth from jitcdde (tests/foreign/jitc.py), not the
project's integrator; written as a mill's rosbags recording by nip_twin.synthetic_plant.

A rig (:func:`draw_rig`, one seed each) is drawn wide around the defaults, as issue 21 asks:
masses and stiffnesses ×U(0.6, 1.4) per roll, roll damping ×logU(0.3, 4) per roll, c_e
×logU(0.5, 2) (so the rolls are never identical). Its operating points are picked with the
project's linear analysis (the rightmost root, :func:`nip_twin.analysis.stability.rightmost`)
over speeds 440..560 m/min at the default 1 mm cover: only the choice of the point uses the
project's code; the trajectory is jitcdde's. Where no speed at 1 mm suits, the covers
0.9, 1.1, 0.8, 1.2 mm are tried in turn. Kinds of record (:data:`KINDS`):

* ``growing``: rightmost growth rate in [0.4, 2.5] 1/s (closest to 1.0); a warm-up from a
  1 µm kick grows to ≈ 5 µm and is discarded; the record (6 s) begins mid-growth and grows
  into the saturation the contact loss sets;
* ``decaying``: growth rate in [−3, −0.6] 1/s (closest to −1.5); a warm-up of 0.5 s from a
  30 µm kick is discarded; the record (4 s) decays from mid-vibration into the noise;
* ``settled``: the growing point after a warm-up long enough to settle (growth to 5 µm, then
  6/σ s); the record (3 s) sits in the cycle.

Every signal has noise (0.2 µm displacements, 50 N force, 0.02 g accelerations, as
:func:`nip_twin.synthetic_plant.standard_layout`), under a mill's names and other axes
(:func:`mill_layout`). Beside each record: ``truth.json`` (the parameters, the rightmost
root at the point from the writer, ``generator: jitcdde`` with its tolerances, the noise
levels, the warm-up, the envelope at the record's end) and ``truth.npz`` (the noise-free
signals and the true envelope per cycle, :func:`true_envelope`).

Cost (measured on this machine, 2 shared cores): the operating-point scan ≈ 3 s per rig
(61 roots, cached per seed); jitcdde ≈ 0.3 s CPU per simulated second smooth, ≈ 1.5 s with
contact loss (see jitc.py), so a growing record ≈ 10 s, a decaying one ≈ 2 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from nip_twin.params import NipParameters
from nip_twin.synthetic_plant import Channel, write_plant_recording

from . import jitc

KINDS = ("growing", "decaying", "settled")
FS_HZ = 2500.0
NOISE = {"displacement_m": 2e-7, "force_N": 50.0, "acceleration_m_per_s2": 0.02 * 9.80665}
SPEEDS_MPM = np.arange(440.0, 561.0, 2.0)
THICKNESSES_MM = (1.0, 0.9, 1.1, 0.8, 1.2)
_TARGET = {"growing": ((0.4, 2.5), 1.0), "decaying": ((-3.0, -0.6), -1.5), "settled": ((0.4, 2.5), 1.0)}
_RECORD_S = {"growing": 6.0, "decaying": 4.0, "settled": 3.0}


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
    """(speed [m/min], growth rate [1/s], frequency [Hz]) of the rightmost root over SPEEDS_MPM."""
    from nip_twin.analysis.stability import rightmost

    p = draw_rig(seed).with_values(thickness_mm=thickness_mm)
    out = []
    for v in SPEEDS_MPM:
        r = rightmost(p.with_values(speed_mpm=float(v)), count=1)[0].value
        out.append((float(v), float(r.real), float(abs(r.imag) / (2 * math.pi))))
    return tuple(out)


def operating_point(seed: int, kind: str) -> tuple:
    """(the rig at the speed and cover thickness whose rightmost growth rate suits ``kind``,
    that growth rate [1/s]): speeds SPEEDS_MPM at 1 mm, then at THICKNESSES_MM in turn
    (module docstring). Raises LookupError if none does."""
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} must be one of {', '.join(KINDS)}")
    (lo, hi), aim = _TARGET[kind]
    for s_mm in THICKNESSES_MM:
        ok = [(abs(g - aim), v, g) for v, g, _ in growth_scan(seed, s_mm) if lo <= g <= hi]
        if ok:
            _, v, g = min(ok)
            return draw_rig(seed).with_values(speed_mpm=v, thickness_mm=s_mm), g
    raise LookupError(f"rig {seed}: no speed in {SPEEDS_MPM[0]:g}..{SPEEDS_MPM[-1]:g} m/min at covers "
                      f"{THICKNESSES_MM} mm has a growth rate in [{lo:g}, {hi:g}] 1/s for a {kind} record")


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
    if kind == "decaying":
        return 0.5, (3e-5, 0.0, -3e-5, 0.0)
    grow = math.log(5.0) / growth + 0.5       # 1 µm -> ≈ 5 µm (after the first revolutions)
    return (grow if kind == "growing" else grow + 6.0 / growth), (1e-6, 0.0, 0.0, 0.0)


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
    to ``directory/<kind>_<seed>`` (module docstring)."""
    p, growth = operating_point(seed, kind)
    warm, kick = _warmup(kind, growth)
    dur = _RECORD_S[kind] if duration_s is None else float(duration_s)
    cols = jitc.integrate(module, p, FS_HZ, dur, warmup_s=warm, kick=kick)
    env = {q: true_envelope(cols["t"], s) for q, s in
           (("y", cols["x1"] - cols["x2"]), ("x1", cols["x1"]), ("force", cols["force"]))}
    path = Path(directory) / f"{kind}_{seed}"
    extra = {"generator": "jitcdde", "jitcdde": {"atol": jitc.ATOL, "rtol": jitc.RTOL,
                                                "contact_width_m": jitc.CONTACT_WIDTH_M},
             "kind": kind, "rig_seed": int(seed), "warmup_s": warm, "warmup_kick": list(kick),
             "noise": NOISE, "contact_lost_fraction": float(np.mean(cols["force"] == 0.0)),
             "envelope_end": {q: {"t_s": float(e["t"][-1]), "first_harmonic": float(e["first_harmonic"][-1]),
                                  "half_peak_to_peak": float(e["half_peak_to_peak"][-1])} for q, e in env.items()}}
    truth = write_plant_recording(path, p, mill_layout(seed), dur, FS_HZ, seed=seed,
                                  trajectory={k: cols[k] for k in ("t", "x1", "v1", "x2", "v2", "force")},
                                  truth_extra=extra)
    arrays = dict(np.load(path / "truth.npz"))
    for q, e in env.items():
        for k, v in e.items():
            arrays[f"envelope_{q}_{k}"] = v
    np.savez(path / "truth.npz", **arrays)
    return ForeignRecord(path, p, kind, int(seed), truth, arrays, dict(NOISE), float(cols["cpu_s"]))
