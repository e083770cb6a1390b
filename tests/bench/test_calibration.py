"""Tare, linear calibration with runs, arm geometry, spike filter and drift watch."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.bench.calibration import (
    STANDARD_GRAVITY_M_PER_S2,
    ArmGeometry,
    Calibration,
    CalibrationRun,
    DriftWatch,
    SpikeFilter,
    calibrate,
    mass_torque_nm,
    median3,
    tare,
)
from magsea.bench.protocol import firmware_millivolt, firmware_torque_nm
from magsea.errors import DataError, InputError


def test_tare_is_the_median_and_tolerates_one_spike() -> None:
    rng = np.random.default_rng(1)
    counts = 75_450 + rng.normal(0, 40, 30).round()
    counts[7] += 150_000  # one spike
    result = tare(counts)
    assert abs(result.zero_offset_counts - 75_450) < 40
    assert result.spread_counts < 400
    assert result.n_readings == 30


def test_tare_refuses_a_moving_element() -> None:
    moving = np.linspace(75_000, 90_000, 20)  # after median-of-3: 17 of 19 steps remain
    with pytest.raises(DataError, match=r"readings must be steady .* spread of 13421.1 counts"):
        tare(moving, max_spread_counts=2000)


def test_tare_needs_three_readings() -> None:
    with pytest.raises(InputError, match="at least 3 readings"):
        tare([1, 2])


def test_firmware_calibration_per_count_matches_the_firmware_formula() -> None:
    cal = Calibration.firmware()
    for counts in (-500_000, 0, 75_457, 1_000_000):
        fw = firmware_torque_nm(firmware_millivolt(counts))
        assert abs(cal.moment_nm(counts) - fw) < 5e-5


def test_tare_moves_the_zero_and_keeps_the_slope() -> None:
    cal = Calibration.firmware().with_tare(75_000)
    assert cal.moment_nm(75_000) == pytest.approx(0.0, abs=1e-12)
    assert cal.moment_nm(175_000) == pytest.approx(100_000 * cal.slope_nm_per_count)


def test_mass_torque() -> None:
    assert mass_torque_nm(2.0, 0.15) == pytest.approx(2.0 * STANDARD_GRAVITY_M_PER_S2 * 0.15)
    with pytest.raises(InputError, match="mass_kg"):
        mass_torque_nm(-1.0, 0.15)


def _run(slope: float, offset: float, masses: list[float], lever: float, noise: float = 0.0):
    rng = np.random.default_rng(int(slope * 1e9) % 1000)
    torques = np.array([mass_torque_nm(m, lever) for m in masses])
    counts = (torques - offset) / slope + rng.normal(0, noise, len(masses))
    return CalibrationRun(counts=tuple(counts), reference_torque_nm=tuple(torques))


def test_calibration_averages_the_runs_and_reports_the_spread_at_the_ends() -> None:
    masses = [0.0, 1.0, 2.0, 4.0, 6.8]  # up to 10 Nm at 0.15 m
    slopes = [1.10e-5, 1.13e-5, 1.16e-5, 1.19e-5]  # runs differ by up to 8 %
    runs = [_run(s, -0.85, masses, 0.15) for s in slopes]
    result = calibrate(runs)
    assert len(result.fits) == 4
    for fit, s in zip(result.fits, slopes, strict=True):
        assert fit.slope_nm_per_count == pytest.approx(s, rel=1e-9)
        assert fit.rmse_nm < 1e-9
    assert result.calibration.slope_nm_per_count == pytest.approx(np.mean(slopes), rel=1e-9)
    # Each run's line at the highest count: the spread is a few percent, as in the thesis.
    hi = result.range_counts[1]
    values = [f.moment(hi) for f in result.fits]
    assert result.spread_at_ends_nm[1] == pytest.approx(max(values) - min(values), rel=1e-9)
    assert 3.0 < result.spread_at_ends_percent[1] < 12.0
    # Residuals against the averaged line are not zero: the runs disagree.
    assert max(abs(r) for run in result.residuals_nm for r in run) > 0.1


def test_calibration_residuals_reflect_noise() -> None:
    masses = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    result = calibrate([_run(1.12e-5, -0.85, masses, 0.15, noise=500.0)])
    fit = result.fits[0]
    assert 0.001 < fit.rmse_nm < 0.02
    assert fit.r_squared > 0.999
    assert_allclose(np.sum(fit.residuals_nm), 0.0, atol=1e-9)


def test_geometry_converts_between_moment_and_torque() -> None:
    geometry = ArmGeometry(total_length_m=0.30, sensor_distance_m=0.15)
    assert geometry.ratio == 2.0
    assert geometry.torque_from_moment(1.5) == 3.0
    # A run taken with this arm: the load cell saw half the reference torque.
    run = CalibrationRun(counts=(0.0, 1e5), reference_torque_nm=(0.0, 2.0), geometry=geometry)
    cal = calibrate([run]).calibration
    assert cal.moment_nm(1e5) == pytest.approx(1.0)
    assert cal.torque_nm(1e5, geometry) == pytest.approx(2.0)
    assert cal.torque_nm(1e5, ArmGeometry()) == pytest.approx(1.0)


def test_geometry_validation_names_the_field() -> None:
    with pytest.raises(InputError, match="sensor_distance_m must not exceed total_length_m"):
        ArmGeometry(total_length_m=0.1, sensor_distance_m=0.2).validate()


@pytest.mark.parametrize("second", [(5.0, 5.0), (5.0, 45.0)])
def test_a_run_without_spread_is_refused_with_its_index(second: tuple[float, float]) -> None:
    """No spread, or a spread of noise only (tens of counts), cannot give a slope."""
    runs = [
        CalibrationRun(counts=(0.0, 90_000.0), reference_torque_nm=(0.0, 1.0)),
        CalibrationRun(counts=second, reference_torque_nm=(0.0, 1.0)),
    ]
    with pytest.raises(InputError, match=r"Run 2: .*span at least 1000 counts"):
        calibrate(runs)
    assert calibrate(runs[:1]).calibration.slope_nm_per_count == pytest.approx(1 / 90_000)


def test_median3_removes_single_spikes_and_leaves_the_input_alone() -> None:
    x = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    before = x.copy()
    y = median3(x)
    assert_allclose(y, [0, 0, 0, 0, 0, 1, 1, 1])
    assert_allclose(x, before)


def test_spike_filter_passes_steps() -> None:
    f = SpikeFilter()
    out = [f.update(v) for v in [0, 0, 0, 9, 0, 0, 2, 2, 2]]
    assert out[3] == 0.0  # the spike
    assert out[-1] == 2.0  # the step


def test_drift_watch_warns_only_at_rest_beyond_the_limit() -> None:
    watch = DriftWatch(window=10, warn_nm=0.05, steady_band_nm=0.02)
    watch.reset(0.0)
    for i in range(10):
        status = watch.update(float(i), 0.01)
    assert status.at_rest and status.warning is None
    for i in range(10, 21):  # the median-of-3 needs one sample more to follow a step
        status = watch.update(float(i), 0.08)
    assert status.at_rest
    assert status.drift_nm == pytest.approx(0.08)
    assert status.warning is not None and "tare again" in status.warning
    assert status.drift_rate_nm_per_h == pytest.approx(0.08 / 20 * 3600)
    # A loaded element is not "at rest": no drift estimate from it.
    for i in range(21, 31):
        status = watch.update(float(i), 3.0 + 0.001 * i)
    assert not status.at_rest
