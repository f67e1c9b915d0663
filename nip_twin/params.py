"""The nip parameter set: validated, immutable, SI inside (REP-103).

One table (:data:`SPECS`) describes every parameter once: its name in the ROS 2 parameter
file (human units carry a suffix, e.g. ``speed_mpm``), the SI attribute it sets, the scale
between the two, the allowed range and a description. The same table validates the library,
the command line and the ROS nodes (which build their ``ParameterDescriptor`` from it).

Equations referenced as "eq. (N)" are those of ``docs/model.md`` (section 8 lists these
names with their symbols); ``docs/parameters.md`` gives the default values and why.

Two contact laws (``contact_law``):

* ``coefficient``: F_U (per unit face width, N/m^3) is given directly;
* ``viscoelastic``: F_U = (E/R) [2/3 + βn²(1+e^(−2/n)) − βn³(1−e^(−2/n))] with the Deborah
  number n = v_ref t_relax / a0 evaluated at the reference speed and the nominal half-width
  a0 = sqrt(2 R δ0) (eqs. (5)-(6)); F_U is then a constant of the nominal state,
  as in the paper.

Two nominal states (``hold``), i.e. what stays fixed when the thickness changes
(docs/model.md section 5):

* ``load``: the nominal nip force N0 is held (a load-controlled calender); δ0 follows from
  N0 = L h F_U (2 R δ0)^(3/2) (1 − c_e) (eqs. (13)-(14));
* ``penetration``: δ0 is held and N0 follows (the paper's perturbation analysis).

Either way 0 < δ0 < s (eq. (15)): the penetration lies inside the cover.

Forces are totals over the face width L: the contact force is
N = L h [F_U (a³ − c_e a_τ³) + c_nip δ'] with F_U and c_nip per unit face width.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

__all__ = ["ParameterError", "Spec", "SPECS", "NipParameters", "DEFAULT_CONFIG", "MAX_PARAMETER_FILE_BYTES"]


def _find_default_config() -> Path:
    """``config/nip.yaml``: in the source tree, or installed under ``<prefix>/share/nip_twin``."""
    here = Path(__file__).resolve().parent
    candidates = [here.parent / "config" / "nip.yaml"]
    # <prefix>/lib/pythonX.Y/site-packages/nip_twin -> <prefix>/share/nip_twin/config
    if len(here.parents) >= 4:
        candidates.append(here.parents[3] / "share" / "nip_twin" / "config" / "nip.yaml")
    for c in candidates:
        if c.is_file():
            return c
    return candidates[0]


DEFAULT_CONFIG = _find_default_config()
#: Largest parameter file read (bytes): a parameter file is a few kB; bounded before reading.
MAX_PARAMETER_FILE_BYTES = 1 << 20


class ParameterError(ValueError):
    """A parameter is missing, unknown, of the wrong type or out of its allowed range."""


@dataclass(frozen=True)
class Spec:
    """One parameter: file/ROS name, SI attribute, scale (SI = file value × scale), range."""

    name: str
    attr: str
    scale: float
    low: float | None
    high: float | None
    description: str
    low_open: bool = True  # True: value must be > low; False: value >= low
    choices: tuple[str, ...] | None = None

    @property
    def unit(self) -> str:
        return self.description.rsplit("[", 1)[-1].rstrip("]") if "[" in self.description else ""

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        return f"{'(' if self.low_open else '['}{lo}, {hi}]"

    def validate(self, value: Any) -> Any:
        """Return the value in file units, or raise ParameterError naming value and range."""
        if self.choices:
            if not isinstance(value, str) or value not in self.choices:
                raise ParameterError(
                    f"parameter '{self.name}' = {value!r} is not allowed: must be {self.range_text()}"
                )
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(
                f"parameter '{self.name}' = {value!r} has type {type(value).__name__}: "
                f"must be a number in {self.range_text()} ({self.description})"
            )
        v = float(value)
        bad = not math.isfinite(v)
        if not bad and self.low is not None:
            bad = v <= self.low if self.low_open else v < self.low
        if not bad and self.high is not None:
            bad = v > self.high
        if bad:
            raise ParameterError(
                f"parameter '{self.name}' = {value!r} is out of range: allowed {self.range_text()} "
                f"({self.description})"
            )
        return v


def _s(name, attr, scale, low, high, desc, low_open=True):
    return Spec(name, attr, scale, low, high, desc, low_open)


#: Every parameter, in file order. Ranges are physical plausibility bounds, wide enough for
#: any calender and narrow enough to catch unit mistakes (mm given as m, m/s as m/min).
SPECS: tuple[Spec, ...] = (
    _s("speed_mpm", "speed_mps", 1.0 / 60.0, 10.0, 3000.0, "surface (web) speed [m/min]", False),
    _s("thickness_mm", "thickness_m", 1.0e-3, 0.05, 50.0, "polymer cover thickness s [mm]", False),
    Spec("hold", "hold", 1.0, None, None,
         "what is held when the thickness changes: 'load' (N0 fixed, δ0 derived) or "
         "'penetration' (δ0 fixed, N0 derived; the paper's analysis)",
         choices=("load", "penetration")),
    _s("nominal_force_N", "nominal_force_N", 1.0, 0.0, 1.0e8, "nominal nip force N0, used when hold='load' [N]"),
    _s("nominal_penetration_m", "nominal_penetration_m", 1.0, 0.0, 1.0e-2,
       "nominal penetration δ0, used when hold='penetration' [m]"),
    _s("mass1_kg", "mass1_kg", 1.0, 0.0, 1.0e6, "modal mass of roll 1 (covered) [kg]"),
    _s("mass2_kg", "mass2_kg", 1.0, 0.0, 1.0e6, "modal mass of roll 2 (steel) [kg]"),
    _s("stiffness1_N_per_m", "stiffness1_N_per_m", 1.0, 0.0, 1.0e12, "support/bending stiffness of roll 1 [N/m]"),
    _s("stiffness2_N_per_m", "stiffness2_N_per_m", 1.0, 0.0, 1.0e12, "support/bending stiffness of roll 2 [N/m]"),
    _s("damping1_Ns_per_m", "damping1_Ns_per_m", 1.0, 0.0, 1.0e9, "viscous damping of roll 1 [N s/m]", False),
    _s("damping2_Ns_per_m", "damping2_Ns_per_m", 1.0, 0.0, 1.0e9, "viscous damping of roll 2 [N s/m]", False),
    _s("radius1_m", "radius1_m", 1.0, 0.0, 5.0, "radius of roll 1 (covered) [m]"),
    _s("radius2_m", "radius2_m", 1.0, 0.0, 5.0, "radius of roll 2 (steel) [m]"),
    _s("cover_circumference_m", "cover_circumference_m", 1.0, 0.0, 40.0,
       "circumference C of the covered roll; delay τ = C/v [m]"),
    _s("face_width_m", "face_width_m", 1.0, 0.0, 20.0, "face width L of the nip [m]"),
    Spec("contact_law", "contact_law", 1.0, None, None,
         "'coefficient' (F_U given) or 'viscoelastic' (F_U from E, β, t_relax)",
         choices=("coefficient", "viscoelastic")),
    _s("contact_coefficient_N_per_m3", "contact_coefficient_N_per_m3", 1.0, 0.0, 1.0e15,
       "F_U per unit face width, used when contact_law='coefficient' [N/m^3]"),
    _s("elastic_modulus_Pa", "elastic_modulus_Pa", 1.0, 0.0, 1.0e12,
       "equivalent elastic modulus E of the cover, contact_law='viscoelastic' [Pa]"),
    _s("viscoelastic_beta", "viscoelastic_beta", 1.0, 0.0, 100.0,
       "viscoelastic material parameter β, contact_law='viscoelastic' [1]", False),
    _s("relaxation_time_s", "relaxation_time_s", 1.0, 0.0, 10.0,
       "relaxation time t_relax of the cover, contact_law='viscoelastic' [s]"),
    _s("reference_speed_mpm", "reference_speed_mps", 1.0 / 60.0, 10.0, 3000.0,
       "speed at which the Deborah number n is evaluated, contact_law='viscoelastic' [m/min]", False),
    _s("relaxation_fraction", "relaxation_fraction", 1.0, 0.0, 0.999,
       "c_e: fraction of the indentation not recovered after one revolution [1]", False),
    _s("nip_damping_Ns_per_m", "nip_damping_Ns_per_m", 1.0, 0.0, 1.0e9,
       "c_nip: nip damping per unit face width; force per width = c_nip δ'/s [N s/m]", False),
)

_BY_NAME = {s.name: s for s in SPECS}
_BY_ATTR = {s.attr: s for s in SPECS}


def _viscoelastic_bracket(n: float, beta: float) -> float:
    """2/3 + βn²(1+e^(−2/n)) − βn³(1−e^(−2/n)) (eq. (5)), stable for all n > 0."""
    x = 2.0 / n
    em1 = -math.expm1(-x)  # 1 − e^(−x), accurate for small x (large n)
    return 2.0 / 3.0 + beta * n * n * (2.0 - em1) - beta * n**3 * em1


@dataclass(frozen=True)
class NipParameters:
    """Validated, immutable nip parameters in SI units (attributes) with derived quantities.

    Construct with :meth:`from_mapping` / :meth:`from_yaml` (file names and units), or
    change with :meth:`replace` (SI attribute names). Every constructor validates.
    """

    speed_mps: float
    thickness_m: float
    hold: str
    nominal_force_N: float
    nominal_penetration_m: float
    mass1_kg: float
    mass2_kg: float
    stiffness1_N_per_m: float
    stiffness2_N_per_m: float
    damping1_Ns_per_m: float
    damping2_Ns_per_m: float
    radius1_m: float
    radius2_m: float
    cover_circumference_m: float
    face_width_m: float
    contact_law: str
    contact_coefficient_N_per_m3: float
    elastic_modulus_Pa: float
    viscoelastic_beta: float
    relaxation_time_s: float
    reference_speed_mps: float
    relaxation_fraction: float
    nip_damping_Ns_per_m: float

    # ------------------------------------------------------------------ construction
    def __post_init__(self) -> None:
        for spec in SPECS:
            value = getattr(self, spec.attr)
            if spec.choices:
                spec.validate(value)
            else:
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    spec.validate(value)  # raises with the type
                spec.validate(float(value) / spec.scale)
                object.__setattr__(self, spec.attr, float(value))
        needed = "nominal_force_N" if self.hold == "load" else "nominal_penetration_m"
        if not getattr(self, needed) > 0:
            raise ParameterError(f"parameter '{needed}' must be > 0 when hold='{self.hold}'")
        if self.contact_law == "coefficient" and not self.contact_coefficient_N_per_m3 > 0:
            raise ParameterError(
                "parameter 'contact_coefficient_N_per_m3' must be > 0 when contact_law='coefficient'")
        if self.contact_law == "viscoelastic" and not self.elastic_modulus_Pa > 0:
            raise ParameterError("parameter 'elastic_modulus_Pa' must be > 0 when contact_law='viscoelastic'")
        # Derived state, computed once (the object is immutable).
        d0, fu = self._solve_nominal()
        object.__setattr__(self, "_delta0", d0)
        object.__setattr__(self, "_fu", fu)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: "NipParameters | None" = None) -> "NipParameters":
        """Build from file/ROS names in their units (``speed_mpm``, ``thickness_mm``, ...).

        Names missing from ``values`` are taken from ``base`` (default: the packaged
        defaults); unknown names are an error.
        """
        unknown = sorted(set(values) - set(_BY_NAME))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(repr(u) for u in unknown)}; "
                f"known: {', '.join(s.name for s in SPECS)}")
        if base is None and set(values) != set(_BY_NAME):
            base = cls.default()
        kwargs = {}
        for spec in SPECS:
            if spec.name in values:
                v = spec.validate(values[spec.name])
                kwargs[spec.attr] = v if spec.choices else v * spec.scale
            else:
                kwargs[spec.attr] = getattr(base, spec.attr)
        return cls(**kwargs)

    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str | None = None) -> "NipParameters":
        """Load a ROS 2 parameter file (``<node or /**>: ros__parameters: {...}``).

        Parameters under ``/**`` apply to every node; those under ``node_name`` (if given)
        override them. Parsed with ``yaml.safe_load`` (data only).
        """
        path = Path(path)
        try:
            size = path.stat().st_size
            if size > MAX_PARAMETER_FILE_BYTES:
                raise ParameterError(f"parameter file {path} is {size} bytes, more than the "
                                     f"{MAX_PARAMETER_FILE_BYTES} accepted")
            doc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ParameterError(f"cannot read parameter file {path}: {exc}") from exc
        # Names the file leaves out come from the packaged defaults (from_mapping's base).
        return cls.from_mapping(ros_parameters_from_document(doc, node_name, source=str(path)))

    @classmethod
    def default(cls) -> "NipParameters":
        """The packaged default set (``config/nip.yaml``, see docs/parameters.md)."""
        global _DEFAULT
        if _DEFAULT is None:
            doc = yaml.safe_load(DEFAULT_CONFIG.read_text())
            values = ros_parameters_from_document(doc, None, source=str(DEFAULT_CONFIG))
            missing = set(_BY_NAME) - set(values)
            if missing:
                raise ParameterError(f"{DEFAULT_CONFIG} lacks {sorted(missing)}")
            _DEFAULT = cls.from_mapping(values, base=None)
        return _DEFAULT

    def replace(self, **changes: Any) -> "NipParameters":
        """A validated copy with SI attributes changed (e.g. ``speed_mps=8.5``)."""
        unknown = sorted(set(changes) - set(_BY_ATTR))
        if unknown:
            raise ParameterError(f"unknown attribute(s) {unknown}; known: {sorted(_BY_ATTR)}")
        return dataclasses.replace(self, **changes)

    def with_values(self, **values: Any) -> "NipParameters":
        """A validated copy with file/ROS names changed (e.g. ``speed_mpm=510``)."""
        return NipParameters.from_mapping(values, base=self)

    def to_mapping(self) -> dict[str, Any]:
        """File/ROS names in their units (inverse of :meth:`from_mapping`)."""
        out = {}
        for spec in SPECS:
            v = getattr(self, spec.attr)
            if spec.choices:
                out[spec.name] = v
                continue
            x = v / spec.scale
            short = float(f"{x:.12g}")  # 490.0 rather than 489.99999999999994 when it maps back exactly
            out[spec.name] = short if short * spec.scale == v else x
        return out

    def to_yaml(self, path: str | Path, node_name: str = "/**") -> None:
        """Write a ROS 2 parameter file that :meth:`from_yaml` reads back exactly."""
        Path(path).write_text(yaml.safe_dump({node_name: {"ros__parameters": self.to_mapping()}},
                                             sort_keys=False))

    # ------------------------------------------------------------------ derived quantities
    def _solve_nominal(self) -> tuple[float, float]:
        """(δ0, F_U) of the nominal state, from N0 or δ0 per ``hold``."""
        two_r = 2.0 * self.equivalent_radius_m
        scale = self.face_width_m * self.inverse_thickness_per_m * (1.0 - self.relaxation_fraction)

        def fu_of(delta0: float) -> float:
            if self.contact_law == "coefficient":
                return self.contact_coefficient_N_per_m3
            a0 = math.sqrt(two_r * delta0)
            n = self.reference_speed_mps * self.relaxation_time_s / a0
            return self.elastic_modulus_Pa / self.equivalent_radius_m * _viscoelastic_bracket(
                n, self.viscoelastic_beta)

        if self.hold == "penetration":
            d0 = self.nominal_penetration_m
            if not d0 < self.thickness_m:
                raise ParameterError(
                    f"parameter 'nominal_penetration_m' = {d0:g} is not inside the cover: allowed "
                    f"(0, {self.thickness_m:g}) m, below thickness_mm = {self.thickness_m * 1e3:g} "
                    f"(hold='penetration')")
            return d0, fu_of(d0)
        # hold == "load": N0 = scale F_U(δ0) (2R δ0)^(3/2); F_U depends on δ0 only through n.
        n0 = self.nominal_force_N
        d0 = (n0 / (scale * fu_of(1e-4))) ** (2.0 / 3.0) / two_r
        for _ in range(100):  # fixed point; contracts fast because F_U(δ0) is smooth and mild
            d_new = (n0 / (scale * fu_of(d0))) ** (2.0 / 3.0) / two_r
            if abs(d_new - d0) <= 1e-15 * d0:
                break
            d0 = d_new
        else:
            raise ParameterError("nominal penetration did not converge (viscoelastic contact law)")
        if not (0.0 < d0 < self.thickness_m):
            raise ParameterError(
                f"the nominal penetration δ0 = {d0:.4g} m derived from nominal_force_N = {n0:g} N "
                f"is not inside the cover: allowed (0, {self.thickness_m:g}) m, below thickness_mm = "
                f"{self.thickness_m * 1e3:g} (hold='load'): lower the load")
        return d0, fu_of(d0)

    @property
    def inverse_thickness_per_m(self) -> float:
        """h = 1/s [1/m]."""
        return 1.0 / self.thickness_m

    @property
    def equivalent_radius_m(self) -> float:
        """R = R1 R2 / (R1 + R2) [m]."""
        return self.radius1_m * self.radius2_m / (self.radius1_m + self.radius2_m)

    @property
    def delay_s(self) -> float:
        """τ = C / v [s] (eq. (9))."""
        return self.cover_circumference_m / self.speed_mps

    @property
    def penetration_m(self) -> float:
        """Nominal penetration δ0 [m]."""
        return self._delta0  # type: ignore[attr-defined]

    @property
    def contact_coefficient(self) -> float:
        """F_U per unit face width actually in use [N/m^3]."""
        return self._fu  # type: ignore[attr-defined]

    @property
    def half_width_m(self) -> float:
        """Nominal contact half-width a0 = sqrt(2 R δ0) [m]."""
        return math.sqrt(2.0 * self.equivalent_radius_m * self.penetration_m)

    @property
    def force_scale_N_per_m3(self) -> float:
        """L h F_U: total elastic force per unit a³ [N/m^3]."""
        return self.face_width_m * self.inverse_thickness_per_m * self.contact_coefficient

    @property
    def nip_damping_total_Ns_per_m(self) -> float:
        """L h c_nip: total nip damping coefficient [N s/m]."""
        return self.face_width_m * self.inverse_thickness_per_m * self.nip_damping_Ns_per_m

    @property
    def static_force_N(self) -> float:
        """N0 = L h F_U (2 R δ0)^(3/2) (1 − c_e) [N] (eq. (13))."""
        a0 = self.half_width_m
        return self.force_scale_N_per_m3 * a0**3 * (1.0 - self.relaxation_fraction)

    @property
    def nip_stiffness_N_per_m(self) -> float:
        """k_c = (3/2) L h F_U (2R)^(3/2) δ0^(1/2) [N/m] (eq. (16))."""
        return 1.5 * self.force_scale_N_per_m3 * (2.0 * self.equivalent_radius_m) ** 1.5 * math.sqrt(
            self.penetration_m)

    @property
    def deborah_number(self) -> float:
        """Deborah number n = v t_relax / a0 at the current speed [1] (informative: F_U itself
        uses n at ``reference_speed_mpm``, docs/model.md eq. (6)).

        0 for the coefficient law: no relaxation time enters that law (``relaxation_time_s``
        is not used); a constant F_U is the n → 0 form of eq. (5), F_U = 2E/(3R).
        """
        if self.contact_law == "coefficient":
            return 0.0
        return self.speed_mps * self.relaxation_time_s / self.half_width_m

    def roll_frequencies_Hz(self) -> tuple[float, float]:
        """Uncoupled roll natural frequencies sqrt(k_i/m_i)/2π [Hz]."""
        return (math.sqrt(self.stiffness1_N_per_m / self.mass1_kg) / (2 * math.pi),
                math.sqrt(self.stiffness2_N_per_m / self.mass2_kg) / (2 * math.pi))

    @property
    def nip_mode_frequency_Hz(self) -> float:
        """Frequency of the antisymmetric nip mode without the delayed term, sqrt((k+2k_c)/m)/2π
        for identical rolls; in general the higher eigenfrequency of M⁻¹(K + k_c [1 −1; −1 1]) [Hz]."""
        import numpy as np

        kc = self.nip_stiffness_N_per_m
        k = np.array([[self.stiffness1_N_per_m + kc, -kc], [-kc, self.stiffness2_N_per_m + kc]])
        m = np.array([self.mass1_kg, self.mass2_kg])
        w2 = np.linalg.eigvalsh(k / np.sqrt(np.outer(m, m)))
        return float(np.sqrt(w2[-1])) / (2 * math.pi)

    @property
    def identical_rolls(self) -> bool:
        """True when both rolls have the same mass, stiffness and damping (y = x1 − x2 decouples)."""
        return (self.mass1_kg == self.mass2_kg and self.stiffness1_N_per_m == self.stiffness2_N_per_m
                and self.damping1_Ns_per_m == self.damping2_Ns_per_m)

    def derived(self) -> dict[str, float | str | bool]:
        """Derived quantities with unit-suffixed keys (for ``nip-twin params --json``)."""
        f1, f2 = self.roll_frequencies_Hz()
        return {
            "delay_s": self.delay_s,
            "inverse_thickness_per_m": self.inverse_thickness_per_m,
            "equivalent_radius_m": self.equivalent_radius_m,
            "static_force_N": self.static_force_N,
            "nominal_penetration_m": self.penetration_m,
            "contact_half_width_m": self.half_width_m,
            "contact_coefficient_N_per_m3": self.contact_coefficient,
            "nip_stiffness_N_per_m": self.nip_stiffness_N_per_m,
            "nip_damping_total_Ns_per_m": self.nip_damping_total_Ns_per_m,
            "deborah_number": self.deborah_number,
            "roll1_frequency_Hz": f1,
            "roll2_frequency_Hz": f2,
            "nip_mode_frequency_Hz": self.nip_mode_frequency_Hz,
            "identical_rolls": self.identical_rolls,
            "held": self.hold,
        }

    def summary(self) -> dict[str, Any]:
        """All parameters (SI attribute names) and derived quantities."""
        out: dict[str, Any] = {spec.attr: getattr(self, spec.attr) for spec in SPECS}
        out.update(self.derived())
        return out


_DEFAULT: NipParameters | None = None


def ros_parameters_from_document(doc: Any, node_name: str | None, source: str) -> dict[str, Any]:
    """Extract ``ros__parameters`` from a parsed ROS 2 parameter file.

    Merges ``/**`` (wildcard) and, if given, ``node_name`` / ``/node_name`` sections.
    """
    if not isinstance(doc, dict):
        raise ParameterError(f"{source}: not a ROS 2 parameter file (top level must be a mapping)")
    merged: dict[str, Any] = {}
    keys = ["/**"]
    if node_name:
        keys += [node_name.lstrip("/"), "/" + node_name.lstrip("/")]
    found = False
    for key in keys:
        section = doc.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ParameterError(f"{source}: section '{key}' has no 'ros__parameters' mapping")
        merged.update(section["ros__parameters"])
        found = True
    if not found:
        raise ParameterError(f"{source}: no '/**' section" + (f" nor '{node_name}'" if node_name else ""))
    return merged
