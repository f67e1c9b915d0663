"""j. Monitor ingest at 10 kHz: the node's sample path, gathered into blocks vs message by message.

    python bench/bench_monitor_ingest.py [--seconds 10] [--json PATH] [--quick]

No ROS: the part of the monitor node's callback that the feed changes, in this process, on
prepared samples (DDS, the message conversion and the status messages are bench g's,
bench/bench_plant_monitors.py). Two feeds of the same :class:`nip_twin.monitor.VibrationMonitor`:

* baseline — message by message, as the node fed its core before :mod:`nip_twin.nodes._feed`
  (``add_sample`` per one-sample message, ``add_block`` per block message; the estimator runs
  blocks of ≤ 200 samples through its per-sample Python loop);
* gathered — :class:`nip_twin.nodes._feed.CoalescedFeed` (its default ``BLOCK_SAMPLES``), flushed
  before every status as the node does.

Input: 10 kHz (``--seconds`` of it), a growing 80 Hz oscillation (σ = +0.2 1/s, 10 µm) with
0.1 µm noise, and the irregular samples a plant sends: 37 samples lost (a gap), 5 NaN values,
a duplicated stamp and 1500 samples whose stamps jump 0.2 s back (out of order, then the core's
restart). Messages of one sample and of 10 ms (100 samples); a status (``core.status``) every
0.1 s of input, on a clock driven by the stamps (arrival = stamp), so both feeds see the same
times. Timed: CPU of this process per second of input (% of a core at real time), signal x1,
best of repeats. Checked: every status of the two feeds identical to the last bit (their
``repr``: every float round-trips), for signal x1 and for x1 − x2 with the live innovation
(:mod:`nip_twin.replay.live`, default parameters at 1000 m/min) — the baseline then feeds the
innovation the arrays the node built per message before (``add_block`` of one sample).

Also the live innovation's own per-sample call (``add_sample`` against the one-sample arrays
the node passed before). Where rclpy imports (``eval "$(./dev env)"``), also the message conversion the subscription does
before the callback (``rclpy.serialization.deserialize_message``, CPU per message): one
``WrenchStamped`` per sample against one ``NipStateBatch`` of 100 samples, both at 10 kHz of
samples — what the gathering cannot remove for one message per sample.
"""

from __future__ import annotations

import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _common import best_of, cli, finish, row  # noqa: E402

BENCH = "j. monitor ingest"
FS = 10000.0


def stream(seconds, fs=FS, seed=3):
    """(t [s], x [m]) with the irregularities of the module docstring."""
    import numpy as np

    n = int(round(seconds * fs))
    k = np.arange(n, dtype=float)
    rng = np.random.default_rng(seed)
    x = 1e-5 * np.exp(0.2 * k / fs) * np.sin(2 * math.pi * 80.0 * k / fs) + 1e-7 * rng.standard_normal(n)
    t = 1.7e9 + k / fs
    keep = np.ones(n, dtype=bool)
    keep[int(0.3 * n):int(0.3 * n) + 37] = False             # lost in transport
    x[int(0.5 * n):int(0.5 * n) + 5] = np.nan                # non-finite values
    t[int(0.6 * n) + 1] = t[int(0.6 * n)]                    # a duplicated stamp
    j = int(0.8 * n)
    t[j:j + 1500] -= 0.2                                      # out of order (a bag restarted)
    return t[keep], x[keep]


class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def run(t, x, per_msg, gathered, signal="x1", params=None):
    """Feed (t, x) in messages of ``per_msg`` samples; the list of status reprs (one per
    0.1 s of stamps) and the innovation's final (rms, ratio, revolutions) or None."""
    import numpy as np

    from nip_twin.monitor import VibrationMonitor
    from nip_twin.nodes._feed import CoalescedFeed
    from nip_twin.replay.live import attach

    clock = _Clock()
    core = VibrationMonitor(signal, FS, clock=clock, worker_mode="thread")
    live = attach(core, signal, FS, samples=False) if signal == "x1_minus_x2" else None
    if live is not None and params is not None:
        live.set_parameters(params)
    feed = CoalescedFeed(core, also=live, clock=clock) if gathered else None
    out = []
    next_status = t[0] + 0.1
    tl, xl = t.tolist(), x.tolist()
    for i in range(0, t.size, per_msg):
        clock.now = tl[i]
        if per_msg == 1:
            if feed is not None:
                feed.add_sample(tl[i], xl[i], False)
            else:
                core.add_sample(tl[i], xl[i], False)
                if live is not None:     # the node's per-sample innovation before: arrays of one
                    live.add_block(np.array([tl[i]], dtype=float), np.array([xl[i]], dtype=float))
        else:
            tb, xb = t[i:i + per_msg], x[i:i + per_msg]
            (feed or core).add_block(tb, xb, None)
            if live is not None and feed is None:
                live.add_block(tb, xb)
        if tl[min(i + per_msg, t.size) - 1] >= next_status:
            next_status += 0.1
            if feed is not None:
                feed.flush()
            out.append(repr(core.status(now=clock.now)))
    if feed is not None:
        feed.flush()
    out.append(repr(core.status(now=clock.now)))
    core.close()
    inn = None if live is None else (live.innovation_rms, live.innovation_ratio, live.revolutions)
    return out, inn


def main(argv=None):
    args = cli(__doc__.splitlines()[0],
               lambda a: a.add_argument("--seconds", type=float, default=10.0)).parse_args(argv)
    from nip_twin.params import NipParameters

    secs = min(args.seconds, 3.0) if args.quick else args.seconds
    repeat = 1 if args.quick else 3
    t, x = stream(secs)
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    rows, extra = [], {"load_at_start": load}
    for gathered in (False, True):     # first use (imports, filters' set-up) out of the timings
        run(t[:3000], x[:3000], 100, gathered)
    for per_msg, label in ((100, "10 ms blocks (100 samples a message)"), (1, "one sample a message")):
        base = best_of(lambda: run(t, x, per_msg, False), repeat)
        new = best_of(lambda: run(t, x, per_msg, True), repeat)
        same = sum(a == b for a, b in zip(base.out[0], new.out[0]))
        n = len(base.out[0])
        rows.append(row(BENCH, f"monitor core fed at 10 kHz, {label}, gathered into blocks (CoalescedFeed)",
                        100 * new.cpu / secs, "% of a core",
                        baseline="the same fed message by message (before)", baseline_value=100 * base.cpu / secs,
                        goal="", note=f"statuses identical to the last bit: {same} of {n}"
                                      f"{'' if same == n and len(new.out[0]) == n else ' — DIFFERENT'}; "
                                      f"{secs:g} s of input, signal x1, CPU time best of {repeat}; load at start {load}"))
        extra[f"x1_{per_msg}"] = {"identical": same, "statuses": n}
    p = NipParameters.default().with_values(speed_mpm=1000.0)
    for per_msg in (100, 1):
        a, ia = run(t, x, per_msg, False, "x1_minus_x2", p)
        b, ib = run(t, x, per_msg, True, "x1_minus_x2", p)
        same = sum(u == v for u, v in zip(a, b))
        ok = same == len(a) == len(b) and repr(ia) == repr(ib)
        rows.append(row(BENCH, f"x1 − x2 with the live innovation, {per_msg} sample(s) a message: statuses and "
                        "innovation identical to the message-by-message feed", same, "statuses",
                        baseline="statuses compared", baseline_value=len(a),
                        note=f"innovation rms {ia[0]:.6g} m vs {ib[0]:.6g} m, ratio {ia[1]:.6g} vs {ib[1]:.6g}, "
                             f"{ia[2]} vs {ib[2]} revolutions: {'identical' if ok else 'DIFFERENT'}"))
        extra[f"x1_minus_x2_{per_msg}"] = {"identical": same, "statuses": len(a), "innovation": [ia, ib], "ok": ok}
    w_new, w_old = _innovation_per_sample(t, x, p, repeat)
    rows.append(row(BENCH, "live innovation at 10 kHz, one sample a message: add_sample", 100 * w_new / secs,
                    "% of a core", baseline="add_block of one-sample arrays (the node's call before)",
                    baseline_value=100 * w_old / secs,
                    note="x1 − x2, default parameters at 1000 m/min, the revolutions included in both"))
    conv = _conversion(repeat)
    if conv:
        (w_us, b_us) = conv
        rows.append(row(BENCH, "message conversion (rclpy deserialize_message) at 10 kHz, one WrenchStamped per sample",
                        w_us * 1e-6 * FS * 100, "% of a core", baseline="the same, NipStateBatch blocks of 100 samples",
                        baseline_value=b_us * 1e-6 * FS / 100 * 100,
                        note=f"{w_us:.1f} µs per WrenchStamped, {b_us:.1f} µs per NipStateBatch of 100 x1; "
                             "before the node's callback, in rclpy"))
    finish(args, rows, extra)


def _innovation_per_sample(t, x, params, repeat):
    """CPU s of LiveInnovation fed (t, x) one sample at a time: (add_sample, add_block of one)."""
    import numpy as np

    from nip_twin.replay.live import LiveInnovation

    tl, xl = t.tolist(), x.tolist()

    def feed(one_array):
        live = LiveInnovation(FS)
        live.set_parameters(params)
        if one_array:
            for a, b in zip(tl, xl):
                live.add_block(np.array([a], dtype=float), np.array([b], dtype=float))
        else:
            for a, b in zip(tl, xl):
                live.add_sample(a, b)
        return live.revolutions

    new, old = best_of(lambda: feed(False), repeat), best_of(lambda: feed(True), repeat)
    assert new.out == old.out
    return new.cpu, old.cpu


def _conversion(repeat):
    """(µs per WrenchStamped, µs per NipStateBatch of 100) deserialised, or None without rclpy."""
    try:
        from geometry_msgs.msg import WrenchStamped
        from rclpy.serialization import deserialize_message, serialize_message

        from nip_twin_msgs.msg import NipStateBatch
    except ImportError:
        return None
    b = NipStateBatch()
    b.sample_period = 1e-4
    b.x1 = [1e-5 * math.sin(0.05 * k) for k in range(100)]
    out = []
    for m, n in ((WrenchStamped(), 20000), (b, 2000)):
        raw, cls = serialize_message(m), type(m)
        timed = best_of(lambda: [deserialize_message(raw, cls) for _ in range(n)], repeat)
        out.append(timed.cpu / n * 1e6)
    return tuple(out)


if __name__ == "__main__":
    main()
