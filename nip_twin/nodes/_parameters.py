"""The nodes' own parameter tables, and every parameter name a nip_twin node declares.

A table is ``name -> (default, description, (low, high) or None)``
(:func:`nip_twin.nodes._descriptors.declare_node_parameters` declares and checks it). Each
node module and the start-up check (:meth:`CheckedNode.refuse_unknown_overrides
<nip_twin.nodes._descriptors.CheckedNode.refuse_unknown_overrides>`, through
:func:`all_node_parameter_names`) read the tables here, so no module imports a node module
for its table. No rclpy here.

Tables whose defaults or ranges come from the numerical core (the integrator's step, the
monitor's thresholds and estimator limits) are built on first use: a recorder or a replay
does not import the integrator or the estimators.
"""

from __future__ import annotations

import functools
import math

from nip_twin.params import SPECS, ParameterError
from nip_twin.signals import SIGNALS, STANDARD_INPUTS, TIME_SOURCES, UNIT_SCALE

__all__ = ["INT_MAX", "simulator_parameters", "monitor_parameters", "MONITOR_CHOICES",
           "MONITOR_OPEN_LOW", "threshold_table", "threshold_open_low", "recorder_parameters",
           "RECORDER_CHOICES", "replay_parameters", "all_node_parameter_names", "min_sample_rate_Hz",
           "check_monitor_rates"]

#: Largest integer range bound (rclpy's IntegerRange is int64).
INT_MAX = 2**63 - 1


# ============================================================================ simulator
@functools.cache
def simulator_parameters() -> dict:
    """Simulator parameters besides the nip parameters; all read-only after start (they shape
    the schedule and the topics)."""
    from nip_twin.integrator import DEFAULT_DT_S

    return {
        "sample_rate_Hz": (1000.0, "rate fs of published state samples; 1/fs must be a whole number "
                           "of integration steps [Hz]", (1.0, 20000.0)),
        "integration_step_s": (DEFAULT_DT_S, "fixed RK4 step of the integrator [s]", (1.0e-6, 1.0e-2)),
        "block_duration_s": (0.01, "samples computed ahead per integrator call; kicks and parameter "
                             "changes reach the published samples within this time [s]", (1.0e-3, 1.0)),
        "real_time_factor": (1.0, "simulation seconds per wall second; 0 = as fast as possible "
                             "(only with publish_clock) [1]", (0.0, 1000.0)),
        "publish_clock": (False, "publish /clock with the simulation time (from 0) and stamp with it; "
                          "other nodes then run with use_sim_time:=true", None),
        "publish_samples": (True, "publish each sample on 'state' and 'contact_force'", None),
        "publish_batch": (False, "publish each computed block on 'state_batch' (NipStateBatch)", None),
        "frame_id": ("nip", "frame_id of the stamped messages; also the diagnostics hardware id", None),
        "initial_x1_m": (1.0e-6, "initial displacement of roll 1 from equilibrium (constant past) [m]",
                         (-1.0e-3, 1.0e-3)),
        "report_period_s": (10.0, "period of the timing report (log line and /diagnostics) [s]",
                            (0.1, 3600.0)),
        "wait_for_subscribers": (0, "before the first sample, wait until this many subscribers match "
                                 "'state' (0: start at once), so a recorder started first gets sample 0",
                                 (0, 1000)),
        "wait_timeout_s": (10.0, "longest wait for the subscribers, then start anyway (warning) [s]",
                           (0.0, 3600.0)),
    }


# ============================================================================ monitor
_FREQ_MIN_HZ, _FREQ_MAX_HZ = (0.1, 10000.0), (0.2, 50000.0)
_SAMPLE_RATE_MAX_HZ = 100000.0


def _estimator_accepts(fs: float, fmin: float, fmax: float) -> bool:
    from nip_twin.estimators import EstimatorConfig

    try:
        EstimatorConfig(sample_rate_Hz=fs, freq_min_Hz=fmin, freq_max_Hz=fmax)
    except ValueError:
        return False
    return True


def _bisect(ok, lo: float, hi: float) -> float:
    """The boundary of a monotone ``ok`` between ``lo`` (one side) and ``hi`` (the other),
    to 1e-10 relative."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if ok(mid) == ok(hi):
            hi = mid
        else:
            lo = mid
        if abs(hi - lo) <= 1e-10 * abs(hi):
            break
    return hi


def min_sample_rate_Hz(freq_min_Hz: float, freq_max_Hz: float) -> float:
    """The lowest ``sample_rate_Hz`` the estimators accept with this band (the bound itself
    excluded), found from :class:`nip_twin.estimators.EstimatorConfig` itself: the band-pass
    upper edge must lie between freq_max_Hz and the Nyquist frequency, and the filters' time
    constants must span more than two samples. NaN if no rate fits (freq_min_Hz ≥ freq_max_Hz)."""
    if not _estimator_accepts(_SAMPLE_RATE_MAX_HZ * 1e3, freq_min_Hz, freq_max_Hz):
        return math.nan
    return _bisect(lambda fs: _estimator_accepts(fs, freq_min_Hz, freq_max_Hz), 1e-9, _SAMPLE_RATE_MAX_HZ * 1e3)


def _max_freq_max_Hz(fs: float, fmin: float) -> float:
    """The highest freq_max_Hz (excluded) the estimators accept at ``fs``, or NaN."""
    lo = fmin * (1 + 1e-9)
    if not _estimator_accepts(fs, fmin, lo):
        return math.nan
    return _bisect(lambda f: _estimator_accepts(fs, fmin, f), lo, fs)


def check_monitor_rates(sample_rate_Hz: float, freq_min_Hz: float, freq_max_Hz: float) -> None:
    """Raise :class:`ParameterError` in node-parameter terms unless the estimators accept the
    monitor's ``sample_rate_Hz`` with its band ``freq_min_Hz`` .. ``freq_max_Hz``."""
    fs, fmin, fmax = sample_rate_Hz, freq_min_Hz, freq_max_Hz
    if _estimator_accepts(fs, fmin, fmax):
        return
    if not fmin < fmax:
        raise ParameterError(f"parameter 'freq_min_Hz' = {fmin:g} is not allowed with freq_max_Hz = {fmax:g}: "
                             "freq_min_Hz must be below freq_max_Hz (the expected vibration band)")
    need = min_sample_rate_Hz(fmin, fmax)
    if not math.isfinite(need):    # pragma: no cover - only fmin >= fmax has no rate
        raise ParameterError(f"parameters sample_rate_Hz = {fs:g}, freq_min_Hz = {fmin:g} and freq_max_Hz = "
                             f"{fmax:g} are not allowed together")
    top = _max_freq_max_Hz(fs, fmin)
    alt = f", or freq_max_Hz < {top:.4g} Hz" if math.isfinite(top) else ""
    raise ParameterError(f"parameter 'sample_rate_Hz' = {fs:g} is too low for freq_max_Hz = {fmax:g}: "
                         f"need sample_rate_Hz > {need:.4g} Hz{alt} (the estimators' band-pass upper edge "
                         "lies above freq_max_Hz and below the Nyquist frequency, and their filter time "
                         "constants span more than two samples)")


@functools.cache
def monitor_parameters() -> dict:
    """The monitor's read-only parameters (the thresholds: :func:`threshold_table`)."""
    # the lowest rate at the narrowest band: the range's lower bound (excluded, MONITOR_OPEN_LOW)
    low = float(f"{min_sample_rate_Hz(_FREQ_MIN_HZ[0], _FREQ_MAX_HZ[0]):.6g}")
    per_max = min_sample_rate_Hz(20.0, 300.0) / 300.0
    return {
        "nip_name": ("nip", "name of the nip: diagnostics hardware_id and status nip_name", None),
        "input": ("state", "input kind: 'state' (NipState), 'displacement' (PointStamped, point.x [m]), "
                  "'force' (WrenchStamped, force.x [N]), 'state_batch' (NipStateBatch blocks) or 'generic' "
                  "(any topic and field: input_topic, signal_field, signal_unit; the type from the ROS graph)",
                  None),
        "signal": ("x1_minus_x2", "measured quantity: 'x1' or 'x1_minus_x2' (input state, displacement, "
                   "state_batch, generic) or 'force' (state_batch, generic; input force: always the force)",
                   None),
        "input_topic": ("", "input topic; empty: 'state', 'displacement', 'contact_force' or 'state_batch' by "
                        "input; required with input generic", None),
        "signal_field": ("", "input generic: field path of the signal, a number or an array (a block), "
                         "e.g. wrench.force.z, vector.x, data", None),
        "signal_unit": ("SI", "input generic: unit of signal_field (and x2_field); 'SI' = m or N; "
                        "m/s, mm/s, m/s^2 or g: a velocity or accelerometer signal (the status reports the "
                        "displacement amplitude from it with the tracked frequency)", None),
        "signal_sign": (1, "input generic: +1 or -1 (a sensor mounted the other way round)", (-1, 1)),
        "x2_field": ("", "input generic, signal x1_minus_x2: field of x2, subtracted (of the same message, "
                     "or of x2_topic)", None),
        "x2_topic": ("", "input generic: topic of x2_field when x2 comes from another topic (paired with "
                     "the signal by stamp); empty: the same message", None),
        "x2_sign": (1, "input generic: +1 or -1 for x2_field from x2_topic", (-1, 1)),
        "sample_period_field": ("", "input generic, array fields: field holding the sample period [s]; "
                                "empty: 1 / sample_rate_Hz", None),
        "time_source": ("auto", "sample stamps: 'header' (header.stamp), 'receive' (node clock at the "
                        "callback) or 'auto' (header.stamp where the message has a non-zero one)", None),
        "operating_point_source": ("topic", "'topic' (operating_point messages) or 'parameters' "
                                   "(this node's nip parameters; speed_topic and load_topic override theirs)",
                                   None),
        "speed_topic": ("", "topic of the measured speed (any numeric field; needs operating_point_source "
                        "parameters); empty: the speed_mpm parameter", None),
        "speed_field": ("data", "field path of the speed in speed_topic", None),
        "speed_unit": ("m/min", "unit of speed_field: 'm/min' or 'm/s'", None),
        "load_topic": ("", "topic of the measured nip load (hold load; needs operating_point_source "
                       "parameters); empty: the nominal_force_N parameter", None),
        "load_field": ("data", "field path of the load in load_topic", None),
        "load_unit": ("kN", "unit of load_field: 'kN' or 'N'", None),
        "operating_point_tolerance": (0.001, "relative change of the measured speed or load that makes a "
                                      "new operating point (a new prediction) [1]", (0.0, 1.0)),
        "sample_rate_Hz": (1000.0, f"nominal rate of the input samples; must also exceed about "
                           f"{per_max:.4g} x freq_max_Hz ({per_max * 300.0:.4g} Hz at freq_max_Hz = 300) [Hz]",
                           (low, _SAMPLE_RATE_MAX_HZ)),
        "freq_min_Hz": (20.0, "lower edge of the expected vibration band; below freq_max_Hz [Hz]", _FREQ_MIN_HZ),
        "freq_max_Hz": (300.0, f"upper edge of the expected vibration band; below about "
                        f"sample_rate_Hz / {per_max:.4g} [Hz]", _FREQ_MAX_HZ),
        "status_rate_Hz": (10.0, "rate of vibration_status and /diagnostics [Hz]", (0.1, 1000.0)),
        "queue_depth": (0, "input subscription depth (messages buffered while the executor is busy); "
                        "0 = sized by the rate: 2 s of samples at sample_rate_Hz, at least 2000",
                        (0, 1000000)),
        "duration_s": (0.0, "stop after this much input time, print the summary, exit 0; 0 = run until "
                       "shut down [s]", (0.0, 1.0e7)),
        "log_period_s": (5.0, "period of the comparison log line; 0 = only the final summary [s]",
                         (0.0, 3600.0)),
        "prediction_worker": ("process", "where predictions are computed: 'process' or 'thread'", None),
        "executor": ("events", "rclpy executor: 'events' (rclpy.experimental.EventsExecutor, C++: far less "
                     "CPU per sample) or 'single_threaded'", None),
    }


MONITOR_CHOICES = {"input": tuple(STANDARD_INPUTS) + ("state_batch", "generic"), "signal": SIGNALS,
                   "signal_unit": ("SI",) + tuple(u for u in UNIT_SCALE if u != "m/min"),
                   "time_source": TIME_SOURCES, "speed_unit": ("m/min", "m/s"), "load_unit": ("kN", "N"),
                   "operating_point_source": ("topic", "parameters"), "prediction_worker": ("process", "thread"),
                   "executor": ("events", "single_threaded")}
#: Monitor parameters whose lower bound itself is not allowed.
MONITOR_OPEN_LOW = frozenset({"sample_rate_Hz"})

_THRESHOLD_DOC = {
    "growth_threshold_per_s": "smallest growth rate that matters: GROWING once growth - z*se exceeds it, until growth + z*se falls below it [1/s]",
    "near_cycle_fraction": "fraction of the subcritical cycle amplitude at which a stable nip is STABLE_NEAR_CYCLE (WARN) [1]",
    "growth_mismatch_per_s": "|measured growth - Re lambda| above which the model disagrees (WARN) [1/s]",
    "min_amplitude": "amplitude at or below which there is no vibration (sensor noise; signal units)",
    "stale_timeout_s": "no accepted sample for this long (wall time): STALE [s]",
    "contact_lost_hold_s": "CONTACT_LOST held this long after the last contact-lost sample [s]",
    "settle_s": "after a new prediction, wait this long before comparing growth rates [s]",
    "rate_tolerance": "relative deviation of the measured sample rate that warns [1]",
    "growth_evidence_z": "z of the growth rate's interval (growth +- z*se) the regime decisions use [1]",
}


def input_queue_depth(queue_depth: int, sample_rate_Hz: float) -> int:
    """The monitor's input subscription depth: ``queue_depth``, or for 0 two seconds of samples
    at ``sample_rate_Hz`` (at least 2000): a default 2000 lost samples at 2.5 kHz one message
    per sample on a busy executor (issue 22 item 5)."""
    return int(queue_depth) if queue_depth > 0 else max(2000, int(math.ceil(2.0 * sample_rate_Hz)))


@functools.cache
def threshold_table() -> dict:
    """The monitor's run-time changeable thresholds (:class:`nip_twin.monitor.Thresholds`
    fields) as a table (an infinite upper bound as 1e300: rclpy's range check lets a value
    equal to the bound through, so +inf would reach the callback)."""
    from nip_twin.monitor import Thresholds

    defaults = Thresholds()
    return {name: (float(getattr(defaults, name)), _THRESHOLD_DOC[name], (low, min(high, 1e300)))
            for name, (low, high, _) in Thresholds.RANGES.items()}


@functools.cache
def threshold_open_low() -> frozenset:
    """Thresholds whose lower bound itself is not allowed (as Thresholds checks them)."""
    from nip_twin.monitor import Thresholds

    def refuses(name, value):
        try:
            Thresholds(**{name: value})
        except ValueError:
            return True
        return False
    return frozenset(n for n, (lo, _, _) in Thresholds.RANGES.items() if refuses(n, lo))


# ============================================================================ recorder, replay
@functools.cache
def recorder_parameters() -> dict:
    """The recorder's read-only parameters; the default bag name is made at start
    (nip_twin_<UTC time>)."""
    from nip_twin.bags import NIP_TOPICS

    return {
        "bag": ("", "bag directory to create (default nip_twin_<UTC time>); must not exist", None),
        "topics": (list(NIP_TOPICS), "topics to record (relative: in the node's namespace)", None),
        "flush_interval_s": (1.0, "at most this much data is lost if the process is killed [s]", (0.01, 3600.0)),
        "fsync": (True, "fsync at each flush", None),
        "split_size_bytes": (0, "start a new bag part at this size; 0: never [bytes]", (0, INT_MAX)),
        "split_duration_s": (0.0, "start a new bag part after this span of receive time; 0: never [s]",
                             (0.0, 1.0e7)),
        "compression": ("none", "MCAP chunk compression", None),
        "discovery_period_s": (0.2, "how often the graph is polled for the recorded topics [s]", (0.01, 60.0)),
    }


RECORDER_CHOICES = {"compression": ("none", "zstd")}


@functools.cache
def replay_parameters() -> dict:
    """The replay's read-only parameters."""
    return {
        "bag": ("", "recording to play (bag directory, unfinished bag or .mcap file); required", None),
        "rate": (1.0, "playback speed factor (2.0: twice as fast) [1]", (0.001, 1000.0)),
        "loop": (False, "start over at the end", None),
        "publish_clock": (False, "publish /clock with the recorded time of each message", None),
        "topics": ([""], "topics to play (default: all in the recording)", None),
        "remap_namespace": ("", "replace the recording's namespace prefix, e.g. /live (default: as recorded)",
                            None),
        "wait_for_subscribers": (0, "before starting, wait until this many subscribers match each played "
                                 "topic (0: start at once)", (0, 1000)),
        "wait_timeout_s": (10.0, "longest wait for the subscribers [s]", (0.0, 3600.0)),
        "start_delay_s": (0.5, "pause after the publishers are created (discovery) [s]", (0.0, 3600.0)),
    }


def all_node_parameter_names() -> set:
    """Every parameter name some nip_twin node declares (its own tables and the nip parameters)."""
    return ({s.name for s in SPECS} | set(simulator_parameters()) | set(monitor_parameters())
            | set(threshold_table()) | set(recorder_parameters()) | set(replay_parameters()))
