"""Two hosts for real: the simulator on host A, the monitor and the recorder on host B, two
network namespaces joined by a veth link (tests/ros/netns_helpers.py), discovery as on a plant
network (ROS 2's automatic discovery, SUBNET: multicast on the link; not LOCALHOST; UDP
only), then the link broken for 5 s and the monitor host restarted.

One namespace pair and one set of node processes for the whole module (:func:`plant`); the
tests run in file order on it:

1. over the link: the monitor's estimates, read on host B by a small rclpy listener, are
   those of the core estimator fed the samples the recorder wrote (as on one host: the
   monitor took exactly those samples), and the bag holds every sample from its first on
   (stamps T0 + k / fs: no k missing; the simulator starts once both have matched);
2. the link down for 5 s (``ip link set VETH down``, then up): the monitor says STALE within
   its stale timeout (+ margin) and comes back to the same regime without a restart; the bag
   has exactly one gap, every sample outside it, none twice, and `nip-twin bag info` lists it;
3. the monitor host restarted (its processes killed, started again): the simulator goes on,
   the new monitor discovers it and reports again; the new bag continues the stream.

The measured figures (gap vs link-down time, time to STALE, time to recovery) are printed
(``-s``) and stated in docs/RELIABILITY.md, "Two hosts".
"""
from __future__ import annotations

import os
import re
import signal
import struct
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from netns_helpers import HostProcess, TwoHosts, netns_unavailable_reason, read_jsonl  # noqa: E402
from ros_helpers import REPO_ROOT, executable, unique_namespace  # noqa: E402

#: A stable point near the stability boundary (the twin: Re λ = -0.18 1/s at 1 mm): the
#: vibration from the initial 10 µm lasts the whole run (at the default 490 m/min, Re λ =
#: -1.32 1/s, it decays into the numerical floor within a minute: "implausibly small").
SPEED = ["-p", "speed_mpm:=486.5"]
#: The outage [s]; NIP_TWIN_LINK_DOWN_S measures others (docs/RELIABILITY.md, "Two hosts"):
#: at least 2 s (the writer's 1 s history must not cover it; STALE needs 1 s), at most 15 s
#: (below Fast DDS's 20 s participant lease: the participants are not forgotten).
LINK_DOWN_S = float(os.environ.get("NIP_TWIN_LINK_DOWN_S", "5"))
if not 2.0 <= LINK_DOWN_S <= 15.0:
    raise ValueError(f"NIP_TWIN_LINK_DOWN_S = {LINK_DOWN_S:g} is out of range: allowed [2, 15] s")
STALE_TIMEOUT_S = 1.0            # the monitor's default (docs/monitor.md)
FS = 1000.0                      # the simulator's default sample rate
LISTENER = str(Path(__file__).with_name("netns_helpers.py"))
HOST_A, HOST_B = 0, 1
REGIME_STABLE = 1                # nip_twin_msgs/VibrationStatus REGIME_STABLE


def wait_for(pred, timeout, what, procs=(), period=0.1):
    end = time.monotonic() + timeout
    while not pred():
        for p in procs:
            if not p.alive():
                raise AssertionError(f"{p.name} exited with {p.proc.returncode} while waiting for {what}:\n"
                                     + p.output()[-3000:])
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(period)


def sample_numbers(bag) -> tuple[list[int], int]:
    """``(k, T0)`` of every recorded state sample (stamps are T0 + k / fs exactly; T0 [ns] =
    the first), read with the mcap library alone (independent of nip_twin.bags): the
    header stamp is the first field of a NipState, right after the 4-byte CDR header."""
    from mcap.reader import make_reader

    (mcap_file,) = Path(bag).glob("*.mcap")
    ns = []
    with open(mcap_file, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic.endswith("/state"):
                assert message.data[:2] == b"\x00\x01", "not little-endian CDR"
                sec, nanosec = struct.unpack_from("<iI", message.data, 4)
                ns.append(sec * 10**9 + nanosec)
    return [round((t - ns[0]) * FS * 1e-9) for t in ns], ns[0]


class Plant:
    """Host A: the simulator; host B: monitor, recorder and the status listener."""

    def __init__(self, hosts: TwoHosts, tmp: Path):
        self.hosts, self.tmp = hosts, tmp
        self.ns = unique_namespace("twohosts")
        self.sim = None
        self.side_b: list[HostProcess] = []
        self.done: set[str] = set()
        self.figures: dict[str, float] = {}

    def start(self, exe, host, *args, name):
        argv = [executable(exe), "--ros-args", "-r", f"__ns:={self.ns}", *args]
        return HostProcess(self.hosts, host, argv, self.tmp / f"{name}.log", cwd=REPO_ROOT)

    def start_side_b(self, run: int):
        """Monitor, recorder (bag ``bag{run}``) and listener (``status{run}.jsonl``) on host B."""
        self.bag = self.tmp / f"bag{run}"
        self.status_file = self.tmp / f"status{run}.jsonl"
        rec = self.start("recorder", HOST_B, "-p", f"bag:={self.bag}", "-p", "topics:=[state, operating_point]",
                         "-p", "flush_interval_s:=0.25", name=f"recorder{run}")
        mon = self.start("monitor", HOST_B, *SPEED, "-p", f"stale_timeout_s:={STALE_TIMEOUT_S}",
                         "-p", "log_period_s:=0.0", name=f"monitor{run}")
        lis = HostProcess(self.hosts, HOST_B, [sys.executable, LISTENER, "listen", f"{self.ns}/vibration_status",
                                               str(self.status_file)], self.tmp / f"listener{run}.log")
        self.rec, self.mon, self.lis = rec, mon, lis
        self.side_b = [rec, mon, lis]

    def status(self) -> list[dict]:
        return read_jsonl(self.status_file)

    def all_procs(self):
        return [p for p in (self.sim, *self.side_b) if p is not None]

    def stop_all(self):
        for p in self.all_procs():
            p.stop(10.0)


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    reason = netns_unavailable_reason()
    if reason:
        pytest.skip(f"two hosts need network namespaces: {reason}")
    tmp = tmp_path_factory.mktemp("twohosts")
    with TwoHosts() as hosts:
        p = Plant(hosts, tmp)
        try:
            p.start_side_b(1)
            wait_for(lambda: "recording [" in p.rec.output(), 60, "recorder start", p.side_b)
            # the schedule starts once the recorder and the monitor (on the other host) match
            p.sim = p.start("simulator", HOST_A, *SPEED, "-p", "initial_x1_m:=1.0e-5",
                            "-p", "wait_for_subscribers:=2", "-p", "wait_timeout_s:=120.0",
                            "-p", "report_period_s:=2.0", name="simulator")
            yield p
        finally:
            p.stop_all()
            for proc in p.all_procs():
                if "Traceback" in proc.output():
                    print(f"--- {proc.name} ---\n{proc.output()[-3000:]}")
    left = hosts.exists()
    assert left == [], f"network namespaces left behind: {left}"
    if p.figures:
        print("two hosts figures: " + ", ".join(f"{k} {v:.3f}" for k, v in p.figures.items()))


def _settled(rows):
    """Statuses with a ready prediction, valid estimates and a known regime."""
    return [r for r in rows if r["prediction_state"] == "ready" and r["amplitude_valid"]
            and r["regime"] != 0 and r["level"] != 3]


def test_over_the_link_the_estimates_and_the_bag_are_those_of_one_host(plant):
    p = plant
    wait_for(lambda: len(_settled(p.status())) >= 5, 120, "the monitor on host B to report estimates",
             p.all_procs())
    last = _settled(p.status())[-1]
    # the same estimates as on one host: the core estimator fed the samples the recorder on
    # host B wrote (the same stream the monitor received), up to the status's last sample
    from nip_twin.bags import load_recording
    from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator

    assert last["regime"] == REGIME_STABLE and last["predicted_stable"], last
    wait_for(lambda: _flushed_until(p.bag) >= last["last_sample_time"], 30, "the bag to hold that sample",
             period=0.5)
    rec = load_recording(p.bag)
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=FS))
    n = 0
    for dt, y in zip(rec.t_state, rec.x1 - rec.x2):
        t_ns = rec.stamp_origin_ns + round(dt * 1e9)
        s, ns_ = divmod(t_ns, 10**9)
        t = s + ns_ * 1e-9
        if t > last["last_sample_time"]:
            break
        est.update(t, y)
        n += 1
    e = est.estimate()
    print(f"over the link: {n} samples, measured amplitude {last['measured_amplitude']:.6g} m "
          f"(offline {e.amplitude:.6g}), frequency {last['measured_frequency']:.6g} Hz "
          f"(offline {e.frequency_Hz:.6g}), regime {last['regime']}")
    assert last["samples_accepted"] == n == e.samples_seen
    assert last["measured_amplitude"] == pytest.approx(e.amplitude, rel=1e-9)
    if last["frequency_valid"]:
        assert last["measured_frequency"] == pytest.approx(e.frequency_Hz, rel=1e-9)
    k = [round(t * FS) for t in rec.t_state]
    assert k[:n] == list(range(n))            # from the first sample on, none missing, none twice
    p.regime = last["regime"]
    p.done.add("link")


def _flushed_until(bag) -> float:
    """Stamp [s] of the last state sample flushed to the (open) bag, 0 if none."""
    from nip_twin import bags

    try:
        rec = bags.load_recording(bag)
    except bags.BagError:
        return 0.0
    return rec.t_state[-1] + rec.stamp_origin_ns * 1e-9 if rec.t_state.size else 0.0


def _flushed_count(bag) -> int:
    from nip_twin import bags

    try:
        return sum(ch.count for n, ch in bags.BagReader(bag).scan().items() if n.endswith("/state"))
    except bags.BagError:
        return 0


def _require(p, step):
    if step not in p.done:
        pytest.fail(f"the step '{step}' before this one did not complete (see the test above)")


def test_a_broken_link_goes_stale_recovers_and_leaves_exactly_one_gap(plant, capsys):
    p = plant
    _require(p, "link")
    seen = len(p.status())
    t_down = time.time()
    p.hosts.link_down(HOST_A)
    try:
        wait_for(lambda: any(r["level"] == 3 for r in p.status()[seen:]), STALE_TIMEOUT_S + 15,
                 "the monitor to say STALE", p.all_procs())
        stale = next(r for r in p.status()[seen:] if r["level"] == 3)
        assert "no input" in stale["message"], stale["message"]
        time.sleep(max(0.0, t_down + LINK_DOWN_S - time.time()))
    finally:
        t_up = time.time()
        p.hosts.link_up(HOST_A)
    down_s = t_up - t_down
    seen = len(p.status())
    recovered = lambda: [r for r in _settled(p.status()[seen:]) if r["regime"] == p.regime]  # noqa: E731
    wait_for(lambda: recovered(), 120, f"the monitor to report regime {p.regime} again", p.all_procs())
    back = recovered()[0]
    # no restart: the same processes on both hosts
    assert p.sim.alive() and p.mon.alive() and p.rec.alive()
    p.figures.update(link_down_s=down_s, time_to_stale_s=stale["wall_time"] - t_down,
                     time_to_recovery_s=back["wall_time"] - t_up)
    # the bag: stream a little after the link returned, then close it cleanly
    wait_for(lambda: p.status()[-1]["last_sample_time"] > t_up + 2.0, 60,
             "the monitor to get 2 s of samples after the link returned", p.all_procs())
    assert p.rec.stop(20.0) == 0, p.rec.output()
    k, t0_ns = sample_numbers(p.bag)
    taken = re.search(rf"recorder: closed .*{re.escape(p.ns)}/state (\d+)", p.rec.output())
    assert taken and int(taken.group(1)) == len(k), p.rec.output()[-2000:]   # all it took is in the bag
    assert k == sorted(set(k))                       # none twice, in order
    missing = sorted(set(range(k[-1] + 1)) - set(k))
    assert missing, f"no sample lost in a {down_s:.1f} s outage: the traffic did not cross the link"
    a, b = missing[0], missing[-1]
    assert missing == list(range(a, b + 1))          # one gap; every sample outside it is there
    gap_s = len(missing) / FS
    gap_start = t0_ns * 1e-9 + a / FS                # stamps are the simulator's wall clock
    gap_end = t0_ns * 1e-9 + (b + 1) / FS
    p.figures.update(gap_s=gap_s, samples_lost_outside_gap=0.0, gap_start_after_down_s=gap_start - t_down,
                     gap_end_before_up_s=t_up - gap_end, samples_in_bag=float(len(k)))
    # the gap lies inside the outage (loose: the clocks are one machine's, the load is not known)
    assert t_down - 1.0 <= gap_start and gap_end <= t_up + 1.0, (gap_start - t_down, t_up - gap_end)
    # at least the outage less what the 1000-sample writer history (1 s) can resend is lost
    assert down_s - 1.5 <= gap_s <= down_s + 1.0, gap_s
    # STALE 1.03-1.21 s after the link went down in the runs of docs/RELIABILITY.md §8 (the
    # timeout, then the next 1 Hz status): the timeout plus one status period and a margin
    assert stale["wall_time"] - t_down <= STALE_TIMEOUT_S + 1.5
    # nip-twin bag info lists it
    from nip_twin.cli import main

    capsys.readouterr()
    assert main(["bag", "info", str(p.bag)]) == 0
    out = capsys.readouterr().out
    assert f"gaps: 1 in {p.ns}/state" in out and f"{len(missing)} samples missing" in out, out
    print(out + "broken link: " + ", ".join(f"{k_} {v:.3f}" for k_, v in p.figures.items()))
    p.last_k, p.t0_ns = k[-1], t0_ns
    p.done.add("gap")


def test_the_monitor_host_restarted_finds_the_simulator_again(plant):
    p = plant
    _require(p, "gap")
    for proc in p.side_b:                              # the host goes down: no clean exit
        proc.stop(10.0, sig=signal.SIGKILL)
    t_restart = time.time()
    p.start_side_b(2)
    again = lambda: [r for r in _settled(p.status()) if r["regime"] == p.regime]  # noqa: E731
    wait_for(again, 120, f"the restarted monitor to report regime {p.regime}", p.all_procs())
    p.figures["restart_to_report_s"] = again()[0]["wall_time"] - t_restart
    wait_for(lambda: _flushed_count(p.bag) > 1000, 60, "the restarted recorder to record", p.all_procs(),
             period=0.5)
    assert p.sim.alive()
    assert p.rec.stop(20.0) == 0, p.rec.output()
    k2, t0_2 = sample_numbers(p.bag)
    assert p.sim.stop(20.0) == 0, p.sim.output()
    published = int(re.search(r"published (\d+) samples", p.sim.output()).group(1))
    first = round((t0_2 - p.t0_ns) * FS * 1e-9)       # in the simulator's numbering (its T0)
    assert first > p.last_k                           # the simulator went on: later samples
    assert k2 == list(range(len(k2)))                 # from the first one delivered, none missing
    assert first + k2[-1] < published
    print(f"monitor host restarted: reports regime {p.regime} again {p.figures['restart_to_report_s']:.2f} s "
          f"after the restart; new bag from sample {first} ({len(k2)} samples); the simulator published "
          f"{published}")


def test_where_namespaces_cannot_be_made_the_reason_is_named(monkeypatch):
    """What the module fixture skips with (not root, no `ip`), checked without giving up root."""
    import netns_helpers

    monkeypatch.setattr(netns_helpers.os, "geteuid", lambda: 1000)
    assert netns_helpers.netns_unavailable_reason() == (
        "making network namespaces needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN); euid is 1000")
    monkeypatch.setattr(netns_helpers.shutil, "which", lambda name: None)
    assert netns_helpers.netns_unavailable_reason() == "the `ip` command (iproute2) is not installed"
