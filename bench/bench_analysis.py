"""Analysis wall times: a 200 × 200 stability chart and one normal form.

    .venv/bin/python bench/bench_analysis.py [--json out.json] [--quick]

Baseline: one ``rightmost_roots(A0, A1, τ, count=4)`` call (spectral collocation + Newton +
winding check) on the default linearisation at 490 m/min, s = 1 mm.
* ``stability_chart`` on 200 speeds (480–540 m/min) × 200 thicknesses (0.7–1.4 mm), default
  (identical rolls: closed-form D-subdivision count, vectorised);
* the same chart for non-identical rolls (mass2 +10 %): exact two-roll D-subdivision
  (``lobes_general``), ratio against the identical-roll chart of the same run (goal < 1 s);
* the same by the reference method (one spectral rightmost-roots call per point,
  ``method="spectral"``), timed on 20 points and extrapolated to 40 000 (the note says so);
* ``normal_form`` at 490 m/min (Hopf point nearest 1 mm and g1, g2).
"""

from __future__ import annotations

import numpy as np

from _common import best_of, cli, finish, row

BENCH = "d. analysis"


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    from nip_twin.analysis.normal_form import normal_form
    from nip_twin.analysis.roots import rightmost_roots
    from nip_twin.analysis.stability import stability_chart
    from nip_twin.model import first_order_system
    from nip_twin.params import NipParameters

    repeat = 2 if args.quick else 5
    p = NipParameters.default().with_values(speed_mpm=490.0, thickness_mm=1.0)
    a0, a1 = first_order_system(p)
    base_s = best_of(lambda: rightmost_roots(a0, a1, p.delay_s, count=4), repeat, min_time=0.3).wall
    rows = [row(BENCH, "one rightmost_roots call (count=4), baseline", base_s, "s")]

    speeds = np.linspace(480.0, 540.0, 200) / 60.0
    thick = np.linspace(0.7e-3, 1.4e-3, 200)
    tc = best_of(lambda: stability_chart(p, speeds, thick), repeat)
    chart_s, counts = tc.wall, tc.out
    rows.append(row(BENCH, "stability_chart 200 × 200 (identical rolls, closed form)", chart_s, "s",
                    baseline="one rightmost_roots", baseline_value=base_s,
                    note=f"{int(np.count_nonzero(counts))} of 40000 points unstable"))

    q = p.with_values(mass2_kg=1.1 * p.mass2_kg)
    tg = best_of(lambda: stability_chart(q, speeds, thick), repeat)
    rows.append(row(BENCH, "stability_chart 200 × 200, non-identical rolls (exact two-roll "
                    "D-subdivision)", tg.wall, "s", baseline="identical-roll chart",
                    baseline_value=chart_s, cpu_ratio=tg.cpu / tc.cpu, goal="< 1 s",
                    note=f"mass2 +10 %; {int(np.count_nonzero(tg.out))} of 40000 points unstable"))
    sub_v, sub_s = speeds[::10][:20], np.full(20, 1.0e-3)
    import time

    t0 = time.perf_counter()
    for v, s in zip(sub_v, sub_s):
        stability_chart(q, [v], [s], method="spectral")
    per_point = (time.perf_counter() - t0) / len(sub_v)
    rows.append(row(BENCH, "the same chart by the spectral reference (method='spectral')",
                    per_point * 40000, "s", baseline="one rightmost_roots", baseline_value=base_s,
                    note="timed on 20 points, extrapolated to 40000"))

    tn = best_of(lambda: normal_form(p), max(1, repeat - 2))
    nf_s, nf = tn.wall, tn.out
    rows.append(row(BENCH, "normal_form (Hopf point nearest 1 mm, g1, g2)", nf_s, "s",
                    baseline="one rightmost_roots", baseline_value=base_s,
                    note=f"s_c = {1e3 * nf.critical_thickness_m:.4g} mm, {nf.kind}"))
    finish(args, rows)


if __name__ == "__main__":
    main()
