"""The scenarios of Okken (2021), §V-B..V-D: steps, torque tracking, transparency; and a
set-point sequence (a bench experiment's signal, :mod:`magsea.core.excitation`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magsea.core.response import sweep_frequency, sweep_phase
from magsea.errors import input_error

__all__ = ["Scenario", "parse_scenario"]

# --------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class Scenario:
    """A simulation scenario (Okken (2021), §V-B..V-D).

    Parameters
    ----------
    kind : {"step", "tracking", "transparency", "sequence"}
        ``step``: reference ``tau0 -> tau1`` at t = 0 from rest in equilibrium at tau0.
        ``tracking``: ``tau_ref = offset + amplitude sin(phi(t))``, swept sine, load fixed.
        ``transparency``: constant ``tau_ref = offset``, the load velocity is forced with
        ``load_velocity_amplitude sin(phi(t))``.
        ``sequence``: the set-points ``setpoints_nm`` at ``setpoint_rate_hz``, each held
        for one sample (a bench board's zero-order hold), load fixed, from rest in
        equilibrium at the first set-point (build it with :meth:`from_setpoints`).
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
    setpoints_nm : ndarray, shape (m,), optional
        Set-points in Nm of a sequence.
    setpoint_rate_hz : float
        Their rate in Hz.
    excitation : dict, optional
        What the sequence is (an :class:`~magsea.core.excitation.Excitation` dict), for
        the results.
    start_torque_nm : float, optional
        The torque a sequence starts from at rest (default: its first set-point; a bench
        run starts from wherever the board was, e.g. at rest with the motor off).

    Examples
    --------
    >>> parse_scenario("step:4.5:5.5").tau1_nm
    5.5
    """

    kind: Literal["step", "tracking", "transparency", "sequence"] = "step"
    tau0_nm: float = 0.0
    tau1_nm: float = 1.0
    offset_nm: float = 0.0
    amplitude_nm: float = 1.0
    f0_hz: float = 1.0
    f1_hz: float = 1000.0
    duration_s: float | None = None
    sweep: Literal["log", "linear"] = "log"
    load_velocity_amplitude_rad_per_s: float = 0.1
    setpoints_nm: NDArray[np.float64] | None = field(default=None, compare=False, repr=False)
    setpoint_rate_hz: float = 0.0
    excitation: dict[str, Any] | None = field(default=None, compare=False)
    start_torque_nm: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("step", "tracking", "transparency", "sequence"):
            raise input_error(
                "scenario", "be 'step', 'tracking', 'transparency' or 'sequence'", self.kind
            )
        if self.kind == "sequence":
            self._check_sequence()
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
        if self.kind in ("tracking", "transparency"):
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

    def _check_sequence(self) -> None:
        try:
            rate = float(self.setpoint_rate_hz)
        except (TypeError, ValueError):
            raise input_error("setpoint_rate_hz", "be a number", self.setpoint_rate_hz) from None
        if not (math.isfinite(rate) and 0 < rate <= 1e6):
            raise input_error("setpoint_rate_hz", "be in (0, 1e6] Hz", self.setpoint_rate_hz)
        object.__setattr__(self, "setpoint_rate_hz", rate)
        if self.setpoints_nm is None:
            raise input_error("setpoints_nm", "be given for a sequence", None)
        try:
            y = np.array(self.setpoints_nm, dtype=float)
        except (TypeError, ValueError):
            raise input_error("setpoints_nm", "be a list of numbers", "...") from None
        if y.ndim != 1 or y.size < 2:
            raise input_error("setpoints_nm", "be 1-d with at least 2 samples", y.shape)
        if not np.all(np.isfinite(y)):
            raise input_error("setpoints_nm", "be finite", "a NaN or infinite sample")
        y.setflags(write=False)
        object.__setattr__(self, "setpoints_nm", y)
        if self.start_torque_nm is not None:
            try:
                start = float(self.start_torque_nm)
            except (TypeError, ValueError):
                raise input_error("start_torque_nm", "be a number", self.start_torque_nm) from None
            if not math.isfinite(start):
                raise input_error("start_torque_nm", "be finite", self.start_torque_nm)
            object.__setattr__(self, "start_torque_nm", start)

    @classmethod
    def from_setpoints(
        cls,
        setpoints_nm: ArrayLike,
        setpoint_rate_hz: float,
        *,
        duration_s: float | None = None,
        excitation: dict[str, Any] | None = None,
        start_torque_nm: float | None = None,
    ) -> Scenario:
        """A sequence scenario: the set-points at their rate, held sample by sample.

        Parameters
        ----------
        setpoints_nm : array-like, shape (m,)
            Set-points in Nm (at least 2).
        setpoint_rate_hz : float
            Their rate in Hz.
        duration_s : float, optional
            Simulated time (default: the sequence's length ``m / rate``).
        excitation : dict, optional
            What the sequence is, reported in :meth:`to_dict`.
        start_torque_nm : float, optional
            The torque held at rest at t = 0 (default: the first set-point).

        Examples
        --------
        >>> sc = Scenario.from_setpoints([0.0, 1.0, 1.0, 0.5], 1000.0)
        >>> sc.effective_duration_s, sc.signals(0.0015)[0], sc.initial_torque_nm
        (0.004, 1.0, 0.0)
        """
        return cls(
            "sequence",
            setpoints_nm=np.asarray(setpoints_nm, dtype=float),
            setpoint_rate_hz=setpoint_rate_hz,
            duration_s=duration_s,
            excitation=excitation,
            start_torque_nm=start_torque_nm,
        )

    @classmethod
    def from_excitation(
        cls,
        excitation: Any,
        *,
        duration_s: float | None = None,
        start_torque_nm: float | None = None,
    ) -> Scenario:
        """The sequence of an :class:`~magsea.core.excitation.Excitation`'s samples.

        Examples
        --------
        >>> from magsea.core.excitation import Excitation
        >>> ex = Excitation("step", sample_rate_hz=1000, duration_s=0.01, offset_nm=2.0)
        >>> sc = Scenario.from_excitation(ex)
        >>> sc.initial_torque_nm, sc.signals(0.005)[0]
        (2.0, 3.0)
        """
        sig = excitation.signal()
        return cls.from_setpoints(
            sig.setpoint_nm,
            excitation.sample_rate_hz,
            duration_s=duration_s,
            excitation=excitation.to_dict(),
            start_torque_nm=start_torque_nm,
        )

    @property
    def effective_duration_s(self) -> float:
        """Simulated time in s (``duration_s``, or the default of the kind)."""
        if self.duration_s is not None:
            return float(self.duration_s)
        if self.kind == "sequence":
            return self._sequence().size / self.setpoint_rate_hz
        return 0.02 if self.kind == "step" else 100.0

    def _sequence(self) -> NDArray[np.float64]:
        if self.setpoints_nm is None:  # pragma: no cover - checked at construction
            raise input_error("setpoints_nm", "be given for a sequence", None)
        return self.setpoints_nm

    @property
    def initial_torque_nm(self) -> float:
        """The torque held at t = 0."""
        if self.kind == "sequence":
            if self.start_torque_nm is not None:
                return float(self.start_torque_nm)
            return float(self._sequence()[0])
        return self.tau0_nm if self.kind == "step" else self.offset_nm

    @property
    def code(self) -> str:
        """Command-line form."""
        if self.kind == "step":
            return f"step:{self.tau0_nm:g}:{self.tau1_nm:g}"
        if self.kind == "sequence":
            return "sequence"
        return f"{self.kind}:{self.offset_nm:g}"

    def signals(self, t: float) -> tuple[float, float, float]:
        """Reference (Nm), load velocity (rad/s) and load acceleration (rad/s^2) at t."""
        if self.kind == "step":
            return self.tau1_nm, 0.0, 0.0
        if self.kind == "sequence":
            seq = self._sequence()
            i = min(max(math.floor(t * self.setpoint_rate_hz + 1e-6), 0), seq.size - 1)
            return float(seq[i]), 0.0, 0.0
        ph = float(sweep_phase(t, self.f0_hz, self.f1_hz, self.effective_duration_s, self.sweep))
        if self.kind == "tracking":
            return self.offset_nm + self.amplitude_nm * math.sin(ph), 0.0, 0.0
        f = float(sweep_frequency(t, self.f0_hz, self.f1_hz, self.effective_duration_s, self.sweep))
        amp = self.load_velocity_amplitude_rad_per_s
        return self.offset_nm, amp * math.sin(ph), amp * math.cos(ph) * 2 * math.pi * f

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (a sequence's samples are not in it: their count and rate are)."""
        if self.kind == "sequence":
            seq = self._sequence()
            return {
                "kind": "sequence",
                "code": self.code,
                "setpoint_rate_hz": self.setpoint_rate_hz,
                "setpoints": int(seq.size),
                "setpoint_range_nm": [float(seq.min()), float(seq.max())],
                "start_torque_nm": self.initial_torque_nm,
                "duration_s": self.effective_duration_s,
                "excitation": self.excitation,
            }
        return {
            "kind": self.kind,
            "code": self.code,
            "tau0_nm": self.tau0_nm,
            "tau1_nm": self.tau1_nm,
            "offset_nm": self.offset_nm,
            "amplitude_nm": self.amplitude_nm,
            "f0_hz": self.f0_hz,
            "f1_hz": self.f1_hz,
            "duration_s": self.effective_duration_s,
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
