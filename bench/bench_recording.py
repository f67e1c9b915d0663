"""f. Recording: messages per second the recorder node writes with no loss (published vs recorded).

Needs the ROS environment (``eval "$(./dev env)"``); without rclpy the rows say so.

* The recorder and the simulator are started as their own processes the way ``ros2 run
  nip_twin ...`` resolves them (ament index), in a private namespace; the recorder first
  (``topics:=[state,contact_force,operating_point]``, bag in a temporary directory), then the
  simulator.
* 1× : the simulator at its defaults (1 kHz: ``state`` + ``contact_force`` = 2000 msg/s).
  10×: the same simulator with ``sample_rate_Hz:=10000`` (one 1e-4 s integration step per
  sample; 20000 msg/s) — the simulator itself, not a bench publisher or a replay.
* After ``--seconds`` of samples the simulator is stopped (SIGINT; its final report gives the
  published count), then the recorder (SIGTERM: it drains, closes the bag). The bag is read
  back with rosbags (``rosbags.rosbag2.Reader``); each message's header stamp is read from its
  CDR bytes. Stamps are exactly T0 + k/fs, so every sample k between the first and the last
  recorded one was published: recorded vs expected in that window is the loss the recorder
  (or DDS to it) caused. Samples before DDS matched the recorder (volatile topics) and the
  tail a publishing process's exit drops (docs/bags.md) are outside the window; the
  simulator's own "published N" is given beside it.
* Rates: the window lasts (expected samples per topic) / (the simulator's achieved sample rate,
  from its final report) seconds of wall time; published rate (the baseline, same run) =
  2 topics × achieved rate; recorded rate = recorded messages / window. (The receive-time span
  of the bag is shorter when the recorder drains a backlog after a slow start; it is printed.)
"""

from __future__ import annotations

import os
import re
import signal
import struct
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _common import ROOT, cli, cpu_seconds, finish, node_executable, row  # noqa: E402
from nip_twin.nodes._process import NodeProcess  # noqa: E402

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(20 + os.getpid() % 70))

BENCH = "f. recording"


def _start(exe, args, log_path) -> NodeProcess:
    return NodeProcess(exe, ["--ros-args", *args], log_path, cwd=ROOT)


def _wait(pred, timeout, what):
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.1)


def read_bag(bag):
    """{topic: (stamps ns list, log_time ns list)} via rosbags; stamp from the CDR header."""
    from rosbags.rosbag2 import Reader

    out = {}
    with Reader(bag) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        for conn, log_ns, raw in r.messages():
            sec, nsec = struct.unpack_from("<iI", raw, 4)   # CDR LE: 4-byte encapsulation, then Header.stamp
            s, t = out.setdefault(conn.topic, ([], []))
            s.append(sec * 1_000_000_000 + nsec)
            t.append(log_ns)
    return out, counts


def run_rate(ns, tmp, fs, seconds):
    bag = os.path.join(tmp, f"bag_{int(fs)}")
    rec = _start("recorder", ["-r", f"__ns:={ns}", "-p", f"bag:={bag}",
                              "-p", "topics:=[state,contact_force,operating_point]"],
                 os.path.join(tmp, f"rec_{int(fs)}.log"))
    sim = None
    try:
        _wait(lambda: "recording [" in rec.output(), 30, "recorder start")
        sim = _start("simulator", ["-r", f"__ns:={ns}", "-p", f"sample_rate_Hz:={fs}"],
                     os.path.join(tmp, f"sim_{int(fs)}.log"))
        time.sleep(2.5)   # simulator start-up (numba warm start ~1.5 s); the window is set by the stamps
        t0 = time.monotonic()
        c_rec0, c_sim0 = cpu_seconds(rec.pid), cpu_seconds(sim.pid)
        time.sleep(seconds)
        dt = time.monotonic() - t0
        cpu_rec, cpu_sim = (cpu_seconds(rec.pid) - c_rec0) / dt, (cpu_seconds(sim.pid) - c_sim0) / dt
        rc_sim = sim.stop(10.0)
        sim_out = sim.output()
        sim = None
        rc_rec = rec.stop(30.0, signal.SIGTERM)
    finally:
        if sim is not None:
            sim.stop(10.0)
        if rec.alive():
            rec.stop(30.0, signal.SIGTERM)
    rec_out = rec.output()
    m = re.search(r"published (\d+) samples in ([\d.]+) s of schedule: ([\d.]+) Hz", sim_out)
    published = int(m.group(1)) if m else None
    achieved = float(m.group(3)) if m else float("nan")
    data, counts = read_bag(bag)
    recorded = expected = 0
    first = last = None
    holes = {}
    per_topic = {}
    for kind in ("state", "contact_force"):
        stamps, logs = data.get(f"{ns}/{kind}", ([], []))
        if not stamps:
            holes[kind] = None
            continue
        step = 1e9 / fs
        k = sorted({round((s - stamps[0]) / step) for s in stamps})
        exp = k[-1] - k[0] + 1
        holes[kind] = exp - len(k)
        per_topic[kind] = (len(stamps), exp, len(stamps) - len(k))
        recorded += len(stamps)
        expected += exp
        first = min(logs) if first is None else min(first, min(logs))
        last = max(logs) if last is None else max(last, max(logs))
    span = (last - first) * 1e-9 if first is not None else float("nan")
    return {"fs": fs, "recorded": recorded, "expected": expected, "span_s": span, "holes": holes,
            "per_topic": per_topic, "published_samples": published, "sim_rate_Hz": achieved,
            "cpu_rec": cpu_rec, "cpu_sim": cpu_sim, "rc_sim": rc_sim, "rc_rec": rc_rec,
            "counts_metadata": counts, "sim_tail": sim_out.strip().splitlines()[-1:] if sim_out else [],
            "rec_tail": rec_out.strip().splitlines()[-1:] if rec_out else []}


def main(argv=None):
    ap = cli(__doc__.splitlines()[0], lambda a: a.add_argument("--seconds", type=float, default=12.0,
                                                               help="seconds of simulator output per rate"))
    args = ap.parse_args(argv)
    secs = 4.0 if args.quick else args.seconds
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    try:
        import rclpy  # noqa: F401
        import rosbags  # noqa: F401
        node_executable("recorder")
    except Exception as exc:
        reason = f"not measured: no ROS environment ({exc}); run after eval \"$(./dev env)\""
        rows = [row(BENCH, "messages/s recorded with no loss (published vs recorded), 1 kHz", "not measured",
                    "msg/s", note=reason),
                row(BENCH, "messages/s recorded with no loss, 10 kHz (10× the default rate)", "not measured",
                    "msg/s", note=reason)]
        finish(args, rows)
        return
    ns = f"/bench_rec{os.getpid()}"
    rows, extra = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for fs, figure in ((1000.0, "messages/s recorded with no loss (published vs recorded), 1 kHz"),
                           (10000.0, "messages/s recorded with no loss, 10 kHz (10× the default rate)")):
            r = run_rate(ns + f"_{int(fs)}", tmp, fs, secs)
            extra[str(int(fs))] = r
            lost = r["expected"] - r["recorded"]
            # window in wall time: the expected samples per topic at the simulator's achieved rate
            window = (r["expected"] / 2.0) / r["sim_rate_Hz"]
            rec_rate = r["recorded"] / window
            pub_rate = r["expected"] / window
            value = rec_rate if lost == 0 else f"loss: {rec_rate:.0f} of {pub_rate:.0f}"
            pt = "; ".join(f"{k} {n}/{e}" + (f" ({d} dup)" if d else "") for k, (n, e, d) in r["per_topic"].items())
            note = (f"simulator sample_rate_Hz {fs:g} (achieved {r['sim_rate_Hz']:.0f} Hz, published "
                    f"{r['published_samples']} samples per topic); recorded/expected in the window {r['recorded']}/"
                    f"{r['expected']} ({pt}), {window:.1f} s at the achieved rate ({r['span_s']:.1f} s of receive time); lost {lost} "
                    f"({100.0 * lost / max(r['expected'], 1):.2g} %); CPU recorder {100 * r['cpu_rec']:.0f} %, "
                    f"simulator {100 * r['cpu_sim']:.0f} % of a core; load at start {load}")
            rows.append(row(BENCH, figure, value, "msg/s", baseline="published rate, same window",
                            baseline_value=pub_rate, ratio=rec_rate / pub_rate, note=note))
    finish(args, rows, extra)


if __name__ == "__main__":
    main()
