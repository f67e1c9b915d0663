"""The main job behind `./dev demo`: simulator + monitor on the default parameters for a
short run, recorded to MCAP, printing measured vs predicted amplitude.

    python -m nip_twin.nodes.demo [--duration 8] [--params-file config/nip.yaml]
                                  [--bag runs/demo_<UTC>] [-p NAME:=VALUE ...]

Starts the ``recorder``, ``monitor`` and ``simulator`` nodes as their own processes (resolved
like ``ros2 run nip_twin EXE``) in a private namespace. The monitor stops after
``--duration`` seconds of input and prints its comparison of measured and predicted
vibration; then the simulator and the recorder are stopped (SIGINT: the bag is closed
cleanly) and the bag is read back with rosbags, an independent reader. ``-p`` overrides go
to the node(s) that declare them: nip parameters to both (e.g. ``-p speed_mpm:=480.0``: an
unstable point), the others to the simulator or the monitor; a name neither declares is an
error.
Exit status 0 when every step worked. The nodes' output is written to a temporary
directory (``nip_twin_demo_*`` under ``$TMPDIR``), removed on success; when a step failed it
is kept and its path printed.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from datetime import datetime, timezone

from nip_twin.nodes._process import NodeProcess


def _default_params_file() -> str:
    from nip_twin.params import DEFAULT_CONFIG

    return str(DEFAULT_CONFIG)


def _parse_overrides(items):
    out = {}
    for item in items:
        if ":=" not in item:
            raise SystemExit(f"demo: -p expects NAME:=VALUE, got {item!r}")
        name, value = item.split(":=", 1)
        out[name] = value
    return out


def _start(name: str, args: list[str], log_dir: str) -> NodeProcess:
    return NodeProcess(name, args, os.path.join(log_dir, f"{name}.log"))


def _bag_counts(path: str) -> dict:
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def run(duration_s: float, params_file: str, overrides: dict, bag: str, out=sys.stdout) -> int:
    from nip_twin.params import SPECS, NipParameters, ParameterError

    from nip_twin.nodes._parameters import monitor_parameters, simulator_parameters, threshold_table

    nip_names = {s.name for s in SPECS}
    sim_names = nip_names | set(simulator_parameters())
    mon_names = nip_names | set(monitor_parameters()) | set(threshold_table())
    unknown = sorted(set(overrides) - sim_names - mon_names)
    if unknown:
        print(f"demo: unknown parameter(s) {', '.join(map(repr, unknown))}: -p takes the simulator's "
              f"and the monitor's parameters (docs/parameters.md, docs/monitor.md)", file=sys.stderr)
        return 2
    nip_overrides = {k: v for k, v in overrides.items() if k in nip_names}
    try:
        values = {k: (v if not _is_number(v) else float(v)) for k, v in nip_overrides.items()}
        params = NipParameters.from_yaml(params_file).with_values(**values)
    except ParameterError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    if os.path.exists(bag):
        print(f"demo: bag {bag} already exists: choose another --bag", file=sys.stderr)
        return 2
    os.makedirs(os.path.dirname(os.path.abspath(bag)), exist_ok=True)

    ns = f"/demo{os.getpid()}"
    common = ["--ros-args", "-r", f"__ns:={ns}"]
    # wait_for_subscribers 2: the recorder and the monitor (both started first) get sample 0
    sim_args = [*common, "--params-file", params_file, "-p", f"report_period_s:={max(duration_s, 0.1)}",
                "-p", "wait_for_subscribers:=2"]
    for k, v in overrides.items():
        if k in sim_names:
            sim_args += ["-p", f"{k}:={v}"]
    mon_args = [*common, "--params-file", params_file, "-p", f"duration_s:={duration_s}",
                "-p", "log_period_s:=0.0"]
    for k, v in overrides.items():
        if k in mon_names:
            mon_args += ["-p", f"{k}:={v}"]
    rec_args = [*common, "-p", f"bag:={os.path.abspath(bag)}"]

    print(f"demo: recorder, monitor and simulator in namespace {ns}; {duration_s:g} s of samples at "
          f"{params.speed_mps * 60:g} m/min, cover {params.thickness_m * 1e3:g} mm ...", file=out, flush=True)
    # The nodes' output goes to one private directory, removed when every step worked and
    # kept (and named) when something failed, for the user to read.
    log_dir = tempfile.mkdtemp(prefix="nip_twin_demo_")
    status = 1
    try:
        status = _run_nodes(sim_args, mon_args, rec_args, duration_s, bag, log_dir, out)
        return status
    finally:
        if status == 0:
            shutil.rmtree(log_dir, ignore_errors=True)
        else:
            print(f"demo: the nodes' logs are kept in {log_dir}", file=sys.stderr)


def _run_nodes(sim_args, mon_args, rec_args, duration_s: float, bag: str, log_dir: str, out) -> int:
    """Start the three nodes, wait for the monitor, stop the others, read the bag back: 0 if
    every step worked, else 1 (the reason printed on stderr)."""
    rec = _start("recorder", rec_args, log_dir)
    mon = _start("monitor", mon_args, log_dir)
    sim = _start("simulator", sim_args, log_dir)
    procs = (sim, mon, rec)
    ok = True
    try:
        deadline = time.monotonic() + duration_s + 90.0
        while mon.proc.poll() is None:
            for p in (sim, rec):
                if p.proc.poll() is not None:
                    print(f"demo: {p.name} exited early with {p.proc.returncode}:\n{p.output()}", file=sys.stderr)
                    return 1
            if time.monotonic() > deadline:
                print(f"demo: the monitor did not finish in {duration_s + 90:g} s:\n{mon.output()}",
                      file=sys.stderr)
                return 1
            time.sleep(0.2)
    finally:
        codes = {p.name: p.stop(15.0) for p in procs}
    for name, code in codes.items():
        if code != 0:
            ok = False
            proc = {p.name: p for p in procs}[name]
            print(f"demo: {name} exited with {code}:\n{proc.output()}", file=sys.stderr)

    w = print
    w("", file=out)
    for ln in sim.lines("simulator: "):
        w(ln, file=out)
    for ln in mon.lines("monitor: "):
        w(ln.replace("; ", ";\n    "), file=out)
    for ln in rec.lines("recorder: "):
        w(ln, file=out)
    try:
        counts = _bag_counts(bag)
    except Exception as exc:
        print(f"demo: reading the bag {bag} back failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    w(f"bag {bag} (read back with rosbags): " + ", ".join(f"{t} {n}" for t, n in sorted(counts.items())),
      file=out)
    w(f"replay it against the twin: ./dev shell, then: nip-twin replay {bag}", file=out)
    if not any(t.endswith("/state") and n > 0 for t, n in counts.items()):
        print("demo: the bag holds no state samples", file=sys.stderr)
        ok = False
    if not mon.lines("monitor: "):
        print("demo: the monitor printed no summary", file=sys.stderr)
        ok = False
    return 0 if ok else 1


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nip_twin.nodes.demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=8.0, help="seconds of samples the monitor measures (default 8)")
    ap.add_argument("--params-file", default=None, help="ROS 2 parameter file (default: config/nip.yaml)")
    ap.add_argument("--bag", default=None, help="bag directory to write (default: runs/demo_<UTC time>)")
    ap.add_argument("-p", dest="overrides", action="append", default=[], metavar="NAME:=VALUE",
                    help="parameter override for the simulator (and the monitor's nip parameters), "
                         "e.g. -p speed_mpm:=480.0 (repeatable; doubles need a decimal point)")
    a = ap.parse_args(argv)
    if not (math.isfinite(a.duration) and 1.0 <= a.duration <= 3600):
        ap.error(f"--duration {a.duration:g} is out of range: allowed [1, 3600] s")
    bag = a.bag or os.path.join("runs", "demo_" + datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ"))
    return run(a.duration, a.params_file or _default_params_file(), _parse_overrides(a.overrides), bag)


if __name__ == "__main__":
    sys.exit(main())
