"""The main job behind `./dev demo`: run the simulator node for a short time and compare what
it published with the twin's prediction.

    python -m nip_twin.nodes.demo [--duration 6] [--params-file config/nip.yaml] [-p NAME:=VALUE ...]

Starts ``simulator`` as its own process (resolved like ``ros2 run nip_twin simulator``) in a
private namespace, subscribes to its ``state`` topic from this process over DDS, then runs
the online vibration estimators (:mod:`nip_twin.estimators`) on x1 and prints them next to
the prediction for the same parameters (:mod:`nip_twin.analysis`). The monitor and recorder
nodes (issues 5 and 6) will take over the measuring and an MCAP recording of the run.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np


def _executable(name: str) -> str:
    from ament_index_python.packages import get_package_prefix

    return os.path.join(get_package_prefix("nip_twin"), "lib", "nip_twin", name)


def _default_params_file() -> str:
    from nip_twin.params import DEFAULT_CONFIG

    return str(DEFAULT_CONFIG)


def _parse_overrides(items):
    out = {}
    for item in items:
        if ":=" not in item:
            raise SystemExit(f"demo: -p expects NAME:=VALUE, got {item!r}")
        name, value = item.split(":=", 1)
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value
    return out


def run(duration_s: float, params_file: str, overrides: dict, out=sys.stdout) -> int:
    import rclpy
    from rclpy.serialization import deserialize_message

    from nip_twin.params import SPECS, NipParameters, ParameterError
    from nip_twin_msgs.msg import NipState

    nip_names = {s.name for s in SPECS}
    try:
        params = NipParameters.from_yaml(params_file).with_values(
            **{k: v for k, v in overrides.items() if k in nip_names})
    except ParameterError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2

    ns = f"/demo{os.getpid()}"
    log = tempfile.NamedTemporaryFile("w+", prefix="nip_twin_demo_", suffix=".log", delete=False)
    ros_args = ["--ros-args", "--params-file", params_file, "-r", f"__ns:={ns}",
                "-p", f"report_period_s:={max(duration_s, 0.1)}"]
    for k, v in overrides.items():
        ros_args += ["-p", f"{k}:={v}"]
    cmd = [_executable("simulator"), *ros_args]
    sim = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        from rclpy.experimental import EventsExecutor as Executor
    except ImportError:  # pragma: no cover
        from rclpy.executors import SingleThreadedExecutor as Executor
    node = rclpy.create_node("demo_probe", context=context)
    executor = Executor(context=context)
    executor.add_node(node)
    raw = []
    sub = node.create_subscription(NipState, f"{ns}/state", raw.append, 10000, raw=True)
    fs = float(overrides.get("sample_rate_Hz", 1000.0))

    def fail(why: str) -> int:
        log.flush()
        log.seek(0)
        print(f"demo: {why}\n--- simulator output ---\n{log.read()}", file=sys.stderr)
        return 1

    try:
        end = time.monotonic() + 30.0
        while not raw:
            if sim.poll() is not None:
                return fail(f"the simulator exited with code {sim.returncode}")
            if time.monotonic() > end:
                return fail("no sample from the simulator within 30 s")
            executor.spin_once(timeout_sec=0.05)
        print(f"demo: simulator running in namespace {ns}; collecting {duration_s:g} s ...", file=out)
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        executor.spin_once(timeout_sec=0.1)
    finally:
        if sim.poll() is None:
            sim.send_signal(signal.SIGINT)
            try:
                sim.wait(10)
            except subprocess.TimeoutExpired:
                sim.kill()
                sim.wait()
        node.destroy_subscription(sub)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    log.flush()
    log.seek(0)
    sim_lines = log.read().splitlines()
    report = [ln for ln in sim_lines if "timing:" in ln or ln.startswith("simulator: published")]

    msgs = [deserialize_message(d, NipState) for d in raw]
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])
    x1 = np.array([m.x1 for m in msgs])
    force = np.array([m.contact_force for m in msgs])
    expected = int(round((t[-1] - t[0]) * fs)) + 1
    t_rel = t - t[0]

    from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator

    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    est.update_block(t_rel, x1)
    e = est.estimate()

    w = print
    w("", file=out)
    w(f"operating point: {params.speed_mps * 60:g} m/min, cover {params.thickness_m * 1e3:g} mm, "
      f"N0 {params.static_force_N:.6g} N ({params.hold} held), delta0 {params.penetration_m * 1e6:.2f} um, "
      f"tau {params.delay_s * 1e3:.2f} ms", file=out)
    w(f"run: {len(msgs)} samples received over {t[-1] - t[0]:.3f} s of stamps "
      f"({expected - len(msgs)} missing), contact force {force.min():.6g} .. {force.max():.6g} N", file=out)
    for ln in report:
        w(f"  {ln.split(']: ', 1)[-1]}", file=out)

    try:
        from nip_twin.analysis import normal_form, stability

        pred = stability.assess(params)
        hopf = normal_form.normal_form(params)
        cycle = float(hopf.amplitude_x1_m(params.thickness_m))
    except Exception as exc:  # the analysis is the lead's work in progress; show what exists
        w(f"prediction not available: {type(exc).__name__}: {exc}", file=out)
        pred, hopf, cycle = None, None, math.nan

    def fmt(v, unit, scale=1.0, digits=4):
        return "n/a" if v is None or not math.isfinite(v) else f"{v * scale:.{digits}g} {unit}"

    w("", file=out)
    w(f"{'':28s}{'measured (x1)':>18s}{'predicted':>18s}", file=out)
    w(f"{'amplitude':28s}{fmt(e.amplitude, 'um', 1e6):>18s}"
      f"{(fmt(cycle, 'um', 1e6) + ' cycle') if math.isfinite(cycle) else 'no cycle':>18s}", file=out)
    w(f"{'frequency':28s}{fmt(e.frequency_Hz, 'Hz'):>18s}"
      f"{fmt(pred.rightmost_root_imag_rad_per_s / (2 * math.pi) if pred else None, 'Hz'):>18s}", file=out)
    w(f"{'growth rate (Re lambda)':28s}{fmt(e.growth_rate_per_s, '1/s'):>18s}"
      f"{fmt(pred.rightmost_root_real_per_s if pred else None, '1/s'):>18s}", file=out)
    if pred:
        w(f"{'predicted':28s}{'stable' if pred.stable else 'UNSTABLE':>36s}", file=out)
        w(f"{'critical thickness':28s}{fmt(pred.critical_thickness_m, 'mm', 1e3):>36s}", file=out)
    if hopf:
        w(f"{'Hopf bifurcation':28s}{hopf.kind:>36s}", file=out)
    return 0 if expected == len(msgs) else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nip_twin.nodes.demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=6.0, help="seconds of samples to collect (default 6)")
    ap.add_argument("--params-file", default=None, help="ROS 2 parameter file (default: config/nip.yaml)")
    ap.add_argument("-p", dest="overrides", action="append", default=[], metavar="NAME:=VALUE",
                    help="simulator parameter override, e.g. -p speed_mpm:=520.0 (repeatable)")
    a = ap.parse_args(argv)
    if not (math.isfinite(a.duration) and 0.5 <= a.duration <= 3600):
        ap.error(f"--duration {a.duration:g} is out of range: allowed [0.5, 3600] s")
    return run(a.duration, a.params_file or _default_params_file(), _parse_overrides(a.overrides))


if __name__ == "__main__":
    sys.exit(main())
