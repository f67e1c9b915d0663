#!/usr/bin/env python3
"""Re-record the sample bags of bags/ with the project's own nodes (docs/bags.md, "Sample bags").

    ./dev shell
    python docs/scripts/make_samples.py [--out bags] [--only stable_490mpm_1mm ...]

For each sample: a ``recorder`` process (topics state, contact_force, operating_point, zstd
chunks) and a ``simulator`` process at the sample's speed [m/min], thickness [mm] and
initial x1 [m], real time at 1 kHz, in a private namespace; the simulator is stopped after
the sample's duration [s], then the recorder (SIGINT: a complete bag). A sample that missed
the simulator's first sample on any topic (DDS discovery) is recorded again. Needs the ROS
environment.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nip_twin.bags import BagError, BagReader, load_recording

REPO = Path(__file__).resolve().parents[2]

SAMPLES = (
    # (bag name, speed m/min, thickness mm, initial x1 m, least duration s: the recorder stops once
    # its flushed part holds that much, so the bags hold more: 7.49 s and 14.91 s, docs/bags.md)
    ("stable_490mpm_1mm", 490.0, 1.0, 2.0e-5, 5.0),
    ("unstable_480mpm_1mm", 480.0, 1.0, 1.0e-5, 10.0),
)


def _record_sample(bag, node, env, v, s_mm, x0, dur):
    """One recording; returns the folder of the two processes' logs."""
    ns = "/nip"
    logs = tempfile.mkdtemp(prefix="nip_twin_samples_")
    rec_log = open(os.path.join(logs, "recorder.log"), "w")
    sim_log = open(os.path.join(logs, "simulator.log"), "w")
    rec = subprocess.Popen(node("recorder") + ["-r", f"__ns:={ns}", "-p", f"bag:={bag}",
                           "-p", "topics:=[state, contact_force, operating_point]",
                           "-p", "compression:=zstd"],
                           stdout=rec_log, stderr=subprocess.STDOUT, env=env)
    time.sleep(1.5)
    sim = subprocess.Popen(node("simulator") + ["-r", f"__ns:={ns}", "-p", f"speed_mpm:={v}",
                           "-p", f"thickness_mm:={s_mm}", "-p", f"initial_x1_m:={x0}"],
                           stdout=sim_log, stderr=subprocess.STDOUT, env=env)
    # wait until the flushed part of the bag holds about `dur` s of state samples
    end = time.monotonic() + dur + 60.0
    while time.monotonic() < end:
        time.sleep(0.5)
        try:
            n = BagReader(bag).scan().get(f"{ns}/state")
        except BagError:
            continue
        if n is not None and n.count >= dur * 1000.0 - 1100:
            break
    time.sleep(1.1)
    sim.send_signal(signal.SIGINT)
    sim.wait(10)
    time.sleep(0.5)
    rec.send_signal(signal.SIGINT)
    rc = rec.wait(10)
    rec_log.close()
    sim_log.close()
    if rc != 0 or not (Path(bag) / "metadata.yaml").exists():
        raise RuntimeError(f"recorder failed for {bag} (exit {rc}); logs in {logs}")
    return logs


def make_samples(out_dir="bags", samples=SAMPLES, log=print) -> list[Path]:
    """Record ``samples`` into ``out_dir``; returns the bags made."""
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    node = lambda n: [sys.executable, "-m", f"nip_twin.nodes.{n}", "--ros-args"]  # noqa: E731
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    made = []
    for name, v, s_mm, x0, dur in samples:
        bag = out / name
        if bag.exists():
            raise BagError(bag, "exists already: remove it to re-make the sample")
        for attempt in range(1, 4):
            logs = _record_sample(bag, node, env, v, s_mm, x0, dur)
            # a sample must start with the simulator's first sample on every topic (DDS
            # discovery may match one subscription later than another): check, else redo
            rec = load_recording(bag)
            ok = (rec.t_state.size >= dur * 1000 - 1100 and abs(rec.t_state.size - rec.t_force.size) <= 1
                  and rec.x1[0] == x0 and rec.t_state[0] == rec.t_force[0] == 0.0)
            if ok:
                break
            log(f"{bag}: attempt {attempt} missed the first samples (state {rec.t_state.size}, "
                f"force {rec.t_force.size}, first x1 {rec.x1[0]:g}); recording again")
            shutil.rmtree(bag)
        else:
            raise RuntimeError(f"could not record {bag} from the simulator's first sample; logs in {logs}")
        made.append(bag)
        log(f"made {bag} ({sum(f.stat().st_size for f in bag.iterdir())} bytes); logs {logs}")
    return made


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bags", help="folder of the sample bags (default bags)")
    ap.add_argument("--only", nargs="+", choices=[x[0] for x in SAMPLES], help="these samples only")
    a = ap.parse_args(argv)
    try:
        make_samples(a.out, [x for x in SAMPLES if not a.only or x[0] in a.only])
    except BagError as exc:
        print(f"make_samples: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
