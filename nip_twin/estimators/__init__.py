"""Online, constant-cost vibration estimators: envelope, dominant frequency, growth rate.

No ROS imports: the monitor node is a thin adapter over :class:`OnlineVibrationEstimator`.

Input: a scalar signal ``x[n]`` (displacement in m, ``x1 - x2``, or a force in N -- any unit;
every estimate is *scale-free*: multiplying the signal by ``c`` multiplies the amplitude by
``|c|`` and leaves frequency and growth rate unchanged) with strictly increasing timestamps
``t[n]`` in seconds, sampled uniformly or nearly uniformly at the configured nominal rate
``fs = 1/h`` (1-10 kHz intended). The linear filters assume the nominal step ``h``; the
zero-crossing times and the growth-rate regression use the real timestamps.

Pipeline (all recursions have a fixed number of state variables; cost per sample is constant),
one module per stage, each with its equations:

0. :mod:`.accounting` -- which samples are used (non-finite, out of order, gaps, missing);
1. :mod:`.bandpass` -- Butterworth band-pass ``y = BP{x}`` (DC removal, noise limiting);
2. :mod:`.envelope` -- mean square with exponential forgetting, ``A_raw``, and the
   closed-form gains the reported amplitude divides out;
3. :mod:`.crossings` -- dominant frequency from zero crossings with hysteresis;
4. :mod:`.regression` -- growth rate ``sigma``, the slope of ``log A_raw``;
5. :mod:`.window` -- the sliding-window damped-sinusoid least-squares fit of ``y`` (every
   0.2 s over the last 1.5 s): where a fit is in effect its amplitude, frequency, growth rate
   and standard errors replace the recursive ones, near the Cramér–Rao bound of that window;

wired in :mod:`.online` (:class:`OnlineVibrationEstimator`: warm-up, validity, outputs), with
the tuning and outputs in :mod:`.config` and test signals in :mod:`.synthetic`. The docs'
accuracy and simulator tables are produced by ``docs/scripts/estimator_tables.py``.

Offline, for a window of samples (recordings, the replay): :mod:`.batch`
(:func:`estimate_modes`, a multi-mode damped-sinusoid fit with standard errors) and
:mod:`.crb` (the Cramér–Rao bound it is measured against, :func:`rms_over_crb`).
"""

from .batch import BatchEstimate, Mode, estimate_modes
from .config import EstimateTrace, EstimatorConfig, VibrationEstimate
from .crb import crb, rms_over_crb
from .online import OnlineVibrationEstimator
from .synthetic import measure_accuracy, synthetic_signal

__all__ = [
    "EstimatorConfig",
    "VibrationEstimate",
    "EstimateTrace",
    "OnlineVibrationEstimator",
    "synthetic_signal",
    "measure_accuracy",
    "estimate_modes",
    "BatchEstimate",
    "Mode",
    "crb",
    "rms_over_crb",
]
