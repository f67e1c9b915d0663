"""Barring on the web: what a vibration frequency means on the paper and on the rolls (issue 24).

A nip vibrating at frequency f [Hz] while the web runs at surface speed v [m/s] prints marks on
the sheet at the spacing (docs/monitor.md, "Barring on the web")::

    mark spacing        λ = v / f                          [m]
    marks per rev       m_i = C_i / λ = f / f_rot,i,       f_rot,i = v / C_i   [1]

for each roll i of circumference C_i. Roll 1 is the covered roll, C_1 = ``cover_circumference_m``
(the circumference that sets the delay τ = C_1 / v, docs/model.md); roll 2 is the steel roll,
C_2 = 2π ``radius2_m`` (the parameter file has no separate steel circumference; its radius is
taken as the surface radius). Because τ = C_1 / v, m_1 = f τ: the cover's marks per revolution
are the number of vibration periods per delay.

A ratio close to an integer n means the marks land on the same places of that roll revolution
after revolution: the classic sign that a cover (or a ground steel roll) takes the pattern.
``closeness`` = |m − round(m)| ∈ [0, 0.5]; the ratio is called close to an integer when
closeness ≤ :data:`CLOSE_THRESHOLD` = 0.05, i.e. the pattern walks by at most 5 % of a mark
spacing per revolution (one whole spacing in 20 revolutions or more). This threshold is a
stated convention of the monitor, not a property derived from the model.

Uncertainty: from the frequency's standard error σ_f (first order; v and C are taken as exact),
σ_λ = v σ_f / f², σ_m = C σ_f / v. No ROS imports here; the monitor node, ``nip-twin replay``,
``nip-twin predict`` and the trend call :func:`for_params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .jsonout import finite
from .params import NipParameters

__all__ = ["CLOSE_THRESHOLD", "ROLLS", "RollMarks", "WebMarks", "roll_circumferences_m", "web_marks",
           "for_params", "unknown"]

#: closeness |m − round(m)| at or below which a roll's marks per revolution count as an integer
CLOSE_THRESHOLD = 0.05

#: (key, text) of the two rolls, in the order of :func:`roll_circumferences_m`
ROLLS = (("roll1", "roll 1 (covered)"), ("roll2", "roll 2 (steel)"))

_NAN = float("nan")


@dataclass(frozen=True)
class RollMarks:
    """The marks of one roll: ``marks_per_rev`` m = C / λ [1] with its standard error, the
    nearest integer (0 if unknown) and ``closeness`` |m − nearest| (NaN if unknown)."""

    key: str
    text: str
    circumference_m: float
    rotation_Hz: float
    marks_per_rev: float
    marks_per_rev_se: float
    nearest: int
    closeness: float
    close: bool

    def describe(self) -> str:
        if not math.isfinite(self.marks_per_rev):
            return f"{self.text}: n/a"
        se = f" ± {self.marks_per_rev_se:.2g}" if math.isfinite(self.marks_per_rev_se) else ""
        s = (f"{self.text}: {self.marks_per_rev:.2f}{se} marks/rev, {self.closeness:.2f} from {self.nearest}")
        if self.close:
            s += f" (close to an integer, <= {CLOSE_THRESHOLD}: this roll may take the pattern)"
        return s


@dataclass(frozen=True)
class WebMarks:
    """Mark spacing [m] on the sheet and the marks per revolution of both rolls."""

    speed_mps: float
    frequency_Hz: float
    frequency_se_Hz: float
    mark_spacing_m: float
    mark_spacing_se_m: float
    rolls: tuple[RollMarks, RollMarks]

    @property
    def known(self) -> bool:
        return math.isfinite(self.mark_spacing_m)

    @property
    def close_rolls(self) -> list[str]:
        """Keys of the rolls whose ratio is close to an integer (``["roll1"]``, ...)."""
        return [r.key for r in self.rolls if r.close]

    def describe(self) -> str:
        """One line for the reports (spacing in mm, the human unit of a mark on paper)."""
        if not self.known:
            return "marks on the web: n/a (no frequency)"
        se = f" ± {1e3 * self.mark_spacing_se_m:.2g}" if math.isfinite(self.mark_spacing_se_m) else ""
        return (f"marks on the web: spacing {1e3 * self.mark_spacing_m:.2f}{se} mm at "
                f"{self.frequency_Hz:.2f} Hz; " + "; ".join(r.describe() for r in self.rolls))

    def as_dict(self) -> dict:
        """SI values for JSON outputs (NaN as None: strict JSON), with ``text`` = :meth:`describe`."""
        return finite({"text": self.describe(), "speed_mps": self.speed_mps, "frequency_Hz": self.frequency_Hz,
                "frequency_se_Hz": self.frequency_se_Hz, "mark_spacing_m": self.mark_spacing_m,
                "mark_spacing_se_m": self.mark_spacing_se_m, "close_threshold": CLOSE_THRESHOLD,
                "close_rolls": self.close_rolls,
                "rolls": {r.key: {"circumference_m": r.circumference_m, "rotation_Hz": r.rotation_Hz,
                                  "marks_per_rev": r.marks_per_rev, "marks_per_rev_se": r.marks_per_rev_se,
                                  "nearest": r.nearest, "closeness": r.closeness, "close": r.close}
                          for r in self.rolls}})

    def status_fields(self) -> dict:
        """The mark fields of nip_twin_msgs/VibrationStatus (SI; nearest 0 and NaN if unknown)."""
        r1, r2 = self.rolls
        return {"mark_spacing": self.mark_spacing_m, "mark_spacing_se": self.mark_spacing_se_m,
                "marks_per_rev_roll1": r1.marks_per_rev, "marks_per_rev_roll2": r2.marks_per_rev,
                "marks_per_rev_se_roll1": r1.marks_per_rev_se, "marks_per_rev_se_roll2": r2.marks_per_rev_se,
                "marks_nearest_roll1": r1.nearest, "marks_nearest_roll2": r2.nearest,
                "marks_closeness_roll1": r1.closeness, "marks_closeness_roll2": r2.closeness,
                "marks_close_roll": ",".join(self.close_rolls)}

    def key_values(self) -> list[tuple[str, str]]:
        """(key, value) pairs for /diagnostics (spacing in mm: the key says so)."""
        def f(x, fmt="{:.4g}"):
            return fmt.format(x) if math.isfinite(x) else "n/a"
        kv = [("mark_spacing_mm", f(1e3 * self.mark_spacing_m)),
              ("mark_spacing_se_mm", f(1e3 * self.mark_spacing_se_m))]
        for r in self.rolls:
            kv += [(f"marks_per_rev_{r.key}", f(r.marks_per_rev)),
                   (f"marks_per_rev_se_{r.key}", f(r.marks_per_rev_se)),
                   (f"marks_closeness_{r.key}", f(r.closeness, "{:.3f}"))]
        kv.append(("marks_close_roll", ",".join(self.close_rolls) or "none"))
        return kv


def roll_circumferences_m(params: NipParameters) -> tuple[float, float]:
    """(C_1, C_2) [m]: the cover circumference of the delay, and 2π R_2 of the steel roll."""
    return params.cover_circumference_m, 2.0 * math.pi * params.radius2_m


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} = {value!r} is out of range: allowed a finite value > 0")
    return v


def web_marks(speed_mps: float, frequency_Hz: float, circumferences_m: tuple[float, float],
              frequency_se_Hz: float = _NAN, threshold: float = CLOSE_THRESHOLD) -> WebMarks:
    """Marks of a vibration at ``frequency_Hz`` on a web at ``speed_mps`` (module docstring).

    A frequency that is NaN, infinite or <= 0 is "unknown": the result's values are NaN (nearest
    0). A bad speed or circumference raises ValueError naming it.
    """
    v = _positive("speed_mps", speed_mps)
    circ = tuple(_positive(f"circumference of {t}", c) for c, (_, t) in zip(circumferences_m, ROLLS))
    f = float(frequency_Hz)
    fse = float(frequency_se_Hz)
    if not (math.isfinite(fse) and fse >= 0.0):
        fse = _NAN
    if not (math.isfinite(f) and f > 0.0):
        rolls = tuple(RollMarks(k, t, c, v / c, _NAN, _NAN, 0, _NAN, False) for c, (k, t) in zip(circ, ROLLS))
        return WebMarks(v, f, fse, _NAN, _NAN, rolls)
    spacing = v / f
    rolls = []
    for c, (k, t) in zip(circ, ROLLS):
        m = c / spacing
        n = int(round(m))
        close_by = abs(m - n)
        rolls.append(RollMarks(k, t, c, v / c, m, c * fse / v, n, close_by, close_by <= threshold))
    return WebMarks(v, f, fse, spacing, v * fse / f ** 2, tuple(rolls))


def for_params(params: NipParameters, frequency_Hz: float, frequency_se_Hz: float = _NAN) -> WebMarks:
    """:func:`web_marks` at the parameters' speed and roll circumferences."""
    return web_marks(params.speed_mps, frequency_Hz, roll_circumferences_m(params), frequency_se_Hz)


def unknown() -> WebMarks:
    """No operating point yet: every value NaN (nearest 0)."""
    rolls = tuple(RollMarks(k, t, _NAN, _NAN, _NAN, _NAN, 0, _NAN, False) for k, t in ROLLS)
    return WebMarks(_NAN, _NAN, _NAN, _NAN, _NAN, rolls)
