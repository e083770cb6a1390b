"""The magnetic elastic element: geometry, torque and stiffness, metrics.

Geometry (Okken (2021), §II-B): two hubs with ``N`` arms each; every arm holds a
magnet in a wedge of angle ``beta``, and between neighbouring magnets there is a
free gap of angle ``alpha`` (the free travel). ``beta = pi/N - alpha`` (Eq 1). The
magnets span the radii ``R1 .. R2``. Box magnets have width ``a`` (tangential, along
the magnetisation) and length ``b = R2 - R1``; full coverage of the wedge needs
``R1 >= a / tan(beta/2)`` (Eq 2). Arc magnets fill the wedge between R1 and R2.

Torque (slice model, SPEC §3): a radial slice at ``r`` sees the opposing slice at
the chord distance ``x = 2 r sin(theta/2)``; one magnet pair at gap angle ``theta``
gives

    box:  T(theta) = 1/(R2-R1)     * int_R1^R2 r   F(2 r sin(theta/2)) dr
    arc:  T(theta) = 2/(R2^2-R1^2) * int_R1^R2 r^2 F(2 r sin(theta/2)) dr

with area weights that integrate to 1. (Okken (2021) prints the arc factor as
4N/(R2^2-R1^2), whose slice area counts a width of 2 dr, so its weights sum to 2;
magsea uses weights that sum to 1.) The element torque at deflection ``delta`` is

    tau(delta) = N [T(alpha - delta) - T(alpha + delta)],   k = d tau / d delta,

positive for positive deflection, like a spring ``tau = k delta``; ``tau`` is odd
and ``k`` even and positive.

Face set-back (``face_setback_m`` = s): the magnet faces sit s behind the arms'
contact faces (the printed pocket walls), so at full deflection the magnetic gap is
2 s, not 0. Box magnets (faces parallel to the wedge edges, as in
:mod:`magsea.core.layout`): the slice at distance ``r`` along one face and its mirror
image on the facing one are ``x = 2 r sin(theta/2) + 2 s cos(theta/2)`` apart, exactly;
the lever arm stays ``r`` as in Okken (2021) (the neglected factor ``cos(theta/2)``
and term ``s sin(theta/2)`` shorten it by at most ``1 - cos(theta/2) + s sin(theta/2)/R1``:
2.7 % for the prototype with s = 2 mm at the far gap, theta = 20 deg, where the force
is small; nothing at contact). Arc magnets: each end face is turned into the wedge by
``asin(s/R1)``, so the gap angle between facing end faces is ``theta + 2 asin(s/R1)``.

Series structural stiffness (``structural_stiffness_nm_per_rad`` = k_s, optional): the
printed arms and hubs flex, in series with the magnetic spring. At a torque ``tau``
the element deflects ``delta = delta_m + tau / k_s``, where ``delta_m`` is the
magnets' deflection; the stiffness is ``1 / (1/k_m + 1/k_s)``, and the deflection
reaches ``free_travel_rad + tau(alpha) / k_s`` at contact.

Magnets (``magnet_grade``, ``operating_temperature_c``): a physics force curve
(``source="magpylib"``) follows the grade's remanence at the operating temperature
(force ~ Br^2, :mod:`magsea.core.grades`); a data curve (a table or measurement) is
of the magnets that were measured at 20 C, so only the temperature factor
``(Br(T)/Br(20 C))^2`` applies to it.

Two methods evaluate it:

- ``"default"``: exact integration. With ``c = 2 sin(theta/2)`` and ``x = c r``,
  ``T = 1/((R2-R1) c^2) [G1(c R2) - G1(c R1)]`` where ``G1`` is the antiderivative of
  ``x F(x)``; since ``F`` is a piecewise cubic, ``G1`` is an exact piecewise
  polynomial. Stiffness uses the same construction with ``x^2 F'(x)``, the spline's
  analytic derivative. The result is the model's integral to rounding error.
- ``"thesis"``: the exact discretisation of Okken (2021), appendix B.3: 1000 equal
  radial slices from R1 (left Riemann sum), the chord rounded to whole micrometres
  (at least 1 um), the force looked up at that gap; stiffness by central
  differences of the torque. (The original divides its forward differences by
  ``2 alpha / 1001`` instead of ``2 alpha / 1000``; magsea does not copy that.)
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PPoly

from magsea.core.grades import (
    NDFEB_DENSITY_KG_PER_M3,
    REFERENCE_TEMPERATURE_C,
    get_grade,
)
from magsea.core.magnets import ForceCurve
from magsea.errors import DesignError, InputError, MagseaError, input_error

MagnetType = Literal["box", "arc"]
HubName = Literal["inner", "outer"]
ModelBasis = Literal["physics", "thesis-fit", "data"]
HUB_NAMES = ("inner", "outer")
#: Density of printed PLA [kg/m^3], the default hub material.
PLA_DENSITY_KG_PER_M3 = 1240.0
#: Effective solid fraction of a typical FDM print of the hubs (3 perimeters, 4 top and
#: bottom layers, 20 % infill on 12-14 mm thick sections: about 0.4 of solid).
TYPICAL_PRINT_FILL_FRACTION = 0.4
#: Temperature coefficient of Br used for data curves of unknown grade (NdFeB N series), 1/K.
_DEFAULT_BR_COEFFICIENT_PER_K = -0.0012
#: Relative tolerance of the Eq 2 fit check: widths within 1 ppm of the limit fit, so that a
#: width rounded to 5 decimals in mm (as forms show it) still validates.
FIT_RELATIVE_TOLERANCE = 1e-6
Method = Literal["default", "thesis", "3d"]
METHODS = ("default", "thesis", "3d")
MAGNET_TYPES = ("box", "arc")
MIN_ARMS = 2
MAX_ARMS = 64

# contact is reached when the chord between the faces is below this [m]
_CONTACT_EPS = 1e-12


# -- Eq 1 and Eq 2 helpers ---------------------------------------------------------------
def wedge_angle_rad(n_arms: int, free_travel_rad: float) -> float:
    """Magnet wedge angle from the number of arms and the free travel (Eq 1).

    Parameters
    ----------
    n_arms : int
        Arms per hub, N.
    free_travel_rad : float
        Free travel alpha in one direction, rad.

    Returns
    -------
    float
        ``beta = pi/N - alpha`` in rad (may be <= 0 for an infeasible pair).

    Examples
    --------
    >>> round(math.degrees(wedge_angle_rad(3, math.radians(10))), 6)
    50.0
    """
    return math.pi / n_arms - free_travel_rad


def free_travel_for_wedge(n_arms: int, beta_rad: float) -> float:
    """Free travel from N and the wedge angle (Eq 1 solved for alpha).

    Examples
    --------
    >>> round(math.degrees(free_travel_for_wedge(3, math.radians(50))), 6)
    10.0
    """
    return math.pi / n_arms - beta_rad


def inner_radius_for_full_coverage(magnet_width_m: float, beta_rad: float) -> float:
    """Inner radius at which a box magnet of width ``a`` fills the wedge (Eq 2).

    Examples
    --------
    >>> round(inner_radius_for_full_coverage(0.012, math.radians(50)), 5)
    0.02573
    """
    return magnet_width_m / math.tan(beta_rad / 2.0)


def best_magnet_length(outer_radius_m: float) -> float:
    """Radial magnet length that maximises the box magnet's area, ``b = R2/2`` (Eq 5.20).

    Examples
    --------
    >>> best_magnet_length(0.06)
    0.03
    """
    return outer_radius_m / 2.0


def magnet_width_for(
    outer_radius_m: float, magnet_length_m: float, beta_rad: float, face_setback_m: float = 0.0
) -> float:
    """Widest box magnet of length ``b`` in a wedge up to ``R2``: ``a = (R2-b) tan(beta/2) - s``.

    Eq 5.18 of Okken (2021), less the face set-back ``s`` (the two magnets of a wedge sit
    in a V along its edges, each ``s`` behind its edge, :mod:`magsea.core.layout`). A
    design built with it validates, also after rounding to 5 decimals in mm (the fit
    check's relative tolerance is :data:`FIT_RELATIVE_TOLERANCE`).

    Examples
    --------
    >>> round(magnet_width_for(0.06, 0.03, math.radians(50)), 5)
    0.01399
    >>> round(magnet_width_for(0.06, 0.03, math.radians(50), 0.001), 5)
    0.01299
    """
    return (outer_radius_m - magnet_length_m) * math.tan(beta_rad / 2.0) - face_setback_m


def _fmt_past(value: float, current: float) -> str:
    """``value`` with enough digits that it does not print as ``current``."""
    for digits in range(6, 17):
        text = f"{value:.{digits}g}"
        if text != f"{current:.{digits}g}":
            return text
    return repr(value)


# -- the design ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ElementDesign:
    """One magnetic elastic element.

    Parameters
    ----------
    force_curve : ForceCurve
        Repelling force of one magnet pair versus gap.
    magnet_type : {"box", "arc"}
        Box magnets of width ``magnet_width_m`` or arc segments filling the wedge.
    n_arms : int
        Arms per hub, N (2N opposing magnet pairs).
    free_travel_rad : float
        Free travel alpha in one direction, rad; ``0 < alpha < pi/N``.
    inner_radius_m, outer_radius_m : float
        Radii R1 < R2 between which the magnets lie, m.
    magnet_width_m : float
        Box magnets: tangential width a (the magnetisation direction), m.
    magnet_height_m : float
        Axial height h of one magnet, m.
    thickness_scale : float
        Stacking factor A: torque and stiffness scale linearly with it (§II-B2).
    parallel_stiffness_nm_per_rad : float
        Optional linear torsion spring in parallel (Okken (2021), ch. 4.1.5), Nm/rad.
    magnet_density_kg_per_m3 : float
        Magnet density for the mass metric.
    rim_width_m : float
        Radial wall of the outer hub outside R2, for the outer diameter and hub mass.
    axial_margin_m : float
        Axial build height beyond the magnets (the two hubs' end plates), for the
        thickness and the hub mass.
    face_setback_m : float
        Wall between a magnet face and its arm's contact face, m; the magnetic gap at
        full deflection is twice it. Used by every method.
    structural_stiffness_nm_per_rad : float or None
        Torsional stiffness of the printed structure in series with the magnetic
        spring, Nm/rad; None for a rigid structure.
    magnet_grade : str
        NdFeB grade (:mod:`magsea.core.grades`); physics force curves follow its Br.
    operating_temperature_c : float
        Magnet temperature, C; Br (and the force, ~Br^2) follow it.
    hub_density_kg_per_m3 : float
        Density of the printed hub material (PLA 1240 by default), kg/m^3.
    hub_fill_fraction : float
        Effective solid fraction of the printed hubs (infill and walls), 0..1.
    hardware_mass_kg : float
        Mass of bearings, bolts and nuts, added to the element mass, kg.
    motor_side_hub : {"inner", "outer"}
        Which hub the motor (gearbox) drives; the other carries the load.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> d = get_preset("okken2021-prototype")
    >>> round(math.degrees(d.beta_rad), 6), round(d.magnet_length_m, 6)
    (50.0, 0.03)
    """

    force_curve: ForceCurve
    magnet_type: MagnetType = "box"
    n_arms: int = 3
    free_travel_rad: float = math.radians(10.0)
    inner_radius_m: float = 0.030
    outer_radius_m: float = 0.060
    magnet_width_m: float = 0.012
    magnet_height_m: float = 0.012
    thickness_scale: float = 1.0
    parallel_stiffness_nm_per_rad: float = 0.0
    magnet_density_kg_per_m3: float = NDFEB_DENSITY_KG_PER_M3
    rim_width_m: float = 0.006
    axial_margin_m: float = 0.0275
    face_setback_m: float = 0.0
    structural_stiffness_nm_per_rad: float | None = None
    magnet_grade: str = "N52"
    operating_temperature_c: float = REFERENCE_TEMPERATURE_C
    hub_density_kg_per_m3: float = PLA_DENSITY_KG_PER_M3
    hub_fill_fraction: float = TYPICAL_PRINT_FILL_FRACTION
    hardware_mass_kg: float = 0.0
    motor_side_hub: HubName = "inner"
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.validate()

    @property
    def beta_rad(self) -> float:
        """Magnet wedge angle beta (Eq 1), rad."""
        return wedge_angle_rad(self.n_arms, self.free_travel_rad)

    @property
    def magnet_length_m(self) -> float:
        """Radial magnet length b = R2 - R1, m."""
        return self.outer_radius_m - self.inner_radius_m

    @property
    def max_gap_m(self) -> float:
        """Largest gap the model evaluates: the far side at full deflection, m.

        ``2 R2 sin(alpha) + 2 s cos(alpha)`` for box magnets, ``2 R2 sin(alpha + asin(s/R1))``
        for arc magnets (s the face set-back).
        """
        alpha, s = self.free_travel_rad, self.face_setback_m
        if self.magnet_type == "arc":
            return 2.0 * self.outer_radius_m * math.sin(alpha + self.arc_setback_angle_rad)
        return 2.0 * self.outer_radius_m * math.sin(alpha) + 2.0 * s * math.cos(alpha)

    @property
    def min_gap_m(self) -> float:
        """Smallest magnetic gap (at full deflection), m: 2 s, s the face set-back."""
        return 2.0 * self.face_setback_m

    @property
    def arc_setback_angle_rad(self) -> float:
        """Arc magnets: the angle ``asin(s/R1)`` each end face is turned into the wedge."""
        return math.asin(min(self.face_setback_m / self.inner_radius_m, 1.0))

    @property
    def magnet_count(self) -> int:
        """Number of magnets: 4N for box magnets (two per wedge, Fig. 5.7), 2N for arcs."""
        return (4 if self.magnet_type == "box" else 2) * int(self.n_arms)

    @property
    def remanence_t(self) -> float:
        """Br of the design's grade at its operating temperature, T."""
        return get_grade(self.magnet_grade).remanence_at_t(self.operating_temperature_c)

    @property
    def coercivity_a_per_m(self) -> float:
        """Hcj of the design's grade at its operating temperature, A/m."""
        return get_grade(self.magnet_grade).coercivity_at_t(self.operating_temperature_c)

    @property
    def force_factor(self) -> float:
        """Factor on the force curve from the grade and temperature (see the module doc)."""
        curve = self.force_curve
        if curve.source == "magpylib" and curve.remanence_t:
            return (self.remanence_t / curve.remanence_t) ** 2
        try:
            coefficient = get_grade(self.magnet_grade).br_temperature_coefficient_per_k
        except MagseaError:  # pragma: no cover - validate() has checked the grade
            coefficient = _DEFAULT_BR_COEFFICIENT_PER_K
        dt = self.operating_temperature_c - REFERENCE_TEMPERATURE_C
        return (1.0 + coefficient * dt) ** 2

    @property
    def effective_force_curve(self) -> ForceCurve:
        """The force curve the model integrates: ``force_curve`` times :attr:`force_factor`."""
        factor = self.force_factor
        if factor == 1.0:
            return self.force_curve
        if "curve" not in self._cache:
            self._cache["curve"] = self.force_curve.with_scale(self.force_curve.scale * factor)
        curve_eff: ForceCurve = self._cache["curve"]
        return curve_eff

    @property
    def model_basis(self) -> ModelBasis:
        """What the force model rests on.

        ``"physics"``: a Magpylib curve of the design's magnets, unscaled. ``"thesis-fit"``:
        the K&J table with the force factor Okken (2021) fitted to its bench (0.5).
        ``"data"``: any other table, measurement or scaled curve.
        """
        curve = self.force_curve
        if curve.source == "magpylib" and curve.scale == 1.0:
            return "physics"
        if curve.source == "kj-table" and curve.scale == 0.5:
            return "thesis-fit"
        return "data"

    @property
    def model_basis_text(self) -> str:
        """:attr:`model_basis` in words."""
        basis = self.model_basis
        s_mm = self.face_setback_m * 1e3
        if basis == "physics":
            return (
                f"Physics: Magpylib pair force of the {self.magnet_grade} magnets at "
                f"{self.operating_temperature_c:g} C, no force scale; magnet faces "
                f"{s_mm:g} mm behind the contact faces."
            )
        if basis == "thesis-fit":
            return (
                "Thesis fit: the K&J catalogue table scaled by 0.5, the factor Okken (2021) "
                "chose to match its bench; physics does not support that factor."
            )
        return (
            f"Data: force curve '{self.force_curve.label or self.force_curve.source}' (scale "
            f"{self.force_curve.scale:g}); faces {s_mm:g} mm behind the contact faces."
        )

    @property
    def deflection_limit_rad(self) -> float:
        """Deflection at contact, rad: the free travel plus the structure's give.

        ``free_travel_rad + tau(alpha) / k_s`` with a structural stiffness, else the free
        travel.
        """
        ks = self.structural_stiffness_nm_per_rad
        if ks is None:
            return self.free_travel_rad
        if "limit" not in self._cache:
            tau, _ = _magnetic_torque(self, np.asarray(self.free_travel_rad))
            self._cache["limit"] = self.free_travel_rad + float(tau) / ks
        return float(self._cache["limit"])

    def validate(self) -> None:
        """Check the design; raise :class:`DesignError` naming the field and range."""
        if self.magnet_type not in MAGNET_TYPES:
            raise input_error("magnet_type", "be 'box' or 'arc'", self.magnet_type, cls=DesignError)
        if isinstance(self.n_arms, bool) or not isinstance(self.n_arms, int | np.integer):
            raise input_error("n_arms", "be an integer", self.n_arms, cls=DesignError)
        # One arm has no opposite arm: its magnet forces push the hubs sideways instead
        # of forming a couple about the axis, so the element needs at least two.
        if not MIN_ARMS <= self.n_arms <= MAX_ARMS:
            raise input_error(
                "n_arms", f"lie in [{MIN_ARMS}, {MAX_ARMS}] (one arm leaves the hub forces "
                "unbalanced)", self.n_arms, cls=DesignError, allowed=f"[{MIN_ARMS}, {MAX_ARMS}]",
            )  # fmt: skip
        for name in (
            "free_travel_rad", "inner_radius_m", "outer_radius_m", "magnet_width_m",
            "magnet_height_m", "thickness_scale", "parallel_stiffness_nm_per_rad",
            "magnet_density_kg_per_m3", "rim_width_m", "axial_margin_m", "face_setback_m",
            "operating_temperature_c", "hub_density_kg_per_m3", "hub_fill_fraction",
            "hardware_mass_kg",
        ):  # fmt: skip
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise input_error(name, "be a number", value, cls=DesignError)
            if not math.isfinite(value):
                raise input_error(name, "be a finite number", value, cls=DesignError)
        limit = math.pi / self.n_arms
        if not 0 < self.free_travel_rad < limit:
            raise input_error(
                "free_travel_rad",
                f"lie in (0, pi/n_arms) = (0, {limit:.6g}) rad so that beta > 0",
                self.free_travel_rad, cls=DesignError, allowed=f"(0, {limit:.6g})",
            )  # fmt: skip
        positive = ("inner_radius_m", "magnet_height_m", "thickness_scale")
        for name in positive:
            if getattr(self, name) <= 0:
                raise input_error(
                    name, "be larger than 0", getattr(self, name), cls=DesignError,
                    allowed="(0, inf)",
                )  # fmt: skip
        if self.outer_radius_m <= self.inner_radius_m:
            raise input_error(
                "outer_radius_m", f"be larger than inner_radius_m ({self.inner_radius_m:g})",
                self.outer_radius_m, cls=DesignError, allowed=f"({self.inner_radius_m:g}, inf)",
            )  # fmt: skip
        if self.outer_radius_m > 2.0:
            raise input_error(
                "outer_radius_m", "be at most 2 m", self.outer_radius_m, cls=DesignError,
                allowed="(inner_radius_m, 2]",
            )  # fmt: skip
        for name in (
            "parallel_stiffness_nm_per_rad", "rim_width_m", "axial_margin_m", "face_setback_m",
            "hub_density_kg_per_m3", "hardware_mass_kg",
        ):  # fmt: skip
            if getattr(self, name) < 0:
                raise input_error(
                    name, "be at least 0", getattr(self, name), cls=DesignError,
                    allowed="[0, inf)",
                )  # fmt: skip
        if self.magnet_density_kg_per_m3 <= 0:
            raise input_error(
                "magnet_density_kg_per_m3", "be larger than 0", self.magnet_density_kg_per_m3,
                cls=DesignError,
            )  # fmt: skip
        self._validate_extras()
        if self.magnet_type == "box":
            if self.magnet_width_m <= 0:
                raise input_error(
                    "magnet_width_m", "be larger than 0", self.magnet_width_m, cls=DesignError
                )
            half = math.tan(self.beta_rad / 2.0)
            widest = self.inner_radius_m * half - self.face_setback_m
            if widest <= 0:
                raise input_error(
                    "face_setback_m",
                    f"be below inner_radius_m * tan(beta/2) = {self.inner_radius_m * half:.6g} m "
                    "to leave room for the magnets",
                    self.face_setback_m, cls=DesignError,
                )  # fmt: skip
            if self.magnet_width_m > widest * (1 + FIT_RELATIVE_TOLERANCE):
                need = (self.magnet_width_m + self.face_setback_m) / half
                setback = " - face_setback_m" if self.face_setback_m else ""
                room = self.inner_radius_m * half - self.magnet_width_m
                lower = (
                    f", or lower face_setback_m to {_fmt_past(room, self.face_setback_m)} m"
                    if self.face_setback_m and room >= 0
                    else ""
                )
                raise input_error(
                    "magnet_width_m",
                    f"be at most inner_radius_m * tan(beta/2){setback} = "
                    f"{_fmt_past(widest, self.magnet_width_m)} m to fit the "
                    f"{math.degrees(self.beta_rad):.4g} deg wedge (Eq 2; or raise "
                    f"inner_radius_m to {_fmt_past(need, self.inner_radius_m)} m{lower})",
                    self.magnet_width_m, cls=DesignError, allowed=f"(0, {widest:.6g}]",
                )  # fmt: skip
        elif 2.0 * self.face_setback_m >= self.inner_radius_m * math.sin(self.beta_rad):
            raise input_error(
                "face_setback_m",
                f"be below inner_radius_m * sin(beta) / 2 = "
                f"{0.5 * self.inner_radius_m * math.sin(self.beta_rad):.6g} m so that the arc "
                "magnet keeps a positive span",
                self.face_setback_m, cls=DesignError,
            )  # fmt: skip

    def _validate_extras(self) -> None:
        """Grade, temperature, hub fields and the structural stiffness."""
        if not isinstance(self.magnet_grade, str):
            raise input_error("magnet_grade", "be a grade name such as 'N52'", self.magnet_grade,
                              cls=DesignError)  # fmt: skip
        try:
            grade = get_grade(self.magnet_grade)
            grade.remanence_at_t(self.operating_temperature_c)
        except MagseaError as exc:
            raise DesignError(
                exc.message, field=exc.field, value=exc.value, allowed=exc.allowed
            ) from None
        object.__setattr__(self, "magnet_grade", grade.name)
        if not 0 < self.hub_fill_fraction <= 1:
            raise input_error(
                "hub_fill_fraction", "lie in (0, 1]", self.hub_fill_fraction, cls=DesignError,
                allowed="(0, 1]",
            )  # fmt: skip
        if self.motor_side_hub not in HUB_NAMES:
            raise input_error(
                "motor_side_hub", "be 'inner' or 'outer'", self.motor_side_hub, cls=DesignError,
                allowed="inner, outer",
            )  # fmt: skip
        ks = self.structural_stiffness_nm_per_rad
        if ks is not None:
            if isinstance(ks, bool) or not isinstance(ks, int | float | np.number):
                raise input_error("structural_stiffness_nm_per_rad", "be a number or null", ks,
                                  cls=DesignError)  # fmt: skip
            if not (math.isfinite(ks) and ks > 0):
                raise input_error(
                    "structural_stiffness_nm_per_rad",
                    "be a finite number larger than 0 (or null for a rigid structure)", ks,
                    cls=DesignError, allowed="(0, inf)",
                )  # fmt: skip

    def replace(self, **overrides: Any) -> ElementDesign:
        """A copy with some fields changed, checked as :meth:`from_dict` checks them.

        Unknown names raise an ``InputError``; the derived ``magnet_length_m`` and
        ``beta_rad`` may be given but must agree with the changed design.

        Examples
        --------
        >>> from magsea.core.presets import get_preset
        >>> get_preset("okken2021-prototype").replace(n_arms=2).n_arms
        2
        """
        data = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if not f.name.startswith("_")
        }
        return ElementDesign.from_dict({**data, **overrides})

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict; the force curve nested under ``force_curve``.

        Examples
        --------
        >>> from magsea.core.presets import get_preset
        >>> get_preset("okken2021-prototype").to_dict()["n_arms"]
        3
        """
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name.startswith("_") or f.name == "force_curve":
                continue
            value = getattr(self, f.name)
            out[f.name] = int(value) if f.name == "n_arms" else value
        out["magnet_length_m"] = self.magnet_length_m
        out["beta_rad"] = self.beta_rad
        out["magnet_count"] = self.magnet_count
        out["model_basis"] = self.model_basis
        out["model_basis_text"] = self.model_basis_text
        out["force_curve"] = self.force_curve.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ElementDesign:
        """Build a design from :meth:`to_dict` output or a subset of its fields.

        ``magnet_length_m`` and ``beta_rad`` are derived; when given they must agree.
        ``magnet_count``, ``model_basis`` and ``model_basis_text`` are derived and ignored.
        ``structure_mass_kg`` (older documents: a mass back-computed from the thesis' total)
        is ignored: the element mass now comes from the geometry plus ``hardware_mass_kg``.

        Examples
        --------
        >>> from magsea.core.presets import get_preset
        >>> d = get_preset("okken2021-prototype")
        >>> ElementDesign.from_dict(d.to_dict()) == d
        True
        """
        data = dict(data)
        curve = data.pop("force_curve", None)
        if curve is None:
            raise InputError(
                "Input force_curve must be given; instead received nothing.", field="force_curve"
            )
        if not isinstance(curve, ForceCurve):
            curve = ForceCurve.from_dict(curve)
        length = data.pop("magnet_length_m", None)
        beta = data.pop("beta_rad", None)
        for derived in ("magnet_count", "model_basis", "model_basis_text", "structure_mass_kg"):
            data.pop(derived, None)
        names = {f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")}
        unknown = sorted(set(data) - names)
        if unknown:
            raise input_error("design", f"have only known fields ({', '.join(sorted(names))})",
                              unknown[0])  # fmt: skip
        design = cls(force_curve=curve, **data)
        if length is not None and abs(float(length) - design.magnet_length_m) > 1e-9:
            raise input_error(
                "magnet_length_m",
                f"equal outer_radius_m - inner_radius_m ({design.magnet_length_m:.6g})",
                length, cls=DesignError,
            )  # fmt: skip
        if beta is not None and abs(float(beta) - design.beta_rad) > 1e-9:
            raise input_error(
                "beta_rad", f"equal pi/n_arms - free_travel_rad ({design.beta_rad:.6g})", beta,
                cls=DesignError,
            )  # fmt: skip
        return design


# -- the model -----------------------------------------------------------------------------
def _times_power(poly: PPoly, m: int) -> PPoly:
    """Exact PPoly of ``x**m * poly(x)``."""
    k = poly.c.shape[0] - 1
    asc = poly.c[::-1]  # ascending powers of the local coordinate t = x - x_left
    left = poly.x[:-1]
    out = np.zeros((k + m + 1, asc.shape[1]))
    for j in range(m + 1):  # (x_left + t)^m = sum_j C(m, j) x_left^(m-j) t^j
        factor = math.comb(m, j) * left ** (m - j)
        out[j : j + k + 1] += asc * factor
    return PPoly(out[::-1], poly.x, extrapolate=True)


@dataclass(frozen=True)
class _Moments:
    """Antiderivatives used by the exact method, for one force curve and magnet type.

    Box (weight r): ``g[j] = int x^j F dx`` (j = 0, 1) and ``h[j] = int x^j F' dx``
    (j = 0, 1, 2). Arc (weight r^2, no offset): ``g[2]`` and ``h[3]``.
    """

    g: dict[int, PPoly]
    h: dict[int, PPoly]
    force: PPoly


@functools.lru_cache(maxsize=512)
def _moments_cached(curve: ForceCurve, magnet_type: str) -> _Moments:
    f = curve.piecewise()
    df = f.derivative()
    if magnet_type == "box":
        g = {0: f.antiderivative(), 1: _times_power(f, 1).antiderivative()}
        h = {0: f, 1: _times_power(df, 1).antiderivative(), 2: _times_power(df, 2).antiderivative()}
    else:
        g = {2: _times_power(f, 2).antiderivative()}
        h = {3: _times_power(df, 3).antiderivative()}
    return _Moments(g=g, h=h, force=f)


def _pair_torque(
    moments: _Moments,
    magnet_type: str,
    theta: NDArray[np.float64],
    r1: NDArray[np.float64] | float,
    r2: NDArray[np.float64] | float,
    setback: NDArray[np.float64] | float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Torque T(theta) of one magnet pair and dT/dtheta, exact, broadcasting.

    Box: the slice at ``r`` sees the gap ``x = c r + d`` with ``c = 2 sin(theta/2)`` and
    ``d = 2 s cos(theta/2)``; with ``u = c r + d``,
    ``int r F(c r + d) dr = [G1(u) - d G0(u)] / c^2`` (``Gj`` antiderivatives of
    ``x^j F``), and the derivative uses ``dc/dtheta = cos(theta/2)``,
    ``dd/dtheta = -s sin(theta/2)``. Arc: the gap angle is ``theta + 2 asin(s/R1)``.
    Near ``c = 0`` (contact) a first-order expansion in ``c`` replaces the quotient.
    """
    theta = np.asarray(theta, dtype=float)
    f = moments.force
    if magnet_type != "box":
        theta = theta + 2.0 * np.arcsin(np.minimum(setback / np.asarray(r1), 1.0))
        c = 2.0 * np.sin(0.5 * theta)
        cos = np.cos(0.5 * theta)
        w = 2.0 / (r2**2 - r1**2)
        contact = c * r2 < _CONTACT_EPS
        cs = np.where(contact, 1.0, c)
        g = moments.g[2](cs * r2) - moments.g[2](cs * r1)
        h = moments.h[3](cs * r2) - moments.h[3](cs * r1)
        t = w * g / cs**3
        dt = w * cos * h / cs**4
        t0 = float(f(0.0)) * w * (r2**3 - r1**3) / 3.0
        dt0 = float(f(0.0, nu=1)) * w * (r2**4 - r1**4) / 4.0
        return np.where(contact, t0, t), np.where(contact, dt0, dt)
    half = 0.5 * theta
    c = 2.0 * np.sin(half)
    cos = np.cos(half)
    w = 1.0 / (r2 - r1)
    m2, m3, m4 = (r2**2 - r1**2) / 2.0, (r2**3 - r1**3) / 3.0, (r2**4 - r1**4) / 4.0
    if not np.any(setback):  # no set-back: the two moments of Okken (2021)'s slice model
        contact = c * r2 < _CONTACT_EPS
        cs = np.where(contact, 1.0, c)
        g1 = moments.g[1](cs * r2) - moments.g[1](cs * r1)
        h2 = moments.h[2](cs * r2) - moments.h[2](cs * r1)
        t = w * g1 / cs**2
        dt = w * cos * h2 / cs**3
        t0 = float(f(0.0)) * 0.5 * (r1 + r2)
        dt0 = float(f(0.0, nu=1)) * w * m3
        return np.where(contact, t0, t), np.where(contact, dt0, dt)
    d = 2.0 * setback * cos
    dd = -setback * np.sin(half)
    small = c * r2 < 1e-6
    cs = np.where(small, 1.0, c)
    u1, u2 = cs * r1 + d, cs * r2 + d

    def diff(p: PPoly) -> NDArray[np.float64]:
        return np.asarray(p(u2) - p(u1), dtype=float)

    g0, g1 = diff(moments.g[0]), diff(moments.g[1])
    h0, h1, h2 = diff(moments.h[0]), diff(moments.h[1]), diff(moments.h[2])
    t = w * (g1 - d * g0) / cs**2
    i2 = (h2 - 2.0 * d * h1 + d**2 * h0) / cs**3  # int r^2 F'(c r + d) dr
    i1 = (h1 - d * h0) / cs**2  # int r F'(c r + d) dr
    dt = w * (cos * i2 + dd * i1)
    if not np.any(small):
        return t, dt
    # contact side: first order in c about the gap d
    fd, dfd, ddfd = (np.asarray(f(d, nu=k), dtype=float) for k in (0, 1, 2))
    t_small = w * (fd * m2 + c * dfd * m3)
    dt_small = w * (cos * (dfd * m3 + c * ddfd * m4) + dd * (dfd * m2 + c * ddfd * m3))
    return np.where(small, t_small, t), np.where(small, dt_small, dt)


def _thesis_pair_torque(
    curve: ForceCurve,
    theta: NDArray[np.float64],
    r1: float,
    r2: float,
    sections: int = 1000,
    setback: float = 0.0,
) -> NDArray[np.float64]:
    """Okken (2021), appendix B.3: left Riemann sum over 1000 slices, chord in whole um.

    With a face set-back the gap ``2 s cos(theta/2)`` is added before rounding.
    """
    radii_um = np.round(r1 * 1e6) + np.arange(sections) * (np.round((r2 - r1) * 1e6) / sections)
    gap_um = 2.0 * radii_um[:, None] * np.sin(0.5 * theta)[None, :]
    if setback:
        gap_um = gap_um + 2e6 * setback * np.cos(0.5 * theta)[None, :]
    chord_um = np.maximum(np.floor(gap_um + 0.5), 1.0)
    force = curve.force_n(chord_um * 1e-6)
    return (force * radii_um[:, None]).sum(axis=0) / sections / 1e6


@dataclass(frozen=True)
class ElementCurve:
    """Torque and stiffness of an element over its deflection range.

    Attributes
    ----------
    deflection_rad : ndarray, shape (n,)
        Deflection in rad, from -free travel to +free travel.
    torque_nm : ndarray, shape (n,)
        Torque in Nm (positive for positive deflection).
    stiffness_nm_per_rad : ndarray, shape (n,)
        Stiffness d tau / d delta in Nm/rad.
    method : str
        ``"default"`` or ``"thesis"``.
    """

    deflection_rad: NDArray[np.float64]
    torque_nm: NDArray[np.float64]
    stiffness_nm_per_rad: NDArray[np.float64]
    method: str

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of lists."""
        return {
            "deflection_rad": self.deflection_rad.tolist(),
            "torque_nm": self.torque_nm.tolist(),
            "stiffness_nm_per_rad": self.stiffness_nm_per_rad.tolist(),
            "method": self.method,
        }


def _check_points(points: int) -> None:
    if isinstance(points, bool) or not isinstance(points, int | np.integer):
        raise input_error("points", "be an integer", points)
    if not 3 <= points <= 100_001:
        raise input_error("points", "lie in [3, 100001]", points, allowed="[3, 100001]")


def element_curve(
    design: ElementDesign, *, points: int = 401, method: Method = "default"
) -> ElementCurve:
    """Torque and stiffness over the whole deflection range.

    The range is ``-alpha .. +alpha`` (contact at the ends); with a structural stiffness
    it is ``+-deflection_limit_rad``.

    Parameters
    ----------
    design : ElementDesign
        The element.
    points : int, optional
        Number of equally spaced deflections, ends included (the ends are contact).
    method : {"default", "thesis", "3d"}, optional
        Exact integration, the discretisation of Okken (2021), appendix B.3, or the
        3-D model of every magnet (:func:`magsea.core.element3d.element_curve_3d`; slow,
        use fewer points).

    Returns
    -------
    ElementCurve

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> c = element_curve(get_preset("okken2021-prototype"), points=5)
    >>> [round(float(v), 3) for v in c.torque_nm]
    [-11.382, -3.112, 0.0, 3.112, 11.382]
    """
    _check_points(points)
    if method not in METHODS:
        raise input_error("method", "be 'default', 'thesis' or '3d'", method,
                          allowed="default, thesis, 3d")  # fmt: skip
    if method == "3d":
        from magsea.core.element3d import element_curve_3d

        return element_curve_3d(design, points=points)
    alpha = design.free_travel_rad
    ks = design.structural_stiffness_nm_per_rad
    if method == "default":
        if ks is not None:
            limit = design.deflection_limit_rad
            delta = np.linspace(-limit, limit, points)
            torque, stiffness = element_torque(design, delta)
            return ElementCurve(delta, torque, stiffness, method)
        delta = np.linspace(-alpha, alpha, points)
        torque, stiffness = _magnetic_torque(design, delta)
        return ElementCurve(delta, torque, stiffness, method)
    if design.magnet_type != "box":
        raise input_error("method", "be 'default' for arc magnets", method)
    delta = np.linspace(-alpha, alpha, points)
    theta = np.linspace(0.0, 2.0 * alpha, points)  # theta_j = alpha + delta_j
    n, s = design.n_arms, design.thickness_scale
    t = _thesis_pair_torque(
        design.effective_force_curve, theta, design.inner_radius_m, design.outer_radius_m,
        setback=design.face_setback_m,
    )  # fmt: skip
    kp = design.parallel_stiffness_nm_per_rad
    torque = n * s * (t[::-1] - t) + kp * delta
    stiffness = np.gradient(torque, delta)
    if ks is not None:  # the structure in series: the deflection grows by tau / k_s
        delta = delta + torque / ks
        stiffness = 1.0 / (1.0 / stiffness + 1.0 / ks)
    return ElementCurve(delta, torque, stiffness, method)


def _magnetic_torque(
    design: ElementDesign, delta: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Torque and stiffness of the magnets and the parallel spring, ``|delta| <= alpha``."""
    alpha = design.free_travel_rad
    delta = np.clip(delta, -alpha, alpha)
    moments = _moments_cached(design.effective_force_curve, design.magnet_type)
    r1, r2, sb = design.inner_radius_m, design.outer_radius_m, design.face_setback_m
    t_close, dt_close = _pair_torque(moments, design.magnet_type, alpha - delta, r1, r2, sb)
    t_open, dt_open = _pair_torque(moments, design.magnet_type, alpha + delta, r1, r2, sb)
    n, s, kp = design.n_arms, design.thickness_scale, design.parallel_stiffness_nm_per_rad
    torque = n * s * (t_close - t_open) + kp * delta
    stiffness = -n * s * (dt_close + dt_open) + kp
    return torque, stiffness


def element_torque(
    design: ElementDesign, deflection_rad: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Torque and stiffness at arbitrary deflections (exact method).

    With a structural stiffness ``k_s`` the magnets' deflection ``delta_m`` solves
    ``delta_m + tau_m(delta_m) / k_s = delta`` (Newton's method from ``delta_m = delta``,
    which converges monotonically since ``tau_m`` is odd and convex for ``delta_m > 0``)
    and the stiffness is ``1 / (1/k_m + 1/k_s)``.

    Parameters
    ----------
    design : ElementDesign
        The element.
    deflection_rad : array-like, shape (...)
        Deflections in rad, ``|delta| <= deflection_limit_rad``.

    Returns
    -------
    torque_nm, stiffness_nm_per_rad : ndarray, shape (...)

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> tau, k = element_torque(get_preset("okken2021-prototype"), 0.0)
    >>> float(tau), round(float(k), 2)
    (0.0, 31.71)
    """
    delta = np.asarray(deflection_rad, dtype=float)
    limit = design.deflection_limit_rad
    if not np.all(np.isfinite(delta)):
        raise input_error("deflection_rad", "be finite", delta.tolist())
    if np.any(np.abs(delta) > limit * (1 + 1e-12)):
        worst = float(delta.flat[int(np.argmax(np.abs(delta)))])
        what = "free_travel_rad" if limit == design.free_travel_rad else "deflection_limit_rad"
        raise input_error(
            "deflection_rad", f"lie within +-{what} ({limit:.6g} rad)", worst,
            allowed=f"[-{limit:.6g}, {limit:.6g}]",
        )  # fmt: skip
    ks = design.structural_stiffness_nm_per_rad
    if ks is None:
        return _magnetic_torque(design, delta)
    alpha = design.free_travel_rad
    sign = np.where(delta < 0, -1.0, 1.0)
    target = np.abs(delta)
    dm = np.minimum(target, alpha)
    for _ in range(60):
        tau, k = _magnetic_torque(design, dm)
        step = (dm + tau / ks - target) / (1.0 + k / ks)
        dm = np.clip(dm - step, 0.0, alpha)
        if np.all(np.abs(step) <= 1e-15 + 1e-13 * alpha):
            break
    tau, k = _magnetic_torque(design, dm)
    return sign * tau, 1.0 / (1.0 / k + 1.0 / ks)


# -- metrics -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ElementMetrics:
    """Figures of merit of a design (Okken (2021), Tables I, II, 2.2, 7.1).

    Densities per magnet volume follow SPEC §3; ``element_*_density`` divide by the
    disc volume ``pi R2^2 h A`` as Okken (2021) Table I does. The element mass is the
    magnets, the printed hubs (the solids of :mod:`magsea.core.hub_geometry` times
    density and fill fraction)
    and the hardware mass.
    """

    free_travel_rad: float
    beta_rad: float
    torque_range_nm: float
    base_stiffness_nm_per_rad: float
    min_stiffness_nm_per_rad: float
    max_stiffness_nm_per_rad: float
    dynamic_range: float
    magnet_count: int
    magnet_volume_m3: float
    magnet_mass_kg: float
    hub_mass_kg: float
    element_mass_kg: float
    torque_density_nm_per_m3: float
    stiffness_density_nm_per_rad_m3: float
    element_torque_density_nm_per_m3: float
    element_stiffness_density_nm_per_rad_m3: float
    outer_diameter_m: float
    thickness_m: float
    deflection_limit_rad: float
    min_gap_m: float
    remanence_t: float

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dataclasses.asdict(self)


def _one_magnet_volume(
    magnet_type: Any, width: Any, length: Any, height: Any, beta: Any, r1: Any, r2: Any,
    setback: Any = 0.0,
) -> Any:  # fmt: skip
    """Volume of one magnet (box: a b h; arc: the wedge less the set-back turn), broadcasting."""
    box = width * length * height
    span = np.maximum(beta - 2.0 * np.arcsin(np.minimum(setback / r1, 1.0)), 0.0)
    arc = 0.5 * span * (r2**2 - r1**2) * height
    return np.where(np.asarray(magnet_type) == "box", box, arc)


def magnet_volume_m3(design: ElementDesign) -> float:
    """Volume of all magnets (4N box magnets, 2N arc magnets), m^3.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> round(magnet_volume_m3(get_preset("okken2021-prototype")) * 1e9)
    51840
    """
    h = design.magnet_height_m * design.thickness_scale
    one = _one_magnet_volume(
        design.magnet_type, design.magnet_width_m, design.magnet_length_m, h, design.beta_rad,
        design.inner_radius_m, design.outer_radius_m, design.face_setback_m,
    )  # fmt: skip
    return float(design.magnet_count * one)


def hub_mass_kg(design: ElementDesign) -> float:
    """Mass of both printed hubs, kg: their solid volume times density and fill fraction.

    The solids are those the CAD export builds (:mod:`magsea.core.hub_geometry`, default
    clearances and shaft interfaces); ``hub_fill_fraction`` is the print's infill.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> round(hub_mass_kg(get_preset("okken2021-prototype")), 3)
    0.221
    """
    inner, outer = _hub_volumes(design)
    return float((inner + outer) * design.hub_density_kg_per_m3 * design.hub_fill_fraction)


def _hub_volumes(design: ElementDesign) -> tuple[float, float]:
    from magsea.core.hub_geometry import hub_bodies  # it imports nothing of this module

    bodies = hub_bodies(design)
    return bodies["inner"].volume_m3, bodies["outer"].volume_m3


@dataclass(frozen=True)
class HubInertia:
    """Moments of inertia of the two hubs about the element axis, kg m^2.

    Attributes
    ----------
    motor_side_kg_m2 : float
        The hub the motor drives (``design.motor_side_hub``), magnets included.
    output_side_kg_m2 : float
        The hub on the load side, magnets included.
    motor_side_hub : str
        ``"inner"`` or ``"outer"``.
    inner_kg_m2, outer_kg_m2 : float
        The same by hub name.
    """

    motor_side_kg_m2: float
    output_side_kg_m2: float
    motor_side_hub: str = "inner"
    inner_kg_m2: float = 0.0
    outer_kg_m2: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dataclasses.asdict(self)


def hub_inertia(design: ElementDesign) -> HubInertia:
    """Moment of inertia of each hub about the axis: its magnets plus its printed body.

    Magnets: every magnet of :func:`magsea.core.layout.element_layout` at rest, its own
    inertia plus the parallel-axis term, times the magnet density. Printed body: the
    solid of :func:`magsea.core.hub_geometry.hub_bodies` (plate, core or rim, arms, less
    the pockets and the shaft interface), times the hub density and fill fraction
    (the fill taken as uniform). Okken (2021)
    does not say which hub the motor drives; ``design.motor_side_hub`` chooses
    (default ``"inner"``, the hub on the central bearing).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> j = hub_inertia(get_preset("okken2021-prototype"))
    >>> bool(0 < j.motor_side_kg_m2 < 1e-3), j.motor_side_hub
    (True, 'inner')
    """
    from magsea.core.hub_geometry import hub_bodies
    from magsea.core.layout import element_layout  # layout imports nothing of this module

    layout = element_layout(design, 0.0)
    bodies = hub_bodies(design)
    rho_m = design.magnet_density_kg_per_m3
    rho_p = design.hub_density_kg_per_m3 * design.hub_fill_fraction
    total: dict[str, float] = {}
    for hub in ("inner", "outer"):
        magnets = sum(pose.axial_second_moment_m5 for pose in layout.hub(hub))
        total[hub] = rho_m * magnets + rho_p * bodies[hub].second_moment_m5
    motor = design.motor_side_hub
    other = "outer" if motor == "inner" else "inner"
    return HubInertia(
        motor_side_kg_m2=float(total[motor]),
        output_side_kg_m2=float(total[other]),
        motor_side_hub=motor,
        inner_kg_m2=float(total["inner"]),
        outer_kg_m2=float(total["outer"]),
    )


def element_metrics(design: ElementDesign, curve: ElementCurve | None = None) -> ElementMetrics:
    """Metrics of a design, from its curve (computed with 401 points when not given).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> m = element_metrics(get_preset("okken2021-prototype"))
    >>> round(m.torque_range_nm, 2), round(m.base_stiffness_nm_per_rad, 1), m.magnet_count
    (11.38, 31.7, 12)
    """
    if curve is None:
        curve = element_curve(design)
    _, k0 = element_torque(design, 0.0)
    k = curve.stiffness_nm_per_rad
    volume = magnet_volume_m3(design)
    magnet_mass = volume * design.magnet_density_kg_per_m3
    hubs = hub_mass_kg(design)
    torque_range = float(np.max(np.abs(curve.torque_nm)))
    disc = math.pi * design.outer_radius_m**2 * design.magnet_height_m * design.thickness_scale
    base = float(k0)
    k_max = float(np.max(k))
    return ElementMetrics(
        free_travel_rad=design.free_travel_rad,
        beta_rad=design.beta_rad,
        torque_range_nm=torque_range,
        base_stiffness_nm_per_rad=base,
        min_stiffness_nm_per_rad=float(np.min(k)),
        max_stiffness_nm_per_rad=k_max,
        dynamic_range=k_max / base if base > 0 else math.inf,
        magnet_count=design.magnet_count,
        magnet_volume_m3=volume,
        magnet_mass_kg=magnet_mass,
        hub_mass_kg=hubs,
        element_mass_kg=magnet_mass + hubs + design.hardware_mass_kg,
        torque_density_nm_per_m3=torque_range / volume,
        stiffness_density_nm_per_rad_m3=base / volume,
        element_torque_density_nm_per_m3=torque_range / disc,
        element_stiffness_density_nm_per_rad_m3=base / disc,
        outer_diameter_m=2.0 * (design.outer_radius_m + design.rim_width_m),
        thickness_m=design.magnet_height_m * design.thickness_scale + design.axial_margin_m,
        deflection_limit_rad=design.deflection_limit_rad,
        min_gap_m=design.min_gap_m,
        remanence_t=design.remanence_t,
    )


def bill_of_materials(design: ElementDesign) -> dict[str, Any]:
    """What to buy and print for a design, with masses and the hubs' inertia.

    Returns
    -------
    dict
        ``magnet_count``, ``magnet_grade``, ``magnet_shape``, ``magnet_size_m`` (box:
        ``[a, b, h]``, width along the magnetisation first; arc: ``[R1, R2, h]``),
        ``magnet_span_rad`` (arc), ``magnet_mass_each_kg``, ``magnet_mass_kg``,
        ``hub_volume_inner_m3``, ``hub_volume_outer_m3``, ``hub_density_kg_per_m3``,
        ``hub_fill_fraction``, ``hub_mass_kg``, ``hardware_mass_kg``, ``element_mass_kg``
        and ``hub_inertia`` (:class:`HubInertia` as a dict).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> bom = bill_of_materials(get_preset("okken2021-prototype"))
    >>> bom["magnet_count"], bom["magnet_size_m"], round(bom["magnet_mass_each_kg"], 4)
    (12, [0.012, 0.03, 0.012], 0.0324)
    """
    h = design.magnet_height_m * design.thickness_scale
    volume = magnet_volume_m3(design)
    count = design.magnet_count
    v_inner, v_outer = _hub_volumes(design)
    hubs = hub_mass_kg(design)
    magnets = volume * design.magnet_density_kg_per_m3
    box = design.magnet_type == "box"
    span = design.beta_rad - 2.0 * design.arc_setback_angle_rad
    return {
        "magnet_count": count,
        "magnet_grade": design.magnet_grade,
        "magnet_shape": design.magnet_type,
        "magnet_size_m": (
            [design.magnet_width_m, design.magnet_length_m, h]
            if box
            else [design.inner_radius_m, design.outer_radius_m, h]
        ),
        "magnet_span_rad": None if box else span,
        "magnet_mass_each_kg": magnets / count,
        "magnet_mass_kg": magnets,
        "hub_volume_inner_m3": v_inner,
        "hub_volume_outer_m3": v_outer,
        "hub_density_kg_per_m3": design.hub_density_kg_per_m3,
        "hub_fill_fraction": design.hub_fill_fraction,
        "hub_mass_kg": hubs,
        "hardware_mass_kg": design.hardware_mass_kg,
        "element_mass_kg": magnets + hubs + design.hardware_mass_kg,
        "hub_inertia": hub_inertia(design).to_dict(),
    }
