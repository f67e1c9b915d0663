"""The trend over recordings of days or weeks, and when the margin reaches zero (issue 24).

Per recording (:func:`trend_point`): its time (the bag's ``metadata.yaml`` start time, else
its first log time), the operating point (its last ``OperatingPoint`` message, else the base
parameters), the measured vibration of the signal (x1 − x2, else the contact force) by the
batch estimator over the whole record (:func:`nip_twin.estimators.estimate_modes`: growth rate
(< 0: a decay), frequency, each ± its standard error, amplitude at the end of the record), the
marks on the web (:mod:`nip_twin.web_marks`), and the twin's margin at that operating point
(:func:`nip_twin.analysis.stability.assess`): the distance to the nearest critical thickness,
positive where the point is stable and negative where it is not, and the nearest stable speed.
With a saved fit (``nip-twin fit``'s OUT.fit.json) the twin is the fitted one, and the fitted
parameters are reported with their 95 % intervals.

The forecast (:func:`forecast`): per operating speed with at least :data:`MIN_POINTS`
recordings, a weighted linear regression of the margin against time, m(t) = a + b t
(weights 1/σ² where every margin has a standard error σ; otherwise equal weights, the scatter
about the line estimating σ). Where the margin shrinks steadily (b < 0 with b / σ_b <
−:data:`STEADY_T`, and the last margin > 0), the crossing time t* = −a / b with its standard
error by the delta method from the regression's covariance,
σ²(t*) = (σ²_a + 2 t* cov(a, b) + t*² σ²_b) / b², and a 95 % interval t* ± t_{0.975, n−2} σ(t*)
(Student t with n − 2 degrees of freedom). Said plainly: "at this rate the 490 m/min point
becomes unstable in 9.1 ± 2.9 days (95 %) after the last recording".
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np

from .atomic import save_figure
from .params import NipParameters
from .jsonout import finite
from .web_marks import for_params as marks_for

__all__ = ["MIN_POINTS", "STEADY_T", "thickness_margin_m", "TrendPoint", "Forecast", "recording_start_s", "trend_point",
           "forecast", "forecasts", "format_table", "plot_trend", "load_fit"]

#: fewest recordings at one speed for a forecast
MIN_POINTS = 4
#: a shrink is steady when the slope is below −STEADY_T of its standard errors
STEADY_T = 2.0
_DAY_S = 86400.0
_NAN = float("nan")


@dataclass
class TrendPoint:
    """One recording (SI; ``time_s`` in seconds since the Unix epoch, UTC)."""

    path: str
    time_s: float
    time_source: str                  # "metadata start time" or "first log time"
    speed_mps: float
    thickness_m: float
    operating_point_source: str       # "recording" or "parameters"
    signal: str                       # "x1 - x2" (m) or "force" (N)
    growth_rate_per_s: float          # batch fit's dominant mode (< 0: decay)
    growth_rate_se_per_s: float
    frequency_Hz: float
    frequency_se_Hz: float
    amplitude: float                  # at the end of the record, signal units
    mark_spacing_m: float
    mark_spacing_se_m: float
    marks_close_roll: str             # web_marks: rolls near an integer marks/rev ("" none)
    stable: bool                      # the twin at this operating point
    critical_thickness_m: float       # nearest crossing in thickness
    margin_m: float                   # ± |s − s_c|: > 0 stable, < 0 unstable
    nearest_stable_speed_mps: float
    fit: Optional[dict] = None        # {"file", "values", "intervals_95"} of a saved fit
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return finite(asdict(self))


@dataclass
class Forecast:
    """The margin's straight line at one speed and, if it shrinks steadily, its zero."""

    speed_mps: float
    n: int
    weighted: bool
    slope_m_per_day: float
    slope_se_m_per_day: float
    steady: bool                      # shrinking steadily (module docstring)
    crossing_time_s: float            # epoch [s] where the line reaches 0 (NaN if not steady)
    crossing_se_s: float
    crossing_interval_s: tuple        # 95 % interval (epoch s)
    days_after_last: float            # crossing time − last recording [days]
    half_width_days: float            # 95 % half-width [days]
    text: str

    def as_dict(self) -> dict:
        return finite(asdict(self))


def thickness_margin_m(thickness_m: float, critical_thickness_m: float, stable: bool) -> float:
    """The twin's margin [m]: |s − s_c| to the nearest critical thickness, + where the point is
    stable and − where it is not (NaN without a crossing)."""
    if not (math.isfinite(thickness_m) and math.isfinite(critical_thickness_m)):
        return _NAN
    return abs(thickness_m - critical_thickness_m) * (1.0 if stable else -1.0)


def recording_start_s(path) -> tuple[float, str]:
    """(start [s since the epoch], source): ``metadata.yaml``'s ``starting_time``, else the
    first log time of the MCAP file."""
    from .bags import BagError, BagReader

    reader = BagReader(path)
    info = (reader.metadata or {}).get("rosbag2_bagfile_information", {})
    ns = (info.get("starting_time") or {}).get("nanoseconds_since_epoch")
    if isinstance(ns, int) and ns > 0:
        return ns * 1e-9, "metadata start time"
    for m in reader.iter_messages(None):
        return m.log_time_ns * 1e-9, "first log time"
    raise BagError(path, "holds no message: no start time")


def load_fit(path) -> dict:
    """A saved fit (``nip-twin fit``'s OUT.fit.json): ``fitted`` (ROS names), ``values``,
    ``intervals_95``. A file that is not one raises ValueError naming it."""
    try:
        saved = json.loads(Path(path).read_text())
        fitted, values, iv = saved["fitted"], saved["values"], saved["intervals_95"]
        NipParameters.from_mapping(fitted)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"--fit {path}: not a saved fit (nip-twin fit's OUT.fit.json): {exc}") from None
    return {"file": str(path), "fitted": fitted, "values": values, "intervals_95": iv}


def trend_point(path, base: Optional[NipParameters] = None, fit: Optional[dict] = None) -> TrendPoint:
    """One recording's row of the trend (module docstring). ``fit``: :func:`load_fit`'s dict."""
    from .analysis.stability import assess
    from .bags import load_recording
    from .estimators import estimate_modes
    from .replay.run import operating_point_values

    notes = []
    base = base or NipParameters.default()
    if fit is not None:
        base = NipParameters.from_mapping(fit["fitted"])
    t0, t_src = recording_start_s(path)
    rec = load_recording(path)
    if rec.operating_points:
        params, op_src = base.with_values(**operating_point_values(rec.operating_points[-1])), "recording"
    else:
        params, op_src = base, "parameters"
        notes.append("no operating point recorded: the base parameters' one")
    if rec.x1.size:
        t, x, sig = rec.t_state, rec.x1 - rec.x2, "x1 - x2"
    else:
        t, x, sig = rec.t_force, rec.force, "force"
    g = gse = f = fse = amp = _NAN
    try:
        est = estimate_modes(t, x, reference_time_s=float(t[-1]))   # the monitor's band, 20-300 Hz
        m = est.dominant_mode
        if m is None:
            notes.append("no vibration mode above the noise")
        else:
            g, gse, f, fse, amp = (m.growth_rate_per_s, m.growth_rate_se_per_s, m.frequency_Hz,
                                   m.frequency_se_Hz, m.amplitude)
    except ValueError as exc:
        notes.append(f"no batch fit: {exc}")
    marks = marks_for(params, f, fse)
    a = assess(params)
    s, s_c = params.thickness_m, a.critical_thickness_m
    margin = thickness_margin_m(s, s_c, a.stable)
    fit_out = None if fit is None else {"file": fit["file"], "values": fit["values"],
                                        "intervals_95": fit["intervals_95"]}
    return TrendPoint(
        path=str(path), time_s=t0, time_source=t_src, speed_mps=params.speed_mps, thickness_m=s,
        operating_point_source=op_src, signal=sig, growth_rate_per_s=g, growth_rate_se_per_s=gse,
        frequency_Hz=f, frequency_se_Hz=fse, amplitude=amp, mark_spacing_m=marks.mark_spacing_m,
        mark_spacing_se_m=marks.mark_spacing_se_m, marks_close_roll=",".join(marks.close_rolls),
        stable=a.stable, critical_thickness_m=s_c, margin_m=margin,
        nearest_stable_speed_mps=a.nearest_stable_speed_mps, fit=fit_out, notes=notes)


def forecast(times_s: Sequence[float], margins_m: Sequence[float], margins_se_m: Optional[Sequence[float]] = None,
             speed_mps: float = _NAN) -> Forecast:
    """Weighted straight line of the margin against time and its zero (module docstring)."""
    from scipy import stats

    t = np.asarray(times_s, dtype=float)
    y = np.asarray(margins_m, dtype=float)
    ok = np.isfinite(t) & np.isfinite(y)
    se = None if margins_se_m is None else np.asarray(margins_se_m, dtype=float)
    weighted = se is not None and bool(np.all(np.isfinite(se[ok]) & (se[ok] > 0)))
    t, y = t[ok], y[ok]
    n = int(t.size)
    where = f"the {speed_mps * 60:g} m/min point" if math.isfinite(speed_mps) else "this point"
    nan_fc = dict(crossing_time_s=_NAN, crossing_se_s=_NAN, crossing_interval_s=(_NAN, _NAN),
                  days_after_last=_NAN, half_width_days=_NAN)
    if n < MIN_POINTS or np.ptp(t) <= 0:
        return Forecast(speed_mps, n, weighted, _NAN, _NAN, False, **nan_fc,
                        text=f"{where}: {n} recording(s), fewer than {MIN_POINTS} at distinct times: no trend")
    w = 1.0 / se[ok] ** 2 if weighted else np.ones(n)
    d = (t - t[0]) / _DAY_S                        # days since the first recording
    X = np.column_stack([np.ones(n), d])
    A = X.T @ (w[:, None] * X)
    beta = np.linalg.solve(A, X.T @ (w * y))
    r = y - X @ beta
    dof = n - 2
    # equal weights: σ² from the scatter; given σ's: their scale is kept unless the scatter is larger
    s2 = float(w @ r ** 2) / dof
    cov = np.linalg.inv(A) * (max(s2, 1.0) if weighted else s2)
    a, b = float(beta[0]), float(beta[1])
    sb = math.sqrt(cov[1, 1])
    steady = bool(b < 0 and (sb == 0 or b / sb < -STEADY_T) and y[-1] > 0)
    if not steady:
        how = "grows" if b > 0 else ("is already below zero" if y[-1] <= 0 else "does not shrink steadily")
        return Forecast(speed_mps, n, weighted, b, sb, False, **nan_fc,
                        text=f"{where}: the margin {how} ({b * 1e6:+.3g} ± {sb * 1e6:.2g} µm/day): no forecast")
    tc = -a / b
    var = (cov[0, 0] + 2 * tc * cov[0, 1] + tc ** 2 * cov[1, 1]) / b ** 2
    sc = math.sqrt(max(var, 0.0))
    half = float(stats.t.ppf(0.975, dof)) * sc
    t_cross = t[0] + tc * _DAY_S
    after = (t_cross - t[-1]) / _DAY_S
    text = (f"at this rate {where} becomes unstable in {after:.3g} ± {half:.2g} days (95 %) after the last "
            f"recording ({_date(t[-1])}), on {_date(t_cross)}; the margin shrinks by "
            f"{-b * 1e6:.3g} ± {sb * 1e6:.2g} µm/day over {n} recordings")
    return Forecast(speed_mps, n, weighted, b, sb, True, t_cross, sc * _DAY_S,
                    (t_cross - half * _DAY_S, t_cross + half * _DAY_S), after, half, text)


def forecasts(points: Iterable[TrendPoint]) -> list[Forecast]:
    """:func:`forecast` per operating speed (grouped to 0.01 m/min), in time order."""
    groups: dict[float, list[TrendPoint]] = {}
    for p in points:
        groups.setdefault(round(p.speed_mps * 60.0, 2), []).append(p)
    out = []
    for v_mpm, ps in sorted(groups.items()):
        ps = sorted(ps, key=lambda p: p.time_s)
        out.append(forecast([p.time_s for p in ps], [p.margin_m for p in ps], None, v_mpm / 60.0))
    return out


def _date(epoch_s: float) -> str:
    return _dt.datetime.fromtimestamp(epoch_s, _dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def format_table(points: Sequence[TrendPoint], fcs: Sequence[Forecast]) -> str:
    """Markdown table (human units: m/min, mm, µm) and the forecasts' sentences."""
    def g(v, f):
        return "n/a" if v is None or not math.isfinite(v) else format(v, f)

    lines = ["| time (UTC) | speed [m/min] | s [mm] | growth [1/s] | amplitude | f [Hz] | marks [mm] "
             "| s_c [mm] | margin [µm] | stable | fit |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in sorted(points, key=lambda p: p.time_s):
        fit = "" if p.fit is None else ", ".join(
            f"{k} {v:.4g} [{lo:.4g}, {hi:.4g}]" for k, v in p.fit["values"].items()
            for lo, hi in [p.fit["intervals_95"].get(k, (_NAN, _NAN))])
        lines.append(
            f"| {_date(p.time_s)} | {p.speed_mps * 60:g} | {p.thickness_m * 1e3:.4f} | "
            f"{g(p.growth_rate_per_s, '+.3f')} ± {g(p.growth_rate_se_per_s, '.2g')} | {g(p.amplitude, '.3g')} | "
            f"{g(p.frequency_Hz, '.3f')} | {g(p.mark_spacing_m * 1e3, '.2f')} | {g(p.critical_thickness_m * 1e3, '.4f')} | "
            f"{g(p.margin_m * 1e6, '+.1f')} | {'yes' if p.stable else 'NO'} | {fit} |")
    lines += [""] + [f.text for f in fcs]
    return "\n".join(lines)


def plot_trend(points: Sequence[TrendPoint], fcs: Sequence[Forecast], path) -> None:
    """Margin, growth rate and mark spacing against time (days since the first recording),
    with each forecast's line and 95 % interval of the crossing."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ps = sorted(points, key=lambda p: p.time_s)
    t0 = ps[0].time_s
    d = np.array([(p.time_s - t0) / _DAY_S for p in ps])
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(d, [p.margin_m * 1e6 for p in ps], "o", label="twin's margin")
    for f in fcs:
        if f.steady:
            dc = (f.crossing_time_s - t0) / _DAY_S
            lo, hi = ((x - t0) / _DAY_S for x in f.crossing_interval_s)
            ax[0].axvspan(lo, hi, color="C3", alpha=0.2, label=f"{f.speed_mps * 60:g} m/min: zero, 95 %")
            ax[0].plot([dc], [0.0], "x", color="C3")
    ax[0].axhline(0.0, color="k", lw=0.8)
    ax[0].set_ylabel("margin to s_c [µm]")
    ax[0].legend(loc="best")
    ax[1].errorbar(d, [p.growth_rate_per_s for p in ps], yerr=[p.growth_rate_se_per_s for p in ps], fmt="o")
    ax[1].axhline(0.0, color="k", lw=0.8)
    ax[1].set_ylabel("measured growth rate [1/s]")
    ax[2].errorbar(d, [p.mark_spacing_m * 1e3 for p in ps], yerr=[p.mark_spacing_se_m * 1e3 for p in ps], fmt="o")
    ax[2].set_ylabel("mark spacing [mm]")
    ax[2].set_xlabel(f"days since {_date(t0)}")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)      # whole or not at all (nip_twin/atomic.py)
    plt.close(fig)
