"""Fixtures for tests with real ROS 2 processes (helpers in ros_helpers.py).

Everything here needs rclpy; without it (plain `pytest` outside ./dev) the tests in this
folder skip themselves through pytest.importorskip and these fixtures are never used.
"""
from __future__ import annotations

import pytest


@pytest.fixture
def launch(tmp_path):
    """launch(exe, *ros_args, name=...) -> NodeProcess; all are stopped (SIGINT) at teardown."""
    from ros_helpers import NodeProcess

    started = []

    def _launch(exe: str, *ros_args: str, name: str | None = None):
        p = NodeProcess(exe, list(ros_args), str(tmp_path), name or f"{exe}{len(started)}")
        started.append(p)
        return p

    yield _launch
    for p in started:
        p.stop()


@pytest.fixture
def probe(request):
    """An independent rclpy node (own context) in the test process."""
    from ros_helpers import Probe

    p = Probe("probe_" + "".join(c if c.isalnum() else "_" for c in request.node.name)[:40])
    yield p
    p.close()
