"""Shared pytest set-up for nip_twin.

Run the suite with `./dev test` (sets up .venv, builds with colcon, sources install/ and
isolates DDS: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a per-run ROS_DOMAIN_ID).
Tests under tests/ros skip themselves when rclpy is not importable.
"""
import os
import sys

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Import nip_twin from this source tree (not a stale copy in install/), whatever the cwd.
if REPO_ROOT not in sys.path:
    sys.path.insert(0, REPO_ROOT)


def pytest_configure(config):
    # Long-running tests (the 10-minute soak, tests/ros/test_soak.py). They run by default
    # (CI included); `./dev test -m "not slow"` skips them for quick runs.
    config.addinivalue_line("markers", "slow: long-running test (minutes); deselect with -m \"not slow\"")
