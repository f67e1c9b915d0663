"""Monitor node: online vibration estimation of a measured signal against the twin's prediction.

``ros2 run nip_twin monitor [--ros-args -p input:=state -p signal:=x1_minus_x2 ...]``

A thin adapter over :mod:`nip_twin.monitor` (estimators, prediction cache, regimes, levels).
Topics are relative (use ``-r __ns:=/nip3`` beside a simulator in the same namespace):

=====================  ==========================================  ===============================
topic                  type                                        used when
=====================  ==========================================  ===============================
``state``              ``nip_twin_msgs/NipState``                  ``input:=state`` (x1 or x1 − x2)
``displacement``       ``geometry_msgs/PointStamped``              ``input:=displacement``:
                       (``point.x`` = displacement [m])            ``signal`` says which (x1, x1 − x2)
``contact_force``      ``geometry_msgs/WrenchStamped``             ``input:=force``
                       (``wrench.force.x`` = contact force [N])
``state_batch``        ``nip_twin_msgs/NipStateBatch`` (blocks)    ``input:=state_batch``
``input_topic``        any type (from the ROS graph), the field    ``input:=generic``
                       ``signal_field`` (a number or an array)
``operating_point``    ``nip_twin_msgs/OperatingPoint`` (latched)  ``operating_point_source:=topic``
``vibration_status``   ``nip_twin_msgs/VibrationStatus`` (out)     at ``status_rate_Hz``
``/diagnostics``       ``diagnostic_msgs/DiagnosticArray`` (out)   at ``status_rate_Hz``
=====================  ==========================================  ===============================

(``input_topic`` overrides the input topic name; :mod:`nip_twin.signals` reads each message:
field, unit, stamp, contact-lost rule; :mod:`nip_twin.nodes._inputs` subscribes, pairs x1 and
x2 of two topics, turns arrays into blocks and checks every stream with
:mod:`nip_twin.signal_checks`, whose problems name topic and field in the status, on
/diagnostics and in one log line per change; docs/parameters.md, "Monitor node: plant
inputs".) Sample timestamps come from ``time_source`` (header.stamp, the receive time, or
auto); staleness is measured in wall time (a stopped /clock cannot hide a stopped input).
A velocity or acceleration ``signal_unit`` runs the estimator on that derivative and reports
the displacement amplitude (:class:`nip_twin.plant_inputs.DerivativeEstimator`).

The sample callback only updates the estimators (constant cost); the samples of consecutive
messages reach the estimator as one block (:mod:`nip_twin.nodes._feed`: its vectorised path,
not a Python loop per sample), flushed before every status, so the status is what a
message-by-message feed gives, to the last bit (``bench/bench_monitor_ingest.py``). The prediction for an
operating point is computed in a worker process and cached (``nip_twin.monitor.PredictionWorker``);
until it is ready the status says ``prediction_state: pending``. The status timer runs on the
steady clock.

Operating point: ``speed_topic`` / ``load_topic`` (any numeric field, with
``operating_point_source:=parameters``) replace the speed / load of the node's parameters
as they arrive; otherwise from the ``operating_point`` topic (speed, thickness, hold, load or
penetration; the other nip parameters are this node's own parameters; when the message's
delay, or the nominal force or penetration it does not hold, differs from what this node's
parameters give there — its sender runs on another parameter file — the node warns once per
change, and the status and diagnostics say so at level WARN or above) or, with
``operating_point_source:=parameters``, from the node's nip parameters (the names of
``NipParameters`` SPECS; changeable at run time; a bad value is rejected with the library's
message and the previous one is kept).

On shutdown (SIGINT, or after ``duration_s`` of input; then it first waits up to 60 s for a
prediction still pending) the node prints one summary line,
``monitor: nip '...' at ... : regime ...; ... measured amplitude X m vs predicted Y m ...``.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from nip_twin.estimators import EstimatorConfig
from nip_twin.nodes._descriptors import CheckedNode, declare_node_parameters, nip_parameter_descriptor
from nip_twin.nodes._inputs import PlantInput, ScalarInput, input_config as _input_config
from nip_twin.nodes._parameters import (MONITOR_CHOICES, MONITOR_OPEN_LOW, check_monitor_rates,
                                        input_queue_depth, monitor_parameters, threshold_open_low,
                                        threshold_table)
from nip_twin.nodes._startup import create_node
from nip_twin.monitor import (Level, PredictionWorker, Thresholds, VibrationMonitor,
                              format_summary, operating_point_mismatch)
from nip_twin.params import SPECS, NipParameters, ParameterError
from nip_twin.plant_inputs import CONVERSION_TEXT, DerivativeEstimator
from nip_twin import web_marks
from nip_twin.replay.live import attach as attach_innovation, diagnostic_text as innovation_text
from nip_twin.replay.live import status_fields as innovation_status, unavailable as innovation_unavailable
from nip_twin_msgs.msg import NipState, NipStateBatch, OperatingPoint, VibrationStatus

__all__ = ["MonitorNode", "main", "NODE_PARAMETERS", "THRESHOLD_PARAMETERS"]

_NIP_NAMES = {s.name for s in SPECS}
#: input kind -> message class (topic and fields: nip_twin.signals.STANDARD_INPUTS)
_MSG_CLASSES = {"state": NipState, "displacement": PointStamped, "force": WrenchStamped}
_KNOWN_CLASSES = dict(_MSG_CLASSES, state_batch=NipStateBatch)   # input generic: from the graph

#: Read-only node parameters (the tables: nip_twin.nodes._parameters).
NODE_PARAMETERS = monitor_parameters()
#: Run-time changeable thresholds (nip_twin.monitor.Thresholds fields) -> default.
THRESHOLD_PARAMETERS = {name: default for name, (default, _, _) in threshold_table().items()}

_NAN = float("nan")


class MonitorNode(CheckedNode):
    """See the module docstring."""

    def __init__(self, node_name: str = "monitor", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        defaults = NipParameters.default().to_mapping()
        for spec in SPECS:
            self.declare_parameter(spec.name, defaults[spec.name], nip_parameter_descriptor(spec))
        declare_node_parameters(self, NODE_PARAMETERS, MONITOR_CHOICES, open_low=MONITOR_OPEN_LOW)
        declare_node_parameters(self, threshold_table(), read_only=False, open_low=threshold_open_low())
        self.refuse_unknown_overrides()

        g = lambda n: self.get_parameter(n).value  # noqa: E731
        self._own = NipParameters.from_mapping({s.name: g(s.name) for s in SPECS})
        check_monitor_rates(float(g("sample_rate_Hz")), float(g("freq_min_Hz")), float(g("freq_max_Hz")))
        try:
            thresholds = Thresholds(**{n: float(g(n)) for n in THRESHOLD_PARAMETERS})
            est_cfg = EstimatorConfig(sample_rate_Hz=float(g("sample_rate_Hz")),
                                      freq_min_Hz=float(g("freq_min_Hz")), freq_max_Hz=float(g("freq_max_Hz")))
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc

        self._name = str(g("nip_name"))
        self._input = str(g("input"))
        self._signal = "force" if self._input == "force" else str(g("signal"))
        self._op_source = str(g("operating_point_source"))
        self._duration = float(g("duration_s"))
        self._log_period = float(g("log_period_s"))
        self._plant_cfg = _input_config(g, self._input, self._signal)
        self._op_msg = None          # the last operating point received (topic source)
        self._op_mismatch = ""       # how it disagrees with this node's parameters ("": it does not)
        self._op_tol = float(g("operating_point_tolerance"))
        self._measured = {}          # speed_mps / nominal_force_N from speed_topic / load_topic

        self.worker = PredictionWorker(str(g("prediction_worker")), on_ready=self._on_prediction)
        self.core = VibrationMonitor(self._signal, est_cfg.sample_rate_Hz, thresholds,
                                     estimator_config=est_cfg, worker=self.worker)
        n = self._plant_cfg.derivative
        self._conversion = CONVERSION_TEXT.get(n, "")
        if n:   # a velocity or accelerometer signal: the status reports the displacement amplitude
            self.core.estimator = DerivativeEstimator(est_cfg, n)
        # the innovation gets every message as it arrives, the core's estimator blocks (PlantInput's feed)
        self._innovation_why = innovation_unavailable(self._signal, n, bool(self._plant_cfg.x2_topic))
        self.innovation = None if self._innovation_why else attach_innovation(
            self.core, self._signal, est_cfg.sample_rate_Hz, samples=False, accelerations=n == 2)
        self.done = False
        self.failed = False
        self.bad_operating_points = 0
        self._first_t = _NAN
        self._last_status = None
        self._problems_said = set()

        depth = input_queue_depth(int(g("queue_depth")), est_cfg.sample_rate_Hz)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.plant = PlantInput(self, self.core, self._plant_cfg, depth, thresholds.rate_tolerance,
                                lambda: None if self.core.params is None else self.core.params.penetration_m,
                                known_class=_KNOWN_CLASSES.get(self._input), also=self.innovation)
        self._scalars = []
        for what, attr in (("speed", "speed_mps"), ("load", "nominal_force_N")):
            if g(f"{what}_topic"):
                self._scalars.append(ScalarInput(
                    self, what, str(g(f"{what}_topic")), str(g(f"{what}_field")), str(g(f"{what}_unit")),
                    lambda v, attr=attr: self._on_measured(attr, v), nominal=lambda: self._own.static_force_N))
        if self._op_source == "topic":
            self.create_subscription(OperatingPoint, "operating_point", self._on_operating_point, latched)
        elif not self._scalars:
            self.core.set_operating_point(self._own)
        self._set_expected_force()
        self.status_pub = self.create_publisher(VibrationStatus, "vibration_status", 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._log_due = time.monotonic() + self._log_period
        self.create_timer(1.0 / float(g("status_rate_Hz")), self._on_timer, clock=self._steady)
        self.get_logger().info(
            f"monitoring {self._signal} from '{self._plant_cfg.name}' [{self._plant_cfg.unit}] ({self._input}) at "
            f"{est_cfg.sample_rate_Hz:g} Hz; operating point from "
            f"{'topic ' + self.resolve_topic_name('operating_point') if self._op_source == 'topic' else 'parameters'}; "
            f"status at {g('status_rate_Hz'):g} Hz; prediction worker: {self.worker.mode}")

    # ------------------------------------------------------------------ operating point
    def _on_operating_point(self, msg: OperatingPoint) -> None:
        self.plant.flush()    # the samples before it, then the change (as fed message by message)
        try:
            changes = {"speed_mps": msg.speed, "thickness_m": msg.thickness, "hold": msg.held}
            if msg.held == "load":
                changes["nominal_force_N"] = msg.nominal_force
            elif msg.held == "penetration":
                changes["nominal_penetration_m"] = msg.nominal_penetration
            params = self._own.replace(**changes)
        except (ParameterError, ValueError, TypeError) as exc:
            self.bad_operating_points += 1
            self.get_logger().warning(f"ignored operating point (speed {msg.speed!r} m/s, thickness "
                                      f"{msg.thickness!r} m, held {msg.held!r}): {exc}")
            return
        if params != self.core.params:
            self.get_logger().info(f"operating point {params.speed_mps * 60:g} m/min, "
                                   f"{params.thickness_m * 1e3:g} mm (hold {params.hold}): prediction requested")
            self.core.set_operating_point(params)
            self._set_expected_force()
        self._op_msg = msg
        self._check_operating_point()

    def _check_operating_point(self) -> None:
        """Warn (once per change) when the received operating point's derived values (delay,
        the nominal force or penetration not held) differ from what this node's parameters
        give there: its sender runs on other parameters, so the prediction may not be its nip's."""
        msg, p = self._op_msg, self.core.params
        if msg is None or p is None:
            return
        bad = operating_point_mismatch(p, msg.delay, msg.nominal_force, msg.nominal_penetration)
        text = ("operating point does not match this node's parameters (its sender runs on other "
                "parameters?): " + "; ".join(bad)) if bad else ""
        if text != self._op_mismatch:
            if text:
                self.get_logger().warning(text)
            else:
                self.get_logger().info("operating point matches this node's parameters again")
            self._op_mismatch = text

    def _on_measured(self, attr: str, value: float) -> None:
        """A speed [m/s] or load [N] from speed_topic / load_topic: a new operating point when it
        moved by more than operating_point_tolerance (relative) from the current one."""
        old = self._measured.get(attr)
        if old is not None and abs(value - old) <= self._op_tol * abs(old):
            return
        self._measured[attr] = value
        self._apply_measured()

    def _apply_measured(self) -> None:
        if len(self._measured) < len(self._scalars):   # every measured quantity needed first
            return
        self.plant.flush()
        changes = dict(self._measured)
        if "nominal_force_N" in changes:
            changes["hold"] = "load"
        try:
            params = self._own.replace(**changes)
            params.penetration_m   # noqa: B018 - the contact law at this load (may refuse)
        except (ParameterError, ValueError) as exc:
            self.bad_operating_points += 1
            self.get_logger().warning(f"ignored measured operating point {changes}: {exc}")
            return
        if params != self.core.params:
            self.get_logger().info(f"operating point from the plant: {params.speed_mps * 60:g} m/min, "
                                   f"load {params.static_force_N:g} N, {params.thickness_m * 1e3:g} mm: "
                                   "prediction requested")
            self.core.set_operating_point(params)
            self._set_expected_force()

    def _set_expected_force(self) -> None:
        p = self.core.params or self._own
        if self._signal == "force":
            self.plant.set_expected_force(p.static_force_N)

    def _on_prediction(self, params, pred, err) -> None:   # worker's thread
        if pred is not None:
            self.get_logger().info(
                f"prediction at {params.speed_mps * 60:g} m/min, {params.thickness_m * 1e3:g} mm: "
                f"{'stable' if pred.stable else 'UNSTABLE'}, Re λ {pred.growth_rate_per_s:+.4f} 1/s, "
                f"{pred.frequency_Hz:.3f} Hz, {pred.cycle_kind} cycle x1 {pred.cycle_amplitude_x1_m:.3e} m "
                f"({pred.compute_time_s:.2f} s)")
        else:
            self.get_logger().error(f"prediction failed at {params.speed_mps * 60:g} m/min: {err}")

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        nip = {p.name: p.value for p in parameters if p.name in _NIP_NAMES}
        thr = {p.name: p.value for p in parameters if p.name in THRESHOLD_PARAMETERS}
        try:
            new = self._own.with_values(**nip) if nip else self._own
            new_thr = self.core.thresholds
            if thr:
                vals = {k: (float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
                        for k, v in thr.items()}
                new_thr = Thresholds(**{**{n: getattr(new_thr, n) for n in THRESHOLD_PARAMETERS}, **vals})
        except (ParameterError, ValueError, TypeError) as exc:
            self.get_logger().warning(f"rejected parameter change {nip or thr}: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.plant.flush()
        self.core.thresholds = new_thr
        if nip:
            old_op = self.core.params
            self._own = new
            if self._op_source == "parameters" and self._scalars:
                self._apply_measured()       # the measured speed / load stay
            elif self._op_source == "parameters":
                self.core.set_operating_point(new)
            elif old_op is not None:   # keep the topic's operating point, new structure
                self.core.set_operating_point(new.replace(
                    speed_mps=old_op.speed_mps, thickness_m=old_op.thickness_m, hold=old_op.hold,
                    nominal_force_N=old_op.nominal_force_N, nominal_penetration_m=old_op.nominal_penetration_m))
                self._check_operating_point()
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ outputs
    def _on_timer(self) -> None:
        """The status timer. SIGINT may land anywhere in it: rclpy's handler shuts the context
        down and Python's raises KeyboardInterrupt in this callback (the EventsExecutor then
        printed ``[FATAL] Exception in 'timers' callback``; it arrives before rclpy's
        signal thread has shut the context down), or a publish meets the dead context
        (RCLError): the first ends the node's main loop (``done``), the second ends the
        callback quietly once the context is shut down (issue 22 item 5)."""
        if not self.context.ok():
            return
        try:
            self._report()
        except KeyboardInterrupt:
            self.done = True
        except Exception:  # noqa: BLE001 - see the docstring
            if self.context.ok():
                raise

    def _report(self) -> None:
        self.plant.flush()
        st = self.core.status()
        problems = self.input_problems()
        warn = [self._op_mismatch] if self._op_mismatch else []
        warn += problems
        if warn:
            st = dataclasses.replace(st, level=max(st.level, Level.WARN),
                                     message="; ".join(m for m in (st.message, *warn) if m))
        if self._conversion:
            st = dataclasses.replace(st, message=f"{st.message}; {self._conversion}")
        self._log_problem_changes(problems)
        self._last_status = st
        self.status_pub.publish(self._status_msg(st))
        self.diag_pub.publish(self._diagnostics(st))
        now = time.monotonic()
        if self._log_period > 0 and now >= self._log_due:
            self._log_due = now + self._log_period
            self.get_logger().info(f"{st.level_name}: {format_summary(st, self.core.params, self._name)}")
        e = st.estimate
        if math.isfinite(e.last_time) and not math.isfinite(self._first_t):
            self._first_t = e.last_time
        if (self._duration > 0 and math.isfinite(self._first_t)
                and e.last_time - self._first_t >= self._duration and not self.done):
            self.done = True

    def input_problems(self) -> list[str]:
        """The input's current problems (item 4 of issue 13), each naming topic and field."""
        out = self.plant.problems()
        out += [f"waiting for a publisher on {self.resolve_topic_name(t)}" for t in self.plant.waiting_for()]
        for sc in self._scalars:
            if sc.problem:
                out.append(f"{sc.what}: {sc.problem}")
            elif not math.isfinite(sc.value):
                out.append(f"{sc.what}: waiting for {sc.name} (no operating point before it)")
        return out

    def _log_problem_changes(self, problems) -> None:
        """One log line per input problem that appears, one when it clears."""
        now = set(problems)
        for text in sorted(now - self._problems_said):
            if not text.startswith("waiting for"):
                self.get_logger().warning(f"input: {text}")
        for text in sorted(self._problems_said - now):
            if not text.startswith("waiting for"):
                self.get_logger().info(f"input problem cleared: {text}")
        self._problems_said = now

    def _status_msg(self, st) -> VibrationStatus:
        e, p = st.estimate, st.prediction
        m = VibrationStatus()
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = self._name
        m.nip_name = self._name
        m.measured_amplitude = e.amplitude
        m.measured_frequency = e.frequency_Hz
        m.measured_growth_rate = e.growth_rate_per_s
        m.amplitude_valid, m.frequency_valid, m.growth_rate_valid = (
            e.amplitude_valid, e.frequency_valid, e.growth_rate_valid)
        m.signal, m.signal_unit = st.signal, st.signal_unit
        m.last_sample_time = e.last_time
        m.prediction_state = st.prediction_state + (f": {st.prediction_error}" if st.prediction_error else "")
        m.limit_cycle_amplitude = st.limit_cycle_amplitude
        m.amplitude_ratio = st.amplitude_ratio
        m.stability_margin = st.stability_margin_per_s
        m.growth_rate_error = st.growth_rate_error_per_s
        if p is not None:
            m.rightmost_root_real = p.growth_rate_per_s
            m.rightmost_root_imag = p.angular_frequency_rad_per_s
            m.critical_thickness = p.critical_thickness_m
            m.chatter_frequency = p.chatter_frequency_Hz
            m.predicted_stable = p.stable
            m.operating_speed, m.operating_thickness = p.speed_mps, p.thickness_m
            m.limit_cycle_kind = {"subcritical": VibrationStatus.CYCLE_SUBCRITICAL,
                                  "supercritical": VibrationStatus.CYCLE_SUPERCRITICAL}.get(
                                      p.cycle_kind, VibrationStatus.CYCLE_NONE)
            m.limit_cycle_amplitude_x1 = p.cycle_amplitude_x1_m
            m.limit_cycle_thickness = p.cycle_crossing_m
            m.limit_cycle_meaning = p.cycle_meaning
            m.limit_cycle_extrapolated = p.cycle_extrapolated
            m.nearest_stable_speed = p.nearest_stable_speed_mps
        else:
            for f in ("rightmost_root_real", "rightmost_root_imag", "critical_thickness", "chatter_frequency",
                      "operating_speed", "operating_thickness", "limit_cycle_amplitude_x1",
                      "limit_cycle_thickness", "nearest_stable_speed"):
                setattr(m, f, _NAN)
        m.input_age = st.input_age_s
        m.samples_accepted = e.samples_seen
        m.samples_nonfinite = e.samples_nonfinite
        m.samples_out_of_order = e.samples_out_of_order
        m.input_resets = e.resets + self.core.restarts
        m.samples_missing = e.samples_missing
        m.noise_floor, m.snr_db = e.noise_floor, e.snr_dB
        m.amplitude_se, m.frequency_se, m.growth_rate_se = e.amplitude_se, e.frequency_se_Hz, e.growth_rate_se_per_s
        m.contact_lost = st.contact_lost
        m.innovation_rms, m.innovation_ratio, m.model_mismatch = innovation_status(self.innovation)
        m.regime = st.regime
        m.level = st.level
        m.message = st.message
        for k, v in self._web_marks(e).status_fields().items():   # barring on the web (issue 24)
            setattr(m, k, v)
        return m

    def _web_marks(self, e):
        """Marks on the web at the monitor's operating point (nip_twin.web_marks)."""
        if self.core.params is None:
            return web_marks.unknown()
        return web_marks.for_params(self.core.params, e.frequency_Hz if e.frequency_valid else _NAN,
                                    e.frequency_se_Hz)

    def _diagnostics(self, st) -> DiagnosticArray:
        e, p = st.estimate, st.prediction
        d = DiagnosticStatus()
        d.level = bytes([st.level])
        d.name = f"{self.get_fully_qualified_name()}: vibration"
        d.hardware_id = self._name
        d.message = st.message
        fmt = lambda v, f=".6g": format(v, f) if isinstance(v, float) else str(v)  # noqa: E731
        kv = [("regime", st.regime_name), ("operating_point_mismatch", self._op_mismatch or "none"), ("signal", f"{st.signal} [{st.signal_unit}]"),
              ("measured_amplitude", fmt(e.amplitude)), ("amplitude_valid", str(e.amplitude_valid)),
              ("measured_frequency_Hz", fmt(e.frequency_Hz)),
              ("measured_growth_rate_per_s", fmt(e.growth_rate_per_s)),
              ("noise_floor", fmt(e.noise_floor)), ("snr_dB", fmt(e.snr_dB, ".3g")),
              ("amplitude_se", fmt(e.amplitude_se)), ("frequency_se_Hz", fmt(e.frequency_se_Hz)),
              ("growth_rate_se_per_s", fmt(e.growth_rate_se_per_s)),
              ("prediction", st.prediction_state + (f": {st.prediction_error}" if st.prediction_error else "")),
              ("predicted_stable", str(p.stable) if p else "n/a"),
              ("predicted_growth_rate_per_s", fmt(p.growth_rate_per_s) if p else "n/a"),
              ("predicted_frequency_Hz", fmt(p.frequency_Hz) if p else "n/a"),
              ("critical_thickness_m", fmt(p.critical_thickness_m) if p else "n/a"),
              ("limit_cycle", (p.cycle_kind + ": " + p.cycle_meaning) if p else "n/a"),
              ("limit_cycle_amplitude", fmt(st.limit_cycle_amplitude)),
              ("limit_cycle_extrapolated", str(p.cycle_extrapolated) if p else "n/a"),
              ("amplitude_ratio", fmt(st.amplitude_ratio)),
              ("stability_margin_per_s", fmt(st.stability_margin_per_s)),
              ("growth_rate_error_per_s", fmt(st.growth_rate_error_per_s)),
              ("nearest_stable_speed_mps", fmt(p.nearest_stable_speed_mps) if p else "n/a"),
              ("input_age_s", fmt(st.input_age_s, ".3f")),
              ("samples_accepted", str(e.samples_seen)), ("samples_nonfinite", str(e.samples_nonfinite)),
              ("samples_out_of_order", str(e.samples_out_of_order)), ("input_resets", str(e.resets + self.core.restarts)),
              ("samples_missing", str(e.samples_missing))]
        kv += [("input", f"{self._plant_cfg.name} [{self._plant_cfg.unit}] ({self._input})"),
               ("time_source", self.plant.time_text),
               ("input_problems", " | ".join(self._problems_said) or "none"),
               ("amplitude_conversion", self._conversion or "none (the signal is the displacement or force)"),
               ("innovation", innovation_text(self.innovation, self._innovation_why))]
        kv += self._web_marks(e).key_values()
        d.values = [KeyValue(key=k, value=v) for k, v in kv]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [d]
        return arr

    def summary(self) -> str:
        self.plant.flush()
        st = self.core.status()
        return format_summary(st, self.core.params, self._name)

    def close(self) -> None:
        self.core.close()


def _make_executor(kind: str):
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:  # pragma: no cover - older rclpy
            pass
    return SingleThreadedExecutor()


def main(args=None) -> int:
    # SIGINT/SIGTERM only ask the loop below to stop (within its 0.1 s spin): with rclpy's own
    # handlers Python raised KeyboardInterrupt inside whichever callback ran, and the
    # EventsExecutor printed "[FATAL] Exception in 'timers' callback" one stop in nine
    # (issue 22 item 5); the context is shut down below, after the summary.
    stop = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    node = create_node("monitor", MonitorNode)
    if node is None:
        return 2
    executor = _make_executor(node.get_parameter("executor").value)
    executor.add_node(node)
    rc = 0
    try:
        while rclpy.ok() and not node.done and not stop:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        # rclpy's EventsExecutor can raise a pybind11 conversion error from spin_once while
        # SIGINT shuts the context down; that is the shutdown, anything else is a failure.
        if rclpy.ok():
            print(f"monitor: executor failed: {exc}", file=sys.stderr)
            rc = 1
    finally:
        if stop:
            # as rclpy's own handler did: the context goes first, so the executor lets go of the
            # node before it is destroyed (destroying it under a live EventsExecutor once took
            # longer than the 5 s a stop waits)
            rclpy.try_shutdown()
        if node.done and node.worker.lookup()[1] == "pending":
            # duration_s reached before the first prediction (a loaded machine): the summary
            # is the point of a timed run, so wait for it (the estimates stay as measured)
            node.worker.wait(60.0)
        print(f"monitor: {node.summary()}", flush=True)
        for step in (node.close, node.destroy_node, rclpy.try_shutdown):
            try:
                step()
            except Exception as exc:  # noqa: BLE001 - report, finish the others, fail the exit code
                print(f"monitor: {getattr(step, '__name__', step)} failed at shutdown: "
                      f"{type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
                rc = 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
