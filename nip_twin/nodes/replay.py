"""Live replay node: publishes a recording's messages on their topics with the recorded timing.

``ros2 run nip_twin replay --ros-args -p bag:=bags/unstable_480mpm_1mm [-p rate:=2.0] [-p loop:=true]``

Parameters (read-only):

=========================  =====================================================================
``bag``                    recording to play (bag directory, unfinished bag or ``.mcap`` file)
``rate``                   playback speed factor (2.0: twice as fast; default 1.0)
``loop``                   start over at the end (default false)
``publish_clock``          publish ``/clock`` with the recorded time of each message (default false;
                           listeners then run with ``use_sim_time:=true``)
``topics``                 topics to play (default: all in the recording)
``remap_namespace``        replace the recording's namespace prefix, e.g. ``/live`` makes
                           ``/nip1/state`` go out as ``/live/state`` (default: as recorded)
``wait_for_subscribers``   wait (up to ``wait_timeout_s``) until this many subscribers match each
                           played topic (and ``/clock``) before starting (default 0: at once)
``wait_timeout_s``         default 10 s
``start_delay_s``          pause after the publishers are created (discovery; default 0.5 s)
=========================  =====================================================================

Allowed: ``rate`` [0.001, 1000], ``wait_for_subscribers`` [0, 1000], ``wait_timeout_s`` and
``start_delay_s`` [0, 3600] s, ``remap_namespace`` empty or absolute (``NODE_PARAMETERS``; the
descriptors carry them). A bad value, or a name the node does not declare, ends the node at
start with exit status 2 and a message naming the parameter, the value and what is allowed.

The stored CDR bytes are published as they are (``publish(bytes)``: no decode/encode). Message
k goes out at wall time ``T0 + (log_time_k - log_time_0) / rate`` (computed from T0 each time:
no drift; late messages are sent at once, never dropped, in order). Each publisher uses the
reliability/durability the recording's publisher offered (so ``operating_point`` is latched
again). Exits 0 at the end (unless ``loop``), printing the count of messages sent.
"""

from __future__ import annotations

import sys
import threading
import time

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.exceptions import InvalidNamespaceException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.validate_namespace import validate_namespace
from rosgraph_msgs.msg import Clock

from nip_twin.bags import BagError, BagReader
from nip_twin.nodes._descriptors import CheckedNode, declare_node_parameters
from nip_twin.nodes._inputs import msg_class
from nip_twin.nodes._parameters import replay_parameters
from nip_twin.nodes._startup import LoopThread, create_node, wait_for_subscribers
from nip_twin.params import ParameterError

__all__ = ["ReplayNode", "main", "NODE_PARAMETERS"]

#: Read-only parameters (the table: nip_twin.nodes._parameters).
NODE_PARAMETERS = replay_parameters()


def _qos(offered: list) -> QoSProfile:
    latched = bool(offered) and all(o.get("durability") == "transient_local" for o in offered)
    best_effort = bool(offered) and all(o.get("reliability") == "best_effort" for o in offered)
    # DDS does not propagate history/depth (recorded as 0): a deep queue for streams, so a
    # reliable subscriber that lags a little loses nothing; 1 for latched topics
    depth = 1 if latched else 1000
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class ReplayNode(LoopThread, CheckedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("replay", **kwargs)
        declare_node_parameters(self, NODE_PARAMETERS)
        self.refuse_unknown_overrides()
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        bag = str(g("bag"))
        if not bag:
            raise ParameterError("parameter 'bag' is required: the recording to play")
        ns = str(g("remap_namespace")).rstrip("/")
        if ns:
            try:
                validate_namespace(ns)
            except InvalidNamespaceException as exc:
                raise ParameterError(f"parameter 'remap_namespace' = {g('remap_namespace')!r} is not "
                                     f"an absolute namespace such as /live: {exc}") from exc
        self.rate = float(g("rate"))
        self.loop = bool(g("loop"))
        self.wait_subs = int(g("wait_for_subscribers"))
        self.wait_timeout = float(g("wait_timeout_s"))
        self.start_delay = float(g("start_delay_s"))
        reader = BagReader(bag)
        chans = reader.scan()
        for p in dict.fromkeys(reader.problems):
            self.get_logger().warning(p)
        wanted = [t for t in g("topics") if t]
        missing = [t for t in wanted if t not in chans]
        if missing:
            raise BagError(bag, f"has no topic(s) {missing} (topics: {sorted(chans)})")
        play = wanted or sorted(chans)
        self.pubs = {}
        self.out_names = {}
        for name in play:
            ch = chans[name]
            cls = msg_class(ch.msgtype)
            if cls is None:
                self.get_logger().error(f"topic {name}: type {ch.msgtype!r} is not installed here; not played")
                continue
            out = name
            if ns:
                out = ns + "/" + name.rsplit("/", 1)[-1] if name.count("/") >= 2 else ns + name
            self.out_names[name] = out
            self.pubs[name] = self.create_publisher(cls, out, _qos(ch.offered_qos))
        if not self.pubs:
            raise BagError(bag, "nothing to play: no topic with an installed message type")
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if bool(g("publish_clock")) else None
        # the whole recording in memory (raw bytes): bounded by the reader's limits
        self.messages = [(m.log_time_ns, m.topic, m.data) for m in reader.iter_messages(self.pubs.keys())]
        self.messages.sort(key=lambda m: m[0])
        self.sent = 0
        self.failed = False            # the publishing loop ended in an error (exit status 1)
        self.finished = threading.Event()
        self._init_loop("nip_twin_replay")
        span = (self.messages[-1][0] - self.messages[0][0]) * 1e-9 if self.messages else 0.0
        self.get_logger().info(f"playing {len(self.messages)} messages of {bag} ({span:.3f} s) on "
                               f"{sorted(self.out_names.values())} at rate {self.rate:g}"
                               f"{', looping' if self.loop else ''}"
                               f"{', publishing /clock' if self.clock_pub else ''}")

    def _wait_for_subscribers(self) -> None:
        pubs = {self.out_names[k]: p for k, p in self.pubs.items()}
        if self.clock_pub is not None:
            pubs["/clock"] = self.clock_pub
        wait_for_subscribers(pubs, self.wait_subs, self.wait_timeout, self._stop, self.get_logger())

    def _run(self) -> None:
        try:
            if self._stop.wait(self.start_delay):
                return
            self._wait_for_subscribers()
            clock_msg = Clock()
            while not self._stop.is_set():
                if not self.messages:
                    break
                t_first = self.messages[0][0]
                w0 = time.monotonic()
                last_clock = -1
                for t_ns, topic, data in self.messages:
                    due = w0 + (t_ns - t_first) * 1e-9 / self.rate
                    delay = due - time.monotonic()
                    if delay > 0 and self._stop.wait(delay):
                        return
                    if self.clock_pub is not None and t_ns > last_clock:
                        clock_msg.clock = TimeMsg(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
                        self.clock_pub.publish(clock_msg)
                        last_clock = t_ns
                    self.pubs[topic].publish(data)
                    self.sent += 1
                if not self.loop:
                    break
        except Exception as exc:  # reported, then the process ends with status 1
            if not self._stop.is_set():
                self.failed = True
                self.get_logger().fatal(f"replay failed: {type(exc).__name__}: {exc}")
        finally:
            self.finished.set()


def main(args=None) -> int:
    rclpy.init(args=args)
    node = create_node("replay", ReplayNode)
    if node is None:
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    node.start()
    try:
        while rclpy.ok(context=node.context) and not node.finished.is_set():
            executor.spin_once(timeout_sec=0.1)
        # reliable publishers: wait until every subscriber has acknowledged everything sent
        # (an exiting process drops what the middleware has not delivered yet)
        from rclpy.duration import Duration

        for pub in list(node.pubs.values()) + ([node.clock_pub] if node.clock_pub else []):
            if rclpy.ok(context=node.context) and not pub.wait_for_all_acked(Duration(seconds=10.0)):
                node.get_logger().warning(f"{pub.topic_name}: not all messages acknowledged "
                                          "within 10 s")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.stop()
        print(f"replay: sent {node.sent} messages" + (" (failed)" if node.failed else ""),
              file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failed else 0


if __name__ == "__main__":
    sys.exit(main())
