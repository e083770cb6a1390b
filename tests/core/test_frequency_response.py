"""H1 estimates, their confidence, and the simulator's prediction of an experiment."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from magsea.core.assumptions import assumption_set
from magsea.core.control import parse_controller
from magsea.core.excitation import Excitation
from magsea.core.frequency_response import (
    _welch_variance_factor,
    analyse,
    confidence_radius,
    estimate_h1,
    predict,
    uniform_signals,
)
from magsea.core.plant import Plant
from magsea.core.response import step_metrics
from magsea.core.simulate import Scenario, linear_closed_loop, simulate
from magsea.errors import InputError


def _filter_data(seed: int, noise: float, n: int = 2**14):
    """White input through a known low-pass, plus white output noise."""
    fs = 1000.0
    b, a = signal.butter(2, 100.0, fs=fs)
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n)
    y = signal.lfilter(b, a, x) + noise * rng.standard_normal(n)
    return fs, b, a, x, y


def test_h1_matches_a_known_filter_and_its_intervals_cover_the_truth():
    fs, b, a, x, y = _filter_data(0, 0.3)
    h = estimate_h1(x, y, fs, segment_samples=256, band_hz=(5.0, 300.0))
    _, truth = signal.freqz(b, a, worN=h.frequency_hz, fs=fs)
    inside = np.abs(h.response - truth) <= h.radius * np.abs(h.response)
    # 95 % intervals: most bins cover the truth, and they are not uselessly wide
    assert np.mean(inside) >= 0.9
    assert np.median(h.radius) < 0.3
    # the coherence is what the noise leaves: |H|^2 Sxx / (|H|^2 Sxx + noise)
    expected = np.abs(truth) ** 2 / (np.abs(truth) ** 2 + 0.3**2)
    well = expected > 0.5  # the estimate is biased low where little is coherent
    assert_allclose(h.coherence[well], expected[well], atol=0.06)
    assert_allclose(np.diff(h.frequency_hz), fs / 256, rtol=1e-9)


def test_interval_coverage_over_many_records():
    """The 95 % circle holds the true response in about 95 % of bins and records."""
    hits = []
    for seed in range(20):
        fs, b, a, x, y = _filter_data(seed, 0.5, n=4096)
        h = estimate_h1(x, y, fs, segment_samples=256, band_hz=(20.0, 150.0))
        _, truth = signal.freqz(b, a, worN=h.frequency_hz, fs=fs)
        hits.append(np.abs(h.response - truth) <= h.radius * np.abs(h.response))
    coverage = float(np.mean(np.concatenate(hits)))
    assert 0.92 <= coverage <= 0.98


def test_confidence_radius_and_welch_factor():
    # r^2 = F(2, 2n-2; 0.95) (1-g2) / ((n-1) g2) (Bendat & Piersol, n = 2 n_d dof)
    from scipy.stats import f

    r = confidence_radius([0.5, 0.9, 1.0], 20)
    fq = f.ppf(0.95, 2, 38)
    assert_allclose(r, np.sqrt(fq / 19 * np.array([1.0, 1 / 9, 0.0])), rtol=1e-12)
    # many averages: the complex-Gaussian limit -ln(0.05) (1 - g2) / (n g2)
    big = confidence_radius([0.5], 1e6)
    assert_allclose(big**2, -math.log(0.05) / 1e6, rtol=1e-3)
    # Hann at 50 % overlap: Welch's variance factor 1 + 2 c(1)^2, c(1) = 1/6 (x (1 - 1/K))
    win = signal.get_window("hann", 1024)
    assert_allclose(_welch_variance_factor(win, 512, 10_000), 1 + 2 / 36, rtol=1e-3)
    assert _welch_variance_factor(signal.get_window("boxcar", 64), 64, 10) == 1.0
    with pytest.raises(InputError) as err:
        confidence_radius([0.9], 2)
    assert err.value.field == "averages"


def test_chirp_h1_of_the_linear_loop_matches_python_control():
    plant, ctrl = Plant.linear(30.0), parse_controller("lqr:30")
    ex = Excitation("chirp", sample_rate_hz=20_000, duration_s=4.0, f0_hz=2, f1_hz=1500)
    res = predict(plant, ctrl, ex)
    n = ex.n_samples
    s = res.series
    analysis = analyse(ex, s["time_s"][:n], s["reference_nm"][:n], s["torque_nm"][:n])
    h = analysis.measured
    sys = linear_closed_loop(plant, ctrl)[0, 0]
    ana = control.frequency_response(sys, 2 * np.pi * h.frequency_hz)
    mag = 20 * np.log10(np.asarray(ana.magnitude).ravel())
    ok = h.frequency_hz > 10
    assert_allclose(h.magnitude_db[ok], mag[ok], atol=0.15)
    bw = h.bandwidth()
    assert_allclose(bw["bandwidth_hz"], control.bandwidth(sys) / (2 * np.pi), rtol=0.02)
    assert bw["bandwidth_low_hz"] <= bw["bandwidth_hz"] <= bw["bandwidth_high_hz"]


def test_multisine_is_read_at_its_lines_without_leakage():
    fs = 2000.0
    ex = Excitation("multisine", sample_rate_hz=fs, duration_s=8.0, period_s=1.0, f0_hz=2,
                    f1_hz=400, lines=40)  # fmt: skip
    sig = ex.signal()
    b, a = signal.butter(1, 150.0, fs=fs)
    # periodic steady state: filter three periods, keep the last eight
    x = np.tile(sig.setpoint_nm[:2000], 11)
    y = signal.lfilter(b, a, x)[-16_000:]
    out = analyse(ex, sig.time_s, x[-16_000:], y)
    h = out.measured
    assert_allclose(h.frequency_hz, ex.excited_frequencies_hz)
    _, truth = signal.freqz(b, a, worN=h.frequency_hz, fs=fs)
    assert_allclose(h.response, truth, rtol=1e-6)
    assert h.window == "boxcar" and h.segment_samples == 2000


def test_step_analysis_is_the_core_step_metrics():
    ex = Excitation("step", sample_rate_hz=10_000, duration_s=0.05, step_time_s=0.01,
                    amplitude_nm=2, offset_nm=1)  # fmt: skip
    sig = ex.signal()
    t = sig.time_s
    y = np.where(t >= 0.01, 1 + 2 * (1 - np.exp(-(t - 0.01) / 2e-3)), 1.0)
    out = analyse(ex, t, sig.setpoint_nm, y)
    ref = step_metrics(t[100:], y[100:], 1.0, 3.0)
    assert out.step == ref
    assert_allclose(out.step.rise_time_s, 2e-3 * math.log(9), rtol=1e-2)
    assert out.measured is None


def test_gaps_are_interpolated_and_reported():
    t = np.arange(100) / 100.0
    keep = np.ones(100, bool)
    keep[[10, 11, 50]] = False
    grid, (y,), notes = uniform_signals(t[keep], np.sin(t[keep]), sample_rate_hz=100.0)
    assert_allclose(grid, t)
    assert_allclose(y, np.sin(t), atol=1e-4)
    assert notes == ["3 sample(s) missing in 2 gap(s), linearly interpolated"]
    with pytest.raises(InputError) as err:
        uniform_signals([0.0, 0.0, 1.0], [1, 2, 3], sample_rate_hz=1.0)
    assert err.value.field == "time_s"


def test_bad_estimator_settings_name_their_field():
    x = np.random.default_rng(0).standard_normal(1000)
    with pytest.raises(InputError) as err:
        estimate_h1(x, x, 1000.0, segment_samples=600)  # one segment: no averages
    assert err.value.field == "segment_samples"
    with pytest.raises(InputError) as err:
        estimate_h1(x, x[:-1], 1000.0)
    assert err.value.field == "output_signal"
    with pytest.raises(InputError) as err:
        estimate_h1(x, x, 1000.0, band_hz=(600.0, 700.0))
    assert err.value.field == "segment_samples"


@pytest.mark.slow
def test_hardware_bandwidth_agrees_with_the_simulators_swept_sine_estimate():
    """Two estimators of one simulated loop: H1 of a chirp sequence at the board's rate
    and the simulator's own swept-sine demodulation (tracking scenario)."""
    aset = assumption_set("hardware")
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctrl = aset.controller("scheduled", spring=spring)
    ex = Excitation("chirp", sample_rate_hz=2000, duration_s=8.0, f0_hz=2, f1_hz=400,
                    amplitude_nm=0.5, offset_nm=2.0)  # fmt: skip
    res = predict(plant, ctrl, ex)
    n = ex.n_samples
    s = res.series
    assert_allclose(s["time_s"][:n], ex.signal().time_s, atol=1e-9)
    rng = np.random.default_rng(3)
    measured = s["torque_nm"][:n] + 0.01 * rng.standard_normal(n)  # load-cell noise
    out = analyse(ex, s["time_s"][:n], s["reference_nm"][:n], measured, simulated=res)
    sweep = simulate(
        plant, ctrl,
        Scenario("tracking", offset_nm=2.0, amplitude_nm=0.5, f0_hz=2, f1_hz=400, duration_s=8),
    )  # fmt: skip
    bw = out.measured.bandwidth()["bandwidth_hz"]
    assert_allclose(bw, sweep.metrics["bandwidth_hz"], rtol=0.05)
    c = out.comparison
    assert abs(c.bandwidth_error_pct) < 5
    assert c.bandwidth_within_interval
    assert c.rms_gain_difference_db < 0.5
    d = out.to_dict()
    assert d["measured"]["bandwidth_hz"] == pytest.approx(bw)
    assert len(d["simulated"]["frequency_hz"]) == len(d["simulated"]["magnitude_db"])


@pytest.mark.slow
def test_a_saturating_prbs_has_no_coherent_response_and_a_small_one_has():
    """A 1 Nm PRBS at 2 kHz drives the hardware current into its 15 A limit about half of
    the time: the loop is not linear and no bin is coherent; at 0.2 Nm it is linear."""
    aset = assumption_set("hardware")
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctrl = aset.controller("scheduled", spring=spring, sample_rate_hz=2000.0)
    out = {}
    for amplitude in (1.0, 0.2):
        ex = Excitation("prbs", sample_rate_hz=2000, duration_s=3.0, amplitude_nm=amplitude,
                        offset_nm=2.0, prbs_order=9)  # fmt: skip
        res = predict(plant, ctrl, ex)
        n = ex.n_samples
        s = res.series
        h = analyse(ex, s["time_s"][:n], s["reference_nm"][:n], s["torque_nm"][:n]).measured
        out[amplitude] = (res.metrics["limits"]["current_limited_pct"], np.mean(h.coherent))
    assert out[1.0][0] > 20 and out[1.0][1] < 0.2
    assert out[0.2][0] == 0 and out[0.2][1] > 0.95
