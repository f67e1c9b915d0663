"""Soak (issue 8, case 6): simulator + monitor + recorder together as real processes, with a
light probe in the test process, under the same bounds at two lengths:

* ``[short]``, 45 s (slow tier: the CI budget, see its parameter): start-up, warm-up, drift, overruns, a complete bag,
  a healthy monitor; its memory bound only catches leaks of ~200 B a sample or more.
* ``[long]``, ``NIP_TWIN_SOAK_S`` seconds (default 600, about 11 min; marked ``slow``: the
  slow tier ``./dev test --slow`` runs it): the memory bound catches ~20 B a sample.
  Another length: ``NIP_TWIN_SOAK_S=120 ./dev test --slow tests/ros/test_soak.py -s -q``.
"""
from __future__ import annotations

import array
import collections
import os
import re
import signal
import statistics
import struct
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ros_helpers import REPO_ROOT, unique_namespace  # noqa: E402

from nip_twin import bags  # noqa: E402

CONFIG = os.path.join(REPO_ROOT, "config", "nip.yaml")
SOAK_S = float(os.environ.get("NIP_TWIN_SOAK_S", "600"))   # the slow tier's soak
#: The default tier's soak: past the warm-up (10 s) and past the ~35 s where the decaying
#: start falls below the estimator's floor (see the regime assertion), same bounds.
SHORT_SOAK_S = 45.0
FS = 1000.0
PERIOD_NS = 1_000_000                    # one sample period at 1 kHz
STATUS_RATE_HZ = 10.0                    # monitor default status_rate_Hz
RSS_EVERY_S = 5.0

# ---- bounds (why: see the test's docstring) ----
RSS_GROWTH_MB = 10.0                      # per process (tree), warm-up -> end
DRIFT_MS = 1.0                            # one sample period
OVERRUN_FRACTION = 0.20                   # of all samples published
RATE_TOLERANCE = 1e-4                     # achieved rate vs 1000 Hz over the whole schedule
MISSED_FIRST_MAX = 5000                   # samples before the recorder's subscription matched
STATUS_GAP_S = 1.0                        # longest gap between two VibrationStatus messages


def _rss_kb(pid: int) -> int:
    """VmRSS [kB] of one process (0 if it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError):
        pass
    return 0


def _children(pid: int) -> list[int]:
    out = []
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children") as f:
                out += [int(c) for c in f.read().split()]
    except (FileNotFoundError, ProcessLookupError):
        pass
    return out


def _tree_rss_kb(pid: int) -> tuple[int, int]:
    """(RSS of the process, RSS of all its descendants) [kB]."""
    own, kids, todo = _rss_kb(pid), 0, _children(pid)
    while todo:
        c = todo.pop()
        kids += _rss_kb(c)
        todo += _children(c)
    return own, kids


def _cpu_s(pid: int) -> float:
    """User + system CPU time [s] of one process and its waited-for children (0 if gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return 0.0
    return sum(int(x) for x in fields[11:15]) / os.sysconf("SC_CLK_TCK")


class StateProbe:
    """Raw subscription to ``state``: per sample only the stamp and (receive − stamp), both
    int64 in arrays (16 B a sample), and the grid check done on the fly."""

    def __init__(self):
        self.stamps = array.array("q")
        self.offsets = array.array("q")      # receive wall time − stamp [ns]
        self.gaps = []                       # (previous stamp, stamp) where the step != 1 ms
        self.unordered = 0

    def __call__(self, data: bytes) -> None:
        recv = time.time_ns()
        sec, nsec = struct.unpack_from("<iI", data, 4)   # CDR header, then header.stamp
        stamp = sec * 1_000_000_000 + nsec
        if self.stamps:
            step = stamp - self.stamps[-1]
            if step != PERIOD_NS:
                if step <= 0:
                    self.unordered += 1
                if len(self.gaps) < 100:
                    self.gaps.append((self.stamps[-1], stamp))
        self.stamps.append(stamp)
        self.offsets.append(recv - stamp)

    def __len__(self):
        return len(self.stamps)


def _median_offset_ms(stamps, offsets, lo_ns, hi_ns) -> tuple[float, int]:
    sel = [o for s, o in zip(stamps, offsets) if lo_ns <= s < hi_ns]
    return (statistics.median(sel) * 1e-6 if sel else float("nan")), len(sel)


def _final_report(text: str) -> dict:
    m = re.search(r"published (\d+) samples in ([\d.]+) s of schedule: ([\d.]+) Hz achieved .*?"
                  r"overruns (\d+) \(([\d.]+) %\); lateness p50 <= ([\d.a-z]+) ms, p99 <= ([\d.a-z]+) ms, "
                  r"max ([\d.]+) ms", text)
    assert m, "no final report in the simulator's output:\n" + text[-3000:]
    return {"published": int(m.group(1)), "span_s": float(m.group(2)), "rate_Hz": float(m.group(3)),
            "overruns": int(m.group(4)), "overrun_pct": float(m.group(5)), "p50_ms": m.group(6),
            "p99_ms": m.group(7), "max_ms": float(m.group(8))}


def _stop(proc, probe, timeout: float) -> int:
    """SIGINT, spinning the probe while the process finishes (so its queues do not overflow)."""
    proc.proc.send_signal(signal.SIGINT)
    end = time.monotonic() + timeout
    while proc.alive() and time.monotonic() < end:
        probe.spin_for(0.1)
    if proc.alive():
        proc.proc.kill()
    return proc.proc.wait(5.0)


@pytest.mark.parametrize("soak_s", [
    # slow tier for the CI budget (its 64 s took a clean-clone CI run to 1202 s, over the 20 min).
    # Its one failure in CI, a 1.058 s status gap (bound 1.0 s), came from the live innovation's
    # first-restart compile in the sample path, now done at set-up (LiveInnovation.warm_up): since
    # then the largest gap is 0.116 s, 4 runs of 4 at load < 1
    pytest.param(SHORT_SOAK_S, id="short", marks=pytest.mark.slow),
    pytest.param(SOAK_S, id="long", marks=pytest.mark.slow),
])
def test_soak_simulator_monitor_recorder(launch, probe, tmp_path, soak_s):
    """Simulator (config/nip.yaml: 1 kHz, 490 m/min, stable), monitor and recorder in one
    namespace for soak_s seconds (45, or env NIP_TWIN_SOAK_S, default 600, in the slow tier). Warm-up W = 10 % of
    the run, at least 10 s (60 s at the default): everything before it is start-up
    (numba, first prediction, DDS matching: up to ~3.5 s seen, allocator arenas filling).

    Bounds and why:

    * memory flat: RSS (VmRSS, each node process plus its children: the monitor's
      prediction worker) at W vs at the end grows by less than 10 MB. A leak of one
      ~100 B object per sample (1 kHz) grows 0.1 MB/s, 54 MB over the 540 s between W and
      the end; the bound catches leaks down to ~20 B a sample at the default duration
      (a 60 s run only catches ~200 B a sample). Python's allocator and Fast DDS' pools
      grow in steps during warm-up, then stay.
    * no clock drift: stamps are T0 + k/fs and sample k is due at t0 + k/fs computed from
      t0, late samples are caught up (published, not dropped). So (receive wall time −
      stamp) at the probe is transport + lateness with no trend: its median over the first
      window after W and over the last window (each min(60 s, 20 % of the run)) differ by
      less than one sample period (1 ms). Medians, because a loaded machine delays single
      samples by tens of ms (the lateness tail) but not the median. Second measure, the
      simulator's own: its /diagnostics stamps (node clock at the report) minus
      samples_total/fs, i.e. T0 plus a delay >= 0 (lateness + report cost): the minimum over
      the first and over the second half of the reports after W differ by < 1 ms (a median
      of a few reports moved by 0.78 ms with load alone in one run). And the achieved rate
      over the whole schedule (final report) is 1000 Hz within 1e-4.
    * overruns (published > 1 period late) at most 20 % of the samples. Measured here
      (2 shared cores; the soak's own four processes take ~0.9 core): 0.7-5.4 % in 30-60 s
      runs; 1.7 %, 3.7 %, 5.2 % and 10.8 % in 600 s runs, the last while another engineer's ROS
      tests ran alongside (load average up to ~5); the README has 67 % on a host with
      ~60 % CPU steal. The bound is about twice the worst seen under shared load; a
      simulator that cannot keep up is late on ~100 % of the samples (and then drifts,
      which the drift checks catch). Every sample is still published in order: the probe
      and the bag see stamps on the 1 ms grid, strictly increasing (the probe may lose
      samples if the test process itself stalls > 5 s: its gaps are reported; the bag's
      are asserted).
    * bag complete: the recorder (started first, stopped first with SIGINT while the
      simulator still runs: see test_recorder_replay for why not the other way round)
      closes a bag that rosbags (AnyReader) and nip_twin.bags read with the same counts;
      state and contact_force stamps each form an unbroken 1 ms grid from the first
      recorded sample to the last (both end together; each topic's endpoints match on
      their own, so their first samples may differ by a few ms). The first recorded sample
      is at most 5000 samples (5 s) after the simulator's first: the recorder subscribes
      before the simulator starts, but samples published before DDS has matched the two
      are delivered to no one. Measured: k = 0 in five runs, 36 in one, 2148-2702 in
      four; in those the recorder and the monitor got the simulator's latched
      operating_point only ~3.1-3.4 s after its node was created, i.e. they learnt of its
      participant from a later announcement (Fast DDS: an initial burst, then every 3 s).
      Bound: one announcement period after the simulator's ~0.5 s warm-up, plus margin
      for load. (k comes from T0 as placed by the simulator's own timing reports, to
      within ~1 ms.) operating_point (1, latched) and the monitor's vibration_status
      (~status rate) are in it.
    * monitor healthy: VibrationStatus with no gap over 1 s (10 status periods; the
      monitor's own header stamps, the gap at the probe is reported) and at the status
      rate within 5 %; after W: prediction ready, never STALE, no sample out of order, no
      estimator restart, no sample missing (``samples_missing`` unchanged: nothing lost on
      the way to the monitor either), always regime STABLE (also once the decay is below the estimator's
      floor, see the comment there); all processes alive at the end; exit status 0
      after SIGINT.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from nip_twin_msgs.msg import NipState, VibrationStatus

    ns = unique_namespace("soak")
    bag = tmp_path / "soak_bag"
    warm_s = max(0.1 * soak_s, 10.0)    # >= one DDS announcement period + first prediction
    win_s = min(60.0, 0.2 * soak_s)

    # probe first: its subscriptions exist before the publishers
    states = StateProbe()
    statuses = []   # (receive monotonic, regime, level, samples_accepted, out_of_order, resets,
    #                 prediction_state, reason, header stamp ns, samples_missing)
    sim_diags = []         # (header stamp ns, samples_total, overruns_total, receive monotonic)
    node = probe.node
    node.create_subscription(NipState, f"{ns}/state", states, 5000, raw=True)
    node.create_subscription(VibrationStatus, f"{ns}/vibration_status", lambda m: statuses.append(
        (time.monotonic(), m.regime, m.level, m.samples_accepted, m.samples_out_of_order,
         m.input_resets, m.prediction_state, m.message.split(";")[0][:80],
         m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.samples_missing)), 100)

    def on_diag(m):
        for st in m.status:
            if st.name.startswith(f"{ns}/simulator"):
                kv = {v.key: v.value for v in st.values}
                sim_diags.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec,
                                  int(kv["samples_total"]), int(kv["overruns_total"]), time.monotonic()))
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)

    rec = launch("recorder", "-r", f"__ns:={ns}", "-p", f"bag:={bag}", name="recorder")
    probe.spin_until(lambda: "recording [" in rec.output(), 30, "recorder start")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", name="monitor")
    sim = launch("simulator", "--params-file", CONFIG, "-r", f"__ns:={ns}", name="simulator")
    procs = {"simulator": sim, "monitor": mon, "recorder": rec}
    probe.spin_until(lambda: len(states) > 0, 60, f"first sample on {ns}/state")
    t_start = time.monotonic()
    clock_offset0 = time.time_ns() - time.monotonic_ns()

    rss = []   # (t since start, {name: (own kB, children kB)})
    cpu = []   # (t since start, {name: CPU s})
    next_rss = t_start
    while True:
        now = time.monotonic()
        if now >= next_rss:
            rss.append((now - t_start, {n: _tree_rss_kb(p.proc.pid) for n, p in procs.items()}))
            cpu.append((now - t_start, {n: _cpu_s(p.proc.pid) for n, p in procs.items()}))
            next_rss += RSS_EVERY_S
            dead = [n for n, p in procs.items() if not p.alive()]
            assert not dead, f"{dead} died during the soak:\n" + "\n".join(
                procs[n].output()[-3000:] for n in dead)
        if now - t_start >= soak_s:
            break
        probe.spin_for(min(0.5, max(0.0, t_start + soak_s - now)))
    t_end = time.monotonic() - t_start
    clock_offset1 = time.time_ns() - time.monotonic_ns()
    rss.append((t_end, {n: _tree_rss_kb(p.proc.pid) for n, p in procs.items()}))
    cpu.append((t_end, {n: _cpu_s(p.proc.pid) for n, p in procs.items()}))
    alive_at_end = {n: p.alive() for n, p in procs.items()}
    n_probe = len(states)                      # analysis window ends here (before any stop)
    n_status = len(statuses)

    # stop: recorder first (simulator still publishing), then monitor, then simulator
    rc = {"recorder": _stop(rec, probe, 30.0)}
    rc["monitor"] = _stop(mon, probe, 30.0)
    rc["simulator"] = _stop(sim, probe, 15.0)
    outputs = {n: Path(p.log_path).read_text() for n, p in procs.items()}
    final = _final_report(outputs["simulator"])

    # ---------------------------------------------------------------- bag, two readers
    state_t, force_t = f"{ns}/state", f"{ns}/contact_force"
    from rosbags.highlevel import AnyReader

    t_read = time.monotonic()
    with AnyReader([bag]) as r:
        rb_counts = {c.topic: c.msgcount for c in r.connections}
        conns = [c for c in r.connections if c.topic == state_t]
        rb_stamps = array.array("q")
        first_raw = last_raw = None
        for conn, _t, raw in r.messages(connections=conns):
            sec, nsec = struct.unpack_from("<iI", raw, 4)
            rb_stamps.append(sec * 1_000_000_000 + nsec)
            if first_raw is None:
                first_raw = raw
            last_raw = raw
        first_msg = r.deserialize(first_raw, conns[0].msgtype)
        last_msg = r.deserialize(last_raw, conns[0].msgtype)
    reader = bags.BagReader(bag)
    nt_stamps = {state_t: array.array("q"), force_t: array.array("q")}
    for m in reader.iter_messages([state_t, force_t]):
        sec, nsec = struct.unpack_from("<iI", m.data, 4)
        nt_stamps[m.topic].append(sec * 1_000_000_000 + nsec)
    nt_counts = {t: c.count for t, c in reader.channels.items()}
    read_s = time.monotonic() - t_read

    # ---------------------------------------------------------------- numbers
    # T0 (the simulator's stamp of sample 0) from its own reports: at a report, samples
    # 0..total-1 are published, so its stamp >= T0 + (total - 1)/fs (sample total-1 was due)
    # and exceeds it by that sample's lateness plus the report's own cost: the minimum of
    # stamp - (total - 1)/fs over the reports bounds T0 from above, within the smallest delay.
    assert sim_diags, "no timing report from the simulator on /diagnostics"
    t0_upper = min(s - (n - 1) * PERIOD_NS for s, n, _, _ in sim_diags)
    k_first_bag = round((rb_stamps[0] - t0_upper) / PERIOD_NS) if rb_stamps else None
    k_first_probe = round((states.stamps[0] - t0_upper) / PERIOD_NS)

    s0 = states.stamps[0]
    first_lo = s0 + int(warm_s * 1e9)
    last_hi = states.stamps[n_probe - 1] + 1
    med_first, n_first = _median_offset_ms(states.stamps[:n_probe], states.offsets[:n_probe],
                                           first_lo, first_lo + int(win_s * 1e9))
    med_last, n_last = _median_offset_ms(states.stamps[:n_probe], states.offsets[:n_probe],
                                         last_hi - int(win_s * 1e9), last_hi)
    drift_ms = med_last - med_first
    # the simulator's own: report stamp − samples_total/fs, after warm-up
    # report stamp - samples_total/fs = T0 + (that sample's lateness + the report's cost), a
    # delay >= 0 whose size is load noise (up to ~1 ms, see T0 below): the lower envelope
    # (minimum) of each half of the reports after warm-up tracks T0; a drift moves it
    d_warm = [s - n * PERIOD_NS for s, n, _, t in sim_diags if t - t_start >= warm_s]
    half = len(d_warm) // 2
    diag_drift_ms = (min(d_warm[half:]) - min(d_warm[:half])) * 1e-6 if half else float("nan")

    def rss_at(t):
        return min(rss, key=lambda r: abs(r[0] - t))

    t_w, rss_w = rss_at(warm_s)
    mid = min(cpu, key=lambda c: abs(c[0] - soak_s / 2))
    cw = min(cpu, key=lambda c: abs(c[0] - warm_s))

    def cpu_pct(a, b):
        return {n: round(100 * (b[1][n] - a[1][n]) / (b[0] - a[0]), 1) for n in procs} if b[0] > a[0] else {}
    cpu_halves = (cpu_pct(cw, mid), cpu_pct(mid, cpu[-1]))
    d_mid = min(sim_diags, key=lambda d: abs(d[3] - t_start - soak_s / 2))
    over_halves = (d_mid[2], sim_diags[-1][2] - d_mid[2])
    t_e, rss_e = rss[-1]
    growth_mb = {n: (sum(rss_e[n]) - sum(rss_w[n])) / 1024 for n in procs}

    st_after = [s for s in statuses[:n_status] if s[0] - t_start >= warm_s]
    recv = [s[0] for s in statuses[:n_status]]
    recv_gap = max((b - a for a, b in zip(recv, recv[1:])), default=float("inf"))
    sent = [s[8] for s in statuses[:n_status]]     # the monitor's own publish times
    status_gap = max(((b - a) * 1e-9 for a, b in zip(sent, sent[1:])), default=float("inf"))
    regimes = sorted({s[1] for s in st_after})
    levels = {lv: sum(1 for s in st_after if s[2] == lv) for lv in sorted({s[2] for s in st_after})}
    reasons = collections.Counter((s[1], s[2], re.sub(r"[-+]?\d[\d.e+-]*", "#", s[7])) for s in st_after)
    first_not_stable = next((round(s[0] - t_start, 1) for s in st_after if s[1] != VibrationStatus.REGIME_STABLE),
                            None)
    status_rate = (len(recv) - 1) / (recv[-1] - recv[0]) if len(recv) > 1 else 0.0

    def grid_holes(st):
        return sum(1 for a, b in zip(st, st[1:]) if b - a != PERIOD_NS)

    bag_span = (rb_stamps[-1] - rb_stamps[0]) // PERIOD_NS + 1 if rb_stamps else 0
    summary = (
        f"soak {soak_s:g} s (ran {t_end:.1f} s, warm-up {warm_s:g} s, drift windows {win_s:g} s): "
        f"RSS MB warm-up({t_w:.0f} s)->end({t_e:.0f} s) "
        + ", ".join(f"{n} {rss_w[n][0] / 1024:.1f}+{rss_w[n][1] / 1024:.1f} -> "
                    f"{rss_e[n][0] / 1024:.1f}+{rss_e[n][1] / 1024:.1f} ({growth_mb[n]:+.2f})"
                    for n in procs)
        + f" [start {', '.join(f'{n} {sum(rss[0][1][n]) / 1024:.1f}' for n in procs)}]; "
        f"drift probe {drift_ms:+.3f} ms (median recv-stamp {med_first:.3f} ms over {n_first} -> "
        f"{med_last:.3f} ms over {n_last}), simulator reports {diag_drift_ms:+.3f} ms "
        f"(min of each half of {len(d_warm)} reports), realtime-monotonic {(clock_offset1 - clock_offset0) * 1e-6:+.3f} ms; "
        f"simulator: published {final['published']} at {final['rate_Hz']:.3f} Hz, overruns "
        f"{final['overruns']} ({final['overrun_pct']:.2f} %), lateness p50 <= {final['p50_ms']} ms, "
        f"p99 <= {final['p99_ms']} ms, max {final['max_ms']:.1f} ms; overruns by report: "
        f"{over_halves[0]} to {d_mid[3] - t_start:.0f} s, {over_halves[1]} after; "
        f"CPU % warm-up->half {cpu_halves[0]}, half->end {cpu_halves[1]}; "
        f"probe: {n_probe} samples from k={k_first_probe}, {len(states.gaps)} gaps; "
        f"bag: state {len(rb_stamps)} (first k={k_first_bag}, {grid_holes(rb_stamps)} holes), "
        f"contact_force {len(nt_stamps[force_t])} (first k="
        f"{round((nt_stamps[force_t][0] - t0_upper) / PERIOD_NS) if nt_stamps[force_t] else None}), counts {rb_counts} (read in {read_s:.1f} s); "
        f"monitor: {st_after[-1][3] if st_after else 0} samples accepted, "
        f"resets {st_after[0][5] if st_after else '-'}->{st_after[-1][5] if st_after else '-'}, "
        f"missing {st_after[0][9] if st_after else '-'}->{st_after[-1][9] if st_after else '-'}; "
        f"status: {len(recv)} at {status_rate:.2f} Hz, max gap {status_gap:.3f} s (at the probe {recv_gap:.3f} s), regimes {regimes}, "
        f"levels {levels}, first non-STABLE after warm-up at {first_not_stable} s, "
        f"(regime, level, reason) {dict(reasons)}; exit {rc}")
    print("\n" + summary)

    # ---------------------------------------------------------------- assertions
    assert all(alive_at_end.values()), alive_at_end
    assert rc == {"recorder": 0, "monitor": 0, "simulator": 0}, (rc, {n: o[-2000:] for n, o in outputs.items()})
    for n in procs:
        assert "Traceback" not in outputs[n], outputs[n][-3000:]
    # memory flat
    for n in procs:
        assert growth_mb[n] < RSS_GROWTH_MB, (n, growth_mb[n], summary)
    # clock: no drift
    assert n_first > 0.5 * win_s * FS and n_last > 0.5 * win_s * FS, summary
    assert abs(drift_ms) < DRIFT_MS, summary
    assert abs(diag_drift_ms) < DRIFT_MS, summary
    assert abs(final["rate_Hz"] - FS) < RATE_TOLERANCE * FS, summary
    # overruns, and every sample published in order
    assert final["overruns"] <= OVERRUN_FRACTION * final["published"], summary
    assert final["published"] >= soak_s * FS, summary
    assert states.unordered == 0, states.gaps[:10]
    assert all((b - a) % PERIOD_NS == 0 for a, b in states.gaps), states.gaps[:10]
    # bag complete, the same for both readers
    assert (bag / "metadata.yaml").exists() and reader.complete and not reader.problems, reader.problems
    assert rb_stamps == nt_stamps[state_t]
    for t, c in rb_counts.items():
        assert nt_counts[t] == c, (t, c, nt_counts[t])
    assert grid_holes(rb_stamps) == 0 and len(rb_stamps) == bag_span == rb_counts[state_t], summary
    # contact_force: its own DDS endpoint, matched on its own (its first sample may differ
    # from state's by a few ms: 7 seen); unbroken too, and it ends with state (the stop cuts
    # between the two messages of a sample at most)
    ft = nt_stamps[force_t]
    assert grid_holes(ft) == 0 and len(ft) == rb_counts[force_t], summary
    assert abs(ft[-1] - rb_stamps[-1]) <= PERIOD_NS, summary
    assert -3 <= round((ft[0] - t0_upper) / PERIOD_NS) <= MISSED_FIRST_MAX, summary
    # k_first_bag is exact to within the simulator's smallest report delay (~1 ms: -1 seen)
    assert -3 <= k_first_bag <= MISSED_FIRST_MAX, summary
    # the bag ends where the recorder stopped: at or after the probe's window, before the end
    assert rb_stamps[-1] >= states.stamps[n_probe - 1] - 2 * 10**9, summary
    assert k_first_bag + len(rb_stamps) <= final["published"], summary
    assert len(rb_stamps) >= (soak_s - 1.0) * FS, summary
    assert (first_msg.header.stamp.sec * 10**9 + first_msg.header.stamp.nanosec) == rb_stamps[0]
    assert last_msg.header.frame_id == "nip" and last_msg.contact_force > 0
    assert rb_counts[f"{ns}/operating_point"] == 1
    assert rb_counts[f"{ns}/vibration_status"] >= 0.9 * STATUS_RATE_HZ * soak_s, rb_counts
    # monitor healthy
    assert status_rate == pytest.approx(STATUS_RATE_HZ, rel=0.05), summary
    assert status_gap < STATUS_GAP_S, summary
    assert st_after, summary
    assert 3 not in levels, summary                      # never STALE (DiagnosticStatus.STALE)
    assert all(s[6] == "ready" for s in st_after), summary
    assert st_after[-1][4] == 0, summary                 # no sample out of order
    assert st_after[-1][5] == st_after[0][5], summary    # no estimator restart (input gap)
    assert st_after[-1][9] == st_after[0][9], summary    # no sample lost on the way to the monitor
    assert "monitor: " in outputs["monitor"] and "regime" in outputs["monitor"], outputs["monitor"][-2000:]
    # The decaying 1 um start falls below the estimator's relative floor (1e-12 of the first
    # sample) ~35 s in: that is "no vibration", STABLE (before the fix of 2026-12-12 it read
    # UNKNOWN "growth rate warming up" for the rest of the run; this soak found it).
    assert regimes == [VibrationStatus.REGIME_STABLE], (
        f"not STABLE throughout after warm-up (first at {first_not_stable} s): {summary}")
