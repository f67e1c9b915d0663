"""Throughput of nip_twin.estimators.OnlineVibrationEstimator (samples per second).

    python bench/bench_estimators.py [--fs 1000 2500 10000] [--seconds S] [--repeat 5]
                                     [--paths TEXT ...] [--fits-only]

Measures, on a synthetic 80 Hz growing sinusoid with noise and a DC offset (30 dB), at each
sample rate (30 000 samples unless ``--seconds`` is given):
  * sample path: ``update(t, x)`` per sample (estimate() not called);
  * sample path + ``estimate()`` after every sample (what a naive per-message node does);
  * block path: ``update_block`` on blocks of 100, 1000 and all samples;
  * block path with ``trace=True`` on the whole record;
  * block path on blocks of 1000 with 1 % of the values NaN (the input accounting's slow path);
  * the monitor node's pattern: one block per status period (0.1 s of samples: its feed
    hands the core what arrived since the last status, nip_twin/nodes/_feed.py) and
    ``estimate()`` after each (the status reads it).

Each row is measured for three estimators in the same run, in turn within every repeat:
  * **this code** with its default configuration (the window fit of
    :mod:`nip_twin.estimators.window` on);
  * **the baseline: the estimator before the window fit**, ``nip_twin/estimators`` at commit
    ``PRE_WINDOW`` (42451a2, the parent of be8cd74 that added the window fit), read from git
    history into a temporary package (no checkout);
  * this code with ``window_s=0`` (the recursive stages only: the conservative baseline, this
    code's shared stages without the fit).
CPU time of this process, best of ``--repeat``; the estimator is constructed outside the timed
part (a stream's one-off cost). The ratio is the CPU time of this code over the baseline's.
The run-to-run noise of a ratio is measured in the same run: the baseline timed a second time
(as its own best of ``--repeat``), its two times' ratio in the last column. Prints a markdown
table per rate. Numbers depend on the machine.

First (alone with ``--fits-only``): the CPU time of one warm window fit against the window fit
of commit ``ALL_SAMPLES_FIT`` (0eb5c27, Gauss–Newton on all the window's samples), on the same
window and warm start: the last fit of a 6 s record read as the monitor node reads it (the
window is fitted when read). ``--paths`` keeps only the paths whose name contains one of the
given texts.
"""

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from nip_twin.estimators import (  # noqa: E402
    EstimatorConfig,
    OnlineVibrationEstimator,
    synthetic_signal,
)

#: the last commit before the window fit (be8cd74's parent)
PRE_WINDOW = "42451a22edf89e9622e1859e9455fa1a1b4f1332"
#: the last commit whose window fit ran on all the window's samples (before block projections)
ALL_SAMPLES_FIT = "0eb5c27162affb2c821d3bd66695a6d63d49563e"


def load_pre_window(commit: str = PRE_WINDOW, name: str = "pre_window_estimators"):
    """``nip_twin.estimators`` at ``commit`` as a package ``name`` of its own (read with
    ``git show`` into a temporary directory); raises RuntimeError naming the commit if git
    cannot."""
    prefix = "nip_twin/estimators/"
    try:
        names = subprocess.run(["git", "-C", ROOT, "ls-tree", "--name-only", commit, prefix],
                               check=True, capture_output=True, text=True).stdout.split()
        tmp = tempfile.mkdtemp(prefix="pre_window_")
        pkg = os.path.join(tmp, name)
        os.makedirs(pkg)
        for path in names:
            if path.endswith(".py"):
                src = subprocess.run(["git", "-C", ROOT, "show", f"{commit}:{path}"], check=True,
                                     capture_output=True).stdout
                with open(os.path.join(pkg, os.path.basename(path)), "wb") as fh:
                    fh.write(src)
    except (OSError, subprocess.CalledProcessError) as exc:
        raise RuntimeError(f"cannot read nip_twin/estimators at commit {commit[:7]} from git "
                           f"history ({exc}); a full clone is needed for the baseline") from exc
    spec = importlib.util.spec_from_file_location(
        name, os.path.join(pkg, "__init__.py"), submodule_search_locations=[pkg])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _cpu(make, run):
    """CPU time (s) of this process for run(make()) (make not timed)."""
    obj = make()
    t0 = time.process_time()
    run(obj)
    return time.process_time() - t0


def rows_for(fs, seconds, repeat, pre, only=None):
    n = int(round(seconds * fs)) if seconds else 30000
    t, x, _ = synthetic_signal(fs, 80.0, 0.5, 1e-6, duration_s=n / fs, dc=1e-5, snr_dB=30.0)
    n = t.size
    tl, xl = t.tolist(), x.tolist()
    makers = {
        "this": lambda: OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs)),
        "pre": lambda: pre.OnlineVibrationEstimator(pre.EstimatorConfig(sample_rate_Hz=fs)),
        "pre2": lambda: pre.OnlineVibrationEstimator(pre.EstimatorConfig(sample_rate_Hz=fs)),
        "off": lambda: OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs, window_s=0.0)),
    }

    def per_sample(e):
        up = e.update
        for ti, xi in zip(tl, xl):
            up(ti, xi)

    def per_sample_estimate(e):
        up, est = e.update, e.estimate
        for ti, xi in zip(tl, xl):
            up(ti, xi)
            est()

    def blocks(size, values=x):
        def run(e):
            for i in range(0, n, size):
                e.update_block(t[i:i + size], values[i:i + size])
        return run

    per_status = max(1, int(round(0.1 * fs)))

    def node_pattern(e):
        up, est = e.update_block, e.estimate
        for i in range(0, n, per_status):
            up(t[i:i + per_status], x[i:i + per_status])
            est()

    def whole_trace(e):
        e.update_block(t, x, trace=True)

    x_bad = x.copy()
    x_bad[np.random.default_rng(0).choice(n, n // 100, replace=False)] = np.nan
    paths = [("update() per sample", per_sample),
             ("update() + estimate() per sample", per_sample_estimate),
             ("update_block, blocks of 100", blocks(100)),
             ("update_block, blocks of 1000", blocks(1000)),
             (f"update_block, one block of {n}", blocks(n)),
             (f"update_block(trace=True), one block of {n}", whole_trace),
             ("update_block, blocks of 1000, 1 % NaN values", blocks(1000, x_bad)),
             (f"the monitor node's pattern: blocks of 0.1 s ({per_status}) + estimate() after each",
              node_pattern)]
    if only:
        paths = [(name, run) for name, run in paths if any(o in name for o in only)]
    out = []
    for name, run in paths:
        best = {k: float("inf") for k in makers}
        for _ in range(repeat):           # the estimators in turn: the same machine state
            for key, make in makers.items():
                best[key] = min(best[key], _cpu(make, run))
        out.append((name, n, best))
    return out


def fit_rows(fs, repeat, before, calls=200):
    """CPU time (s) of one warm window fit, this code and ``before`` (the package at
    ALL_SAMPLES_FIT), on the same window and warm start: the last fit of the bench's record."""
    t, x, _ = synthetic_signal(fs, 80.0, 0.5, 1e-6, duration_s=6.0, dc=1e-5, snr_dB=30.0)
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    win, seen = est.window, []
    fit = win.fit

    def record(tw, w, floor2):
        seen.append((tw.copy(), w.copy(), floor2, win.params, win.t_fit))
        fit(tw, w, floor2)
    win.fit = record
    per_status = int(round(0.1 * fs))
    for i in range(0, t.size, per_status):      # the node's pattern: the fit read at each status
        est.update_block(t[i:i + per_status], x[i:i + per_status])
        est.estimate()
    tw, w, floor2, params, t_fit = seen[-1]
    fits = {"this": OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs)).window,
            "before": before.OnlineVibrationEstimator(
                before.EstimatorConfig(sample_rate_Hz=fs)).window}
    best = {k: float("inf") for k in fits}
    for _ in range(repeat):
        for key, wf in fits.items():
            t0 = time.process_time()
            for _ in range(calls):
                wf.params, wf.t_fit = params, t_fit
                wf.fit(tw, w, floor2)
            best[key] = min(best[key], (time.process_time() - t0) / calls)
    return w.size, best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fs", type=float, nargs="+", default=[1000.0, 2500.0, 10000.0],
                    help="sample rate(s) (Hz)")
    ap.add_argument("--seconds", type=float, default=None,
                    help="record length (s; default 30000 samples at each rate)")
    ap.add_argument("--repeat", type=int, default=5, help="best of N")
    ap.add_argument("--fits-only", action="store_true",
                    help="only the cost of one warm window fit against the fit on all samples")
    ap.add_argument("--paths", nargs="+", default=None, metavar="TEXT",
                    help="only the paths whose name contains one of these (e.g. 'node', 'per sample')")
    args = ap.parse_args(argv)
    before = load_pre_window(ALL_SAMPLES_FIT, "all_samples_fit_estimators")
    print(f"one warm window fit, CPU time, best of {args.repeat} x 200 calls on the record's last "
          f"window (this code: the least squares of all its samples through sums over 20 ms blocks; {ALL_SAMPLES_FIT[:7]}: Gauss–Newton on all the "
          "window's samples); load average at the start "
          f"{os.getloadavg()[0]:.1f}:\n")
    print("| fs (Hz) | window samples | this code (us) | on all samples (us) | CPU ratio |")
    print("|---:|---:|---:|---:|---:|")
    for fs in args.fs:
        n, b = fit_rows(fs, args.repeat, before)
        print(f"| {fs:g} | {n} | {b['this'] * 1e6:.0f} | {b['before'] * 1e6:.0f} | "
              f"{b['this'] / b['before']:.2f} |", flush=True)
    print()
    if args.fits_only:
        return
    pre = load_pre_window()
    worst = []
    for fs in args.fs:
        load = os.getloadavg()[0]
        rows = rows_for(fs, args.seconds, args.repeat, pre, args.paths)
        print(f"fs = {fs:g} Hz, {rows[0][1]} samples, best of {args.repeat} (CPU time of this "
              f"process); load average at the start {load:.1f}:\n")
        print("| path | samples/s | x real time | baseline samples/s (before the window fit, "
              f"{PRE_WINDOW[:7]}) | CPU ratio | window_s=0 samples/s | CPU ratio vs window_s=0 "
              "| noise: baseline timed twice |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|")
        for name, n, b in rows:
            r = b["this"] / b["pre"]
            worst.append((r, fs, name))
            print(f"| {name} | {n / b['this']:.3g} | {n / b['this'] / fs:.3g} | "
                  f"{n / b['pre']:.3g} | {r:.2f} | {n / b['off']:.3g} | "
                  f"{b['this'] / b['off']:.2f} | {b['pre2'] / b['pre']:.2f} |", flush=True)
        print()
    r, fs, name = max(worst)
    print(f"largest CPU ratio against the estimator before the window fit: {r:.2f} "
          f"({name}, {fs:g} Hz)")


if __name__ == "__main__":
    main()
