"""The discrete controller as exported: one control step, in plain Python.

:func:`export_controller` turns a :class:`~magsea.core.control.Controller` on a plant
into an :class:`ExportedController`: everything a board needs to run the controller
the simulator runs, and nothing of the plant. That is

* the sample rate and the computation delay (samples between computing a current and
  applying it);
* the gains over a stiffness grid, rows ``[N1, N2, N_FF, M_1..M_delay]`` interpolated
  linearly (held at the nearest edge outside the grid), or for the ideal-plant loop
  with the fraction schedule the fit ``N2 = (a k + b) / (k + c)`` of Okken (2021)
  Eq 15 with a constant N1 (the grid's table is exported alongside);
* the stiffness model the schedule infers the stiffness from: the deflection-to-
  stiffness map of the model spring, a piecewise polynomial (constant beyond its
  ends, where the spring continues linearly);
* the torque-rate estimator (the measured rate, or a filtered difference of the
  deflection times the model stiffness), the encoder's deflection quantum and the
  current limits (peak; the continuous limit while the winding is at its maximum
  temperature).

:class:`ControllerStep` runs it one sample at a time with the arithmetic of the
compiled loop (:mod:`magsea.core.simulate.hardware_kernel`, and for an ideal plant
:mod:`magsea.core.simulate.kernel`): fed the simulator's sampled inputs it returns the
simulator's commands to about 1e-15. :meth:`ExportedController.to_dict` is the JSON
form the firmware export (:mod:`magsea.export.firmware`) and other tools read.

The load-cell noise of a simulation is part of the sensor, not of the controller: the
step takes the torque as measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magsea.core.control import Controller
from magsea.core.plant import ActuatorParams, Plant
from magsea.core.springs import Spring
from magsea.errors import ControlError, DataError, input_error

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "ControllerStep",
    "ExportedController",
    "FractionGains",
    "SampledInputs",
    "StepRun",
    "StiffnessModel",
    "export_controller",
    "sampled_inputs",
]

#: Name and version of the JSON format of :meth:`ExportedController.to_dict`.
FORMAT = "magsea-controller"
FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class StiffnessModel:
    """The deflection-to-stiffness map of a spring, a piecewise polynomial.

    Parameters
    ----------
    breakpoints_rad : ndarray, shape (m + 1,)
        Interval edges, deflection in rad, strictly increasing.
    coefficients : ndarray, shape (m, order)
        Per interval, the stiffness in Nm/rad as a polynomial in ``delta - x_i``,
        highest power first.
    inverse_spacing_per_rad : float
        ``1 / spacing`` when the breakpoints are equally spaced (the interval is then
        found by one multiplication), else 0 (binary search).
    label : str
        The spring it came from.

    Beyond its ends the stiffness is the end value (the spring continues linearly).

    Examples
    --------
    >>> from magsea.core.springs import polynomial_spring
    >>> s = polynomial_spring([100.0, 0.0, 30.0, 0.0], deflection_range_rad=(-0.2, 0.2))
    >>> m = StiffnessModel.from_spring(s)
    >>> round(m(0.1), 12), round(m(0.5), 12)  # 300 d^2 + 30, held beyond 0.2 rad
    (33.0, 42.0)
    """

    breakpoints_rad: NDArray[np.float64]
    coefficients: NDArray[np.float64]
    inverse_spacing_per_rad: float = 0.0
    label: str = ""

    def __post_init__(self) -> None:
        x = np.ascontiguousarray(self.breakpoints_rad, dtype=float)
        c = np.ascontiguousarray(self.coefficients, dtype=float)
        if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
            raise input_error(
                "stiffness_model.breakpoints_rad",
                "be at least 2 finite, strictly increasing deflections",
                x.tolist()[:5],
                cls=DataError,
            )
        if c.ndim != 2 or c.shape[0] != x.size - 1 or c.shape[1] < 1 or not np.all(np.isfinite(c)):
            raise input_error(
                "stiffness_model.coefficients",
                f"be finite with shape ({x.size - 1}, order)",
                list(c.shape),
                cls=DataError,
            )
        inv = float(self.inverse_spacing_per_rad)
        if not math.isfinite(inv) or inv < 0.0:
            raise input_error(
                "stiffness_model.inverse_spacing_per_rad", "be finite and >= 0", inv, cls=DataError
            )
        object.__setattr__(self, "breakpoints_rad", x)
        object.__setattr__(self, "coefficients", c)
        object.__setattr__(self, "inverse_spacing_per_rad", inv)

    @classmethod
    def from_spring(cls, spring: Spring) -> StiffnessModel:
        """The derivative of a :class:`~magsea.core.springs.Spring`'s pieces."""
        from magsea.core.simulate.setup import spring_record

        rec = spring_record(spring)
        c = rec.coefficients  # (m, order + 1), highest power first
        order = c.shape[1] - 1
        if order == 0:
            deriv = np.zeros((c.shape[0], 1))
        else:
            powers = np.arange(order, 0, -1, dtype=float)
            deriv = c[:, :order] * powers
        return cls(rec.breakpoints, deriv, rec.inv_h, spring.label)

    def __call__(self, deflection_rad: float) -> float:
        """Stiffness in Nm/rad at a deflection in rad (the compiled loop's lookup)."""
        bp = self.breakpoints_rad
        m = bp.size - 1
        x = float(deflection_rad)
        if x <= bp[0]:
            i, dx = 0, 0.0
        elif x >= bp[m]:
            i = m - 1
            dx = float(bp[m] - bp[m - 1])
        else:
            if self.inverse_spacing_per_rad > 0.0:
                i = min(int((x - bp[0]) * self.inverse_spacing_per_rad), m - 1)
            else:
                lo, hi = 0, m
                while hi - lo > 1:
                    mid = (lo + hi) >> 1
                    if bp[mid] <= x:
                        lo = mid
                    else:
                        hi = mid
                i = lo
            dx = x - float(bp[i])
        row = self.coefficients[i]
        k = float(row[0])
        for cj in row[1:]:
            k = k * dx + float(cj)
        return k

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "label": self.label,
            "breakpoints_rad": self.breakpoints_rad.tolist(),
            "coefficients": self.coefficients.tolist(),
            "inverse_spacing_per_rad": self.inverse_spacing_per_rad,
            "beyond_ends": "the end stiffness is held",
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StiffnessModel:
        """Rebuild from :meth:`to_dict` output."""
        d = _mapping(data, "stiffness_model")
        return cls(
            _array(d, "breakpoints_rad", "stiffness_model"),
            _array(d, "coefficients", "stiffness_model"),
            _number(d, "inverse_spacing_per_rad", "stiffness_model"),
            str(d.get("label", "")),
        )


@dataclass(frozen=True)
class FractionGains:
    """The fraction schedule of the ideal-plant loop: constant N1, ``N2 = (a k + b) / (k + c)``.

    The stiffness is held in ``k_min..k_max`` first; ``N_FF = N1 + n / g``.
    """

    a: float
    b: float
    c: float
    n1: float
    n_ff: float
    k_min_nm_per_rad: float
    k_max_nm_per_rad: float

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dict."""
        return {
            "a": self.a,
            "b": self.b,
            "c": self.c,
            "n1_a_per_nm": self.n1,
            "n_ff_a_per_nm": self.n_ff,
            "k_min_nm_per_rad": self.k_min_nm_per_rad,
            "k_max_nm_per_rad": self.k_max_nm_per_rad,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FractionGains:
        """Rebuild from :meth:`to_dict` output."""
        d = _mapping(data, "schedule.fraction")
        names = ("a", "b", "c", "n1_a_per_nm", "n_ff_a_per_nm", "k_min_nm_per_rad",
                 "k_max_nm_per_rad")  # fmt: skip
        return cls(*(_number(d, n, "schedule.fraction") for n in names))


@dataclass(frozen=True, eq=False)
class ExportedController:
    """A discrete torque controller as a board runs it (SI units).

    Parameters
    ----------
    sample_rate_hz : float
        Loop rate in Hz.
    delay_samples : int
        Samples between computing a current and applying it (0..10).
    stiffness_grid_nm_per_rad : ndarray, shape (m,)
        Stiffness grid of the gain table, increasing (one point: fixed gains).
    gains : ndarray, shape (m, 3 + delay_samples)
        Rows ``[N1 (A/Nm), N2 (A s/Nm), N_FF (A/Nm), M_1..M_delay (A/A)]``.
    stiffness_model : StiffnessModel
        Deflection to stiffness, for the schedule and the difference estimator.
    schedule : {"table", "fraction"}
        Gains from the table (linear interpolation, nearest row outside the grid) or
        from :attr:`fraction` (the ideal-plant loop's fraction schedule).
    torque_rate_estimator : {"measured", "difference"}
        The measured torque rate, or ``alpha r + (1 - alpha) k (d - d_prev) f_s``.
    estimator_alpha : float
        Per-sample low-pass coefficient of the difference estimator (0 for measured).
    deflection_quantum_rad : float
        The encoder's deflection quantum in rad (0: none); deflections are rounded to
        it, ``floor(d / q + 1/2) q``, as the simulator's encoder does.
    peak_current_a : float, optional
        Symmetric limit of the commanded current (None: none).
    continuous_current_a : float, optional
        Limit while the winding is at its maximum temperature rise (None: none).
    fraction : FractionGains, optional
        The fraction schedule (needed when ``schedule == "fraction"``).
    info : dict
        Where it came from: controller, design, assumptions, actuator constants, notes.
    """

    sample_rate_hz: float
    delay_samples: int
    stiffness_grid_nm_per_rad: NDArray[np.float64]
    gains: NDArray[np.float64]
    stiffness_model: StiffnessModel
    schedule: Literal["table", "fraction"] = "table"
    torque_rate_estimator: Literal["measured", "difference"] = "measured"
    estimator_alpha: float = 0.0
    deflection_quantum_rad: float = 0.0
    peak_current_a: float | None = None
    continuous_current_a: float | None = None
    fraction: FractionGains | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rate = float(self.sample_rate_hz)
        if not (math.isfinite(rate) and 10.0 <= rate <= 1e7):
            raise input_error("sample_rate_hz", "be in 10..1e7 Hz", self.sample_rate_hz,
                              cls=ControlError)  # fmt: skip
        d = self.delay_samples
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or not 0 <= d <= 10:
            raise input_error("delay_samples", "be an integer in 0..10", d, cls=ControlError)
        ks = np.ascontiguousarray(self.stiffness_grid_nm_per_rad, dtype=float).ravel()
        if ks.size < 1 or not np.all(np.isfinite(ks)) or np.any(np.diff(ks) <= 0):
            raise input_error(
                "stiffness_grid_nm_per_rad", "be finite and strictly increasing",
                ks.tolist()[:5], cls=ControlError,
            )  # fmt: skip
        g = np.ascontiguousarray(self.gains, dtype=float)
        if g.shape != (ks.size, 3 + int(d)) or not np.all(np.isfinite(g)):
            raise input_error(
                "gains", f"be finite with shape ({ks.size}, {3 + int(d)})", list(g.shape),
                cls=ControlError,
            )  # fmt: skip
        if self.schedule not in ("table", "fraction"):
            raise input_error("schedule", "be 'table' or 'fraction'", self.schedule,
                              cls=ControlError)  # fmt: skip
        if self.schedule == "fraction" and (self.fraction is None or d != 0):
            raise input_error(
                "schedule", "be 'table' unless fraction gains are given and delay_samples is 0",
                self.schedule, cls=ControlError,
            )  # fmt: skip
        if self.torque_rate_estimator not in ("measured", "difference"):
            raise input_error("torque_rate_estimator", "be 'measured' or 'difference'",
                              self.torque_rate_estimator, cls=ControlError)  # fmt: skip
        alpha = float(self.estimator_alpha)
        if not 0.0 <= alpha < 1.0:
            raise input_error("estimator_alpha", "be in 0..1 (1 excluded)", alpha, cls=ControlError)
        quant = float(self.deflection_quantum_rad)
        if not (math.isfinite(quant) and quant >= 0.0):
            raise input_error("deflection_quantum_rad", "be finite and >= 0", quant,
                              cls=ControlError)  # fmt: skip
        for name in ("peak_current_a", "continuous_current_a"):
            v = getattr(self, name)
            if v is not None:
                v = float(v)
                if not (v > 0.0):
                    raise input_error(name, "be larger than 0 (or null: no limit)", v,
                                      cls=ControlError)  # fmt: skip
                object.__setattr__(self, name, None if math.isinf(v) else v)
        object.__setattr__(self, "sample_rate_hz", rate)
        object.__setattr__(self, "delay_samples", int(d))
        object.__setattr__(self, "stiffness_grid_nm_per_rad", ks)
        object.__setattr__(self, "gains", g)
        object.__setattr__(self, "estimator_alpha", alpha)
        object.__setattr__(self, "deflection_quantum_rad", quant)

    @property
    def scheduled(self) -> bool:
        """Whether the gains depend on the stiffness."""
        return self.schedule == "fraction" or self.stiffness_grid_nm_per_rad.size > 1

    @property
    def columns(self) -> tuple[str, ...]:
        """Names (with units) of the gain table's columns."""
        m = tuple(f"m{j}" for j in range(1, self.delay_samples + 1))
        return ("n1_a_per_nm", "n2_a_s_per_nm", "n_ff_a_per_nm", *m)

    def current_limit_a(self, thermal_limited: bool = False) -> float:
        """The limit in force: peak, or the lower continuous one while the winding is hot."""
        peak = math.inf if self.peak_current_a is None else self.peak_current_a
        if not thermal_limited:
            return peak
        cont = math.inf if self.continuous_current_a is None else self.continuous_current_a
        return min(cont, peak)

    def gains_at(self, stiffness_nm_per_rad: float) -> tuple[NDArray[np.float64], bool]:
        """Gain row ``[N1, N2, N_FF, M_1..]`` at a stiffness, and whether it was held.

        Examples
        --------
        >>> from magsea.core.control import parse_controller
        >>> from magsea.core.plant import ActuatorParams
        >>> from magsea.core.springs import okken2021_polynomial_spring
        >>> ctl = parse_controller("scheduled", sample_rate_hz=1e4, delay_samples=1,
        ...                        discretisation="dlqr")
        >>> ex = export_controller(ctl, ActuatorParams(), okken2021_polynomial_spring())
        >>> row, held = ex.gains_at(500.0)
        >>> row.shape, held
        ((4,), True)
        """
        k = float(stiffness_nm_per_rad)
        if self.schedule == "fraction":
            f = self.fraction
            assert f is not None
            kh = min(max(k, f.k_min_nm_per_rad), f.k_max_nm_per_rad)
            n2 = (f.a * kh + f.b) / (kh + f.c)
            return np.array([f.n1, n2, f.n_ff]), kh != k
        tab_k, tab_g = self.stiffness_grid_nm_per_rad, self.gains
        m = tab_k.size
        if m == 1:
            return tab_g[0].copy(), False
        if k <= tab_k[0]:
            return tab_g[0].copy(), bool(k < tab_k[0])
        if k >= tab_k[m - 1]:
            return tab_g[m - 1].copy(), bool(k > tab_k[m - 1])
        lo, hi = 0, m - 1
        while hi - lo > 1:
            mid = (lo + hi) >> 1
            if tab_k[mid] <= k:
                lo = mid
            else:
                hi = mid
        f = (k - tab_k[lo]) / (tab_k[hi] - tab_k[lo])
        return tab_g[lo] + f * (tab_g[hi] - tab_g[lo]), False

    def runner(self, holding_current_a: float = 0.0) -> ControllerStep:
        """A :class:`ControllerStep` of this controller, its delay line at ``holding_current_a``."""
        return ControllerStep(self, holding_current_a)

    def run(
        self,
        reference_nm: ArrayLike,
        torque_nm: ArrayLike,
        deflection_rad: ArrayLike,
        torque_rate_nm_per_s: ArrayLike | None = None,
        thermal_limited: ArrayLike | None = None,
        *,
        holding_current_a: float = 0.0,
    ) -> StepRun:
        """Run the controller over sampled inputs, one step per sample.

        Parameters
        ----------
        reference_nm, torque_nm, deflection_rad : array-like, shape (n,)
            Torque reference and measured torque in Nm, measured deflection in rad.
        torque_rate_nm_per_s : array-like, shape (n,), optional
            Measured torque rate in Nm/s (used by the ``measured`` estimator only).
        thermal_limited : array-like of bool, shape (n,), optional
            Whether the winding is at its maximum temperature rise at each sample.
        holding_current_a : float
            Current the delay line starts at (the simulator's holding current).

        Returns
        -------
        StepRun
        """
        ref = np.asarray(reference_nm, dtype=float).ravel()
        n = ref.size
        tau = _series(torque_nm, n, "torque_nm")
        defl = _series(deflection_rad, n, "deflection_rad")
        rate = np.zeros(n) if torque_rate_nm_per_s is None else _series(
            torque_rate_nm_per_s, n, "torque_rate_nm_per_s")  # fmt: skip
        hot = (np.zeros(n, dtype=bool) if thermal_limited is None
               else np.asarray(thermal_limited, dtype=bool).ravel())  # fmt: skip
        if hot.size != n:
            raise input_error("thermal_limited", f"have {n} values", hot.size, cls=DataError)
        step = self.runner(holding_current_a)
        out = np.empty((6, n))
        for i in range(n):
            out[0, i] = step.step(ref[i], tau[i], defl[i], rate[i], thermal_limited=bool(hot[i]))
            out[1, i] = step.command_a
            out[2, i] = step.rate_estimate_nm_per_s
            out[3, i] = step.stiffness_estimate_nm_per_rad
            out[4, i] = step.n2_a_s_per_nm
            out[5, i] = step.term_scale_a
        return StepRun(out[0], out[1], out[2], out[3], out[4], out[5])

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (format :data:`FORMAT`, version :data:`FORMAT_VERSION`)."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "sample_rate_hz": self.sample_rate_hz,
            "delay_samples": self.delay_samples,
            "schedule": {
                "kind": self.schedule,
                "stiffness_nm_per_rad": self.stiffness_grid_nm_per_rad.tolist(),
                "columns": list(self.columns),
                "gains": self.gains.tolist(),
                "fraction": None if self.fraction is None else self.fraction.to_dict(),
            },
            "stiffness_model": self.stiffness_model.to_dict(),
            "estimator": {
                "torque_rate": self.torque_rate_estimator,
                "alpha": self.estimator_alpha,
                "deflection_quantum_rad": self.deflection_quantum_rad,
            },
            "limits": {
                "peak_current_a": self.peak_current_a,
                "continuous_current_a": self.continuous_current_a,
            },
            "info": dict(self.info),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExportedController:
        """Rebuild from :meth:`to_dict` output (the JSON form).

        Examples
        --------
        >>> from magsea.core.control import parse_controller
        >>> from magsea.core.plant import ActuatorParams
        >>> from magsea.core.springs import okken2021_polynomial_spring
        >>> ex = export_controller(parse_controller("lqr:30", sample_rate_hz=5e3),
        ...                        ActuatorParams(), okken2021_polynomial_spring())
        >>> back = ExportedController.from_dict(ex.to_dict())
        >>> back.to_dict() == ex.to_dict()
        True
        """
        d = _mapping(data, "controller")
        if d.get("format") != FORMAT:
            raise input_error("format", f"be {FORMAT!r}", d.get("format"), cls=DataError)
        if d.get("format_version") != FORMAT_VERSION:
            raise input_error("format_version", f"be {FORMAT_VERSION}", d.get("format_version"),
                              cls=DataError)  # fmt: skip
        sched = _mapping(d.get("schedule"), "schedule")
        est = _mapping(d.get("estimator"), "estimator")
        lim = _mapping(d.get("limits"), "limits")
        frac = sched.get("fraction")
        return cls(
            sample_rate_hz=_number(d, "sample_rate_hz", ""),
            delay_samples=d.get("delay_samples"),  # type: ignore[arg-type]
            stiffness_grid_nm_per_rad=_array(sched, "stiffness_nm_per_rad", "schedule"),
            gains=_array(sched, "gains", "schedule"),
            stiffness_model=StiffnessModel.from_dict(d.get("stiffness_model")),  # type: ignore[arg-type]
            schedule=sched.get("kind"),  # type: ignore[arg-type]
            torque_rate_estimator=est.get("torque_rate"),  # type: ignore[arg-type]
            estimator_alpha=_number(est, "alpha", "estimator"),
            deflection_quantum_rad=_number(est, "deflection_quantum_rad", "estimator"),
            peak_current_a=_optional_number(lim, "peak_current_a", "limits"),
            continuous_current_a=_optional_number(lim, "continuous_current_a", "limits"),
            fraction=None if frac is None else FractionGains.from_dict(frac),
            info=dict(d.get("info") or {}),
        )


@dataclass(frozen=True)
class StepRun:
    """Outputs of :meth:`ExportedController.run`, one value per sample.

    ``current_a`` is the current applied at the sample (the command of
    ``delay_samples`` samples before); ``command_a`` the clamped command computed at it;
    ``term_scale_a`` the sum of the magnitudes of the law's terms at it (the scale of the
    rounding error of a finite-precision implementation: the terms cancel where the
    command is small).
    """

    current_a: NDArray[np.float64]
    command_a: NDArray[np.float64]
    rate_estimate_nm_per_s: NDArray[np.float64]
    stiffness_estimate_nm_per_rad: NDArray[np.float64]
    n2_a_s_per_nm: NDArray[np.float64]
    term_scale_a: NDArray[np.float64]


class ControllerStep:
    """One exported controller running: its delay line and estimator state.

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> from magsea.core.plant import ActuatorParams
    >>> from magsea.core.springs import linear_spring
    >>> ctl = parse_controller("lqr:30", sample_rate_hz=1e4, delay_samples=1)
    >>> step = export_controller(ctl, ActuatorParams(), linear_spring(30.0)).runner()
    >>> step.step(1.0, 0.0, 0.0)  # the first command is applied one sample later
    0.0
    >>> round(step.step(1.0, 0.0, 0.0), 4)
    10.0913
    """

    def __init__(self, exported: ExportedController, holding_current_a: float = 0.0) -> None:
        self.exported = exported
        self.reset(holding_current_a)

    def reset(self, holding_current_a: float = 0.0) -> None:
        """Fill the delay line with ``holding_current_a`` and clear the estimator."""
        u0 = float(holding_current_a)
        self._hist = [u0] * (self.exported.delay_samples + 1)
        self._first = True
        self._d_prev = 0.0
        self.rate_estimate_nm_per_s = 0.0
        self.stiffness_estimate_nm_per_rad = math.nan
        self.n2_a_s_per_nm = 0.0
        self.unclamped_command_a = math.nan
        self.term_scale_a = 0.0
        self.command_a = u0
        self.current_a = u0
        self.held = False
        self.clamped = False

    def step(
        self,
        reference_nm: float,
        torque_nm: float,
        deflection_rad: float,
        torque_rate_nm_per_s: float = 0.0,
        *,
        thermal_limited: bool = False,
    ) -> float:
        """One sample: read the measurements, return the current to apply now, in A.

        Parameters
        ----------
        reference_nm : float
            Torque reference in Nm.
        torque_nm : float
            Measured torque (load cell) in Nm.
        deflection_rad : float
            Measured deflection in rad (rounded to the encoder quantum, if any).
        torque_rate_nm_per_s : float
            Measured torque rate in Nm/s (the ``measured`` estimator only).
        thermal_limited : bool
            The winding is at its maximum temperature rise: the continuous limit holds.
        """
        ex = self.exported
        d = float(deflection_rad)
        q = ex.deflection_quantum_rad
        if q > 0.0:
            d = math.floor(d / q + 0.5) * q
        k_est = ex.stiffness_model(d)
        if ex.torque_rate_estimator == "measured":
            rate = float(torque_rate_nm_per_s)
        else:
            raw = 0.0 if self._first else k_est * (d - self._d_prev) * ex.sample_rate_hz
            rate = (
                ex.estimator_alpha * self.rate_estimate_nm_per_s + (1.0 - ex.estimator_alpha) * raw
            )
        self._d_prev = d
        self._first = False
        hist = self._hist
        for j in range(ex.delay_samples, 0, -1):
            hist[j] = hist[j - 1]
        row, held = ex.gains_at(k_est)
        t_ff = float(row[2]) * float(reference_nm)
        t_1 = float(row[0]) * float(torque_nm)
        t_2 = float(row[1]) * rate
        u = t_ff - t_1
        u -= t_2
        scale = abs(t_ff) + abs(t_1) + abs(t_2)
        for j in range(1, ex.delay_samples + 1):
            t_m = float(row[2 + j]) * hist[j]
            u -= t_m
            scale += abs(t_m)
        lim = ex.current_limit_a(thermal_limited)
        u_c = min(max(u, -lim), lim)
        hist[0] = u_c
        self.rate_estimate_nm_per_s = rate
        self.stiffness_estimate_nm_per_rad = k_est
        self.n2_a_s_per_nm = float(row[1])
        self.unclamped_command_a = u
        self.term_scale_a = scale
        self.command_a = u_c
        self.held = held
        self.clamped = u_c != u
        self.current_a = hist[ex.delay_samples]
        return self.current_a


def export_controller(
    controller: Controller,
    params: ActuatorParams,
    spring: Spring,
    *,
    drivetrain: Any = None,
    stop: Any = None,
    info: dict[str, Any] | None = None,
) -> ExportedController:
    """The discrete controller the simulator runs for this controller and plant.

    Parameters
    ----------
    controller : Controller
        A discrete controller (``sample_rate_hz`` given).
    params : ActuatorParams
        The actuator the gains are designed for.
    spring : Spring
        The plant's spring; the stiffness model is ``controller.model_spring`` or this.
    drivetrain : Drivetrain, optional
        Its peak and continuous current limits bound the command (with the
        controller's own ``current_limit_a``).
    stop : MechanicalStop, optional
        Only whether there is one matters: with neither drivetrain nor stop nor any
        discrete option the simulator runs the ideal-plant loop, whose fraction
        schedule evaluates the fit instead of the table.
    info : dict, optional
        Extra provenance (design, assumptions) for :attr:`ExportedController.info`.

    Returns
    -------
    ExportedController

    Raises
    ------
    ControlError
        A continuous-time controller, or the ideal-plant loop's ``exact`` schedule (it
        evaluates the closed-form LQR each sample, which the export does not carry).

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> from magsea.core.springs import okken2021_polynomial_spring
    >>> ctl = parse_controller("scheduled", sample_rate_hz=1e4, delay_samples=1,
    ...                        discretisation="dlqr", k_min_nm_per_rad=30.0,
    ...                        k_max_nm_per_rad=120.0)
    >>> ex = export_controller(ctl, ActuatorParams(), okken2021_polynomial_spring())
    >>> ex.gains.shape, ex.columns[-1], ex.schedule
    ((46, 4), 'm1', 'table')
    """
    from magsea.core.simulate.setup import gain_table, hardware_record, needs_hardware_kernel

    if not isinstance(controller, Controller):
        raise input_error("controller", "be a Controller", type(controller).__name__,
                          cls=ControlError)  # fmt: skip
    if controller.sample_rate_hz is None:
        raise input_error(
            "sample_rate_hz", "be given to export a controller (firmware runs at a loop rate)",
            None, cls=ControlError,
        )  # fmt: skip
    plant = Plant.nonlinear(spring, params, drivetrain=drivetrain, stop=stop)
    model = controller.model_spring or spring
    p = plant.params
    hw = hardware_record(plant, controller)
    cont = hw.continuous_a if drivetrain is not None else math.inf
    ks, tab = gain_table(plant, controller)
    fraction = None
    schedule: Literal["table", "fraction"] = "table"
    notes = []
    if not needs_hardware_kernel(plant, controller) and controller.kind == "scheduled":
        if controller.schedule_method == "exact":
            raise input_error(
                "schedule_method",
                "be 'fraction' or 'table' to export for an ideal plant (its loop evaluates "
                "the closed-form LQR every sample)",
                "exact", cls=ControlError,
            )  # fmt: skip
        if controller.schedule_method == "fraction":
            sched = controller.schedule(p)
            lo, hi = sched.k_range
            n1 = float(sched.n1_constant)
            fraction = FractionGains(
                float(sched.fit.a), float(sched.fit.b), float(sched.fit.c), n1,
                n1 + p.gear_ratio / p.torque_constant_nm_per_a, lo, hi,
            )  # fmt: skip
            schedule = "fraction"
            notes.append("ideal-plant loop: N2 from the fraction fit (the table is its grid)")
    elif controller.kind == "scheduled" and controller.discretisation == "emulate":
        notes.append(
            f"the hardware loop interpolates the {controller.schedule_method} schedule's "
            "values at the grid linearly"
        )
    alpha = 0.0
    rate = float(controller.sample_rate_hz)
    if controller.torque_rate_estimator == "difference":
        cutoff = controller.estimator_cutoff_hz or rate / 5.0
        alpha = math.exp(-2.0 * math.pi * cutoff / rate)
    counts = controller.encoder_counts_per_rev
    meta: dict[str, Any] = {
        "controller": controller.to_dict(),
        "torque_constant_nm_per_a": p.torque_constant_nm_per_a,
        "gear_ratio": p.gear_ratio,
        "notes": notes,
    }
    if controller.torque_rate_estimator == "measured":
        notes.append(
            "the torque rate is an input the board measures; without such a measurement "
            "export the difference estimator (torque_rate_estimator='difference')"
        )
    if controller.load_cell_noise_nm:
        notes.append("the simulated load-cell noise is the sensor's, not part of the controller")
    meta.update(info or {})
    return ExportedController(
        sample_rate_hz=rate,
        delay_samples=controller.delay_samples,
        stiffness_grid_nm_per_rad=ks,
        gains=tab,
        stiffness_model=StiffnessModel.from_spring(model),
        schedule=schedule,
        torque_rate_estimator=controller.torque_rate_estimator,
        estimator_alpha=alpha,
        deflection_quantum_rad=0.0 if counts is None else 2.0 * math.pi / counts,
        peak_current_a=None if math.isinf(hw.peak_a) else hw.peak_a,
        continuous_current_a=None if math.isinf(cont) else cont,
        fraction=fraction,
        info=meta,
    )


@dataclass(frozen=True)
class SampledInputs:
    """What a simulated discrete controller read at each of its samples, and what it applied.

    The keyword arguments of :meth:`ExportedController.run` (``as_kwargs``) plus
    ``current_a``, the current the simulator applied after each sample.
    """

    time_s: NDArray[np.float64]
    reference_nm: NDArray[np.float64]
    torque_nm: NDArray[np.float64]
    deflection_rad: NDArray[np.float64]
    torque_rate_nm_per_s: NDArray[np.float64]
    thermal_limited: NDArray[np.bool_]
    holding_current_a: float
    current_a: NDArray[np.float64]

    def as_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`ExportedController.run`."""
        return {
            "reference_nm": self.reference_nm,
            "torque_nm": self.torque_nm,
            "deflection_rad": self.deflection_rad,
            "torque_rate_nm_per_s": self.torque_rate_nm_per_s,
            "thermal_limited": self.thermal_limited,
            "holding_current_a": self.holding_current_a,
        }


def sampled_inputs(result: Any, plant: Plant, controller: Controller) -> SampledInputs:
    """The controller's inputs at each sample of a simulation, read from its record.

    Parameters
    ----------
    result : SimulationResult
        A run of ``plant`` and ``controller`` recorded at every integrator step (the
        default for a step scenario) and without load-cell noise.
    plant, controller : Plant, Controller
        What was simulated.

    Returns
    -------
    SampledInputs

    Raises
    ------
    ControlError
        A continuous controller, a record that skips steps, load-cell noise or backlash
        (the measured values are then not in the record).
    """
    from magsea.core.simulate.setup import hardware_state0

    if controller.sample_rate_hz is None:
        raise input_error("sample_rate_hz", "be given (a discrete controller)", None,
                          cls=ControlError)  # fmt: skip
    if controller.load_cell_noise_nm:
        raise input_error("load_cell_noise_nm", "be 0 to replay a run from its record",
                          controller.load_cell_noise_nm, cls=ControlError)  # fmt: skip
    d = plant.drivetrain
    if d is not None and d.backlash_rad > 0.0:
        raise input_error("backlash_rad", "be 0 to replay a run from its record",
                          d.backlash_rad, cls=ControlError)  # fmt: skip
    s = result.series
    t = np.asarray(s["time_s"])
    hold = round(1.0 / (controller.sample_rate_hz * result.dt_s))
    if t.size > 1 and not math.isclose(t[1] - t[0], result.dt_s, rel_tol=1e-9):
        raise input_error("record_rate_hz", "be every integrator step to replay a run",
                          1.0 / (t[1] - t[0]), cls=ControlError)  # fmt: skip
    idx = np.arange(0, t.size, hold)
    if d is not None:
        hot = np.asarray(s["winding_temperature_rise_k"])[idx] >= d.max_winding_temperature_rise_k
    else:
        hot = np.zeros(idx.size, dtype=bool)
    sc = result.scenario
    initial = float(sc["tau0_nm"] if sc["kind"] == "step" else sc["offset_nm"])
    _, u0 = hardware_state0(plant, initial)
    applied = s["current_command_a"] if "current_command_a" in s else s["current_a"]
    return SampledInputs(
        t[idx],
        np.asarray(s["reference_nm"])[idx],
        np.asarray(s["torque_nm"])[idx],
        np.asarray(s["deflection_rad"])[idx],
        np.asarray(s["torque_rate_nm_per_s"])[idx],
        hot,
        float(u0),
        np.asarray(applied)[idx],
    )


# ------------------------------------------------------------------- JSON reading helpers


def _mapping(data: Any, name: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise input_error(name, "be a JSON object", type(data).__name__, cls=DataError)
    return data


def _prefixed(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _number(d: dict[str, Any], key: str, prefix: str) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise input_error(_prefixed(prefix, key), "be a number", v, cls=DataError)
    return float(v)


def _optional_number(d: dict[str, Any], key: str, prefix: str) -> float | None:
    return None if d.get(key) is None else _number(d, key, prefix)


def _array(d: dict[str, Any], key: str, prefix: str) -> NDArray[np.float64]:
    try:
        return np.asarray(d[key], dtype=float)
    except KeyError:
        raise input_error(_prefixed(prefix, key), "be given", None, cls=DataError) from None
    except (TypeError, ValueError):
        raise input_error(_prefixed(prefix, key), "be an array of numbers", str(d[key])[:40],
                          cls=DataError) from None  # fmt: skip


def _series(values: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=float).ravel()
    if arr.size != n:
        raise input_error(name, f"have {n} values (one per sample)", arr.size, cls=DataError)
    return arr
