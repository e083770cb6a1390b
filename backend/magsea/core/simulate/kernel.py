"""The compiled (numba) fixed-step 4th-order Runge-Kutta loop of plant and controller.

Its inputs are named records (:class:`typing.NamedTuple`, which numba compiles to
plain tuples): :class:`PlantRecord`, :class:`SpringRecord`, :class:`ControlRecord`,
:class:`ScenarioRecord` and :class:`StepRecord`. They are built in one place,
:func:`magsea.core.simulate.setup.kernel_inputs`; nothing else packs kernel inputs.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from magsea.core.control import _closed_form_gains

__all__ = [
    "ControlRecord",
    "PlantRecord",
    "ScenarioRecord",
    "SpringRecord",
    "StepRecord",
    "run_kernel",
]

#: Recorded channels, one row each of the kernel's record.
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


class PlantRecord(NamedTuple):
    """The plant for the kernel (SI units, Okken (2021) Table III symbols)."""

    linear: bool  # linear plant at ``stiffness`` (states tau, dtau/dt) or non-linear
    stiffness: float  # Nm/rad of the linear plant (1.0 for the non-linear one)
    g: float  # torque constant, Nm/A
    n: float  # gear ratio
    rm: float  # motor damping, Nms/rad
    rd: float  # output damping, Nms/rad
    im: float  # motor-side inertia, kg m^2


class SpringRecord(NamedTuple):
    """A piecewise polynomial spring: breakpoints, one interval per row, 1/spacing or 0."""

    breakpoints: NDArray[np.float64]
    coefficients: NDArray[np.float64]  # shape (m, order + 1), highest power first
    inv_h: float  # 1 / spacing for equally spaced breakpoints, else 0


class ControlRecord(NamedTuple):
    """The control law ``u = (N1 + n/g) tau_ref - N1 tau - N2 dtau/dt``, clamped."""

    scheduled: bool
    n1: float  # A/Nm (the fixed gain, or the schedule's constant N1)
    n2: float  # A s/Nm (fixed LQR)
    current_limit: float  # A (inf: none)
    method: int  # schedule: 0 fraction fit, 1 table, 2 closed-form LQR
    fraction_a: float
    fraction_b: float
    fraction_c: float
    k_lo: float  # schedule grid, Nm/rad
    k_hi: float
    q1: float  # LQR weights (closed-form scheduling)
    q2: float
    r: float
    table_k: NDArray[np.float64]
    table_n2: NDArray[np.float64]
    model: SpringRecord  # the spring the schedule infers stiffness from
    same_model: bool  # the model is the plant's own spring


class ScenarioRecord(NamedTuple):
    """A scenario's reference and load motion (see :class:`~.scenarios.Scenario`)."""

    kind: int  # 0 step, 1 tracking, 2 transparency, 3 set-point sequence
    level_nm: float  # step target or offset
    amplitude_nm: float
    f0_hz: float
    f1_hz: float
    duration_s: float
    log_sweep: bool
    load_velocity_amplitude_rad_per_s: float
    setpoints_nm: NDArray[np.float64]  # sequence: the set-points, held (zero-order hold)
    setpoint_rate_hz: float  # sequence: their rate


class StepRecord(NamedTuple):
    """Integration grid: step, number of steps, steps per control sample, per record."""

    dt: float
    n_steps: int
    hold_every: int  # 0: continuous-time controller
    rec_every: int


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
    seq: NDArray[np.float64],
    seq_rate: float,
) -> tuple[float, float, float]:
    """Reference, load velocity and load acceleration at time t.

    ``growth`` is ``exp(log(f1/f0) t / dur)`` of a log sweep if the caller has it (> 0).
    A sequence holds set-point ``i`` over ``[i, i + 1) / seq_rate`` (an instant on a
    sample edge takes the new sample, as a board applying it on arrival does).
    """
    if kind == 0:
        return level, 0.0, 0.0
    if kind == 3:
        idx = math.floor(t * seq_rate + 1e-6)
        if idx < 0:
            idx = 0
        elif idx >= seq.size:
            idx = seq.size - 1
        return seq[idx], 0.0, 0.0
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
def run_kernel(
    plant: PlantRecord,
    spring: SpringRecord,
    ctrl: ControlRecord,
    scen: ScenarioRecord,
    grid: StepRecord,
    state0: NDArray[np.float64],
) -> tuple[NDArray[np.float64], int, float]:
    """Integrate; return the record (11 x n_rec), schedule clamps and max |deflection|.

    Everything is unpacked into scalars and the four Runge-Kutta stages run in one
    loop body, so the compiled code passes no arrays between functions per step.
    """
    linear, k_lin = plant.linear, plant.stiffness
    g, n, rm, rd, im = plant.g, plant.n, plant.rm, plant.rd, plant.im
    sp_x, sp_c, sp_inv_h = spring.breakpoints, spring.coefficients, spring.inv_h
    scheduled = ctrl.scheduled
    n1_fix, n2_fix, lim = ctrl.n1, ctrl.n2, ctrl.current_limit
    method = ctrl.method
    fa, fb, fc = ctrl.fraction_a, ctrl.fraction_b, ctrl.fraction_c
    k_lo, k_hi, q1, q2, rw = ctrl.k_lo, ctrl.k_hi, ctrl.q1, ctrl.q2, ctrl.r
    tab_k, tab_n2 = ctrl.table_k, ctrl.table_n2
    mod_x, mod_c, mod_inv_h = ctrl.model.breakpoints, ctrl.model.coefficients, ctrl.model.inv_h
    same_model = ctrl.same_model
    kind = scen.kind
    level, amp, f0, f1 = scen.level_nm, scen.amplitude_nm, scen.f0_hz, scen.f1_hz
    dur = scen.duration_s
    log_sweep = scen.log_sweep
    vamp = scen.load_velocity_amplitude_rad_per_s
    seq, seq_rate = scen.setpoints_nm, scen.setpoint_rate_hz
    dt, n_steps, hold_every, rec_every = grid.dt, grid.n_steps, grid.hold_every, grid.rec_every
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
    ref_a, v_a, acc_a = _signals(
        0.0, kind, level, amp, f0, f1, dur, log_sweep, vamp, 0.0, seq, seq_rate
    )
    # log sweep: exp(lam t / dur) by recurrence, recomputed exactly every 1024 steps
    lam_dt = math.log(f1 / f0) / dur * dt if (kind in (1, 2) and log_sweep) else 0.0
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
                t + 0.5 * dt, kind, level, amp, f0, f1, dur, log_sweep, vamp, g_b, seq, seq_rate
            )
            ref_c, v_c, acc_c = _signals(
                t + dt, kind, level, amp, f0, f1, dur, log_sweep, vamp, g_c, seq, seq_rate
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
