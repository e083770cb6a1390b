"""Torque set-point signals for the dynamic bench: step, swept sine, multisine, PRBS.

An :class:`Excitation` describes a set-point ``tau_ref(t)`` sampled at the board's rate;
:meth:`Excitation.signal` returns the samples (an :class:`ExcitationSignal`), and
:meth:`Excitation.to_dict` / :func:`parse_excitation` are its JSON form for the API,
the CLI and the stored runs. Every signal is ``offset_nm`` plus a part of size
``amplitude_nm``:

``step``
    ``offset`` until ``step_time_s``, ``offset + amplitude`` after (amplitude may be
    negative for a step down).
``chirp``
    ``offset + amplitude sin(phi(t))``, ``phi`` the sweep phase of
    :func:`magsea.core.response.sweep_phase` from ``f0_hz`` to ``f1_hz`` over the
    duration (``log`` or ``linear``): the simulator's tracking scenario uses the same
    phase, so a measured chirp and its simulation line up sample by sample.
``multisine``
    A periodic sum of equal-amplitude cosines on chosen bins of the period
    ``period_s`` (frequency ``k / period_s``), with Schroeder's phases
    ``phi_k = -pi k (k - 1) / K`` for low crest factor (Schroeder, IEEE Trans. Inf.
    Theory 16, 1970), scaled so its peak is ``amplitude_nm``. Bins are given
    (``bins``) or ``lines`` log-spaced distinct bins between ``f0_hz`` and ``f1_hz``.
    Analysed over whole periods, it has no leakage.
``prbs``
    A maximum-length sequence (:func:`scipy.signal.max_len_seq`, a Fibonacci LFSR of
    ``prbs_order`` bits, period ``2**order - 1`` bits) with each bit held for
    ``clock_divider`` samples: ``offset +- amplitude``. Its power is flat within
    -3 dB up to about ``0.44 fs / divider`` (the sinc^2 of the hold).

Validation follows magsea's pattern: every error names the field, the value and the
allowed range (:data:`LIMITS`). The limits are the signal's own (sample rate, length);
what the hardware can take (current, deflection) is checked by the bench's safety.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from magsea.core.encoding import plain
from magsea.core.response import sweep_frequency, sweep_phase
from magsea.errors import input_error

__all__ = [
    "EXCITATION_KINDS",
    "LIMITS",
    "Excitation",
    "ExcitationSignal",
    "parse_excitation",
    "schroeder_phases",
]

ExcitationKind = Literal["step", "chirp", "multisine", "prbs"]
EXCITATION_KINDS: tuple[str, ...] = ("step", "chirp", "multisine", "prbs")

#: Allowed ranges ``(low, high)`` of the numeric fields (inclusive unless noted in
#: :data:`_OPEN_LOW`); the frequency limits are also bounded by the Nyquist frequency.
LIMITS: dict[str, tuple[float, float]] = {
    "sample_rate_hz": (1.0, 20_000.0),
    "duration_s": (0.0, 600.0),
    "amplitude_nm": (-100.0, 100.0),
    "offset_nm": (-100.0, 100.0),
    "step_time_s": (0.0, 600.0),
    "f0_hz": (1e-3, 10_000.0),  # 1 mHz: below it a sweep of at most 600 s has no cycle
    "f1_hz": (1e-3, 10_000.0),
    "period_s": (0.0, 600.0),
    "lines": (1.0, 2000.0),
    "prbs_order": (2.0, 31.0),
    "clock_divider": (1.0, 10_000.0),
    "seed": (1.0, 2.0**31 - 1.0),
}
_OPEN_LOW = {"duration_s", "period_s"}
_INTEGER = {"lines", "prbs_order", "clock_divider", "seed"}
#: Most samples of one signal (60 s at 5 kHz is 3e5; ten minutes at 20 kHz is 1.2e7).
MAX_SAMPLES = 12_000_000


def _number(name: str, value: Any) -> float:
    lo, hi = LIMITS[name]
    if isinstance(value, bool):
        raise input_error(name, "be a number", value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise input_error(name, "be a number", value) from None
    low_ok = v > lo if name in _OPEN_LOW else v >= lo
    if not (math.isfinite(v) and low_ok and v <= hi):
        bracket = "(" if name in _OPEN_LOW else "["
        raise input_error(name, f"be in {bracket}{lo:g}, {hi:g}]", value)
    if name in _INTEGER:
        if v != int(v):
            raise input_error(name, "be a whole number", value)
        return float(int(v))
    return v


def schroeder_phases(n: int) -> NDArray[np.float64]:
    """Schroeder's low-crest-factor phases ``-pi k (k - 1) / n`` for ``k = 1..n``.

    Parameters
    ----------
    n : int
        Number of equal-amplitude lines.

    Returns
    -------
    ndarray, shape (n,)
        Phases in rad.

    Examples
    --------
    >>> schroeder_phases(3).round(4).tolist()
    [-0.0, -2.0944, -6.2832]
    """
    k = np.arange(1, int(n) + 1, dtype=float)
    return -math.pi * k * (k - 1.0) / float(n)


@dataclass(frozen=True)
class ExcitationSignal:
    """The samples of an excitation.

    Attributes
    ----------
    time_s : ndarray, shape (n,)
        Sample times ``i / sample_rate_hz`` in s.
    setpoint_nm : ndarray, shape (n,)
        Torque set-point in Nm.
    excitation : Excitation
        What produced them.
    """

    time_s: NDArray[np.float64]
    setpoint_nm: NDArray[np.float64]
    excitation: Excitation

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (the samples as lists)."""
        return {
            "excitation": self.excitation.to_dict(),
            "time_s": self.time_s.tolist(),
            "setpoint_nm": self.setpoint_nm.tolist(),
        }


@dataclass(frozen=True)
class Excitation:
    """A torque set-point signal sampled at ``sample_rate_hz``.

    Parameters
    ----------
    kind : {"step", "chirp", "multisine", "prbs"}
        The signal (see the module docstring).
    sample_rate_hz : float
        Sample rate in Hz, in [1, 20000] (the board's frame rate).
    duration_s : float
        Length in s, in (0, 600].
    amplitude_nm : float
        Step size, sine amplitude, multisine peak or PRBS level in Nm, in [-100, 100],
        not 0 (negative: a step down, or the signal inverted).
    offset_nm : float
        Constant torque the signal rides on, in Nm, in [-100, 100].
    step_time_s : float, optional
        Step instant in s (default 10 % of the duration, a baseline before the step).
    f0_hz, f1_hz : float
        Band of a chirp (start and end) or a multisine without ``bins`` (``lines``
        bins inside it); ``0 < f0 < f1 < sample_rate_hz / 2``.
    sweep : {"log", "linear"}
        Chirp law.
    period_s : float, optional
        Multisine period in s (default 1 s, at most the duration); bins are multiples
        of ``1 / period_s``.
    bins : tuple of int, optional
        Multisine bins (``k / period_s`` Hz each, below Nyquist); overrides ``lines``.
    lines : int
        Number of log-spaced multisine bins in ``[f0_hz, f1_hz]`` (fewer if the period's
        resolution cannot hold them distinct).
    prbs_order : int
        LFSR length in bits, in [2, 31].
    clock_divider : int
        Samples per PRBS bit, in [1, 10000].
    seed : int
        Initial LFSR state (non-zero; taken modulo ``2**order - 1``, plus 1).

    Examples
    --------
    >>> sig = Excitation("prbs", sample_rate_hz=1000, duration_s=0.1, prbs_order=5).signal()
    >>> sig.setpoint_nm.size, sorted(set(sig.setpoint_nm.tolist()))
    (100, [-1.0, 1.0])
    """

    kind: ExcitationKind = "chirp"
    sample_rate_hz: float = 2000.0
    duration_s: float = 10.0
    amplitude_nm: float = 1.0
    offset_nm: float = 0.0
    step_time_s: float | None = None
    f0_hz: float = 1.0
    f1_hz: float = 200.0
    sweep: Literal["log", "linear"] = "log"
    period_s: float | None = None
    bins: tuple[int, ...] | None = None
    lines: int = 50
    prbs_order: int = 11
    clock_divider: int = 1
    seed: int = 1

    def __post_init__(self) -> None:
        if self.kind not in EXCITATION_KINDS:
            raise input_error("kind", "be 'step', 'chirp', 'multisine' or 'prbs'", self.kind)
        for name in ("sample_rate_hz", "duration_s", "amplitude_nm", "offset_nm"):
            object.__setattr__(self, name, _number(name, getattr(self, name)))
        if self.amplitude_nm == 0.0:
            raise input_error("amplitude_nm", "differ from 0 (in [-100, 100])", 0.0)
        peak = abs(self.offset_nm) + abs(self.amplitude_nm)
        if peak > LIMITS["offset_nm"][1]:
            raise input_error(
                "amplitude_nm",
                f"keep |offset_nm| + |amplitude_nm| at most 100 Nm (offset {self.offset_nm:g})",
                self.amplitude_nm,
            )
        n = self.n_samples
        if n < 2:
            raise input_error(
                "duration_s", f"hold at least 2 samples at {self.sample_rate_hz:g} Hz",
                self.duration_s,
            )  # fmt: skip
        if n > MAX_SAMPLES:
            raise input_error(
                "duration_s",
                f"hold at most {MAX_SAMPLES} samples at {self.sample_rate_hz:g} Hz",
                self.duration_s,
            )
        for name in ("lines", "prbs_order", "clock_divider", "seed"):
            object.__setattr__(self, name, int(_number(name, getattr(self, name))))
        if self.step_time_s is not None:
            t = _number("step_time_s", self.step_time_s)
            if t >= self.duration_s:
                raise input_error(
                    "step_time_s", f"be below duration_s ({self.duration_s:g})", self.step_time_s
                )
            object.__setattr__(self, "step_time_s", t)
        nyquist = 0.5 * self.sample_rate_hz
        if self.kind == "chirp" or (self.kind == "multisine" and self.bins is None):
            f0 = _number("f0_hz", self.f0_hz)
            f1 = _number("f1_hz", self.f1_hz)
            if f1 <= f0:
                raise input_error("f1_hz", f"be larger than f0_hz ({f0:g})", self.f1_hz)
            if f1 >= nyquist:
                raise input_error(
                    "f1_hz", f"be below the Nyquist frequency ({nyquist:g} Hz)", self.f1_hz
                )
            object.__setattr__(self, "f0_hz", f0)
            object.__setattr__(self, "f1_hz", f1)
        if self.sweep not in ("log", "linear"):
            raise input_error("sweep", "be 'log' or 'linear'", self.sweep)
        if self.period_s is not None:
            p = _number("period_s", self.period_s)
            if p > self.duration_s:
                raise input_error(
                    "period_s", f"be at most duration_s ({self.duration_s:g})", self.period_s
                )
            object.__setattr__(self, "period_s", p)
        if self.kind == "multisine":
            if self.effective_period_s > self.duration_s:
                raise input_error(
                    "period_s",
                    f"be at most duration_s ({self.duration_s:g}; the default is 1 s)",
                    self.period_s,
                )
            if self.bins is not None:
                object.__setattr__(self, "bins", self._checked_bins(self.bins))
            elif not self._band_bins().size:
                raise input_error(
                    "f1_hz",
                    f"leave a bin of the period (1/{self.effective_period_s:g} s) in "
                    f"[f0_hz, f1_hz]",
                    self.f1_hz,
                )

    # ------------------------------------------------------------------ derived

    @property
    def n_samples(self) -> int:
        """Number of samples, ``round(duration_s * sample_rate_hz)``."""
        return round(self.duration_s * self.sample_rate_hz)

    @property
    def effective_step_time_s(self) -> float:
        """The step instant in s (``step_time_s`` or 10 % of the duration)."""
        return 0.1 * self.duration_s if self.step_time_s is None else float(self.step_time_s)

    @property
    def effective_period_s(self) -> float:
        """The multisine period in s, a whole number of samples."""
        if self.kind == "multisine":
            return self._multisine_period_samples() / self.sample_rate_hz
        return 1.0 if self.period_s is None else float(self.period_s)

    def _multisine_period_samples(self) -> int:
        p = 1.0 if self.period_s is None else float(self.period_s)
        return max(2, round(p * self.sample_rate_hz))

    @property
    def period_samples(self) -> int | None:
        """Samples per period of a periodic signal (multisine, PRBS), else None."""
        if self.kind == "multisine":
            return self._multisine_period_samples()
        if self.kind == "prbs":
            return (2**self.prbs_order - 1) * self.clock_divider
        return None

    def _checked_bins(self, bins: Any) -> tuple[int, ...]:
        try:
            values = [int(b) for b in bins]
            exact = all(float(b) == int(b) for b in bins)
        except (TypeError, ValueError):
            raise input_error("bins", "be a list of whole numbers", bins) from None
        n = self.period_samples or 2
        top = (n - 1) // 2
        if not values or not exact or min(values) < 1 or max(values) > top:
            raise input_error(
                "bins", f"be distinct whole numbers in [1, {top}] (below Nyquist)", bins,
                allowed=f"[1, {top}]",
            )  # fmt: skip
        if len(set(values)) != len(values):
            raise input_error("bins", "be distinct", bins)
        return tuple(sorted(values))

    def _band_bins(self) -> NDArray[np.int64]:
        df = 1.0 / self.effective_period_s
        lo = max(1, math.ceil(self.f0_hz / df - 1e-9))
        hi = min(math.floor(self.f1_hz / df + 1e-9), ((self.period_samples or 2) - 1) // 2)
        if hi < lo:
            return np.zeros(0, dtype=np.int64)
        wanted = np.geomspace(lo, hi, self.lines) if self.lines > 1 else np.array([lo])
        return np.unique(np.round(wanted).astype(np.int64))

    @property
    def multisine_bins(self) -> tuple[int, ...]:
        """The bins of a multisine (empty for the other kinds)."""
        if self.kind != "multisine":
            return ()
        if self.bins is not None:
            return tuple(self.bins)
        return tuple(int(b) for b in self._band_bins())

    @property
    def band_hz(self) -> tuple[float, float]:
        """The band the signal excites, ``(low, high)`` in Hz.

        A step excites everything up to Nyquist (with falling power); a PRBS from its
        period's fundamental to ``0.44 fs / divider`` (its power's -3 dB point).
        """
        fs = self.sample_rate_hz
        if self.kind == "chirp":
            return self.f0_hz, self.f1_hz
        if self.kind == "multisine":
            k = self.multisine_bins
            return k[0] / self.effective_period_s, k[-1] / self.effective_period_s
        if self.kind == "prbs":
            n = self.period_samples or 1
            return fs / n, min(0.443 * fs / self.clock_divider, 0.5 * fs)
        return 1.0 / self.duration_s, 0.5 * fs

    @property
    def excited_frequencies_hz(self) -> NDArray[np.float64] | None:
        """The multisine's line frequencies in Hz (None for the other kinds)."""
        if self.kind != "multisine":
            return None
        return np.asarray(self.multisine_bins, dtype=float) / self.effective_period_s

    # ------------------------------------------------------------------ samples

    def values(self, time_s: Any) -> NDArray[np.float64]:
        """The set-point in Nm at arbitrary times in s (periodic kinds wrap).

        Parameters
        ----------
        time_s : array-like, shape (n,)
            Times in s from the start of the signal.

        Returns
        -------
        ndarray, shape (n,)

        Examples
        --------
        >>> Excitation("step", duration_s=1.0, step_time_s=0.5).values([0.2, 0.7]).tolist()
        [0.0, 1.0]
        """
        t = np.asarray(time_s, dtype=float)
        a, c = self.amplitude_nm, self.offset_nm
        if self.kind == "step":
            return np.where(t >= self.effective_step_time_s, c + a, c)
        if self.kind == "chirp":
            ph = sweep_phase(t, self.f0_hz, self.f1_hz, self.duration_s, self.sweep)
            return np.asarray(c + a * np.sin(ph), dtype=float)
        if self.kind == "multisine":
            return c + a * self._multisine_unit(t)
        idx = np.floor(t * self.sample_rate_hz + 1e-9).astype(np.int64)
        seq = self._prbs_period()
        return np.asarray(c + a * seq[np.mod(idx, seq.size)], dtype=float)

    def signal(self) -> ExcitationSignal:
        """The samples at ``i / sample_rate_hz``, ``i = 0..n_samples-1``.

        Examples
        --------
        >>> sig = Excitation("chirp", sample_rate_hz=1000, duration_s=1.0, f1_hz=100).signal()
        >>> float(sig.time_s[1]), round(float(abs(sig.setpoint_nm).max()), 3)
        (0.001, 1.0)
        """
        t = np.arange(self.n_samples, dtype=float) / self.sample_rate_hz
        if self.kind == "prbs":
            seq = self._prbs_period()
            reps = -(-t.size // seq.size)
            y = self.offset_nm + self.amplitude_nm * np.tile(seq, reps)[: t.size]
        else:
            y = self.values(t)
        return ExcitationSignal(t, np.asarray(y, dtype=float), self)

    def instantaneous_frequency_hz(self, time_s: Any) -> NDArray[np.float64] | None:
        """A chirp's frequency in Hz at ``time_s`` (None for the other kinds)."""
        if self.kind != "chirp":
            return None
        f = sweep_frequency(time_s, self.f0_hz, self.f1_hz, self.duration_s, self.sweep)
        return np.asarray(f, dtype=float)

    def _multisine_unit(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        k = np.asarray(self.multisine_bins, dtype=float)
        phases = schroeder_phases(k.size)
        w = 2.0 * math.pi * k / self.effective_period_s
        n = self.period_samples or 2
        grid = np.arange(n) / self.sample_rate_hz
        # The peak over one sampled period sets the scale, so the samples peak at 1.
        scale = np.max(np.abs(np.cos(np.outer(grid, w) + phases).sum(axis=1)))
        tt = np.mod(t, self.effective_period_s)
        out = np.zeros(tt.shape)
        for wi, pi in zip(w, phases, strict=True):
            out += np.cos(wi * tt + pi)
        return np.asarray(out / scale, dtype=float)

    def _prbs_period(self) -> NDArray[np.float64]:
        from scipy.signal import max_len_seq

        order = self.prbs_order
        s = (self.seed - 1) % (2**order - 1) + 1  # 1 .. 2^order - 1: never the zero state
        state = np.array([(s >> i) & 1 for i in range(order)], dtype=np.int8)
        bits, _ = max_len_seq(order, state=state)
        levels = 2.0 * bits.astype(float) - 1.0
        return np.repeat(levels, self.clock_divider)

    # ------------------------------------------------------------------ JSON

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict: the inputs (those of the kind) and derived facts.

        :func:`parse_excitation` reads it back (derived keys are ignored).

        Examples
        --------
        >>> d = Excitation("step", duration_s=1.0).to_dict()
        >>> d["kind"], d["step_time_s"], d["n_samples"]
        ('step', 0.1, 2000)
        """
        d: dict[str, Any] = {
            "kind": self.kind,
            "sample_rate_hz": self.sample_rate_hz,
            "duration_s": self.duration_s,
            "amplitude_nm": self.amplitude_nm,
            "offset_nm": self.offset_nm,
        }
        if self.kind == "step":
            d["step_time_s"] = self.effective_step_time_s
        if self.kind == "chirp" or (self.kind == "multisine" and self.bins is None):
            d["f0_hz"] = self.f0_hz
            d["f1_hz"] = self.f1_hz
        if self.kind == "chirp":
            d["sweep"] = self.sweep
        if self.kind == "multisine":
            d["period_s"] = self.effective_period_s
            if self.bins is not None:
                d["bins"] = list(self.bins)
            else:
                d["lines"] = self.lines
            d["excited_bins"] = list(self.multisine_bins)
        if self.kind == "prbs":
            d["prbs_order"] = self.prbs_order
            d["clock_divider"] = self.clock_divider
            d["seed"] = self.seed
        d["n_samples"] = self.n_samples
        d["period_samples"] = self.period_samples
        d["band_hz"] = list(self.band_hz)
        return plain(d)


_INPUTS = (
    "kind", "sample_rate_hz", "duration_s", "amplitude_nm", "offset_nm", "step_time_s",
    "f0_hz", "f1_hz", "sweep", "period_s", "bins", "lines", "prbs_order", "clock_divider",
    "seed",
)  # fmt: skip
_DERIVED = ("n_samples", "period_samples", "band_hz", "excited_bins")


def parse_excitation(data: Any, **overrides: Any) -> Excitation:
    """An :class:`Excitation` from its dict form (as :meth:`Excitation.to_dict` writes).

    Parameters
    ----------
    data : dict or Excitation
        ``{"kind": "chirp", "f0_hz": 1, ...}``; missing keys take the defaults, derived
        keys (``n_samples``, ``period_samples``, ``band_hz``, ``excited_bins``) are
        ignored, unknown keys are an error.
    **overrides
        Fields that replace those of ``data`` (e.g. the board's ``sample_rate_hz``).

    Examples
    --------
    >>> parse_excitation({"kind": "multisine", "f0_hz": 1, "f1_hz": 10, "lines": 4}).multisine_bins
    (1, 2, 5, 10)
    >>> parse_excitation({"kind": "chirp", "f1_hz": 5000})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    magsea.errors.InputError: Input f1_hz must be below the Nyquist frequency (1000 Hz); ...
    """
    if isinstance(data, Excitation):
        data = data.to_dict()
    if not isinstance(data, dict):
        raise input_error("excitation", "be an object with a 'kind'", data)
    merged = {**data, **overrides}
    unknown = sorted(set(merged) - set(_INPUTS) - set(_DERIVED))
    if unknown:
        raise input_error(
            unknown[0],
            f"be one of the excitation's fields ({', '.join(_INPUTS)})",
            merged[unknown[0]],
        )
    fields = {k: v for k, v in merged.items() if k in _INPUTS and v is not None}
    if "bins" in fields:
        bins = fields["bins"]
        if isinstance(bins, str | bytes) or not hasattr(bins, "__iter__"):
            raise input_error("bins", "be a list of whole numbers", bins)
        fields["bins"] = tuple(bins)
        if fields.get("kind", "chirp") != "multisine":
            fields.pop("bins")
    return Excitation(**fields)
