"""The bench's set-point signals: their spectra, periods and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.excitation import Excitation, parse_excitation, schroeder_phases
from magsea.core.simulate import Scenario
from magsea.errors import InputError


def test_step_levels_and_instant():
    sig = Excitation("step", sample_rate_hz=1000, duration_s=0.5, amplitude_nm=-2,
                     offset_nm=3, step_time_s=0.1).signal()  # fmt: skip
    assert sig.setpoint_nm.size == 500
    before = sig.setpoint_nm[sig.time_s < 0.1]
    after = sig.setpoint_nm[sig.time_s >= 0.1]
    assert before.size == 100
    assert np.all(before == 3.0)
    assert np.all(after == 1.0)


def test_chirp_is_the_simulators_tracking_reference():
    ex = Excitation("chirp", sample_rate_hz=2000, duration_s=2.0, amplitude_nm=0.5,
                    offset_nm=4.0, f0_hz=2.0, f1_hz=300.0)  # fmt: skip
    sc = Scenario("tracking", offset_nm=4.0, amplitude_nm=0.5, f0_hz=2.0, f1_hz=300.0,
                  duration_s=2.0)  # fmt: skip
    sig = ex.signal()
    ref = np.array([sc.signals(t)[0] for t in sig.time_s[::37]])
    assert_allclose(sig.setpoint_nm[::37], ref, atol=1e-12)
    f = ex.instantaneous_frequency_hz(np.array([0.0, 2.0]))
    assert_allclose(f, [2.0, 300.0])


@pytest.mark.parametrize("sweep", ["log", "linear"])
def test_chirp_zero_crossings_follow_its_frequency(sweep):
    ex = Excitation("chirp", sample_rate_hz=20_000, duration_s=4.0, f0_hz=5.0, f1_hz=50.0,
                    sweep=sweep)  # fmt: skip
    sig = ex.signal()
    y = sig.setpoint_nm
    crossings = sig.time_s[1:][np.diff(np.signbit(y)) != 0]
    # between two crossings half a period passes: 1 / (2 dt) is the local frequency
    mid = 0.5 * (crossings[1:] + crossings[:-1])
    local = 0.5 / np.diff(crossings)
    assert_allclose(local, ex.instantaneous_frequency_hz(mid), rtol=0.01)


def test_multisine_puts_equal_lines_on_its_bins_only():
    ex = Excitation("multisine", sample_rate_hz=1000, duration_s=3.0, amplitude_nm=2.0,
                    offset_nm=1.0, period_s=1.0, f0_hz=2.0, f1_hz=200.0, lines=30)  # fmt: skip
    bins = np.asarray(ex.multisine_bins)
    assert 20 <= bins.size <= 30
    assert bins[0] == 2 and bins[-1] == 200
    sig = ex.signal()
    y = sig.setpoint_nm
    assert_allclose(np.max(np.abs(y - 1.0)), 2.0, rtol=1e-12)  # the peak is the amplitude
    periods = y.reshape(3, 1000)
    assert_allclose(periods[0], periods[2], atol=1e-12)  # periodic
    spec = np.abs(np.fft.rfft(periods[0] - 1.0))
    assert_allclose(spec[0], 0.0, atol=1e-9)
    lines = spec[bins]
    assert_allclose(lines, lines[0], rtol=1e-9)  # equal amplitudes
    others = np.delete(spec, bins)
    assert np.max(others) < 1e-9 * lines[0]
    assert_allclose(ex.excited_frequencies_hz, bins.astype(float))


def test_schroeder_phases_lower_the_crest_factor():
    n, k = 4096, np.arange(1, 101)
    t = np.arange(n) / n
    zero = np.cos(2 * np.pi * np.outer(t, k)).sum(axis=1)
    schroeder = np.cos(2 * np.pi * np.outer(t, k) + schroeder_phases(k.size)).sum(axis=1)

    def crest(x):
        return np.max(np.abs(x)) / np.sqrt(np.mean(x * x))

    assert crest(zero) > 10  # sqrt(2 * 100) for all phases equal
    assert crest(schroeder) < 2.0  # Schroeder: about sqrt(2) * 1.2


def test_multisine_explicit_bins_and_their_limits():
    ex = Excitation("multisine", sample_rate_hz=100, duration_s=2.0, period_s=2.0, bins=[5, 1, 9])
    assert ex.multisine_bins == (1, 5, 9)
    assert_allclose(ex.excited_frequencies_hz, [0.5, 2.5, 4.5])
    with pytest.raises(InputError) as err:
        Excitation("multisine", sample_rate_hz=100, duration_s=2.0, period_s=2.0, bins=[100])
    assert err.value.field == "bins" and "[1, 99]" in str(err.value)


def test_prbs_is_a_maximum_length_sequence():
    order, div = 7, 3
    ex = Excitation("prbs", sample_rate_hz=1000, duration_s=1.0, amplitude_nm=0.5,
                    offset_nm=2.0, prbs_order=order, clock_divider=div)  # fmt: skip
    n_bits = 2**order - 1
    assert ex.period_samples == n_bits * div
    y = ex.signal().setpoint_nm
    assert set(np.unique(y).tolist()) == {1.5, 2.5}
    period = (y[: n_bits * div] - 2.0) / 0.5
    bits = period.reshape(n_bits, div)
    assert np.all(bits == bits[:, :1])  # each bit held for `div` samples
    b = bits[:, 0]
    assert b.sum() == 1  # one more 1 than -1 in a maximum-length sequence
    # circular autocorrelation: n at lag 0, -1 at every other lag
    acf = np.array([np.dot(b, np.roll(b, lag)) for lag in range(n_bits)])
    assert acf[0] == n_bits
    assert np.all(acf[1:] == -1)
    assert_allclose(y[n_bits * div : 2 * n_bits * div], y[: n_bits * div])  # periodic
    other = Excitation("prbs", sample_rate_hz=1000, duration_s=1.0, prbs_order=order, seed=5)
    assert not np.array_equal(other.signal().setpoint_nm[:n_bits], np.sign(period[::div]))


def test_prbs_values_at_times_match_the_samples():
    ex = Excitation("prbs", sample_rate_hz=500, duration_s=3.0, prbs_order=6, clock_divider=2)
    sig = ex.signal()
    assert_allclose(ex.values(sig.time_s), sig.setpoint_nm)


@pytest.mark.parametrize("kind", ["step", "chirp", "multisine", "prbs"])
def test_dict_round_trip(kind):
    ex = Excitation(kind, sample_rate_hz=1000, duration_s=2.0, amplitude_nm=0.7, offset_nm=-1,
                    f0_hz=1.0, f1_hz=100.0, lines=10, prbs_order=9, clock_divider=2)  # fmt: skip
    d = ex.to_dict()
    again = parse_excitation(d)
    assert_allclose(again.signal().setpoint_nm, ex.signal().setpoint_nm, atol=1e-12)
    assert again.to_dict() == d
    assert d["n_samples"] == 2000
    lo, hi = d["band_hz"]
    assert 0 < lo < hi <= 500


@pytest.mark.parametrize(
    ("fields", "field", "words"),
    [
        ({"kind": "sine"}, "kind", "'step', 'chirp'"),
        ({"sample_rate_hz": 0}, "sample_rate_hz", "[1, 20000]"),
        ({"duration_s": 0}, "duration_s", "(0, 600]"),
        ({"duration_s": float("nan")}, "duration_s", "(0, 600]"),
        ({"duration_s": "long"}, "duration_s", "be a number"),
        ({"amplitude_nm": 0}, "amplitude_nm", "differ from 0"),
        ({"amplitude_nm": 500}, "amplitude_nm", "[-100, 100]"),
        ({"amplitude_nm": 60, "offset_nm": 60}, "amplitude_nm", "at most 100 Nm"),
        ({"f0_hz": 10, "f1_hz": 5}, "f1_hz", "larger than f0_hz (10)"),
        ({"f1_hz": 1000}, "f1_hz", "Nyquist frequency (1000 Hz)"),
        ({"kind": "step", "step_time_s": 20}, "step_time_s", "below duration_s (10)"),
        ({"kind": "prbs", "prbs_order": 40}, "prbs_order", "[2, 31]"),
        ({"kind": "prbs", "clock_divider": 1.5}, "clock_divider", "whole number"),
        ({"kind": "multisine", "period_s": 20}, "period_s", "at most duration_s (10)"),
        ({"kind": "multisine", "f0_hz": 0.2, "f1_hz": 0.5}, "f1_hz", "leave a bin"),
        ({"sweep": "cubic"}, "sweep", "'log' or 'linear'"),
        ({"colour": "red"}, "colour", "one of the excitation's fields"),
    ],
)
def test_bad_input_names_field_value_and_range(fields, field, words):
    with pytest.raises(InputError) as err:
        parse_excitation(fields)
    assert err.value.field == field
    assert words in str(err.value)
    assert "instead received" in str(err.value)


def test_too_many_samples_is_refused_before_any_work():
    with pytest.raises(InputError) as err:
        Excitation("chirp", sample_rate_hz=20_000, duration_s=601.0)
    assert err.value.field == "duration_s"
    ex = Excitation("chirp", sample_rate_hz=20_000, duration_s=600.0, f1_hz=100)
    assert ex.n_samples == 12_000_000
    assert math.isclose(ex.band_hz[1], 100.0)


def test_multisine_with_bins_round_trips_without_a_band():
    ex = Excitation("multisine", sample_rate_hz=100, duration_s=2.0, period_s=2.0, bins=[3, 7])
    d = ex.to_dict()
    assert d["bins"] == [3, 7] and d["excited_bins"] == [3, 7] and "f1_hz" not in d
    assert parse_excitation(d).to_dict() == d


@pytest.mark.parametrize("f0", [5e-324, 1e-310, 1e-9])
def test_a_subnormal_start_frequency_is_refused_by_name(f0: float) -> None:
    """f0_hz far below any sweep that runs (a 5e-324 Hz chirp overflowed in the sweep's
    log: a RuntimeWarning and a 500 from POST /api/dynamic/runs)."""
    with pytest.raises(InputError, match=r"Input f0_hz must be in \[0\.001, 10000\]"):
        parse_excitation({"kind": "chirp", "f0_hz": f0, "f1_hz": 200.0, "duration_s": 1.0})
    slow = parse_excitation({"kind": "chirp", "f0_hz": 1e-3, "f1_hz": 900.0, "duration_s": 600})
    assert np.all(np.isfinite(slow.signal().setpoint_nm))
