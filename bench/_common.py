"""Shared helpers of the benchmarks: timing, result rows, machine description, jitcdde model.

Every benchmark script returns rows ``{"bench", "figure", "value", "unit", "baseline",
"baseline_value", "ratio", "cpu_ratio", "goal", "note"}``; ``ratio`` is value /
baseline_value (or its inverse where noted in the figure), both measured in the same run, from
wall times; ``cpu_ratio`` the same from CPU times where the code is single-threaded. Run alone, a script
prints its rows as a markdown table; ``--json PATH`` also writes them (bench/run collects).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

KICK = 1e-6          # m, x1 displaced at t = 0 with a constant past (as tests/test_integrator.py)


class Timed:
    """Best wall time [s], best CPU time of this process [s] and the last result of a timing."""

    def __init__(self, wall, cpu, out):
        self.wall, self.cpu, self.out = wall, cpu, out


def best_of(fn, repeat: int, min_time: float = 0.0) -> Timed:
    """Time ``repeat`` calls (and at least until min_time spent): the minimum wall time and the
    minimum CPU time of this process (all its threads).

    The minimum is the least disturbed run. On the shared machine other jobs often hold the
    cores, so wall time can be several times the CPU time; for single-threaded code the CPU
    time is the steadier measure and the table gives the ratio on it too."""
    best = cpu_best = float("inf")
    out = None
    spent = 0.0
    i = 0
    while i < repeat or spent < min_time:
        c0 = time.process_time()
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        cpu_best = min(cpu_best, time.process_time() - c0)
        best = min(best, dt)
        spent += dt
        i += 1
    return Timed(best, cpu_best, out)


def row(bench, figure, value, unit, baseline="", baseline_value=None, ratio=None, goal="", note="",
        cpu_ratio=None):
    """One result. ratio: value / baseline_value unless given; cpu_ratio: the same ratio
    computed from CPU times (single-threaded figures only)."""
    if ratio is None and baseline_value:
        ratio = value / baseline_value
    return {"bench": bench, "figure": figure, "value": value, "unit": unit, "baseline": baseline,
            "baseline_value": baseline_value, "ratio": ratio, "cpu_ratio": cpu_ratio, "goal": goal,
            "note": note}


def fmt(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if x == 0:
        return "0"
    ax = abs(x)
    if ax >= 1e5 or ax < 1e-2:
        return f"{x:.3g}"
    if ax >= 100:
        return f"{x:.0f}"
    return f"{x:.3g}"


def markdown(rows) -> str:
    lines = ["| bench | figure | value | unit | baseline (same run) | ratio | ratio on CPU time | goal | note |",
             "|---|---|---:|---|---|---:|---:|---|---|"]
    for r in rows:
        base = r["baseline"]
        if r["baseline_value"] is not None:
            base = f"{base}: {fmt(r['baseline_value'])}"
        lines.append(f"| {r['bench']} | {r['figure']} | {fmt(r['value'])} | {r['unit']} | {base} | "
                     f"{fmt(r['ratio'])} | {fmt(r.get('cpu_ratio'))} | {r['goal']} | {r['note']} |")
    return "\n".join(lines)


def machine() -> dict:
    import numpy

    info = {"nproc": os.cpu_count(), "cpu": platform.processor() or "?",
            "python": platform.python_version(), "numpy": numpy.__version__}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import numba

        info["numba"] = numba.__version__
    except ImportError:
        info["numba"] = "not installed"
    try:
        from importlib.metadata import version

        info["jitcdde"] = version("jitcdde")
    except Exception:
        info["jitcdde"] = "not installed"
    try:
        info["load_average"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        info["load_average"] = "?"
    info["OPENBLAS_CORETYPE"] = os.environ.get("OPENBLAS_CORETYPE", "unset")
    return info


def cli(description: str, add_args=None):
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--json", help="also write the rows (and extras) to this JSON file")
    ap.add_argument("--quick", action="store_true", help="fewer repeats (smoke run)")
    if add_args:
        add_args(ap)
    return ap


def finish(args, rows, extra=None):
    print(markdown(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "extra": extra or {}}, f, indent=1)


# --------------------------------------------------------------------------- jitcdde model
def jitcdde_model(control: bool, p=None, max_delay=None):
    """The nip model in jitcdde's symbols, written as tests/test_integrator.py writes it.

    control=False: parameters of ``p`` as numbers (one compile per parameter set);
    control=True: parameters (the packed vector and τ) as jitcdde control parameters, so one
    compiled module serves a whole sweep (``set_parameters(*pack(p), p.delay_s)``); then
    ``max_delay`` [s] must bound every τ of the sweep. Smooth regime: the force is not clipped
    (the benchmarks stay in contact; bench_single checks the force stays > 0).
    Returns the (uncompiled) jitcdde object.
    """
    import jitcdde
    import symengine

    from nip_twin.model import pack

    y, t = jitcdde.y, jitcdde.t
    names = ["m1", "m2", "k1", "k2", "c1", "c2", "d0", "tr", "fs", "ce", "damp", "n0", "tau"]
    if control:
        syms = symengine.symbols(" ".join(names))
        m1, m2, k1, k2, c1, c2, d0, tr, fs, ce, damp, n0, tau = syms
    else:
        m1, m2, k1, k2, c1, c2, d0, tr, fs, ce, damp, n0 = (float(v) for v in pack(p))
        tau = p.delay_s
        max_delay = tau
    delta = d0 + y(0) - y(2)
    delta_d = d0 + y(0, t - tau) - y(2, t - tau)
    force = fs * ((tr * delta) ** 1.5 - ce * (tr * delta_d) ** 1.5) + damp * (y(1) - y(3))
    f = [y(1), (-c1 * y(1) - k1 * y(0) - (force - n0)) / m1,
         y(3), (-c2 * y(3) - k2 * y(2) + (force - n0)) / m2]
    kw = {"control_pars": list(syms)} if control else {}
    return jitcdde.jitcdde(f, verbose=False, max_delay=max_delay, **kw)


def jitcdde_run(dde, times, atol, rtol, max_step=None, kick=KICK, params=None):
    """One run from the tests' initial condition; x1 at ``times``. Compiled module reused."""
    import numpy as np

    from nip_twin.model import pack

    dde.purge_past()
    dde.constant_past([kick, 0.0, 0.0, 0.0], time=0.0)
    if params is not None:   # after the past: set_parameters acts on the integrator it creates
        dde.set_parameters(*[float(v) for v in pack(params)], float(params.delay_s))
    # first_step and max_step keep the first trial steps from leaving the contact (δ < 0 gives
    # NaN in the unclipped law); the error control decides the step below that.
    kw = {"first_step": 1e-4, "max_step": 1e-2 if max_step is None else max_step}
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dde.set_integration_parameters(atol=atol, rtol=rtol, **kw)
        dde.adjust_diff()
        return np.array([dde.integrate(T)[0] for T in times])


# ---------------------------------------------------------------- ROS process helpers
def node_executable(name: str) -> str:
    """<prefix>/lib/nip_twin/<name>, resolved the way `ros2 run nip_twin <name>` does."""
    from nip_twin.nodes._process import executable

    return executable(name)


def stop_process(proc, sig=None, timeout: float = 10.0):
    """Send ``sig`` (default SIGINT), wait, kill after ``timeout``; close ``proc._log`` if set."""
    import signal
    import subprocess

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT if sig is None else sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    log = getattr(proc, "_log", None)
    if log is not None:
        log.close()
    return proc.returncode


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (from /proc), NaN if it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except OSError:
        return float("nan")


def ros_bench_start(doc: str, default_seconds: float, argv=None):
    """The start of a ROS benchmark: ``(args, seconds, load average text, why not)`` from
    its docstring's first line and a ``--seconds`` option; ``why not`` is None when rclpy and
    nip_twin_msgs import, else the reason to put in the rows."""
    ap = cli(doc.splitlines()[0], lambda a: a.add_argument("--seconds", type=float, default=default_seconds,
                                                           help=f"input seconds per run (default {default_seconds:g})"))
    args = ap.parse_args(argv)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    try:
        import rclpy  # noqa: F401
        from nip_twin_msgs.msg import VibrationStatus  # noqa: F401
    except ImportError as exc:
        return args, args.seconds, load, f"not measured: no ROS environment ({exc}); run after eval \"$(./dev env)\""
    return args, (4.0 if args.quick else args.seconds), load, None
