"""The Foxglove live view (nip_twin/nodes/foxglove_view.py) as a client sees it: the node runs
as its own process on loopback (port 0: a free one, read from its log line), a probe publishes
a VibrationStatus and NipState samples over DDS, and a WebSocket client (the `websockets`
package) speaks the Foxglove protocol: subprotocol foxglove.sdk.v1, serverInfo, advertise,
subscribe, then binary MessageData frames (opcode 1, subscription id u32, log time u64, JSON)
that are decoded and compared with what was published."""

from __future__ import annotations

import asyncio
import json
import math
import re
import struct
import time

import pytest

pytest.importorskip("rclpy")
websockets = pytest.importorskip("websockets")

from ros_helpers import unique_namespace  # noqa: E402

from nip_twin import web_marks  # noqa: E402
from nip_twin.nodes.foxglove_view import CHANNELS, SUBPROTOCOL  # noqa: E402


def _port(proc, timeout=20.0) -> int:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = re.search(r"Foxglove live view on ws://127\.0\.0\.1:(\d+)", proc.output())
        if m:
            return int(m.group(1))
        assert proc.alive(), proc.output()
        time.sleep(0.1)
    raise AssertionError(f"no 'live view on' line after {timeout:g} s:\n{proc.output()}")


def _status(ns_msg_class):
    """A VibrationStatus as the monitor fills it, marks from nip_twin.web_marks (600 m/min, 115.75 Hz)."""
    m = ns_msg_class()
    m.header.stamp.sec, m.header.stamp.nanosec = 1234, 500_000_000
    m.nip_name = "nip"
    m.measured_amplitude, m.limit_cycle_amplitude, m.noise_floor = 3.0e-6, 1.2e-4, 2.0e-8
    m.amplitude_ratio, m.snr_db = 0.025, 43.5
    m.signal_unit = "m"
    m.regime, m.level, m.message = 3, 1, "growing"
    m.predicted_stable = False
    m.operating_speed, m.operating_thickness, m.critical_thickness = 10.0, 1.0e-3, 0.9636e-3
    m.nearest_stable_speed, m.stability_margin = 8.5, -0.7
    for k, v in web_marks.web_marks(10.0, 115.75, (1.728, 2 * math.pi * 0.3), 0.5).status_fields().items():
        setattr(m, k, v)
    return m


async def _collect(port: int, want: set, publish, timeout: float = 20.0) -> dict:
    """Subscribe to every advertised channel in ``want``; return topic -> [(log_time, record)]."""
    got: dict = {}
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], proxy=None,
                                  open_timeout=timeout) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels = {}
        end = time.monotonic() + timeout
        while not want <= set(channels.values()):
            msg = json.loads(await asyncio.wait_for(ws.recv(), max(0.1, end - time.monotonic())))
            if msg["op"] == "advertise":
                for ch in msg["channels"]:
                    assert ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema"
                    assert json.loads(ch["schema"])["properties"].keys() == CHANNELS[ch["topic"]].keys()
                    channels[ch["id"]] = ch["topic"]
        subs = {i + 1: cid for i, cid in enumerate(c for c, t in channels.items() if t in want)}
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": s, "channelId": c} for s, c in subs.items()]}))
        await asyncio.sleep(0.5)          # the server registers the subscriptions
        while set(got) != want:
            assert time.monotonic() < end, f"only {sorted(got)} of {sorted(want)} within {timeout:g} s"
            publish()
            # Drain for at most 0.5 s, then publish (and check the deadline) again: a stream
            # that never pauses (/live/signal at 250 frames/s) must not hold the loop here.
            drain_end = time.monotonic() + 0.5
            while set(got) != want and time.monotonic() < drain_end:
                try:
                    frame = await asyncio.wait_for(ws.recv(), max(0.01, drain_end - time.monotonic()))
                except asyncio.TimeoutError:
                    break
                if isinstance(frame, bytes) and frame[0] == 1:     # MessageData
                    sid, log_ns = struct.unpack_from("<IQ", frame, 1)
                    got.setdefault(channels[subs[sid]], []).append((log_ns, json.loads(frame[13:])))
    return got


def test_client_subscribes_and_decodes_the_live_view(launch, probe):
    from nip_twin_msgs.msg import NipState, VibrationStatus

    ns = unique_namespace("fox")
    view = launch("foxglove_view", "-r", f"__ns:={ns}", "-p", "port:=0", name="foxglove_view")
    port = _port(view)
    pub_status = probe.node.create_publisher(VibrationStatus, f"{ns}/vibration_status", 10)
    pub_state = probe.node.create_publisher(NipState, f"{ns}/state", 10)
    probe.spin_until(lambda: pub_status.get_subscription_count() and pub_state.get_subscription_count(),
                     20.0, "the view's subscriptions")
    status = _status(VibrationStatus)
    state = NipState()
    state.header.stamp.sec, state.header.stamp.nanosec = 1234, 1000
    state.x1, state.x2, state.contact_force = 2.5e-6, -0.5e-6, 6.1e4

    def publish():
        pub_status.publish(status)
        pub_state.publish(state)
        probe.spin_for(0.05)

    got = asyncio.run(_collect(port, set(CHANNELS), publish))
    t_status = 1234 * 10**9 + 500_000_000
    log_ns, marks = got["/live/marks"][-1]
    assert log_ns == t_status
    # the hand computation of tests/test_web_marks.py: λ = 86.393 mm, 20.0016 and 21.818 marks/rev
    assert marks["mark_spacing_mm"] == pytest.approx(86.3930886, rel=1e-9)
    assert marks["marks_per_rev_roll1"] == pytest.approx(20.0016, rel=1e-12)
    assert marks["marks_per_rev_roll2"] == pytest.approx(21.818361, rel=1e-7)
    assert marks["marks_close_roll"] == "roll1"
    env = got["/live/envelope"][-1][1]
    assert env == {"measured_amplitude": 3.0e-6, "predicted_cycle": 1.2e-4, "noise_floor": 2.0e-8,
                   "amplitude_ratio": 0.025, "snr_db": 43.5, "signal_unit": "m"}
    reg = got["/live/regime"][-1][1]
    assert reg == {"regime": 3, "regime_name": "GROWING", "level": 1, "message": "growing",
                   "predicted_stable": False}
    mar = got["/live/margins"][-1][1]
    # unstable at 1.0 mm, 36.4 µm above the critical thickness: the margin is −0.0364 mm
    assert mar["margin_mm"] == pytest.approx(-0.0364, abs=1e-12)
    assert mar["speed_mpm"] == pytest.approx(600.0) and mar["nearest_stable_speed_mpm"] == pytest.approx(510.0)
    log_ns, sig = got["/live/signal"][-1]
    assert log_ns == 1234 * 10**9 + 1000
    assert sig == {"x1_minus_x2_m": pytest.approx(3.0e-6, rel=1e-15), "x1_m": 2.5e-6, "force_N": 6.1e4}
    assert view.alive()


def test_bad_port_is_refused(launch):
    p = launch("foxglove_view", "-p", "port:=70000", name="bad_port")
    end = time.monotonic() + 20.0
    while p.alive() and time.monotonic() < end:
        time.sleep(0.1)
    assert not p.alive() and p.stop() == 2
    assert "port" in p.output() and "70000" in p.output()


def _paths(layout: dict):
    for panel in layout["configById"].values():
        yield from (p["value"] for p in panel.get("paths", []))
        if "topicPath" in panel:
            yield panel["topicPath"]


def test_the_layouts_name_real_topics_and_fields():
    """config/foxglove/live.json plots the view's channels, recording.json a recorder bag's
    topics: every message path names an existing topic and field."""
    from pathlib import Path

    from nip_twin_msgs.msg import NipState, VibrationStatus

    root = Path(__file__).resolve().parents[2] / "config" / "foxglove"
    live = json.loads((root / "live.json").read_text())
    paths = list(_paths(live))
    assert {p.split(".")[0] for p in paths} == set(CHANNELS)      # every channel is shown
    for p in paths:
        topic, _, fld = p.partition(".")
        assert topic in CHANNELS and (not fld or fld in CHANNELS[topic]), p
    rec = json.loads((root / "recording.json").read_text())
    types = {"/nip/state": NipState, "/nip/vibration_status": VibrationStatus}
    paths = list(_paths(rec))
    assert len(paths) >= 8
    for p in paths:
        topic, _, fld = p.partition(".")
        assert fld in types[topic].get_fields_and_field_types(), p
    for layout in (live, rec):     # every panel placed in the mosaic has a configuration, and back
        def leaves(node):
            return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
        assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])


def test_the_monitors_marks_reach_the_view(launch, probe):
    """The real chain: simulator -> monitor -> foxglove_view. The monitor's mark fields are the
    formula at its operating point and measured frequency (docs/monitor.md, "Barring on the
    web"), its /diagnostics carry them, and the view serves the same numbers to the client."""
    import os

    from diagnostic_msgs.msg import DiagnosticArray
    from nip_twin_msgs.msg import VibrationStatus

    from ros_helpers import REPO_ROOT

    config = os.path.join(REPO_ROOT, "config", "nip.yaml")
    ns = unique_namespace("foxchain")
    name = ns.strip("/")
    statuses, diags = [], []
    probe.node.create_subscription(VibrationStatus, f"{ns}/vibration_status", statuses.append, 100)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics",
                                   lambda m: diags.extend(s for s in m.status if s.hardware_id == name), 100)
    view = launch("foxglove_view", "-r", f"__ns:={ns}", "-p", "port:=0", "-p", "signal_every:=10", name="view")
    launch("monitor", "--params-file", config, "-r", f"__ns:={ns}", "-p", f"nip_name:={name}", name="mon")
    launch("simulator", "--params-file", config, "-r", f"__ns:={ns}", "-p", "initial_x1_m:=1e-5", name="sim")
    probe.spin_until(lambda: statuses and statuses[-1].frequency_valid, 120.0, "a valid measured frequency")
    st = statuses[-1]
    v, f, fse = 490.0 / 60.0, st.measured_frequency, st.frequency_se
    assert 75.0 < f < 90.0
    assert st.mark_spacing == pytest.approx(v / f, rel=1e-12)
    assert st.mark_spacing_se == pytest.approx(v * fse / f ** 2, rel=1e-12)
    assert st.marks_per_rev_roll1 == pytest.approx(1.728 * f / v, rel=1e-12)        # cover_circumference_m
    assert st.marks_per_rev_roll2 == pytest.approx(2 * math.pi * 0.275 * f / v, rel=1e-12)   # 2π radius2_m
    assert st.marks_nearest_roll1 == round(st.marks_per_rev_roll1)
    assert st.marks_closeness_roll1 == pytest.approx(abs(st.marks_per_rev_roll1 - st.marks_nearest_roll1))
    probe.spin_until(lambda: any(kv.key == "mark_spacing_mm" and kv.value != "n/a" for kv in diags[-1].values)
                     if diags else False, 30.0, "marks in /diagnostics")
    kv = {k.key: k.value for k in diags[-1].values}
    assert float(kv["mark_spacing_mm"]) == pytest.approx(1e3 * v / float(kv["measured_frequency_Hz"]), rel=1e-3)
    got = asyncio.run(_collect(_port(view), {"/live/marks", "/live/signal"}, lambda: probe.spin_for(0.05)))
    probe.spin_for(1.0)     # the statuses the view served may still wait in the probe's queue
    by_stamp = {s.header.stamp.sec * 10**9 + s.header.stamp.nanosec: s for s in statuses}
    matched = [(by_stamp[t], rec) for t, rec in got["/live/marks"] if t in by_stamp]
    assert matched, "no served marks record with the stamp of a received status"
    for s, rec in matched:
        want = None if not math.isfinite(s.mark_spacing) else pytest.approx(1e3 * s.mark_spacing, rel=1e-12)
        assert rec["mark_spacing_mm"] == want
    assert all(abs(rec["x1_m"]) < 1e-4 for _, rec in got["/live/signal"])
