"""The human form of `nip-twin` outputs (nip_twin/cli/output.py; issue 23 item 11): SI keys
shown in the user's units, 4 significant digits; JSON stays SI with NaN as null."""

from __future__ import annotations

import json
import math

import pytest

from nip_twin.cli.orbits import _in_user_units
from nip_twin.cli.output import dumps, human, number


@pytest.mark.parametrize("key,value,shown", [
    ("speed_mps", 8.0, ("speed", "480 m/min")),
    ("thickness_m", 0.000722489, ("thickness", "0.7225 mm")),
    ("cycle_amplitude_x1_m", 1.1388713e-4, ("cycle amplitude x1", "113.9 µm")),
    ("stable_cycle_amplitude_force_N", 86548.3, ("stable cycle amplitude force", "86.55 kN")),
    ("angular_frequency_rad_per_s", 2 * math.pi * 82.91, ("frequency", "82.91 Hz")),
    ("growth_rate_per_s", -1.321627854485375, ("growth rate", "-1.322 1/s")),
    ("cycle_contact_loss_fraction", 0.0166015625, ("cycle contact loss", "1.66 %")),
    ("force_per_x1_N_per_m", 678436879.3, ("force per x1", "678.4 N/µm")),
    ("stable", True, ("stable", "yes")),
    ("nearest_stable_speed_mps", float("nan"), ("nearest stable speed", "n/a m/min")),
])
def test_si_key_in_the_users_units(key, value, shown):
    assert human(key, value) == shown


def test_empty_text_is_left_out_and_numbers_have_four_digits():
    assert human("cycle_extrapolation", "") is None
    assert number(0.00011388713177915537) == "0.0001139" and number(2.0000000000000004) == "2"


def test_json_stays_si_without_nan():
    text = dumps({"speed_mps": 8.0, "nearest_stable_speed_mps": float("nan"), "windows": [[1.0, float("inf")]]})
    assert json.loads(text) == {"speed_mps": 8.0, "nearest_stable_speed_mps": None, "windows": [[1.0, None]]}
    assert "NaN" not in text and "Infinity" not in text


def test_continuation_stop_reason_in_user_units():
    assert _in_user_units("left the range at speed = 9.94456") == "left the range at speed = 596.67 m/min"
    assert _in_user_units("reached a Hopf point (zero amplitude) near thickness = 0.000722489") == \
        "reached a Hopf point (zero amplitude) near thickness = 0.72249 mm"
    assert _in_user_units("50 points") == "50 points"
