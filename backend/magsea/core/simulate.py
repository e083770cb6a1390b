"""The fast closed-loop simulator and the scenarios of Okken (2021), §V.

One compiled (numba) fixed-step 4th-order Runge-Kutta loop integrates plant and
controller together. Every spring is a piecewise polynomial (:class:`Spring`), every
controller a set of scalars (fixed gains, or a schedule: fraction fit, lookup table or
the closed-form LQR per step), every scenario a reference and a load motion computed
analytically from time, so one compiled function covers the 3 plants x 3 controllers
x 3 scenarios and is cached on disk after its first compilation.

* A continuous-time controller is evaluated at every Runge-Kutta stage (the 20-sim
  model of Okken (2021)); a discrete-time controller samples the state every
  ``1 / sample_rate_hz`` and holds the current (zero-order hold).
* The step size is chosen from the fastest closed-loop pole over the spring's
  stiffness range (``|lambda| dt <= 0.05``), and for a sweep from ``dt <= 1 / (50 f1)``,
  unless given.
* :func:`reference_rhs` is an independent pure-Python right-hand side of the same
  closed loop, for tight-tolerance reference solutions with :func:`scipy.integrate.solve_ivp`.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray

from magsea.core.actuator import ActuatorParams, Plant, Spring, electrical
from magsea.core.control import (
    Controller,
    ScheduleRangeWarning,
    _closed_form_gains,
    _loop_poles,
    closed_loop,
    lqr_gains,
)
from magsea.core.response import (
    FrequencyResponse,
    estimate_sweep_response,
    json_float,
    step_metrics,
    sweep_frequency,
    sweep_phase,
)
from magsea.errors import ControlError, input_error

__all__ = [
    "Scenario",
    "SimulationResult",
    "choose_step",
    "linear_closed_loop",
    "parse_plant",
    "parse_scenario",
    "reference_rhs",
    "simulate",
]

SERIES = (
    "time_s",
    "torque_nm",
    "torque_rate_nm_per_s",
    "reference_nm",
    "current_a",
    "deflection_rad",
    "stiffness_nm_per_rad",
    "n2_a_s_per_nm",
    "load_angle_rad",
    "load_velocity_rad_per_s",
    "motor_speed_rad_per_s",
)
MAX_STEPS = 200_000_000
MAX_RECORD = 20_000_000  # recorded samples (11 channels of float64: 1.8 GB)
ACCURACY = 0.05  # |lambda| * dt for oscillatory closed-loop poles
REAL_POLE_ACCURACY = 0.25  # |lambda| * dt for real (non-oscillating, fast-decaying) poles


# --------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class Scenario:
    """A simulation scenario (Okken (2021), §V-B..V-D).

    Parameters
    ----------
    kind : {"step", "tracking", "transparency"}
        ``step``: reference ``tau0 -> tau1`` at t = 0 from rest in equilibrium at tau0.
        ``tracking``: ``tau_ref = offset + amplitude sin(phi(t))``, swept sine, load fixed.
        ``transparency``: constant ``tau_ref = offset``, the load velocity is forced with
        ``load_velocity_amplitude sin(phi(t))``.
    tau0_nm, tau1_nm : float
        Step levels.
    offset_nm, amplitude_nm : float
        Offset (tracking and transparency setpoint) and tracking amplitude.
    f0_hz, f1_hz : float
        Sweep start and end frequency.
    duration_s : float, optional
        Simulated time (default 0.02 s for a step, 100 s for a sweep).
    sweep : {"log", "linear"}
        Sweep law.
    load_velocity_amplitude_rad_per_s : float
        Amplitude of the forced load velocity (transparency).

    Examples
    --------
    >>> parse_scenario("step:4.5:5.5").tau1_nm
    5.5
    """

    kind: Literal["step", "tracking", "transparency"] = "step"
    tau0_nm: float = 0.0
    tau1_nm: float = 1.0
    offset_nm: float = 0.0
    amplitude_nm: float = 1.0
    f0_hz: float = 1.0
    f1_hz: float = 1000.0
    duration_s: float | None = None
    sweep: Literal["log", "linear"] = "log"
    load_velocity_amplitude_rad_per_s: float = 0.1

    def __post_init__(self) -> None:
        if self.kind not in ("step", "tracking", "transparency"):
            raise input_error("scenario", "be 'step', 'tracking' or 'transparency'", self.kind)
        for name in (
            "tau0_nm",
            "tau1_nm",
            "offset_nm",
            "amplitude_nm",
            "f0_hz",
            "f1_hz",
            "load_velocity_amplitude_rad_per_s",
        ):
            value = getattr(self, name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise input_error(name, "be a number", value) from None
            if not math.isfinite(v):
                raise input_error(name, "be finite", value)
            object.__setattr__(self, name, v)
        if self.kind == "step" and self.tau0_nm == self.tau1_nm:
            raise input_error("tau1_nm", f"differ from tau0_nm ({self.tau0_nm:g})", self.tau1_nm)
        if self.kind != "step":
            if not 0 < self.f0_hz < self.f1_hz:
                raise input_error("f1_hz", f"be larger than f0_hz ({self.f0_hz:g}) > 0", self.f1_hz)
            if self.f1_hz > 20_000:
                raise input_error("f1_hz", "be at most 20000 Hz", self.f1_hz)
            if self.sweep not in ("log", "linear"):
                raise input_error("sweep", "be 'log' or 'linear'", self.sweep)
        if self.kind == "tracking" and self.amplitude_nm <= 0:
            raise input_error("amplitude_nm", "be larger than 0", self.amplitude_nm)
        if self.kind == "transparency" and self.load_velocity_amplitude_rad_per_s <= 0:
            raise input_error(
                "load_velocity_amplitude_rad_per_s",
                "be larger than 0",
                self.load_velocity_amplitude_rad_per_s,
            )
        if self.duration_s is not None:
            try:
                d = float(self.duration_s)
            except (TypeError, ValueError):
                raise input_error("duration_s", "be a number", self.duration_s) from None
            if not (math.isfinite(d) and 0 < d <= 10_000):
                raise input_error("duration_s", "be in (0, 10000] s", self.duration_s)
            object.__setattr__(self, "duration_s", d)

    @property
    def duration(self) -> float:
        """Simulated time in s."""
        if self.duration_s is not None:
            return float(self.duration_s)
        return 0.02 if self.kind == "step" else 100.0

    @property
    def initial_torque_nm(self) -> float:
        """The torque held at t = 0."""
        return self.tau0_nm if self.kind == "step" else self.offset_nm

    @property
    def code(self) -> str:
        """Command-line form."""
        if self.kind == "step":
            return f"step:{self.tau0_nm:g}:{self.tau1_nm:g}"
        return f"{self.kind}:{self.offset_nm:g}"

    def as_array(self) -> NDArray[np.float64]:
        """Scenario parameters for the compiled loop."""
        kind = {"step": 0, "tracking": 1, "transparency": 2}[self.kind]
        level = self.tau1_nm if self.kind == "step" else self.offset_nm
        return np.array(
            [
                kind,
                level,
                self.amplitude_nm,
                self.f0_hz,
                self.f1_hz,
                self.duration,
                1.0 if self.sweep == "log" else 0.0,
                self.load_velocity_amplitude_rad_per_s,
            ]
        )

    def signals(self, t: float) -> tuple[float, float, float]:
        """Reference (Nm), load velocity (rad/s) and load acceleration (rad/s^2) at t."""
        if self.kind == "step":
            return self.tau1_nm, 0.0, 0.0
        ph = float(sweep_phase(t, self.f0_hz, self.f1_hz, self.duration, self.sweep))
        if self.kind == "tracking":
            return self.offset_nm + self.amplitude_nm * math.sin(ph), 0.0, 0.0
        f = float(sweep_frequency(t, self.f0_hz, self.f1_hz, self.duration, self.sweep))
        amp = self.load_velocity_amplitude_rad_per_s
        return self.offset_nm, amp * math.sin(ph), amp * math.cos(ph) * 2 * math.pi * f

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "kind": self.kind,
            "code": self.code,
            "tau0_nm": self.tau0_nm,
            "tau1_nm": self.tau1_nm,
            "offset_nm": self.offset_nm,
            "amplitude_nm": self.amplitude_nm,
            "f0_hz": self.f0_hz,
            "f1_hz": self.f1_hz,
            "duration_s": self.duration,
            "sweep": self.sweep,
            "load_velocity_amplitude_rad_per_s": self.load_velocity_amplitude_rad_per_s,
        }


def parse_scenario(text: str, **options: Any) -> Scenario:
    """Parse ``step:TAU0:TAU1``, ``tracking:OFFSET`` or ``transparency:SETPOINT``.

    Examples
    --------
    >>> parse_scenario("transparency:9").offset_nm
    9.0
    """
    parts = str(text).strip().lower().split(":")
    try:
        values = [float(v) for v in parts[1:]]
    except ValueError:
        values = None
    if values is not None:
        if parts[0] == "step" and len(values) == 2:
            return Scenario("step", tau0_nm=values[0], tau1_nm=values[1], **options)
        if parts[0] in ("tracking", "transparency") and len(values) <= 1:
            offset = values[0] if values else 0.0
            return Scenario(parts[0], offset_nm=offset, **options)  # type: ignore[arg-type]
    raise input_error(
        "scenario", "be step:TAU0:TAU1, tracking:OFFSET or transparency:SETPOINT (Nm)", text
    )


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


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _spring_eval(
    x: float, bp: NDArray[np.float64], c: NDArray[np.float64], inv_h: float
) -> tuple[float, float]:
    """Torque and stiffness of a piecewise polynomial, extended linearly at the ends.

    ``c`` holds one interval per row (``Spring.coefficients.T``), highest power first.
    ``inv_h > 0`` marks equally spaced breakpoints (1 / spacing): the interval is then
    found by one multiplication instead of a binary search.
    """
    m = bp.size - 1
    if x <= bp[0]:
        i = 0
        xc = bp[0]
    elif x >= bp[m]:
        i = m - 1
        xc = bp[m]
    else:
        if inv_h > 0.0:
            i = min(int((x - bp[0]) * inv_h), m - 1)
        else:
            lo = 0
            hi = m
            while hi - lo > 1:
                mid = (lo + hi) >> 1
                if bp[mid] <= x:
                    lo = mid
                else:
                    hi = mid
            i = lo
        xc = x
    dx = xc - bp[i]
    if c.shape[1] == 4:  # cubic pieces (splines): unrolled
        c0, c1, c2, c3 = c[i, 0], c[i, 1], c[i, 2], c[i, 3]
        v = ((c0 * dx + c1) * dx + c2) * dx + c3
        d = (3.0 * c0 * dx + 2.0 * c1) * dx + c2
        return v + d * (x - xc), d
    v = c[i, 0]
    d = 0.0
    for j in range(1, c.shape[1]):
        d = d * dx + v
        v = v * dx + c[i, j]
    return v + d * (x - xc), d


def _uniform_inverse_spacing(bp: NDArray[np.float64]) -> float:
    """``1 / spacing`` if the breakpoints are equally spaced, else 0."""
    h = np.diff(bp)
    if h.size and np.all(np.abs(h - h.mean()) <= 1e-9 * h.mean()):
        return float(1.0 / h.mean())
    return 0.0


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _signals(
    t: float,
    kind: int,
    level: float,
    amp: float,
    f0: float,
    f1: float,
    dur: float,
    log_sweep: bool,
    vamp: float,
    growth: float,
) -> tuple[float, float, float]:
    """Reference, load velocity and load acceleration at time t.

    ``growth`` is ``exp(log(f1/f0) t / dur)`` of a log sweep if the caller has it (> 0).
    """
    if kind == 0:
        return level, 0.0, 0.0
    if log_sweep:
        lam = math.log(f1 / f0)
        e = growth if growth > 0.0 else math.exp(lam * t / dur)
        ph = 2.0 * math.pi * f0 * dur / lam * (e - 1.0)
        f = f0 * e
    else:
        ph = 2.0 * math.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / dur)
        f = f0 + (f1 - f0) * t / dur
    if kind == 1:
        return level + amp * math.sin(ph), 0.0, 0.0
    return level, vamp * math.sin(ph), vamp * math.cos(ph) * 2.0 * math.pi * f


@njit(cache=True, nogil=True, fastmath={"contract"})
def _run(
    linear: bool,
    k_lin: float,
    pp: NDArray[np.float64],
    sp_x: NDArray[np.float64],
    sp_c: NDArray[np.float64],
    cf: NDArray[np.float64],
    tab_k: NDArray[np.float64],
    tab_n2: NDArray[np.float64],
    mod_x: NDArray[np.float64],
    mod_c: NDArray[np.float64],
    same_model: bool,
    sp_inv_h: float,
    mod_inv_h: float,
    sc: NDArray[np.float64],
    state0: NDArray[np.float64],
    dt: float,
    n_steps: int,
    hold_every: int,
    rec_every: int,
) -> tuple[NDArray[np.float64], int, float]:
    """Integrate; return the record (11 x n_rec), schedule clamps and max |deflection|.

    Everything is unpacked into scalars and the four Runge-Kutta stages run in one
    loop body, so the compiled code passes no arrays between functions per step.
    """
    g, n, rm, rd, im = pp[0], pp[1], pp[2], pp[3], pp[4]
    scheduled = cf[0] > 0.5
    n1_fix, n2_fix, lim = cf[1], cf[2], cf[3]
    method = int(cf[4])
    fa, fb, fc, k_lo, k_hi, q1, q2, rw = cf[5], cf[6], cf[7], cf[8], cf[9], cf[10], cf[11], cf[12]
    kind = int(sc[0])
    level, amp, f0, f1, dur = sc[1], sc[2], sc[3], sc[4], sc[5]
    log_sweep = sc[6] > 0.5
    vamp = sc[7]
    n_over_g = n / g
    inv_im = 1.0 / im
    half_dt = 0.5 * dt
    sixth_dt = dt / 6.0
    inv_k_lin = 1.0 / k_lin
    a_u = g * n * k_lin / im
    a_tau = n * n * k_lin / im
    a_rate = (rm + n * n * rd) / im
    a_v = rm * k_lin / im
    n_rec = n_steps // rec_every + 1
    rec = np.empty((11, n_rec))
    x0, x1, q = state0[0], state0[1], state0[2]
    continuous = hold_every == 0
    u_hold = 0.0
    n2_hold = n2_fix
    clamps = 0
    max_defl = 0.0
    j = 0
    blown = False
    hold_count = 0
    rec_count = 0
    # signals at t (carried from the previous step's t + dt), t + dt/2 and t + dt
    ref_a, v_a, acc_a = _signals(0.0, kind, level, amp, f0, f1, dur, log_sweep, vamp, 0.0)
    # log sweep: exp(lam t / dur) by recurrence, recomputed exactly every 1024 steps
    lam_dt = math.log(f1 / f0) / dur * dt if (kind != 0 and log_sweep) else 0.0
    r_half = math.exp(0.5 * lam_dt)
    r_full = math.exp(lam_dt)
    growth = 1.0
    ref_b, v_b, acc_b = ref_a, v_a, acc_a
    ref_c, v_c, acc_c = ref_a, v_a, acc_a
    for i in range(n_steps + 1):
        t = i * dt
        if i > 0:
            ref_a, v_a, acc_a = ref_c, v_c, acc_c
        if i < n_steps:
            if (i & 1023) == 0:
                growth = math.exp(lam_dt * i)
            g_b = growth * r_half if log_sweep else 0.0
            g_c = growth * r_full if log_sweep else 0.0
            growth = growth * r_full
            ref_b, v_b, acc_b = _signals(
                t + 0.5 * dt, kind, level, amp, f0, f1, dur, log_sweep, vamp, g_b
            )
            ref_c, v_c, acc_c = _signals(
                t + dt, kind, level, amp, f0, f1, dur, log_sweep, vamp, g_c
            )
        hold_now = False
        if not continuous:
            hold_now = hold_count == 0
            hold_count += 1
            if hold_count == hold_every:
                hold_count = 0
        rec_now = rec_count == 0
        rec_count += 1
        if rec_count == rec_every:
            rec_count = 0
        # Runge-Kutta stages in scalars: the previous stage's derivative (p*) and the
        # weighted sum (w*) stay in registers
        p0 = p1 = pq = 0.0
        w0 = w1 = wq = 0.0
        for s in range(4):
            if s == 0:
                y0, y1, yq = x0, x1, q
                ref, v, acc = ref_a, v_a, acc_a
            elif s < 3:
                y0 = x0 + half_dt * p0
                y1 = x1 + half_dt * p1
                yq = q + half_dt * pq
                ref, v, acc = ref_b, v_b, acc_b
            else:
                y0 = x0 + dt * p0
                y1 = x1 + dt * p1
                yq = q + dt * pq
                ref, v, acc = ref_c, v_c, acc_c
            if linear:
                tau, dtau, delta, k = y0, y1, y0 * inv_k_lin, k_lin
            else:
                delta = n * y0 - yq
                tau, k = _spring_eval(delta, sp_x, sp_c, sp_inv_h)
                dtau = k * (n * y1 - v)
            if continuous or s == 0:
                n1, n2 = n1_fix, n2_fix
                outside = False
                if scheduled:
                    if same_model:
                        k_est = k
                    else:
                        _, k_est = _spring_eval(delta, mod_x, mod_c, mod_inv_h)
                    kh = min(max(k_est, k_lo), k_hi)
                    outside = kh != k_est
                    if method == 0:
                        n2 = (fa * kh + fb) / (kh + fc)
                    elif method == 1:
                        n2 = np.interp(kh, tab_k, tab_n2)
                    else:
                        n1, n2 = _closed_form_gains(kh, g, n, rm, rd, im, q1, q2, rw)
                u = (n1 + n_over_g) * ref - n1 * tau - n2 * dtau
                if u > lim:
                    u = lim
                elif u < -lim:
                    u = -lim
                if s == 0:
                    if continuous:
                        if outside and i < n_steps:
                            clamps += 1
                    elif hold_now:
                        u_hold = u
                        n2_hold = n2
                        if outside:
                            clamps += 1
                    if rec_now:
                        rec[0, j] = t
                        rec[1, j] = tau
                        rec[2, j] = dtau
                        rec[3, j] = ref
                        rec[4, j] = u if continuous else u_hold
                        rec[5, j] = delta
                        rec[6, j] = k
                        rec[7, j] = n2 if continuous else n2_hold
                        rec[8, j] = yq
                        rec[9, j] = v
                        rec[10, j] = y1 if not linear else (dtau / k_lin + v) / n
                        j += 1
                        if not abs(tau) < 1e12:  # diverged (or NaN): stop, rest is NaN
                            blown = True
                            break
                    if abs(delta) > max_defl:
                        max_defl = abs(delta)
                    if i == n_steps:
                        break
            if not continuous:
                u = u_hold
            if linear:
                acc1 = a_u * u - a_tau * y0 - a_rate * y1 - a_v * v - k_lin * acc
            else:
                acc1 = (g * u - n * tau - rm * y1 - n * rd * (n * y1 - v)) * inv_im
            p0, p1, pq = y1, acc1, v
            if s == 0 or s == 3:
                w0 += y1
                w1 += acc1
                wq += v
            else:
                w0 += 2.0 * y1
                w1 += 2.0 * acc1
                wq += 2.0 * v
        if i == n_steps or blown:
            break
        x0 += sixth_dt * w0
        x1 += sixth_dt * w1
        q += sixth_dt * wq
    if blown:
        rec[:, j:] = np.nan
    return rec, clamps, max_defl


# --------------------------------------------------------------------------- set-up


@dataclass(frozen=True)
class _Setup:
    cf: NDArray[np.float64]
    tab_k: NDArray[np.float64]
    tab_n2: NDArray[np.float64]
    model: Spring
    grid: tuple[float, float]


def _setup(plant: Plant, controller: Controller) -> _Setup:
    p = plant.params
    limit = math.inf if controller.current_limit_a is None else float(controller.current_limit_a)
    model = controller.model_spring or plant.spring
    if controller.kind == "lqr":
        n1, n2 = lqr_gains(
            float(controller.stiffness_nm_per_rad or 0.0),
            p,
            controller.q1,
            controller.q2,
            controller.r,
        )
        cf = np.array(
            [
                0.0,
                float(n1),
                float(n2),
                limit,
                0,
                0,
                0,
                0,
                0,
                0,
                controller.q1,
                controller.q2,
                controller.r,
            ]
        )
        return _Setup(cf, np.zeros(2), np.zeros(2), model, (0.0, 0.0))
    sched = controller.schedule(p)
    method = {"fraction": 0, "table": 1, "exact": 2}[controller.schedule_method]
    lo, hi = sched.k_range
    cf = np.array(
        [
            1.0,
            sched.n1_constant,
            0.0,
            limit,
            method,
            sched.fit.a,
            sched.fit.b,
            sched.fit.c,
            lo,
            hi,
            controller.q1,
            controller.q2,
            controller.r,
        ]
    )
    return _Setup(cf, sched.stiffness_nm_per_rad.copy(), sched.n2.copy(), model, (lo, hi))


def _gains_at(setup: _Setup, plant: Plant, k: NDArray[np.float64]) -> tuple[Any, Any]:
    cf = setup.cf
    if cf[0] < 0.5:
        return np.full_like(k, cf[1]), np.full_like(k, cf[2])
    p = plant.params
    kh = np.clip(k, setup.grid[0], setup.grid[1])
    method = int(cf[4])
    if method == 2:
        return lqr_gains(kh, p, cf[10], cf[11], cf[12])
    n2 = (
        (cf[5] * kh + cf[6]) / (kh + cf[7])
        if method == 0
        else np.interp(kh, setup.tab_k, setup.tab_n2)
    )
    return np.full_like(k, cf[1]), n2


def choose_step(plant: Plant, controller: Controller, scenario: Scenario) -> float:
    """Step size in s from the closed-loop poles over the spring's stiffness range.

    For every pole ``lambda`` of the linearised closed loop at the stiffnesses the plant
    can present (its modelled range): ``|lambda| dt <= 0.05`` for an oscillatory pole,
    ``<= 0.25`` for a real one (a fast, barely excited decay that fourth-order
    Runge-Kutta resolves well there). A sweep also keeps ``dt <= 1/(50 f1)`` and a
    discrete controller gets an integer number of steps per sample.

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> dt = choose_step(Plant.linear(300.0), parse_controller("lqr:300"), Scenario())
    >>> round(dt * 1e6, 2)
    9.92
    """
    setup = _setup(plant, controller)
    if plant.kind == "linear":
        ks = np.array([float(plant.stiffness_nm_per_rad or 0.0)])
        k_est = ks
    else:
        lo, hi = plant.spring.deflection_range_rad
        defl = np.linspace(lo, hi, 201)
        ks = np.asarray(plant.spring.stiffness_nm_per_rad(defl))
        k_est = np.asarray(setup.model.stiffness_nm_per_rad(defl))
    n1, n2 = _gains_at(setup, plant, k_est)
    poles = _loop_poles(
        np.maximum(ks, 1e-9), np.broadcast_to(n1, ks.shape), np.broadcast_to(n2, ks.shape),
        plant.params,
    ).ravel()  # fmt: skip
    size = np.abs(poles)
    keep = size > 0
    limit = np.where(np.abs(poles.imag) > 1e-9 * size, ACCURACY, REAL_POLE_ACCURACY)
    dt = float(np.min(limit[keep] / size[keep])) if np.any(keep) else 1e-5
    if scenario.kind != "step":
        dt = min(dt, 1.0 / (50.0 * scenario.f1_hz))
    if controller.sample_rate_hz is not None:
        period = 1.0 / controller.sample_rate_hz
        dt = period / math.ceil(period / dt - 1e-9)
    return dt


# --------------------------------------------------------------------------- results


def _decimate(n: int, max_points: int | None) -> slice:
    if max_points is None or n <= max_points:
        return slice(None)
    return slice(None, None, math.ceil(n / max_points))


@dataclass
class SimulationResult:
    """Time series and metrics of one simulation.

    ``series`` holds every recorded channel at full recorded resolution (names in
    :data:`SERIES`, plus ``voltage_v`` and ``winding_loss_w``); :meth:`to_dict`
    decimates them for transport.
    """

    plant: dict[str, Any]
    controller: dict[str, Any]
    scenario: dict[str, Any]
    dt_s: float
    steps: int
    series: dict[str, NDArray[np.float64]]
    metrics: dict[str, Any]
    frequency_response: FrequencyResponse | None = None
    warnings: list[str] = field(default_factory=list)
    compute_time_s: float = 0.0

    @property
    def time_s(self) -> NDArray[np.float64]:
        """Recorded sample times in s."""
        return self.series["time_s"]

    def to_dict(
        self, *, max_points: int | None = 2000, include_series: bool = True
    ) -> dict[str, Any]:
        """JSON-safe dict; series decimated to at most ``max_points`` samples (None: all)."""
        out: dict[str, Any] = {
            "plant": self.plant,
            "controller": self.controller,
            "scenario": self.scenario,
            "dt_s": self.dt_s,
            "steps": self.steps,
            "samples": int(self.time_s.size),
            "metrics": _json_safe(self.metrics),
            "frequency_response": (
                None if self.frequency_response is None else self.frequency_response.to_dict()
            ),
            "warnings": list(self.warnings),
            "compute_time_s": self.compute_time_s,
        }
        if include_series:
            sl = _decimate(self.time_s.size, max_points)
            out["series"] = {k: _json_list(v[sl]) for k, v in self.series.items()}
        return out


def _json_list(values: NDArray[np.float64]) -> list[float | None]:
    if np.all(np.isfinite(values)):
        return values.tolist()
    return [float(v) if math.isfinite(v) else None for v in values]


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, float | np.floating):
        return json_float(value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def _check_int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise input_error(name, f"be an integer in {lo}..{hi}", value)
    return int(value)


def simulate(
    plant: Plant,
    controller: Controller,
    scenario: Scenario,
    *,
    dt_s: float | None = None,
    record_rate_hz: float | None = None,
    estimate: bool = True,
    warn: bool = True,
) -> SimulationResult:
    """Simulate plant + controller in a scenario with the compiled integrator.

    Parameters
    ----------
    plant : Plant
        Linear plant at a stiffness or non-linear plant with a spring.
    controller : Controller
        Fixed or gain-scheduled LQR, continuous or discrete-time.
    scenario : Scenario
        Step, torque tracking or transparency.
    dt_s : float, optional
        Integrator step in s (default: :func:`choose_step`).
    record_rate_hz : float, optional
        Recording rate (default: every step for a step; ``10 f1`` for a sweep).
    estimate : bool
        Compute the frequency response of a sweep.
    warn : bool
        Issue a :class:`ScheduleRangeWarning` when the schedule left its grid (the
        note is in ``result.warnings`` either way).

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> res = simulate(Plant.linear(30.0), parse_controller("lqr:30"), parse_scenario("step:0:1"))
    >>> round(res.metrics["settling_time_s"] * 1e3, 2)
    2.79
    """
    if not isinstance(plant, Plant):
        raise input_error("plant", "be a Plant", type(plant).__name__, cls=ControlError)
    if not isinstance(controller, Controller):
        raise input_error(
            "controller", "be a Controller", type(controller).__name__, cls=ControlError
        )
    if not isinstance(scenario, Scenario):
        raise input_error("scenario", "be a Scenario", type(scenario).__name__)
    setup = _setup(plant, controller)
    if dt_s is None:
        dt = choose_step(plant, controller, scenario)
    else:
        try:
            dt = float(dt_s)
        except (TypeError, ValueError):
            raise input_error("dt_s", "be a number", dt_s) from None
        if not (math.isfinite(dt) and 1e-9 <= dt <= 1e-3):
            raise input_error("dt_s", "be in 1e-9..1e-3 s", dt_s)
    hold_every = 0
    if controller.sample_rate_hz is not None:
        hold_every = max(1, round(1.0 / (controller.sample_rate_hz * dt)))
        dt = 1.0 / (controller.sample_rate_hz * hold_every)
    duration = scenario.duration
    if record_rate_hz is None:
        rec_every = (
            1 if scenario.kind == "step" else max(1, int(1.0 / (10.0 * scenario.f1_hz * dt)))
        )
    else:
        try:
            rate = float(record_rate_hz)
        except (TypeError, ValueError):
            raise input_error("record_rate_hz", "be a number", record_rate_hz) from None
        if not (math.isfinite(rate) and rate > 0):
            raise input_error("record_rate_hz", "be larger than 0", record_rate_hz)
        rec_every = max(1, round(1.0 / (rate * dt)))
    n_steps = math.ceil(duration / dt / rec_every - 1e-9) * rec_every
    if n_steps > MAX_STEPS:
        raise input_error(
            "duration_s",
            f"need at most {MAX_STEPS} integrator steps (dt = {dt:.3g} s)",
            duration,
        )
    if n_steps // rec_every + 1 > MAX_RECORD:
        raise input_error(
            "record_rate_hz",
            f"keep the record at most {MAX_RECORD} samples "
            f"({n_steps // rec_every + 1} for {duration:g} s)",
            record_rate_hz,
        )
    state0 = plant.equilibrium(scenario.initial_torque_nm)
    if plant.kind == "linear":
        sp_x, sp_c = np.array([-1.0, 1.0]), np.array([[1.0, -1.0]])
    else:
        sp_x = plant.spring.breakpoints_rad
        sp_c = np.ascontiguousarray(plant.spring.coefficients.T)
    start = time.perf_counter()
    rec, clamps, max_defl = _run(
        plant.kind == "linear",
        float(plant.stiffness_nm_per_rad or 1.0),
        plant.params.as_array(),
        sp_x,
        sp_c,
        setup.cf,
        setup.tab_k,
        setup.tab_n2,
        setup.model.breakpoints_rad,
        np.ascontiguousarray(setup.model.coefficients.T),
        setup.model is plant.spring,
        _uniform_inverse_spacing(sp_x),
        _uniform_inverse_spacing(setup.model.breakpoints_rad),
        scenario.as_array(),
        state0,
        dt,
        n_steps,
        hold_every,
        rec_every,
    )
    elapsed = time.perf_counter() - start
    with np.errstate(all="ignore"):  # a diverged run holds huge values and NaN
        return _result(plant, controller, scenario, setup, rec, clamps, max_defl, dt, n_steps,
                       elapsed, estimate, warn)  # fmt: skip


def _result(
    plant: Plant,
    controller: Controller,
    scenario: Scenario,
    setup: _Setup,
    rec: NDArray[np.float64],
    clamps: int,
    max_defl: float,
    dt: float,
    n_steps: int,
    elapsed: float,
    estimate: bool,
    warn: bool,
) -> SimulationResult:
    series = {name: rec[i] for i, name in enumerate(SERIES)}
    if controller.kind == "lqr":
        series.pop("n2_a_s_per_nm")
    series.update(electrical(series["current_a"], series["motor_speed_rad_per_s"], plant.params))
    notes: list[str] = []
    if clamps:
        lo, hi = setup.grid
        msg = (
            f"the gain schedule was evaluated outside its grid {lo:g}..{hi:g} Nm/rad in "
            f"{clamps} controller updates; the nearest gain was held"
        )
        notes.append(msg)
        if warn:
            warnings.warn(msg, ScheduleRangeWarning, stacklevel=4)
    if plant.kind == "nonlinear":
        lo, hi = plant.spring.deflection_range_rad
        if max_defl > min(-lo, hi):
            notes.append(
                f"the deflection reached {max_defl:.4g} rad, beyond the modelled spring range "
                f"({lo:.4g}..{hi:.4g} rad); the spring was extended linearly there"
            )
    tau = series["torque_nm"]
    bound = 100.0 * (float(np.max(np.abs(series["reference_nm"]))) + 1.0)
    diverged = bool(not np.all(np.isfinite(tau)) or np.nanmax(np.abs(tau)) > bound)
    if diverged:
        notes.append(
            "the closed loop diverged (unstable): the torque left +-100x the reference range; "
            "check the loop rate, the gains and the current limit"
        )
        estimate = False
    metrics, fr = _metrics(plant, scenario, series, estimate)
    metrics["diverged"] = diverged
    metrics["max_abs_deflection_rad"] = max_defl
    metrics["schedule_clamped_updates"] = int(clamps)
    return SimulationResult(
        plant=plant.to_dict(),
        controller=controller.to_dict(),
        scenario=scenario.to_dict(),
        dt_s=dt,
        steps=int(n_steps),
        series=series,
        metrics=metrics,
        frequency_response=fr,
        warnings=notes,
        compute_time_s=elapsed,
    )


IMPEDANCE_FREQUENCIES_HZ = (2.0, 10.0, 100.0)


def _metrics(
    plant: Plant, scenario: Scenario, s: dict[str, NDArray[np.float64]], estimate: bool
) -> tuple[dict[str, Any], FrequencyResponse | None]:
    t = s["time_s"]
    peak_current = float(np.nanmax(np.abs(s["current_a"])))
    common: dict[str, Any] = {
        "peak_current_a": peak_current,
        "rms_current_a": float(np.sqrt(np.nanmean(s["current_a"] ** 2))),
        "peak_winding_loss_w": float(np.nanmax(s["winding_loss_w"])),
        "peak_voltage_v": float(np.nanmax(np.abs(s["voltage_v"]))),
        "stiffness_range_nm_per_rad": [
            float(np.nanmin(s["stiffness_nm_per_rad"])),
            float(np.nanmax(s["stiffness_nm_per_rad"])),
        ],
    }
    if scenario.kind == "step" and not estimate:  # diverged: no step metrics
        keys = ("rise_time_s", "settling_time_s", "overshoot_pct", "final_error_nm")
        return {**dict.fromkeys(keys), **common}, None
    if scenario.kind == "step":
        m = step_metrics(
            t, s["torque_nm"], scenario.tau0_nm, scenario.tau1_nm, current_a=s["current_a"]
        )
        out: dict[str, Any] = dict(m.to_dict())
        out.update(common)
        return out, None
    if not estimate:
        return dict(common), None
    kw: dict[str, Any] = {
        "f0_hz": scenario.f0_hz,
        "f1_hz": scenario.f1_hz,
        "duration_s": scenario.duration,
        "sweep": scenario.sweep,
    }
    if scenario.kind == "tracking":
        fr = estimate_sweep_response(
            t, s["reference_nm"] - scenario.offset_nm, s["torque_nm"] - scenario.offset_nm, **kw
        )
        mag = fr.magnitude_db
        out = {
            "bandwidth_hz": fr.bandwidth_hz,
            "phase_at_bandwidth_deg": fr.phase_at_bandwidth_deg,
            "low_frequency_gain_db": fr.reference_gain_db,
            "peak_gain_db": float(np.max(mag)),
            "peak_gain_hz": float(fr.frequency_hz[int(np.argmax(mag))]),
            "max_tracking_error_nm": float(np.max(np.abs(s["torque_nm"] - s["reference_nm"]))),
        }
        out.update(common)
        return out, fr
    # transparency: residual torque over load velocity, times j omega = over load angle
    residual = s["torque_nm"] - scenario.offset_nm
    fr_v = estimate_sweep_response(t, s["load_velocity_rad_per_s"], residual, **kw)
    z = fr_v.response * (2j * np.pi * fr_v.frequency_hz)
    mag = 20 * np.log10(np.abs(z))
    ph = np.degrees(np.unwrap(np.angle(z)))
    fr = FrequencyResponse(fr_v.frequency_hz, z, float(mag[0]), None, None)
    out = {
        "max_impedance_db": float(np.max(mag)),
        "max_impedance_hz": float(fr.frequency_hz[int(np.argmax(mag))]),
        "rms_residual_torque_nm": float(np.sqrt(np.mean(residual**2))),
        "max_residual_torque_nm": float(np.max(np.abs(residual))),
    }
    for f in IMPEDANCE_FREQUENCIES_HZ:
        key = f"impedance_{f:g}hz_db"
        if fr.frequency_hz[0] <= f <= fr.frequency_hz[-1]:
            out[key] = float(np.interp(math.log(f), np.log(fr.frequency_hz), mag))
            out[f"impedance_{f:g}hz_phase_deg"] = float(
                np.interp(math.log(f), np.log(fr.frequency_hz), ph)
            )
        else:
            out[key] = None
            out[f"impedance_{f:g}hz_phase_deg"] = None
    out.update(common)
    return out, fr


# --------------------------------------------------------------------------- reference


def reference_rhs(
    plant: Plant, controller: Controller, scenario: Scenario
) -> tuple[Any, NDArray[np.float64]]:
    """Pure-Python right-hand side ``f(t, x)`` of the closed loop and its initial state.

    Independent of the compiled loop (it uses :meth:`Plant.derivative`, the spring's
    :class:`~scipy.interpolate.PPoly` and :meth:`GainSchedule.gains`), for reference
    solutions with :func:`scipy.integrate.solve_ivp`. Continuous-time controllers only.

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> f, x0 = reference_rhs(Plant.linear(30.0), parse_controller("lqr:30"), Scenario())
    >>> f(0.0, x0).shape
    (3,)
    """
    if controller.sample_rate_hz is not None:
        raise input_error(
            "sample_rate_hz",
            "be null (the reference is continuous-time)",
            controller.sample_rate_hz,
            cls=ControlError,
        )
    p = plant.params
    limit = math.inf if controller.current_limit_a is None else controller.current_limit_a
    model = controller.model_spring or plant.spring
    if controller.kind == "lqr":
        n1f, n2f = (
            float(v)
            for v in lqr_gains(
                float(controller.stiffness_nm_per_rad or 0.0),
                p,
                controller.q1,
                controller.q2,
                controller.r,
            )
        )
        sched = None
    else:
        sched = controller.schedule(p)
    nff_shift = p.gear_ratio / p.torque_constant_nm_per_a

    def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        ref, v, acc = scenario.signals(t)
        tau, dtau, delta = plant.measure(x, v)
        if sched is None:
            n1, n2 = n1f, n2f
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ScheduleRangeWarning)
                n1, n2, _ = sched.gains(
                    float(model.stiffness_nm_per_rad(delta)), controller.schedule_method
                )
        u = (n1 + nff_shift) * ref - n1 * tau - n2 * dtau
        u = min(max(u, -limit), limit)
        return plant.derivative(x, u, v, acc)

    return rhs, plant.equilibrium(scenario.initial_torque_nm)


def linear_closed_loop(plant: Plant, controller: Controller) -> Any:
    """The linear closed loop (``control.StateSpace``) of a linear plant and a controller.

    A scheduled controller on a linear plant uses its gains at the plant's stiffness.

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> sys = linear_closed_loop(Plant.linear(30.0), parse_controller("lqr:300"))
    >>> bool(np.all(sys.poles().real < 0))
    True
    """
    if plant.kind != "linear":
        raise input_error(
            "plant", "be linear for an analytic closed loop", plant.code, cls=ControlError
        )
    setup = _setup(plant, controller)
    k = float(plant.stiffness_nm_per_rad or 0.0)
    n1, n2 = _gains_at(setup, plant, np.array([k]))
    n1f, n2f = float(np.atleast_1d(n1)[0]), float(np.atleast_1d(n2)[0])
    nff = n1f + plant.params.gear_ratio / plant.params.torque_constant_nm_per_a
    return closed_loop(k, n1f, n2f, nff, plant.params)
