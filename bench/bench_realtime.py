"""Real-time factor of the simulator's stepping: simulated seconds per wall second, one core.

    .venv/bin/python bench/bench_realtime.py [--seconds 10] [--json out.json] [--quick]

As the simulator node steps (nip_twin/nodes/simulator.py defaults): sample rate 1 kHz,
step 1e-4 s (record_every = 10), blocks of block_duration_s = 0.01 s, i.e.
``NipIntegrator.advance_steps(100)`` repeatedly, default parameters at 490 m/min, from a
1e-6 m kick. Also: the same stepping in one call (no per-call overhead; shows what the
block size costs), blocks of 0.001 s (the node's smallest block), and the same code as pure
Python (``NUMBA_DISABLE_JIT=1``, the fallback without numba; 0.2 s simulated, in a
subprocess). Only the stepping: publishing is the node's cost, not measured here. Baseline
of the ratios: the wall clock (RTF) and the goal of 50.
"""

from __future__ import annotations

import os
import subprocess
import sys

from _common import KICK, ROOT, best_of, cli, finish, row

BENCH = "c. real-time factor"
GOAL = 50.0


def _rtf(p, seconds, block_steps, repeat):
    from nip_twin.integrator import NipIntegrator

    total = int(round(seconds / 1e-4))

    def run():
        integ = NipIntegrator(p, dt_s=1e-4, initial=(KICK, 0, 0, 0), record_every=10)
        for _ in range(total // block_steps):
            integ.advance_steps(block_steps)

    run_warm = NipIntegrator(p, dt_s=1e-4, initial=(KICK, 0, 0, 0), record_every=10)
    run_warm.advance_steps(block_steps)
    t = best_of(run, repeat)
    return seconds / t.wall, seconds / t.cpu


def main(argv=None):
    args = cli(__doc__.splitlines()[0],
               lambda a: a.add_argument("--seconds", type=float, default=10.0)).parse_args(argv)
    from nip_twin.params import NipParameters

    p = NipParameters.default().with_values(speed_mpm=490.0)
    repeat = 2 if args.quick else 5
    rows = []
    node, node_cpu = _rtf(p, args.seconds, 100, repeat)
    rows.append(row(BENCH, "NipIntegrator.advance_steps(100) blocks (node default: 1 kHz, dt 1e-4 s, 0.01 s blocks)",
                    node, "sim s / wall s", baseline="goal", baseline_value=GOAL, cpu_ratio=node_cpu / GOAL,
                    goal="ratio >= 1 (RTF >= 50)", note=f"RTF on CPU time {node_cpu:.0f}"))
    fine, fine_cpu = _rtf(p, args.seconds, 10, repeat)
    rows.append(row(BENCH, "same, 0.001 s blocks (advance_steps(10))", fine, "sim s / wall s",
                    baseline="goal", baseline_value=GOAL, cpu_ratio=fine_cpu / GOAL,
                    note=f"RTF on CPU time {fine_cpu:.0f}"))
    one, one_cpu = _rtf(p, args.seconds, int(round(args.seconds / 1e-4)), repeat)
    rows.append(row(BENCH, f"same, one call of {args.seconds:g} s", one, "sim s / wall s",
                    baseline="0.01 s blocks", baseline_value=node, cpu_ratio=one_cpu / node_cpu,
                    note="ratio: per-call overhead of the blocks"))
    code = (f"import sys; sys.path.insert(0, {os.path.join(ROOT, 'bench')!r}); import bench_realtime as b;"
            "from nip_twin.params import NipParameters as P;"
            "print(*b._rtf(P.default().with_values(speed_mpm=490.0), 0.2, 100, 1))")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    pure, pure_cpu = (float(x) for x in out.stdout.strip().splitlines()[-1].split())
    rows.append(row(BENCH, "pure Python (NUMBA_DISABLE_JIT=1), 0.01 s blocks", pure, "sim s / wall s",
                    baseline="numba, 0.01 s blocks", baseline_value=node, cpu_ratio=pure_cpu / node_cpu,
                    note="0.2 s simulated; what numba earns"))
    finish(args, rows)


if __name__ == "__main__":
    main()
