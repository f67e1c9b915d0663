"""Shared pytest set-up for nip_twin.

Run the suite with `./dev test` (sets up .venv, builds with colcon, sources install/ and
isolates DDS: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a per-run ROS_DOMAIN_ID).
Tests under tests/ros skip themselves when rclpy is not importable.

Tiers (docs/RELIABILITY.md, "Test tiers and budget"; `./dev test --quick | --slow | --all`):

* ``slow``: minutes each (the 10-minute soak, many seeds, long sweeps): the slow tier only,
  never CI's default tier. Marked in the test files.
* ``heavy``: in the default tier (CI) but not in the quick one: the tests listed in
  tests/heavy.txt (over 5 s in a default-tier run, from its ``--durations=0``; made by
  tests/list_heavy.py), marked here so that the quick tier's selection lives in one place.
"""
import os
import sys

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Import nip_twin from this source tree (not a stale copy in install/), whatever the cwd.
if REPO_ROOT not in sys.path:
    sys.path.insert(0, REPO_ROOT)


#: Heavy whatever tests/heavy.txt says (so that a test added since the list was made is not
#: in the quick tier by accident): a test using the jitcdde plant (its compile and
#: integration, tens of seconds, are paid by the first user of the session fixture), and the
#: two-host tests (network namespaces, a 5 s link outage).
HEAVY_FIXTURES = frozenset({"foreign_record", "foreign_jitcdde_module"})
HEAVY_FILES = frozenset({"tests/ros/test_two_hosts.py"})


def _heavy_ids() -> frozenset:
    """The node ids in tests/heavy.txt (tests/list_heavy.py makes it from a run's durations)."""
    path = os.path.join(REPO_ROOT, "tests", "heavy.txt")
    with open(path) as f:
        return frozenset(ln.strip() for ln in f if ln.strip() and not ln.startswith("#"))


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long-running test (minutes): only in the slow tier "
                                       "(./dev test --slow); the default tier and CI skip it")
    config.addinivalue_line("markers", "heavy: in the default tier (CI) but not in the quick tier "
                                       "(./dev test --quick); set from tests/heavy.txt")


def pytest_collection_modifyitems(config, items):
    import pytest

    heavy = _heavy_ids()
    for item in items:
        if (item.nodeid in heavy or item.nodeid.split("[")[0] in heavy
                or HEAVY_FIXTURES.intersection(getattr(item, "fixturenames", ()))
                or item.nodeid.split("::")[0] in HEAVY_FILES):
            item.add_marker(pytest.mark.heavy)
