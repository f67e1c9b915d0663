"""Bad parameters for every parameter of every node (issue 8, case 1).

Every parameter a node declares (listed and described by the node itself, so a parameter
added later is covered) gets the bad values its descriptor implies: NaN, ±inf, below and
above its range, zero and negative where the range excludes them, a string that is not one
of its choices, each wrong type; plus an unknown (misspelt) name.

* run time: one process per node type, every case sent through the node's set_parameters
  service: refused with a reason naming the parameter (read-only ones: as read-only), the
  value unchanged afterwards, the node alive and still publishing (recorder: still closes
  its bag cleanly);
* start: every case as a parameter override of the node class constructed in this process
  (one rclpy Context per node type, so one DDS participant for all its cases: a participant
  per case made this the suite's slowest file): an exception naming the parameter and the
  value (and the range, choices or type), and no thread or worker process left behind;
  and every numeric parameter just inside its range (the bound itself where the range
  includes it, the next float above an excluded lower bound) is accepted;
* start, the user's paths: a few real processes with a bad value in a ``--params-file``
  YAML or on the command line (``-p``): exit status 2, the message, no traceback.

``./dev test tests/ros/test_bad_parameters.py -s`` prints the counts per node.
"""
from __future__ import annotations

import gc
import math
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from rcl_interfaces.msg import ParameterType  # noqa: E402
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.exceptions import ParameterException  # noqa: E402
from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402

from nip_twin.bags import BagError  # noqa: E402
from nip_twin.nodes.monitor import MonitorNode  # noqa: E402
from nip_twin.nodes.recorder import RecorderNode  # noqa: E402
from nip_twin.nodes.replay import ReplayNode  # noqa: E402
from nip_twin.nodes.simulator import SimulatorNode  # noqa: E402
from nip_twin_msgs.msg import NipState, VibrationStatus  # noqa: E402

from ros_helpers import REPO_ROOT, executable, unique_namespace  # noqa: E402

CONFIG = os.path.join(REPO_ROOT, "config", "nip.yaml")
SAMPLE = os.path.join(REPO_ROOT, "bags", "stable_490mpm_1mm")
T = ParameterType
NODE_CLASSES = {"simulator": SimulatorNode, "monitor": MonitorNode, "recorder": RecorderNode,
                "replay": ReplayNode}
#: (node, phase) -> (cases, refused); printed at the end of the module
SUMMARY: dict = {}


@pytest.fixture(scope="module", autouse=True)
def summary():
    yield
    if SUMMARY:
        print("\nbad parameters: cases per node and phase (start, run time: refused; inside: accepted)")
        print(f"{'node':<10} {'phase':<9} {'cases':>6} {'as expected':>12}")
        for (node, phase), (n, ok) in sorted(SUMMARY.items()):
            print(f"{node:<10} {phase:<9} {n:>6} {ok:>12}")


# ---------------------------------------------------------------------------- cases
def _bounds(d):
    """(low, high, low_open) of a numeric descriptor, or None without a range. The open lower
    bound (low itself refused, e.g. (0, 1e+08]) is stated in additional_constraints."""
    r = (d.floating_point_range or d.integer_range or [None])[0]
    if r is None:
        return None
    return r.from_value, r.to_value, d.additional_constraints.startswith("allowed (")


def _choices(d):
    c = d.additional_constraints
    return [x.strip() for x in c[len("one of "):].split(",")] if c.startswith("one of ") else []


def bad_values(d) -> list[tuple[str, object, str, tuple]]:
    """(case, value, kind, words) for descriptor ``d``: kind 'range', 'type' or 'choice';
    words that the refusal must contain besides the name (range bounds, type, choices)."""
    cases = []
    b = _bounds(d)
    if d.type in (T.PARAMETER_DOUBLE, T.PARAMETER_INTEGER):
        assert b is not None, f"numeric parameter '{d.name}' has no range in its descriptor"
        numeric = float if d.type == T.PARAMETER_DOUBLE else int
        if d.type == T.PARAMETER_DOUBLE:
            cases += [("NaN", math.nan), ("+inf", math.inf), ("-inf", -math.inf)]
        low, high, low_open = b
        if math.isfinite(low):
            cases.append(("below range", numeric(low - max(1, abs(low)))))
        if math.isfinite(high) and abs(high) < 2**62:
            cases.append(("above range", numeric(high + max(1, abs(high)))))
        if low > 0 or (low == 0 and low_open):
            cases.append(("zero", numeric(0)))
        if low >= 0:
            cases.append(("negative", numeric(-1)))
        seen, unique = set(), []
        for case, v in cases:       # one case per value (e.g. below range == negative for low = 0)
            key = "nan" if v != v else v
            if key not in seen:
                seen.add(key)
                unique.append((case, v, "range", _bound_words(b, v)))
        cases = unique
        cases += [("wrong type: integer" if numeric is float else "wrong type: double",
                   1 if numeric is float else 1.5, "type", ()),
                  ("wrong type: string", "1", "type", ()), ("wrong type: bool", True, "type", ())]
    elif d.type == T.PARAMETER_STRING:
        if _choices(d):
            cases.append(("not a choice", "bogus", "choice", tuple(_choices(d))))
        cases += [("wrong type: double", 1.0, "type", ()), ("wrong type: bool", True, "type", ())]
    elif d.type == T.PARAMETER_BOOL:
        cases += [("wrong type: string", "yes", "type", ()), ("wrong type: integer", 1, "type", ())]
    elif d.type == T.PARAMETER_STRING_ARRAY:
        cases += [("wrong type: string", "state", "type", ()), ("wrong type: double", 1.0, "type", ())]
    else:
        raise AssertionError(f"no bad values for type {d.type} of {d.name}")
    return cases


def _bound_words(b, v) -> tuple:
    """The bounds a refusal of ``v`` must quote: both for NaN, else the one it violates."""
    low, high, _ = b
    if v != v:
        return tuple(x for x in (low, high) if math.isfinite(x))
    return (low,) if v < low or v <= 0 <= low else ((high,) if v > high else ())


def _texts(v) -> set:
    """How a value may be written in a message."""
    if isinstance(v, str):
        return {v}
    if isinstance(v, bool):
        return {str(v), str(v).lower()}
    out = {str(v), repr(v), f"{v:g}"}
    if isinstance(v, float) and v.is_integer():
        out.add(str(int(v)))
    return out


def misspelt(name: str) -> str:
    """A typo of ``name``: the last two letters swapped (speed_mpm -> speed_mmp)."""
    s = name if name[-1] != name[-2] else name + "x"
    return s[:-2] + s[-1] + s[-2]


def check_refusal(text: str, name: str, value, kind: str, words) -> list[str]:
    """What ``text`` lacks of a good refusal: the parameter, the value, the allowed."""
    missing = []
    if name not in text:
        missing.append(f"the name '{name}'")
    if value is not None and not any(t in text for t in _texts(value)):
        missing.append(f"the value {value!r}")
    for w in words:
        if not any(t in text for t in _texts(w)):
            missing.append(f"the bound/choice {w!r}")
    if kind == "type" and not any(t in text.lower() for t in ("double", "integer", "string", "bool")):
        missing.append("the expected type")
    return missing


def _same(a, b) -> bool:
    return (a == b) or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


# ---------------------------------------------------------------------------- run time
class Remote:
    """The parameter services of one node, called from the probe."""

    def __init__(self, probe, fqn: str):
        self.probe = probe
        mk = probe.node.create_client
        self.list = mk(ListParameters, f"{fqn}/list_parameters")
        self.describe = mk(DescribeParameters, f"{fqn}/describe_parameters")
        self.get = mk(GetParameters, f"{fqn}/get_parameters")
        self.set = mk(SetParameters, f"{fqn}/set_parameters")

    def names(self) -> list[str]:
        return sorted(self.probe.call(self.list, ListParameters.Request(), timeout=30.0).result.names)

    def descriptors(self, names):
        return self.probe.call(self.describe, DescribeParameters.Request(names=names)).descriptors

    def values(self, names) -> dict:
        res = self.probe.call(self.get, GetParameters.Request(names=names))
        return dict(zip(names, (parameter_value_to_python(v) for v in res.values)))

    def set_many(self, params):
        return self.probe.call(self.set, SetParameters.Request(
            parameters=[p.to_parameter_msg() for p in params])).results


def _start_runtime_node(kind, launch, probe, tmp_path):
    """The node process and a function that returns a count growing while it works."""
    ns = unique_namespace("bad" + kind[:3])
    if kind == "simulator":
        proc = launch("simulator", "--params-file", CONFIG, "-r", f"__ns:={ns}", name="sim")
        topic, msg_type = f"{ns}/state", NipState
    elif kind == "monitor":
        proc = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", "prediction_worker:=thread",
                      name="mon")
        topic, msg_type = f"{ns}/vibration_status", VibrationStatus
    elif kind == "recorder":
        proc = launch("recorder", "-r", f"__ns:={ns}", "-p", f"bag:={tmp_path / 'bag'}", name="rec")
        topic = None
    else:
        proc = launch("replay", "-r", f"__ns:={ns}", "-p", f"bag:={SAMPLE}", "-p", f"remap_namespace:={ns}", "-p", "loop:=true",
                      "-p", "rate:=0.2", "-p", "start_delay_s:=0.0", name="replay")
        topic, msg_type = f"{ns}/state", NipState
    count = [0]
    if topic is not None:
        probe.node.create_subscription(msg_type, topic, lambda _m: count.__setitem__(0, count[0] + 1), 100,
                                       raw=True)
    return proc, f"{ns}/{kind}", (lambda: count[0]) if topic else None


@pytest.mark.parametrize("kind", list(NODE_CLASSES))
def test_runtime_bad_values_are_refused_and_the_node_runs_on(kind, launch, probe, tmp_path):
    proc, fqn, published = _start_runtime_node(kind, launch, probe, tmp_path)
    remote = Remote(probe, fqn)
    names = remote.names()
    descs = dict(zip(names, remote.descriptors(names)))
    before = remote.values(names)
    if published is not None:
        probe.spin_until(lambda: published() > 0, 30.0, f"{kind} publishing")

    failures, n_cases = [], 0
    for name in names:
        d = descs[name]
        cases = bad_values(d)
        results = remote.set_many([Parameter(name, value=v) for _, v, _, _ in cases])
        for (case, value, vkind, words), r in zip(cases, results, strict=True):
            n_cases += 1
            if r.successful:
                failures.append(f"{name} {case} ({value!r}): ACCEPTED")
                continue
            if d.read_only:
                lacks = [] if ("read-only" in r.reason and name in r.reason) else ["read-only and the name"]
            else:
                lacks = check_refusal(r.reason, name, value, vkind, words)
            if lacks:
                failures.append(f"{name} {case} ({value!r}): reason lacks {', '.join(lacks)}: {r.reason!r}")
    # an unknown (misspelt) name, one per node
    for name in (misspelt(names[0]), "no_such_parameter"):
        n_cases += 1
        (r,) = remote.set_many([Parameter(name, value=1.0)])
        if r.successful or name not in r.reason:
            failures.append(f"unknown name {name}: {'ACCEPTED' if r.successful else repr(r.reason)}")

    after = remote.values(names)
    changed = {n: (before[n], after[n]) for n in names if not _same(before[n], after[n])}
    assert not changed, f"values changed by refused sets: {changed}"
    assert proc.alive(), proc.output()
    if published is not None:
        n0 = published()
        probe.spin_until(lambda: published() > n0 + 5, 30.0, f"{kind} still publishing")
    else:                                   # the recorder: still closes its bag cleanly
        rc, out = proc.stop(), Path(proc.log_path).read_text()
        assert rc == 0 and "recorder: closed" in out, out
    SUMMARY[(kind, "run time")] = (n_cases, n_cases - len(failures))
    print(f"\n{kind}: run time, {len(names)} parameters, {n_cases} bad sets, {n_cases - len(failures)} refused "
          "as expected")
    assert not failures, f"{len(failures)} of {n_cases} cases:\n" + "\n".join(failures)


# ---------------------------------------------------------------------------- start, in process
def _base_overrides(kind, tmp_path) -> dict:
    """What a node of ``kind`` needs to start at all (the rest: defaults)."""
    return {"recorder": {"bag": str(tmp_path / "bag")}, "replay": {"bag": SAMPLE},
            "monitor": {}, "simulator": {}}[kind]


@pytest.fixture
def context():
    """One rclpy Context (one DDS participant) for a test's node constructions."""
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _construct(kind, overrides: dict, ctx):
    """Construct the node class in ``ctx``; (node or None, exception or None). A node that
    starts is closed and destroyed again."""
    node = exc = None
    try:
        node = NODE_CLASSES[kind](context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
    except (ValueError, ParameterException, BagError) as e:   # ParameterError is a ValueError
        exc = e
        # the refused node destroyed its rcl node itself (CheckedNode): none left for the
        # garbage collector to finalise later (a Fast DDS livelock, nip_twin/nodes/_descriptors.py).
        # The half-built node is the ``self`` of the constructor frames the exception passed
        # through (found there, not by a scan of the heap: gc.get_referrers cost as much as the
        # construction itself).
        refused, tb = [], e.__traceback__
        while tb is not None:
            obj = tb.tb_frame.f_locals.get("self")
            if isinstance(obj, NODE_CLASSES[kind]) and not any(obj is r for r in refused):
                refused.append(obj)
            tb = tb.tb_next
        assert refused and all(obj.context is ctx for obj in refused), refused
        for obj in refused:
            with pytest.raises(Exception):
                obj.get_name()
        del refused, obj, tb
    finally:
        if node is not None:
            for close in ("close", "stop"):
                if hasattr(node, close):
                    getattr(node, close)()
            node.destroy_node()
    return node, exc


def _threads() -> set:
    return {t.ident for t in threading.enumerate()}


def _children() -> set:
    out = set()
    for task in os.listdir("/proc/self/task"):
        try:
            out |= set(Path(f"/proc/self/task/{task}/children").read_text().split())
        except OSError:
            pass
    return out


def _declared(kind, tmp_path):
    """Names and descriptors, from a node constructed with good values."""
    overrides = dict(_base_overrides(kind, tmp_path), **({"prediction_worker": "thread"} if kind == "monitor" else {}))
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = NODE_CLASSES[kind](context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        names = sorted(node.list_parameters([], 0).names)
        descs = dict(zip(names, node.describe_parameters(names)))
        for close in ("close", "stop"):
            if hasattr(node, close):
                getattr(node, close)()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    if kind == "recorder":
        shutil.rmtree(tmp_path / "bag")
    return names, descs


@pytest.mark.parametrize("kind", list(NODE_CLASSES))
def test_start_bad_values_raise_a_clear_exception(kind, tmp_path, context):
    names, descs = _declared(kind, tmp_path)
    base = _base_overrides(kind, tmp_path)
    threads0, children0 = _threads(), _children()
    failures, n_cases = [], 0
    cases = [(n, c, v, k, w) for n in names for c, v, k, w in bad_values(descs[n])]
    cases.append((misspelt(names[0]), "unknown name", 1.0, "unknown", ()))
    for name, case, value, vkind, words in cases:
        n_cases += 1
        node, exc = _construct(kind, {**base, name: value}, context)
        if exc is None:
            failures.append(f"{name} {case} ({value!r}): node STARTED")
            continue
        text = str(exc)
        lacks = check_refusal(text, name, value if vkind != "unknown" else None, vkind, words)
        if vkind == "unknown" and names[0] not in text:
            lacks.append(f"the known names (did you mean '{names[0]}'?)")
        if "Traceback" in text:
            lacks.append("no traceback")
        if lacks:
            failures.append(f"{name} {case} ({value!r}): {type(exc).__name__} lacks {', '.join(lacks)}: {text!r}")
        del exc, node
    gc.collect()
    time.sleep(0.2)
    assert _threads() <= threads0, f"threads left behind: {_threads() - threads0} ({threading.enumerate()})"
    assert _children() <= children0, f"child processes left behind: {_children() - children0}"
    SUMMARY[(kind, "start")] = (n_cases, n_cases - len(failures))
    print(f"\n{kind}: start, {len(names)} parameters, {n_cases} bad overrides, {n_cases - len(failures)} refused "
          "as expected")
    assert not failures, f"{len(failures)} of {n_cases} cases:\n" + "\n".join(failures)
    if kind == "recorder":
        assert not (tmp_path / "bag").exists(), "a refused recorder created its bag"


def just_inside(d) -> list[tuple[str, object]]:
    """(case, value) at each finite end of a numeric descriptor's range, just inside: the
    bound itself where the range includes it, 1e-9 of the range above an excluded lower bound
    (the next float, 5e-324 above 0, is no value anyone sets and underflows derived quantities)."""
    b = _bounds(d)
    if b is None or d.type not in (T.PARAMETER_DOUBLE, T.PARAMETER_INTEGER):
        return []
    low, high, low_open = b
    numeric = float if d.type == T.PARAMETER_DOUBLE else int
    out = []
    if math.isfinite(low):
        out.append(("just above the lower bound" if low_open else "at the lower bound",
                    low + 1e-9 * (high - low if math.isfinite(high) else max(1.0, abs(low))) if low_open
                    else numeric(low)))
    if math.isfinite(high) and abs(high) < 2**62:
        out.append(("at the upper bound", numeric(high)))
    return out


#: Start values that hold the other parameters of a cross-parameter limit where a value just
#: inside its own range needs them (the monitor's sample rate against its band:
#: sample_rate_Hz > (20/3) freq_max_Hz, freq_min_Hz < freq_max_Hz; docs/monitor.md).
COMPANIONS = {
    ("monitor", "sample_rate_Hz", "low"): lambda descs: {
        "freq_max_Hz": _bounds(descs["freq_max_Hz"])[0], "freq_min_Hz": _bounds(descs["freq_min_Hz"])[0]},
}
#: (parameter, end) -> what the refusal names: the ends of a range that a limit involving other
#: parameters (at their defaults) or a derived quantity excludes. These are refused with a
#: clear error naming that other parameter; every end not listed must be accepted.
_NIP_LIMITED = {   # δ0 derived from nominal_force_N must lie inside the cover (docs/model.md)
    ("contact_coefficient_N_per_m3", "low"): "nominal_force_N", ("face_width_m", "low"): "nominal_force_N",
    ("radius1_m", "low"): "nominal_force_N", ("radius2_m", "low"): "nominal_force_N",
    ("relaxation_fraction", "high"): "nominal_force_N", ("nominal_force_N", "high"): "thickness_mm",
}
CROSS_LIMITED = {
    "simulator": {**_NIP_LIMITED,
                  ("cover_circumference_m", "low"): "dt_s",         # the delay below 4 integration steps
                  ("integration_step_s", "high"): "sample_rate_Hz", ("sample_rate_Hz", "high"): "integration_step_s",
                  ("real_time_factor", "low"): "publish_clock"},
    "monitor": {**_NIP_LIMITED,
                ("freq_max_Hz", "low"): "freq_min_Hz", ("freq_max_Hz", "high"): "sample_rate_Hz",
                ("freq_min_Hz", "high"): "freq_max_Hz",
                ("signal_sign", "low"): "input 'generic'", ("x2_sign", "low"): "input 'generic'"},
    "recorder": {}, "replay": {},
}


@pytest.mark.parametrize("kind", list(NODE_CLASSES))
def test_start_values_just_inside_the_range_are_accepted(kind, tmp_path, context):
    """The other side of every refusal above: each numeric parameter at the ends of its stated
    range starts the node (a bound stated but checked one step too strictly would fail here),
    except the ends listed in CROSS_LIMITED, which a limit with another parameter excludes:
    those are refused with a clear error naming it. Nothing crashes."""
    names, descs = _declared(kind, tmp_path)
    # cheap starts: the monitor's predictions in a thread (no worker process), the replay
    # loading one topic of the sample (not its 15 000 messages)
    cheap = {"monitor": {"prediction_worker": "thread"}, "replay": {"topics": ["/nip/operating_point"]}}
    base = dict(_base_overrides(kind, tmp_path), **cheap.get(kind, {}))
    failures, n_cases, n_limited = [], 0, 0
    limited = CROSS_LIMITED[kind]
    for name in names:
        for case, value in just_inside(descs[name]):
            n_cases += 1
            end = "low" if "lower" in case else "high"
            other = limited.get((name, end))
            extra = COMPANIONS.get((kind, name, end), lambda _d: {})(descs)
            overrides = {**base, **extra, name: value}
            if kind == "recorder":
                overrides["bag"] = str(tmp_path / f"bag{n_cases}")
            try:
                node, exc = _construct(kind, overrides, context)
            except Exception as e:                    # not a refusal: a crash on an allowed value
                node, exc = None, e
            what = f"{name} {case} ({value!r}{', with ' + str(extra) if extra else ''})"
            if other is None and exc is not None:
                failures.append(f"{what}: {type(exc).__name__}: {exc}")
            elif other is not None:
                n_limited += 1
                if exc is None:
                    failures.append(f"{what}: accepted, but listed in CROSS_LIMITED (remove it there)")
                elif not (isinstance(exc, ValueError) and other in str(exc)):   # ParameterError is one
                    failures.append(f"{what}: refusal does not name {other!r}: {type(exc).__name__}: {exc}")
            del exc, node
    unused = set(limited) - {(n, "low" if "lower" in c else "high") for n in names for c, _ in just_inside(descs[n])}
    assert not unused, f"CROSS_LIMITED names ends that are not there: {unused}"
    SUMMARY[(kind, "inside")] = (n_cases, n_cases - len(failures))
    print(f"\n{kind}: start, {n_cases} values just inside a range: {n_cases - n_limited} must start, "
          f"{n_limited} excluded by a limit with another parameter; {len(failures)} not as expected")
    assert n_cases > n_limited
    assert not failures, f"{len(failures)} of {n_cases} cases:\n" + "\n".join(failures)


# ---------------------------------------------------------------------------- start, real processes
def _yaml(tmp_path, section: str, values: dict) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({section: {"ros__parameters": values}}))
    return str(path)


# (node, how, ros args given the YAML path, words in the message). YAML: .nan / .inf / -.inf are
# YAML's NaN and infinities, as rclpy reads them.
PROCESS_CASES = [
    ("simulator", "yaml /**", ("/**", {"thickness_mm": -1.0}), ("thickness_mm", "-1.0", "0.05", "50")),
    ("simulator", "yaml own section", ("simulator", {"real_time_factor": float("inf")}),
     ("real_time_factor", "inf", "1000")),
    ("simulator", "command line", ("-p", "speed_mmp:=500.0"), ("speed_mmp", "did you mean 'speed_mpm'", "known:")),
    ("simulator", "command line", ("-p", "nominal_force_N:=0.0"), ("nominal_force_N", "0.0", "(0, 1e+08]")),
    ("monitor", "yaml own section", ("monitor", {"growth_threshold_per_s": 0.0}),
     ("growth_threshold_per_s", "0.0", "(0, 100]")),
    ("monitor", "yaml own section", ("monitor", {"stale_timout_s": 1.0}), ("stale_timout_s", "stale_timeout_s")),
    ("monitor", "command line", ("-p", "status_rate_Hz:=fast"), ("status_rate_Hz", "fast", "DOUBLE")),
    ("monitor", "command line", ("-p", "sample_rate_Hz:=500.0"),
     ("'sample_rate_Hz' = 500", "freq_max_Hz = 300", "sample_rate_Hz > 666.7 Hz")),
    ("recorder", "yaml own section", ("recorder", {"compression": "gzip"}), ("compression", "gzip", "zstd")),
    ("recorder", "command line", ("-p", "flush_interval_s:=-1.0"), ("flush_interval_s", "-1.0", "0.01", "3600")),
    ("recorder", "command line", ("-p", "speed_mpm:=480.0"), ("speed_mpm", "unknown", "flush_interval_s")),
    ("replay", "yaml /**", ("/**", {"bag": SAMPLE, "rate": float("nan")}), ("rate", "nan", "0.001", "1000")),
    ("replay", "yaml /**", ("/**", {"bag": SAMPLE, "speed_mmp": 500.0}), ("speed_mmp", "unknown")),
    ("replay", "command line", ("-p", f"bag:={SAMPLE}", "-p", "wait_for_subscribers:=-1"),
     ("wait_for_subscribers", "-1", "1000")),
]


@pytest.mark.parametrize("kind, how, given, words", PROCESS_CASES,
                         ids=[f"{k}-{h}-{i}" for i, (k, h, _, _) in enumerate(PROCESS_CASES)])
def test_start_bad_value_in_yaml_or_on_the_command_line_exits_2(kind, how, given, words, tmp_path):
    if how.startswith("yaml"):
        args = ["--params-file", _yaml(tmp_path, given[0], given[1])]
    else:
        args = list(given)
    if kind == "recorder":
        args += ["-p", f"bag:={tmp_path / 'bag'}"]
    proc = subprocess.run([executable(kind), "--ros-args", *args], capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL, cwd=REPO_ROOT)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    assert all(w in proc.stderr for w in words), (words, proc.stderr)
    assert "Traceback" not in out, out
    assert not (tmp_path / "bag").exists()
    n, ok = SUMMARY.get((kind, "process"), (0, 0))
    SUMMARY[(kind, "process")] = (n + 1, ok + 1)


def test_a_shared_yaml_with_other_nodes_parameters_is_accepted(tmp_path):
    """config/nip.yaml's '/**' section holds the nip parameters of the simulator and the monitor:
    the replay, which declares none of them, starts with it (no unknown-name error)."""
    proc = subprocess.run([executable("replay"), "--ros-args", "--params-file", CONFIG, "-p", f"bag:={SAMPLE}",
                           "-p", "rate:=1000.0", "-p", "start_delay_s:=0.0", "-p", "topics:=[/nip/operating_point]",
                           "-r", f"__ns:={unique_namespace('shared')}"],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "replay: sent" in proc.stderr, proc.stderr


# ---------------------------------------------------------------------------- cross-parameter limits
def test_monitor_rate_limits_are_the_estimators_in_node_parameter_terms():
    """The monitor refuses exactly the sample rate / band combinations the estimators refuse,
    naming only node parameters, and its stated bounds are the real ones."""
    import re

    from nip_twin.estimators import EstimatorConfig
    from nip_twin.nodes._parameters import MONITOR_OPEN_LOW, check_monitor_rates, min_sample_rate_Hz, monitor_parameters
    from nip_twin.params import ParameterError

    def accepted(fs, fmin, fmax):
        try:
            EstimatorConfig(sample_rate_Hz=fs, freq_min_Hz=fmin, freq_max_Hz=fmax)
        except ValueError:
            return False
        return True

    table = monitor_parameters()
    names = set(table)
    n_refused = 0
    for fs in (30.0, 40.0, 41.0, 100.0, 500.0, 666.0, 667.0, 1000.0, 5000.0):
        for fmin in (0.1, 5.0, 20.0, 100.0, 400.0):
            for fmax in (0.2, 10.0, 50.0, 225.0, 300.0, 450.0, 2000.0):
                try:
                    check_monitor_rates(fs, fmin, fmax)
                    refused = None
                except ParameterError as exc:
                    refused = str(exc)
                assert (refused is None) == accepted(fs, fmin, fmax), (fs, fmin, fmax, refused)
                if refused:
                    n_refused += 1
                    quoted = set(re.findall(r"\b[A-Za-z_.]+_Hz\b", refused))
                    assert quoted <= names and "EstimatorConfig" not in refused, refused
    assert n_refused > 50
    need = min_sample_rate_Hz(20.0, 300.0)
    assert need == pytest.approx(2000.0 / 3.0, rel=1e-8)
    assert accepted(need * (1 + 1e-6), 20.0, 300.0) and not accepted(need * (1 - 1e-6), 20.0, 300.0)
    # the descriptor's lower bound (excluded): the lowest rate at the narrowest band
    low = table["sample_rate_Hz"][2][0]
    f_lo, f_hi = table["freq_min_Hz"][2][0], table["freq_max_Hz"][2][0]
    assert "sample_rate_Hz" in MONITOR_OPEN_LOW and low == 40.0
    assert not accepted(low, f_lo, f_hi) and accepted(low * (1 + 1e-6), f_lo, f_hi)
    assert "666.7 Hz at freq_max_Hz = 300" in table["sample_rate_Hz"][1]
