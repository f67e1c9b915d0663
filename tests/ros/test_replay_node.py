"""The replay node's publishing loop: an error in it is reported and ends the process with
status 1 (it used to exit 0, as if the whole bag had been played)."""

from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (./dev test)")

from pathlib import Path  # noqa: E402

from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from nip_twin.nodes.replay import ReplayNode  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[2] / "bags" / "stable_490mpm_1mm"


class _BrokenPublisher:
    topic_name = "/broken"

    def publish(self, data):
        raise RuntimeError("the middleware refused the message")


def test_a_failing_publishing_loop_is_a_failure():
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = ReplayNode(context=ctx, parameter_overrides=[
            Parameter("bag", value=str(SAMPLE)), Parameter("start_delay_s", value=0.0)])
        try:
            assert node.messages and not node.failed
            node.pubs = {name: _BrokenPublisher() for name in node.pubs}
            node._run()                       # the loop, on this thread
            assert node.failed and node.finished.is_set() and node.sent == 0
        finally:
            node.stop()
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
