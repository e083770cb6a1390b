"""The actuator plant: parameters, the linear and the non-linear plant.

The actuator is a current-driven motor (torque constant ``g``) with inertia ``Im`` and
damping ``Rm``, a gearbox of ratio ``n`` (output angle = ``n`` x motor angle) and a
series spring with damping ``Rd`` at the output (Okken (2021), §II-D, Table III).

* The **linear plant** at stiffness ``k`` has the states ``x = [tau, dtau/dt]``::

      A = [[0, 1], [-n^2 k / Im, -(Rm + n^2 Rd) / Im]],  B = [[0], [g n k / Im]],  C = [1, 0]

* The **non-linear plant** integrates the motor angle ``phi``; the spring deflection is
  ``delta = n phi - q`` with the load angle ``q`` (0 for a fixed load, imposed for the
  transparency test) and the spring torque ``tau(delta)`` comes from a
  :class:`~magsea.core.springs.Spring`::

      Im phi'' = g u - n tau(delta) - Rm phi' - n Rd (n phi' - q')
      dtau/dt  = k(delta) (n phi' - q')
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magsea.core.drivetrain import Drivetrain, MechanicalStop, check_assumptions
from magsea.core.springs import Spring, check_stiffness, linear_spring
from magsea.errors import ControlError, input_error

if TYPE_CHECKING:
    import control

__all__ = ["PARAM_RANGES", "ActuatorParams", "Plant", "electrical", "linear_plant", "parse_plant"]


# Physical ranges of the actuator parameters, wide enough for any motor, gearbox and
# element from a hobby servo to an industrial joint (Okken (2021)'s Table III lies well
# inside), narrow enough that the LQR and the simulator stay well conditioned (a
# subnormal torque constant, say, makes the Riccati solution overflow).
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "torque_constant_nm_per_a": (1e-5, 1e2),
    "motor_damping_nms_per_rad": (0.0, 1e3),  # 0: undamped (the loop supplies it)
    "output_damping_nms_per_rad": (0.0, 1e3),
    "motor_inertia_kg_m2": (1e-12, 1e2),
    "gear_ratio": (1e-5, 1e2),
    "winding_resistance_ohm": (1e-5, 1e4),
    "hub_inertia_motor_side_kg_m2": (0.0, 1e2),
    "hub_inertia_output_side_kg_m2": (0.0, 1e2),
}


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
        Winding resistance ``Rel`` in Ohm (losses, voltage and, with the hardware
        assumptions, the supply-voltage limit).
    hub_inertia_motor_side_kg_m2 : float
        Inertia of the element hub on the gearbox output (magnets and printed hub, about
        the axis) in kg m^2; the plant adds ``n^2`` times it to ``Im``
        (:attr:`motor_side_inertia_kg_m2`). 0 in Table III (Okken (2021) leaves it out).
    hub_inertia_output_side_kg_m2 : float
        Inertia of the hub on the load side in kg m^2 (part of the load; reported).

    Examples
    --------
    >>> p = ActuatorParams()
    >>> round(p.gear_ratio, 6), p.torque_constant_nm_per_a
    (0.071111, 0.0525)
    >>> ActuatorParams(hub_inertia_motor_side_kg_m2=4e-4).motor_side_inertia_kg_m2 > 2e-6
    True
    """

    torque_constant_nm_per_a: float = 5.25e-2
    motor_damping_nms_per_rad: float = 1.5e-4
    output_damping_nms_per_rad: float = 1.5e-4
    motor_inertia_kg_m2: float = 4.45e-7
    gear_ratio: float = 16.0 / 225.0
    winding_resistance_ohm: float = 3.44
    hub_inertia_motor_side_kg_m2: float = 0.0
    hub_inertia_output_side_kg_m2: float = 0.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise input_error(name, "be a number", value, cls=ControlError) from None
            low, high = PARAM_RANGES[name]
            if low == 0.0:  # hub inertias and dampings may be zero
                if not math.isfinite(number) or not 0.0 <= number <= high:
                    raise input_error(
                        name, f"be a finite number in 0..{high:g}", value, cls=ControlError
                    )
            elif not math.isfinite(number) or number <= 0.0:
                raise input_error(name, "be a finite number larger than 0", value, cls=ControlError)
            elif not low <= number <= high:
                raise input_error(name, f"lie in {low:g}..{high:g}", value, cls=ControlError)
            object.__setattr__(self, name, number)

    @property
    def motor_side_inertia_kg_m2(self) -> float:
        """``Im + n^2 J_hub``: the inertia the motor accelerates, at the motor, in kg m^2."""
        n = self.gear_ratio
        return self.motor_inertia_kg_m2 + n * n * self.hub_inertia_motor_side_kg_m2

    def to_dict(self) -> dict[str, float]:
        """Return the parameters as a JSON-safe dict (with the motor-side inertia)."""
        return {**asdict(self), "motor_side_inertia_kg_m2": self.motor_side_inertia_kg_m2}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> ActuatorParams:
        """Build parameters from a dict; missing keys take the defaults, unknown keys fail."""
        data = dict(data or {})
        data.pop("motor_side_inertia_kg_m2", None)  # derived, as to_dict reports it
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise input_error(
                unknown[0], f"be one of {sorted(known)}", data[unknown[0]], cls=ControlError
            )
        return cls(**data)

    def as_array(self) -> NDArray[np.float64]:
        """Return ``[g, n, Rm, Rd, Im + n^2 J_hub, Rel]``."""
        return np.array(
            [
                self.torque_constant_nm_per_a,
                self.gear_ratio,
                self.motor_damping_nms_per_rad,
                self.output_damping_nms_per_rad,
                self.motor_side_inertia_kg_m2,
                self.winding_resistance_ohm,
            ]
        )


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
    import control

    k = check_stiffness(k)
    p = params or ActuatorParams()
    g, n, rm, rd, im = (
        p.torque_constant_nm_per_a,
        p.gear_ratio,
        p.motor_damping_nms_per_rad,
        p.output_damping_nms_per_rad,
        p.motor_side_inertia_kg_m2,
    )
    a = np.array([[0.0, 1.0], [-(n * n) * k / im, -(rm + n * n * rd) / im]])
    b = np.array([[0.0], [g * n * k / im]])
    c = np.array([[1.0, 0.0]])
    return control.ss(a, b, c, np.zeros((1, 1)))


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
    >>> from magsea.core.springs import okken2021_polynomial_spring
    >>> Plant.linear(30.0).code, Plant.nonlinear(okken2021_polynomial_spring()).code
    ('linear:30', 'nonlinear')
    """

    kind: str
    spring: Spring
    params: ActuatorParams = field(default_factory=ActuatorParams)
    stiffness_nm_per_rad: float | None = None
    drivetrain: Drivetrain | None = None
    stop: MechanicalStop | None = None
    assumptions: str = "thesis"

    def __post_init__(self) -> None:
        if self.kind not in ("linear", "nonlinear"):
            raise input_error("plant", "be 'linear' or 'nonlinear'", self.kind, cls=ControlError)
        if self.kind == "linear":
            object.__setattr__(
                self, "stiffness_nm_per_rad", check_stiffness(self.stiffness_nm_per_rad)
            )
        check_assumptions(self.assumptions)

    @classmethod
    def linear(cls, k: float, params: ActuatorParams | None = None, **hardware: Any) -> Plant:
        """The linear plant at stiffness ``k`` (Nm/rad); ``hardware``: drivetrain, stop,
        assumptions."""
        k = check_stiffness(k)
        return cls("linear", linear_spring(k), params or ActuatorParams(), k, **hardware)

    @classmethod
    def nonlinear(
        cls, spring: Spring, params: ActuatorParams | None = None, **hardware: Any
    ) -> Plant:
        """The non-linear plant with the given spring; ``hardware``: drivetrain, stop,
        assumptions."""
        if not isinstance(spring, Spring):
            raise input_error("spring", "be a Spring", type(spring).__name__, cls=ControlError)
        return cls("nonlinear", spring, params or ActuatorParams(), None, **hardware)

    @property
    def ideal(self) -> bool:
        """No drivetrain limits and no stop (the thesis' plant)."""
        return self.drivetrain is None and self.stop is None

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
            p.motor_side_inertia_kg_m2,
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
            "assumptions": self.assumptions,
            "drivetrain": None if self.drivetrain is None else self.drivetrain.to_dict(),
            "stop": None if self.stop is None else self.stop.to_dict(),
        }


def parse_plant(
    text: str, spring: Spring | None = None, params: ActuatorParams | None = None
) -> Plant:
    """Parse ``nonlinear`` or ``linear:K``; ``nonlinear`` needs the spring.

    Examples
    --------
    >>> parse_plant("linear:300").stiffness_nm_per_rad
    300.0
    """
    head, _, tail = str(text).strip().lower().partition(":")
    if head == "linear":
        try:
            k = float(tail)
        except ValueError:
            k = None
        if k is not None:
            return Plant.linear(k, params)
    elif head in ("nonlinear", "non-linear") and not tail:
        if spring is None:
            raise input_error("spring", "be given for the non-linear plant", None, cls=ControlError)
        return Plant.nonlinear(spring, params)
    raise input_error("plant", "be nonlinear or linear:K (K in Nm/rad)", text, cls=ControlError)


# --------------------------------------------------------------------------- compiled loop
