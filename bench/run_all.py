"""Run every benchmark and print one markdown report (called by bench/run).

    bench/run [--quick] [--out FILE]

Each benchmark script runs in its own process (``--json`` to a temporary file); bench_single's
jitcdde tolerance at equal accuracy is passed to bench_ensemble. Every figure's ratio is
against a baseline measured in the same run (see each script's docstring). Monitor latency and
recording (bench_monitor_latency.py, bench_recording.py) start ROS nodes: run bench/run after
``eval "$(./dev env)"`` (with ROS_DOMAIN_ID of your own), else their rows say "not measured". The estimator
table comes from bench/bench_estimators.py (its author's script, printed as it prints it).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _common import machine, markdown, row  # noqa: E402

# e. monitor latency and f. recording need the ROS environment (eval "$(./dev env)"): without
# rclpy each script prints its rows as "not measured" with the reason; if one fails, these stand.
ROS_FALLBACK = {
    "bench_monitor_latency.py": [
        row("e. monitor", "end-to-end latency, state publish → status including it, median / p99, 1 kHz input",
            "not measured", "ms", note="bench_monitor_latency.py failed (see stderr)"),
        row("e. monitor", "end-to-end latency, median / p99, 10 kHz input", "not measured", "ms",
            note="bench_monitor_latency.py failed (see stderr)")],
    "bench_recording.py": [
        row("f. recording", "messages/s recorded with no loss (published vs recorded), 1 kHz",
            "not measured", "msg/s", note="bench_recording.py failed (see stderr)"),
        row("f. recording", "messages/s recorded with no loss, 10 kHz (10× the default rate)",
            "not measured", "msg/s", note="bench_recording.py failed (see stderr)")],
}


def _run(script, args, tmp):
    out = os.path.join(tmp, script + ".json")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, os.path.join(HERE, script), "--json", out, *args],
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"bench/run: {script} failed (exit {proc.returncode})")
    with open(out) as f:
        data = json.load(f)
    # Lines the script prints after its table (search logs, agreement checks).
    tail = proc.stdout.split("\n\n", 1)[1].strip() if "\n\n" in proc.stdout else ""
    return data, tail, wall


def main(argv=None):
    ap = argparse.ArgumentParser(description="run all nip_twin benchmarks")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter runs (smoke run)")
    ap.add_argument("--out", help="also write the report to this file")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    info = machine()
    q = ["--quick"] if args.quick else []
    rows, notes, walls = [], [], {}
    with tempfile.TemporaryDirectory() as tmp:
        single, tail, walls["bench_single"] = _run("bench_single.py", q + (["--duration", "2"] if args.quick else []), tmp)
        rows += single["rows"]
        notes.append(("bench_single: jitcdde tolerance search (atol, rtol, wall s, max error m)", tail))
        ex = single["extra"]
        ens_args = list(q) + (["--duration", "0.2", "--jitcdde-points", "2"] if args.quick else [])
        if "jitcdde_atol" in ex:
            ens_args += ["--jitcdde-atol", repr(ex["jitcdde_atol"]), "--jitcdde-rtol", repr(ex["jitcdde_rtol"])]
        ens, tail, walls["bench_ensemble"] = _run("bench_ensemble.py", ens_args, tmp)
        rows += ens["rows"]
        notes.append(("bench_ensemble: agreement", tail))
        rt, _, walls["bench_realtime"] = _run("bench_realtime.py", q + (["--seconds", "2"] if args.quick else []), tmp)
        rows += rt["rows"]
        an, _, walls["bench_analysis"] = _run("bench_analysis.py", q, tmp)
        rows += an["rows"]
        ld, _, walls["bench_long_decay"] = _run("bench_long_decay.py", [], tmp)
        rows += ld["rows"]
        be, _, walls["bench_batch_estimator"] = _run("bench_batch_estimator.py", q, tmp)
        rows += be["rows"]
        orb, _, walls["bench_orbits"] = _run("bench_orbits.py", q, tmp)
        rows += orb["rows"]
        ft, _, walls["bench_fit"] = _run("bench_fit.py", q, tmp)
        rows += ft["rows"]
        inn, _, walls["bench_innovation"] = _run("bench_innovation.py", q, tmp)
        rows += inn["rows"]
        ing, _, walls["bench_monitor_ingest"] = _run("bench_monitor_ingest.py", q, tmp)
        rows += ing["rows"]
    t0 = time.perf_counter()
    est = subprocess.run([sys.executable, os.path.join(HERE, "bench_estimators.py"), "--seconds",
                          "1" if args.quick else "3", "--repeat", "2"], capture_output=True, text=True)
    walls["bench_estimators"] = time.perf_counter() - t0
    rows.append(row("e. monitor", "estimator throughput on a synthetic recorded signal",
                    "see the estimators table", "samples/s", note="bench/bench_estimators.py"))
    with tempfile.TemporaryDirectory() as tmp:
        for script, fallback in ROS_FALLBACK.items():
            try:
                data, _, walls[script[:-3]] = _run(script, q, tmp)
                rows += data["rows"]
            except SystemExit as exc:
                sys.stderr.write(f"{exc}\n")
                rows += fallback
    total = time.perf_counter() - t_start

    lines = ["## Machine", "",
             "| nproc | CPU | python | numpy | numba | jitcdde | load average at start (1, 5, 15 min) | OPENBLAS_CORETYPE |",
             "|---|---|---|---|---|---|---|---|",
             f"| {info['nproc']} | {info['cpu']} | {info['python']} | {info['numpy']} | {info['numba']} | "
             f"{info['jitcdde']} | {info['load_average']} | {info['OPENBLAS_CORETYPE']} |", "",
             "## Results" + (" (--quick: smoke run, not for the record)" if args.quick else ""), "",
             markdown(rows), "",
             "## Monitor estimators (bench/bench_estimators.py)", "",
             est.stdout.strip() if est.returncode == 0 else f"bench_estimators.py failed: {est.stderr.strip()[-500:]}",
             ""]
    for title, text in notes:
        if text:
            lines += [f"### {title}", "", "```", text, "```", ""]
    lines.append("Wall time per script: " + ", ".join(f"{k} {v:.0f} s" for k, v in walls.items())
                 + f"; total {total:.0f} s.")
    report = "\n".join(lines)
    print(report)
    if args.out:
        with open(args.out, "w") as f:
            f.write(report + "\n")


if __name__ == "__main__":
    main()
