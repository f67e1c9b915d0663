"""The fit on recordings made outside the recorder path: rosbag2/MCAP files with standard
types in plant units (nip_twin.synthetic_plant: force in kN in a WrenchStamped, both
displacements in µm in a Vector3Stamped, white noise, stamps ≠ log times), read back with
rosbags' AnyReader by header stamp. The bag/topic/field selection of the plant-data issue
is not used here: the fields are picked by hand.

The trajectories are jitcdde's (tests/foreign/jitc.py, not the project's integrator), each
begun 0.3 s after a kick held over the past, so that the record's first revolution, the fit's
history, is the vibration before it and not a constant (issue 26 item 1)."""

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from scipy.stats import chi2

from nip_twin.analysis.stability import assess
from nip_twin.fit import Dataset, fit
from nip_twin.fit.coordinates import to_fit
from nip_twin.params import NipParameters
from nip_twin.synthetic_plant import Channel, UNIT_SCALE, far_parameters
from tests.foreign.fixtures import foreign_jitcdde_module  # noqa: F401  (fixture)
from tests.foreign.rigs import write_jitcdde_plant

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


def _make_recordings(root, module):
    out = []
    for i, v in enumerate((490.0, 480.0)):
        write_jitcdde_plant(module, root / f"v{v:.0f}", far_parameters(speed_mpm=v), LAYOUT, 2.0, seed=11 + i)
        out.append(_read(root / f"v{v:.0f}"))
    return out


@pytest.fixture(scope="module")
def recordings(tmp_path_factory, foreign_jitcdde_module):
    return _make_recordings(tmp_path_factory.mktemp("bags"), foreign_jitcdde_module)


#: the dampings' variance over the reported one that their coverage over the 100 foreign rigs
#: implies (docs/calibration.md sections 5 and 8: 88.1 and 89.6 % of the 95 % intervals hold the
#: truth, a normal error's variance 1.58 and 1.45 times the reported); the other parameters'
#: coverage is 91-97 % there and their intervals are not widened
UNDERSTATED_VARIANCE = {"damping1_Ns_per_m": 1.5, "damping2_Ns_per_m": 1.5}


def test_fit_from_plant_bags(recordings):
    """Accuracy bounds with a factor 2 on the errors measured on these records (docs/calibration.md
    section 5, printed by ``python -m tests.fit.test_plant_bags``); the count inside the 95 %
    intervals is a regression floor (the 6 measured), not a coverage claim."""
    truth = far_parameters()
    base = NipParameters.default().with_values(nominal_force_N=truth.nominal_force_N)
    r = fit(recordings, base)
    assert len(r.free) == 8
    # measured: largest relative error 2.8 % (damping1; its standard error 0.83 %: the 2 s
    # records fix the damping's split between the supports least), 6 of the 8 truths inside
    # their 95 % intervals, the damping pair at −3.33 and +2.94 standard errors (correlated),
    # the truth at Mahalanobis distance² 19.0 (χ²₈: p = 0.015). Each truth is asserted inside
    # its 99.9 % interval, the dampings' widened by √1.5 (UNDERSTATED_VARIANCE; the damping1
    # truth is outside its unwidened one), and inside the joint 99.9 % region, unwidened
    iv95 = r.intervals(0.95)
    dv = r.u - np.array([to_fit(n, getattr(truth, n)) for n in r.free])
    z999 = chi2.ppf(0.999, 1) ** 0.5
    for j, n in enumerate(r.free):
        se = math.sqrt(r.covariance[j, j] * UNDERSTATED_VARIANCE.get(n, 1.0))
        assert abs(dv[j]) <= z999 * se, (n, r.values[n], getattr(truth, n), dv[j] / se)
        assert abs(r.values[n] / getattr(truth, n) - 1) < 2 * 0.028, (n, r.values[n], getattr(truth, n))
        assert r.verdicts[n].status == "determined"
    assert float(dv @ np.linalg.solve(r.covariance, dv)) <= chi2.ppf(0.999, len(r.free))
    inside95 = [n for n in r.free if iv95[n][0] <= getattr(truth, n) <= iv95[n][1]]
    assert len(inside95) >= 6, inside95
    for k, v in enumerate((490.0, 480.0)):
        a_true = assess(truth.with_values(speed_mpm=v))
        a_fit = assess(r.operating_points[k])
        # measured 8.4e-5 / 3.5e-5 and 1.1e-4 / 2.1e-4 Hz at 490 / 480 m/min; asserted with a factor 2
        assert a_fit.critical_thickness_m == pytest.approx(a_true.critical_thickness_m, rel=2e-4)
        assert abs(a_fit.chatter_frequency_Hz - a_true.chatter_frequency_Hz) < 4e-4


if __name__ == "__main__":     # python -m tests.fit.test_plant_bags: the numbers docs/calibration.md quotes
    import os
    import tempfile

    from tests.foreign import jitc

    with tempfile.TemporaryDirectory() as d:
        module = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or Path(d) / "jitcdde"))
        recs = _make_recordings(Path(d), module)
        truth = far_parameters()
        r = fit(recs, NipParameters.default().with_values(nominal_force_N=truth.nominal_force_N))
        se = r.intervals(0.95)
        dv = r.u - np.array([to_fit(n, getattr(truth, n)) for n in r.free])
        print(f"Mahalanobis distance² of the truth {float(dv @ np.linalg.solve(r.covariance, dv)):.1f} "
              f"({len(r.free)} free)")
        for n in r.free:
            t, (lo, hi) = getattr(truth, n), se[n]
            print(f"{n}: relative error {r.values[n] / t - 1:+.2e}, error {((lo + hi) / 2 - t) / ((hi - lo) / 2) * 1.96:+.2f} "
                  f"standard errors, inside the 95 % interval: {lo <= t <= hi}")
        for k, v in enumerate((490.0, 480.0)):
            a, b = assess(truth.with_values(speed_mpm=v)), assess(r.operating_points[k])
            print(f"{v:g} m/min: critical thickness relative error {b.critical_thickness_m / a.critical_thickness_m - 1:+.2e}, "
                  f"chatter frequency error {b.chatter_frequency_Hz - a.chatter_frequency_Hz:+.2e} Hz")
