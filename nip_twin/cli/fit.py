"""``nip-twin fit``: calibrate the twin to a plant's recordings (nip_twin.fit;
docs/calibration.md) and write the fitted parameters as a ROS 2 parameter file, with the
fit's uncertainty beside it (``<out>.fit.json``) for ``nip-twin chart --fit``."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..atomic import output_files
from ..jsonout import dumps
from .args import InputPath, OutputPath, add_json_flag, add_parameter_flags, load_parameters
from .recordings import add_selection_flags, selection_from_args


class RecordArg(InputPath):
    """``BAG`` or ``BAG@NAME=VALUE[,NAME=VALUE]``: a recording and, where it differs from
    the flags, its own operating point (thickness_mm, hold, nominal_force_N, ...)."""

    def __init__(self) -> None:
        super().__init__("any")
        self.__name__ = "recording"

    def __call__(self, text: str):
        import argparse

        from .args import SetItem

        path, _, rest = text.partition("@")
        p = super().__call__(path)
        changes = {}
        for item in filter(None, rest.split(",")):
            try:
                name, value = SetItem()(item)
            except argparse.ArgumentTypeError as exc:
                raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
            changes[name] = value
        return p, changes


def _fit_json(result, datasets, notes) -> dict:
    from ..fit.coordinates import COORDINATE, apply

    out = result.summary()
    at = datasets[0].operating_point(result.base)
    out.update({"base": result.base.to_mapping(), "fitted": apply(at, result.free, result.u).to_mapping(),
                "u": [float(x) for x in result.u], "covariance": np.asarray(result.covariance).tolist(),
                "coordinates": {n: COORDINATE[n] for n in result.free},
                "records": [{"name": d.name, "speed_mps": d.speed_mps, "samples": int(d.t_s.size),
                             "signals": list(d.quantities)} for d in datasets],
                "notes": notes})
    return out


def cmd_fit(args) -> int:
    from ..fit import fit
    from ..fit.records import dataset_from_recording

    base = load_parameters(args)
    sel = selection_from_args(args)
    datasets, notes = [], []
    for path, changes in args.path:
        d, n = dataset_from_recording(path, base.with_values(**changes) if changes else base, sel, overrides=changes)
        datasets.append(d)
        notes.extend(x for x in n if x not in notes)      # the same selection note for every recording: once
    with warnings.catch_warnings(record=True) as caught:      # said once, in words, below
        warnings.simplefilter("always")
        result = fit(datasets, base, free=args.free, undetermined=args.undetermined)
        hypothesis = None
        if args.identical_rolls:
            from ..fit import compare_identical_rolls

            hypothesis = compare_identical_rolls(result, datasets)
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        if text not in notes:
            notes.append(text)
    out = Path(args.out)
    at = datasets[0].operating_point(base)     # the plant as first recorded: its speed and load
    side = out.with_suffix(".fit.json")
    summary = _fit_json(result, datasets, notes)
    if hypothesis is not None:
        summary["identical_rolls"] = {"statistic": hypothesis.statistic, "dof": hypothesis.dof,
                                      "p_value": hypothesis.p_value, "holds": hypothesis.holds,
                                      "tied_values": hypothesis.tied.values, "text": hypothesis.text()}
    with output_files(out, side) as (tmp_yaml, tmp_json):     # both whole, or neither (nip_twin/atomic.py)
        result.to_parameter_file(tmp_yaml, at=at)
        tmp_json.write_text(dumps(summary, indent=1))
    if args.json:
        print(dumps(summary))
        return 0
    for n in notes:
        print(f"note: {n}")
    iv = result.intervals()
    print(f"fitted {len(result.free)} parameter(s) to {len(datasets)} record(s) in {result.time_s:.1f} s "
          f"({result.nfev} model runs):")
    print("| parameter | value | standard error | 95 % interval | verdict |")
    print("|---|---|---|---|---|")
    se = result.standard_errors
    for name, v in result.values.items():
        verdict = result.verdicts.get(name)
        print(f"| {name} | {v:.6g} | {se[name]:.3g} | [{iv[name][0]:.6g}, {iv[name][1]:.6g}] | "
              f"{verdict.status if verdict else ''} |")
    for c in result.combinations:
        print(f"determined combination: {c['text']} = {c['value']:.5g} ± {c['half_width']:.2g} (95 %)")
    corr = result.correlation
    strong = [(result.free[i], result.free[j], corr[i, j]) for i in range(len(result.free))
              for j in range(i) if abs(corr[i, j]) > 0.9]
    for a, b, c in strong:
        print(f"correlated: {a} and {b} ({c:+.3f}): the records fix a combination of them better than each")
    for w in result.warnings:
        print(f"warning: {w}")
    if hypothesis is not None:
        print(hypothesis.text())
    print(f"wrote {out} (a parameter file for the simulator, the monitor and the replay) and {side}")
    return 0


def register(sub) -> None:
    from ..fit.coordinates import FITTABLE

    sp = sub.add_parser("fit")
    sp.add_argument("path", nargs="+", type=RecordArg(), metavar="BAG[@NAME=VALUE,...]",
                    help="recordings, each at its own operating point (speed and load from the recording; "
                    "thickness, hold from the flags or after '@', e.g. runs/a@thickness_mm=0.95)")
    add_parameter_flags(sp)
    add_selection_flags(sp)
    sp.add_argument("--free", nargs="+", choices=FITTABLE, metavar="NAME",
                    help="parameters to fit (default: what the given signals determine); one of "
                    + ", ".join(FITTABLE))
    sp.add_argument("--identical-rolls", action="store_true",
                    help="also fit one mass, stiffness and damping for both rolls and compare (likelihood ratio)")
    sp.add_argument("--undetermined", choices=("raise", "warn"), default="raise",
                    help="a free parameter the records do not determine: refuse (default) or warn")
    sp.add_argument("--out", type=OutputPath((".yaml", ".yml")), required=True,
                    help="the fitted ROS 2 parameter file (and OUT.fit.json: the fit's uncertainty)")
    add_json_flag(sp)
    sp.set_defaults(func=cmd_fit)

