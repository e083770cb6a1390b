"""The hardware plant advanced one board sample at a time by an external current command.

A board emulator (or any sampled driver) holds a current command for one sample and
asks for the plant's state at the next sample. :class:`RealtimePlant` does that with the
hardware loop's own pieces (:mod:`.hardware_kernel`): its fourth-order Runge-Kutta step
``_rk4``, the contact handling near the stop ``_near_stop_step`` (every entry into and
exit from contact located), the drivetrain of ``_rhs`` (supply voltage and back-EMF,
winding inductance, Coulomb friction, backlash) and the winding's thermal model with
its peak/continuous current limit. The output is locked (load angle 0), as on the
dynamic bench's torque-tracking set-up.

Examples
--------
>>> from magsea.core.assumptions import assumption_set
>>> hw = assumption_set("hardware")
>>> rt = RealtimePlant(hw.plant("nonlinear", hw.spring()), sample_rate_hz=2000.0)
>>> for _ in range(400):
...     out = rt.step(2.0)
>>> round(rt.time_s, 6), out.current_a, 0.0 < out.torque_nm < 2 * 2.0 * 0.0525 / 0.0711
(0.2, 2.0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from magsea.core.plant import Plant
from magsea.core.simulate.hardware_kernel import (
    COUNTERS,
    DiscreteRecord,
    HardwareRecord,
    _gap,
    _near_stop_step,
    _rhs,
    _rk4,
    _sig,
    n_dot,
)
from magsea.core.simulate.kernel import PlantRecord, ScenarioRecord, SpringRecord
from magsea.errors import ControlError, input_error

__all__ = ["PlantOutputs", "RealtimePlant", "advance", "advance_flat"]

#: ``|lambda| dt`` of the plant's fastest oscillatory pole (as :func:`.setup.choose_step`).
ACCURACY = 0.05


@njit(cache=True, nogil=True, fastmath={"contract"})
def advance(
    state: NDArray[np.float64],
    u: float,
    period: float,
    n_sub: int,
    pl: PlantRecord,
    sp: SpringRecord,
    hw: HardwareRecord,
    dc: DiscreteRecord,
    sr: ScenarioRecord,
    hist: NDArray[np.float64],
    counters: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Hold current command ``u`` for ``period`` s in ``n_sub`` steps; update in place.

    ``state`` is ``[phi, w, q, current, temperature_rise, t]``; ``out`` receives
    ``[torque, deflection, current, contact torque, voltage, command after the
    limit, voltage limited, current limited]`` at the end of the period.
    """
    phi, w, q, cur, temp, t = state[0], state[1], state[2], state[3], state[4], state[5]
    lim = hw.peak_a if temp < hw.max_rise else min(hw.continuous_a, hw.peak_a)
    u_c = min(max(u, -lim), lim)
    dt = period / n_sub
    decay = math.exp(-dt / hw.thermal_tau)
    has_stop = math.isfinite(hw.travel)
    vlim_any = False
    locked = ScenarioRecord(
        0, 0.0, 0.0, 1.0, 1.0, 1.0, False, 0.0, sr.setpoints_nm, sr.setpoint_rate_hz
    )
    for _ in range(n_sub):
        # the output: driven (prescribed velocity) while the drive runs, else held
        rec = sr if (sr.kind == 2 and t + 0.5 * dt < sr.duration_s) else locked
        sa, sb, sc = _sig(t, rec), _sig(t + 0.5 * dt, rec), _sig(t + dt, rec)
        v = sa[1]
        _, dw0, _, _, _, _, delta, _, _, i_eff, _, vlim = _rhs(phi, w, q, cur, u_c, v, pl, sp, hw)
        vlim_any = vlim_any or vlim
        temp = decay * temp + (1.0 - decay) * hw.thermal_r * hw.resistance * i_eff * i_eff
        near = False
        if has_stop:
            reach = abs(n_dot(w, v, pl.n)) * dt + 0.5 * abs(pl.n * dw0) * dt * dt
            near = abs(delta) - hw.travel + 1.5 * reach >= 0.0
        if not near:
            n0, n1, n2, n3 = _rk4(phi, w, q, cur, dt, u_c, lim, sa, sb, sc, pl, sp, hw, dc, hist)
            if has_stop and _gap(n0, n2, pl, hw) > 0.0:
                near = True
            else:
                phi, w, q, cur = n0, n1, n2, n3
        if near:
            phi, w, q, cur = _near_stop_step(
                phi, w, q, cur, t, dt, u_c, lim, pl, sp, hw, dc, rec, hist, counters
            )
        t += dt
    rec = sr if (sr.kind == 2 and t < sr.duration_s) else locked
    v_end = _sig(t, rec)[1]
    _, _, _, _, tau, _, delta, _, volt, i_eff, contact, vlim = _rhs(
        phi, w, q, cur, u_c, v_end, pl, sp, hw
    )
    state[0], state[1], state[2], state[3], state[4], state[5] = phi, w, q, cur, temp, t
    out[0] = tau
    out[1] = delta
    out[2] = i_eff
    out[3] = contact
    out[4] = volt
    out[5] = u_c
    out[6] = 1.0 if (vlim or vlim_any) else 0.0
    out[7] = 1.0 if u_c != u else 0.0


@njit(cache=True, nogil=True, fastmath={"contract"})
def advance_flat(
    state: NDArray[np.float64],
    u: float,
    period: float,
    n_sub: int,
    plv: NDArray[np.float64],
    bp: NDArray[np.float64],
    coef: NDArray[np.float64],
    inv_h: float,
    hwv: NDArray[np.float64],
    drv: NDArray[np.float64],
    counters: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """:func:`advance` with the records as flat arrays (a cheap call from Python: numba
    types a few arrays instead of named tuples of arrays at every call)."""
    pl = PlantRecord(False, 1.0, plv[0], plv[1], plv[2], plv[3], plv[4])
    sp = SpringRecord(bp, coef, inv_h)
    hw = HardwareRecord(
        hwv[0], hwv[1], hwv[2], hwv[3], hwv[4], hwv[5], hwv[6], hwv[7],
        hwv[8], hwv[9], hwv[10], hwv[11], hwv[12], hwv[13], hwv[14], hwv[15],
    )  # fmt: skip
    dc = DiscreteRecord(False, 0, bp[:1], coef[:1, :1], sp, 0, 0.0, 0.0, 0.0, 0)
    # drv: [kind (0 locked, 2 driven), f0, f1, duration, log sweep, velocity amplitude]
    sr = ScenarioRecord(
        int(drv[0]), 0.0, 0.0, drv[1], drv[2], drv[3], drv[4] > 0.5, drv[5], bp[:1], 0.0
    )
    advance(state, u, period, n_sub, pl, sp, hw, dc, sr, counters[:1], counters, out)


@dataclass(frozen=True)
class PlantOutputs:
    """The plant at the end of one sample (SI units)."""

    torque_nm: float  # at the locked output (spring + stop contact)
    deflection_rad: float
    motor_angle_rad: float
    motor_speed_rad_per_s: float
    current_a: float  # the winding current the driver delivered
    command_a: float  # the command after the current limit
    contact_torque_nm: float
    voltage_v: float
    voltage_limited: bool
    current_limited: bool


class RealtimePlant:
    """A non-linear hardware plant (drivetrain, stop) stepped at a board's sample rate.

    Parameters
    ----------
    plant : Plant
        A non-linear plant (its spring, drivetrain and stop are used).
    sample_rate_hz : float
        The board's sample rate; each :meth:`step` advances one period.
    substeps : int, optional
        Runge-Kutta steps per period (default: the plant's fastest oscillation, at the
        stiffest point of its spring with the motor-side inertia, resolved to
        ``|lambda| dt <= 0.05``).
    """

    def __init__(self, plant: Plant, *, sample_rate_hz: float, substeps: int | None = None) -> None:
        from magsea.core.control import parse_controller
        from magsea.core.simulate.setup import hardware_record, plant_record, spring_record

        if not isinstance(plant, Plant) or plant.kind != "nonlinear":
            raise input_error("plant", "be a non-linear Plant", plant, cls=ControlError)
        self.plant = plant
        self._pl = plant_record(plant)
        self._sp = spring_record(plant.spring)
        self._hw = hardware_record(plant, parse_controller("lqr:30"))
        self._plv = np.array([self._pl.g, self._pl.n, self._pl.rm, self._pl.rd, self._pl.im])
        self._hwv = np.array([float(x) for x in self._hw])
        self.counters = np.zeros(len(COUNTERS))
        p = plant.params
        lo, hi = plant.spring.deflection_range_rad
        k_max = float(np.max(plant.spring.stiffness_nm_per_rad(np.linspace(lo, hi, 201))))
        #: The plant's fastest oscillation (stiffest spring on the motor-side inertia), rad/s.
        self.omega_max_rad_per_s = math.sqrt(
            max(k_max, 1e-9) * p.gear_ratio**2 / p.motor_side_inertia_kg_m2
        )
        self._fixed_substeps = substeps
        self.set_sample_rate(sample_rate_hz)
        self._state = np.zeros(6)
        self._out = np.zeros(8)
        self._drv = np.array([0.0, 1.0, 1.0, 1.0, 0.0, 0.0])  # locked output
        self.reset()

    def set_sample_rate(self, sample_rate_hz: float) -> None:
        """Change the period of :meth:`step` (the state is kept)."""
        if not (math.isfinite(sample_rate_hz) and 100.0 <= sample_rate_hz <= 100_000.0):
            raise input_error("sample_rate_hz", "be within [100, 100000] Hz", sample_rate_hz)
        self.sample_rate_hz = float(sample_rate_hz)
        self.period_s = 1.0 / self.sample_rate_hz
        substeps = self._fixed_substeps
        if substeps is None:
            substeps = max(1, math.ceil(self.omega_max_rad_per_s * self.period_s / ACCURACY))
        if not 1 <= int(substeps) <= 10_000:
            raise input_error("substeps", "be within [1, 10000]", substeps)
        self.substeps = int(substeps)

    def reset(self, torque_nm: float = 0.0) -> None:
        """Rest at ``torque_nm`` (the holding current's deflection), cold winding, t = 0."""
        from magsea.core.simulate.setup import hardware_state0

        s0, _u0 = hardware_state0(self.plant, torque_nm)
        self._state[:4] = s0
        self._state[4:] = 0.0
        self.counters[:] = 0.0

    @property
    def time_s(self) -> float:
        """Time since :meth:`reset` or since the output drive started, s."""
        return float(self._state[5])

    @property
    def output_driven(self) -> bool:
        """Whether the output drive runs (its time has not reached its duration)."""
        return bool(self._drv[0] == 2.0 and self._state[5] < self._drv[3])

    def drive_output(
        self,
        *,
        velocity_amplitude_rad_per_s: float,
        f0_hz: float,
        f1_hz: float,
        duration_s: float,
        sweep: str = "log",
    ) -> None:
        """Drive the output from now for ``duration_s``, then hold it where it is.

        The load velocity is ``A sin(phase)`` with the chirp phase from ``f0_hz`` to
        ``f1_hz`` (``log`` or ``linear``) of the simulator's transparency scenario: what
        a second motor on the output, velocity-controlled, imposes. The element's torque
        is what the load cell between them measures.
        """
        checks = (
            ("velocity_amplitude_rad_per_s", velocity_amplitude_rad_per_s, 0.0, 100.0),
            ("f0_hz", f0_hz, 1e-3, 0.5 * self.sample_rate_hz),
            ("f1_hz", f1_hz, 1e-3, 0.5 * self.sample_rate_hz),
            ("duration_s", duration_s, 1e-3, 3600.0),
        )
        for name, value, lo, hi in checks:
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise input_error(f"output.{name}", f"be within [{lo:g}, {hi:g}]", value)
        if sweep not in ("log", "linear"):
            raise input_error("output.sweep", "be 'log' or 'linear'", sweep)
        if sweep == "log" and f0_hz == f1_hz:
            raise input_error("output.f1_hz", "differ from f0_hz for a log sweep", f1_hz)
        self._drv[:] = [2.0, f0_hz, f1_hz, duration_s, 1.0 if sweep == "log" else 0.0,
                        velocity_amplitude_rad_per_s]  # fmt: skip
        self._state[5] = 0.0

    def lock_output(self) -> None:
        """Stop driving the output: it stays where it is."""
        self._drv[0] = 0.0

    @property
    def motor_angle_rad(self) -> float:
        return float(self._state[0])

    @property
    def load_angle_rad(self) -> float:
        return float(self._state[2])

    @property
    def winding_temperature_rise_k(self) -> float:
        return float(self._state[4])

    def step(self, current_a: float) -> PlantOutputs:
        """Hold ``current_a`` (the driver's command) for one period; the plant after it."""
        sp = self._sp
        advance_flat(
            self._state, float(current_a), self.period_s, self.substeps, self._plv,
            sp.breakpoints, sp.coefficients, sp.inv_h, self._hwv, self._drv, self.counters,
            self._out,
        )  # fmt: skip
        o = self._out
        return PlantOutputs(
            torque_nm=float(o[0]),
            deflection_rad=float(o[1]),
            motor_angle_rad=float(self._state[0]),
            motor_speed_rad_per_s=float(self._state[1]),
            current_a=float(o[2]),
            command_a=float(o[5]),
            contact_torque_nm=float(o[3]),
            voltage_v=float(o[4]),
            voltage_limited=bool(o[6]),
            current_limited=bool(o[7]),
        )
