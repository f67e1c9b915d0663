"""g. Plant monitors: batched input at 10 kHz, and N nips at 2.5 kHz each on this machine.

    python bench/bench_plant_monitors.py [--seconds 10] [--json PATH] [--quick] [--no-nips]

Needs the ROS environment (``eval "$(./dev env)"``); without rclpy the rows say so.
``--no-nips``: the idle and 10 kHz rows only (about 3 min), not the N-nips search.

Design: one monitor *process* per nip (``ros2 run nip_twin monitor`` in its own namespace),
not one process with N inputs: a Python process runs its callbacks on one core (the GIL),
so N inputs in one process would share one core, while N processes use every core the
machine has, and one nip's failure does not stop the others. The cost per nip is then the
monitor process's CPU time (from /proc) over the wall time of the run.

* Inputs, published from this process (rclpy, EventsExecutor thread for the statuses) on the
  wall schedule, stamps on the exact grid: ``per_sample`` — one ``WrenchStamped`` per
  sample (``input:=generic``, ``signal_field:=wrench.force.z``); ``batch`` —
  ``NipStateBatch`` blocks of 10 ms (``input:=state_batch``); ``array`` — a foreign DAQ
  block, ``std_msgs/Float64MultiArray`` ``data`` of 10 ms, no header (``input:=generic``,
  time from the receive time, the block's spacing kept). Signal: an 80 Hz sine.
* Monitors: ``sample_rate_Hz`` = the input rate, status at the default 10 Hz (the status
  latency is one status period: ``status_rate_Hz``), no operating point (no prediction: the
  input path and the status timer only), ``prediction_worker:=thread``.
* Baseline (same run): an idle monitor (no input) over the same wall time; ratio = CPU per
  nip / idle CPU. At 10 kHz, the per-sample input is the baseline of the batched ones.
* Loss: a nip holds when its last status counts every published sample accepted and none
  missing, and the publisher kept its schedule (within 10 %). "Largest N without loss": the
  largest N tried at which every nip held. Whether held or not, a run also says whether every
  loss was counted (accepted + ``samples_missing`` = published: issue 22 item 3).
* CPU window: from the first published sample until the last status counts every sample
  (accepted or missing), or until it has not moved for 2 s (at most 20 s after the stream).
* The load average at the start of each run is in its row (the machine is shared).

ROS isolation: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST and ``ROS_DOMAIN_ID``
to a value from the pid if unset. Child processes are stopped by their PID.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _common import ROOT, cpu_seconds, finish, node_executable, ros_bench_start, row, stop_process  # noqa: E402
from bench_monitor_latency import Bench  # noqa: E402

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(20 + os.getpid() % 70))

BENCH = "g. plant monitors"
BLOCK_S = 0.01         # s of samples per block message (10 kHz rows: also 0.05)
MONITOR_ARGS = {"per_sample": ["-p", "input:=generic", "-p", "input_topic:=load_cell", "-p", "signal_field:=wrench.force.z",
                               "-p", "signal:=force"],
                "batch": ["-p", "input:=state_batch", "-p", "signal:=x1"],
                "array": ["-p", "input:=generic", "-p", "input_topic:=daq", "-p", "signal_field:=data",
                          "-p", "signal:=x1", "-p", "time_source:=receive"]}
TOPIC = {"per_sample": "load_cell", "batch": "state_batch", "array": "daq"}


class Feeder(Bench):
    """Publishers and status subscriptions of N namespaces, in this process (the spin
    thread, ``wait`` and ``close``: bench_monitor_latency's)."""

    def __init__(self, namespaces, mode):
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from nip_twin_msgs.msg import VibrationStatus

        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(f"bench_plant_{os.getpid()}", context=self.ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.cls = self._msg_class(mode)
        self.pubs = [self.node.create_publisher(self.cls, f"{ns}/{TOPIC[mode]}", qos) for ns in namespaces]
        self.last = {ns: None for ns in namespaces}
        for ns in namespaces:
            self.node.create_subscription(VibrationStatus, f"{ns}/vibration_status",
                                          lambda m, ns=ns: self.last.__setitem__(ns, m), 10)
        self.ex = EventsExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    @staticmethod
    def _msg_class(mode):
        if mode == "per_sample":
            from geometry_msgs.msg import WrenchStamped
            return WrenchStamped
        if mode == "batch":
            from nip_twin_msgs.msg import NipStateBatch
            return NipStateBatch
        from std_msgs.msg import Float64MultiArray
        return Float64MultiArray

    def stream(self, mode, fs, seconds, block_s=BLOCK_S):
        """Publish ``seconds`` of an 80 Hz sine at ``fs`` on every topic, blocks of ``block_s``;
        returns (samples per topic, wall s)."""
        import numpy as np

        per = int(round(fs * block_s)) if mode != "per_sample" else max(1, int(round(fs * 0.004)))
        h_ns = int(round(1e9 / fs))
        n_ticks = int(round(seconds * fs / per))
        msg = self.cls()
        t0_ns = time.time_ns()
        p0 = time.perf_counter()
        k = 0
        for tick in range(n_ticks):
            d = p0 + tick * per / fs - time.perf_counter()
            if d > 0:
                time.sleep(d)
            ts = t0_ns + (k + np.arange(per)) * h_ns
            x = 1e-5 * np.sin(2 * math.pi * 80.0 * (ts - t0_ns) * 1e-9)
            if mode == "per_sample":
                for s, v in zip(ts.tolist(), x.tolist()):
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(s, 1_000_000_000)
                    msg.wrench.force.z = 45000.0 + 1e8 * v
                    for pub in self.pubs:
                        pub.publish(msg)
            elif mode == "batch":
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ts[0]), 1_000_000_000)
                msg.sample_period = h_ns * 1e-9
                msg.x1 = x.tolist()
                for pub in self.pubs:
                    pub.publish(msg)
            else:
                msg.data = x.tolist()
                for pub in self.pubs:
                    pub.publish(msg)
            k += per
        return k, time.perf_counter() - p0


def run(mode, n, fs, seconds, logdir, idle=False, block_s=BLOCK_S):
    """N monitors fed at fs each (or idle); per-nip CPU share, loss, publisher rate."""
    tag = f"{mode}_{n}_{int(fs)}_{int(block_s * 1e3)}ms{'_idle' if idle else ''}"
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    namespaces = [f"/bpm{os.getpid()}_{tag}_{i}" for i in range(n)]
    procs = []
    for i, ns in enumerate(namespaces):
        log = open(os.path.join(logdir, f"{tag}_{i}.log"), "w")
        p = subprocess.Popen([node_executable("monitor"), "--ros-args", "-r", f"__ns:={ns}",
                              "-p", f"sample_rate_Hz:={fs}", "-p", "log_period_s:=0.0", "-p", "prediction_worker:=thread",
                              "-p", "queue_depth:=20000", *MONITOR_ARGS[mode]],
                             stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=ROOT)
        p._log = log
        procs.append(p)
    f = Feeder(namespaces, mode)
    try:
        f.wait(lambda: all(p.get_subscription_count() >= 1 for p in f.pubs) and all(f.last.values()), 180,
               f"{n} monitors subscribed and reporting")
        time.sleep(1.0)
        cpu0 = [cpu_seconds(p.pid) for p in procs]
        w0 = time.perf_counter()
        if idle:
            time.sleep(seconds)
            sent, wall = 0, seconds
        else:
            sent, wall = f.stream(mode, fs, seconds, block_s)
            end = time.monotonic() + 20.0     # the last samples (lost ones never come)
            seen, moved = None, time.monotonic()
            while time.monotonic() < end and time.monotonic() - moved < 2.0:
                now = [(m.samples_accepted, m.samples_missing) for m in f.last.values()]
                if all(a + b >= sent for a, b in now):
                    break
                if now != seen:
                    seen, moved = now, time.monotonic()
                time.sleep(0.05)
        cpu = [(cpu_seconds(p.pid) - c) / (time.perf_counter() - w0) for p, c in zip(procs, cpu0)]
        time.sleep(0.3)
        last = list(f.last.values())
    except RuntimeError as exc:
        last, cpu, sent, wall = list(f.last.values()), [math.nan] * n, -1, seconds
        print(f"{tag}: {exc}", file=sys.stderr)
    finally:
        f.close()
        for p in procs:
            stop_process(p)
    held = [m is not None and m.samples_accepted == sent and m.samples_missing == 0 for m in last]
    counted = [m is not None and m.samples_accepted + m.samples_missing == sent for m in last]
    on_time = sent > 0 and wall <= 1.1 * seconds
    return {"cpu": sum(cpu) / n, "cpu_total": sum(cpu), "held": sum(held), "counted": sum(counted), "n": n,
            "sent": sent, "wall": wall, "on_time": on_time, "ok": all(held) and (idle or on_time),
            "accepted": [m.samples_accepted if m else 0 for m in last],
            "missing": [m.samples_missing if m else 0 for m in last], "load": load}


def _loss_text(r):
    """Accepted / missing of the first nip, and whether every loss was counted."""
    a, m = r["accepted"][0], r["missing"][0]
    if a == r["sent"] and not m:
        return f"{a} of {r['sent']} samples accepted"
    if a + m > r["sent"]:       # stamps from the receive time: a late block looks like a gap
        verdict = f"{a + m - r['sent']} more than sent (receive-time stamps: a late block reads as a gap)"
    else:
        verdict = "every loss counted" if r["counted"] == r["n"] else "NOT all counted"
    return f"{a} of {r['sent']} samples accepted, {m} counted missing (transport loss): {verdict}"


def main(argv=None):
    if "--no-nips" in (argv if argv is not None else sys.argv[1:]):   # the 10 kHz rows only (~3 min)
        argv = [a for a in (argv if argv is not None else sys.argv[1:]) if a != "--no-nips"]
        no_nips = True
    else:
        no_nips = False
    args, secs, load, why_not = ros_bench_start(__doc__, 10.0, argv)
    if why_not:
        finish(args, [row(BENCH, "plant monitors", "not measured", "", note=why_not)])
        return
    rows, extra = [], {}
    with tempfile.TemporaryDirectory() as logdir:
        idle = run("batch", 1, 2500.0, secs, logdir, idle=True)
        base = idle["cpu"]
        extra["idle"] = idle
        rows.append(row(BENCH, "baseline: an idle monitor process (no input, status at 10 Hz)", 100 * base,
                        "% of a core", note=f"load at start {idle['load']}"))
        r10 = {m: run(m, 1, 10000.0, secs, logdir) for m in ("per_sample", "batch", "array")}
        r10["batch_50ms"] = run("batch", 1, 10000.0, secs, logdir, block_s=0.05)
        extra["10kHz"] = r10
        r = r10["per_sample"]
        rows.append(row(BENCH, "monitor CPU at 10 kHz, one WrenchStamped per sample", 100 * r["cpu"], "% of a core",
                        baseline="idle monitor CPU", baseline_value=100 * base,
                        goal="every sample accepted or its loss counted",
                        note=f"{_loss_text(r)}; publisher {r['sent'] / r['wall']:.0f}/s; load at start {r['load']}"))
        for m, label in (("batch", "NipStateBatch blocks of 10 ms"), ("batch_50ms", "NipStateBatch blocks of 50 ms"),
                         ("array", "Float64MultiArray data blocks of 10 ms, receive time")):
            r = r10[m]
            rows.append(row(BENCH, f"monitor CPU at 10 kHz, batched input ({label})", 100 * r["cpu"], "% of a core",
                            baseline="the same at 10 kHz, one WrenchStamped per sample",
                            baseline_value=100 * r10["per_sample"]["cpu"], goal="≤ 10 %",
                            note=f"{_loss_text(r)}, publisher {r['sent'] / r['wall']:.0f}/s; "
                                 f"load at start {r['load']}"))
        for mode, ns_list in () if no_nips else (("batch", (1, 4, 8, 12)), ("per_sample", (1, 2, 4, 6))):
            results = []
            for n in ([1, 2] if args.quick else ns_list):
                r = run(mode, n, 2500.0, secs, logdir)
                results.append(r)
                print(f"{mode} N={n}: {100 * r['cpu']:.1f} % per nip, held {r['held']}/{n}, losses counted "
                      f"{r['counted']}/{n}, load at start {r['load']}, publisher "
                      f"{r['sent'] / max(r['wall'], 1e-9):.0f}/s per topic", file=sys.stderr, flush=True)
                if not r["ok"]:
                    break
            extra[f"N_{mode}"] = results
            good = [r["n"] for r in results if r["ok"]]
            table = ", ".join(f"N={r['n']}: {100 * r['cpu']:.1f} %/nip, {r['held']}/{r['n']} held"
                              f"{'' if r['held'] == r['n'] else ' (losses counted: ' + str(r['counted']) + '/' + str(r['n']) + ')'}"
                              f"{'' if r['on_time'] else ', publisher late'} (load {r['load']})" for r in results)
            label = "NipStateBatch 10 ms blocks" if mode == "batch" else "one WrenchStamped per sample"
            best = max(good) if good else 0
            r_best = next((r for r in results if r["n"] == best), results[0])
            rows.append(row(BENCH, f"nips at 2.5 kHz each without loss on this machine ({label}), one monitor "
                            "process per nip", best, "nips", baseline="idle monitor CPU", baseline_value=100 * base,
                            ratio=(r_best["cpu"] / base) if base > 0 else None,
                            note=f"{table}; ratio: CPU per nip at the largest N / idle; largest N tried "
                                 f"{results[-1]['n']}; load at the start of the bench {load}"))
    finish(args, rows, extra)


if __name__ == "__main__":
    main()
