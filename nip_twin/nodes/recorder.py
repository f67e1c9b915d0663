"""Recorder node: nip topics to a rosbag2 (MCAP) bag, from raw subscriptions.

``ros2 run nip_twin recorder --ros-args -r __ns:=/nip1 -p bag:=runs/today``

Parameters (read-only after start):

======================  ==========================================================================
``bag``                 bag directory to create (default ``nip_twin_<UTC time>``); must not exist
``topics``              topics to record, relative names resolve in the node's namespace
                        (default: ``state, contact_force, operating_point, state_batch, vibration_status``,
                        each recorded once a publisher appears)
``flush_interval_s``    at most this much data is lost if the process is killed (default 1.0 s)
``fsync``               fsync at each flush (default true)
``split_size_bytes``    start a new bag part (``BAG_1``, ``BAG_2``, ...) at this size (0: never)
``split_duration_s``    start a new bag part after this span of receive time (0: never)
``compression``         MCAP chunk compression, ``none`` (default) or ``zstd``
``discovery_period_s``  how often the graph is polled for the recorded topics (default 0.2 s)
======================  ==========================================================================

Allowed: ``flush_interval_s`` [0.01, 3600] s, ``discovery_period_s`` [0.01, 60] s,
``split_size_bytes`` [0, 2^63 − 1], ``split_duration_s`` [0, 1e7] s (``NODE_PARAMETERS``; the
descriptors carry them). A bad value, or a name the node does not declare, ends the node at
start with exit status 2 and a message naming the parameter, the value and what is allowed.

Messages are stored as the CDR bytes the middleware delivers (``raw=True``: no decode,
no encode) with the receive time on the node clock (``use_sim_time`` respected) as log
time; each topic's subscription takes the reliability/durability its publisher offers
(transient-local publishers such as ``operating_point`` deliver their last message), and
the offered QoS is written to the bag. Message definitions: rosbags' Jazzy store for standard
types, the installed ``.msg`` files (ament index) for ``nip_twin_msgs``; a topic whose type
cannot be resolved is reported and skipped.

SIGINT / SIGTERM: the bag is closed (MCAP summary, metadata.yaml) and the counts are printed;
exit status 0. SIGKILL: see docs/bags.md (at most ``flush_interval_s`` lost; the bag reads as
is and ``nip-twin bag recover BAG`` completes it). Write errors (e.g. disk full)
are logged naming the bag and the error, the recorder stops and exits with status 1 after
closing what it can (everything flushed before stays readable).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from datetime import datetime, timezone

import rclpy
import rclpy.signals
from rclpy.exceptions import NameValidationException
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from nip_twin.bags import BagWriter, msgdef_for
from nip_twin.nodes._descriptors import CheckedNode, declare_node_parameters
from nip_twin.nodes._inputs import msg_class
from nip_twin.nodes._parameters import RECORDER_CHOICES, recorder_parameters
from nip_twin.nodes._startup import create_node
from nip_twin.params import ParameterError

try:
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:  # pragma: no cover
    from rclpy.executors import SingleThreadedExecutor as _Executor

__all__ = ["RecorderNode", "main", "NODE_PARAMETERS"]

#: Read-only parameters (the table: nip_twin.nodes._parameters); the default bag name is
#: made at start (nip_twin_<UTC time>).
NODE_PARAMETERS = recorder_parameters()
_CHOICES = RECORDER_CHOICES

_INF_NS = 9223372036854775807

#: nip topics (relative names) whose types are known: (type, latched)
KNOWN_TOPICS = {
    "state": ("nip_twin_msgs/msg/NipState", False),
    "contact_force": ("geometry_msgs/msg/WrenchStamped", False),
    "operating_point": ("nip_twin_msgs/msg/OperatingPoint", True),
    "state_batch": ("nip_twin_msgs/msg/NipStateBatch", False),
    "vibration_status": ("nip_twin_msgs/msg/VibrationStatus", False),
}


def _find_msg_file(msgtype: str):
    """``share/<pkg>/msg/<Type>.msg`` from the ament index, or None."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    pkg, _, name = msgtype.partition("/msg/")
    try:
        path = os.path.join(get_package_share_directory(pkg), "msg", name + ".msg")
    except (PackageNotFoundError, ValueError):
        return None
    return path if os.path.isfile(path) else None


def _duration(d) -> tuple[int, int]:
    ns = d.nanoseconds
    if ns >= _INF_NS or ns < 0 or ns >= 2**63 - 1:
        return (9223372036, 854775807)
    return (ns // 1_000_000_000, ns % 1_000_000_000)


def _qos_dict(q) -> dict:
    return {"history": "keep_last" if q.history != HistoryPolicy.KEEP_ALL else "keep_all",
            "depth": int(q.depth),
            "reliability": {ReliabilityPolicy.RELIABLE: "reliable",
                            ReliabilityPolicy.BEST_EFFORT: "best_effort"}.get(q.reliability, "reliable"),
            "durability": {DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
                           DurabilityPolicy.VOLATILE: "volatile"}.get(q.durability, "volatile"),
            "deadline": _duration(q.deadline), "lifespan": _duration(q.lifespan),
            "liveliness": "automatic",
            "liveliness_lease_duration": _duration(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": False}


class RecorderNode(CheckedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        declare_node_parameters(self, {**NODE_PARAMETERS, "bag": (f"nip_twin_{stamp}", NODE_PARAMETERS["bag"][1],
                                                                 None)}, _CHOICES)
        self.refuse_unknown_overrides()
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        flush, disc = float(g("flush_interval_s")), float(g("discovery_period_s"))
        split_b, split_s = int(g("split_size_bytes")), float(g("split_duration_s"))
        comp = str(g("compression"))
        topics = [str(t) for t in g("topics") if str(t).strip()]
        if not topics:
            raise ParameterError(f"parameter 'topics' = {list(g('topics'))!r} names no topic: nothing to record")
        if not str(g("bag")).strip():
            raise ParameterError("parameter 'bag' = '' names no directory: give the bag directory to create")
        try:
            self.wanted = {self.resolve_topic_name(t): t for t in topics}
        except NameValidationException as exc:
            raise ParameterError(f"parameter 'topics' = {topics!r} holds an invalid topic name: {exc}") from exc
        self.writer = BagWriter(g("bag"), split_bytes=split_b, split_duration_s=split_s,
                                fsync=bool(g("fsync")), compress=comp == "zstd")
        self.failed = False
        self._subs = {}
        self._skipped = set()
        self._pending = {}
        self.received = 0
        self._clock = self.get_clock()
        self.create_timer(flush, self._flush)
        self.create_timer(disc, self._discover)
        # the nip topics' types are known: subscribe now, so that a recorder started before
        # the simulator misses none of its first samples (no wait for discovery)
        for full, rel in self.wanted.items():
            known = KNOWN_TOPICS.get(rel.rsplit("/", 1)[-1]) if not rel.startswith("/") else None
            if known is not None:
                self._subscribe(full, known[0], known[1], offered=None)
        self._discover()
        self.get_logger().info(f"recording {sorted(self.wanted)} into {self.writer.path} "
                               f"(flush every {flush:g} s)")

    # ------------------------------------------------------------------ discovery
    def _discover(self) -> None:
        if self.failed:
            return
        for name, types in self.get_topic_names_and_types():
            if name not in self.wanted or name in self._subs or name in self._skipped:
                continue
            if len(types) != 1:
                self.get_logger().error(f"topic {name} has {len(types)} types {types}: not recorded")
                self._skipped.add(name)
                continue
            msgtype = types[0]
            pubs = self.get_publishers_info_by_topic(name)
            if not pubs:
                continue
            try:
                msgdef, rihs01 = msgdef_for(msgtype, _find_msg_file)
                cls = msg_class(msgtype)
                if cls is None:
                    raise ImportError(f"the message type {msgtype} is not installed here")
            except (KeyError, ImportError, AttributeError, OSError) as exc:
                self.get_logger().error(f"topic {name} ({msgtype}) not recorded: {exc}")
                self._skipped.add(name)
                continue
            offered = [_qos_dict(p.qos_profile) for p in pubs]
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
            self._subscribe(name, msgtype, latched, offered, reliable, msgdef, rihs01, cls)

    def _subscribe(self, name, msgtype, latched, offered, reliable=True, msgdef=None, rihs01=None,
                   cls=None) -> None:
        if cls is None:
            cls = msg_class(msgtype)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                         reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        self._pending[name] = (msgtype, msgdef, rihs01, offered)
        if offered is not None:
            self._register(name)
        self._subs[name] = self.create_subscription(cls, name, self._callback_for(name), qos, raw=True)
        self.get_logger().info(f"recording {name} ({msgtype}, {qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()})")

    def _register(self, name: str) -> None:
        """Add the topic to the bag (definition, hash, offered QoS of its publishers)."""
        msgtype, msgdef, rihs01, offered = self._pending.pop(name)
        if msgdef is None:
            msgdef, rihs01 = msgdef_for(msgtype, _find_msg_file)
        if offered is None:
            offered = [_qos_dict(p.qos_profile) for p in self.get_publishers_info_by_topic(name)]
        self.writer.add_topic(name, msgtype, msgdef, rihs01, offered)

    def _callback_for(self, name: str):
        write = self.writer.write
        clock = self._clock

        def cb(data: bytes) -> None:
            if self.failed:
                return
            try:
                if name in self._pending:
                    self._register(name)
                write(name, clock.now().nanoseconds, data)
                self.received += 1
            except Exception as exc:
                self._fail(f"writing {name} to {self.writer.path} failed: {type(exc).__name__}: {exc}")
        return cb

    def _flush(self) -> None:
        if self.failed:
            return
        try:
            self.writer.flush()
        except Exception as exc:
            self._fail(f"flushing {self.writer.path} failed: {type(exc).__name__}: {exc}")

    def _fail(self, text: str) -> None:
        self.failed = True
        self.get_logger().fatal(text + " -- recording stopped; what was flushed before stays readable")
        rclpy.try_shutdown(context=self.context)

    def close(self) -> str:
        try:
            self.writer.close()
        except Exception as exc:
            self.failed = True
            return f"closing {self.writer.path} failed: {type(exc).__name__}: {exc}"
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.writer.counts.items())) or "nothing"
        return f"closed {', '.join(map(str, self.writer.parts))}: {counts}"


def main(args=None) -> int:
    # Own SIGINT/SIGTERM handling: the first signal stops recording *after* draining what the
    # middleware has already delivered to the subscriptions (rclpy's handler would shut the
    # context down at once and those messages would be lost).
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"sig": None}

    def on_signal(signum, _frame):
        stop["sig"] = signum
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = create_node("recorder", RecorderNode)
    if node is None:
        return 2
    executor = _Executor()
    executor.add_node(node)
    try:
        # spin_once in a loop: the events executor's spin() does not return on shutdown
        while rclpy.ok(context=node.context) and stop["sig"] is None and not node.failed:
            executor.spin_once(timeout_sec=0.1)
        # drain: keep taking until nothing arrives for 0.3 s (at most 10 s)
        end = time.monotonic() + 10.0
        quiet_since, last = time.monotonic(), node.received
        while rclpy.ok(context=node.context) and not node.failed and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if node.received != last:
                quiet_since, last = time.monotonic(), node.received
            elif time.monotonic() - quiet_since > 0.3:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        text = node.close()
        print(f"recorder: {text}", file=sys.stderr, flush=True)
        try:
            executor.shutdown()
        except Exception:
            pass
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failed else 0


if __name__ == "__main__":
    sys.exit(main())
