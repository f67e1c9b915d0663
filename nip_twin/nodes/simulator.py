"""Real-time simulator node: the nip twin integrated and published as a plant would be.

``ros2 run nip_twin simulator [--ros-args --params-file config/nip.yaml]``

A thin adapter over :class:`nip_twin.integrator.NipIntegrator` and
:class:`nip_twin.params.NipParameters` (no physics here). Topics are relative, so the node
works in a namespace (``-r __ns:=/nip3``) and several nips run side by side on one domain:

============================  =====================================  ==========================
topic                         type                                   QoS
============================  =====================================  ==========================
``state``                     ``nip_twin_msgs/NipState``             reliable, keep last 1000
``contact_force``             ``geometry_msgs/WrenchStamped``        reliable, keep last 1000
                              (``force.x`` = contact force [N])
``state_batch`` (optional)    ``nip_twin_msgs/NipStateBatch``        reliable, keep last 100
``operating_point``           ``nip_twin_msgs/OperatingPoint``       reliable, transient local
``/diagnostics``              ``diagnostic_msgs/DiagnosticArray``    timing: rate, overruns
``/clock`` (clock mode)       ``rosgraph_msgs/Clock``                one per sample
============================  =====================================  ==========================

Service ``kick`` (``nip_twin_msgs/srv/Kick``): mode ``step`` adds a displacement jump
(dx1, dx2 [m]) to the current state, mode ``impulse`` a velocity jump (dv1, dv2 [m/s]).

Start. Samples published before DDS has matched a subscriber reach no one; with
``wait_for_subscribers:=N`` the schedule (t0, sample 0) starts only once N subscribers match
``state`` (or after ``wait_timeout_s``, with a warning), so e.g. a recorder started first
records from sample 0.

Timing. Samples are computed ahead in blocks of ``block_duration_s`` (one integrator call
per block) and published one by one when due: sample k (k = 0, 1, ...) is due at wall time
t0 + k / (fs · real_time_factor), computed from t0 each time, so the schedule does not drift
over long runs. A sample published more than one sample interval (1 / (fs · real_time_factor)
of wall time; 1/fs of ROS time with use_sim_time) after it was due counts as an overrun; late samples are still published (never dropped), in order. Stamps are exact:
stamp_k = T0 + k / fs on the node clock (T0 = node clock at start). Parameter changes and
kicks apply to the integrator at once, i.e. from the end of the block already computed
(at most ``block_duration_s`` later in the published samples).

Clock modes:

* default: paced by the wall clock, stamped on the node clock (system time);
* ``use_sim_time:=true``: paced by the node's ROS clock (someone else publishes /clock):
  sample k is published once the clock reaches T0 + k / fs;
* ``publish_clock:=true``: the simulator is the time source: it publishes /clock = the
  simulation time (starting at 0) before each sample, stamps with it, and runs at
  ``real_time_factor`` × real time (0: as fast as possible). Other nodes use
  ``use_sim_time:=true``. /clock is a global topic: one clock source per domain.

Default sample rate 1 kHz: the chatter (nip-mode) frequency at the default parameters is
about 82 Hz, so 1 kHz gives about 12 samples per vibration period (amplitude and frequency
estimators need well above Nyquist), and with the default 0.1 ms integration step it is
every 10th step.
"""

from __future__ import annotations

import array
import bisect
import math
import sys
import threading
import time

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from nip_twin.integrator import NipIntegrator
from nip_twin.nodes._descriptors import CheckedNode, declare_node_parameters, nip_parameter_descriptor
from nip_twin.nodes._parameters import simulator_parameters
from nip_twin.nodes._startup import LoopThread, create_node, wait_for_subscribers
from nip_twin.params import SPECS, NipParameters, ParameterError
from nip_twin_msgs.msg import NipState, NipStateBatch, OperatingPoint
from nip_twin_msgs.srv import Kick

__all__ = ["SimulatorNode", "main", "NODE_PARAMETERS"]

_NIP_NAMES = {s.name for s in SPECS}

#: Node parameters besides the nip parameters (the table: nip_twin.nodes._parameters).
NODE_PARAMETERS = simulator_parameters()


#: Upper edges [s] of the lateness histogram (constant memory; gives the percentiles reported).
LATENESS_EDGES_S = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1, 2e-1, 5e-1, 1.0)


def lateness_percentile(counts, q: float) -> float:
    """Upper bin edge [s] below which a fraction ``q`` of the samples' lateness lies
    (inf if in the overflow bin, NaN without samples)."""
    n = sum(counts)
    if n == 0:
        return math.nan
    need, acc = q * n, 0
    for edge, c in zip(LATENESS_EDGES_S + (math.inf,), counts):
        acc += c
        if acc >= need:
            return edge
    return math.inf


def _time_msg(ns: int) -> TimeMsg:
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimulatorNode(LoopThread, CheckedNode):
    """Integrates the nip model and publishes it in real time (see the module docstring)."""

    def __init__(self, node_name: str = "simulator", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        defaults = NipParameters.default().to_mapping()
        for spec in SPECS:
            # The integrator keeps one revolution of history: the circumference is fixed for a run.
            self.declare_parameter(spec.name, defaults[spec.name], nip_parameter_descriptor(
                spec, read_only=spec.name == "cover_circumference_m"))
        declare_node_parameters(self, NODE_PARAMETERS)
        self.refuse_unknown_overrides()

        values = {spec.name: self.get_parameter(spec.name).value for spec in SPECS}
        self._params = NipParameters.from_mapping(values)   # raises ParameterError naming value/range
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        self._fs = float(g("sample_rate_Hz"))
        self._dt = float(g("integration_step_s"))
        self._block_s = float(g("block_duration_s"))
        self._rtf = float(g("real_time_factor"))
        self._publish_clock = bool(g("publish_clock"))
        self._publish_samples = bool(g("publish_samples"))
        self._publish_batch = bool(g("publish_batch"))
        self._frame_id = str(g("frame_id"))
        self._report_period = float(g("report_period_s"))
        self._sim_time = bool(g("use_sim_time"))
        self._wait_subs = int(g("wait_for_subscribers"))
        self._wait_timeout = float(g("wait_timeout_s"))

        steps = 1.0 / (self._fs * self._dt)
        self._record_every = int(round(steps))
        if self._record_every < 1 or abs(steps - self._record_every) > 1e-6 * steps:
            raise ParameterError(
                f"parameter 'sample_rate_Hz' = {self._fs:g} is not allowed with integration_step_s = "
                f"{self._dt:g} s: 1/sample_rate_Hz must be a whole number of steps "
                f"(e.g. {1.0 / self._dt:g}/n Hz: {1.0 / self._dt:g}, {0.5 / self._dt:g}, "
                f"{0.1 / self._dt:g} Hz)")
        if self._rtf == 0.0 and not self._publish_clock:
            raise ParameterError("parameter 'real_time_factor' = 0 (as fast as possible) needs "
                                 "publish_clock:=true: without a clock, stamps would not be real time")
        if self._sim_time and self._publish_clock:
            raise ParameterError("use_sim_time:=true and publish_clock:=true together would make the "
                                 "simulator wait for its own clock: choose one")
        self._block_samples = max(1, int(round(self._block_s * self._fs)))

        self._lock = threading.Lock()
        self._integ = NipIntegrator(self._params, dt_s=self._dt,
                                    initial=(float(g("initial_x1_m")), 0.0, 0.0, 0.0),
                                    record_every=self._record_every)

        # writer history: a reliable reader that falls further behind than this (a stalled
        # process on a loaded machine) loses samples; 1 s at 1 kHz, as the replay's
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        blocks = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.state_pub = self.create_publisher(NipState, "state", deep)
        self.force_pub = self.create_publisher(WrenchStamped, "contact_force", deep)
        self.batch_pub = self.create_publisher(NipStateBatch, "state_batch", blocks) if self._publish_batch else None
        self.op_pub = self.create_publisher(OperatingPoint, "operating_point", latched)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if self._publish_clock else None
        self.create_service(Kick, "kick", self._on_kick)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        # Timing statistics (written by the sample thread, read for reports).
        self.samples_published = 0
        self.overruns = 0
        self.max_lateness_s = 0.0
        self.failed = False
        self._init_loop("nip_twin_simulator")
        self._t0_ns = 0
        self._wall_t0 = self._wall_last = 0.0
        self._publish_operating_point()
        self.get_logger().info(
            f"simulating {self._params.speed_mps * 60:g} m/min, thickness {self._params.thickness_m * 1e3:g} mm, "
            f"N0 {self._params.static_force_N:g} N, tau {self._params.delay_s * 1e3:.3f} ms; publishing at "
            f"{self._fs:g} Hz (every {self._record_every} steps of {self._dt:g} s), "
            f"real_time_factor {self._rtf:g}, clock: "
            f"{'publishes /clock' if self._publish_clock else ('use_sim_time' if self._sim_time else 'wall')}")

    @property
    def params(self) -> NipParameters:
        return self._params

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        changes = {p.name: p.value for p in parameters if p.name in _NIP_NAMES}
        if not changes:
            return SetParametersResult(successful=True)
        with self._lock:
            try:
                new = self._params.with_values(**changes)
                self._integ.set_parameters(new)
            except (ParameterError, ValueError) as exc:
                self.get_logger().warning(f"rejected parameter change {changes}: {exc}")
                return SetParametersResult(successful=False, reason=str(exc))
            self._params = new
            applied_at = self._integ.time_s
        self.get_logger().info(f"parameters {changes} applied at t = {applied_at:.4f} s (simulation)")
        self._publish_operating_point()
        return SetParametersResult(successful=True)

    def _publish_operating_point(self) -> None:
        p = self._params
        msg = OperatingPoint()
        msg.header.stamp = self._now_msg()
        msg.header.frame_id = self._frame_id
        msg.speed = p.speed_mps
        msg.speed_mpm = p.speed_mps * 60.0
        msg.thickness = p.thickness_m
        msg.thickness_mm = p.thickness_m * 1e3
        msg.nominal_force = p.static_force_N
        msg.nominal_penetration = p.penetration_m
        msg.delay = p.delay_s
        msg.held = p.hold
        self.op_pub.publish(msg)

    def _now_msg(self) -> TimeMsg:
        if self._publish_clock:
            return _time_msg(int(round(self._integ.time_s * 1e9)))
        return self.get_clock().now().to_msg()

    # ------------------------------------------------------------------ kick service
    def _on_kick(self, request: Kick.Request, response: Kick.Response) -> Kick.Response:
        mode = request.mode.strip().lower()
        vals = {"dx1": request.dx1, "dx2": request.dx2, "dv1": request.dv1, "dv2": request.dv2}
        bad = [f"{k}={v!r}" for k, v in vals.items() if not math.isfinite(v)]
        if mode not in ("step", "impulse"):
            response.success = False
            response.message = (f"mode {request.mode!r} is not allowed: must be 'step' (displacement jump "
                                f"dx1, dx2 [m]) or 'impulse' (velocity jump dv1, dv2 [m/s])")
        elif bad:
            response.success = False
            response.message = f"kick values must be finite, got {', '.join(bad)}"
        elif mode == "step" and (request.dv1 or request.dv2):
            response.success = False
            response.message = (f"mode 'step' takes dx1, dx2 [m] only; got dv1={request.dv1!r}, "
                                f"dv2={request.dv2!r} (use mode 'impulse' for velocities)")
        elif mode == "impulse" and (request.dx1 or request.dx2):
            response.success = False
            response.message = (f"mode 'impulse' takes dv1, dv2 [m/s] only; got dx1={request.dx1!r}, "
                                f"dx2={request.dx2!r} (use mode 'step' for displacements)")
        else:
            with self._lock:
                self._integ.kick(dx1_m=request.dx1, dx2_m=request.dx2,
                                 dv1_mps=request.dv1, dv2_mps=request.dv2)
                at = self._integ.time_s
            response.success = True
            what = (f"dx1={request.dx1:g} m, dx2={request.dx2:g} m" if mode == "step"
                    else f"dv1={request.dv1:g} m/s, dv2={request.dv2:g} m/s")
            response.message = f"{mode} {what} applied at t = {at:.6f} s (simulation time)"
            self.get_logger().info(response.message)
        if not response.success:
            self.get_logger().warning(f"kick refused: {response.message}")
        return response

    # ------------------------------------------------------------------ sample loop
    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # pragma: no cover - reported, then the process ends
            if self._stop.is_set() or not self.context.ok():
                return
            self.get_logger().fatal(f"sample loop failed: {type(exc).__name__}: {exc}")
            self.failed = True
            self._stop.set()
            rclpy.try_shutdown(context=self.context)

    def _wait_clock_start(self) -> int:
        """T0 [ns] on the node clock; with use_sim_time, wait until /clock has started."""
        if self._publish_clock:
            return 0
        clock = self.get_clock()
        if self._sim_time:
            if clock.now().nanoseconds == 0:
                self.get_logger().info("use_sim_time: waiting for /clock")
            while not self._stop.is_set() and clock.now().nanoseconds == 0:
                time.sleep(0.01)
        return clock.now().nanoseconds

    def _warm_up(self) -> None:
        """Run the compiled kernels once on a scratch integrator, so that just-in-time
        compilation (numba; cached after the first run) happens before the schedule starts."""
        scratch = NipIntegrator(self._params, dt_s=self._dt, record_every=self._record_every)
        scratch.current_sample()
        scratch.kick(dx1_m=1e-9)
        scratch.advance_steps(2 * self._record_every)

    def _loop(self) -> None:
        t_warm = time.monotonic()
        self._warm_up()
        self.get_logger().debug(f"warm-up took {time.monotonic() - t_warm:.2f} s")
        wait_for_subscribers({"state": self.state_pub}, self._wait_subs, self._wait_timeout, self._stop,
                             self.get_logger())
        if self._stop.is_set():
            return
        period = 1.0 / self._fs
        wall_scale = 0.0 if self._rtf == 0.0 else 1.0 / (self._fs * self._rtf)  # wall s per sample
        # overrun: published later than one sample interval (in the pacing clock) after due
        late_limit = period if self._sim_time else (wall_scale if wall_scale > 0 else math.inf)
        self._t0_ns = t0_ns = self._wait_clock_start()
        self._wall_t0 = wall_t0 = time.monotonic()
        clock = self.get_clock()
        state = NipState()
        state.header.frame_id = self._frame_id
        wrench = WrenchStamped()
        wrench.header.frame_id = self._frame_id
        clock_msg = Clock()

        with self._lock:
            first = self._integ.current_sample()
        k = 0
        report_due = wall_t0 + self._report_period
        win_start, win_samples, win_over, win_max = wall_t0, 0, 0, 0.0
        hist = [0] * (len(LATENESS_EDGES_S) + 1)
        self.lateness_histogram = total_hist = [0] * (len(LATENESS_EDGES_S) + 1)
        pending = [first]
        while not self._stop.is_set():
            if not pending:
                with self._lock:
                    pending = [self._integ.advance_steps(self._block_samples * self._record_every)]
            block = pending.pop()
            cols = (block.x1.tolist(), block.x2.tolist(), block.v1.tolist(), block.v2.tolist(),
                    block.delta.tolist(), block.half_width.tolist(), block.force.tolist(),
                    block.contact_lost.tolist())
            if self.batch_pub is not None and len(block):
                self._publish_block(block, t0_ns + int(round(k * 1e9 / self._fs)), period)
            for x1, x2, v1, v2, pen, hw, f, lost in zip(*cols):
                stamp_ns = t0_ns + int(round(k * 1e9 / self._fs))
                # wait until sample k is due
                if self._sim_time:
                    if clock.now().nanoseconds < stamp_ns:
                        clock.sleep_until(Time(nanoseconds=stamp_ns, clock_type=clock.clock_type),
                                          context=self.context)
                        if self._stop.is_set():
                            return
                    lateness = (clock.now().nanoseconds - stamp_ns) * 1e-9
                else:
                    due = wall_t0 + k * wall_scale
                    delay = due - time.monotonic()
                    if delay > 0 and self._stop.wait(delay):
                        return
                    lateness = time.monotonic() - due
                if lateness > late_limit:
                    self.overruns += 1
                    win_over += 1
                b = bisect.bisect_left(LATENESS_EDGES_S, lateness)
                hist[b] += 1
                total_hist[b] += 1
                if lateness > win_max:
                    win_max = lateness
                    if lateness > self.max_lateness_s:
                        self.max_lateness_s = lateness
                stamp = _time_msg(stamp_ns)
                if self.clock_pub is not None:
                    clock_msg.clock = stamp
                    self.clock_pub.publish(clock_msg)
                if self._publish_samples:
                    state.header.stamp = stamp
                    state.x1, state.x2, state.v1, state.v2 = x1, x2, v1, v2
                    state.penetration, state.contact_half_width, state.contact_force = pen, hw, f
                    state.contact_lost = lost
                    self.state_pub.publish(state)
                    wrench.header.stamp = stamp
                    wrench.wrench.force.x = f
                    self.force_pub.publish(wrench)
                k += 1
                self.samples_published = k
                self._wall_last = time.monotonic()
                win_samples += 1
            now = time.monotonic()
            if now >= report_due:
                self._report(now - win_start, win_samples, win_over, win_max, k, hist)
                win_start, win_samples, win_over, win_max = now, 0, 0, 0.0
                hist = [0] * (len(LATENESS_EDGES_S) + 1)
                report_due = now + self._report_period

    def _publish_block(self, block, stamp_ns: int, period: float) -> None:
        msg = NipStateBatch()
        msg.header.stamp = _time_msg(stamp_ns)
        msg.header.frame_id = self._frame_id
        msg.sample_period = period
        for field, arr in (("x1", block.x1), ("x2", block.x2), ("v1", block.v1), ("v2", block.v2),
                           ("penetration", block.delta), ("contact_half_width", block.half_width),
                           ("contact_force", block.force)):
            a = array.array("d")
            a.frombytes(arr.astype(float).tobytes())
            setattr(msg, field, a)
        msg.contact_lost = block.contact_lost.tolist()
        self.batch_pub.publish(msg)

    def _report(self, window_s: float, n: int, over: int, max_late: float, total: int, hist) -> None:
        rate = n / window_s if window_s > 0 else 0.0
        target = self._fs * self._rtf if self._rtf else float("nan")
        p50, p99 = lateness_percentile(hist, 0.5), lateness_percentile(hist, 0.99)
        text = (f"timing: {rate:.1f} Hz achieved (target {target:g} Hz) over {window_s:.1f} s; "
                f"overruns {over} in window, {self.overruns} total; lateness p50 <= {p50 * 1e3:g} ms, "
                f"p99 <= {p99 * 1e3:g} ms, max {max_late * 1e3:.2f} ms; {total} samples")
        self.get_logger().info(text)
        st = DiagnosticStatus()
        st.level = DiagnosticStatus.OK if over == 0 else DiagnosticStatus.WARN
        st.name = f"{self.get_fully_qualified_name()}: timing"
        st.hardware_id = self._frame_id
        st.message = "real time held" if over == 0 else f"{over} overruns in the last {window_s:.1f} s"
        st.values = [KeyValue(key=k, value=v) for k, v in (
            ("achieved_rate_Hz", f"{rate:.3f}"), ("target_rate_Hz", f"{target:g}"),
            ("window_s", f"{window_s:.6f}"), ("samples_window", str(n)),
            ("overruns_window", str(over)), ("overruns_total", str(self.overruns)),
            ("max_lateness_ms_window", f"{max_late * 1e3:.3f}"),
            ("lateness_p50_ms_window", f"<= {p50 * 1e3:g}"), ("lateness_p99_ms_window", f"<= {p99 * 1e3:g}"),
            ("samples_total", str(total)),
            ("simulation_time_s", f"{total / self._fs:.3f}"))]
        arr = DiagnosticArray()
        arr.header.stamp = self._now_msg()
        arr.status = [st]
        self.diag_pub.publish(arr)

    def final_report(self) -> str:
        """Totals since the schedule started (t0): samples, achieved rate, overruns."""
        n = self.samples_published
        span = self._wall_last - self._wall_t0 if n > 1 else 0.0
        rate = (n - 1) / span if span > 0 else float("nan")
        late = 100.0 * self.overruns / n if n else 0.0
        hist = getattr(self, "lateness_histogram", [])
        p50, p99 = lateness_percentile(hist, 0.5), lateness_percentile(hist, 0.99)
        return (f"published {n} samples in {span:.2f} s of schedule: {rate:.2f} Hz achieved "
                f"(target {self._fs * self._rtf:g} Hz); overruns {self.overruns} ({late:.2f} %); "
                f"lateness p50 <= {p50 * 1e3:g} ms, p99 <= {p99 * 1e3:g} ms, "
                f"max {self.max_lateness_s * 1e3:.2f} ms")


def main(args=None) -> int:
    rclpy.init(args=args)
    node = create_node("simulator", SimulatorNode)
    if node is None:
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    node.start()
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.stop()
        print(f"simulator: {node.final_report()}", file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failed else 0


if __name__ == "__main__":
    sys.exit(main())
