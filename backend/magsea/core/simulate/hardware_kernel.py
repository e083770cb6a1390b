"""The compiled loop for the ``hardware`` assumptions: limits, the stop, a real controller.

Same plant as :mod:`.kernel` in its non-linear form (motor angle ``phi``, speed ``w``,
load angle ``q``; a linear plant is a linear spring), plus:

* **drivetrain**: the supply voltage with back-EMF and winding resistance bounds the
  current (or, with a winding inductance, the terminal voltage of a current state
  driven by a current loop); peak current limit, and the continuous limit through the
  winding's first-order thermal model (the current is held to the continuous current
  while the temperature rise is at its maximum); Coulomb friction at the motor
  (``F tanh(w / w_s)``) and backlash between gearbox and element (a dead zone);
* **mechanical stop**: beyond the free travel the magnet torque stays at its contact
  value and a one-sided Kelvin-Voigt contact adds ``max(k_c x + c_c x', 0)``. Near the
  stop the step is cut into sub-steps of at most ``h_contact`` (about 1/20 of the
  contact's natural period) and every entry into and exit from contact is located by
  bisection on the Runge-Kutta step, so no contact is missed at any step size;
* **discrete controller**: at every sample the torque (load cell, optional Gaussian
  noise), the deflection (optional encoder quantisation) and the torque rate (measured,
  or estimated from the quantised deflection by a filtered difference) are read; the
  gains ``N1, N2, N_FF, M_1..M_n`` are interpolated from a table over the model
  stiffness, and the command is applied ``n`` samples later (computation delay).

Record rows: :data:`HARDWARE_SERIES`. Counters: :data:`COUNTERS`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from magsea.core.simulate.kernel import (
    SERIES,
    PlantRecord,
    ScenarioRecord,
    SpringRecord,
    StepRecord,
    _signals,
    _spring_eval,
)

__all__ = [
    "COUNTERS",
    "HARDWARE_SERIES",
    "DiscreteRecord",
    "HardwareRecord",
    "run_hardware_kernel",
]

HARDWARE_SERIES = (
    *SERIES,
    "current_command_a",
    "voltage_v",
    "contact_torque_nm",
    "winding_temperature_rise_k",
    "torque_rate_estimate_nm_per_s",
)
COUNTERS = (
    "steps",
    "current_limited_steps",
    "thermal_limited_steps",
    "voltage_limited_steps",
    "contact_time_s",
    "contact_events",
    "peak_contact_torque_nm",
    "schedule_clamped_updates",
    "controller_updates",
    "max_abs_deflection_rad",
)


class HardwareRecord(NamedTuple):
    """Drivetrain limits, friction, backlash and the stop, for the kernel (SI units)."""

    supply_v: float
    peak_a: float
    continuous_a: float
    resistance: float
    thermal_r: float  # K/W
    thermal_tau: float  # s
    max_rise: float  # K
    inductance: float  # H, 0: no current state
    loop_wc: float  # rad/s, current loop bandwidth
    coulomb: float  # Nm at the motor
    friction_w: float  # rad/s, smoothing speed of the friction's sign
    backlash_half: float  # rad
    travel: float  # rad, inf: no stop
    k_contact: float  # Nm/rad
    c_contact: float  # Nms/rad
    h_contact: float  # s, largest sub-step near the stop


class DiscreteRecord(NamedTuple):
    """The controller: gain table over stiffness, delay, sensing and estimation."""

    continuous: bool  # law at every Runge-Kutta stage with the true state
    delay: int  # samples of computation delay
    tab_k: NDArray[np.float64]  # (m,) stiffness grid, Nm/rad
    tab_g: NDArray[np.float64]  # (m, 3 + delay): N1, N2, N_FF, M_1..M_delay
    model: SpringRecord  # the spring the schedule infers stiffness from
    estimator: int  # 0: measured torque rate, 1: filtered difference of the deflection
    est_alpha: float  # per-sample low-pass coefficient of the difference
    quant: float  # deflection quantum in rad (0: none)
    noise: float  # load-cell noise standard deviation in Nm (0: none)
    seed: int


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _gains(
    k: float, tab_k: NDArray[np.float64], tab_g: NDArray[np.float64], j: int
) -> tuple[float, bool]:
    """Column ``j`` of the gain table at stiffness ``k`` (held outside), and whether held."""
    m = tab_k.size
    if m == 1:
        return tab_g[0, j], False
    if k <= tab_k[0]:
        return tab_g[0, j], k < tab_k[0]
    if k >= tab_k[m - 1]:
        return tab_g[m - 1, j], k > tab_k[m - 1]
    lo = 0
    hi = m - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if tab_k[mid] <= k:
            lo = mid
        else:
            hi = mid
    f = (k - tab_k[lo]) / (tab_k[hi] - tab_k[lo])
    return tab_g[lo, j] + f * (tab_g[hi, j] - tab_g[lo, j]), False


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _deflection(
    phi: float, q: float, w: float, v: float, n: float, bh: float
) -> tuple[float, float]:
    """Element deflection and its rate through the backlash dead zone."""
    d = n * phi - q
    dd = n * w - v
    if bh > 0.0:
        if d > bh:
            return d - bh, dd
        if d < -bh:
            return d + bh, dd
        return 0.0, 0.0
    return d, dd


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _rhs(
    phi: float,
    w: float,
    q: float,
    cur: float,
    u: float,
    v: float,
    pl: PlantRecord,
    sp: SpringRecord,
    hw: HardwareRecord,
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, bool]:
    """Derivatives and outputs at a state for the commanded current ``u``.

    Returns ``dphi, dw, dq, dcur, tau, dtau, delta, k, voltage, current, contact, vlim``.
    """
    g, n = pl.g, pl.n
    delta, ddot = _deflection(phi, q, w, v, n, hw.backlash_half)
    contact = 0.0
    if abs(delta) <= hw.travel:
        tau, k = _spring_eval(delta, sp.breakpoints, sp.coefficients, sp.inv_h)
    else:
        s = 1.0 if delta > 0.0 else -1.0
        tm, _ = _spring_eval(s * hw.travel, sp.breakpoints, sp.coefficients, sp.inv_h)
        x = abs(delta) - hw.travel
        contact = hw.k_contact * x + hw.c_contact * s * ddot
        if contact < 0.0:
            contact = 0.0
        tau = tm + s * contact
        k = hw.k_contact
    dtau = k * ddot
    r = hw.resistance
    vlim = False
    if hw.inductance > 0.0:
        volt = r * u + g * w + hw.inductance * hw.loop_wc * (u - cur)
        if volt > hw.supply_v:
            volt = hw.supply_v
            vlim = True
        elif volt < -hw.supply_v:
            volt = -hw.supply_v
            vlim = True
        i_eff = cur
        dcur = (volt - r * cur - g * w) / hw.inductance
    else:
        hi = (hw.supply_v - g * w) / r
        lo = (-hw.supply_v - g * w) / r
        i_eff = u
        if i_eff > hi:
            i_eff = hi
            vlim = True
        elif i_eff < lo:
            i_eff = lo
            vlim = True
        volt = r * i_eff + g * w
        dcur = 0.0
    fric = hw.coulomb * math.tanh(w / hw.friction_w) if hw.coulomb > 0.0 else 0.0
    dw = (g * i_eff - n * tau - pl.rm * w - n * pl.rd * ddot - fric) / pl.im
    return w, dw, v, dcur, tau, dtau, delta, k, volt, i_eff, contact, vlim


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _law(
    ref: float,
    tau: float,
    rate: float,
    k_est: float,
    hist: NDArray[np.float64],
    dc: DiscreteRecord,
) -> tuple[float, float, bool]:
    """Unclamped command ``N_FF ref - N1 tau - N2 rate - sum M_j u_(k-j)``, N2, and held."""
    n1, held = _gains(k_est, dc.tab_k, dc.tab_g, 0)
    n2, _ = _gains(k_est, dc.tab_k, dc.tab_g, 1)
    nff, _ = _gains(k_est, dc.tab_k, dc.tab_g, 2)
    u = nff * ref - n1 * tau - n2 * rate
    for j in range(1, dc.delay + 1):
        mj, _ = _gains(k_est, dc.tab_k, dc.tab_g, 2 + j)
        u -= mj * hist[j]
    return u, n2, held


@njit(cache=True, nogil=True, fastmath={"contract"})
def _rk4(
    phi: float,
    w: float,
    q: float,
    cur: float,
    h: float,
    u_hold: float,
    lim: float,
    sa: tuple[float, float, float],
    sb: tuple[float, float, float],
    sc: tuple[float, float, float],
    pl: PlantRecord,
    sp: SpringRecord,
    hw: HardwareRecord,
    dc: DiscreteRecord,
    hist: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """One Runge-Kutta step of length ``h`` (a continuous controller acts per stage)."""
    p0 = p1 = pq = pc = 0.0
    w0 = w1 = wq = wc = 0.0
    for s in range(4):
        if s == 0:
            y0, y1, yq, yc = phi, w, q, cur
            sig = sa
            a = 0.0
        elif s < 3:
            a = 0.5 * h
            sig = sb
        else:
            a = h
            sig = sc
        if s > 0:
            y0 = phi + a * p0
            y1 = w + a * p1
            yq = q + a * pq
            yc = cur + a * pc
        ref, v, _ = sig
        u = u_hold
        if dc.continuous:
            delta, ddot = _deflection(y0, yq, y1, v, pl.n, hw.backlash_half)
            tau0, k0 = _spring_eval(delta, sp.breakpoints, sp.coefficients, sp.inv_h)
            _, k_est = _spring_eval(
                delta, dc.model.breakpoints, dc.model.coefficients, dc.model.inv_h
            )
            u, _, _ = _law(ref, tau0, k0 * ddot, k_est, hist, dc)
            u = min(max(u, -lim), lim)
        d0, d1, dq, dcur, _, _, _, _, _, _, _, _ = _rhs(y0, y1, yq, yc, u, v, pl, sp, hw)
        p0, p1, pq, pc = d0, d1, dq, dcur
        f = 1.0 if (s == 0 or s == 3) else 2.0
        w0 += f * d0
        w1 += f * d1
        wq += f * dq
        wc += f * dcur
    return (
        phi + h / 6.0 * w0,
        w + h / 6.0 * w1,
        q + h / 6.0 * wq,
        cur + h / 6.0 * wc,
    )


@njit(cache=True, nogil=True, inline="always")
def _gap(phi: float, q: float, pl: PlantRecord, hw: HardwareRecord) -> float:
    """``|delta| - travel``: positive in contact."""
    d, _ = _deflection(phi, q, 0.0, 0.0, pl.n, hw.backlash_half)
    return abs(d) - hw.travel


@njit(cache=True, nogil=True, fastmath={"contract"})
def _sig(t: float, sr: ScenarioRecord, growth: float = 0.0) -> tuple[float, float, float]:
    """Reference, load velocity and acceleration at t (``growth``: see ``_signals``)."""
    return _signals(
        t, sr.kind, sr.level_nm, sr.amplitude_nm, sr.f0_hz, sr.f1_hz, sr.duration_s,
        sr.log_sweep, sr.load_velocity_amplitude_rad_per_s, growth, sr.setpoints_nm,
        sr.setpoint_rate_hz,
    )  # fmt: skip


@njit(cache=True, nogil=True, fastmath={"contract"})
def _near_stop_step(
    phi: float,
    w: float,
    q: float,
    cur: float,
    t: float,
    dt: float,
    u_hold: float,
    lim: float,
    pl: PlantRecord,
    sp: SpringRecord,
    hw: HardwareRecord,
    dc: DiscreteRecord,
    sr: ScenarioRecord,
    hist: NDArray[np.float64],
    counters: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """Advance by ``dt`` in sub-steps near the stop, locating every contact change."""
    m = max(1, math.ceil(dt / hw.h_contact - 1e-9))
    h = dt / m
    for j in range(m):
        ts = t + j * h
        rem = h
        t0 = ts
        for _event in range(4):  # at most a few contact changes per sub-step
            sa, sb, sc = _sig(t0, sr), _sig(t0 + 0.5 * rem, sr), _sig(t0 + rem, sr)
            n0, n1, n2, n3 = _rk4(
                phi, w, q, cur, rem, u_hold, lim, sa, sb, sc, pl, sp, hw, dc, hist
            )
            g0 = _gap(phi, q, pl, hw)
            g1 = _gap(n0, n2, pl, hw)
            if (g0 > 0.0) == (g1 > 0.0):
                if g0 > 0.0:
                    counters[4] += rem
                phi, w, q, cur = n0, n1, n2, n3
                break
            lo_f, hi_f = 0.0, 1.0  # bisection on the step fraction to the sign change
            for _ in range(48):
                mid = 0.5 * (lo_f + hi_f)
                hm = mid * rem
                sa2, sb2, sc2 = sa, _sig(t0 + 0.5 * hm, sr), _sig(t0 + hm, sr)
                m0, _, m2, _ = _rk4(
                    phi, w, q, cur, hm, u_hold, lim, sa2, sb2, sc2, pl, sp, hw, dc, hist
                )
                if (_gap(m0, m2, pl, hw) > 0.0) == (g0 > 0.0):
                    lo_f = mid
                else:
                    hi_f = mid
            he = hi_f * rem
            sb2, sc2 = _sig(t0 + 0.5 * he, sr), _sig(t0 + he, sr)
            phi, w, q, cur = _rk4(
                phi, w, q, cur, he, u_hold, lim, sa, sb2, sc2, pl, sp, hw, dc, hist
            )
            if g0 > 0.0:
                counters[4] += he
            else:
                counters[5] += 1.0
            t0 += he
            rem -= he
            if rem <= 1e-15 * h:
                break
        _, _, _, _, _, _, delta, _, _, _, contact, _ = _rhs(
            phi, w, q, cur, u_hold, _sig(ts + h, sr)[1], pl, sp, hw
        )
        if contact > counters[6]:
            counters[6] = contact
        if abs(delta) > counters[9]:
            counters[9] = abs(delta)
    return phi, w, q, cur


@njit(cache=True, nogil=True, inline="always")
def n_dot(w: float, v: float, n: float) -> float:
    """Deflection rate ``n w - v`` (before the backlash)."""
    return n * w - v


@njit(cache=True, nogil=True, fastmath={"contract"})
def run_hardware_kernel(
    pl: PlantRecord,
    sp: SpringRecord,
    hw: HardwareRecord,
    dc: DiscreteRecord,
    sr: ScenarioRecord,
    grid: StepRecord,
    state0: NDArray[np.float64],
    u0: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Integrate; return the record (``len(HARDWARE_SERIES)`` x n_rec) and the counters.

    ``state0`` is ``[phi, w, q, current]``; ``u0`` the holding current at t = 0 (it
    fills the delay line, so a run starts in equilibrium).
    """
    dt, n_steps, hold_every, rec_every = grid.dt, grid.n_steps, grid.hold_every, grid.rec_every
    n_rec = n_steps // rec_every + 1
    rec = np.empty((len(HARDWARE_SERIES), n_rec))
    counters = np.zeros(len(COUNTERS))
    phi, w, q, cur = state0[0], state0[1], state0[2], state0[3]
    hist = np.full(dc.delay + 1, u0)
    np.random.seed(dc.seed)  # noqa: NPY002 (numba's generator: per thread, seeded per run)
    continuous = dc.continuous
    has_stop = math.isfinite(hw.travel)
    decay = math.exp(-dt / hw.thermal_tau)
    temp = 0.0
    u_hold = u0
    n2_used = 0.0
    rate_est = 0.0
    d_prev = 0.0
    first = True
    ts = 1.0 / (hold_every * dt) if hold_every > 0 else 0.0  # sample rate
    j = 0
    hold_count = 0
    rec_count = 0
    lim = hw.peak_a
    sa = _sig(0.0, sr)
    # log sweep: exp(lam t / dur) by recurrence, recomputed exactly every 1024 steps
    log_growth = (sr.kind == 1 or sr.kind == 2) and sr.log_sweep
    lam_dt = math.log(sr.f1_hz / sr.f0_hz) / sr.duration_s * dt if log_growth else 0.0
    r_half = math.exp(0.5 * lam_dt)
    r_full = math.exp(lam_dt)
    growth = 1.0
    for i in range(n_steps + 1):
        t = i * dt
        ref, v, _ = sa
        lim = hw.peak_a if temp < hw.max_rise else min(hw.continuous_a, hw.peak_a)
        # outputs at the step start (and the controller, at a sample)
        _, dw0, _, _, tau, dtau, delta, k, volt, i_eff, contact, vlim = _rhs(
            phi, w, q, cur, u_hold, v, pl, sp, hw
        )
        d_meas, _ = _deflection(phi, q, w, v, pl.n, 0.0)  # encoders: motor and output
        u_cmd = u_hold
        if continuous:
            delta_c, _ = _deflection(phi, q, w, v, pl.n, hw.backlash_half)
            _, k_est = _spring_eval(
                delta_c, dc.model.breakpoints, dc.model.coefficients, dc.model.inv_h
            )
            u, n2_used, held = _law(ref, tau, dtau, k_est, hist, dc)
            if held and i < n_steps:
                counters[7] += 1.0
            u_cmd = min(max(u, -lim), lim)
            if u_cmd != u:
                counters[1] += 1.0
            u_hold = u_cmd
            _, dw0, _, _, tau, dtau, delta, k, volt, i_eff, contact, vlim = _rhs(
                phi, w, q, cur, u_hold, v, pl, sp, hw
            )
            rate_est = dtau
        elif hold_count == 0:
            if dc.quant > 0.0:
                d_meas = math.floor(d_meas / dc.quant + 0.5) * dc.quant
            tau_meas = tau
            if dc.noise > 0.0:
                tau_meas += dc.noise * np.random.standard_normal()  # noqa: NPY002 (numba)
            _, k_est = _spring_eval(
                d_meas, dc.model.breakpoints, dc.model.coefficients, dc.model.inv_h
            )
            if dc.estimator == 0:
                rate_est = dtau
            else:
                raw = 0.0 if first else k_est * (d_meas - d_prev) * ts
                rate_est = dc.est_alpha * rate_est + (1.0 - dc.est_alpha) * raw
            d_prev = d_meas
            first = False
            for jj in range(dc.delay, 0, -1):
                hist[jj] = hist[jj - 1]
            u, n2_used, held = _law(ref, tau_meas, rate_est, k_est, hist, dc)
            if held:
                counters[7] += 1.0
            u_c = min(max(u, -lim), lim)
            if u_c != u:
                counters[1] += 1.0
            hist[0] = u_c
            u_hold = hist[dc.delay]
            counters[8] += 1.0
            _, dw0, _, _, tau, dtau, delta, k, volt, i_eff, contact, vlim = _rhs(
                phi, w, q, cur, u_hold, v, pl, sp, hw
            )
            u_cmd = u_hold
        if not continuous:
            hold_count += 1
            if hold_count == hold_every:
                hold_count = 0
        if i < n_steps:
            counters[0] += 1.0
            if vlim:
                counters[3] += 1.0
            if temp >= hw.max_rise:
                counters[2] += 1.0
        if contact > counters[6]:
            counters[6] = contact
        if abs(delta) > counters[9]:
            counters[9] = abs(delta)
        if rec_count == 0:
            rec[0, j] = t
            rec[1, j] = tau
            rec[2, j] = dtau
            rec[3, j] = ref
            rec[4, j] = i_eff
            rec[5, j] = delta
            rec[6, j] = k
            rec[7, j] = n2_used
            rec[8, j] = q
            rec[9, j] = v
            rec[10, j] = w
            rec[11, j] = u_cmd
            rec[12, j] = volt
            rec[13, j] = contact
            rec[14, j] = temp
            rec[15, j] = rate_est
            j += 1
            if not abs(tau) < 1e12:
                rec[:, j:] = np.nan
                break
        rec_count += 1
        if rec_count == rec_every:
            rec_count = 0
        if i == n_steps:
            break
        temp = decay * temp + (1.0 - decay) * hw.thermal_r * hw.resistance * i_eff * i_eff
        if (i & 1023) == 0:
            growth = math.exp(lam_dt * i)
        g_b = growth * r_half if log_growth else 0.0
        g_c = growth * r_full if log_growth else 0.0
        growth = growth * r_full
        sb = _sig(t + 0.5 * dt, sr, g_b)
        sc = _sig(t + dt, sr, g_c)
        near = False
        if has_stop:
            gap0 = abs(delta) - hw.travel
            reach = abs(n_dot(w, v, pl.n)) * dt + 0.5 * abs(pl.n * dw0) * dt * dt
            near = gap0 + 1.5 * reach >= 0.0
        if not near:
            n0, n1, n2, n3 = _rk4(phi, w, q, cur, dt, u_hold, lim, sa, sb, sc, pl, sp, hw, dc, hist)
            if has_stop and _gap(n0, n2, pl, hw) > 0.0:
                near = True
            else:
                phi, w, q, cur = n0, n1, n2, n3
        if near:
            phi, w, q, cur = _near_stop_step(
                phi, w, q, cur, t, dt, u_hold, lim, pl, sp, hw, dc, sr, hist, counters
            )
        sa = sc
    return rec, counters
