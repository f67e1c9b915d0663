"""Calibration of the twin to a plant's records (no ROS): docs/calibration.md.

``fit(datasets, base, free)`` -> :class:`FitResult`; ``predict_with_uncertainty`` for the
fitted plant's stability with intervals.
"""

from .coordinates import FITTABLE
from .dataset import QUANTITIES, Dataset, FitError
from .hypotheses import HypothesisTest, compare_identical_rolls
from .identifiability import Verdict, default_free
from .predict import predict_with_uncertainty, unstable_probability
from .result import FitResult
from .solver import fit

__all__ = ["Dataset", "FitError", "FitResult", "Verdict", "FITTABLE", "QUANTITIES", "HypothesisTest", "compare_identical_rolls",
           "default_free", "fit",
           "predict_with_uncertainty", "unstable_probability"]
