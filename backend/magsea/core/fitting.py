"""Polynomial fits of torque versus deflection, and the stiffness they imply.

Simulation and control use a polynomial ``tau = p(delta)`` (Okken (2021), §II-D);
it must match the torque, and its derivative must match the stiffness. Because the
torque is odd, an odd-only polynomial is the default; a full polynomial is available
(Okken (2021) fits a full degree-11 polynomial with MATLAB ``polyfit``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magsea.errors import InputError, input_error

MAX_DEGREE = 25


@dataclass(frozen=True)
class PolynomialFit:
    """A least-squares polynomial of torque versus deflection.

    Attributes
    ----------
    coefficients : ndarray, shape (degree + 1,)
        Highest degree first (``numpy.polyval`` order), torque in Nm, deflection in rad.
    degree : int
    odd : bool
        True when only odd powers were fitted (even coefficients are exactly 0).
    torque_rmse_nm, torque_max_error_nm : float
        Fit error of the torque at the fitted points.
    stiffness_rmse_nm_per_rad, stiffness_max_error_nm_per_rad : float or None
        Error of the fit's derivative against the given stiffness (None if none given).
    """

    coefficients: NDArray[np.float64]
    degree: int
    odd: bool
    torque_rmse_nm: float
    torque_max_error_nm: float
    stiffness_rmse_nm_per_rad: float | None
    stiffness_max_error_nm_per_rad: float | None

    def torque(self, deflection_rad: ArrayLike) -> NDArray[np.float64]:
        """Fitted torque, Nm, at deflections in rad."""
        return np.polyval(self.coefficients, np.asarray(deflection_rad, dtype=float))

    def stiffness(self, deflection_rad: ArrayLike) -> NDArray[np.float64]:
        """Derivative of the fit, Nm/rad, at deflections in rad."""
        return np.polyval(np.polyder(self.coefficients), np.asarray(deflection_rad, dtype=float))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        out = dataclasses.asdict(self)
        out["coefficients"] = self.coefficients.tolist()
        return out


def fit_polynomial(
    deflection_rad: ArrayLike,
    torque_nm: ArrayLike,
    stiffness_nm_per_rad: ArrayLike | None = None,
    *,
    degree: int = 11,
    odd: bool = True,
) -> PolynomialFit:
    """Least-squares polynomial of torque versus deflection.

    Parameters
    ----------
    deflection_rad : array-like, shape (n,)
        Deflection in rad.
    torque_nm : array-like, shape (n,)
        Torque in Nm.
    stiffness_nm_per_rad : array-like, shape (n,), optional
        Stiffness in Nm/rad to compare the fit's derivative against.
    degree : int, optional
        Polynomial degree, 1 .. 25 (odd when ``odd``).
    odd : bool, optional
        Fit odd powers only (``tau`` is odd).

    Returns
    -------
    PolynomialFit

    Examples
    --------
    >>> x = np.linspace(-0.2, 0.2, 41)
    >>> fit = fit_polynomial(x, 30 * x + 1000 * x**3, degree=3)
    >>> [round(float(c), 6) for c in fit.coefficients]
    [1000.0, 0.0, 30.0, 0.0]
    """
    x = np.asarray(deflection_rad, dtype=float)
    y = np.asarray(torque_nm, dtype=float)
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer):
        raise input_error("fit_degree", "be an integer", degree)
    if not 1 <= degree <= MAX_DEGREE:
        raise input_error("fit_degree", f"lie in [1, {MAX_DEGREE}]", degree)
    if odd and degree % 2 == 0:
        raise input_error("fit_degree", "be odd for an odd-only fit", degree)
    if x.shape != y.shape or x.ndim != 1:
        msg = (
            "Input deflection_rad and torque_nm must be 1-D and of equal length; "
            f"instead received shapes {x.shape} and {y.shape}."
        )
        raise InputError(msg, field="torque_nm")
    n_terms = (degree + 1) // 2 if odd else degree + 1
    if x.size < n_terms:
        raise input_error("points", f"be at least {n_terms} for degree {degree}", int(x.size))
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InputError("Input deflection_rad and torque_nm must be finite.", field="torque_nm")
    if odd:
        span = float(np.max(np.abs(x))) or 1.0
        powers = np.arange(1, degree + 1, 2)
        basis = (x[:, None] / span) ** powers[None, :]
        sol, *_ = np.linalg.lstsq(basis, y, rcond=None)
        coef = np.zeros(degree + 1)
        coef[degree - powers] = sol / span**powers
    else:
        coef = np.polyfit(x, y, degree)
    resid = np.polyval(coef, x) - y
    k_rmse = k_max = None
    if stiffness_nm_per_rad is not None:
        k = np.asarray(stiffness_nm_per_rad, dtype=float)
        if k.shape != x.shape:
            raise InputError("Input stiffness_nm_per_rad must match deflection_rad in length.")
        kres = np.polyval(np.polyder(coef), x) - k
        k_rmse = float(np.sqrt(np.mean(kres**2)))
        k_max = float(np.max(np.abs(kres)))
    return PolynomialFit(
        coefficients=coef,
        degree=int(degree),
        odd=bool(odd),
        torque_rmse_nm=float(np.sqrt(np.mean(resid**2))),
        torque_max_error_nm=float(np.max(np.abs(resid))),
        stiffness_rmse_nm_per_rad=k_rmse,
        stiffness_max_error_nm_per_rad=k_max,
    )
