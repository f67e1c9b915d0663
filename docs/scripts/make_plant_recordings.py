"""Two plant-like recordings of a test rig for the calibration walk-through (docs/calibration.md).

    python docs/scripts/make_plant_recordings.py [--out rig] [--duration-s 3] [--speeds-mpm 480 486]

The twin at nip_twin.synthetic_plant.far_parameters() (a nip far from the defaults), written
with rosbags as a mill records it (nip_twin.synthetic_plant.standard_layout(): force in kN
on /plant/nip/force, both displacements in µm on /plant/nip/displacement, accelerometers in
g, speed in m/min and load in kN at 1 Hz), white noise on every signal, 2.5 kHz; the truth
beside each (truth.json, truth.npz). One recording per speed: OUT/rig_<speed>.
"""

import argparse
import sys
from pathlib import Path

from nip_twin.synthetic_plant import far_parameters, standard_layout, write_plant_recording


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="rig", help="folder for the recordings (default: rig)")
    ap.add_argument("--duration-s", type=float, default=3.0, help="length of each recording [s] (default 3)")
    ap.add_argument("--speeds-mpm", type=float, nargs="+", default=[480.0, 486.0],
                    help="one recording per speed [m/min] (default 480: growing, 486: decaying)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for v in args.speeds_mpm:
        path = out / f"rig_{v:g}"
        truth = write_plant_recording(path, far_parameters(speed_mpm=v), standard_layout(), args.duration_s,
                                      2500.0, seed=int(v))
        root = truth["operating_points"][0]
        print(f"wrote {path}: {v:g} m/min, rightmost root {root['growth_rate_per_s']:+.4f} 1/s at "
              f"{root['frequency_Hz']:.3f} Hz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
