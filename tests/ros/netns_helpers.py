"""Two "hosts" on one machine for the ROS tests: two network namespaces joined by a veth pair.

:class:`TwoHosts` makes the namespaces and the link with the test's own addresses (a /30 of
its own, 10.213.77.0/30, set only inside the namespaces it creates; nothing outside them is
touched and no traffic leaves them) and removes them again. Names carry the test process's
pid and a counter, so concurrent runs do not collide (each pair is its own isolated network,
so the same /30 in two pairs does not clash either).

Discovery is configured as on a plant network (see :meth:`TwoHosts.plant_env`): ROS 2's
default automatic discovery over the link, ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (Fast
DDS's SPDP multicast to 239.255.0.1 on every interface; ``lo`` up and a multicast route on
the veth, as a plant host has on its plant interface), no static peers, and the UDPv4
transport only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``): the two namespaces share /dev/shm
and the machine, and Fast DDS's shared-memory transport is for participants on one host;
two real hosts have only the network. (Static peers, ``ROS_STATIC_PEERS`` = the other
host's address, are the choice where a plant network blocks multicast; not exercised here.)

Run as a script, the module is the small monitor-side reader of the monitor's output::

    python netns_helpers.py listen TOPIC OUT.jsonl

(one JSON line per ``nip_twin_msgs/VibrationStatus``, with the wall time of arrival).
"""
from __future__ import annotations

import itertools
import json
import os
import shutil
import subprocess
import sys
import time

from nip_twin.nodes._process import NodeProcess   # no ROS import (the skip check needs none)

ADDRESSES = ("10.213.77.1", "10.213.77.2")
_counter = itertools.count()


def netns_unavailable_reason() -> str | None:
    """Why network namespaces cannot be made here (None: they can)."""
    if sys.platform != "linux":
        return f"network namespaces are Linux only (platform {sys.platform})"
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is not installed"
    if os.geteuid() != 0:
        return f"making network namespaces needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN); euid is {os.geteuid()}"
    probe = f"ntprobe{os.getpid()}"
    res = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if res.returncode != 0:
        return f"`ip netns add` failed: {res.stderr.strip() or res.returncode}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _ip(*args: str) -> str:
    res = subprocess.run(["ip", *args], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {res.stderr.strip()}")
    return res.stdout


class TwoHosts:
    """Namespaces ``ns[0]`` (host A) and ``ns[1]`` (host B), veth ends ``veth[0]`` in A and
    ``veth[1]`` in B with ``ADDRESSES[0]`` and ``ADDRESSES[1]``; ``lo`` up in both and a
    multicast route (224.0.0.0/4) on each veth end, as a plant host has on its plant
    interface. Use as a context manager: the namespaces (and with them the veth pair) are
    deleted on exit, also after a failure."""

    def __init__(self, tag: str = "nt"):
        uid = f"{os.getpid() % 100000}x{next(_counter)}"
        self.ns = (f"{tag}A{uid}", f"{tag}B{uid}")
        self.veth = (f"va{uid}", f"vb{uid}")          # IFNAMSIZ: at most 15 characters
        self.addresses = ADDRESSES

    def __enter__(self) -> "TwoHosts":
        try:
            for ns in self.ns:
                _ip("netns", "add", ns)
            _ip("link", "add", self.veth[0], "netns", self.ns[0], "type", "veth",
                "peer", "name", self.veth[1], "netns", self.ns[1])
            for ns, dev, addr in zip(self.ns, self.veth, self.addresses):
                _ip("-n", ns, "addr", "add", f"{addr}/30", "dev", dev)
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "link", "set", dev, "up")
                self._multicast_route(ns, dev)
        except Exception:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @staticmethod
    def _multicast_route(ns: str, dev: str) -> None:
        # `replace`: idempotent; an interface set down loses its routes and a plant host's
        # network configuration puts them back when the link returns (see link_up)
        _ip("-n", ns, "route", "replace", "224.0.0.0/4", "dev", dev)

    def close(self) -> None:
        for ns in self.ns:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)

    def exists(self) -> list[str]:
        """The namespaces of this pair that exist (for the teardown check)."""
        listed = _ip("netns", "list")
        return [ns for ns in self.ns if any(ln.split()[0] == ns for ln in listed.splitlines() if ln.strip())]

    def link_down(self, host: int = 0) -> None:
        """``ip link set VETH down`` on host ``host``'s end (the peer sees NO-CARRIER)."""
        _ip("-n", self.ns[host], "link", "set", self.veth[host], "down")

    def link_up(self, host: int = 0) -> None:
        _ip("-n", self.ns[host], "link", "set", self.veth[host], "up")
        self._multicast_route(self.ns[host], self.veth[host])

    def plant_env(self, host: int, base: dict | None = None) -> dict:
        """The environment of a process on host ``host``: ``base`` (default: this process's,
        i.e. ./dev's) with discovery as a plant configures it (module docstring)."""
        env = dict(os.environ if base is None else base)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"     # not ./dev test's LOCALHOST
        env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
        for name in ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
            env.pop(name, None)
        return env


class HostProcess(NodeProcess):
    """``argv`` run on host ``host`` of ``hosts`` (``ip netns exec NS argv``, which execs:
    the pid is the program's own, so signals reach it) with that host's environment; output
    to ``log_path``. ``alive``, ``output``, ``lines``, ``stop``: as NodeProcess."""

    def __init__(self, hosts: TwoHosts, host: int, argv: list[str], log_path: str, cwd: str | None = None):
        # not NodeProcess.__init__: the command is prefixed and the environment is the host's
        self.name = os.path.basename(argv[0]) if argv[0] != sys.executable else os.path.basename(argv[1])
        self.log_path = str(log_path)
        self.cmd = ["ip", "netns", "exec", hosts.ns[host], *argv]
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, cwd=cwd, env=hosts.plant_env(host))


def read_jsonl(path) -> list[dict]:
    """The complete lines written so far (a line being written is left for the next read)."""
    try:
        with open(path) as f:
            text = f.read()
    except FileNotFoundError:
        return []
    return [json.loads(ln) for ln in text.split("\n")[:-1] if ln.strip()]


# ---------------------------------------------------------------- monitor-side listener
_FIELDS = ("regime", "level", "message", "measured_amplitude", "measured_frequency", "amplitude_valid",
           "frequency_valid", "chatter_frequency", "predicted_stable", "prediction_state",
           "samples_accepted", "input_resets", "samples_missing", "input_age", "last_sample_time")


def _listen(topic: str, out_path: str) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from nip_twin_msgs.msg import VibrationStatus

    rclpy.init()
    node = rclpy.create_node(f"status_listener_{os.getpid()}")
    out = open(out_path, "a", buffering=1)

    def on_status(msg):
        row = {k: getattr(msg, k) for k in _FIELDS}
        row["wall_time"] = time.time()
        out.write(json.dumps(row) + "\n")

    node.create_subscription(VibrationStatus, topic, on_status, 100)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        out.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "listen":
        sys.exit(_listen(sys.argv[2], sys.argv[3]))
    print(f"usage: {sys.argv[0]} listen TOPIC OUT.jsonl", file=sys.stderr)
    sys.exit(2)
