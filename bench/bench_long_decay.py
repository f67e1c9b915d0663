"""Long decay: the cost of 10 s of simulation late in a decaying run against early in it.

    .venv/bin/python bench/bench_long_decay.py [--json out.json]

The default point (490 m/min, 1 mm, stable) from x1 = 1 µm: the motion decays by about
e^(-1.3 t), through 1e-300 m after ~400 s. Baseline: the best of five 10 s windows between
10 and 60 s simulated; figure: the best of five windows from 410 s on, timed alternately with
the baseline's (so both see the same machine) (where, without
``model.FLUSH_TO_ZERO``, the state would be subnormal and each step ~30x dearer).
Goal: ratio ≤ 1.5 (the same work per step whatever the amplitude).
"""

from __future__ import annotations

import time

from _common import cli, finish, row

BENCH = "g. long decay"


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    from nip_twin.integrator import NipIntegrator
    from nip_twin.params import NipParameters

    p = NipParameters.default()
    late_integ = NipIntegrator(p, initial=(1e-6, 0.0, 0.0, 0.0), record_every=10)
    late_integ.advance_steps(4_100_000)               # to 410 s (compiles, too)
    early_integ = NipIntegrator(p, initial=(1e-6, 0.0, 0.0, 0.0), record_every=10)
    early_integ.advance_steps(100_000)                # to 10 s
    early, late = [], []
    for _ in range(5):                                # alternate: both see the same machine
        for integ, out in ((early_integ, early), (late_integ, late)):
            t0 = time.process_time()
            s = integ.advance_steps(100_000)
            out.append(time.process_time() - t0)
    amp = float(abs(s.x1).max())
    rows = [row(BENCH, "CPU per 10 s simulated, after 410 s", min(late) * 1e3, "ms",
                "the same, 10-60 s", min(early) * 1e3, goal="≤ 1.5",
                note=f"max |x1| in the last window {amp:.3g} m")]
    finish(args, rows)


if __name__ == "__main__":
    main()
