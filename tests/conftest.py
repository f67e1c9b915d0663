"""Shared pytest set-up for nip_twin.

Run the suite with `./dev test` (sets up .venv, builds with colcon, sources install/ and
isolates DDS: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a per-run ROS_DOMAIN_ID).
Tests under tests/ros skip themselves when rclpy is not importable.

Tiers (docs/RELIABILITY.md, "Test tiers and budget"; `./dev test --quick | --slow | --all`):

* ``slow``: minutes each (the 10-minute soak, many seeds, long sweeps): the slow tier only,
  never CI's default tier. Marked in the test files.
* ``heavy``: in the default tier (CI) but not in the quick one: the tests listed in
  :data:`HEAVY` (their time measured in a default-tier run, `--durations`), marked here so
  that the quick tier's selection lives in one place.
"""
import os
import sys

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Import nip_twin from this source tree (not a stale copy in install/), whatever the cwd.
if REPO_ROOT not in sys.path:
    sys.path.insert(0, REPO_ROOT)

#: node-id prefix -> why it is left out of the quick tier (seconds: a default-tier run on the
#: shared 2-core machine, see docs/RELIABILITY.md). Every package keeps tests in the quick
#: tier: what is listed here has a cheaper sibling there.
HEAVY = {
    "tests/ros/test_soak.py": "45 s of streaming (the quick tier streams in test_simulator_node)",
    "tests/ros/test_plant_live.py": "monitors fed by replays at reduced rate",
    "tests/fit/test_coverage.py": "30 seeds fitted (test_fit keeps single fits)",
    "tests/analysis/test_lobes_general.py::test_chart_against_spectral": "one spectral solve per grid point",
}


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long-running test (minutes): only in the slow tier "
                                       "(./dev test --slow); the default tier and CI skip it")
    config.addinivalue_line("markers", "heavy: in the default tier (CI) but not in the quick tier "
                                       "(./dev test --quick); set from HEAVY in tests/conftest.py")


def pytest_collection_modifyitems(config, items):
    import pytest

    for item in items:
        if item.nodeid.startswith(tuple(HEAVY)):
            item.add_marker(pytest.mark.heavy)
