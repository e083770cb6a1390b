"""Frequency response of a measured run: H1 estimate, coherence, bandwidth with confidence.

The torque loop's frequency response from set-point ``x`` to measured torque ``y`` is
estimated from the recorded signals as ``H1(f) = Gxy(f) / Gxx(f)`` with Welch-averaged
auto- and cross-spectra (:func:`scipy.signal.welch`, :func:`scipy.signal.csd`) and
the coherence ``gamma^2 = |Gxy|^2 / (Gxx Gyy)`` (:func:`scipy.signal.coherence`). H1 is
unbiased by noise on the output (load-cell noise, quantisation); noise on the input
would bias it low, but the input here is the set-point the host sends, known exactly.

Confidence (Bendat & Piersol, *Random Data*, 4th ed., §9.2.4, with their ``n = 2 n_d``
degrees of freedom): with ``n_d`` independent averages the true ``H`` lies, with
probability ``1 - alpha``, inside the circle of radius ``r |H1|`` around the estimate,
``r^2 = F(2, 2 n_d - 2; alpha) (1 - gamma^2) / ((n_d - 1) gamma^2)`` (for many averages
``-ln(alpha) (1 - gamma^2) / (n_d gamma^2)``, the complex-Gaussian limit); so the gain
is within ``|H1| (1 +- r)`` and the phase within ``+- asin(r)``. Overlapped segments are
not independent: ``n_d`` is the segment count divided by Welch's variance factor
``1 + 2 sum_k (1 - k/K) c(k)^2`` (``c(k)`` the window's overlap correlation at a shift of
``k`` hops), 1.06 for a Hann window at 50 % overlap. On white noise through a known
filter these intervals hold the truth in 95 % of bins (tests/core/test_frequency_response).

The -3 dB bandwidth is :func:`magsea.core.response.bandwidth` on the coherent bins
against the gain of the lowest coherent bins; its confidence interval is where the
lower and the upper gain bound cross the same level.

A multisine analysed over whole periods with a rectangular window has no leakage: the
estimate is then taken at its excited lines only (the first period, which holds the
start's transient, is left out when there are at least four). A step is analysed in the time
domain (:func:`magsea.core.response.step_metrics`).

The simulator's prediction of the same experiment (:func:`predict`) runs the set-point
sequence through :func:`magsea.core.simulate.simulate` (:meth:`Scenario.from_excitation
<magsea.core.simulate.scenarios.Scenario.from_excitation>`), and :func:`analyse`
estimates both with the same settings, so measured and simulated curves are comparable
bin by bin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from magsea.core.encoding import json_float, plain
from magsea.core.excitation import Excitation
from magsea.core.response import StepMetrics, bandwidth, step_metrics
from magsea.errors import InputError, input_error

if TYPE_CHECKING:
    from magsea.core.control import Controller
    from magsea.core.plant import Plant
    from magsea.core.simulate.results import SimulationResult

__all__ = [
    "Comparison",
    "MeasuredResponse",
    "RunAnalysis",
    "analyse",
    "compare",
    "confidence_radius",
    "estimate_h1",
    "predict",
    "uniform_signals",
]

#: Bins with a coherence below this are left out of the bandwidth and the comparison.
MIN_COHERENCE = 0.8


def confidence_radius(
    coherence: ArrayLike, averages: float, confidence: float = 0.95
) -> NDArray[np.float64]:
    """Relative radius ``r`` of the confidence circle around an H1 estimate.

    Parameters
    ----------
    coherence : array-like, shape (m,)
        Ordinary coherence ``gamma^2`` per bin, in [0, 1].
    averages : float
        Number of independent averages ``n_d`` (> 2).
    confidence : float
        Probability that the true response lies inside, in (0, 1).

    Returns
    -------
    ndarray, shape (m,)
        ``r`` with ``|H - H1| <= r |H1|`` (inf where the coherence is 0).

    Examples
    --------
    >>> float(confidence_radius([1.0], 10)[0])
    0.0
    >>> round(float(confidence_radius([0.9], 10)[0]), 3)
    0.209
    """
    from scipy.stats import f as f_dist

    n = float(averages)
    if not (math.isfinite(n) and n > 2):
        raise input_error("averages", "be larger than 2 (more segments)", averages)
    if not 0 < confidence < 1:
        raise input_error("confidence", "be in (0, 1)", confidence)
    g2 = np.clip(np.asarray(coherence, dtype=float), 0.0, 1.0)
    fq = float(f_dist.ppf(confidence, 2.0, 2.0 * n - 2.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = fq * (1.0 - g2) / ((n - 1.0) * g2)
    return np.asarray(np.sqrt(np.where(g2 > 0, r2, np.inf)), dtype=float)


def _welch_variance_factor(window: NDArray[np.float64], hop: int, segments: int) -> float:
    """``1 + 2 sum_k (1 - k/K) c(k)^2``: Welch's variance ratio of overlapped segments."""
    w2 = float(np.dot(window, window))
    total = 1.0
    k = 1
    while k * hop < window.size and k < segments:
        c = float(np.dot(window[k * hop :], window[: window.size - k * hop])) / w2
        total += 2.0 * (1.0 - k / segments) * c * c
        k += 1
    return total


@dataclass(frozen=True)
class MeasuredResponse:
    """An H1 frequency-response estimate with coherence and confidence.

    Attributes
    ----------
    frequency_hz : ndarray, shape (m,)
        Analysis frequencies in Hz (inside the excited band).
    response : ndarray, shape (m,)
        ``H1`` (complex; torque / set-point, dimensionless).
    coherence : ndarray, shape (m,)
        ``gamma^2`` in [0, 1].
    radius : ndarray, shape (m,)
        Relative confidence radius (:func:`confidence_radius`).
    averages : float
        Independent averages ``n_d``.
    segment_samples : int
        Samples per Welch segment (resolution ``fs / segment_samples``).
    window : str
        Segment window.
    confidence : float
        Probability of the intervals.
    """

    frequency_hz: NDArray[np.float64]
    response: NDArray[np.complex128]
    coherence: NDArray[np.float64]
    radius: NDArray[np.float64]
    averages: float
    segment_samples: int
    window: str
    confidence: float
    min_coherence: float = MIN_COHERENCE
    notes: tuple[str, ...] = field(default=())
    sample_rate_hz: float | None = None

    @property
    def magnitude_db(self) -> NDArray[np.float64]:
        """Gain in dB."""
        return np.asarray(20.0 * np.log10(np.abs(self.response)), dtype=float)

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        """Unwrapped phase in degrees."""
        return np.asarray(np.degrees(np.unwrap(np.angle(self.response))), dtype=float)

    @property
    def magnitude_bounds_db(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper gain bound in dB (lower -inf where ``r >= 1``)."""
        m = self.magnitude_db
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = m + 20.0 * np.log10(np.clip(1.0 - self.radius, 0.0, None))
        return np.asarray(lo, dtype=float), np.asarray(m + 20.0 * np.log10(1.0 + self.radius))

    @property
    def phase_halfwidth_deg(self) -> NDArray[np.float64]:
        """Half-width of the phase interval in degrees (180 where ``r >= 1``)."""
        r = np.clip(self.radius, 0.0, 1.0)
        return np.asarray(np.where(self.radius < 1.0, np.degrees(np.arcsin(r)), 180.0))

    @property
    def coherent(self) -> NDArray[np.bool_]:
        """Bins whose coherence reaches :attr:`min_coherence`."""
        return np.asarray(self.coherence >= self.min_coherence)

    def reference_gain_db(self) -> float | None:
        """The low-frequency gain: mean of the (up to) three lowest coherent bins."""
        idx = np.flatnonzero(self.coherent)[:3]
        if idx.size == 0:
            return None
        return float(np.mean(self.magnitude_db[idx]))

    def bandwidth(self, drop_db: float = 3.0) -> dict[str, float | None]:
        """-3 dB bandwidth, the phase there and their confidence intervals.

        Returns
        -------
        dict
            ``bandwidth_hz``, ``bandwidth_low_hz``, ``bandwidth_high_hz``,
            ``phase_at_bandwidth_deg``, ``phase_halfwidth_deg``, ``reference_gain_db``
            (None where the coherent gain never drops by ``drop_db``).
        """
        ref = self.reference_gain_db()
        keys = ("bandwidth_hz", "bandwidth_low_hz", "bandwidth_high_hz",
                "phase_at_bandwidth_deg", "phase_halfwidth_deg")  # fmt: skip
        out: dict[str, float | None] = dict.fromkeys(keys)
        out["reference_gain_db"] = ref
        ok = self.coherent
        if ref is None or np.count_nonzero(ok) < 2:
            return out
        f = self.frequency_hz[ok]
        m = self.magnitude_db[ok]
        ph = self.phase_deg[ok]
        lo_b, hi_b = (b[ok] for b in self.magnitude_bounds_db)
        bw, phase = bandwidth(f, m, ph, drop_db=drop_db, reference_db=ref)
        if bw is None:
            return out
        bw_lo, _ = bandwidth(f, np.maximum(lo_b, -1e3), ph, drop_db=drop_db, reference_db=ref)
        bw_hi, _ = bandwidth(f, hi_b, ph, drop_db=drop_db, reference_db=ref)
        half = float(np.interp(math.log(bw), np.log(f), self.phase_halfwidth_deg[ok]))
        out.update(
            bandwidth_hz=bw,
            bandwidth_low_hz=bw_lo if bw_lo is not None else None,
            bandwidth_high_hz=bw_hi,
            phase_at_bandwidth_deg=phase,
            phase_halfwidth_deg=half,
        )
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (per-bin arrays, intervals and the bandwidth)."""
        lo, hi = self.magnitude_bounds_db
        return plain(
            {
                "frequency_hz": self.frequency_hz,
                "magnitude_db": self.magnitude_db,
                "phase_deg": self.phase_deg,
                "coherence": self.coherence,
                "magnitude_low_db": lo,
                "magnitude_high_db": hi,
                "phase_halfwidth_deg": self.phase_halfwidth_deg,
                "coherent": self.coherent,
                "averages": self.averages,
                "segment_samples": self.segment_samples,
                "resolution_hz": (
                    None
                    if self.sample_rate_hz is None
                    else self.sample_rate_hz / self.segment_samples
                ),
                "window": self.window,
                "confidence": self.confidence,
                "min_coherence": self.min_coherence,
                "estimator": "H1 = Gxy / Gxx (Welch), coherence, Bendat & Piersol intervals",
                "notes": list(self.notes),
                **self.bandwidth(),
            }
        )


def uniform_signals(
    time_s: ArrayLike, *signals: ArrayLike, sample_rate_hz: float
) -> tuple[NDArray[np.float64], list[NDArray[np.float64]], list[str]]:
    """Signals on the uniform grid ``t0 + i / sample_rate_hz`` (interpolated over gaps).

    Parameters
    ----------
    time_s : array-like, shape (n,)
        Sample times in s (increasing; a board's timestamps).
    *signals : array-like, shape (n,)
        The recorded channels.
    sample_rate_hz : float
        The nominal rate.

    Returns
    -------
    (ndarray, list of ndarray, list of str)
        The uniform times, the signals on them, and notes (gaps, jitter) in words.

    Examples
    --------
    >>> t, (y,), notes = uniform_signals([0.0, 0.001, 0.003], [0.0, 1.0, 3.0],
    ...                                  sample_rate_hz=1000)
    >>> y.tolist(), notes
    ([0.0, 1.0, 2.0, 3.0], ['1 sample(s) missing in 1 gap(s), linearly interpolated'])
    """
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise input_error("time_s", "be 1-d with at least 3 samples", t.shape)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise input_error("time_s", "increase strictly", "non-increasing timestamps")
    fs = float(sample_rate_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise input_error("sample_rate_hz", "be larger than 0", sample_rate_hz)
    arrays = [np.asarray(s, dtype=float) for s in signals]
    for a in arrays:
        if a.shape != t.shape:
            raise input_error("signals", f"match time_s ({t.size} samples)", a.shape)
    notes: list[str] = []
    step = np.diff(t) * fs
    gaps = np.round(step) - 1
    missing = int(np.sum(np.clip(gaps, 0, None)))
    n = round((t[-1] - t[0]) * fs) + 1
    grid = t[0] + np.arange(n) / fs
    if missing:
        notes.append(
            f"{missing} sample(s) missing in {int(np.count_nonzero(gaps > 0))} gap(s), "
            "linearly interpolated"
        )
    jitter = float(np.max(np.abs(step - np.round(step)))) if step.size else 0.0
    if jitter > 0.05:
        notes.append(f"timestamp jitter up to {jitter:.2f} samples, resampled")
    if not missing and jitter <= 0.05:
        return grid, arrays, notes
    return grid, [np.interp(grid, t, a) for a in arrays], notes


def estimate_h1(
    input_signal: ArrayLike,
    output_signal: ArrayLike,
    sample_rate_hz: float,
    *,
    segment_samples: int | None = None,
    overlap: float = 0.5,
    window: str = "hann",
    band_hz: tuple[float, float] | None = None,
    lines_hz: ArrayLike | None = None,
    confidence: float = 0.95,
    min_coherence: float = MIN_COHERENCE,
) -> MeasuredResponse:
    """H1 estimate ``Gxy / Gxx`` of ``output / input`` with coherence and intervals.

    Parameters
    ----------
    input_signal, output_signal : array-like, shape (n,)
        Uniformly sampled input (the set-point, Nm) and output (torque, Nm); their means
        are removed per segment (``detrend="constant"``).
    sample_rate_hz : float
        Sample rate in Hz.
    segment_samples : int, optional
        Welch segment length (default: ``n // 8``, at least 64, so about 15 averages at
        50 % overlap).
    overlap : float
        Segment overlap fraction in [0, 0.9].
    window : str
        A :func:`scipy.signal.get_window` name (``"boxcar"`` for whole periods of a
        periodic signal).
    band_hz : (float, float), optional
        Keep the bins inside this band (the excitation's).
    lines_hz : array-like, optional
        Keep only the bins nearest these frequencies (a multisine's lines).
    confidence : float
        Probability of the intervals.
    min_coherence : float
        Coherence below which a bin is not used for the bandwidth.

    Returns
    -------
    MeasuredResponse

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(2**15)
    >>> y = 0.5 * x + 0.05 * rng.standard_normal(x.size)
    >>> h = estimate_h1(x, y, 1000.0, segment_samples=512)
    >>> bool(np.allclose(abs(h.response), 0.5, rtol=0.05)), round(h.averages)
    (True, 120)
    """
    from scipy.signal import coherence as sp_coherence
    from scipy.signal import csd, get_window, welch

    x = np.asarray(input_signal, dtype=float)
    y = np.asarray(output_signal, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise input_error("output_signal", f"match input_signal ({x.shape})", y.shape)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise input_error("signals", "be finite", "NaN or infinite samples")
    fs = float(sample_rate_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise input_error("sample_rate_hz", "be larger than 0", sample_rate_hz)
    if not 0 <= overlap <= 0.9:
        raise input_error("overlap", "be in [0, 0.9]", overlap)
    nseg = max(64, x.size // 8) if segment_samples is None else int(segment_samples)
    if nseg < 16 or nseg > x.size:
        raise input_error(
            "segment_samples", f"be in [16, {x.size}] (the record's length)", segment_samples
        )
    hop = max(1, nseg - round(overlap * nseg))
    noverlap = nseg - hop
    segments = 1 + (x.size - nseg) // hop
    win = np.asarray(get_window(window, nseg), dtype=float)
    averages = segments / _welch_variance_factor(win, hop, segments)
    if averages <= 2.0:
        raise input_error(
            "segment_samples",
            f"leave more than 2 independent averages ({averages:.2f} with {segments} "
            f"segment(s) of {nseg})",
            nseg,
        )
    kw: dict[str, Any] = {"fs": fs, "window": win, "nperseg": nseg, "noverlap": noverlap}
    with np.errstate(divide="ignore", invalid="ignore"):  # unexcited bins: 0 / 0
        f, gxx = welch(x, **kw)
        _, gxy = csd(x, y, **kw)
        _, coh = sp_coherence(x, y, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = gxy / gxx
    keep = (f > 0) & (gxx > 1e-12 * np.max(gxx))
    if band_hz is not None:
        lo, hi = (float(v) for v in band_hz)
        keep &= (f >= lo * (1 - 1e-9)) & (f <= hi * (1 + 1e-9))
    notes: list[str] = []
    if lines_hz is not None:
        lines = np.asarray(lines_hz, dtype=float)
        idx = np.unique(np.clip(np.round(lines * nseg / fs).astype(int), 0, f.size - 1))
        mask = np.zeros_like(keep)
        mask[idx] = True
        keep &= mask
    if np.count_nonzero(keep) < 2:
        raise InputError(
            "The record has fewer than 2 excited frequency bins to analyse; make it longer "
            "or widen the excitation's band.",
            field="segment_samples",
            value=nseg,
        )
    r = confidence_radius(coh[keep], averages, confidence)
    return MeasuredResponse(
        np.asarray(f[keep], dtype=float),
        np.asarray(h[keep], dtype=complex),
        np.asarray(coh[keep], dtype=float),
        r,
        float(averages),
        nseg,
        str(window),
        float(confidence),
        float(min_coherence),
        tuple(notes),
        fs,
    )


def _default_settings(excitation: Excitation, n: int) -> dict[str, Any]:
    """Estimator settings suited to the excitation: resolution, window, lines."""
    fs = excitation.sample_rate_hz
    if excitation.kind == "multisine":
        period = excitation.period_samples or n
        return {
            "segment_samples": period,
            "overlap": 0.0,
            "window": "boxcar",
            "lines_hz": excitation.excited_frequencies_hz,
        }
    if excitation.kind == "prbs":
        period = excitation.period_samples or n
        seg = period if n // period >= 4 else max(64, n // 8)
        win = "boxcar" if seg == period else "hann"
        return {"segment_samples": seg, "overlap": 0.0 if seg == period else 0.5, "window": win}
    lo = excitation.band_hz[0]
    seg = 2 ** math.ceil(math.log2(max(64.0, 2.0 * fs / lo)))  # resolution <= f0 / 2
    seg = min(seg, max(64, n // 8))
    return {"segment_samples": seg, "overlap": 0.5, "window": "hann"}


@dataclass(frozen=True)
class Comparison:
    """Measured against simulated response, on the bins both hold coherently."""

    bandwidth_measured_hz: float | None
    bandwidth_simulated_hz: float | None
    bandwidth_error_pct: float | None
    bandwidth_within_interval: bool | None
    rms_gain_difference_db: float | None
    rms_phase_difference_deg: float | None
    bins: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return plain(dict(self.__dict__))


def compare(measured: MeasuredResponse, simulated: MeasuredResponse) -> Comparison:
    """Bandwidths and gain/phase differences of two estimates of one experiment.

    Examples
    --------
    >>> f = np.array([1.0, 10.0, 100.0, 1000.0])
    >>> h = 1 / (1 + 1j * f / 100)
    >>> m = MeasuredResponse(f, h, np.ones(4), np.zeros(4), 10.0, 64, "hann", 0.95)
    >>> c = compare(m, m)
    >>> c.bandwidth_error_pct, c.rms_gain_difference_db, c.bins
    (0.0, 0.0, 4)
    """
    bm = measured.bandwidth()
    bs = simulated.bandwidth()
    fm, fs_ = measured.frequency_hz, simulated.frequency_hz
    _, im, is_ = np.intersect1d(np.round(fm, 9), np.round(fs_, 9), return_indices=True)
    ok = measured.coherent[im] & simulated.coherent[is_]
    im, is_ = im[ok], is_[ok]
    gain = phase = None
    if im.size:
        d = measured.magnitude_db[im] - simulated.magnitude_db[is_]
        gain = float(np.sqrt(np.mean(d * d)))
        dp = np.degrees(np.angle(measured.response[im] / simulated.response[is_]))
        phase = float(np.sqrt(np.mean(dp * dp)))
    bw_m, bw_s = bm["bandwidth_hz"], bs["bandwidth_hz"]
    err = inside = None
    if bw_m is not None and bw_s is not None:
        err = 100.0 * (bw_m - bw_s) / bw_s
        lo, hi = bm["bandwidth_low_hz"], bm["bandwidth_high_hz"]
        inside = bool((lo is None or lo <= bw_s) and (hi is None or bw_s <= hi))
    return Comparison(bw_m, bw_s, err, inside, gain, phase, int(im.size))


@dataclass(frozen=True)
class RunAnalysis:
    """The analysis of one experiment: a frequency response or step metrics, and the
    simulator's prediction of the same experiment analysed the same way."""

    excitation: dict[str, Any]
    measured: MeasuredResponse | None = None
    simulated: MeasuredResponse | None = None
    comparison: Comparison | None = None
    step: StepMetrics | None = None
    simulated_step: StepMetrics | None = None
    tracking: dict[str, float | None] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return plain(
            {
                "excitation": self.excitation,
                "measured": None if self.measured is None else self.measured.to_dict(),
                "simulated": None if self.simulated is None else self.simulated.to_dict(),
                "comparison": None if self.comparison is None else self.comparison.to_dict(),
                "step": None if self.step is None else self.step.to_dict(),
                "simulated_step": (
                    None if self.simulated_step is None else self.simulated_step.to_dict()
                ),
                "tracking": self.tracking,
                "notes": list(self.notes),
            }
        )


def predict(
    plant: Plant,
    controller: Controller,
    excitation: Excitation,
    *,
    start_torque_nm: float | None = None,
) -> SimulationResult:
    """The simulator's run of the experiment: its set-points, held at the board's rate.

    Parameters
    ----------
    plant, controller :
        What the bench has (e.g. the emulator's plant and on-board controller).
    excitation : Excitation
        The experiment's set-point signal.
    start_torque_nm : float, optional
        The torque the run starts from at rest (default: the first set-point).

    Returns
    -------
    SimulationResult
        Recorded once per set-point sample (times ``i / sample_rate_hz``).
    """
    from magsea.core.simulate import Scenario, simulate

    scenario = Scenario.from_excitation(excitation, start_torque_nm=start_torque_nm)
    return simulate(plant, controller, scenario, warn=False)


def _step_of(excitation: Excitation, t: NDArray[np.float64], torque: NDArray[np.float64],
             current: NDArray[np.float64] | None) -> StepMetrics:  # fmt: skip
    t0 = excitation.effective_step_time_s
    i0 = int(np.searchsorted(t - t[0], t0 - 1e-9))
    if t.size - i0 < 3:
        raise input_error("duration_s", "leave at least 3 samples after the step", t.size - i0)
    cur = None if current is None else current[i0:]
    return step_metrics(
        t[i0:], torque[i0:], excitation.offset_nm,
        excitation.offset_nm + excitation.amplitude_nm, current_a=cur,
    )  # fmt: skip


def analyse(
    excitation: Excitation,
    time_s: ArrayLike,
    setpoint_nm: ArrayLike,
    torque_nm: ArrayLike,
    *,
    current_a: ArrayLike | None = None,
    simulated: SimulationResult | None = None,
    simulated_start: int = 0,
    settle_s: float = 0.0,
    **settings: Any,
) -> RunAnalysis:
    """Analyse a measured run (and the simulator's prediction of it the same way).

    Parameters
    ----------
    excitation : Excitation
        The experiment's signal (its kind picks the analysis, its band the bins).
    time_s, setpoint_nm, torque_nm : array-like, shape (n,)
        The run's samples (board time in s; gaps are interpolated and noted).
    current_a : array-like, shape (n,), optional
        Measured current (for the step's current peak).
    simulated : SimulationResult, optional
        :func:`predict` of the same experiment (same sample rate).
    simulated_start : int
        The simulated record's sample that the measured sample 0 is (when the measured
        signals start later than the set-point sequence).
    settle_s : float
        Leading time left out of a frequency response (start transients).
    **settings
        Overrides of :func:`estimate_h1` (``segment_samples``, ``window``, ...).

    Returns
    -------
    RunAnalysis
    """
    fs = excitation.sample_rate_hz
    channels = [setpoint_nm, torque_nm] + ([] if current_a is None else [current_a])
    t, arrays, notes = uniform_signals(time_s, *channels, sample_rate_hz=fs)
    x, y = arrays[0], arrays[1]
    cur = arrays[2] if current_a is not None else None
    err = y - x
    tracking = {
        "rms_tracking_error_nm": json_float(np.sqrt(np.mean(err * err))),
        "max_tracking_error_nm": json_float(np.max(np.abs(err))),
    }
    sim = None
    if simulated is not None:
        start = int(simulated_start)
        stop = start + x.size
        if start < 0 or stop > simulated.series["time_s"].size:
            raise input_error(
                "simulated_start",
                f"leave the simulated record ({simulated.series['time_s'].size} samples) "
                f"covering the {x.size} measured ones",
                simulated_start,
            )
        sim = tuple(
            simulated.series[k][start:stop]
            for k in ("time_s", "reference_nm", "torque_nm", "current_a")
        )
    if excitation.kind == "step":
        step = _step_of(excitation, t, y, cur)
        sim_step = None if sim is None else _step_of(excitation, sim[0], sim[2], sim[3])
        return RunAnalysis(excitation.to_dict(), step=step, simulated_step=sim_step,
                           tracking=tracking, notes=tuple(notes))  # fmt: skip
    i0 = round(max(0.0, float(settle_s)) * fs)
    kw = {**_default_settings(excitation, x.size - i0), **settings}
    if excitation.kind != "multisine":
        kw.setdefault("band_hz", excitation.band_hz)
    if excitation.kind in ("multisine", "prbs") and kw.get("window") == "boxcar":
        period = int(kw["segment_samples"])
        i0 = int(math.ceil(i0 / period) * period)  # whole periods
        if i0 == 0 and x.size >= 4 * period:  # the first holds the start's transient
            i0 = period
            notes.append("the first period (the start's transient) is left out")
    measured = estimate_h1(x[i0:], y[i0:], fs, **kw)
    simulated_fr = comparison = None
    if sim is not None:
        simulated_fr = estimate_h1(sim[1][i0 : x.size], sim[2][i0 : x.size], fs, **kw)
        comparison = compare(measured, simulated_fr)
    notes.extend(measured.notes)
    return RunAnalysis(
        excitation.to_dict(), measured, simulated_fr, comparison, tracking=tracking,
        notes=tuple(notes),
    )  # fmt: skip
