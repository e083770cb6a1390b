"""LQR torque control, gain schedules and the controller descriptions.

The control law (Okken (2021), Eq 14) is full state feedback on the spring torque and
its rate with a feed-forward on the reference::

    u = N_FF tau_ref - N1 tau - N2 dtau/dt,      N_FF = N1 + n / g

The gains come from an LQR on the linear plant at stiffness ``k`` with
``Q = diag(Q1, Q2)`` and scalar ``R`` (defaults Q1 = 1, Q2 = 5e-8, R = 1e-2, Table IV).
Because the plant is in companion form, the Riccati solution has a closed form
(spectral factorisation of the closed-loop polynomial ``s^2 + beta s + alpha``)::

    alpha = sqrt(a^2 + c^2 Q1 / R),   beta = sqrt(b^2 + c^2 Q2 / R + 2 (alpha - a))
    N1 = (alpha - a) / c,             N2 = (beta - b) / c

with ``a = n^2 k / Im``, ``b = (Rm + n^2 Rd) / Im`` and ``c = g n k / Im``. It gives
``N1 = (sqrt(n^2 + g^2 Q1 / R) - n) / g``, independent of ``k``, which is why only N2 is
scheduled. :func:`lqr` uses python-control's ``lqr``; the closed form
(:func:`lqr_gains`) is what the simulator evaluates per step for exact scheduling.

A gain schedule (:func:`gain_schedule`) is a table of gains over a stiffness grid plus
an interpolator: the fraction fit ``N2 = (a k + b) / (k + c)`` of Okken (2021) Eq 15,
the lookup table itself (linear interpolation), or exact LQR at the current stiffness.
Outside the grid each method holds the gain at the nearest grid edge and warns.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm, solve_discrete_are
from scipy.optimize import least_squares

from magsea.core.encoding import json_float
from magsea.core.plant import ActuatorParams, linear_plant
from magsea.core.springs import Spring, check_stiffness
from magsea.core.weights import DEFAULT_Q1, DEFAULT_Q2, DEFAULT_R
from magsea.errors import ControlError, input_error

if TYPE_CHECKING:
    import control

__all__ = [
    "DEFAULT_Q1",
    "DEFAULT_Q2",
    "DEFAULT_R",
    "Controller",
    "DiscreteLqrResult",
    "FractionFit",
    "GainSchedule",
    "LoopAnalysis",
    "LqrResult",
    "ScheduleRangeWarning",
    "closed_loop",
    "discrete_closed_loop",
    "discrete_gain_table",
    "discrete_lqr",
    "gain_schedule",
    "linear_loop_analysis",
    "lqr",
    "lqr_gains",
    "parse_controller",
]

SCHEDULE_METHODS = ("fraction", "table", "exact")


#: Design stiffnesses of a fixed LQR controller (Nm/rad), as the API's; 1e308 overflows.
LQR_STIFFNESS_RANGE = (1e-3, 1e6)


class ScheduleRangeWarning(UserWarning):
    """A gain schedule was evaluated outside its stiffness grid (nearest gain held)."""


def _check_weights(q1: Any, q2: Any, r: Any) -> tuple[float, float, float]:
    out = []
    for name, value, positive in (("q1", q1, True), ("q2", q2, False), ("r", r, True)):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise input_error(name, "be a number", value, cls=ControlError) from None
        if not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0):
            need = "be a finite number larger than 0" if positive else "be finite and >= 0"
            raise input_error(name, need, value, cls=ControlError)
        out.append(v)
    return out[0], out[1], out[2]


@njit(cache=True, nogil=True)
def _closed_form_gains(
    k: float, g: float, n: float, rm: float, rd: float, im: float, q1: float, q2: float, r: float
) -> tuple[float, float]:
    a = n * n * k / im
    b = (rm + n * n * rd) / im
    c = g * n * k / im
    alpha = math.sqrt(a * a + c * c * q1 / r)
    beta = math.sqrt(b * b + c * c * q2 / r + 2.0 * (alpha - a))
    return (alpha - a) / c, (beta - b) / c


def lqr_gains(
    k: ArrayLike,
    params: ActuatorParams | None = None,
    q1: float = DEFAULT_Q1,
    q2: float = DEFAULT_Q2,
    r: float = DEFAULT_R,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """LQR gains ``(N1, N2)`` at stiffness ``k`` from the closed-form Riccati solution.

    Parameters
    ----------
    k : float or array-like, shape (m,)
        Stiffness in Nm/rad (> 0).
    params : ActuatorParams, optional
        Actuator parameters.
    q1, q2, r : float
        LQR weights.

    Returns
    -------
    (ndarray, ndarray)
        N1 in A/Nm and N2 in A s/Nm, same shape as ``k``.

    Examples
    --------
    >>> n1, n2 = lqr_gains([30.0, 300.0])
    >>> np.round(n1, 5).tolist(), np.round(n2, 7).tolist()
    ([8.73682, 8.73682], [0.0073854, 0.0033238])
    """
    p = params or ActuatorParams()
    q1, q2, r = _check_weights(q1, q2, r)
    kk = np.asarray(k, dtype=float)
    if np.any(~np.isfinite(kk)) or np.any(kk <= 0):
        raise input_error(
            "stiffness_nm_per_rad", "be finite and larger than 0", kk.tolist(), cls=ControlError
        )
    g, n, rm, rd, im, _ = p.as_array()
    n1 = np.empty(kk.shape)
    n2 = np.empty(kk.shape)
    for idx, kv in np.ndenumerate(kk):
        n1[idx], n2[idx] = _closed_form_gains(float(kv), g, n, rm, rd, im, q1, q2, r)
    return n1, n2


def closed_loop(
    plant_k: float,
    n1: float,
    n2: float,
    n_ff: float,
    params: ActuatorParams | None = None,
) -> control.StateSpace:
    """Closed loop of the linear plant at ``plant_k`` with gains ``(N1, N2, N_FF)``.

    Input ``tau_ref`` (Nm); outputs ``[tau (Nm), u (A)]``; states ``[tau, dtau/dt]``.

    Examples
    --------
    >>> res = lqr(30.0)
    >>> sys = closed_loop(30.0, res.n1, res.n2, res.n_ff)
    >>> round(float(sys.dcgain()[0, 0]), 12)
    1.0
    """
    import control

    plant = linear_plant(plant_k, params)
    gain = np.array([[n1, n2]])
    a = plant.A - plant.B @ gain
    b = plant.B * n_ff
    c = np.vstack([plant.C, -gain])
    d = np.array([[0.0], [n_ff]])
    return control.ss(a, b, c, d)


def _pole_summary(poles: NDArray[np.complex128]) -> tuple[float, float]:
    """Damping ratio and natural frequency (rad/s) of the slowest pole."""
    slow = poles[np.argmin(np.abs(poles))]
    wn = float(abs(slow))
    zeta = float(-slow.real / wn) if wn > 0 else 1.0
    return zeta, wn


def _relative_spread(values: np.ndarray) -> float | None:
    """``ptp / mean`` of ``values``; None when the mean is 0 or not finite (e.g. N1 = 0
    everywhere for a vanishing torque weight)."""
    mean = float(np.mean(values))
    if mean == 0.0 or not np.isfinite(mean):
        return None
    return json_float(float(np.ptp(values)) / mean)


def _complex_list(values: ArrayLike) -> list[dict[str, float]]:
    return [{"real": float(v.real), "imag": float(v.imag)} for v in np.asarray(values)]


@dataclass(frozen=True)
class LqrResult:
    """An LQR design at one stiffness and the analysis of its linear closed loop."""

    stiffness_nm_per_rad: float
    q1: float
    q2: float
    r: float
    n1: float
    n2: float
    n_ff: float
    poles: NDArray[np.complex128]
    damping_ratio: float
    natural_frequency_rad_per_s: float
    step: dict[str, float | None]
    bode: dict[str, list[float]]
    bandwidth_hz: float | None
    phase_at_bandwidth_deg: float | None
    params: ActuatorParams = field(default_factory=ActuatorParams)

    @property
    def stable(self) -> bool:
        """Whether every closed-loop pole has a negative real part."""
        return bool(np.all(self.poles.real < 0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (``poles`` as ``{real, imag}`` objects, missing values None)."""
        return {
            "stiffness_nm_per_rad": self.stiffness_nm_per_rad,
            "q1": self.q1,
            "q2": self.q2,
            "r": self.r,
            "n1": self.n1,
            "n2": self.n2,
            "n_ff": self.n_ff,
            "poles": _complex_list(self.poles),
            "stable": self.stable,
            "damping_ratio": self.damping_ratio,
            "natural_frequency_rad_per_s": self.natural_frequency_rad_per_s,
            "natural_frequency_hz": self.natural_frequency_rad_per_s / (2 * math.pi),
            "step": dict(self.step),
            "bode": dict(self.bode),
            "bandwidth_hz": self.bandwidth_hz,
            "phase_at_bandwidth_deg": self.phase_at_bandwidth_deg,
            "params": self.params.to_dict(),
        }


@dataclass(frozen=True)
class LoopAnalysis:
    """Step metrics, Bode data and -3 dB bandwidth of a linear closed loop.

    ``step``: :class:`~magsea.core.response.StepMetrics` as a dict; ``bode``:
    ``frequency_hz``, ``magnitude_db``, ``phase_deg``; ``bandwidth_hz`` and the phase
    there (``phase_at_bandwidth_deg``, on the Bode data's branch) are None when the
    magnitude never falls 3 dB.
    """

    step: dict[str, float | None]
    bode: dict[str, list[float]]
    bandwidth_hz: float | None
    phase_at_bandwidth_deg: float | None


def linear_loop_analysis(
    sys: control.StateSpace, *, step_size_nm: float = 1.0, bode_points: int = 200
) -> LoopAnalysis:
    """Step metrics, Bode data and -3 dB bandwidth of a linear closed loop.

    Parameters
    ----------
    sys : control.StateSpace
        A :func:`closed_loop` system (outputs torque and current).
    step_size_nm : float
        Size of the analysed step from 0, in Nm.
    bode_points : int
        Frequencies of the Bode data.

    Returns
    -------
    LoopAnalysis

    Examples
    --------
    >>> r = lqr(300.0, analyse=False)
    >>> a = linear_loop_analysis(closed_loop(300.0, r.n1, r.n2, r.n_ff))
    >>> round(a.bandwidth_hz), round(a.phase_at_bandwidth_deg)
    (632, -74)
    """
    import control

    from magsea.core.response import step_metrics

    poles = np.asarray(sys.poles())
    fastest = float(np.max(np.abs(poles)))
    slowest = float(np.min(np.abs(poles[np.abs(poles) > 0]))) if np.any(poles) else 1.0
    t_end = 12.0 / max(min(slowest, fastest), 1e-9) / max(_pole_summary(poles)[0], 0.05)
    t = np.linspace(0.0, t_end, 4001)
    resp = control.step_response(sys * step_size_nm, t)
    y = np.asarray(resp.outputs).reshape(2, -1)
    step = step_metrics(t, y[0], 0.0, step_size_nm, current_a=y[1]).to_dict()
    omega = np.logspace(
        math.log10(max(slowest, 1e-3) / 100.0), math.log10(fastest * 100.0), bode_points
    )
    tau_only = sys[0, 0]
    fr = control.frequency_response(tau_only, omega)
    mag = np.asarray(fr.magnitude).ravel()
    phase = np.unwrap(np.asarray(fr.phase).ravel())
    bode = {
        "frequency_hz": (omega / (2 * math.pi)).tolist(),
        "magnitude_db": (20.0 * np.log10(mag)).tolist(),
        "phase_deg": np.degrees(phase).tolist(),
    }
    bw = float(control.bandwidth(tau_only))
    if not math.isfinite(bw):
        return LoopAnalysis(step, bode, None, None)
    ph = control.frequency_response(tau_only, [bw])
    phase_bw = float(np.degrees(np.asarray(ph.phase).ravel()[0]))
    # keep the phase on the same branch as the unwrapped Bode data
    ref = float(np.interp(bw, omega, np.degrees(phase)))
    phase_bw += 360.0 * round((ref - phase_bw) / 360.0)
    return LoopAnalysis(step, bode, bw / (2 * math.pi), phase_bw)


def lqr(
    k: float,
    params: ActuatorParams | None = None,
    q1: float = DEFAULT_Q1,
    q2: float = DEFAULT_Q2,
    r: float = DEFAULT_R,
    *,
    analyse: bool = True,
) -> LqrResult:
    """LQR torque controller for the linear plant at stiffness ``k``.

    Parameters
    ----------
    k : float
        Plant stiffness in Nm/rad.
    params : ActuatorParams, optional
        Actuator parameters.
    q1, q2, r : float
        Weights on torque error, torque rate and current.
    analyse : bool
        Also compute step metrics, Bode data and bandwidth of the closed loop.

    Returns
    -------
    LqrResult

    Examples
    --------
    >>> res = lqr(30.0)
    >>> round(res.n1, 5), round(res.n2, 7), round(res.n_ff, 4)
    (8.73682, 0.0073854, 10.0913)
    >>> np.round(res.poles, 1).tolist()
    [(-1098.8+1154.3j), (-1098.8-1154.3j)]
    """
    import control

    k = check_stiffness(k)
    q1, q2, r = _check_weights(q1, q2, r)
    p = params or ActuatorParams()
    plant = linear_plant(k, p)
    gain, _, _ = control.lqr(plant.A, plant.B, np.diag([q1, q2]), np.array([[r]]))
    gain = np.asarray(gain, dtype=float)
    n1, n2 = float(gain[0, 0]), float(gain[0, 1])
    n_ff = n1 + p.gear_ratio / p.torque_constant_nm_per_a
    sys = closed_loop(k, n1, n2, n_ff, p)
    poles = np.asarray(sys.poles(), dtype=complex)
    poles = poles[np.lexsort((-poles.imag, poles.real))]
    zeta, wn = _pole_summary(poles)
    analysis = linear_loop_analysis(sys) if analyse else LoopAnalysis({}, {}, None, None)
    return LqrResult(
        stiffness_nm_per_rad=k,
        q1=q1,
        q2=q2,
        r=r,
        n1=n1,
        n2=n2,
        n_ff=n_ff,
        poles=poles,
        damping_ratio=zeta,
        natural_frequency_rad_per_s=wn,
        step=analysis.step,
        bode=analysis.bode,
        bandwidth_hz=analysis.bandwidth_hz,
        phase_at_bandwidth_deg=analysis.phase_at_bandwidth_deg,
        params=p,
    )


def _delay_augmented(
    k: float, params: ActuatorParams, sample_rate_hz: float, delay: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ZOH-discretised plant at ``k`` with ``delay`` past commands as extra states.

    State ``z = [tau, dtau/dt, u_(k-1), ..., u_(k-delay)]``; ``x_(k+1) = Ad x_k +
    Bd u_(k-delay)`` (``Bd u_k`` without delay).
    """
    g, n, rm, rd, im, _ = params.as_array()
    block = np.zeros((3, 3))  # ZOH: expm([[A, B], [0, 0]] T) = [[Ad, Bd], [0, 1]]
    block[0, 1] = 1.0  # A and B of linear_plant (Eq 7)
    block[1, 0] = -n * n * k / im
    block[1, 1] = -(rm + n * n * rd) / im
    block[1, 2] = g * n * k / im
    zoh = expm(block / sample_rate_hz)
    ad, bd = zoh[:2, :2], zoh[:2, 2:]
    nz = 2 + delay
    a = np.zeros((nz, nz))
    b = np.zeros((nz, 1))
    a[:2, :2] = ad
    if delay == 0:
        b[:2] = bd
        return a, b
    a[:2, nz - 1 : nz] = bd
    b[2, 0] = 1.0
    for j in range(3, nz):
        a[j, j - 1] = 1.0
    return a, b


@dataclass(frozen=True)
class DiscreteLqrResult:
    """A discrete-time LQR with computation delay at one stiffness.

    Control law ``u_k = N_FF tau_ref - N1 tau_k - N2 dtau_k - sum_j M_j u_(k-j)``,
    applied ``delay_samples`` samples after it is computed.
    """

    stiffness_nm_per_rad: float
    sample_rate_hz: float
    delay_samples: int
    n1: float
    n2: float
    m: tuple[float, ...]
    n_ff: float
    poles: NDArray[np.complex128]
    design: str  # "dlqr" or "emulate"

    @property
    def stable(self) -> bool:
        """Every closed-loop pole inside the unit circle."""
        return bool(np.all(np.abs(self.poles) < 1.0))

    @property
    def gains(self) -> NDArray[np.float64]:
        """``[N1, N2, N_FF, M_1..M_delay]`` (the simulator's gain-table row)."""
        return np.array([self.n1, self.n2, self.n_ff, *self.m])

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "stiffness_nm_per_rad": self.stiffness_nm_per_rad,
            "sample_rate_hz": self.sample_rate_hz,
            "delay_samples": self.delay_samples,
            "design": self.design,
            "n1": self.n1,
            "n2": self.n2,
            "m": list(self.m),
            "n_ff": self.n_ff,
            "poles_z": _complex_list(self.poles),
            "max_pole_magnitude": float(np.max(np.abs(self.poles))),
            "stable": self.stable,
        }


def _check_discrete_args(sample_rate_hz: Any, delay_samples: Any) -> tuple[float, int]:
    try:
        rate = float(sample_rate_hz)
    except (TypeError, ValueError):
        raise input_error(
            "sample_rate_hz", "be a number", sample_rate_hz, cls=ControlError
        ) from None
    if not (math.isfinite(rate) and 10.0 <= rate <= 1e7):
        raise input_error("sample_rate_hz", "be in 10..1e7 Hz", sample_rate_hz, cls=ControlError)
    d = delay_samples
    if isinstance(d, bool) or not isinstance(d, int | np.integer) or not 0 <= d <= 10:
        raise input_error("delay_samples", "be an integer in 0..10", d, cls=ControlError)
    return rate, int(d)


def discrete_lqr(
    k: float,
    params: ActuatorParams | None = None,
    *,
    sample_rate_hz: float = 10_000.0,
    delay_samples: int = 1,
    q1: float = DEFAULT_Q1,
    q2: float = DEFAULT_Q2,
    r: float = DEFAULT_R,
    design: Literal["dlqr", "emulate"] = "dlqr",
) -> DiscreteLqrResult:
    """Discrete LQR (``control.dlqr``) on the ZOH plant at the loop rate, delay as states.

    ``design="emulate"`` gives the continuous-time gains instead (M = 0), analysed in
    the same discrete closed loop, to compare.

    Parameters
    ----------
    k : float
        Plant stiffness in Nm/rad.
    params : ActuatorParams, optional
        Actuator parameters.
    sample_rate_hz : float
        Loop rate in Hz.
    delay_samples : int
        Computation delay in samples.
    q1, q2, r : float
        Weights on torque, torque rate and current (the delayed commands carry none).
    design : {"dlqr", "emulate"}
        Discrete design, or the sampled continuous gains.

    Returns
    -------
    DiscreteLqrResult

    Examples
    --------
    >>> d = discrete_lqr(300.0, sample_rate_hz=5000.0, delay_samples=1)
    >>> e = discrete_lqr(300.0, sample_rate_hz=5000.0, delay_samples=1, design="emulate")
    >>> d.stable, e.stable
    (True, False)
    """
    k = check_stiffness(k)
    q1, q2, r = _check_weights(q1, q2, r)
    rate, delay = _check_discrete_args(sample_rate_hz, delay_samples)
    p = params or ActuatorParams()
    a, b = _delay_augmented(k, p, rate, delay)
    if design == "dlqr":
        import control

        qa = np.zeros((2 + delay, 2 + delay))
        qa[0, 0], qa[1, 1] = q1, q2
        gain, _, _ = control.dlqr(a, b, qa, np.array([[r]]))
        gain = np.asarray(gain, dtype=float).ravel()
    elif design == "emulate":
        n1c, n2c = lqr_gains(k, p, q1, q2, r)
        gain = np.concatenate([[float(n1c), float(n2c)], np.zeros(delay)])
    else:
        raise input_error("discretisation", "be 'emulate' or 'dlqr'", design, cls=ControlError)
    n1, n2 = float(gain[0]), float(gain[1])
    m = tuple(float(v) for v in gain[2:])
    n_ff = n1 + p.gear_ratio / p.torque_constant_nm_per_a * (1.0 + sum(m))
    poles = np.linalg.eigvals(a - b @ gain.reshape(1, -1)).astype(complex)
    return DiscreteLqrResult(k, rate, delay, n1, n2, m, n_ff, poles, design)


def discrete_closed_loop(
    plant_k: float,
    gains: DiscreteLqrResult,
    params: ActuatorParams | None = None,
) -> control.StateSpace:
    """The discrete closed loop (``control.StateSpace`` with ``dt``) of the linear plant.

    Input ``tau_ref`` (Nm); outputs ``[tau (Nm), u applied (A)]``; the delayed commands
    are states. The plant may differ from the design stiffness.

    Examples
    --------
    >>> d = discrete_lqr(30.0, sample_rate_hz=10000.0, delay_samples=1)
    >>> sys = discrete_closed_loop(30.0, d)
    >>> round(float(sys.dcgain()[0, 0]), 9)
    1.0
    """
    import control

    p = params or ActuatorParams()
    delay = gains.delay_samples
    a, b = _delay_augmented(check_stiffness(plant_k), p, gains.sample_rate_hz, delay)
    kz = np.array([[gains.n1, gains.n2, *gains.m]])
    acl = a - b @ kz
    bcl = b * gains.n_ff
    c_tau = np.zeros((1, 2 + delay))
    c_tau[0, 0] = 1.0
    if delay == 0:
        c_u, d_u = -kz, np.array([[gains.n_ff]])
    else:
        c_u = np.zeros((1, 2 + delay))
        c_u[0, 1 + delay] = 1.0  # u_(k-delay) is what the plant receives
        d_u = np.zeros((1, 1))
    return control.ss(
        acl, bcl, np.vstack([c_tau, c_u]), np.vstack([np.zeros((1, 1)), d_u]),
        1.0 / gains.sample_rate_hz,
    )  # fmt: skip


def discrete_gain_table(
    k: ArrayLike,
    params: ActuatorParams | None = None,
    *,
    sample_rate_hz: float,
    delay_samples: int,
    q1: float = DEFAULT_Q1,
    q2: float = DEFAULT_Q2,
    r: float = DEFAULT_R,
    design: Literal["dlqr", "emulate"] = "dlqr",
) -> NDArray[np.float64]:
    """Rows ``[N1, N2, N_FF, M_1..M_delay]`` of :func:`discrete_lqr` at each stiffness.

    Examples
    --------
    >>> tab = discrete_gain_table([30.0, 300.0], sample_rate_hz=1e4, delay_samples=1)
    >>> tab.shape, bool(tab[0, 0] != tab[1, 0])
    ((2, 4), True)
    """
    kk = np.atleast_1d(np.asarray(k, dtype=float))
    if design != "dlqr":
        rows = [
            discrete_lqr(
                float(v), params, sample_rate_hz=sample_rate_hz, delay_samples=delay_samples,
                q1=q1, q2=q2, r=r, design=design,
            ).gains
            for v in kk
        ]  # fmt: skip
        return np.vstack(rows)
    # the same Riccati equation as control.dlqr, solved directly (one per grid point);
    # a study designs the same table many times, so tables are kept (read-only copies)
    p = params or ActuatorParams()
    q1, q2, r = _check_weights(q1, q2, r)
    rate, delay = _check_discrete_args(sample_rate_hz, delay_samples)
    for v in kk:
        check_stiffness(float(v))
    return _dlqr_table(tuple(float(v) for v in kk), p, rate, delay, q1, q2, r).copy()


@functools.lru_cache(maxsize=64)
def _dlqr_table(
    ks: tuple[float, ...],
    p: ActuatorParams,
    rate: float,
    delay: int,
    q1: float,
    q2: float,
    r: float,
) -> NDArray[np.float64]:
    qa = np.zeros((2 + delay, 2 + delay))
    qa[0, 0], qa[1, 1] = q1, q2
    ra = np.array([[r]])
    rows = []
    for v in ks:
        a, b = _delay_augmented(v, p, rate, delay)
        x = solve_discrete_are(a, b, qa, ra)
        gain = np.linalg.solve(ra + b.T @ x @ b, b.T @ x @ a).ravel()
        m = gain[2:]
        n_ff = gain[0] + p.gear_ratio / p.torque_constant_nm_per_a * (1.0 + float(np.sum(m)))
        rows.append(np.array([gain[0], gain[1], n_ff, *m]))
    return np.vstack(rows)


@dataclass(frozen=True)
class FractionFit:
    """``N2(k) = (a k + b) / (k + c)`` fitted to a gain table (Okken (2021), Eq 15)."""

    a: float
    b: float
    c: float
    max_rel_error: float
    rms_rel_error: float

    def __call__(self, k: ArrayLike) -> Any:
        """Evaluate the fit at stiffness ``k`` (Nm/rad), N2 in A s/Nm."""
        kk = np.asarray(k, dtype=float)
        return (self.a * kk + self.b) / (kk + self.c)

    def to_dict(self) -> dict[str, float]:
        """JSON-safe dict."""
        return {
            "a": self.a,
            "b": self.b,
            "c": self.c,
            "max_rel_error": self.max_rel_error,
            "rms_rel_error": self.rms_rel_error,
        }


def fit_fraction(k: ArrayLike, n2: ArrayLike) -> FractionFit:
    """Least-squares fit of ``N2 = (a k + b) / (k + c)`` to gains ``n2`` at stiffness ``k``.

    Starts from the linear least-squares solution of ``N2 (k + c) = a k + b`` and
    refines with :func:`scipy.optimize.least_squares` on the absolute error.

    Examples
    --------
    >>> k = np.linspace(30, 300, 50)
    >>> fit = fit_fraction(k, (0.002 * k + 0.4) / (k + 25))
    >>> round(fit.a, 6), round(fit.b, 6), round(fit.c, 4)
    (0.002, 0.4, 25.0)
    """
    kk = np.asarray(k, dtype=float)
    yy = np.asarray(n2, dtype=float)
    design = np.column_stack([kk, np.ones_like(kk), -yy])
    start, *_ = np.linalg.lstsq(design, yy * kk, rcond=None)
    scale = float(np.max(np.abs(yy)))

    def residual(theta: NDArray[np.float64]) -> NDArray[np.float64]:
        a, b, c = theta
        return ((a * kk + b) / (kk + c) - yy) / scale

    sol = least_squares(residual, start, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    a, b, c = (float(v) for v in sol.x)
    rel = ((a * kk + b) / (kk + c) - yy) / yy
    return FractionFit(a, b, c, float(np.max(np.abs(rel))), float(np.sqrt(np.mean(rel**2))))


def _loop_poles(
    k: NDArray[np.float64], n1: NDArray[np.float64], n2: NDArray[np.float64], p: ActuatorParams
) -> NDArray[np.complex128]:
    g, n, rm, rd, im, _ = p.as_array()
    alpha = n * n * k / im + g * n * k / im * n1
    beta = (rm + n * n * rd) / im + g * n * k / im * n2
    disc = np.sqrt((beta * beta - 4 * alpha).astype(complex))
    return np.column_stack([(-beta + disc) / 2, (-beta - disc) / 2])


@dataclass(frozen=True)
class GainSchedule:
    """LQR gains over a stiffness grid, a fraction fit of N2 and the scheduling rules."""

    stiffness_nm_per_rad: NDArray[np.float64]
    n1: NDArray[np.float64]
    n2: NDArray[np.float64]
    n_ff: NDArray[np.float64]
    poles: NDArray[np.complex128]
    fit: FractionFit
    q1: float
    q2: float
    r: float
    params: ActuatorParams
    stable: dict[str, bool]

    @property
    def n1_constant(self) -> float:
        """Mean N1 over the grid (N1 varies by less than 1e-6 relative)."""
        return float(np.mean(self.n1))

    @property
    def k_range(self) -> tuple[float, float]:
        """Stiffness grid limits in Nm/rad."""
        return float(self.stiffness_nm_per_rad[0]), float(self.stiffness_nm_per_rad[-1])

    def gains(
        self, k: ArrayLike, method: Literal["fraction", "table", "exact"] = "fraction"
    ) -> tuple[Any, Any, Any]:
        """Scheduled ``(N1, N2, N_FF)`` at stiffness ``k``.

        Outside the grid the stiffness is held at the nearest grid edge and a
        :class:`ScheduleRangeWarning` is issued.

        Examples
        --------
        >>> s = gain_schedule(30.0, 300.0, points=28)
        >>> n1, n2, nff = s.gains(100.0, "exact")
        >>> round(float(n2), 7) == round(float(lqr(100.0, analyse=False).n2), 7)
        True
        """
        if method not in SCHEDULE_METHODS:
            raise input_error(
                "schedule_method", f"be one of {list(SCHEDULE_METHODS)}", method, cls=ControlError
            )
        kk = np.asarray(k, dtype=float)
        lo, hi = self.k_range
        held = np.clip(kk, lo, hi)
        if np.any(held != kk):
            warnings.warn(
                f"stiffness {float(np.min(kk)):.4g}..{float(np.max(kk)):.4g} Nm/rad is outside "
                f"the schedule grid {lo:.4g}..{hi:.4g} Nm/rad; the nearest gain is held",
                ScheduleRangeWarning,
                stacklevel=2,
            )
        if method == "exact":
            n1, n2 = lqr_gains(held, self.params, self.q1, self.q2, self.r)
        else:
            # N1 does not depend on k (module docstring): the table and fraction
            # schedules hold its grid mean, as Okken (2021) sets M1 = 0.
            n1 = np.full(held.shape, self.n1_constant)
            if method == "table":
                n2 = np.interp(held, self.stiffness_nm_per_rad, self.n2)
            else:
                n2 = self.fit(held)
        n_ff = n1 + self.params.gear_ratio / self.params.torque_constant_nm_per_a
        if kk.ndim == 0:
            return float(n1), float(n2), float(n_ff)
        return n1, n2, n_ff

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "stiffness_nm_per_rad": self.stiffness_nm_per_rad.tolist(),
            "n1": self.n1.tolist(),
            "n2": self.n2.tolist(),
            "n_ff": self.n_ff.tolist(),
            "fraction_n2": np.asarray(self.fit(self.stiffness_nm_per_rad)).tolist(),
            "poles": [_complex_list(row) for row in self.poles],
            "fit": self.fit.to_dict(),
            "n1_relative_variation": _relative_spread(self.n1),
            "stable": dict(self.stable),
            "all_stable": all(self.stable.values()),
            "q1": self.q1,
            "q2": self.q2,
            "r": self.r,
            "params": self.params.to_dict(),
        }


def gain_schedule(
    k_min: float = 30.0,
    k_max: float = 300.0,
    *,
    points: int = 271,
    params: ActuatorParams | None = None,
    q1: float = DEFAULT_Q1,
    q2: float = DEFAULT_Q2,
    r: float = DEFAULT_R,
) -> GainSchedule:
    """LQR gains over a stiffness grid with the fraction fit of N2.

    Parameters
    ----------
    k_min, k_max : float
        Stiffness grid limits in Nm/rad (0 < k_min < k_max).
    points : int
        Grid points (default 271: 1 Nm/rad steps over 30..300, as Okken (2021)).
    params : ActuatorParams, optional
        Actuator parameters.
    q1, q2, r : float
        LQR weights.

    Returns
    -------
    GainSchedule

    Raises
    ------
    ControlError
        Bad grid or weights, or a scheduled closed loop that is not stable.

    Examples
    --------
    >>> s = gain_schedule()
    >>> round(s.fit.a, 5), round(s.fit.c, 1), s.stable["fraction"]
    (0.00247, 29.0, True)
    """
    k_min = check_stiffness(k_min, "k_min_nm_per_rad")
    k_max = check_stiffness(k_max, "k_max_nm_per_rad")
    if k_max <= k_min:
        raise input_error(
            "k_max_nm_per_rad",
            f"be larger than k_min_nm_per_rad ({k_min:g})",
            k_max,
            cls=ControlError,
        )
    if (
        isinstance(points, bool)
        or not isinstance(points, int | np.integer)
        or not (4 <= points <= 100_000)
    ):
        raise input_error("points", "be an integer in 4..100000", points, cls=ControlError)
    q1, q2, r = _check_weights(q1, q2, r)
    p = params or ActuatorParams()
    k = np.linspace(k_min, k_max, int(points))
    n1, n2 = lqr_gains(k, p, q1, q2, r)
    n_ff = n1 + p.gear_ratio / p.torque_constant_nm_per_a
    fit = fit_fraction(k, n2)
    poles = _loop_poles(k, n1, n2, p)
    # every scheduled loop: at the grid and between grid points (a 4x finer grid)
    fine = np.linspace(k_min, k_max, 4 * int(points))
    fine_n1, fine_n2 = lqr_gains(fine, p, q1, q2, r)
    stable = {
        "exact": bool(np.all(_loop_poles(fine, fine_n1, fine_n2, p).real < 0)),
        "table": bool(
            np.all(_loop_poles(fine, np.interp(fine, k, n1), np.interp(fine, k, n2), p).real < 0)
        ),
        "fraction": bool(
            np.all(_loop_poles(fine, np.full_like(fine, np.mean(n1)), fit(fine), p).real < 0)
        ),
    }
    if not all(stable.values()):
        bad = [m for m, ok in stable.items() if not ok]
        raise ControlError(
            f"The {', '.join(bad)} gain schedule gives an unstable closed loop over "
            f"{k_min:g}..{k_max:g} Nm/rad.",
            field="schedule_method",
            value=bad,
        )
    return GainSchedule(k, n1, n2, n_ff, poles, fit, q1, q2, r, p, stable)


@dataclass(frozen=True)
class Controller:
    """A torque controller to simulate.

    Parameters
    ----------
    kind : {"lqr", "scheduled"}
        Fixed-gain LQR designed at ``stiffness_nm_per_rad``, or gain-scheduled LQR whose
        stiffness is inferred from the measured deflection through ``model_spring``
        (default: the plant's own spring model).
    stiffness_nm_per_rad : float, optional
        Design stiffness of a fixed LQR.
    schedule_method : {"fraction", "table", "exact"}
        How a scheduled controller maps stiffness to N2.
    k_min_nm_per_rad, k_max_nm_per_rad, schedule_points :
        The schedule grid.
    q1, q2, r : float
        LQR weights.
    sample_rate_hz : float, optional
        Loop rate of a discrete-time controller: the state is sampled and the current
        held (zero-order hold) for one period; None for a continuous-time controller.
    discretisation : {"emulate", "dlqr"}
        ``emulate``: the continuous-time LQR gains, sampled (Okken (2021)'s design);
        ``dlqr``: :func:`discrete_lqr` on the ZOH-discretised plant at the loop rate with
        the delay as extra states, every gain (N1, N2, N_FF, M_j) scheduled.
    delay_samples : int
        Computation delay: the current computed at a sample is applied that many
        samples later (0..10).
    torque_rate_estimator : {"measured", "difference"}
        dtau/dt measured (ideal), or estimated from the (quantised) deflection by a
        difference through a first-order low-pass at ``estimator_cutoff_hz`` (default
        a fifth of the loop rate).
    encoder_counts_per_rev : int, optional
        Deflection quantisation: counts per revolution of the deflection measurement.
    load_cell_noise_nm : float, optional
        Standard deviation of Gaussian noise on the measured torque in Nm.
    noise_seed : int
        Seed of the noise.
    current_limit_a : float, optional
        Symmetric saturation of the commanded current.
    model_spring : Spring, optional
        The spring model the scheduled controller uses to infer stiffness from the
        measured deflection; None (default) uses the plant's own spring, so on a linear
        plant the schedule sees that plant's stiffness (as in Okken (2021), Fig. 21).

    Examples
    --------
    >>> parse_controller("lqr:30").label
    'LQR k=30'
    """

    kind: Literal["lqr", "scheduled"] = "scheduled"
    stiffness_nm_per_rad: float | None = None
    schedule_method: Literal["fraction", "table", "exact"] = "fraction"
    k_min_nm_per_rad: float = 30.0
    k_max_nm_per_rad: float = 300.0
    schedule_points: int = 271
    q1: float = DEFAULT_Q1
    q2: float = DEFAULT_Q2
    r: float = DEFAULT_R
    sample_rate_hz: float | None = None
    current_limit_a: float | None = None
    model_spring: Spring | None = None
    discretisation: Literal["emulate", "dlqr"] = "emulate"
    delay_samples: int = 0
    torque_rate_estimator: Literal["measured", "difference"] = "measured"
    estimator_cutoff_hz: float | None = None
    encoder_counts_per_rev: int | None = None
    load_cell_noise_nm: float | None = None
    noise_seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in ("lqr", "scheduled"):
            raise input_error("controller", "be 'lqr' or 'scheduled'", self.kind, cls=ControlError)
        if self.kind == "lqr":
            if self.stiffness_nm_per_rad is None:
                raise input_error(
                    "stiffness_nm_per_rad", "be given for a fixed LQR", None, cls=ControlError
                )
            k = check_stiffness(self.stiffness_nm_per_rad)
            if not LQR_STIFFNESS_RANGE[0] <= k <= LQR_STIFFNESS_RANGE[1]:  # beyond: overflow
                raise input_error(
                    "stiffness_nm_per_rad", "be in 1e-3..1e6 Nm/rad for a fixed LQR", k,
                    allowed="[0.001, 1e6]", cls=ControlError,
                )  # fmt: skip
            object.__setattr__(self, "stiffness_nm_per_rad", k)
        if self.kind == "scheduled":  # the schedule's range, before a grid is made of it
            k_min = check_stiffness(self.k_min_nm_per_rad, "k_min_nm_per_rad")
            k_max = check_stiffness(self.k_max_nm_per_rad, "k_max_nm_per_rad")
            if k_max <= k_min:
                raise input_error(
                    "k_max_nm_per_rad", f"be larger than k_min_nm_per_rad ({k_min:g})", k_max,
                    allowed=f"({k_min:g}, inf)", cls=ControlError,
                )  # fmt: skip
        if self.schedule_method not in SCHEDULE_METHODS:
            raise input_error(
                "schedule_method",
                f"be one of {list(SCHEDULE_METHODS)}",
                self.schedule_method,
                cls=ControlError,
            )
        _check_weights(self.q1, self.q2, self.r)
        for name in ("sample_rate_hz", "current_limit_a"):
            value = getattr(self, name)
            if value is not None:
                try:
                    v = float(value)
                except (TypeError, ValueError):
                    raise input_error(name, "be a number", value, cls=ControlError) from None
                if not math.isfinite(v) or v <= 0:
                    raise input_error(
                        name,
                        "be in 10..1e7 Hz (or null)"
                        if name == "sample_rate_hz"
                        else "be a finite number larger than 0 (or null)",
                        value,
                        cls=ControlError,
                    )
                object.__setattr__(self, name, v)
        if self.sample_rate_hz is not None and not (10.0 <= self.sample_rate_hz <= 1e7):
            raise input_error(
                "sample_rate_hz", "be in 10..1e7 Hz", self.sample_rate_hz, cls=ControlError
            )
        self._check_discrete()

    def _check_discrete(self) -> None:
        if self.discretisation not in ("emulate", "dlqr"):
            raise input_error(
                "discretisation", "be 'emulate' or 'dlqr'", self.discretisation, cls=ControlError
            )
        if self.torque_rate_estimator not in ("measured", "difference"):
            raise input_error(
                "torque_rate_estimator",
                "be 'measured' or 'difference'",
                self.torque_rate_estimator,
                cls=ControlError,
            )
        d = self.delay_samples
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or not 0 <= d <= 10:
            raise input_error("delay_samples", "be an integer in 0..10", d, cls=ControlError)
        object.__setattr__(self, "delay_samples", int(d))
        discrete_only = {
            "discretisation": self.discretisation != "emulate",
            "delay_samples": self.delay_samples > 0,
            "torque_rate_estimator": self.torque_rate_estimator != "measured",
        }
        for name, used in discrete_only.items():
            if used and self.sample_rate_hz is None:
                raise input_error(
                    "sample_rate_hz",
                    f"be given (a discrete controller) when {name} is {getattr(self, name)!r}",
                    None,
                    cls=ControlError,
                )
        for name in ("estimator_cutoff_hz", "load_cell_noise_nm"):
            value = getattr(self, name)
            if value is not None:
                try:
                    v = float(value)
                except (TypeError, ValueError):
                    raise input_error(name, "be a number", value, cls=ControlError) from None
                strict = name == "estimator_cutoff_hz"  # a noise of 0 is no noise
                if not math.isfinite(v) or v < 0 or (v == 0 and strict):
                    need = "a finite number > 0" if strict else "a finite number >= 0"
                    raise input_error(name, f"be {need} (or null)", value, cls=ControlError)
                object.__setattr__(self, name, v)
        c = self.encoder_counts_per_rev
        if c is not None and (
            isinstance(c, bool) or not isinstance(c, int | np.integer) or not 4 <= c <= 2**40
        ):
            raise input_error(
                "encoder_counts_per_rev", "be an integer in 4..2^40 (or null)", c,
                cls=ControlError,
            )  # fmt: skip
        seed = self.noise_seed
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise input_error("noise_seed", "be an integer >= 0", seed, cls=ControlError)

    @property
    def discrete(self) -> bool:
        """Whether the controller samples (``sample_rate_hz`` given)."""
        return self.sample_rate_hz is not None

    @property
    def label(self) -> str:
        """Short name, e.g. ``LQR k=30`` or ``gain-scheduled LQR``."""
        if self.kind == "lqr":
            return f"LQR k={self.stiffness_nm_per_rad:g}"
        return "gain-scheduled LQR"

    @property
    def code(self) -> str:
        """The command-line form: ``lqr:30`` or ``scheduled``."""
        return f"lqr:{self.stiffness_nm_per_rad:g}" if self.kind == "lqr" else "scheduled"

    def schedule(self, params: ActuatorParams) -> GainSchedule:
        """The gain schedule of this controller for the given actuator."""
        return gain_schedule(
            self.k_min_nm_per_rad,
            self.k_max_nm_per_rad,
            points=self.schedule_points,
            params=params,
            q1=self.q1,
            q2=self.q2,
            r=self.r,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "kind": self.kind,
            "code": self.code,
            "label": self.label,
            "stiffness_nm_per_rad": self.stiffness_nm_per_rad,
            "schedule_method": self.schedule_method,
            "k_min_nm_per_rad": self.k_min_nm_per_rad,
            "k_max_nm_per_rad": self.k_max_nm_per_rad,
            "schedule_points": self.schedule_points,
            "q1": self.q1,
            "q2": self.q2,
            "r": self.r,
            "sample_rate_hz": self.sample_rate_hz,
            "current_limit_a": self.current_limit_a,
            "model_spring": None if self.model_spring is None else self.model_spring.label,
            "discretisation": self.discretisation,
            "delay_samples": self.delay_samples,
            "torque_rate_estimator": self.torque_rate_estimator,
            "estimator_cutoff_hz": self.estimator_cutoff_hz,
            "encoder_counts_per_rev": self.encoder_counts_per_rev,
            "load_cell_noise_nm": self.load_cell_noise_nm,
            "noise_seed": self.noise_seed,
        }


def parse_controller(text: str, **options: Any) -> Controller:
    """Parse ``lqr:K`` or ``scheduled`` (``scheduled:fraction|table|exact``).

    Examples
    --------
    >>> parse_controller("scheduled:table").schedule_method
    'table'
    """
    spec = str(text).strip().lower()
    head, _, tail = spec.partition(":")
    if head == "lqr":
        lo, hi = LQR_STIFFNESS_RANGE
        try:
            k = float(tail)
        except ValueError:
            k = math.nan
        if not lo <= k <= hi:  # named as given: there is no stiffness field beside it
            span = f"{lo:g}..{hi:g}".replace("e+0", "e")
            raise input_error(
                "controller", f"be lqr:K with K in {span} Nm/rad, or scheduled", text,
                allowed=f"lqr:K with K in [{span.replace('..', ', ')}], or "
                "scheduled[:fraction|table|exact]", cls=ControlError,
            )  # fmt: skip
        return Controller(kind="lqr", stiffness_nm_per_rad=k, **options)
    if head in ("scheduled", "gs", "gain-scheduled"):
        if tail and tail not in SCHEDULE_METHODS:
            raise input_error(
                "controller", f"be scheduled[:{'|'.join(SCHEDULE_METHODS)}] or lqr:K", text,
                cls=ControlError,
            )  # fmt: skip
        if tail:
            options["schedule_method"] = tail
        return Controller(kind="scheduled", **options)
    raise input_error(
        "controller",
        "be lqr:K (K in Nm/rad) or scheduled[:fraction|table|exact]",
        text,
        cls=ControlError,
    )
