"""The monitor node's plant inputs: any topic and field, its type from the ROS graph.

* :func:`msg_class` — a message class from its type name (``pkg/msg/Name``; also the replay's);
* :class:`TopicWaiter` — polls the graph until a topic has a publisher, then calls back once
  with its type's class and the QoS to match it (best effort if every publisher offers only that);
* :func:`input_config` → :class:`PlantConfig` — the input parameters checked together (the
  standard inputs, ``state_batch`` and ``generic``), errors naming the parameter;
* :class:`PlantInput` — subscribes and feeds a :class:`nip_twin.monitor.VibrationMonitor`:
  a scalar field per message (``add_sample``), an array field per message (a DAQ block,
  ``NipStateBatch``: ``add_block``, sample i at stamp + i·period), or x1 − x2 from two topics
  paired by stamp (:class:`nip_twin.plant_inputs.StampPairer`), through a
  :class:`nip_twin.nodes._feed.CoalescedFeed` (the samples of consecutive messages reach the
  estimator as one block: :meth:`PlantInput.flush` before reading the core); every stream is watched by
  :class:`nip_twin.signal_checks.StreamChecks`; a field that does not fit the first message
  is a problem naming topic and field and listing the message's numeric fields;
* :class:`ScalarInput` — a number from any topic and field (the speed, the load) in SI.

Time: ``header.stamp``, or the receive time (the node clock at the callback), or ``auto``
(the stamp where the message has a non-zero one); :attr:`PlantInput.time_text` says which.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from nip_twin.params import ParameterError
from nip_twin.signal_checks import StreamChecks, force_unit_problem, speed_unit_problem
from nip_twin.signals import (SIGNAL_UNITS, STANDARD_INPUTS, FieldPath, SignalError, SignalSelector, SignalSpec,
                              contact_lost, derivative_of, has_stamp, input_spec, stamp_ns, unit_scale)

__all__ = ["msg_class", "TopicWaiter", "PlantConfig", "input_config", "PlantInput", "ScalarInput", "BATCH_FIELDS"]

#: input:=state_batch: NipStateBatch's array fields per signal (field, minus), its flag and period.
BATCH_FIELDS = {"x1": ("x1", ""), "x1_minus_x2": ("x1", "x2"), "force": ("contact_force", "")}


def msg_class(msgtype: str):
    """The rclpy class of ``pkg/msg/Name``, or None if it is not installed here."""
    pkg, _, name = msgtype.partition("/msg/")
    try:
        return getattr(importlib.import_module(pkg + ".msg"), name)
    except (ImportError, AttributeError, ValueError):
        return None


class TopicWaiter:
    """Polls ``node``'s graph every ``period_s`` (steady clock) until ``topic`` has a
    publisher; then ``on_found(cls, qos)`` once. A topic with several types or a type not
    installed here is reported through ``on_problem(text)`` (once per text) and waited on."""

    def __init__(self, node, topic: str, depth: int, on_found: Callable, on_problem: Callable,
                 period_s: float = 0.5):
        self.node, self.topic, self.depth = node, node.resolve_topic_name(topic), depth
        self.on_found, self.on_problem = on_found, on_problem
        self.msgtype = ""
        self._said = ""
        self._timer = node.create_timer(period_s, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _problem(self, text: str) -> None:
        if text != self._said:
            self._said = text
            self.on_problem(text)

    def _poll(self) -> None:
        if self._timer is None:
            return
        types = dict(self.node.get_topic_names_and_types()).get(self.topic)
        if not types:
            return
        if len(types) != 1:
            return self._problem(f"topic {self.topic} has {len(types)} types {types}: not subscribed")
        cls = msg_class(types[0])
        if cls is None:
            return self._problem(f"topic {self.topic}: type {types[0]} is not installed here: not subscribed")
        pubs = self.node.get_publishers_info_by_topic(self.topic)
        if not pubs:
            return
        best_effort = all(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                         reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE)
        self.node.destroy_timer(self._timer)
        self._timer = None
        self.msgtype = types[0]
        self.on_found(cls, qos)


@dataclass(frozen=True)
class PlantConfig:
    """The monitor node's input (:func:`input_config`): topic, fields, unit, sign, time source."""

    kind: str             # the input parameter
    signal: str
    topic: str
    field: str
    minus: str            # x2 field of the same message ("" none)
    x2_topic: str         # x2 from another topic ("" none)
    x2_field: str
    unit: str             # stated unit of the fields
    sign: float
    x2_sign: float
    time: str
    period_field: str
    lost_field: str
    sample_rate_Hz: float

    @property
    def derivative(self) -> int:
        return derivative_of(self.unit)

    @property
    def name(self) -> str:
        return f"{self.topic}:{self.field}" + (f" - {self.minus}" if self.minus else "")


#: Parameters of input generic only, and their defaults (refused with another input).
_GENERIC_ONLY = {"signal_field": "", "signal_unit": "SI", "signal_sign": 1, "x2_field": "", "x2_topic": "",
                 "x2_sign": 1, "sample_period_field": ""}


def input_config(g, kind: str, signal: str) -> PlantConfig:
    """The monitor's input from its parameter getter ``g`` (``input`` = ``kind``; ``signal``
    the measured quantity); raises ParameterError naming the parameter."""
    fs = float(g("sample_rate_Hz"))
    time = str(g("time_source"))
    if kind != "generic":
        for n, default in _GENERIC_ONLY.items():
            if g(n) != default:
                raise ParameterError(f"parameter '{n}' = {g(n)!r} is used only with input 'generic' "
                                     f"(input is {kind!r}; its fields and units are fixed)")
    for what in ("speed", "load"):
        if g(f"{what}_topic") and g("operating_point_source") != "parameters":
            raise ParameterError(f"parameter '{what}_topic' = {g(what + '_topic')!r} needs "
                                 "operating_point_source 'parameters' (the operating_point topic carries "
                                 f"the {what} itself)")
        if g(f"{what}_topic"):
            try:
                FieldPath(str(g(f"{what}_field")))
            except SignalError as exc:
                raise ParameterError(f"parameter '{what}_field' = {g(what + '_field')!r} is not allowed: {exc}") from None
    if kind in STANDARD_INPUTS or kind == "state_batch":
        if kind == "state_batch":
            if signal not in BATCH_FIELDS:
                raise ParameterError(f"parameter 'signal' = {signal!r} is not allowed with input 'state_batch'")
            (field, minus), lost, topic = BATCH_FIELDS[signal], "contact_lost", str(g("input_topic")) or "state_batch"
            period = "sample_period"
        else:
            try:
                spec = input_spec(kind, signal, str(g("input_topic")))
            except SignalError as exc:
                raise ParameterError(f"parameter 'signal' = {signal!r} is not allowed: {exc}") from None
            field, minus, lost, topic, period = spec.field, spec.minus or "", spec.lost_field or "", spec.topic, ""
        return PlantConfig(kind, signal, topic, field, minus, "", "", SIGNAL_UNITS[signal], 1.0, 1.0, time,
                           period, lost, fs)
    unit = str(g("signal_unit"))
    unit = SIGNAL_UNITS[signal] if unit == "SI" else unit
    try:
        unit_scale(unit, signal)
    except SignalError as exc:
        raise ParameterError(f"parameter 'signal_unit' = {g('signal_unit')!r} is not allowed with "
                             f"signal {signal!r}: {exc}") from None
    for n in ("signal_sign", "x2_sign"):
        if int(g(n)) not in (-1, 1):
            raise ParameterError(f"parameter '{n}' = {g(n)!r} is not allowed: +1 or -1")
    topic, field = str(g("input_topic")), str(g("signal_field"))
    x2_topic, x2_field, period = str(g("x2_topic")), str(g("x2_field")), str(g("sample_period_field"))
    if not topic:
        raise ParameterError("parameter 'input_topic' is required with input 'generic': the topic "
                             "of the signal, e.g. /plant/nip/force")
    if not field:
        raise ParameterError("parameter 'signal_field' is required with input 'generic': the field "
                             "path of the signal, e.g. wrench.force.z")
    for n, p in (("signal_field", field), ("x2_field", x2_field), ("sample_period_field", period)):
        if p:
            try:
                FieldPath(p)
            except SignalError as exc:
                raise ParameterError(f"parameter '{n}' = {p!r} is not allowed: {exc}") from None
    if signal != "force" and any(w in field.lower() for w in ("force", "wrench")):
        # a load cell read as a displacement gave "3.6e+07 mm ... is the unit mm or um?" (issue 22)
        raise ParameterError(f"parameter 'signal_field' = {field!r} on {topic!r} is a force, but signal = "
                             f"{signal!r} is a displacement: set signal:=force (signal_unit N or kN)")
    if x2_topic and not x2_field:
        raise ParameterError(f"parameter 'x2_field' is required with x2_topic = {x2_topic!r}")
    if x2_field and signal != "x1_minus_x2":
        raise ParameterError(f"parameter 'x2_field' = {x2_field!r} needs signal 'x1_minus_x2' "
                             f"(signal is {signal!r})")
    return PlantConfig(kind, signal, topic, field, "" if x2_topic else x2_field, x2_topic,
                       x2_field if x2_topic else "", unit, float(g("signal_sign")), float(g("x2_sign")),
                       time, period, "", fs)


class _Stream:
    """One subscribed topic of a plant input: its selector, checks and first-message state."""

    def __init__(self, name: str, selector: SignalSelector, checks: StreamChecks):
        self.name, self.selector, self.checks = name, selector, checks
        self.first = True
        self.block = False
        self.failed = ""
        self.sub = None


class PlantInput:
    """Feeds ``core`` (a VibrationMonitor) from the plant topics of ``cfg`` on ``node``
    (module docstring). ``problems()``: the current one-line problems, each naming topic and
    field; ``penetration()``: δ0 of the current operating point (x1 − x2 contact rule);
    ``also``: fed every message as it arrives (the live innovation; from two topics each pair by
    its ``add_pair(t, v1, v2)``); ``block_samples``: the
    feed's block (:class:`nip_twin.nodes._feed.CoalescedFeed`; None: its default, 0: every
    message at once)."""

    def __init__(self, node, core, cfg: PlantConfig, depth: int, rate_tolerance: float,
                 penetration: Callable[[], Optional[float]], known_class=None, also=None,
                 block_samples: Optional[int] = None):
        # here, not at the top: the replay imports msg_class from this module without the estimators
        from nip_twin.nodes._feed import BLOCK_SAMPLES, CoalescedFeed
        from nip_twin.plant_inputs import StampPairer

        self.node, self.core, self.cfg = node, core, cfg
        x2_sep = bool(cfg.x2_topic)
        # two topics: the pairs go to ``also`` apart (add_pair: accelerometers need a1 and a2)
        self.also = also if x2_sep else None
        self.feed = CoalescedFeed(core, BLOCK_SAMPLES if block_samples is None else block_samples,
                                  also=None if x2_sep else also)
        self._penetration = penetration if cfg.derivative == 0 else (lambda: None)
        self._log = node.get_logger()
        self.graph_problems: dict = {}
        self.time_text = {"header": "header.stamp", "receive": "receive time"}.get(cfg.time, "auto: pending")
        spec = SignalSpec("x1" if x2_sep else cfg.signal, cfg.field, cfg.minus or None, cfg.unit, cfg.sign,
                          cfg.time, None if (x2_sep or cfg.period_field) else (cfg.lost_field or None),
                          topic=cfg.topic)
        self.streams = [_Stream(cfg.name, SignalSelector(spec),
                                StreamChecks(cfg.name, cfg.unit, cfg.sample_rate_Hz, rate_tolerance))]
        if x2_sep:
            spec2 = SignalSpec("x1", cfg.x2_field, None, cfg.unit, cfg.x2_sign, cfg.time, topic=cfg.x2_topic)
            name2 = f"{cfg.x2_topic}:{cfg.x2_field}"
            self.streams.append(_Stream(name2, SignalSelector(spec2),
                                        StreamChecks(name2, cfg.unit, cfg.sample_rate_Hz, rate_tolerance)))
            self.pairer = StampPairer(tolerance_ns=int(0.25e9 / cfg.sample_rate_Hz))
        self._period = 1.0 / cfg.sample_rate_Hz
        self._period_path = FieldPath(cfg.period_field) if cfg.period_field else None
        self._lost_path = FieldPath(cfg.lost_field) if cfg.lost_field else None
        self._block_paths = (FieldPath(cfg.field), FieldPath(cfg.minus) if cfg.minus else None)
        self._clock = node.get_clock()
        self._next_t0 = math.nan      # receive-time blocks: where the next one continues
        self.waiters = []
        for side, st in enumerate(self.streams):
            topic = st.selector.spec.topic
            if known_class is not None:
                qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                                 reliability=ReliabilityPolicy.RELIABLE)
                self._subscribe(side, known_class, qos)
            else:
                self.waiters.append(TopicWaiter(
                    node, topic, depth, lambda cls, qos, side=side: self._subscribe(side, cls, qos),
                    lambda text, topic=topic: self._graph_problem(topic, text)))

    # ---------------------------------------------------------------- subscription
    def _graph_problem(self, topic: str, text: str) -> None:
        self.graph_problems[topic] = text
        self._log.warning(text)

    def _subscribe(self, side: int, cls, qos) -> None:
        st = self.streams[side]
        self.graph_problems.pop(st.selector.spec.topic, None)
        cb = (lambda m, side=side: self._on_pair_msg(side, m)) if len(self.streams) == 2 else self._on_msg
        st.sub = self.node.create_subscription(cls, st.selector.spec.topic, cb, qos)
        self._log.info(f"subscribed to {self.node.resolve_topic_name(st.selector.spec.topic)} "
                       f"({cls.__module__.split('.')[0]}/msg/{cls.__name__}, "
                       f"{qos.reliability.name.lower()}) for {st.name} [{self.cfg.unit}]")

    def _receive_ns(self) -> int:
        return self._clock.now().nanoseconds

    def _first(self, st: _Stream, msg) -> bool:
        """Check the first message in full; False (and the problem logged) if it does not fit."""
        st.first = False
        sel = st.selector
        try:
            v = FieldPath(sel.spec.field)._get(msg)
        except (AttributeError, IndexError, TypeError, KeyError):
            v = None
        st.block = v is not None and hasattr(v, "__len__") and not isinstance(v, (str, bytes))
        try:
            if st.block:
                self._block_of(st, msg, check=True)
            else:
                sel.check(msg, self._receive_ns())
        except SignalError as exc:
            st.failed = f"{st.name}: {exc}"
            self._log.error(f"input {st.failed}; this input is not used")
            return False
        if sel.spec.time == "auto":   # decided once, at the first message of the stream
            stamped = has_stamp(msg)
            st.selector = SignalSelector(dataclasses.replace(sel.spec, time="header" if stamped else "receive"))
            self.time_text = ("auto: header.stamp" if stamped
                              else "auto: receive time (the message has no header stamp)")
        self._log.info(f"input {st.name}: {'array field (blocks)' if st.block else 'scalar field'}, "
                       f"time from {self.time_text}")
        return True

    # ---------------------------------------------------------------- one topic
    def _on_msg(self, msg) -> None:
        st = self.streams[0]
        if st.first and not self._first(st, msg):
            return
        if st.failed:
            return
        if st.block:
            t, v, lost = self._block_of(st, msg)
            self.feed.add_block(t, v, lost)
            st.checks.add_block(t, v)
            return
        rx = None if st.selector.spec.time == "header" else self._receive_ns()
        t, v, lost = st.selector.sample(msg, rx, self._penetration())
        self.feed.add_sample(t, v, lost)
        st.checks.add(t, v)

    def _block_of(self, st: _Stream, msg, check: bool = False):
        """(t [s], value [SI], contact_lost or None) of an array-valued message."""
        sp = st.selector.spec
        get, minus = self._block_paths
        v = np.asarray(get._get(msg), dtype=float) * sp.scale
        if minus is not None:
            m = np.asarray(minus._get(msg), dtype=float) * sp.scale
            if check and m.shape != v.shape:
                raise SignalError(f"fields {sp.field!r} ({v.size}) and {sp.minus!r} ({m.size}) differ in length")
            v = v - m
        if check and (v.ndim != 1):
            raise get.error(msg, "is not a 1-D array")
        h = self._period
        if self._period_path is not None:
            h = float(self._period_path.number(msg))
            if check and not (math.isfinite(h) and h > 0):
                raise SignalError(f"sample period field {self._period_path.path!r} = {h!r}: must be > 0 s")
        hdr = getattr(msg, "header", None)
        stamped = has_stamp(msg)
        if sp.time == "header" or (sp.time == "auto" and stamped):
            if check and hdr is None:
                raise SignalError(f"a message of {sp.topic} has no header.stamp: use time_source 'receive' or 'auto'")
            t0 = stamp_ns(hdr.stamp) * 1e-9
        else:
            # the receive time stamps the block's last sample; a block that continues the
            # previous one within half its span keeps the DAQ's own spacing
            t0 = self._receive_ns() * 1e-9 - (v.size - 1) * h
            if abs(t0 - self._next_t0) < 0.5 * max(v.size, 1) * h:
                t0 = self._next_t0
            self._next_t0 = t0 + v.size * h
        t = t0 + np.arange(v.size) * h
        lost = None
        if self._lost_path is not None:
            lost = np.asarray(self._lost_path(msg), dtype=bool)
            if lost.shape != v.shape:      # a flag array not filled in: no flag
                lost = None
        elif self.cfg.derivative == 0 and sp.signal in ("force", "x1_minus_x2"):
            d0 = self._penetration()
            # the signal's rule (nip_twin.signals.contact_lost), elementwise; unknown δ0: no flag
            lost = None if sp.signal == "x1_minus_x2" and d0 is None else contact_lost(sp.signal, v, d0)
        return t, v, lost

    # ---------------------------------------------------------------- two topics
    def _on_pair_msg(self, side: int, msg) -> None:
        st = self.streams[side]
        if st.first and not self._first(st, msg):
            return
        if st.failed:
            return
        if st.block:
            st.failed = f"{st.name}: array fields from two topics are not supported: use one message"
            self._log.error(st.failed)
            return
        rx = None if st.selector.spec.time == "header" else self._receive_ns()
        t_ns, v, _ = st.selector.sample_ns(msg, rx)
        st.checks.add(t_ns * 1e-9, v)
        d0 = self._penetration()
        for t, v1, v2 in self.pairer.add(side, t_ns, v):
            sec, nsec = divmod(t, 1_000_000_000)      # as header.stamp sec + nanosec·1e-9 (one float)
            ts, y = sec + nsec * 1e-9, v1 - v2
            self.feed.add_sample(ts, y, contact_lost("x1_minus_x2", y, d0))
            if self.also is not None:
                self.also.add_pair(ts, v1, v2)

    # ---------------------------------------------------------------- report
    def flush(self) -> None:
        """Every sample received so far into the core (before its status is read or it changes)."""
        self.feed.flush()

    def set_expected_force(self, nominal_N: float) -> None:
        for st in self.streams:
            st.checks.expected_mean = nominal_N

    def problems(self) -> list[str]:
        out = list(self.graph_problems.values())
        for st in self.streams:
            if st.failed:
                out.append(st.failed)
            out += st.checks.problems()
        if len(self.streams) == 2:
            n1, n2 = self.pairer.unpaired
            if n1 or n2:
                out.append(f"{self.streams[0].name} and {self.streams[1].name}: {n1} and {n2} samples "
                           "without a partner of the same stamp (dropped)")
        return out

    def waiting_for(self) -> list[str]:
        """Topics not subscribed yet (no publisher in the graph)."""
        return [st.selector.spec.topic for st in self.streams if st.sub is None]


class ScalarInput:
    """A number from any topic and field, in SI: ``on_value(value_SI, receive_ns)`` per
    message; a field that does not fit, or a value implausible in its unit
    (:func:`nip_twin.signal_checks.speed_unit_problem`, ``force_unit_problem`` against
    ``nominal()``), is a problem naming topic and field (``problem``, "" when fine)."""

    def __init__(self, node, what: str, topic: str, field: str, unit: str, on_value: Callable,
                 nominal: Callable[[], float] = lambda: math.nan):
        self.node, self.what, self.unit = node, what, unit
        self.name = f"{topic}:{field}"
        self.topic = node.resolve_topic_name(topic)
        self.path = FieldPath(field)
        self.scale = unit_scale(unit)
        self.on_value, self.nominal = on_value, nominal
        self.problem = ""
        self.value = math.nan
        self.waiter = TopicWaiter(node, topic, 10, self._subscribe, self._set_problem)

    def _set_problem(self, text: str) -> None:
        if text != self.problem:
            if text:
                self.node.get_logger().warning(f"{self.what}: {text}")
            self.problem = text

    def _subscribe(self, cls, qos) -> None:
        self._set_problem("")
        self.sub = self.node.create_subscription(cls, self.topic, self._on_msg, qos)

    def _on_msg(self, msg) -> None:
        try:
            v = float(self.path.number(msg)) * self.scale
        except SignalError as exc:
            return self._set_problem(f"{self.name}: {exc}")
        if self.what == "speed":
            text = speed_unit_problem(self.name, v, self.unit)
        else:
            text = force_unit_problem(self.name, v, self.unit, self.nominal()) if math.isfinite(v) and v > 0 \
                else f"{self.name}: load {v!r} N must be > 0"
        self._set_problem(text)
        if not text:
            self.value = v
            self.on_value(v)
