"""Actuator model: plant parameters, springs, the linear and the non-linear plant.

The actuator is a current-driven motor (torque constant ``g``) with inertia ``Im`` and
damping ``Rm``, a gearbox of ratio ``n`` (output angle = ``n`` x motor angle) and a
series spring with damping ``Rd`` at the output (Okken (2021), §II-D, Table III).

* The **linear plant** at stiffness ``k`` has the states ``x = [tau, dtau/dt]``::

      A = [[0, 1], [-n^2 k / Im, -(Rm + n^2 Rd) / Im]],  B = [[0], [g n k / Im]],  C = [1, 0]

* The **non-linear plant** integrates the motor angle ``phi``; the spring deflection is
  ``delta = n phi - q`` with the load angle ``q`` (0 for a fixed load, imposed for the
  transparency test) and the spring torque ``tau(delta)`` comes from a :class:`Spring`::

      Im phi'' = g u - n tau(delta) - Rm phi' - n Rd (n phi' - q')
      dtau/dt  = k(delta) (n phi' - q')

A :class:`Spring` is a piecewise polynomial (breakpoints and local coefficients, the
layout of :class:`scipy.interpolate.PPoly`), extended linearly (value and slope
continuous) beyond its breakpoints. The element model of a design, a polynomial fit, a
spline through measured points and a linear spring all take this one form, so the
compiled simulator evaluates every spring with the same code.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly, make_smoothing_spline
from scipy.optimize import brentq

from magsea.errors import ControlError, DataError, input_error

__all__ = [
    "OKKEN2021_POLYNOMIAL",
    "ActuatorParams",
    "Plant",
    "Spring",
    "electrical",
    "element_spring",
    "linear_plant",
    "linear_spring",
    "okken2021_polynomial_spring",
    "polynomial_spring",
    "spline_spring",
]

#: Degree-11 odd torque polynomial of the prototype, Okken (2021) ch. 5.5, in this
#: project's sign convention (positive deflection, positive torque), highest degree
#: first (numpy ``polyval`` order), deflection in rad, torque in Nm.
OKKEN2021_POLYNOMIAL: tuple[float, ...] = (
    7.77772615e9,
    0.0,
    -5.20096632e8,
    0.0,
    1.29786991e7,
    0.0,
    -1.32015020e5,
    0.0,
    1.06866936e3,
    0.0,
    3.09627710e1,
    0.0,
)


@dataclass(frozen=True)
class ActuatorParams:
    """Physical parameters of the actuator (defaults: Okken (2021), Table III).

    Parameters
    ----------
    torque_constant_nm_per_a : float
        Motor torque constant ``g`` in Nm/A.
    motor_damping_nms_per_rad : float
        Viscous damping ``Rm`` at the motor in Nms/rad.
    output_damping_nms_per_rad : float
        Viscous damping ``Rd`` of the spring at the output in Nms/rad.
    motor_inertia_kg_m2 : float
        Inertia ``Im`` of motor and gearbox at the motor in kg m^2.
    gear_ratio : float
        Gear ratio ``n`` (output angle = ``n`` x motor angle), dimensionless.
    winding_resistance_ohm : float
        Winding resistance ``Rel`` in Ohm (used for losses and voltage only).

    Examples
    --------
    >>> p = ActuatorParams()
    >>> round(p.gear_ratio, 6), p.torque_constant_nm_per_a
    (0.071111, 0.0525)
    """

    torque_constant_nm_per_a: float = 5.25e-2
    motor_damping_nms_per_rad: float = 1.5e-4
    output_damping_nms_per_rad: float = 1.5e-4
    motor_inertia_kg_m2: float = 4.45e-7
    gear_ratio: float = 16.0 / 225.0
    winding_resistance_ohm: float = 3.44

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise input_error(name, "be a number", value, cls=ControlError) from None
            if not math.isfinite(number) or number <= 0.0:
                raise input_error(name, "be a finite number larger than 0", value, cls=ControlError)
            object.__setattr__(self, name, number)

    def to_dict(self) -> dict[str, float]:
        """Return the parameters as a JSON-safe dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> ActuatorParams:
        """Build parameters from a dict; missing keys take the defaults, unknown keys fail."""
        data = dict(data or {})
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise input_error(
                unknown[0], f"be one of {sorted(known)}", data[unknown[0]], cls=ControlError
            )
        return cls(**data)

    def as_array(self) -> NDArray[np.float64]:
        """Return ``[g, n, Rm, Rd, Im, Rel]`` for the compiled simulator."""
        return np.array(
            [
                self.torque_constant_nm_per_a,
                self.gear_ratio,
                self.motor_damping_nms_per_rad,
                self.output_damping_nms_per_rad,
                self.motor_inertia_kg_m2,
                self.winding_resistance_ohm,
            ]
        )


def check_stiffness(k: Any, field_name: str = "stiffness_nm_per_rad") -> float:
    """Return ``k`` as a float, or raise :class:`ControlError` unless finite and > 0.

    Examples
    --------
    >>> check_stiffness("30")
    30.0
    """
    try:
        value = float(k)
    except (TypeError, ValueError):
        raise input_error(field_name, "be a number", k, cls=ControlError) from None
    if not math.isfinite(value) or value <= 0.0:
        raise input_error(field_name, "be a finite number larger than 0", k, cls=ControlError)
    return value


def linear_plant(k: float, params: ActuatorParams | None = None) -> control.StateSpace:
    """Linear plant at spring stiffness ``k`` (Okken (2021), Eq 7).

    Parameters
    ----------
    k : float
        Spring stiffness in Nm/rad.
    params : ActuatorParams, optional
        Actuator parameters (Table III defaults).

    Returns
    -------
    control.StateSpace
        States ``[tau, dtau/dt]`` (Nm, Nm/s), input motor current (A), output torque (Nm).

    Examples
    --------
    >>> sys = linear_plant(30.0)
    >>> float(sys.A[1, 0]) == -(16 / 225) ** 2 * 30 / 4.45e-7
    True
    """
    k = check_stiffness(k)
    p = params or ActuatorParams()
    g, n, rm, rd, im = (
        p.torque_constant_nm_per_a,
        p.gear_ratio,
        p.motor_damping_nms_per_rad,
        p.output_damping_nms_per_rad,
        p.motor_inertia_kg_m2,
    )
    a = np.array([[0.0, 1.0], [-(n * n) * k / im, -(rm + n * n * rd) / im]])
    b = np.array([[0.0], [g * n * k / im]])
    c = np.array([[1.0, 0.0]])
    return control.ss(a, b, c, np.zeros((1, 1)))


@dataclass(frozen=True, eq=False)
class Spring:
    """A torsion spring ``tau(delta)`` as a piecewise polynomial.

    Parameters
    ----------
    breakpoints_rad : ndarray, shape (m + 1,)
        Strictly increasing interval edges, deflection in rad.
    coefficients : ndarray, shape (order + 1, m)
        Local coefficients of each interval, highest power first, in ``delta - x_i``
        (the :class:`scipy.interpolate.PPoly` layout); torque in Nm.
    source : str
        ``"linear"``, ``"polynomial"``, ``"points"`` or ``"element"``.
    label : str
        Human-readable name.

    Beyond the breakpoints the spring continues linearly with the end torque and
    stiffness, so the model stays defined (and monotone) if a transient leaves the
    modelled range; :attr:`deflection_range_rad` tells where the model holds.

    Examples
    --------
    >>> s = linear_spring(30.0)
    >>> s.torque_nm(0.1), s.stiffness_nm_per_rad(0.5)
    (3.0, 30.0)
    """

    breakpoints_rad: NDArray[np.float64]
    coefficients: NDArray[np.float64]
    source: str = "points"
    label: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        x = np.ascontiguousarray(self.breakpoints_rad, dtype=float)
        c = np.ascontiguousarray(self.coefficients, dtype=float)
        if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
            raise input_error(
                "breakpoints_rad",
                "be at least 2 finite, strictly increasing deflections",
                x.tolist()[:5],
                cls=DataError,
            )
        if c.ndim != 2 or c.shape[1] != x.size - 1 or c.shape[0] < 1:
            raise input_error(
                "coefficients",
                f"have shape (order + 1, {x.size - 1})",
                list(c.shape),
                cls=DataError,
            )
        if not np.all(np.isfinite(c)):
            raise input_error("coefficients", "be finite", "non-finite values", cls=DataError)
        object.__setattr__(self, "breakpoints_rad", x)
        object.__setattr__(self, "coefficients", c)

    @property
    def ppoly(self) -> PPoly:
        """The spring as a :class:`scipy.interpolate.PPoly` (no linear extension)."""
        return PPoly(self.coefficients, self.breakpoints_rad, extrapolate=True)

    @property
    def deflection_range_rad(self) -> tuple[float, float]:
        """Deflection range in rad over which the model is defined (not extrapolated)."""
        return float(self.breakpoints_rad[0]), float(self.breakpoints_rad[-1])

    def _evaluate(self, deflection: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d = np.asarray(deflection, dtype=float)
        pp = self.ppoly
        lo, hi = self.deflection_range_rad
        clipped = np.clip(d, lo, hi)
        tau = pp(clipped)
        k = pp(clipped, nu=1)
        tau = tau + k * (d - clipped)
        return tau, k

    def torque_nm(self, deflection_rad: ArrayLike) -> Any:
        """Spring torque in Nm.

        Parameters
        ----------
        deflection_rad : float or array-like, shape (n,)
            Deflection in rad.
        """
        tau, _ = self._evaluate(deflection_rad)
        return float(tau) if tau.ndim == 0 else tau

    def stiffness_nm_per_rad(self, deflection_rad: ArrayLike) -> Any:
        """Spring stiffness ``d tau / d delta`` in Nm/rad at the given deflection(s)."""
        _, k = self._evaluate(deflection_rad)
        return float(k) if k.ndim == 0 else k

    def stiffness_range_nm_per_rad(self, points: int = 2001) -> tuple[float, float]:
        """Minimum and maximum stiffness over the modelled deflection range."""
        lo, hi = self.deflection_range_rad
        k = self.stiffness_nm_per_rad(np.linspace(lo, hi, points))
        return float(np.min(k)), float(np.max(k))

    def deflection_at_torque(self, torque_nm: float) -> float:
        """Deflection in rad where the spring torque equals ``torque_nm`` (monotone spring).

        Raises
        ------
        ControlError
            If the spring is not monotone increasing over the bracket searched.
        """
        target = float(torque_nm)
        lo, hi = self.deflection_range_rad
        span = hi - lo
        a, b = lo - 10.0 * span, hi + 10.0 * span
        fa = self.torque_nm(a) - target
        fb = self.torque_nm(b) - target
        if fa > 0 or fb < 0:
            raise input_error(
                "torque_nm",
                f"be reachable by the spring {self.label!r} "
                f"(torque {self.torque_nm(a):.4g} .. {self.torque_nm(b):.4g} Nm)",
                target,
                cls=ControlError,
            )
        return float(brentq(lambda d: self.torque_nm(d) - target, a, b, xtol=1e-15, rtol=1e-15))

    def to_dict(self, *, samples: int = 201) -> dict[str, Any]:
        """JSON-safe description, with the curve sampled over the modelled range."""
        lo, hi = self.deflection_range_rad
        d = np.linspace(lo, hi, samples)
        kmin, kmax = self.stiffness_range_nm_per_rad()
        return {
            "source": self.source,
            "label": self.label,
            "deflection_range_rad": [lo, hi],
            "stiffness_range_nm_per_rad": [kmin, kmax],
            "breakpoints_rad": self.breakpoints_rad.tolist(),
            "coefficients": self.coefficients.tolist(),
            "deflection_rad": d.tolist(),
            "torque_nm": np.asarray(self.torque_nm(d)).tolist(),
            "stiffness_nm_per_rad": np.asarray(self.stiffness_nm_per_rad(d)).tolist(),
            "meta": dict(self.meta),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Spring:
        """Rebuild a spring from :meth:`to_dict` output."""
        try:
            return cls(
                np.asarray(data["breakpoints_rad"], dtype=float),
                np.asarray(data["coefficients"], dtype=float),
                source=str(data.get("source", "points")),
                label=str(data.get("label", "")),
            )
        except KeyError as exc:
            raise input_error(str(exc.args[0]), "be given", None, cls=DataError) from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, DataError):
                raise
            raise input_error("coefficients", "be numeric", str(exc), cls=DataError) from None


def linear_spring(k: float, *, label: str | None = None) -> Spring:
    """A linear spring ``tau = k delta``.

    Examples
    --------
    >>> linear_spring(300.0).torque_nm(-0.01)
    -3.0
    """
    k = check_stiffness(k)
    return Spring(
        np.array([-1.0, 1.0]),
        np.array([[k], [-k]]),
        source="linear",
        label=label or f"linear {k:g} Nm/rad",
        meta={"stiffness_nm_per_rad": k},
    )


def polynomial_spring(
    coefficients: ArrayLike,
    *,
    deflection_range_rad: tuple[float, float],
    label: str = "polynomial",
) -> Spring:
    """A spring from a polynomial ``tau = p(delta)`` over a deflection range.

    Parameters
    ----------
    coefficients : array-like, shape (degree + 1,)
        Polynomial coefficients, highest degree first (numpy ``polyval`` order),
        deflection in rad, torque in Nm.
    deflection_range_rad : (float, float)
        Range in rad where the polynomial holds; outside it the spring is extended linearly.
    label : str
        Name of the spring.

    Examples
    --------
    >>> s = polynomial_spring([100.0, 0.0, 30.0, 0.0], deflection_range_rad=(-0.2, 0.2))
    >>> round(s.torque_nm(0.1), 12), round(s.stiffness_nm_per_rad(0.0), 12)
    (3.1, 30.0)
    """
    coef = np.asarray(coefficients, dtype=float)
    if coef.ndim != 1 or coef.size < 2 or not np.all(np.isfinite(coef)):
        raise input_error(
            "coefficients", "be at least 2 finite numbers", coef.tolist(), cls=DataError
        )
    lo, hi = (float(v) for v in deflection_range_rad)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0.0 < hi):
        raise input_error(
            "deflection_range_rad",
            "be a finite range (lo, hi) with lo < 0 < hi",
            [lo, hi],
            cls=DataError,
        )
    # Two intervals meeting at 0: the right one uses the coefficients unchanged, the
    # left one is the same polynomial re-expanded about ``lo`` (PPoly's local form).
    poly = np.polynomial.Polynomial(coef[::-1])
    shifted = poly(np.polynomial.Polynomial([lo, 1.0])).coef[::-1]
    left = np.zeros(coef.size)
    left[coef.size - shifted.size :] = shifted
    c = np.column_stack([left, coef])
    return Spring(
        np.array([lo, 0.0, hi]),
        c,
        source="polynomial",
        label=label,
        meta={"polynomial": coef.tolist()},
    )


def okken2021_polynomial_spring() -> Spring:
    """The prototype's published degree-11 polynomial (Okken (2021) ch. 5.5), +-10 deg.

    Examples
    --------
    >>> s = okken2021_polynomial_spring()
    >>> round(s.torque_nm(np.deg2rad(10.0)), 2), round(s.stiffness_nm_per_rad(0.0), 2)
    (11.18, 30.96)
    """
    return polynomial_spring(
        OKKEN2021_POLYNOMIAL,
        deflection_range_rad=(-math.radians(10.0), math.radians(10.0)),
        label="Okken (2021) degree-11 polynomial",
    )


def spline_spring(
    deflection_rad: ArrayLike,
    torque_nm: ArrayLike,
    *,
    stiffness_nm_per_rad: ArrayLike | None = None,
    smooth: bool = False,
    label: str = "measured points",
    source: str = "points",
) -> Spring:
    """A spring through (deflection, torque) points, e.g. a static bench test.

    Parameters
    ----------
    deflection_rad : array-like, shape (n,)
        Deflections in rad (any order; repeated deflections are averaged).
    torque_nm : array-like, shape (n,)
        Torques in Nm.
    stiffness_nm_per_rad : array-like, shape (n,), optional
        Known stiffness at the points: a cubic Hermite spline then matches both.
    smooth : bool
        Fit a smoothing spline (generalised cross-validation) instead of interpolating;
        use it for noisy measurements.
    label, source : str
        Name and origin of the spring.

    Raises
    ------
    DataError
        Fewer than 4 distinct points, non-finite values, or a torque that does not
        increase with deflection (the controller needs a positive stiffness).

    Examples
    --------
    >>> d = np.linspace(-0.1, 0.1, 21)
    >>> s = spline_spring(d, 30.0 * d + 1000.0 * d**3)
    >>> round(s.stiffness_nm_per_rad(0.0), 1)
    30.0
    """
    d = np.asarray(deflection_rad, dtype=float).ravel()
    t = np.asarray(torque_nm, dtype=float).ravel()
    if d.size != t.size:
        raise input_error(
            "torque_nm", f"have as many values as deflection_rad ({d.size})", t.size, cls=DataError
        )
    for name, arr in (("deflection_rad", d), ("torque_nm", t)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise input_error(
                name, f"be finite (row {int(bad[0])})", float(arr[bad[0]]), cls=DataError
            )
    order = np.argsort(d, kind="stable")
    d, t = d[order], t[order]
    ux, inverse = np.unique(d, return_inverse=True)
    if ux.size < 4:
        raise input_error(
            "deflection_rad", "hold at least 4 distinct values", ux.size, cls=DataError
        )
    ut = np.bincount(inverse, weights=t) / np.bincount(inverse)
    if stiffness_nm_per_rad is not None:
        kk = np.asarray(stiffness_nm_per_rad, dtype=float).ravel()[order]
        uk = np.bincount(inverse, weights=kk) / np.bincount(inverse)
        herm = CubicHermiteSpline(ux, ut, uk)
        x, c = herm.x, herm.c
    elif smooth:
        pp = PPoly.from_spline(make_smoothing_spline(ux, ut))
        keep = np.diff(pp.x) > 0
        x = np.concatenate([pp.x[:-1][keep], [pp.x[1:][keep][-1]]])
        c = pp.c[:, keep]
    else:
        cs = CubicSpline(ux, ut, bc_type="natural")
        x, c = cs.x, cs.c
    spring = Spring(x, c, source=source, label=label, meta={"points": int(ux.size)})
    kmin, _ = spring.stiffness_range_nm_per_rad()
    if kmin <= 0.0:
        raise input_error(
            "torque_nm",
            "increase with deflection_rad everywhere (the fitted stiffness must stay > 0; "
            "try smooth=True for noisy data)",
            f"minimum stiffness {kmin:.4g} Nm/rad",
            cls=DataError,
        )
    return spring


def element_spring(design: Any, *, points: int = 401) -> Spring:
    """The spring of an element design, from the element torque/stiffness model.

    A cubic Hermite spline through the modelled torque AND stiffness, so both match the
    element model at the sample points.

    Parameters
    ----------
    design : magsea.core.element.ElementDesign
        The element design.
    points : int
        Number of model points over the free travel.

    Returns
    -------
    Spring

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> s = element_spring(get_preset("okken2021-prototype"))
    >>> round(s.stiffness_nm_per_rad(0.0), 1), s.source
    (31.7, 'element')
    """
    from magsea.core import element  # the element model is optional for this module

    curve = element.element_curve(design, points=points)
    return spline_spring(
        curve.deflection_rad,
        curve.torque_nm,
        stiffness_nm_per_rad=curve.stiffness_nm_per_rad,
        label=f"element model ({getattr(design, 'magnet_type', 'design')}, "
        f"{getattr(design, 'n_arms', '?')} arms)",
        source="element",
    )


def electrical(
    current_a: ArrayLike, motor_speed_rad_per_s: ArrayLike, params: ActuatorParams | None = None
) -> dict[str, NDArray[np.float64]]:
    """Electrical side of the motor for reporting (no inductance).

    Parameters
    ----------
    current_a : array-like, shape (n,)
        Motor current in A.
    motor_speed_rad_per_s : array-like, shape (n,)
        Motor shaft speed in rad/s.
    params : ActuatorParams, optional
        Actuator parameters.

    Returns
    -------
    dict
        ``winding_loss_w`` (``Rel i^2``) and ``voltage_v`` (``Rel i + g omega``).

    Examples
    --------
    >>> out = electrical([1.0], [0.0])
    >>> float(out["winding_loss_w"][0]), float(out["voltage_v"][0])
    (3.44, 3.44)
    """
    p = params or ActuatorParams()
    i = np.asarray(current_a, dtype=float)
    w = np.asarray(motor_speed_rad_per_s, dtype=float)
    return {
        "winding_loss_w": p.winding_resistance_ohm * i * i,
        "voltage_v": p.winding_resistance_ohm * i + p.torque_constant_nm_per_a * w,
    }


@dataclass(frozen=True, eq=False)
class Plant:
    """An actuator plant: linear at a stiffness (Eq 7) or non-linear with a spring.

    States: linear ``[tau, dtau/dt, q]`` (Nm, Nm/s, rad); non-linear
    ``[phi, dphi/dt, q]`` (motor angle and speed in rad, rad/s; load angle q in rad).
    The load angle ``q`` is 0 for a fixed load and imposed (integrated from the
    forced load velocity) for the transparency test.

    Examples
    --------
    >>> Plant.linear(30.0).code, Plant.nonlinear(okken2021_polynomial_spring()).code
    ('linear:30', 'nonlinear')
    """

    kind: str
    spring: Spring
    params: ActuatorParams = field(default_factory=ActuatorParams)
    stiffness_nm_per_rad: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("linear", "nonlinear"):
            raise input_error("plant", "be 'linear' or 'nonlinear'", self.kind, cls=ControlError)
        if self.kind == "linear":
            object.__setattr__(
                self, "stiffness_nm_per_rad", check_stiffness(self.stiffness_nm_per_rad)
            )

    @classmethod
    def linear(cls, k: float, params: ActuatorParams | None = None) -> Plant:
        """The linear plant at stiffness ``k`` (Nm/rad)."""
        k = check_stiffness(k)
        return cls("linear", linear_spring(k), params or ActuatorParams(), k)

    @classmethod
    def nonlinear(cls, spring: Spring, params: ActuatorParams | None = None) -> Plant:
        """The non-linear plant with the given spring."""
        if not isinstance(spring, Spring):
            raise input_error("spring", "be a Spring", type(spring).__name__, cls=ControlError)
        return cls("nonlinear", spring, params or ActuatorParams(), None)

    @property
    def code(self) -> str:
        """Command-line form: ``linear:30`` or ``nonlinear``."""
        if self.kind == "linear":
            return f"linear:{self.stiffness_nm_per_rad:g}"
        return "nonlinear"

    @property
    def label(self) -> str:
        """Human-readable name."""
        if self.kind == "linear":
            return f"linear plant k={self.stiffness_nm_per_rad:g}"
        return f"non-linear plant ({self.spring.label})"

    def equilibrium(self, torque_nm: float) -> NDArray[np.float64]:
        """State at rest holding ``torque_nm`` with the load at q = 0."""
        if self.kind == "linear":
            return np.array([float(torque_nm), 0.0, 0.0])
        delta = self.spring.deflection_at_torque(torque_nm)
        return np.array([delta / self.params.gear_ratio, 0.0, 0.0])

    def measure(self, state: ArrayLike, load_velocity: float = 0.0) -> tuple[float, float, float]:
        """Torque (Nm), torque rate (Nm/s) and spring deflection (rad) of a state."""
        x0, x1, q = (float(v) for v in np.asarray(state, dtype=float)[:3])
        if self.kind == "linear":
            k = float(self.stiffness_nm_per_rad or 0.0)
            return x0, x1, x0 / k
        n = self.params.gear_ratio
        delta = n * x0 - q
        tau = float(self.spring.torque_nm(delta))
        k = float(self.spring.stiffness_nm_per_rad(delta))
        return tau, k * (n * x1 - load_velocity), delta

    def derivative(
        self,
        state: ArrayLike,
        current_a: float,
        load_velocity: float = 0.0,
        load_acceleration: float = 0.0,
    ) -> NDArray[np.float64]:
        """Time derivative of the state for a motor current and the load motion.

        Examples
        --------
        >>> p = Plant.linear(30.0)
        >>> d = p.derivative([0.0, 0.0, 0.0], 1.0)
        >>> bool(np.isclose(d[1], float(linear_plant(30.0).B[1, 0])))
        True
        """
        x0, x1, _ = (float(v) for v in np.asarray(state, dtype=float)[:3])
        p = self.params
        g, n = p.torque_constant_nm_per_a, p.gear_ratio
        rm, rd, im = (
            p.motor_damping_nms_per_rad,
            p.output_damping_nms_per_rad,
            p.motor_inertia_kg_m2,
        )
        if self.kind == "linear":
            k = float(self.stiffness_nm_per_rad or 0.0)
            ddtau = (
                g * n * k / im * current_a
                - n * n * k / im * x0
                - (rm + n * n * rd) / im * x1
                - rm * k / im * load_velocity
                - k * load_acceleration
            )
            return np.array([x1, ddtau, load_velocity])
        tau, _, _ = self.measure(state, load_velocity)
        acc = (g * current_a - n * tau - rm * x1 - n * rd * (n * x1 - load_velocity)) / im
        return np.array([x1, acc, load_velocity])

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        kmin, kmax = self.spring.stiffness_range_nm_per_rad()
        return {
            "kind": self.kind,
            "code": self.code,
            "label": self.label,
            "stiffness_nm_per_rad": self.stiffness_nm_per_rad,
            "spring": {
                "source": self.spring.source,
                "label": self.spring.label,
                "deflection_range_rad": list(self.spring.deflection_range_rad),
                "stiffness_range_nm_per_rad": [kmin, kmax],
            },
            "params": self.params.to_dict(),
        }
