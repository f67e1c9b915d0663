"""The trend over recordings (nip_twin/trend.py, ``nip-twin trend``) on a series the test makes:
eight recordings of the twin written by the project's bag writer, their metadata start times
two days apart, while the cover wears (the thickness drifts down at a steady rate, with a
day-to-day scatter) towards the critical thickness of the 490 m/min point. The forecast must
hold the generator's crossing time (where the drifted thickness reaches the critical one,
found here from the rightmost root's sign, not by the trend's crossing search) within its
stated 95 % interval."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from nip_twin import bags, cli, trend
from nip_twin.analysis.stability import rightmost
from nip_twin.bags import BagWriter
from nip_twin.integrator import simulate_sampled
from nip_twin.params import NipParameters

from tests.bags.bag_helpers import QOS, find_msg, typestore

FS = 1000.0
DURATION_S = 1.0                  # short: the batch fit of each costs ~2 s of CPU on a loaded machine
NOISE_M = 2e-9                    # white sensor noise on x1 [m]
EPOCH_S = 1.80e9                  # 2027-01-15
DAYS = np.arange(8) * 2.0 + np.array([0.0, 0.3, 0.1, 0.4, 0.2, 0.0, 0.35, 0.15])   # not on the hour
S0_MM = 1.02                      # cover thickness at day 0
CROSS_DAY = 20.0                  # the generator's crossing (by construction of the rate below)
SCATTER_MM = 0.002                # day-to-day scatter of the recorded thickness


def critical_thickness_mm(p: NipParameters) -> float:
    """The stability boundary just below 1 mm at 490 m/min, from the rightmost root's real part."""
    return brentq(lambda s: rightmost(p.with_values(thickness_mm=s), 1)[0].real, 0.92, 1.0, xtol=1e-12)


def write_recording(path, params: NipParameters, start_ns: int, rng) -> None:
    ts = typestore()
    T = ts.types
    run, _, _ = simulate_sampled(params, FS, int(DURATION_S * FS) + 1, (2e-6, 0.0, 0.0, 0.0))
    x1 = run.x1 + rng.normal(0.0, NOISE_M, run.t.size)
    w = BagWriter(path, fsync=False)
    for topic, typ in (("/nip/state_batch", "nip_twin_msgs/msg/NipStateBatch"),
                       ("/nip/operating_point", "nip_twin_msgs/msg/OperatingPoint")):
        d, h = bags.msgdef_for(typ, find_msg)
        w.add_topic(topic, typ, d, h, QOS)

    def header(ns):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id="nip")

    op = T["nip_twin_msgs/msg/OperatingPoint"](
        header=header(start_ns), speed=params.speed_mps, speed_mpm=params.speed_mps * 60, thickness=params.thickness_m,
        thickness_mm=params.thickness_m * 1e3, nominal_force=params.static_force_N,
        nominal_penetration=params.penetration_m, delay=params.delay_s, held=params.hold)
    w.write("/nip/operating_point", start_ns, bytes(ts.serialize_cdr(op, "nip_twin_msgs/msg/OperatingPoint")))
    n, k = run.t.size, 100
    for i in range(0, n, k):
        sl = slice(i, min(i + k, n))
        ns = start_ns + int(round(i / FS * 1e9))
        m = T["nip_twin_msgs/msg/NipStateBatch"](
            header=header(ns), sample_period=1.0 / FS, x1=x1[sl], x2=run.x2[sl], v1=run.v1[sl],
            v2=run.v2[sl], penetration=run.delta[sl], contact_half_width=run.half_width[sl],
            contact_force=run.force[sl], contact_lost=run.force[sl] <= 0.0)
        w.write("/nip/state_batch", ns, bytes(ts.serialize_cdr(m, "nip_twin_msgs/msg/NipStateBatch")))
    w.close()


@pytest.fixture(scope="module")
def series(tmp_path_factory):
    base = NipParameters.default()          # 490 m/min
    s_c = critical_thickness_mm(base)
    rate = (S0_MM - s_c) / CROSS_DAY        # mm/day
    rng = np.random.default_rng(24)
    folder = tmp_path_factory.mktemp("weeks")
    thick = S0_MM - rate * DAYS + rng.normal(0.0, SCATTER_MM, DAYS.size)
    for j, (d, s) in enumerate(zip(DAYS, thick)):
        write_recording(folder / f"day{j:02d}", base.with_values(thickness_mm=float(s)),
                        int(round((EPOCH_S + d * 86400.0) * 1e9)), rng)
    return folder, s_c, thick


@pytest.fixture(scope="module")
def report(series, tmp_path_factory):
    folder, _, _ = series
    png = tmp_path_factory.mktemp("fig") / "trend.png"
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(["trend", str(folder), "--json", "--plot", str(png)]) == 0
    return json.loads(out.getvalue()), png


def test_per_recording_rows(series, report):
    folder, s_c, thick = series
    rows = report[0]["recordings"]
    assert len(rows) == 8
    # time from the metadata start time, in order
    assert [r["time_source"] for r in rows] == ["metadata start time"] * 8
    assert [r["time_s"] for r in rows] == pytest.approx(EPOCH_S + DAYS * 86400.0, abs=1e-3)
    for r, s in zip(rows, thick):
        assert r["operating_point_source"] == "recording" and r["speed_mps"] * 60 == pytest.approx(490.0)
        assert r["thickness_m"] * 1e3 == pytest.approx(s, rel=1e-12)
        # the twin's margin: distance to the critical thickness (the root-sign one, to 1 nm)
        assert r["critical_thickness_m"] * 1e3 == pytest.approx(s_c, abs=1e-6)
        assert r["margin_m"] * 1e3 == pytest.approx(s - s_c, abs=1e-6) and r["stable"]
        # measured: the batch fit of the decay is the nip mode's characteristic root (the root
        # nearest the measured frequency; the rightmost one can be a roll mode at 45 Hz), each
        # inside the fit's own 95 % interval (±1.96 se). Measured: frequency +1.3 to +1.8 se,
        # growth −0.4 to −0.1 se (the same sign throughout: the kick's delay modes beyond the
        # fit's six; with max_modes 10 the detection test stops at 8 and both read 0.2–0.4 se).
        # One record (1.0016 mm) read −14.6 se in frequency before the batch fit took a
        # strongly damped transient beside the nip mode as a mode of its own (batch._duplicate)
        roots = rightmost(NipParameters.default().with_values(thickness_mm=float(s)), 8)
        lam = min(roots, key=lambda z: abs(abs(z.imag) / (2 * math.pi) - r["frequency_Hz"]))
        assert r["growth_rate_per_s"] < 0
        assert r["growth_rate_per_s"] == pytest.approx(lam.real, abs=1.96 * r["growth_rate_se_per_s"])
        f_nip = abs(lam.imag) / (2 * math.pi)
        assert r["frequency_Hz"] == pytest.approx(f_nip, abs=1.96 * r["frequency_se_Hz"]), (s, r["frequency_Hz"], f_nip)
        # the mode is the nip's (82.9 Hz): closer to it than half the gap to any other root's frequency
        gap = min(abs(abs(z.imag) / (2 * math.pi) - f_nip) for z in roots if z is not lam)
        assert abs(r["frequency_Hz"] - f_nip) < 0.5 * gap and 82.0 < f_nip < 84.0
        assert r["mark_spacing_m"] == pytest.approx(490.0 / 60.0 / r["frequency_Hz"], rel=1e-12)
    # the margin shrinks as the cover wears: so does the decay
    g = [r["growth_rate_per_s"] for r in rows]
    assert g[-1] > g[0]


def test_forecast_holds_the_generators_crossing(series, report):
    out, png = report
    (fc,) = out["forecasts"]
    assert fc["steady"] and fc["n"] == 8 and not fc["weighted"]
    true_cross_s = EPOCH_S + CROSS_DAY * 86400.0
    lo, hi = fc["crossing_interval_s"]
    assert lo <= true_cross_s <= hi, (lo, true_cross_s, hi)
    # an interval that says something: narrower than the time left
    assert fc["half_width_days"] < 0.5 * fc["days_after_last"]
    assert fc["days_after_last"] == pytest.approx((fc["crossing_time_s"] - out["recordings"][-1]["time_s"]) / 86400.0)
    assert fc["text"].startswith("at this rate the 490 m/min point becomes unstable in ")
    assert "± " in fc["text"] and "days (95 %)" in fc["text"]
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table_and_a_fitted_twin(series, tmp_path, capsys):
    folder, s_c, thick = series
    bag = folder / "day00"
    # a saved fit (the fields nip-twin fit writes that the trend reads): another c_e moves s_c
    fitted = NipParameters.default().with_values(relaxation_fraction=0.03)
    fit = tmp_path / "day00.fit.json"
    fit.write_text(json.dumps({"fitted": fitted.to_mapping(), "values": {"relaxation_fraction": 0.03},
                               "intervals_95": {"relaxation_fraction": [0.028, 0.032]},
                               "free": ["relaxation_fraction"], "u": [0.0], "covariance": [[1.0]]}))
    p = trend.trend_point(bag, fit=trend.load_fit(fit))
    assert p.fit["intervals_95"]["relaxation_fraction"] == [0.028, 0.032]
    s_c_fit = critical_thickness_mm(fitted)
    assert abs(s_c_fit - s_c) > 1e-3                  # the check below can tell the two twins apart
    assert p.critical_thickness_m * 1e3 == pytest.approx(s_c_fit, abs=1e-6)
    assert p.thickness_m * 1e3 == pytest.approx(thick[0], rel=1e-12)   # the recorded point, on the fitted twin
    table = trend.format_table([p], trend.forecasts([p]))
    assert "relaxation_fraction 0.03 [0.028, 0.032]" in table and "fewer than 4" in table
    # bad input: a fit count that does not match, a file that is not a fit
    assert cli.main(["trend", str(bag), str(bag), "--fit", str(fit)]) == 2
    assert "--fit given 1 time(s) for 2 recording(s)" in capsys.readouterr().err
    (tmp_path / "bad.fit.json").write_text("{}")
    assert cli.main(["trend", str(bag), "--fit", str(tmp_path / "bad.fit.json")]) == 2
    assert "not a saved fit" in capsys.readouterr().err


def test_forecast_regression_by_hand():
    day = 86400.0
    t = EPOCH_S + np.arange(6) * day
    # an exact line: margin 50 µm falling 5 µm/day -> zero on day 10, no scatter, no width
    f = trend.forecast(t, 50e-6 - 5e-6 * np.arange(6), speed_mps=8.0)
    assert f.steady and f.crossing_time_s == pytest.approx(EPOCH_S + 10 * day, abs=1e-3)
    assert f.days_after_last == pytest.approx(5.0) and f.half_width_days == pytest.approx(0.0, abs=1e-9)
    # growing, or flat within the scatter: no forecast
    assert not trend.forecast(t, 1e-6 * np.arange(6)).steady
    assert not trend.forecast(t, [5e-6, 6e-6, 4e-6, 5.5e-6, 4.5e-6, 5e-6]).steady
    assert "fewer than 4" in trend.forecast(t[:3], [3e-6, 2e-6, 1e-6]).text
    # delta method against a hand computation: y = [4, 3, 2.5, 1] µm at days 0..3
    y = np.array([4.0, 3.0, 2.5, 1.0]) * 1e-6
    f = trend.forecast(t[:4], y)
    # OLS: Sxx = 5, Sxy = -4.75: b = -0.95 µm/day, a = 2.625 + 0.95 * 1.5 = 4.05 µm; t* = 4.05/0.95 = 4.263158 days
    assert f.slope_m_per_day == pytest.approx(-0.95e-6, rel=1e-12)
    assert (f.crossing_time_s - t[0]) / day == pytest.approx(4.263158, rel=1e-6)
    # s² = Σr²/(n - 2), cov = (XᵀX)⁻¹ s², var(t*) by the delta method
    X = np.column_stack([np.ones(4), np.arange(4.0)])
    r = y * 1e6 - X @ np.array([4.05, -0.95])
    cov = np.linalg.inv(X.T @ X) * (r @ r / 2)
    tc = 4.05 / 0.95
    se = math.sqrt(cov[0, 0] + 2 * tc * cov[0, 1] + tc ** 2 * cov[1, 1]) / 0.95
    assert f.crossing_se_s / day == pytest.approx(se, rel=1e-9)
    assert f.half_width_days == pytest.approx(4.302653 * se, rel=1e-6)    # t_0.975 with 2 dof
