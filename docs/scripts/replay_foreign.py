"""The replay on the foreign (jitcdde) records of tests/test_plant_replay.py, printed: the
numbers docs/bags.md and docs/monitor.md quote for the measurement from the data alone, the
synchronised twin's innovation and the free run, at the generator's parameters and at the
default ones; then the same records read from the bearing accelerometers alone (two topics):
the innovation of a1 − a2. From the repository root:

    python docs/scripts/replay_foreign.py [--seed 1] [--folder runs/foreign]

(compiles the jitcdde model once into the folder, 40-90 s; each record then takes seconds.)
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1, help="the rig (tests/foreign/rigs.py draw_rig)")
    ap.add_argument("--folder", default="runs/foreign", help="where the module and the records go")
    args = ap.parse_args(argv)

    from nip_twin.bags.selection import Selection, load_selection
    from nip_twin.params import NipParameters
    from nip_twin.replay import format_report, replay_signals
    from tests.foreign import jitc, rigs
    from tests.test_plant_replay import _selection

    module = jitc.compiled_module(os.path.join(args.folder, "jitcdde"))
    for kind in ("growing", "decaying", "settled"):
        rec = rigs.make_record(module, os.path.join(args.folder, "records"), kind, args.seed)
        ps = load_selection(rec.path, _selection(rec))
        truth = rec.truth["operating_points"][0]
        print(f"=== {kind}: rig {args.seed}, truth: root {truth['growth_rate_per_s']:+.4f} 1/s, "
              f"{truth['frequency_Hz']:.4f} Hz; envelope of x1 − x2 at the end (last cycle) "
              f"{rec.truth['envelope_end']['y']['half_peak_to_peak'] * 1e6:.4g} µm; sensor noise "
              f"{rec.noise['displacement_m'] * 1e6:g} µm per displacement")
        for label, params in (("the generator's parameters", rec.params), ("the default parameters",
                                                                             NipParameters.default())):
            r = replay_signals(ps, params)
            print(f"--- at {label}: innovation RMS / sensor noise of x1 − x2 = "
                  f"{r.innovation_rms / (2 ** 0.5 * rec.noise['displacement_m']):.3g}")
            print(format_report(r))
        # the bearing accelerometers alone (two topics): the twin started and kept synchronised
        # from them; the innovation of a1 − a2 against its floor (scale-free)
        imu = {c.topic.split("/")[-2]: c.topic for c in rigs.mill_layout(rec.seed) if c.topic.endswith("imu")}
        acc = load_selection(rec.path, Selection(x1=f"{imu['bearing_ds']}:linear_acceleration.x",
                                                 x2=f"{imu['bearing_ts']}:-linear_acceleration.x", unit="g",
                                                 speed=_selection(rec).speed, speed_unit="m/min"))
        for label, params in (("the generator's parameters", rec.params), ("the default parameters",
                                                                             NipParameters.default())):
            r = replay_signals(acc, params)
            print(f"--- accelerometers only, at {label}: innovation of a1 − a2 = {r.innovation_ratio:.3g} × "
                  f"the noise floor over {r.innovation_revolutions} revolutions"
                  + (" (model mismatch)" if r.model_mismatch else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
