"""The simulator node, started as its own process like `ros2 run nip_twin simulator`,
checked by an independent rclpy node in this process over DDS."""
from __future__ import annotations

import math
import os
import statistics
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rcl_interfaces.msg import ParameterType  # noqa: E402
from rcl_interfaces.srv import DescribeParameters, GetParameters  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from nip_twin.params import NipParameters  # noqa: E402
from nip_twin_msgs.msg import NipState, NipStateBatch, OperatingPoint, VibrationStatus  # noqa: E402
from nip_twin_msgs.srv import Kick  # noqa: E402

from ros_helpers import REPO_ROOT, set_parameters, unique_namespace  # noqa: E402

CONFIG = os.path.join(REPO_ROOT, "config", "nip.yaml")
FS = 1000.0
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def ns_of(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


class _Stream:
    """Raw (serialized) messages with their receive wall time: cheap callbacks, so the probe
    keeps up with 1 kHz streams; decoded on first access."""

    def __init__(self, msg_type):
        self.msg_type, self.raw, self._decoded = msg_type, [], []

    def __call__(self, data: bytes) -> None:
        self.raw.append((data, time.time()))

    def __len__(self) -> int:
        return len(self.raw)

    def _decode(self):
        for data, recv in self.raw[len(self._decoded):]:
            self._decoded.append((deserialize_message(data, self.msg_type), recv))
        return self._decoded

    def __getitem__(self, index):
        return self._decode()[index]

    def __iter__(self):
        return iter(self._decode())


class Collector:
    """Subscribes to a simulator's topics; keeps (message, receive wall time) pairs."""

    def __init__(self, probe, ns: str, batch: bool = False, forces: bool = True):
        self.probe, self.ns = probe, ns
        self.states, self.forces, self.batches = _Stream(NipState), _Stream(WrenchStamped), _Stream(NipStateBatch)
        self.ops = []
        node = probe.node
        self.subs = [
            node.create_subscription(NipState, f"{ns}/state", self.states, 5000, raw=True),
            node.create_subscription(OperatingPoint, f"{ns}/operating_point", self.ops.append, LATCHED),
        ]
        if forces:
            self.subs.append(node.create_subscription(WrenchStamped, f"{ns}/contact_force", self.forces, 5000,
                                                      raw=True))
        if batch:
            self.subs.append(node.create_subscription(NipStateBatch, f"{ns}/state_batch", self.batches, 100,
                                                      raw=True))

    def wait_connected(self, timeout: float = 20.0) -> None:
        self.probe.spin_until(lambda: all(s.get_publisher_count() > 0 for s in self.subs), timeout,
                              f"publishers on {self.ns}/*")
        self.probe.spin_until(lambda: len(self.states) > 0, timeout, f"first sample on {self.ns}/state")

    def wait_states(self, n: int, timeout: float = 10.0) -> None:
        target = len(self.states) + n
        self.probe.spin_until(lambda: len(self.states) >= target, timeout, f"{n} samples on {self.ns}/state")


def start_simulator(launch, ns: str, *extra: str):
    return launch("simulator", "--params-file", CONFIG, "-r", f"__ns:={ns}", *extra, name="sim" + ns.replace("/", "_"))


def set_params(probe, ns: str, **values):
    return set_parameters(probe, f"{ns}/simulator", **values)


def get_param(probe, ns: str, name: str):
    client = probe.node.create_client(GetParameters, f"{ns}/simulator/get_parameters")
    value = probe.call(client, GetParameters.Request(names=[name])).values[0]
    return {ParameterType.PARAMETER_DOUBLE: value.double_value,
            ParameterType.PARAMETER_STRING: value.string_value}[value.type]


def test_topics_types_rate_and_stamps(launch, probe):
    ns = unique_namespace("sim")
    sim = start_simulator(launch, ns, "-p", "report_period_s:=1.0")
    diags = []
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.extend(
        s for s in m.status if s.name.startswith(f"{ns}/simulator")), 100)
    col = Collector(probe, ns)
    col.wait_connected()
    t_start = time.time()
    n_start = len(col.states)
    probe.spin_for(3.0)
    n_window = len(col.states) - n_start
    wall = time.time() - t_start
    assert sim.alive(), sim.output()

    # names and types as a graph introspection sees them
    topics = dict(probe.node.get_topic_names_and_types())
    assert topics[f"{ns}/state"] == ["nip_twin_msgs/msg/NipState"]
    assert topics[f"{ns}/contact_force"] == ["geometry_msgs/msg/WrenchStamped"]
    assert topics[f"{ns}/operating_point"] == ["nip_twin_msgs/msg/OperatingPoint"]
    services = dict(probe.node.get_service_names_and_types())
    assert services[f"{ns}/kick"] == ["nip_twin_msgs/srv/Kick"]

    # rate: the received count over a 3 s wall window. The schedule never drops a sample and
    # catches up after a stall, so the count can differ from fs * window only by the change of
    # the lag (receive time - stamp) between the window's ends: bounded by the largest lag seen.
    lags = [recv - ns_of(m.header.stamp) * 1e-9 for m, recv in col.states]
    assert abs(n_window - FS * wall) <= FS * max(lags) + 2, (n_window, wall, max(lags))
    assert n_window / wall == pytest.approx(FS, rel=0.25), (n_window, wall)
    # and as the simulator measures it (timing report on /diagnostics, hardware id = frame):
    # per window, published = fs * window up to the change in lateness between its ends
    assert len(diags) >= 2, diags
    values = [{kv.key: kv.value for kv in st.values} for st in diags]
    for prev, cur in zip(values, values[1:]):
        n, window = int(cur["samples_window"]), float(cur["window_s"])
        late = 1e-3 * max(float(cur["max_lateness_ms_window"]), float(prev["max_lateness_ms_window"]))
        assert abs(n - FS * window) <= FS * late + 2, (prev, cur)
        assert float(cur["achieved_rate_Hz"]) == pytest.approx(n / window, rel=1e-3)
    assert all(st.hardware_id == "nip" for st in diags) and int(values[-1]["samples_total"]) > 0

    # stamps: the exact grid T0 + k/fs, no sample lost (reliable QoS), not in the future
    stamps = [ns_of(m.header.stamp) for m, _ in col.states]
    diffs = {b - a for a, b in zip(stamps, stamps[1:])}
    assert diffs == {1_000_000}, f"stamp steps (ns): {sorted(diffs)[:5]}"
    assert min(lags) > -0.005, "a sample was stamped in the future of its arrival"
    assert statistics.median(lags) < 0.1, f"median latency {statistics.median(lags):.3f} s"
    assert all(m.header.frame_id == "nip" for m, _ in col.states[:10])

    # the force topic is the same samples' contact force
    by_stamp = {ns_of(m.header.stamp): m for m, _ in col.states}
    matched = [(by_stamp[ns_of(w.header.stamp)], w) for w, _ in col.forces if ns_of(w.header.stamp) in by_stamp]
    assert len(matched) > 0.9 * len(col.forces) > 1000
    assert all(w.wrench.force.x == s.contact_force for s, w in matched)

    # the values are the twin's: latched operating point from the library's parameters
    p = NipParameters.from_yaml(CONFIG)
    assert col.ops, "no operating point (transient local) received"
    op = col.ops[-1]
    assert op.speed_mpm == pytest.approx(490.0) and op.speed == pytest.approx(490.0 / 60.0)
    assert op.thickness_mm == pytest.approx(1.0) and op.thickness == pytest.approx(1.0e-3)
    assert op.nominal_force == pytest.approx(p.static_force_N)
    assert op.nominal_penetration == pytest.approx(p.penetration_m)
    assert op.delay == pytest.approx(p.delay_s) and op.held == "load"
    s = col.states[-1][0]
    assert s.penetration == pytest.approx(op.nominal_penetration + s.x1 - s.x2, rel=1e-12, abs=1e-18)
    forces = [m.contact_force for m, _ in col.states]
    assert statistics.fmean(forces) == pytest.approx(p.static_force_N, rel=0.02)
    assert not any(m.contact_lost for m, _ in col.states)


def test_runtime_parameter_change_and_rejection(launch, probe):
    ns = unique_namespace("par")
    sim = start_simulator(launch, ns)
    col = Collector(probe, ns)
    col.wait_connected()
    col.wait_states(200)
    base = NipParameters.from_yaml(CONFIG)
    assert statistics.fmean(m.contact_force for m, _ in col.states[-100:]) == pytest.approx(
        base.static_force_N, rel=0.02)

    # descriptors carry the library's description (with units) and range
    client = probe.node.create_client(DescribeParameters, f"{ns}/simulator/describe_parameters")
    descs = {d.name: d for d in probe.call(client, DescribeParameters.Request(
        names=["speed_mpm", "thickness_mm", "hold", "cover_circumference_m", "sample_rate_Hz"])).descriptors}
    speed = descs["speed_mpm"]
    assert speed.type == ParameterType.PARAMETER_DOUBLE and "[m/min]" in speed.description
    assert (speed.floating_point_range[0].from_value, speed.floating_point_range[0].to_value) == (10.0, 3000.0)
    assert "[mm]" in descs["thickness_mm"].description
    assert "load" in descs["hold"].additional_constraints and "penetration" in descs["hold"].additional_constraints
    assert descs["cover_circumference_m"].read_only and descs["sample_rate_Hz"].read_only
    assert "[Hz]" in descs["sample_rate_Hz"].description

    # a valid change: speed (delay) and load, applied together
    results = set_params(probe, ns, speed_mpm=530.0, nominal_force_N=70000.0)
    assert [r.successful for r in results] == [True, True], [r.reason for r in results]
    probe.spin_until(lambda: col.ops and col.ops[-1].speed_mpm == pytest.approx(530.0), 5.0,
                     "operating point with the new speed")
    op = col.ops[-1]
    assert op.delay == pytest.approx(base.cover_circumference_m / (530.0 / 60.0))
    assert op.nominal_force == pytest.approx(70000.0)
    n_after = len(col.states)
    col.wait_states(600)
    # the samples follow: the contact force now oscillates about the new load
    later = [m.contact_force for m, _ in col.states[n_after + 100:]]
    assert statistics.fmean(later) == pytest.approx(70000.0, rel=0.02)
    assert get_param(probe, ns, "speed_mpm") == 530.0

    # bad values are refused with a reason, the node keeps running and publishing:
    # outside the descriptor's range (rclpy checks the FloatingPointRange first) ...
    (bad,) = set_params(probe, ns, thickness_mm=500.0)
    assert not bad.successful
    assert "thickness_mm" in bad.reason and "50" in bad.reason, bad.reason
    # ... inside it but refused by NipParameters: the open lower bound, and a load whose
    # nominal penetration would exceed the cover (the library's own messages)
    (zero,) = set_params(probe, ns, nominal_force_N=0.0)
    assert not zero.successful
    assert "nominal_force_N" in zero.reason and "(0, 1e+08]" in zero.reason, zero.reason
    (deep,) = set_params(probe, ns, nominal_force_N=5.0e7)
    assert not deep.successful and "penetration" in deep.reason and "5e+07" in deep.reason, deep.reason
    (bad_type,) = set_params(probe, ns, speed_mpm=600)  # an integer for a double parameter
    assert not bad_type.successful
    (read_only,) = set_params(probe, ns, cover_circumference_m=2.0)
    assert not read_only.successful
    before = len(col.states)
    col.wait_states(300)
    stamps = [ns_of(m.header.stamp) for m, _ in col.states[before - 1:]]
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {1_000_000}
    assert get_param(probe, ns, "thickness_mm") == 1.0
    assert get_param(probe, ns, "speed_mpm") == 530.0
    assert col.ops[-1].thickness_mm == pytest.approx(1.0)
    assert sim.alive(), sim.output()
    assert sim.output().count("rejected parameter change") == 2
    assert col.ops[-1].nominal_force == pytest.approx(70000.0)


def test_kick_service(launch, probe):
    ns = unique_namespace("kick")
    sim = start_simulator(launch, ns, "-p", "initial_x1_m:=0.0")
    col = Collector(probe, ns)
    col.wait_connected()
    col.wait_states(100)
    quiet = max(abs(m.x1) for m, _ in col.states)
    assert quiet < 1e-9, "started at equilibrium: no motion expected"

    client = probe.node.create_client(Kick, f"{ns}/kick")
    res = probe.call(client, Kick.Request(dx1=2.0e-5, mode="step"))
    assert res.success, res.message
    assert "applied" in res.message
    n0 = len(col.states)
    col.wait_states(200)
    after = col.states[n0:]
    peak = max(abs(m.x1) for m, _ in after)
    assert 1.0e-5 < peak < 4.0e-5, peak
    assert max(abs(m.contact_force - col.states[0][0].contact_force) for m, _ in after) > 1000.0

    res = probe.call(client, Kick.Request(dv2=1.0e-3, mode="impulse"))
    assert res.success, res.message
    n1 = len(col.states)
    col.wait_states(100)
    assert max(abs(m.v2) for m, _ in col.states[n1:]) > 5.0e-4

    for req, word in ((Kick.Request(dx1=1e-6, mode="hammer"), "mode"),
                      (Kick.Request(dx1=1e-6, dv1=1.0, mode="step"), "impulse"),
                      (Kick.Request(dx1=math.nan, mode="step"), "finite")):
        res = probe.call(client, req)
        assert not res.success and word in res.message, res.message
    assert sim.alive(), sim.output()


def test_large_kick_separates_the_rolls_and_contact_returns(launch, probe):
    """Physics fault: a 1 mm step (4x the static penetration) drives the rolls apart on the
    rebound. The simulator keeps its schedule, publishes no NaN/inf, flags every separated
    sample (contact_lost, force exactly 0, penetration <= 0), contact returns by itself,
    and the monitor beside it reports CONTACT_LOST and then leaves it."""
    ns = unique_namespace("sep")
    sim = start_simulator(launch, ns, "-p", "initial_x1_m:=0.0")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", "status_rate_Hz:=20.0",
                 name="mon" + ns.replace("/", "_"))
    statuses = []
    probe.node.create_subscription(VibrationStatus, f"{ns}/vibration_status", statuses.append, 100)
    col = Collector(probe, ns)
    col.wait_connected()
    probe.spin_until(lambda: statuses and statuses[-1].prediction_state == "ready", 60.0, "monitor prediction")
    col.wait_states(200)
    assert not any(m.contact_lost for m, _ in col.states)

    res = probe.call(probe.node.create_client(Kick, f"{ns}/kick"), Kick.Request(dx1=1.0e-3, mode="step"))
    assert res.success, res.message
    n0 = len(col.states)
    probe.spin_until(lambda: any(s.contact_lost for s in statuses), 10.0, "the monitor's contact_lost")
    col.wait_states(2500, timeout=20.0)
    assert sim.alive() and mon.alive(), sim.output() + mon.output()
    after = [m for m, _ in col.states[n0:]]
    fields = ("x1", "x2", "v1", "v2", "penetration", "contact_half_width", "contact_force")
    assert all(math.isfinite(getattr(m, f)) for m in after for f in fields)
    lost = [i for i, m in enumerate(after) if m.contact_lost]
    assert len(lost) > 50, "the kick did not separate the rolls"
    # lost = zero force (model.contact_force: no contact at delta <= 0, and a contact cannot
    # pull when the cover's delayed recovery and the rebound's damping term outweigh delta^1.5)
    assert all((m.contact_force == 0.0) == m.contact_lost for m in after)
    assert any(m.penetration <= 0.0 for m in after)
    assert max(m.contact_force for m in after) > 5 * statistics.fmean(m.contact_force for m, _ in col.states[:n0])
    # contact returns (about 0.8 s after the kick in the model) and stays
    print(f"\nkick 1 mm: {len(lost)} of {len(after)} samples with contact lost, the last "
          f"{lost[-1]} ms after the kick; force peak {max(m.contact_force for m in after):.3g} N")
    assert lost[-1] < len(after) - 1000, f"still separating at sample {lost[-1]} of {len(after)}"
    stamps = [ns_of(m.header.stamp) for m, _ in col.states]
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {1_000_000}
    seen = next(s for s in statuses if s.contact_lost)
    assert seen.regime == VibrationStatus.REGIME_CONTACT_LOST and seen.level == 2, seen.message
    probe.spin_until(lambda: not statuses[-1].contact_lost and
                     statuses[-1].regime != VibrationStatus.REGIME_CONTACT_LOST, 10.0,
                     "the monitor leaving CONTACT_LOST once contact is back")


def test_two_nips_side_by_side_and_clock_mode(launch, probe):
    """Two simulators on one domain in their own namespaces; the second is the time source
    (publish_clock) at 2x real time, at 200 Hz with batched samples."""
    ns_a, ns_b = unique_namespace("a"), unique_namespace("b")
    start_simulator(launch, ns_a, "-p", "frame_id:=nip_a")
    sim_b = start_simulator(launch, ns_b, "-p", "publish_clock:=true", "-p", "real_time_factor:=2.0",
                            "-p", "sample_rate_Hz:=200.0", "-p", "block_duration_s:=0.05",
                            "-p", "publish_batch:=true", "-p", "frame_id:=nip_b", "-p", "speed_mpm:=520.0")
    clocks = []
    probe.node.create_subscription(Clock, "/clock", lambda m: clocks.append((ns_of(m.clock), time.monotonic())), 5000)
    col_a, col_b = Collector(probe, ns_a, forces=False), Collector(probe, ns_b, batch=True, forces=False)
    col_a.wait_connected()
    col_b.wait_connected()
    na0, nb0 = len(col_a.states), len(col_b.states)
    probe.spin_for(2.0)
    na, nb = len(col_a.states) - na0, len(col_b.states) - nb0
    assert sim_b.alive(), sim_b.output()

    # each nip keeps its own stream and operating point
    assert {m.header.frame_id for m, _ in col_a.states} == {"nip_a"}
    assert {m.header.frame_id for m, _ in col_b.states} == {"nip_b"}
    assert col_a.ops[-1].speed_mpm == pytest.approx(490.0) and col_b.ops[-1].speed_mpm == pytest.approx(520.0)

    # b: simulation time from 0 on /clock at 2x wall; its samples are stamped with it
    c0, w0 = clocks[len(clocks) // 4]
    c1, w1 = clocks[-1]
    assert (c1 - c0) * 1e-9 / (w1 - w0) == pytest.approx(2.0, rel=0.1), sim_b.output()
    b_stamps = [ns_of(m.header.stamp) for m, _ in col_b.states]
    clock_times = {c for c, _ in clocks}
    assert b_stamps[-1] < 60e9
    assert {s for s in b_stamps if s >= min(clock_times)} <= clock_times
    assert {b - a for a, b in zip(b_stamps, b_stamps[1:])} == {5_000_000}  # 200 Hz
    # a: wall-clock stamps, 1x
    last_a, recv_a = col_a.states[-1]
    assert abs(recv_a - ns_of(last_a.header.stamp) * 1e-9) < 0.5
    assert nb / na == pytest.approx(2.0 * 200.0 / 1000.0, rel=0.15), (na, nb)

    # batches: one per 50 ms block = 10 samples of 5 ms, the same values as the single-sample topic
    assert col_b.batches
    by_stamp = {ns_of(m.header.stamp): m for m, _ in col_b.states}
    batch = col_b.batches[len(col_b.batches) // 2][0]
    assert batch.sample_period == pytest.approx(5e-3) and len(batch.x1) == 10 == len(batch.contact_lost)
    t0 = ns_of(batch.header.stamp)
    for i in range(10):
        s = by_stamp[t0 + i * 5_000_000]
        assert (batch.x1[i], batch.v2[i], batch.contact_force[i]) == (s.x1, s.v2, s.contact_force)


@pytest.mark.parametrize("wait", [1, 0])
def test_wait_for_subscribers_delivers_sample_zero(launch, probe, wait):
    """A 'state' subscriber that appears late. With wait_for_subscribers:=1 the schedule holds
    (no /clock yet after 1.5 s) and the subscriber's first sample is sample 0 (publish_clock:
    stamps are the simulation time k/fs, exactly). Without, the samples published before it
    matched reached no one: its first is later than the /clock it had already seen."""
    ns = unique_namespace("wait")
    clocks = []
    probe.node.create_subscription(Clock, "/clock", lambda m: clocks.append(ns_of(m.clock)), 100)
    sim = start_simulator(launch, ns, "-p", f"wait_for_subscribers:={wait}", "-p", "publish_clock:=true")
    if wait:
        probe.spin_for(1.5)
        assert not clocks, "the schedule started before its subscriber"
    else:
        probe.spin_until(lambda: clocks and clocks[-1] >= 500_000_000, 30.0, "0.5 s of simulation time")
    seen = clocks[-1] if clocks else 0
    col = Collector(probe, ns, forces=False)
    col.wait_connected()
    col.wait_states(100)
    first = ns_of(col.states[0][0].header.stamp)
    stamps = [ns_of(m.header.stamp) for m, _ in col.states]
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {1_000_000}
    if wait:
        assert first == 0, first
        assert "waiting for 1 subscriber(s) on 'state'" in sim.output()
    else:
        # >=: the state of the last clock seen may still arrive (published after its /clock,
        # the simulator descheduled in between under load); sample 0 never does
        assert first >= seen >= 500_000_000, (first, seen)
    assert sim.alive(), sim.output()


def test_use_sim_time_follows_an_external_clock(launch, probe):
    ns = unique_namespace("simt")
    clock_pub = probe.node.create_publisher(Clock, "/clock", 10)
    sim = start_simulator(launch, ns, "-p", "use_sim_time:=true")
    col = Collector(probe, ns)
    probe.spin_until(lambda: all(s.get_publisher_count() > 0 for s in col.subs) and
                     clock_pub.get_subscription_count() > 0, 20.0, "simulator graph")
    probe.spin_for(1.0)
    assert not col.states, "published before /clock started"

    def clock(ns_):
        clock_pub.publish(Clock(clock=rclpy.time.Time(nanoseconds=ns_).to_msg()))

    t0 = 100_000_000_000  # the external clock starts at 100 s and holds until the first sample
    deadline = time.monotonic() + 20.0
    while not col.states:
        assert time.monotonic() < deadline, "no sample after /clock started: " + sim.output()
        clock(t0)
        probe.spin_for(0.02)
    probe.spin_for(0.3)
    assert len(col.states) == 1, "published ahead of a clock that holds"
    assert ns_of(col.states[0][0].header.stamp) == t0
    for step in range(1, 41):  # then 0.4 s of simulation time in 10 ms steps, at 1/2 real time
        clock(t0 + step * 10_000_000)
        probe.spin_for(0.02)
    probe.spin_for(0.5)
    stamps = [ns_of(m.header.stamp) for m, _ in col.states]
    assert stamps[-1] <= t0 + 400_000_000, "published ahead of the external clock"
    assert len(stamps) >= 390, len(stamps)
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {1_000_000}
    n = len(stamps)
    probe.spin_for(0.5)  # clock stopped: the simulator waits
    assert len(col.states) == n
    assert sim.alive(), sim.output()


def test_lateness_percentiles_from_the_constant_memory_histogram():
    from nip_twin.nodes.simulator import LATENESS_EDGES_S, lateness_percentile

    counts = [0] * (len(LATENESS_EDGES_S) + 1)
    assert math.isnan(lateness_percentile(counts, 0.5))
    counts[0] = 98          # 98 samples <= 0.1 ms
    counts[3] = 1           # one in (0.5, 1] ms
    counts[-1] = 1          # one beyond the last edge
    assert lateness_percentile(counts, 0.5) == 1e-4
    assert lateness_percentile(counts, 0.99) == 1e-3
    assert lateness_percentile(counts, 1.0) == math.inf


@pytest.mark.parametrize("arg, words", [
    ("speed_mpm:=5000.0", ("speed_mpm", "5000", "3000")),            # descriptor range (rclpy)
    ("nominal_force_N:=0.0", ("nominal_force_N", "(0, 1e+08]")),     # NipParameters (open bound)
    ("sample_rate_Hz:=3000.0", ("sample_rate_Hz", "3000", "whole number of steps")),
])
def test_bad_start_parameters_exit_with_a_reason(arg, words):
    import subprocess

    from ros_helpers import executable

    proc = subprocess.run([executable("simulator"), "--ros-args", "-p", arg], capture_output=True, text=True,
                          timeout=60, stdin=subprocess.DEVNULL)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert all(w in proc.stderr for w in words), proc.stderr
