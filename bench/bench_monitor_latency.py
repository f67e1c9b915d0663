"""e. Monitor end-to-end latency: a state sample's publish -> the first VibrationStatus that includes it.

Needs the ROS environment (``eval "$(./dev env)"``); without rclpy the rows say so.

* The monitor node is started as its own process the way ``ros2 run nip_twin monitor``
  resolves it (ament index), in a private namespace, input ``state``, ``sample_rate_Hz`` set
  to the input rate, status at its default 10 Hz, no operating point (prediction "none": the
  sample path and the status timer only).
* This process publishes ``NipState`` at 1 kHz and at 10 kHz (a bench publisher, not the
  simulator: the publish wall time of every sample is known exactly), reliable, KEEP_LAST
  1000. Stamps are the grid T0 + k/fs; a side table keeps the wall time (``time.time_ns``)
  taken right before each ``publish``. Statuses are received here on rclpy's EventsExecutor
  (in a thread) with their wall receive time.
* Latency of sample k = receive time of the first status whose ``last_sample_time`` ≥ stamp_k
  minus its publish time; median and p99 over all samples covered by a status. It includes
  the wait for the next status (10 Hz timer: ~50 ms on average), by definition.
* Baselines in the same run: the status period (median interval of the received statuses),
  and the round trip of a raw NipState through DDS to an echo process (this script with
  ``--echo``, rclpy + EventsExecutor, raw subscription re-publishing the bytes) and back.
* Loss: samples the monitor accepted (``samples_accepted`` of the last status) vs published.

ROS isolation: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST and ``ROS_DOMAIN_ID``
to a value from the pid if unset (set your own). Child processes are stopped by their PID.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _common import ROOT, cli, cpu_seconds, finish, node_executable, row, stop_process  # noqa: E402

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(20 + os.getpid() % 70))

BENCH = "e. monitor"


def _pct(a, q):
    import numpy as np

    return float(np.percentile(a, q)) if len(a) else float("nan")


def echo_main(ns):
    """--echo: raw NipState on NS/ping -> the same bytes on NS/pong, until SIGINT/SIGTERM."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from nip_twin_msgs.msg import NipState

    rclpy.init()
    node = rclpy.create_node("bench_echo", namespace=ns)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(NipState, "pong", qos)
    node.create_subscription(NipState, "ping", pub.publish, qos, raw=True)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    ex = EventsExecutor()
    ex.add_node(node)
    print("echo ready", flush=True)
    while not stop:
        ex.spin_once(timeout_sec=0.1)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


class Bench:
    def __init__(self, ns):
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from nip_twin_msgs.msg import NipState, VibrationStatus

        self.NipState = NipState
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("bench_monitor_latency", namespace=ns, context=self.ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.state_pub = self.node.create_publisher(NipState, "state", qos)
        self.ping_pub = self.node.create_publisher(NipState, "ping", qos)
        self.statuses = []   # (recv wall ns, last_sample_time s, samples_accepted)
        self.pongs = []      # (recv wall ns, key ns)
        self.node.create_subscription(VibrationStatus, "vibration_status", self._on_status, 100)
        self.node.create_subscription(NipState, "pong", self._on_pong, qos)
        self.ex = EventsExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._stop:
            self.ex.spin_once(timeout_sec=0.05)

    def _on_status(self, m):
        self.statuses.append((time.time_ns(), m.last_sample_time, m.samples_accepted))

    def _on_pong(self, m):
        t = time.time_ns()
        self.pongs.append((t, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec))

    def wait(self, pred, timeout, what):
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")
            time.sleep(0.05)

    def stream(self, pub, fs, seconds, signal_fn=None):
        """Publish NipState at fs for seconds on the wall schedule; stamps T0 + k/fs (ns).
        Returns (stamps ns, publish wall ns, wall s)."""
        import numpy as np

        n = int(round(fs * seconds))
        stamps = np.empty(n, dtype=np.int64)
        pubt = np.empty(n, dtype=np.int64)
        msg = self.NipState()
        t0_ns = time.time_ns()
        p0 = time.perf_counter()
        h = 1.0 / fs
        for k in range(n):
            # sleep until due, no busy wait (it would take a core from the monitor on 2 cores);
            # a sleep overshoots by ~0.1 ms, late samples then go out at once: the mean rate holds
            d = p0 + k * h - time.perf_counter()
            if d > 0:
                time.sleep(d)
            s = t0_ns + (k * 1_000_000_000) // int(fs)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(s, 1_000_000_000)
            if signal_fn is not None:
                msg.x1 = signal_fn(k * h)
            stamps[k] = s
            pubt[k] = time.time_ns()
            pub.publish(msg)
        return stamps, pubt, time.perf_counter() - p0

    def close(self):
        self._stop = True
        self.thread.join(2)
        self.ex.shutdown()
        self.node.destroy_node()
        import rclpy

        rclpy.shutdown(context=self.ctx)


def measure_round_trip(b, ns, logdir, seconds):
    import numpy as np

    log = open(os.path.join(logdir, "echo.log"), "w")
    echo = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--echo", ns], stdout=log,
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=ROOT)
    try:
        b.wait(lambda: b.ping_pub.get_subscription_count() >= 1 and b.node.count_publishers(f"{ns}/pong") >= 1,
               60, "the echo process")
        b.stream(b.ping_pub, 200.0, 0.5)   # warm-up: DDS matching both ways
        time.sleep(0.5)
        b.pongs.clear()
        stamps, pubt, _ = b.stream(b.ping_pub, 1000.0, seconds)
        time.sleep(1.0)
    finally:
        stop_process(echo)
        log.close()
    sent = dict(zip(stamps.tolist(), pubt.tolist()))
    rtt = np.array([(t - sent[k]) * 1e-6 for t, k in b.pongs if k in sent])
    return rtt, len(stamps)


def measure_monitor(b, ns, logdir, fs, seconds):
    import numpy as np

    log = open(os.path.join(logdir, f"monitor_{int(fs)}.log"), "w")
    mon = subprocess.Popen([node_executable("monitor"), "--ros-args", "-r", f"__ns:={ns}",
                            "-p", f"sample_rate_Hz:={fs}", "-p", "log_period_s:=0.0",
                            "-p", "prediction_worker:=thread"],
                           stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=ROOT)
    try:
        b.statuses.clear()
        b.wait(lambda: b.state_pub.get_subscription_count() >= 1 and len(b.statuses) >= 2, 60,
               "the monitor's subscription and first statuses")
        time.sleep(0.3)
        b.statuses.clear()
        cpu0, w0 = cpu_seconds(mon.pid), time.perf_counter()
        stamps, pubt, pub_wall = b.stream(b.state_pub, fs, seconds,
                                          lambda t: 1e-6 * math.sin(2 * math.pi * 82.0 * t))
        # the statuses that cover the last samples (the queue may still hold some)
        end = time.monotonic() + 10.0
        last = stamps[-1] * 1e-9
        while time.monotonic() < end and not (b.statuses and b.statuses[-1][1] >= last - 1e-7):
            time.sleep(0.05)
        time.sleep(0.3)
        cpu = (cpu_seconds(mon.pid) - cpu0) / (time.perf_counter() - w0)
        alive = mon.poll() is None
    finally:
        stop_process(mon)
        log.close()
    st = np.array([(r, l) for r, l, _ in b.statuses], dtype=float)
    accepted = b.statuses[-1][2] if b.statuses else 0
    recv_ns = st[:, 0]
    covered = np.maximum.accumulate(st[:, 1])
    # first status with last_sample_time >= stamp (stamps as float s; half a sample of slack)
    idx = np.searchsorted(covered, stamps * 1e-9 - 0.25 / fs, side="left")
    ok = idx < len(covered)
    lat_ms = (recv_ns[idx[ok]] - pubt[ok]) * 1e-6
    period_ms = float(np.median(np.diff(recv_ns))) * 1e-6 if len(recv_ns) > 1 else float("nan")
    late = float(np.max((pubt - (pubt[0] + (np.arange(len(pubt)) * 1e9 / fs))) * 1e-6))
    return {"lat_ms": lat_ms, "covered": int(ok.sum()), "published": len(stamps), "accepted": int(accepted),
            "period_ms": period_ms, "cpu": cpu, "alive": alive, "pub_rate": len(stamps) / pub_wall,
            "pub_late_ms": late}


def main(argv=None):
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["--echo"]:
        return echo_main(argv[1])
    ap = cli(__doc__.splitlines()[0], lambda a: a.add_argument("--seconds", type=float, default=12.0,
                                                               help="input seconds per rate (default 12)"))
    args = ap.parse_args(argv)
    secs = 4.0 if args.quick else args.seconds
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    try:
        import rclpy  # noqa: F401
        from nip_twin_msgs.msg import VibrationStatus  # noqa: F401
    except ImportError as exc:
        reason = f"not measured: no ROS environment ({exc}); run after eval \"$(./dev env)\""
        rows = [row(BENCH, "end-to-end latency, state publish → status including it, median / p99, 1 kHz input",
                    "not measured", "ms", note=reason),
                row(BENCH, "end-to-end latency, median / p99, 10 kHz input", "not measured", "ms", note=reason)]
        finish(args, rows)
        return
    ns = f"/bench_mon{os.getpid()}"
    rows = []
    with tempfile.TemporaryDirectory() as logdir:
        b = Bench(ns)
        try:
            rtt, n_ping = measure_round_trip(b, ns, logdir, 2.0 if args.quick else 3.0)
            res = {fs: measure_monitor(b, ns, logdir, fs, secs) for fs in (1000.0, 10000.0)}
        finally:
            b.close()
    rtt_med, rtt_p99 = _pct(rtt, 50), _pct(rtt, 99)
    rows.append(row(BENCH, "baseline: DDS round trip of a raw NipState, bench → echo process → bench, "
                    "median / p99 (1 kHz)", f"{rtt_med:.3g} / {rtt_p99:.3g}", "ms",
                    note=f"{len(rtt)} of {n_ping} returned; rclpy + EventsExecutor both ends; load {load}"))
    for fs, r in res.items():
        lat = r["lat_ms"]
        med, p99 = _pct(lat, 50), _pct(lat, 99)
        tag = "1 kHz" if fs == 1000.0 else "10 kHz"
        note = (f"bench publisher at {tag} (achieved {r['pub_rate']:.0f}/s, max lateness {r['pub_late_ms']:.1f} ms); "
                f"monitor accepted {r['accepted']} of {r['published']} published, {r['covered']} covered by a status; "
                f"monitor CPU {100 * r['cpu']:.0f} % of a core; p99/RTT p99 {p99 / rtt_p99:.3g}; load at start {load}")
        if not r["alive"]:
            note += "; MONITOR EXITED during the run"
        figure = ("end-to-end latency, state publish → status including it, median / p99, 1 kHz input"
                  if fs == 1000.0 else "end-to-end latency, median / p99, 10 kHz input")
        rows.append(row(BENCH, figure, f"{med:.3g} / {p99:.3g}", "ms",
                        baseline="status period (received, median)", baseline_value=r["period_ms"],
                        ratio=med / r["period_ms"], note=note + "; ratio: median / status period"))
    finish(args, rows, {fs: {k: v for k, v in r.items() if k != "lat_ms"} for fs, r in res.items()})


if __name__ == "__main__":
    main()
