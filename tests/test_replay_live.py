"""The synchronised twin's innovation on a stream (nip_twin/replay/live.py, the monitor
node's hook), on the foreign growing record of tests/test_plant_replay.py (jitcdde, a rig far
from the defaults, 0.2 µm noise; session-cached): from x1 − x2 alone, in 10 ms blocks, as the
monitor receives it. Bounds as the offline replay's (docs/bags.md): at the rig's parameters
the innovation ≤ 1.5× the sensor noise of x1 − x2 (measured 1.01×), at the default ones a
model mismatch (measured 462× the floor); a gap in the stamps restarts the buffer. From two
bearing accelerometers (the settled foreign record), fed pair by pair: 1.42× live, 1.41×
offline on the same samples (the bound 1.5× as offline), the default twin 101×."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nip_twin.bags.selection import load_selection
from nip_twin.monitor import VibrationMonitor
from nip_twin.params import NipParameters
from nip_twin.replay.live import LiveInnovation, attach, diagnostic_text, status_fields
from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: F401
from tests.test_plant_replay import SEED, _selection


@pytest.fixture(scope="module")
def stream(foreign_record):  # noqa: F811
    rec = foreign_record(kind="growing", seed=SEED)
    ps = load_selection(rec.path, _selection(rec))
    return rec, ps.t_s, ps.x1 - ps.x2, ps.sample_rate_Hz


def _feed(live, t, y, block=25):
    for i in range(0, t.size, block):
        live.add_block(t[i:i + block], y[i:i + block])


def test_live_innovation_right_and_wrong_twin(stream):
    rec, t, y, fs = stream
    noise = math.sqrt(2.0) * rec.noise["displacement_m"]
    right = LiveInnovation(fs)
    right.set_parameters(rec.params)
    _feed(right, t, y)
    assert right.revolutions >= 20
    assert right.innovation_rms <= 1.5 * noise and not right.model_mismatch, (right.innovation_rms, noise)
    wrong = LiveInnovation(fs)
    wrong.set_parameters(NipParameters.default().with_values(speed_mpm=rec.params.speed_mps * 60.0))
    _feed(wrong, t, y)
    assert wrong.model_mismatch and wrong.innovation_ratio > 10
    assert "MODEL MISMATCH" in diagnostic_text(wrong) and "follows the plant" in diagnostic_text(right)


def test_attached_to_the_monitor_core_and_restarted_by_a_gap(stream):
    rec, t, y, fs = stream
    core = VibrationMonitor("x1_minus_x2", fs)
    live = attach(core, "x1_minus_x2", fs)
    assert attach(VibrationMonitor("force", fs), "force", fs) is None
    assert status_fields(None)[2] is False and math.isnan(status_fields(None)[0])
    core.set_operating_point(rec.params)          # through the core: the innovation sees it
    assert live.params == rec.params
    n = int(2.0 * fs)
    core.add_block(t[:n], y[:n])
    assert core.estimator.estimate().samples_seen == n     # the core still gets every sample
    done = live.revolutions
    assert done >= 5 and np.isfinite(status_fields(live)[0])
    live.add_block(t[n + 100:n + 200], y[n + 100:n + 200])   # a gap of 40 ms: the history is broken
    assert live.samples_held == 100 and live.revolutions == done


def test_live_innovation_from_two_accelerometers(foreign_record):  # noqa: F811
    """Bearing accelerometers only (the settled foreign record, two sensor_msgs/Imu topics in
    g, roll 2 upside down), a1 and a2 fed pair by pair as the monitor node's stamp pairer gives
    them: at the rig's parameters the innovation is at the floor (≤ 1.5×, the offline
    bound of tests/test_plant_replay.py::test_accelerometers_give_a_displacement_amplitude), the
    same revolution scheme as offline within 10 % of its ratio; the default twin's is a model
    mismatch; in displacement terms (the floor is the acceleration noise of a1 − a2 over
    (2π f)²)."""
    from nip_twin.replay.sync import synchronised_twin
    from nip_twin.replay.measure import dominant_frequency
    from tests.foreign.rigs import mill_layout
    from tests.test_plant_replay import Selection

    rec = foreign_record(kind="settled", seed=SEED)
    ch = {c.topic.split("/")[-2] if c.topic.endswith("imu") else c.topic.rsplit("/", 1)[-1]: c.topic
          for c in mill_layout(rec.seed)}
    ps = load_selection(rec.path, Selection(x1=f"{ch['bearing_ds']}:linear_acceleration.x",
                                            x2=f"{ch['bearing_ts']}:-linear_acceleration.x", unit="g",
                                            speed=f"{ch['line_speed']}:data", speed_unit="m/min"))
    t, a1, a2, fs = ps.t_s, ps.accel1, ps.accel2, ps.sample_rate_Hz
    f = dominant_frequency(a1 - a2, fs, (20.0, 300.0))
    floor_m = math.sqrt(2.0) * rec.noise["acceleration_m_per_s2"] / (2 * math.pi * f) ** 2
    offline = synchronised_twin(t, None, None, fs, rec.params, f, accel1=a1, accel2=a2)
    results = {}
    for name, params in (("right", rec.params),
                         ("default", NipParameters.default().with_values(speed_mpm=rec.params.speed_mps * 60.0))):
        live = LiveInnovation(fs, accelerations=True)
        live.set_parameters(params)
        with pytest.raises(ValueError, match="add_pair"):
            live.add_block(t[:10], a1[:10] - a2[:10])
        for ti, u, v in zip(t.tolist(), a1.tolist(), a2.tolist()):
            live.add_pair(ti, u, v)
        results[name] = live
    right, wrong = results["right"], results["default"]
    # the first restart one revolution, 0.1 s and the band's lowest edge (20 Hz: 0.61 s) in,
    # then one per delay while the record reaches the edge at the nip frequency past it
    assert right.revolutions >= int((t[-1] - t[0] - rec.params.delay_s - 0.1 - 0.62 - 0.25) / rec.params.delay_s)
    assert right.innovation_ratio <= 1.5 and not right.model_mismatch, (right.innovation_ratio, offline.innovation_ratio)
    assert right.innovation_ratio == pytest.approx(offline.innovation_ratio, rel=0.1)
    assert right.floor_rms == pytest.approx(floor_m, rel=0.1)
    assert wrong.model_mismatch and wrong.innovation_ratio > 10, wrong.innovation_ratio
    assert "from the bearing accelerations" in diagnostic_text(right)
    print(f"\naccelerometers live: {right.innovation_ratio:.3f}x (offline {offline.innovation_ratio:.3f}x), "
          f"{right.revolutions} revolutions; default twin {wrong.innovation_ratio:.3g}x")
