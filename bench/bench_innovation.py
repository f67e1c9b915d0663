"""h. The synchronised twin's live innovation (nip_twin/replay/live.py) at 2.5 kHz: its CPU
cost per second of signal, against the monitor's own online estimator on the same stream
(the baseline, same run).

    python bench/bench_innovation.py [--json PATH] [--quick]

Stream: a rig record of the project's synthetic plant (``far_parameters()`` at 480 m/min,
growing from 1 µm, 5 s at 2.5 kHz, 0.05 µm noise on each displacement; written to a
temporary folder), x1 − x2 fed in 10 ms blocks (25 samples) as the monitor node receives
them. Timed: ``LiveInnovation.add_block`` over the whole stream (a restart and one revolution
of the twin per revolution, after one compile/warm-up pass), and
``OnlineVibrationEstimator.update_block`` over the same blocks; both single-threaded, CPU
time of this process, best of repeats. The row's value is the innovation's CPU share of one
core at 2.5 kHz; the ratio is its CPU time over the estimator's. A second row: the same
record's two bearing accelerations (the noise-free a1, a2 of truth.npz with 0.002 g of noise
each) fed pair by pair (``LiveInnovation.add_pair``, as the monitor node's stamp pairer gives
them: the history integrated in the band every revolution), against the estimator fed a1 − a2
sample by sample.
"""

from __future__ import annotations

import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from _common import best_of, cli, finish, row  # noqa: E402

BENCH = "h. live innovation"
FS = 2500.0
BLOCK = 25


def _stream(folder):
    import numpy as np

    from nip_twin.synthetic_plant import far_parameters, standard_layout, write_plant_recording

    write_plant_recording(os.path.join(folder, "rig"), far_parameters(speed_mpm=480.0),
                          standard_layout(noise_um=0.05), 5.0, FS, initial=(1e-6, 0.0, 0.0, 0.0), seed=11)
    c = np.load(os.path.join(folder, "rig", "truth.npz"))
    rng = np.random.default_rng(2)
    y = c["x1"] - c["x2"] + rng.normal(0.0, 2 ** 0.5 * 5e-8, c["t"].size)
    a = [c[k] + rng.normal(0.0, 0.002 * 9.80665, c["t"].size) for k in ("a1", "a2")]
    return c["t"], y, a


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator
    from nip_twin.replay.live import LiveInnovation
    from nip_twin.synthetic_plant import far_parameters

    with tempfile.TemporaryDirectory() as folder:
        t, y, (a1, a2) = _stream(folder)
    params = far_parameters(speed_mpm=480.0)
    blocks = [(t[i:i + BLOCK], y[i:i + BLOCK]) for i in range(0, t.size, BLOCK)]
    dur = float(t[-1] - t[0])

    def innovation():
        live = LiveInnovation(FS)
        live.set_parameters(params)
        for a, b in blocks:
            live.add_block(a, b)
        return live

    def estimator():
        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=FS))
        for a, b in blocks:
            est.update_block(a, b)
        return est

    tl, a1l, a2l, dl = t.tolist(), a1.tolist(), a2.tolist(), (a1 - a2).tolist()

    def accel_innovation():
        live = LiveInnovation(FS, accelerations=True)
        live.set_parameters(params)
        for ti_, u, v in zip(tl, a1l, a2l):
            live.add_pair(ti_, u, v)
        return live

    def accel_estimator():
        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=FS))
        for ti_, d in zip(tl, dl):
            est.update(ti_, d)
        return est

    innovation()                        # compile the integrator, warm the caches
    repeat = 1 if args.quick else 3
    ti = best_of(innovation, repeat)
    te = best_of(estimator, repeat)
    ta = best_of(accel_innovation, repeat)
    tae = best_of(accel_estimator, repeat)
    live = ti.out
    rows = [row(BENCH, "live innovation CPU at 2.5 kHz, x1 − x2 in 10 ms blocks (one twin revolution per "
                "revolution)", 100 * ti.cpu / dur, "% of a core",
                baseline="the monitor's online estimator on the same blocks", baseline_value=100 * te.cpu / dur,
                cpu_ratio=ti.cpu / te.cpu,
                note=f"{live.revolutions} revolutions over {dur:.1f} s; innovation {live.innovation_ratio:.3g} × "
                     f"the noise floor (the twin at the record's parameters); wall {ti.wall:.3f} s, CPU {ti.cpu:.3f} s; "
                     f"estimator CPU {te.cpu:.3f} s"),
            row(BENCH, "live innovation CPU at 2.5 kHz, two accelerometers pair by pair (the history "
                "integrated in the band every revolution)", 100 * ta.cpu / dur, "% of a core",
                baseline="the online estimator on a1 − a2 sample by sample", baseline_value=100 * tae.cpu / dur,
                cpu_ratio=ta.cpu / tae.cpu,
                note=f"{ta.out.revolutions} revolutions; innovation {ta.out.innovation_ratio:.3g} × the floor; "
                     f"CPU {ta.cpu:.3f} s; estimator CPU {tae.cpu:.3f} s")]
    finish(args, rows)


if __name__ == "__main__":
    main()
