"""Plant-like recordings (nip_twin.synthetic_plant), read back with rosbags' AnyReader (an
independent reader: not the project's BagReader)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from nip_twin.synthetic_plant import Channel, far_parameters, standard_layout, write_plant_recording


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    path = tmp_path_factory.mktemp("plant") / "rig"
    p = far_parameters(speed_mpm=490.0)
    truth = write_plant_recording(path, p, standard_layout(), 4.0, 2500.0, seed=3,
                                  schedule=[(2.0, {"speed_mpm": 480.0})])
    return path, p, truth


def _mp_root(p, lam0):
    """Root nearest lam0 of det(λ²M + λC + K − K_τ e^{−λτ}) = 0 (docs/model.md eq. (18)-(20)) for
    two rolls, written out: (m1λ² + c1λ + k1 + g)(m2λ² + c2λ + k2 + g) − g² with
    g = D λ + k_c (1 − c_e e^{−λτ}) the nip's coupling on y = x1 − x2 (mpmath, 30 digits)."""
    import mpmath as mp

    mp.mp.dps = 30
    m1, m2, c1, c2, k1, k2 = (mp.mpf(v) for v in (p.mass1_kg, p.mass2_kg, p.damping1_Ns_per_m, p.damping2_Ns_per_m,
                                                  p.stiffness1_N_per_m, p.stiffness2_N_per_m))
    d, kc, ce, tau = (mp.mpf(v) for v in (p.nip_damping_total_Ns_per_m, p.nip_stiffness_N_per_m,
                                          p.relaxation_fraction, p.delay_s))

    def det(lam):
        g = d * lam + kc * (1 - ce * mp.exp(-lam * tau))
        return ((m1 * lam**2 + c1 * lam + k1 + g) * (m2 * lam**2 + c2 * lam + k2 + g) - g**2) / (m1 * m2 * lam**4)

    return mp.findroot(det, mp.mpc(lam0), tol=mp.mpf(10) ** -40)


def _read(path):
    out = {}
    with AnyReader([Path(path)]) as r:
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype), c.msgtype))
    return out


def test_standard_types_names_and_counts(plant):
    path, _, truth = plant
    msgs = _read(path)
    types = {k: v[0][2] for k, v in msgs.items()}
    assert types == {"/plant/nip/force": "geometry_msgs/msg/WrenchStamped",
                     "/plant/nip/displacement": "geometry_msgs/msg/Vector3Stamped",
                     "/plant/nip/roll1/imu": "sensor_msgs/msg/Imu", "/plant/nip/roll2/imu": "sensor_msgs/msg/Imu",
                     "/plant/nip/speed": "std_msgs/msg/Float64", "/plant/nip/load": "std_msgs/msg/Float64"}
    assert len(msgs["/plant/nip/force"]) == truth["samples"] == 10001
    assert len(msgs["/plant/nip/speed"]) == 5          # 1 Hz over 0..4 s


def test_fields_units_sign_and_noise(plant):
    path, p, truth = plant
    clean = np.load(path / "truth.npz")
    msgs = _read(path)
    fz = np.array([m.wrench.force.z for _, m, _ in msgs["/plant/nip/force"]])
    fx = np.array([m.wrench.force.x for _, m, _ in msgs["/plant/nip/force"]])
    assert np.all(fx == 0.0)
    resid = fz - clean["force"] / 1e3                               # kN
    assert abs(np.std(resid) - 0.05) < 0.003 and abs(np.mean(resid)) < 0.003
    x = np.array([[m.vector.x, m.vector.y] for _, m, _ in msgs["/plant/nip/displacement"]])
    assert abs(np.std(x[:, 0] - clean["x1"] * 1e6) - 0.2) < 0.01   # µm
    assert abs(np.std(x[:, 1] - clean["x2"] * 1e6) - 0.2) < 0.01
    a2 = np.array([m.linear_acceleration.z for _, m, _ in msgs["/plant/nip/roll2/imu"]])
    assert abs(np.std(a2 + clean["a2"] / 9.80665) - 0.02) < 0.002  # g, mounted upside down
    speeds = [m.data for _, m, _ in msgs["/plant/nip/speed"]]
    assert speeds[:2] == pytest.approx([490.0] * 2) and speeds[2:] == pytest.approx([480.0] * 3)
    assert clean["force"].mean() == pytest.approx(p.static_force_N, rel=1e-3)


def test_accelerations_are_the_derivative_of_the_velocities(plant):
    """a = dv/dt: the exact accelerations against a 4th-order central difference of v."""
    path, _, _ = plant
    c = np.load(path / "truth.npz")
    h = c["t"][1] - c["t"][0]
    for v, a in (("v1", "a1"), ("v2", "a2")):
        d = (c[v][:-4] - 8 * c[v][1:-3] + 8 * c[v][3:-1] - c[v][4:]) / (12 * h)
        err = np.max(np.abs(d - c[a][2:-2])) / np.max(np.abs(c[a]))
        assert err < 2e-3, (v, err)


def test_stamps_log_times_and_truth(plant):
    path, p, truth = plant
    msgs = _read(path)
    t_log = np.array([t for t, _, _ in msgs["/plant/nip/force"]])
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m, _ in msgs["/plant/nip/force"]])
    lat = (t_log - stamps) * 1e-9
    assert np.all(lat >= 2e-4 - 1e-9) and np.all(lat <= 2e-3 + 1e-9)
    assert np.allclose(np.diff(stamps), 4e5, atol=1)             # 2.5 kHz in header stamps
    saved = json.loads((path / "truth.json").read_text())
    assert saved == json.loads(json.dumps(truth))
    for op, v in zip(truth["operating_points"], (490.0, 480.0)):
        # independent of rightmost(): the stored root is a zero of the closed-form determinant
        # (docs/model.md eq. (20) written out for two rolls), found by mpmath at 30 digits
        q = p.with_values(speed_mpm=v)
        exact = _mp_root(q, complex(op["growth_rate_per_s"], 2 * math.pi * op["frequency_Hz"]))
        assert op["growth_rate_per_s"] == pytest.approx(float(exact.real), abs=1e-9 * float(abs(exact)))
        assert op["frequency_Hz"] == pytest.approx(float(exact.imag) / (2 * math.pi), rel=1e-11)
    assert truth["operating_points"][0]["growth_rate_per_s"] < 0 < truth["operating_points"][1]["growth_rate_per_s"]


def test_bad_channels_are_refused():
    with pytest.raises(ValueError, match="unknown quantity 'pressure'"):
        Channel("/a", "std_msgs/msg/Float64", {"data": "pressure"})
    with pytest.raises(ValueError, match="unit 'g' does not fit"):
        Channel("/a", "std_msgs/msg/Float64", {"data": "force"}, "g")
    with pytest.raises(ValueError, match="not a standard ROS 2 Jazzy type"):
        write_plant_recording("/nonexistent/never", far_parameters(),
                              [Channel("/a", "acme_msgs/msg/Probe", {"data": "x1"})], 1.0)
    with pytest.raises(ValueError, match="no field 'w'"):
        write_plant_recording("/nonexistent/never", far_parameters(),
                              [Channel("/a", "geometry_msgs/msg/Vector3Stamped", {"vector.w": "x1"})], 1.0)
