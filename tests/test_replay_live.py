"""The synchronised twin's innovation on a stream (nip_twin/replay/live.py, the monitor
node's hook), on the foreign growing record of tests/test_plant_replay.py (jitcdde, a rig far
from the defaults, 0.2 µm noise; session-cached): from x1 − x2 alone, in 10 ms blocks, as the
monitor receives it. Bounds as the offline replay's (docs/bags.md): at the rig's parameters
the innovation ≤ 1.5× the sensor noise of x1 − x2 (measured 1.01×), at the default ones a
model mismatch (measured 462× the floor); a gap in the stamps restarts the buffer."""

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
