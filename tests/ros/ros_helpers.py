"""Helpers for tests with real ROS 2 processes (rclpy over Fast DDS); fixtures in conftest.py.

Nodes are started as their own processes the way `ros2 run nip_twin EXE` resolves them
(``get_package_prefix('nip_twin')/lib/nip_twin/EXE``); the test process talks to them with
an independent rclpy node. `./dev test` isolates runs (LOCALHOST discovery, own domain id).
"""
from __future__ import annotations

import itertools
import os
import time

import rclpy
try:  # rclpy's C++ events executor: far less CPU per message than the Python executors,
    # so the probe keeps up with 1 kHz streams on a loaded 2-core machine
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:  # pragma: no cover - older rclpy
    from rclpy.executors import SingleThreadedExecutor as _Executor

from nip_twin.nodes._process import NodeProcess as _NodeProcess, executable  # noqa: E402,F401

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_counter = itertools.count()


def unique_namespace(tag: str = "t") -> str:
    return f"/{tag}{os.getpid()}_{next(_counter)}"


class NodeProcess(_NodeProcess):
    """A node started as its own process with ``--ros-args *ros_args``; output goes to
    ``log_dir/name.log`` (shown on failure)."""

    def __init__(self, exe: str, ros_args: list[str], log_dir: str, name: str):
        super().__init__(exe, ["--ros-args", *ros_args], os.path.join(log_dir, f"{name}.log"), cwd=REPO_ROOT)


class Probe:
    """An independent rclpy node in the test process, spun on demand."""

    def __init__(self, name: str):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = _Executor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate, timeout: float, what: str = "condition") -> None:
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, client, request, timeout: float = 10.0):
        self.spin_until(lambda: client.service_is_ready(), timeout, f"service {client.srv_name}")
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f"response of {client.srv_name}")
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def set_parameters(probe: "Probe", node_fqn: str, **values):
    """Set parameters on the node ``node_fqn`` (e.g. ``/ns/simulator``) through its
    set_parameters service; the type follows the Python type (float: double, int:
    integer, str: string). Returns the per-parameter results."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = probe.node.create_client(SetParameters, f"{node_fqn}/set_parameters")
    req = SetParameters.Request(parameters=[Parameter(n, value=v).to_parameter_msg() for n, v in values.items()])
    return probe.call(client, req).results
