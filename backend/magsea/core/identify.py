"""Identification of the actuator plant from a measured run (output locked).

Two least-squares problems, both on what the bench measures (motor and output
encoders, load cell, motor current):

**The spring** is a static map: the load cell's torque against the deflection
``delta = n phi - q`` the encoders give. It is fitted as a polynomial ``tau = c0 +
p(delta)`` (``c0``: the load cell's offset; ``p`` odd by default, as the element is
symmetric; :func:`fit_spring`). Its stiffness curve is ``p'(delta)``.

**The motor side** obeys (Okken (2021) §II-D, plus the hardware kernel's Coulomb
friction)::

    J phi'' + c phi' + F tanh(phi' / w_s) = g i(t - d) - n tau

with ``J`` the reflected inertia at the motor (motor, gearbox and the element's
motor-side hub), ``c = Rm + n^2 Rd`` the viscous damping (with the output locked the two
act on the same speed and cannot be told apart), ``F`` the Coulomb friction at the motor,
``d`` the delay from the current signal to the torque it makes, and the measured torque
``tau`` on the right (so the spring does not enter). The equation is fitted in the
frequency domain (:func:`fit_motor`): on the DFT bins inside the excited band the
derivatives are exact (``j omega``), and the finite record's edges add a term
``a0 + a1 j omega`` with real ``a0, a1`` (the transient term of Pintelon & Schoukens,
*System Identification: A Frequency Domain Approach*, §6.3), fitted along. ``d`` enters
as ``exp(-j omega d)``: a grid search on ``d`` with the linear parameters solved at each,
then :func:`scipy.optimize.least_squares` on all of them.

Uncertainties are the Jacobian covariance ``s^2 (J^T J)^-1`` at the optimum (``s^2`` the
residual variance). They are statistical only: a model that does not hold (a moving
output, backlash) biases the values beyond them, which the fit quality (``r2``) shows.

:meth:`Identification.plant_parameter_set` turns the result into the
:class:`~magsea.core.plant.ActuatorParams` fields that the Control and Simulation pages
use (``/api/plant-parameter-sets``), with what does not fit there (spring polynomial,
Coulomb friction, delay) alongside in the request forms of the Simulation API.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magsea.core.encoding import json_float, plain
from magsea.core.plant import ActuatorParams
from magsea.errors import InputError, input_error

__all__ = [
    "Estimate",
    "Identification",
    "MotorFit",
    "SpringFit",
    "fit_motor",
    "fit_spring",
    "identify",
]


@dataclass(frozen=True)
class Estimate:
    """A fitted value with its standard deviation (1 sigma) and unit."""

    value: float
    std: float
    unit: str

    @property
    def relative_std(self) -> float | None:
        """``std / |value|`` (None for a zero value)."""
        return None if self.value == 0 else abs(self.std / self.value)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "value": json_float(self.value),
            "std": json_float(self.std),
            "unit": self.unit,
            "relative_std": json_float(self.relative_std),
        }


def _covariance(jac: NDArray[np.float64], residual: NDArray[np.float64]) -> NDArray[np.float64]:
    """``s^2 (J^T J)^+`` with ``s^2 = |r|^2 / (m - p)``."""
    m, p = jac.shape
    dof = max(m - p, 1)
    s2 = float(residual @ residual) / dof
    return np.asarray(s2 * np.linalg.pinv(jac.T @ jac), dtype=float)


# ---------------------------------------------------------------------------- spring


@dataclass(frozen=True)
class SpringFit:
    """A polynomial spring fitted to (deflection, torque) samples.

    Attributes
    ----------
    coefficients : ndarray, shape (degree + 1,)
        ``p`` (without the offset), highest power first (``numpy.polyval`` order), Nm
        per rad^k.
    covariance : ndarray, shape (degree + 1, degree + 1)
        Their covariance.
    offset : Estimate
        The load cell's offset ``c0`` in Nm.
    deflection_range_rad : (float, float)
        The deflections the run covered (the fit holds there).
    rms_residual_nm, r2 : float
        Fit quality.
    odd : bool
        Only odd powers were fitted.
    """

    coefficients: NDArray[np.float64]
    covariance: NDArray[np.float64]
    offset: Estimate
    deflection_range_rad: tuple[float, float]
    rms_residual_nm: float
    r2: float
    odd: bool
    samples: int

    def torque_nm(self, deflection_rad: ArrayLike) -> NDArray[np.float64]:
        """Spring torque ``p(delta)`` in Nm (without the load cell's offset)."""
        d = np.asarray(deflection_rad, dtype=np.float64)
        return np.asarray(np.polyval(self.coefficients, d), dtype=np.float64)

    def stiffness_nm_per_rad(
        self, deflection_rad: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Stiffness ``p'(delta)`` in Nm/rad and its standard deviation.

        Parameters
        ----------
        deflection_rad : array-like, shape (m,)
            Deflections in rad.

        Returns
        -------
        (ndarray, ndarray)
            Stiffness and its 1-sigma uncertainty, shape (m,).
        """
        d = np.atleast_1d(np.asarray(deflection_rad, dtype=float))
        deg = self.coefficients.size - 1
        powers = np.arange(deg, -1, -1)
        # d/d(delta) of sum c_k delta^k = sum k c_k delta^(k-1): linear in the coefficients
        grad = np.where(powers > 0, powers * d[:, None] ** np.maximum(powers - 1, 0), 0.0)
        k = grad @ self.coefficients
        var = np.einsum("ij,jk,ik->i", grad, self.covariance, grad)
        return np.asarray(k, dtype=float), np.sqrt(np.maximum(var, 0.0))

    def spring_request(self) -> dict[str, Any]:
        """The Simulation API's polynomial ``spring`` (range made symmetric about 0)."""
        lo, hi = self.deflection_range_rad
        span = max(abs(lo), abs(hi))
        return {
            "source": "polynomial",
            "coefficients": [float(c) for c in self.coefficients],
            "deflection_range_rad": [-span, span],
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (with the stiffness over the measured range)."""
        lo, hi = self.deflection_range_rad
        grid = np.linspace(lo, hi, 41)
        k, k_std = self.stiffness_nm_per_rad(grid)
        return plain(
            {
                "coefficients": self.coefficients,
                "coefficient_std": np.sqrt(np.diag(self.covariance)),
                "offset_nm": self.offset.to_dict(),
                "deflection_range_rad": [lo, hi],
                "rms_residual_nm": self.rms_residual_nm,
                "r2": self.r2,
                "odd": self.odd,
                "samples": self.samples,
                "curve": {
                    "deflection_rad": grid,
                    "torque_nm": self.torque_nm(grid),
                    "stiffness_nm_per_rad": k,
                    "stiffness_std_nm_per_rad": k_std,
                },
                "spring": self.spring_request(),
            }
        )


def fit_spring(
    deflection_rad: ArrayLike, torque_nm: ArrayLike, *, degree: int = 5, odd: bool = True
) -> SpringFit:
    """Fit ``tau = c0 + p(delta)`` by linear least squares.

    Parameters
    ----------
    deflection_rad : array-like, shape (n,)
        Deflection from the encoders, ``n phi - q``, in rad.
    torque_nm : array-like, shape (n,)
        Load-cell torque in Nm.
    degree : int
        Degree of ``p``, in [1, 9].
    odd : bool
        Fit only the odd powers of ``p`` (a symmetric spring: ``p(-d) = -p(d)``).

    Returns
    -------
    SpringFit

    Examples
    --------
    >>> d = np.linspace(-0.1, 0.1, 201)
    >>> fit = fit_spring(d, 0.2 + 30 * d + 500 * d**3, degree=3)
    >>> np.round(fit.coefficients, 6).tolist(), round(fit.offset.value, 6)
    ([500.0, 0.0, 30.0, 0.0], 0.2)
    """
    d = np.asarray(deflection_rad, dtype=float)
    y = np.asarray(torque_nm, dtype=float)
    if d.ndim != 1 or d.shape != y.shape:
        raise input_error("torque_nm", f"match deflection_rad ({d.shape})", y.shape)
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(y))):
        raise input_error("deflection_rad", "be finite", "NaN or infinite samples")
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or not 1 <= degree <= 9:
        raise input_error("spring_degree", "be a whole number in [1, 9]", degree)
    powers = [k for k in range(1, degree + 1) if not odd or k % 2 == 1]
    if d.size < 3 * (len(powers) + 1):
        raise input_error(
            "deflection_rad", f"hold at least {3 * (len(powers) + 1)} samples", d.size
        )
    scale = float(np.max(np.abs(d)))
    if scale <= 0 or float(np.ptp(d)) <= 1e-9:
        raise input_error(
            "deflection_rad", "vary over the run (the spring cannot be fitted)", float(np.ptp(d))
        )
    x = d / scale
    a = np.column_stack([np.ones_like(x)] + [x**k for k in powers])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = a @ coef - y
    cov_scaled = _covariance(a, resid)
    # back to physical units: c_k = b_k / scale^k
    conv = np.array([1.0] + [scale**-k for k in powers])
    cov = cov_scaled * np.outer(conv, conv)
    full = np.zeros(degree + 1)
    full_cov = np.zeros((degree + 1, degree + 1))
    idx = [degree - k for k in powers]  # positions in highest-first order
    full[idx] = coef[1:] * conv[1:]
    full_cov[np.ix_(idx, idx)] = cov[1:, 1:]
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 0.0
    return SpringFit(
        full,
        full_cov,
        Estimate(float(coef[0]), float(math.sqrt(max(cov[0, 0], 0.0))), "Nm"),
        (float(d.min()), float(d.max())),
        float(np.sqrt(np.mean(resid**2))),
        r2,
        bool(odd),
        int(d.size),
    )


# ----------------------------------------------------------------------------- motor


@dataclass(frozen=True)
class MotorFit:
    """The motor side's fit: inertia, damping, Coulomb friction, delay."""

    inertia: Estimate  # kg m^2, at the motor
    viscous: Estimate  # Nms/rad, at the motor
    coulomb: Estimate  # Nm, at the motor
    delay: Estimate  # s
    band_hz: tuple[float, float]
    bins: int
    r2: float
    friction_speed_rad_per_s: float
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return plain(
            {
                "inertia_kg_m2": self.inertia.to_dict(),
                "viscous_damping_nms_per_rad": self.viscous.to_dict(),
                "coulomb_friction_nm": self.coulomb.to_dict(),
                "delay_s": self.delay.to_dict(),
                "band_hz": list(self.band_hz),
                "bins": self.bins,
                "r2": self.r2,
                "friction_speed_rad_per_s": self.friction_speed_rad_per_s,
                "notes": list(self.notes),
            }
        )


def _motor_problem(
    motor_angle: NDArray[np.float64],
    torque: NDArray[np.float64],
    current: NDArray[np.float64],
    fs: float,
    n: float,
    g: float,
    band: tuple[float, float],
    w_s: float,
    hold: bool,
) -> tuple[Any, ...]:
    """DFT bins in the band and the complex regressors of the motor equation."""
    size = motor_angle.size
    f = np.fft.rfftfreq(size, 1.0 / fs)
    sel = (f >= band[0]) & (f <= band[1]) & (f > 0)
    w = 2.0 * np.pi * f[sel]
    # The ramp from the first to the last sample taken off makes the angle periodic over
    # the record: its DFT then differentiates by j omega with one transient constant
    # left (the ramp's slope only shifts the speed by a constant: the DC bin, unused).
    ramp = motor_angle[0] + (motor_angle[-1] - motor_angle[0]) * np.arange(size) / (size - 1)
    phi = np.fft.rfft(motor_angle - ramp)[sel]
    speed = np.gradient(motor_angle, 1.0 / fs)
    fric = np.fft.rfft(np.tanh(speed / w_s))[sel]
    cur = np.fft.rfft(current)[sel]
    if hold:  # each sample held for one period: the current is the staircase of them
        cur = cur * (1.0 - np.exp(-1j * w / fs)) / (1j * w / fs)
    tau = np.fft.rfft(torque)[sel]
    jw = 1j * w
    return w, jw * jw * phi, jw * phi, fric, g * cur, n * tau


def fit_motor(
    motor_angle_rad: ArrayLike,
    torque_nm: ArrayLike,
    current_a: ArrayLike,
    sample_rate_hz: float,
    *,
    gear_ratio: float,
    torque_constant_nm_per_a: float,
    band_hz: tuple[float, float],
    max_delay_s: float | None = None,
    friction_speed_rad_per_s: float | None = None,
    coulomb: bool = True,
    current_hold: bool = True,
) -> MotorFit:
    """Fit ``J phi'' + c phi' + F tanh(phi'/w_s) = g i(t - d) - n tau`` on DFT bins.

    Parameters
    ----------
    motor_angle_rad : array-like, shape (n,)
        Motor angle ``phi`` in rad (encoder), uniformly sampled.
    torque_nm : array-like, shape (n,)
        Load-cell torque in Nm.
    current_a : array-like, shape (n,)
        Motor current in A (measured, or commanded: ``d`` then includes the driver's
        and the controller's delay).
    sample_rate_hz : float
        Sample rate in Hz.
    gear_ratio, torque_constant_nm_per_a : float
        ``n`` and ``g`` (not identified: they scale the others).
    band_hz : (float, float)
        Bins used (the excited band, below Nyquist).
    max_delay_s : float, optional
        Largest delay searched (default 5 samples).
    friction_speed_rad_per_s : float, optional
        ``w_s`` of the friction's sign (default the simulator's, 1e-3 / n rad/s).
    coulomb : bool
        Fit the Coulomb friction (else ``F = 0``).
    current_hold : bool
        Each current sample holds until the next (a controller running at the frame
        rate): the current's spectrum is that of the staircase, ``I(w) (1 - e^(-jwT)) /
        (jwT)``. Off: the samples are of a smooth current (band-limited below Nyquist).

    Returns
    -------
    MotorFit
    """
    from scipy.optimize import least_squares

    phi = np.asarray(motor_angle_rad, dtype=float)
    tau = np.asarray(torque_nm, dtype=float)
    cur = np.asarray(current_a, dtype=float)
    if not (phi.ndim == 1 and phi.shape == tau.shape == cur.shape):
        raise input_error("current_a", f"match motor_angle_rad ({phi.shape})", cur.shape)
    if not all(np.all(np.isfinite(a)) for a in (phi, tau, cur)):
        raise input_error("motor_angle_rad", "be finite", "NaN or infinite samples")
    fs = float(sample_rate_hz)
    n, g = float(gear_ratio), float(torque_constant_nm_per_a)
    w_s = 1e-3 / n if friction_speed_rad_per_s is None else float(friction_speed_rad_per_s)
    d_max = 5.0 / fs if max_delay_s is None else float(max_delay_s)
    lo = max(float(band_hz[0]), 2.0 * fs / phi.size)
    hi = min(float(band_hz[1]), 0.45 * fs)
    if not lo < hi:
        raise input_error(
            "band_hz", f"hold bins between {2.0 * fs / phi.size:g} and {0.45 * fs:g} Hz", band_hz
        )
    w, a_j, a_c, a_f, b_i, b_t = _motor_problem(
        phi, tau, cur, fs, n, g, (lo, hi), w_s, current_hold
    )
    if w.size < 8:
        raise InputError(
            "The run holds fewer than 8 frequency bins in the excited band; make it longer.",
            field="duration_s",
            value=phi.size / fs,
        )
    jw = 1j * w
    ones = np.ones_like(w) + 0j
    cols = [a_j, a_c] + ([a_f] if coulomb else []) + [ones, jw]

    def linear(d: float) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
        a = np.column_stack(cols)
        b = b_i * np.exp(-jw * d) - b_t
        ar = np.vstack([a.real, a.imag])
        br = np.concatenate([b.real, b.imag])
        sol, *_ = np.linalg.lstsq(ar, br, rcond=None)
        return sol, a @ sol - b

    grid = np.linspace(0.0, d_max, 51)
    costs = [float(np.sum(np.abs(linear(d)[1]) ** 2)) for d in grid]
    d0 = float(grid[int(np.argmin(costs))])
    sol0, _ = linear(d0)
    a_mat = np.column_stack(cols)

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        r = a_mat @ x[:-1] - (b_i * np.exp(-jw * x[-1]) - b_t)
        return np.concatenate([r.real, r.imag])

    x0 = np.concatenate([sol0, [d0]])
    scale = np.abs(x0) + 1e-12
    scale[-1] = max(d0, 1.0 / fs)
    res = least_squares(residual, x0, x_scale=scale, method="lm")
    cov = _covariance(res.jac, res.fun)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    x = res.x
    b_all = b_i * np.exp(-jw * x[-1]) - b_t
    ss = float(np.sum(np.abs(b_all) ** 2))
    r2 = 1.0 - float(res.fun @ res.fun) / ss if ss > 0 else 0.0
    notes: list[str] = []
    if x[-1] < 0:
        notes.append("the fitted delay is negative: the current leads the signal it causes")
    if not 0 < x[-1] < d_max and x[-1] > 0:
        notes.append(f"the fitted delay is beyond the search range ({d_max:g} s)")
    f_val, f_std = (float(x[2]), float(std[2])) if coulomb else (0.0, 0.0)
    return MotorFit(
        Estimate(float(x[0]), float(std[0]), "kg m^2"),
        Estimate(float(x[1]), float(std[1]), "Nms/rad"),
        Estimate(f_val, f_std, "Nm"),
        Estimate(float(x[-1]), float(std[-1]), "s"),
        (float(w[0] / (2 * np.pi)), float(w[-1] / (2 * np.pi))),
        int(w.size),
        r2,
        w_s,
        tuple(notes),
    )


# ------------------------------------------------------------------------ the whole


@dataclass(frozen=True)
class Identification:
    """Plant parameters identified from one run, with their uncertainties."""

    motor: MotorFit
    spring: SpringFit
    gear_ratio: float
    torque_constant_nm_per_a: float
    sample_rate_hz: float
    current_signal: str
    notes: tuple[str, ...] = field(default=())

    @property
    def output_side_inertia_kg_m2(self) -> Estimate:
        """``J / n^2``: the reflected inertia seen at the output."""
        n2 = self.gear_ratio**2
        return Estimate(self.motor.inertia.value / n2, self.motor.inertia.std / n2, "kg m^2")

    def plant_parameter_set(
        self,
        base: ActuatorParams | None = None,
        *,
        hub_inertia_motor_side_kg_m2: float | None = None,
    ) -> dict[str, Any]:
        """The identified plant in the forms of the Control and Simulation pages.

        Parameters
        ----------
        base : ActuatorParams, optional
            What is not identified (``g``, ``n``, ``R``, the output damping ``Rd``).
        hub_inertia_motor_side_kg_m2 : float, optional
            The hub inertia the simulation adds under the ``hardware`` assumptions
            (``n^2`` times it is taken off ``J`` so the simulated total is ``J``);
            default: ``base``'s.

        Returns
        -------
        dict
            ``params`` (:class:`~magsea.core.plant.ActuatorParams` fields, the body of
            ``POST /api/plant-parameter-sets``), ``spring`` and ``drivetrain`` (the
            Simulation API's request fields), ``delay_s`` and ``notes`` (what was done).
        """
        p = base or ActuatorParams(
            torque_constant_nm_per_a=self.torque_constant_nm_per_a, gear_ratio=self.gear_ratio
        )
        n = p.gear_ratio
        hub = (
            p.hub_inertia_motor_side_kg_m2
            if hub_inertia_motor_side_kg_m2 is None
            else float(hub_inertia_motor_side_kg_m2)
        )
        notes: list[str] = []
        j_motor = self.motor.inertia.value - n * n * hub
        if j_motor <= 0:
            notes.append(
                f"the identified inertia {self.motor.inertia.value:.4g} kg m^2 is below the "
                f"hub's reflected {n * n * hub:.4g}; motor_inertia_kg_m2 holds the total"
            )
            j_motor = self.motor.inertia.value
        rd = p.output_damping_nms_per_rad
        rm = self.motor.viscous.value - n * n * rd
        if rm <= 0:
            notes.append(
                "the identified damping is at most n^2 Rd: Rm is set to 1 % of it, Rd kept"
            )
            rm = max(0.01 * abs(self.motor.viscous.value), 1e-12)
        notes.append(
            "with the output locked Rm and Rd act on one speed: Rd is kept at "
            f"{rd:g} Nms/rad and Rm = c - n^2 Rd"
        )
        if hub > 0:
            notes.append(
                f"motor_inertia_kg_m2 = J - n^2 J_hub ({hub:.4g} kg m^2, the hardware "
                "assumptions' hub), so a simulation adding the hub has the identified J"
            )
        params = {
            "torque_constant_nm_per_a": p.torque_constant_nm_per_a,
            "motor_damping_nms_per_rad": float(rm),
            "output_damping_nms_per_rad": float(rd),
            "motor_inertia_kg_m2": float(j_motor),
            "gear_ratio": n,
            "winding_resistance_ohm": p.winding_resistance_ohm,
        }
        return {
            "params": params,
            "spring": self.spring.spring_request(),
            "drivetrain": {"coulomb_friction_nm": max(0.0, float(self.motor.coulomb.value))},
            "delay_s": float(self.motor.delay.value),
            "notes": notes,
        }

    def summary(self) -> str:
        """The identification in words (for a saved set's notes)."""
        m = self.motor
        lo, hi = self.spring.deflection_range_rad
        k, k_std = self.spring.stiffness_nm_per_rad([0.5 * (lo + hi)])
        return (
            f"Identified from a run at {self.sample_rate_hz:g} Hz ({self.current_signal} "
            f"current): J = {m.inertia.value:.4g} +- {m.inertia.std:.2g} kg m^2 at the motor, "
            f"c = {m.viscous.value:.3g} +- {m.viscous.std:.2g} Nms/rad, Coulomb "
            f"{m.coulomb.value:.3g} +- {m.coulomb.std:.2g} Nm, delay "
            f"{m.delay.value * 1e3:.3g} +- {m.delay.std * 1e3:.2g} ms; spring stiffness "
            f"{float(k[0]):.4g} +- {float(k_std[0]):.2g} Nm/rad at {0.5 * (lo + hi):.4g} rad "
            f"(fit over {lo:.4g}..{hi:.4g} rad); uncertainties 1 sigma."
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return plain(
            {
                "motor": self.motor.to_dict(),
                "spring": self.spring.to_dict(),
                "output_side_inertia_kg_m2": self.output_side_inertia_kg_m2.to_dict(),
                "gear_ratio": self.gear_ratio,
                "torque_constant_nm_per_a": self.torque_constant_nm_per_a,
                "sample_rate_hz": self.sample_rate_hz,
                "current_signal": self.current_signal,
                "summary": self.summary(),
                "method": (
                    "spring: linear least squares of load-cell torque on encoder deflection; "
                    "motor: J phi'' + c phi' + F tanh(phi'/w_s) = g i(t-d) - n tau on the DFT "
                    "bins of the excited band with transient terms, scipy least_squares; "
                    "1-sigma Jacobian covariance"
                ),
                "uncertainty": (
                    "statistical only (the residuals' scatter through the Jacobian): biases "
                    "from encoder quantisation in the regressors, a moving output or "
                    "unmodelled dynamics are not in it and can be larger (about 1 % of J "
                    "on the emulator's 4096-count motor encoder)"
                ),
                "notes": list(self.notes),
            }
        )


def identify(
    motor_angle_rad: ArrayLike,
    output_angle_rad: ArrayLike,
    torque_nm: ArrayLike,
    current_a: ArrayLike,
    sample_rate_hz: float,
    *,
    band_hz: tuple[float, float],
    params: ActuatorParams | None = None,
    spring_degree: int = 5,
    odd_spring: bool = True,
    current_signal: str = "measured",
    max_delay_s: float | None = None,
    coulomb: bool = True,
    current_hold: bool = True,
) -> Identification:
    """Identify the plant from a run with the output locked.

    Parameters
    ----------
    motor_angle_rad, output_angle_rad : array-like, shape (n,)
        Motor angle ``phi`` and output (load) angle ``q`` in rad, uniformly sampled.
    torque_nm : array-like, shape (n,)
        Load-cell torque in Nm.
    current_a : array-like, shape (n,)
        Motor current in A.
    sample_rate_hz : float
        Sample rate in Hz.
    band_hz : (float, float)
        The excited band (:attr:`~magsea.core.excitation.Excitation.band_hz`).
    params : ActuatorParams, optional
        The known ``g`` and ``n`` (default Okken (2021) Table III).
    spring_degree : int
        Degree of the spring polynomial.
    odd_spring : bool
        Fit only its odd powers.
    current_signal : str
        Which current it is (``measured`` or ``commanded``), for the result.
    max_delay_s : float, optional
        Largest delay searched.
    coulomb : bool
        Fit the Coulomb friction.
    current_hold : bool
        The current is held between samples (:func:`fit_motor`).

    Returns
    -------
    Identification
    """
    p = params or ActuatorParams()
    phi = np.asarray(motor_angle_rad, dtype=float)
    q = np.asarray(output_angle_rad, dtype=float)
    if q.shape != phi.shape:
        raise input_error("output_angle_rad", f"match motor_angle_rad ({phi.shape})", q.shape)
    notes: list[str] = []
    if float(np.ptp(q)) > 0.05 * float(np.ptp(p.gear_ratio * phi)):
        notes.append(
            "the output moved by more than 5 % of the deflection: the locked-output model "
            "(phi' drives all the damping) is only approximate"
        )
    spring = fit_spring(p.gear_ratio * phi - q, torque_nm, degree=spring_degree, odd=odd_spring)
    motor = fit_motor(
        phi, torque_nm, current_a, sample_rate_hz,
        gear_ratio=p.gear_ratio, torque_constant_nm_per_a=p.torque_constant_nm_per_a,
        band_hz=band_hz, max_delay_s=max_delay_s, coulomb=coulomb, current_hold=current_hold,
    )  # fmt: skip
    notes.extend(motor.notes)
    return Identification(
        motor, spring, p.gear_ratio, p.torque_constant_nm_per_a, float(sample_rate_hz),
        current_signal, tuple(notes),
    )  # fmt: skip
