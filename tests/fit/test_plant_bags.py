"""The fit on recordings made outside the recorder path: rosbag2/MCAP files with standard
types in plant units (nip_twin.synthetic_plant: force in kN in a WrenchStamped, both
displacements in µm in a Vector3Stamped, white noise, stamps ≠ log times), read back with
rosbags' AnyReader by header stamp. The bag/topic/field selection of the plant-data issue
is not used here: the fields are picked by hand, as the lead's `nip-twin fit` will."""

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from nip_twin.analysis.stability import assess
from nip_twin.fit import Dataset, fit
from nip_twin.params import NipParameters
from nip_twin.synthetic_plant import Channel, UNIT_SCALE, far_parameters, write_plant_recording

LAYOUT = [Channel("/mill/force", "geometry_msgs/msg/WrenchStamped", {"wrench.force.z": "force"}, "kN", noise=0.05),
          Channel("/mill/displacement", "geometry_msgs/msg/Vector3Stamped", {"vector.x": "x1", "vector.y": "x2"},
                  "um", noise=0.2)]
FIELDS = {"/mill/force": {"force": ("wrench", "force", "z")},
          "/mill/displacement": {"x1": ("vector", "x"), "x2": ("vector", "y")}}


def _read(path) -> Dataset:
    truth_speed = None
    cols = {}
    with AnyReader([Path(path)]) as r:
        for c, _, raw in r.messages():
            msg = r.deserialize(raw, c.msgtype)
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            for q, fp in FIELDS[c.topic].items():
                v = msg
                for part in fp:
                    v = getattr(v, part)
                cols.setdefault(q, []).append((stamp, v))
    t = None
    signals, noise = {}, {}
    for ch in LAYOUT:
        for q in ch.fields.values():
            arr = np.array(sorted(cols[q]))
            t = arr[:, 0] - arr[0, 0] if t is None else t
            signals[q] = arr[:, 1] * UNIT_SCALE[ch.unit] * ch.sign
            noise[q] = ch.noise * UNIT_SCALE[ch.unit]
    import json
    truth = json.loads((Path(path) / "truth.json").read_text())
    truth_speed = truth["operating_points"][0]["speed_mpm"] / 60.0
    return Dataset(t, signals, speed_mps=truth_speed, noise=noise, name=Path(path).name)


def _make_recordings(root):
    out = []
    for i, v in enumerate((490.0, 480.0)):
        write_plant_recording(root / f"v{v:.0f}", far_parameters(speed_mpm=v), LAYOUT, 2.0, 2500.0, seed=11 + i)
        out.append(_read(root / f"v{v:.0f}"))
    return out


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    return _make_recordings(tmp_path_factory.mktemp("bags"))


def test_fit_from_plant_bags(recordings):
    """Accuracy bounds with a factor 2 on the measured errors; the count inside the 95 %
    intervals is a regression floor (the 5 measured), not a coverage claim."""
    truth = far_parameters()
    base = NipParameters.default().with_values(nominal_force_N=truth.nominal_force_N)
    r = fit(recordings, base)
    assert len(r.free) == 8
    # docs/calibration.md section 5 (printed by python -m tests.fit.test_plant_bags):
    # largest relative error 0.64 % (asserted with a factor 2); 5 of the 8 truths inside their
    # 95 % intervals (largest error 2.49 standard errors): on 2 s records the intervals are too
    # narrow (section 8), so the docs' 95 % is held as a regression floor (at least the 5
    # measured; a right 95 % interval would hold 5 or fewer of 8 with probability 0.006) and
    # every truth inside its 99.9 % interval.
    iv95 = r.intervals(0.95)
    iv = r.intervals(0.999)
    for n in r.free:
        assert iv[n][0] <= getattr(truth, n) <= iv[n][1], (n, r.values[n], getattr(truth, n))
        assert abs(r.values[n] / getattr(truth, n) - 1) < 2 * 0.0064, (n, r.values[n], getattr(truth, n))
        assert r.verdicts[n].status == "determined"
    inside95 = [n for n in r.free if iv95[n][0] <= getattr(truth, n) <= iv95[n][1]]
    assert len(inside95) >= 5, inside95
    for k, v in enumerate((490.0, 480.0)):
        a_true = assess(truth.with_values(speed_mpm=v))
        a_fit = assess(r.operating_points[k])
        # docs/calibration.md section 5: 3.8e-5 and 9.6e-5 Hz measured; asserted with a factor 2.6 / 2
        assert a_fit.critical_thickness_m == pytest.approx(a_true.critical_thickness_m, rel=1e-4)
        assert abs(a_fit.chatter_frequency_Hz - a_true.chatter_frequency_Hz) < 2e-4


if __name__ == "__main__":     # python -m tests.fit.test_plant_bags: the numbers docs/calibration.md quotes
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        recs = _make_recordings(Path(d))
        truth = far_parameters()
        r = fit(recs, NipParameters.default().with_values(nominal_force_N=truth.nominal_force_N))
        se = r.intervals(0.95)
        for n in r.free:
            t, (lo, hi) = getattr(truth, n), se[n]
            print(f"{n}: relative error {r.values[n] / t - 1:+.2e}, error {((lo + hi) / 2 - t) / ((hi - lo) / 2) * 1.96:+.2f} "
                  f"standard errors, inside the 95 % interval: {lo <= t <= hi}")
        for k, v in enumerate((490.0, 480.0)):
            a, b = assess(truth.with_values(speed_mpm=v)), assess(r.operating_points[k])
            print(f"{v:g} m/min: critical thickness relative error {b.critical_thickness_m / a.critical_thickness_m - 1:+.2e}, "
                  f"chatter frequency error {b.chatter_frequency_Hz - a.chatter_frequency_Hz:+.2e} Hz")
