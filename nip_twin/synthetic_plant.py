"""Plant-like recordings made from the twin: a mill's topics, types, fields, units and noise.

A real plant records its nip with standard message types under its own names (a load cell
as ``geometry_msgs/msg/WrenchStamped`` in ``wrench.force.z`` and kN, displacement probes as
one ``geometry_msgs/msg/Vector3Stamped`` in µm, accelerometers on the bearing housings as
``sensor_msgs/msg/Imu`` in g, the line speed as a bare ``std_msgs/msg/Float64`` in m/min),
with white sensor noise and stamps that are not the log times. This module writes such a
recording (rosbag2 directory, MCAP storage) with rosbags' own writer -- not the project's
recorder -- from the twin at any parameters, and stores the truth beside it:

* ``<bag>/truth.json``: the generator's parameters (ROS names), operating-point schedule,
  channels, sample rate, and at each operating point the rightmost characteristic root
  (growth rate [1/s], frequency [Hz]) of the linearised model;
* ``<bag>/truth.npz``: the noise-free signals in SI at the sample times (t, x1, v1, x2, v2,
  y = x1 − x2, force, a1, a2).

Quantities a channel field can carry (SI unit; other units a channel may state):

=========  =================================  =====================================
quantity   meaning                            units
=========  =================================  =====================================
x1, x2     roll displacement [m]               m, mm, um (µm)
y          x1 − x2 [m]                         m, mm, um
v1, v2     roll velocity [m/s]                 m/s, mm/s
a1, a2     roll acceleration [m/s²]            m/s^2, g
force      contact force N (total) [N]        N, kN
speed      surface speed [m/s]                 m/s, m/min
load       nominal nip force N0 [N]            N, kN
=========  =================================  =====================================

The accelerations are exact (from the equations of motion, docs/model.md, at the recorded
state), not differences of sampled velocities.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable, Optional

import numpy as np

from .params import NipParameters
from .signals import UNIT_SCALE as SIGNAL_UNIT_SCALE

__all__ = ["Channel", "UNIT_SCALE", "QUANTITY_UNIT", "write_plant_recording", "standard_layout",
           "far_parameters"]

#: SI value = channel value × scale (the units of nip_twin.signals).
UNIT_SCALE = {u: f for u, (f, _) in SIGNAL_UNIT_SCALE.items()}
#: SI unit of each quantity.
QUANTITY_UNIT = {"x1": "m", "x2": "m", "y": "m", "v1": "m/s", "v2": "m/s", "a1": "m/s^2",
                 "a2": "m/s^2", "force": "N", "speed": "m/s", "load": "N"}
#: A unit's dimension: its SI unit (nip_twin.signals.UNIT_SCALE).
_DIMENSION = {u: si for u, (_, si) in SIGNAL_UNIT_SCALE.items()}


@dataclass(frozen=True)
class Channel:
    """One recorded topic: its standard type, the fields it fills and with what.

    ``fields`` maps a dotted field path of ``msgtype`` (``wrench.force.z``, ``vector.x``,
    ``data``) to a quantity (table in the module docstring). ``unit`` is the unit of every
    field of the channel, ``sign`` multiplies them (a sensor mounted the other way round),
    ``noise`` is the standard deviation of white Gaussian noise added to each field in that
    unit, ``rate_Hz`` decimates the channel (None: every sample), ``offset`` is added (in the
    unit) before the noise (e.g. a sensor's zero offset). A type without a header is
    recorded with its log time only.
    """

    topic: str
    msgtype: str
    fields: dict
    unit: str = ""
    sign: float = 1.0
    noise: float = 0.0
    rate_Hz: Optional[float] = None
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not self.fields:
            raise ValueError(f"channel {self.topic!r}: no fields")
        dims = set()
        for path, q in self.fields.items():
            if q not in QUANTITY_UNIT:
                raise ValueError(f"channel {self.topic!r}: field {path!r} carries unknown quantity {q!r}; "
                                 f"known: {', '.join(QUANTITY_UNIT)}")
            dims.add(_DIMENSION[QUANTITY_UNIT[q]])
        unit = self.unit or QUANTITY_UNIT[next(iter(self.fields.values()))]
        if unit not in UNIT_SCALE:
            raise ValueError(f"channel {self.topic!r}: unit {unit!r} unknown; known: {', '.join(UNIT_SCALE)}")
        if dims != {_DIMENSION[unit]}:
            raise ValueError(f"channel {self.topic!r}: unit {unit!r} does not fit quantities "
                             f"{sorted(set(self.fields.values()))}")
        object.__setattr__(self, "unit", unit)
        if not (math.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"channel {self.topic!r}: noise = {self.noise!r} must be >= 0")
        if self.rate_Hz is not None and not (math.isfinite(self.rate_Hz) and self.rate_Hz > 0):
            raise ValueError(f"channel {self.topic!r}: rate_Hz = {self.rate_Hz!r} must be > 0")


def standard_layout(prefix: str = "/plant/nip", noise_um: float = 0.2, noise_kN: float = 0.05,
                    noise_g: float = 0.02) -> list[Channel]:
    """A typical mill layout: force (kN, z axis), both displacements in one Vector3Stamped
    (µm, x = roll 1, y = roll 2), both bearing accelerometers as Imu (g, z axis, roll 2 mounted
    upside down), the speed as a bare Float64 in m/min at 1 Hz and the load in kN at 1 Hz."""
    return [
        Channel(f"{prefix}/force", "geometry_msgs/msg/WrenchStamped", {"wrench.force.z": "force"}, "kN",
                noise=noise_kN),
        Channel(f"{prefix}/displacement", "geometry_msgs/msg/Vector3Stamped",
                {"vector.x": "x1", "vector.y": "x2"}, "um", noise=noise_um),
        Channel(f"{prefix}/roll1/imu", "sensor_msgs/msg/Imu", {"linear_acceleration.z": "a1"}, "g",
                noise=noise_g),
        Channel(f"{prefix}/roll2/imu", "sensor_msgs/msg/Imu", {"linear_acceleration.z": "a2"}, "g",
                sign=-1.0, noise=noise_g),
        Channel(f"{prefix}/speed", "std_msgs/msg/Float64", {"data": "speed"}, "m/min", rate_Hz=1.0),
        Channel(f"{prefix}/load", "std_msgs/msg/Float64", {"data": "load"}, "kN", rate_Hz=1.0),
    ]


# ------------------------------------------------------------------ messages
def _default(ts, msgtype: str):
    """A message of ``msgtype`` with every field zero / empty (rosbags' classes)."""
    cls = ts.types[msgtype]
    _, fields = ts.fielddefs[msgtype]
    kwargs = {}
    for name, (node, detail) in fields:
        kwargs[name] = _default_value(ts, node, detail)
    return cls(**kwargs)


def _default_value(ts, node, detail):
    kind = int(node)
    if kind == 2:                                   # NAME: a nested message
        return _default(ts, detail)
    if kind == 1:                                   # BASE
        typ = detail[0]
        return "" if typ == "string" else (False if typ == "bool" else (0.0 if typ.startswith("float") else 0))
    sub_node, sub_detail = detail[0]
    if kind == 3:                                   # fixed-size ARRAY
        n = detail[1]
        if int(sub_node) == 1 and sub_detail[0] not in ("string", "bool"):
            return np.zeros(n, dtype=np.float64 if sub_detail[0].startswith("float") else np.int64)
        return [_default_value(ts, sub_node, sub_detail) for _ in range(n)]
    if int(sub_node) == 1 and sub_detail[0].startswith("float"):   # SEQUENCE of floats
        return np.zeros(0, dtype=np.float64)
    return []


def _set_path(msg, path: str, value) -> None:
    parts = path.split(".")
    obj = msg
    for p in parts[:-1]:
        obj = getattr(obj, p)
    if not hasattr(obj, parts[-1]):
        raise ValueError(f"field path {path!r}: no field {parts[-1]!r} in {type(obj).__name__}")
    setattr(obj, parts[-1], value)


def _has_header(ts, msgtype: str) -> bool:
    return any(name == "header" for name, _ in ts.fielddefs[msgtype][1])


# ------------------------------------------------------------------ the run
def _simulate(params: NipParameters, duration_s: float, fs_Hz: float, initial, schedule):
    """Samples of the twin at fs_Hz with parameter changes ``schedule`` = [(t_s, params)]."""
    from .integrator import simulate_sampled

    run, _, not_applied = simulate_sampled(params, fs_Hz, int(round(duration_s * fs_Hz)) + 1, initial,
                                        [(int(round(t * fs_Hz)), q) for t, q in schedule])
    if not_applied:
        raise ValueError("; ".join(not_applied))
    return {f: getattr(run, f) for f in ("t", "x1", "v1", "x2", "v2", "force")}


def _trajectory_columns(trajectory, fs_Hz):
    """The columns of a precomputed trajectory, checked (finite, equal lengths, t uniform at fs_Hz)."""
    need = ("t", "x1", "v1", "x2", "v2", "force")
    missing = [k for k in need if k not in trajectory]
    if missing:
        raise ValueError(f"trajectory lacks column(s) {', '.join(missing)}; needs {', '.join(need)} "
                         "(and optionally a1, a2)")
    if ("a1" in trajectory) != ("a2" in trajectory):
        raise ValueError("trajectory: give both a1 and a2 or neither")
    cols = {k: np.asarray(trajectory[k], dtype=float) for k in need + (("a1", "a2") if "a1" in trajectory else ())}
    n = cols["t"].size
    for k, v in cols.items():
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise ValueError(f"trajectory column {k!r} must be {n} finite values (as t)")
    if n < 2 or abs(cols["t"][0]) > 1e-9 or np.max(np.abs(np.diff(cols["t"]) * fs_Hz - 1.0)) > 1e-6:
        raise ValueError(f"trajectory column 't' must start at 0 and be uniform at fs_Hz = {fs_Hz:g}")
    return cols


def _accelerations(cols, params_at):
    """Exact a1, a2 [m/s²] from the equations of motion at each recorded sample."""
    a1 = np.empty_like(cols["t"])
    a2 = np.empty_like(cols["t"])
    for (lo, hi), p in params_at:
        s = slice(lo, hi)
        dn = cols["force"][s] - p.static_force_N
        a1[s] = (-p.damping1_Ns_per_m * cols["v1"][s] - p.stiffness1_N_per_m * cols["x1"][s] - dn) / p.mass1_kg
        a2[s] = (-p.damping2_Ns_per_m * cols["v2"][s] - p.stiffness2_N_per_m * cols["x2"][s] + dn) / p.mass2_kg
    return a1, a2


def write_plant_recording(path, params: NipParameters, channels: Iterable[Channel], duration_s: float,
                          fs_Hz: float = 2500.0, initial=(2e-5, 0.0, 0.0, 0.0),
                          schedule: Iterable[tuple[float, dict]] = (), seed: int = 0,
                          epoch_s: float = 1.765e9, latency_s: tuple[float, float] = (2e-4, 2e-3),
                          trajectory: Optional[dict] = None, truth_extra: Optional[dict] = None) -> dict:
    """Write a plant-like rosbag2/MCAP recording of the twin at ``params`` and its truth.

    ``initial``: state (x1, v1, x2, v2) at t = 0 [m, m/s], held over the past revolution.
    ``schedule``: ``(t_s, {ROS name: value})`` operating-point changes (e.g.
    ``(10.0, {"speed_mpm": 520.0})``), applied from t_s on. Header stamps are
    ``epoch_s + t``; each message's log time is its stamp plus a random latency in
    ``latency_s`` (so log time ≠ stamp, as in a real recording), never earlier than the
    topic's previous log time. Returns the truth dict
    (also written to ``<path>/truth.json``).

    ``trajectory``: a precomputed run from any source instead of the twin's: columns ``t``
    (uniform at ``fs_Hz``, from 0), ``x1``, ``v1``, ``x2``, ``v2``, ``force`` (SI, deviations
    from equilibrium, the force total) and optionally ``a1``, ``a2`` (else from the equations
    of motion at ``params``); ``duration_s`` and ``initial`` are then ignored (the record's
    length and first state are the trajectory's). ``truth_extra``: entries added to
    ``truth.json`` (e.g. what generated the trajectory).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from .analysis.stability import rightmost

    channels = list(channels)
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r} must be > 0")
    if not (math.isfinite(fs_Hz) and fs_Hz > 0):
        raise ValueError(f"fs_Hz = {fs_Hz!r} must be > 0")
    path = Path(path)
    ts = get_typestore(Stores.ROS2_JAZZY)
    for ch in channels:
        if ch.msgtype not in ts.types:
            raise ValueError(f"channel {ch.topic!r}: {ch.msgtype} is not a standard ROS 2 Jazzy type")
        probe = _default(ts, ch.msgtype)
        for fp in ch.fields:
            _set_path(probe, fp, 0.0)

    changes = sorted(((float(t), dict(c)) for t, c in schedule), key=lambda x: x[0])
    points = [(0.0, params)]
    for t, c in changes:
        points.append((t, points[-1][1].with_values(**c)))
    if trajectory is None:
        cols = _simulate(params, duration_s, fs_Hz, tuple(float(v) for v in initial),
                         [(t, q) for t, q in points[1:]])
    else:
        cols = _trajectory_columns(trajectory, fs_Hz)
        initial = tuple(float(cols[k][0]) for k in ("x1", "v1", "x2", "v2"))
    n = cols["t"].size
    bounds = [int(round(t * fs_Hz)) for t, _ in points] + [n]
    params_at = [((max(0, min(bounds[i], n)), max(0, min(bounds[i + 1], n))), q) for i, (_, q) in enumerate(points)]
    if trajectory is not None and "a1" in cols:
        a1, a2 = cols["a1"], cols["a2"]
    else:
        a1, a2 = _accelerations(cols, params_at)
    speed = np.empty(n)
    load = np.empty(n)
    for (lo, hi), q in params_at:
        speed[lo:hi] = q.speed_mps
        load[lo:hi] = q.static_force_N
    si = {"x1": cols["x1"], "x2": cols["x2"], "y": cols["x1"] - cols["x2"], "v1": cols["v1"],
          "v2": cols["v2"], "a1": a1, "a2": a2, "force": cols["force"], "speed": speed, "load": load}

    rng = np.random.default_rng(seed)
    t_rel = cols["t"]
    stamps_ns = int(round(epoch_s * 1e9)) + np.rint(t_rel * 1e9).astype(np.int64)   # exact integer ns
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {ch.topic: w.add_connection(ch.topic, ch.msgtype, typestore=ts) for ch in channels}
        events = []
        for ch in channels:
            idx = np.arange(n) if ch.rate_Hz is None else \
                np.unique(np.rint(np.arange(0.0, t_rel[-1] + 1e-12, 1.0 / ch.rate_Hz) * fs_Hz).astype(np.int64))
            idx = idx[idx < n]
            scale = UNIT_SCALE[ch.unit]
            values = {fp: ch.sign * si[q][idx] / scale + ch.offset
                      + (rng.normal(0.0, ch.noise, idx.size) if ch.noise > 0 else 0.0)
                      for fp, q in ch.fields.items()}
            lat = rng.uniform(latency_s[0], latency_s[1], idx.size)
            # one topic arrives in publish order (DDS keeps it): log times never go back
            log_ns = np.maximum.accumulate(stamps_ns[idx] + np.rint(lat * 1e9).astype(np.int64))
            stamped = _has_header(ts, ch.msgtype)
            for j, i in enumerate(idx):
                msg = _default(ts, ch.msgtype)
                if stamped:
                    msg.header.stamp.sec = int(stamps_ns[i] // 1_000_000_000)
                    msg.header.stamp.nanosec = int(stamps_ns[i] % 1_000_000_000)
                    msg.header.frame_id = "nip"
                for fp, v in values.items():
                    _set_path(msg, fp, float(v[j]))
                events.append((int(log_ns[j]), ch.topic, ts.serialize_cdr(msg, ch.msgtype)))
        events.sort(key=lambda e: e[0])
        for t_ns, topic, data in events:
            w.write(conns[topic], t_ns, data)

    roots = []
    for (t0, q), ((lo, hi), _) in zip(points, params_at):
        r = rightmost(q, count=2)[0].value
        roots.append({"t_s": t0, "speed_mpm": q.speed_mps * 60.0, "thickness_mm": q.thickness_m * 1e3,
                      "static_force_N": q.static_force_N, "delay_s": q.delay_s,
                      "growth_rate_per_s": float(r.real), "frequency_Hz": float(abs(r.imag) / (2 * math.pi))})
    truth = {"parameters": params.to_mapping(), "schedule": [[t, c] for t, c in changes],
             "fs_Hz": float(fs_Hz), "duration_s": float(t_rel[-1]), "samples": int(n),
             "epoch_s": float(epoch_s), "initial": [float(v) for v in initial], "seed": int(seed),
             "channels": [asdict(c) for c in channels], "operating_points": roots,
             "clean": "truth.npz", "generator": "nip_twin.integrator" if trajectory is None else "trajectory"}
    truth.update(truth_extra or {})
    (path / "truth.json").write_text(json.dumps(truth, indent=2))
    np.savez(path / "truth.npz", t=t_rel, **{k: v for k, v in si.items()})
    return truth


def far_parameters(**overrides) -> NipParameters:
    """A nip far from the defaults (non-identical rolls, other supports, damping, c_e and
    contact coefficient), for tests that must not pass by matching the defaults."""
    values = {"mass1_kg": 2600.0, "mass2_kg": 5200.0, "stiffness1_N_per_m": 2.1e8,
              "stiffness2_N_per_m": 5.0e8, "damping1_Ns_per_m": 9.0e3, "damping2_Ns_per_m": 2.4e4,
              "relaxation_fraction": 0.035, "contact_coefficient_N_per_m3": 1.6e7,
              "nominal_force_N": 45000.0}
    values.update(overrides)
    return NipParameters.default().with_values(**values)

