"""Step metrics and the swept-sine estimator against analytic responses."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.actuator import Plant
from magsea.core.control import lqr_gains, parse_controller
from magsea.core.response import (
    bandwidth,
    estimate_sweep_response,
    step_metrics,
    sweep_frequency,
    sweep_phase,
)
from magsea.core.simulate import linear_closed_loop, parse_scenario, simulate
from magsea.errors import InputError


def test_step_metrics_of_a_second_order_response():
    wn, zeta = 2000.0, 0.5
    sys = control.tf([wn**2], [1, 2 * zeta * wn, wn**2])
    t = np.linspace(0, 0.02, 20001)
    y = np.asarray(control.step_response(sys, t).outputs).ravel()
    # shifted step 4 -> 6 Nm
    m = step_metrics(t, 4 + 2 * y, 4.0, 6.0)
    assert_allclose(
        m.overshoot_pct, 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rtol=1e-3
    )
    info = control.step_info(sys, t, SettlingTimeThreshold=0.05)
    assert_allclose(m.settling_time_s, info["SettlingTime"], rtol=1e-3)
    assert_allclose(m.rise_time_s, info["RiseTime"], rtol=1e-3)
    # a downward step has the same shape metrics
    down = step_metrics(t, 6 - 2 * y, 6.0, 4.0)
    assert_allclose(down.overshoot_pct, m.overshoot_pct, rtol=1e-9)
    assert_allclose(down.settling_time_s, m.settling_time_s, rtol=1e-9)
    # not settled within the record: None, not NaN
    assert step_metrics(t[:300], 4 + 2 * y[:300], 4.0, 6.0).to_dict()["settling_time_s"] is None


def test_sweep_phase_is_the_integral_of_the_frequency():
    t = np.linspace(0, 5, 50001)
    for kind in ("log", "linear"):
        ph = sweep_phase(t, 2.0, 500.0, 5.0, kind)
        f = sweep_frequency(t, 2.0, 500.0, 5.0, kind)
        assert_allclose(np.gradient(ph, t)[1:-1], 2 * np.pi * f[1:-1], rtol=1e-4)
    with pytest.raises(InputError, match="f1_hz"):
        sweep_phase(t, 10.0, 5.0, 1.0)


def test_estimator_on_a_known_filter_with_offset_and_harmonic():
    fs, dur = 20_000.0, 20.0
    t = np.arange(0, dur, 1 / fs)
    ph = sweep_phase(t, 1.0, 1000.0, dur)
    f = sweep_frequency(t, 1.0, 1000.0, dur)
    h = 1 / (1 + 1j * f / 150.0)  # quasi-stationary first-order low-pass
    y = np.abs(h) * np.sin(ph + np.angle(h)) + 0.05 * np.sin(2 * ph) + 3.0
    fr = estimate_sweep_response(t, np.sin(ph), y - 3.0, f0_hz=1, f1_hz=1000, duration_s=dur)
    expected = 1 / (1 + 1j * fr.frequency_hz / 150.0)
    assert_allclose(fr.magnitude_db, 20 * np.log10(np.abs(expected)), atol=0.05)
    assert_allclose(fr.phase_deg, np.degrees(np.angle(expected)), atol=0.5)
    assert_allclose(fr.bandwidth_hz, 150.0 * math.sqrt(10**0.3 - 1), rtol=5e-3)


def test_bandwidth_none_when_the_gain_never_drops():
    f = np.logspace(0, 2, 50)
    assert bandwidth(f, np.zeros(50), np.zeros(50)) == (None, None)


@pytest.mark.parametrize(
    ("k", "code"),
    [(30.0, "lqr:30"), (300.0, "lqr:300"), (300.0, "scheduled"), (30.0, "lqr:300")],
)
def test_estimated_bandwidth_matches_python_control_on_linear_plants(k, code):
    plant = Plant.linear(k)
    ctrl = parse_controller(code)
    res = simulate(plant, ctrl, parse_scenario("tracking:0", duration_s=10.0))
    sys = linear_closed_loop(plant, ctrl)[0, 0]
    bw = control.bandwidth(sys) / (2 * np.pi)
    fr = control.frequency_response(sys, [2 * np.pi * bw])
    phase = math.degrees(float(np.asarray(fr.phase).ravel()[0]))
    assert_allclose(res.metrics["bandwidth_hz"], bw, rtol=0.02)
    assert_allclose(res.metrics["phase_at_bandwidth_deg"], phase, rtol=0.02)
    # and the whole curve
    est = res.frequency_response
    ana = control.frequency_response(sys, 2 * np.pi * est.frequency_hz)
    assert_allclose(est.magnitude_db, 20 * np.log10(np.asarray(ana.magnitude).ravel()), atol=0.1)


def test_estimated_output_impedance_matches_the_linear_loop():
    k = 30.0
    plant = Plant.linear(k)
    res = simulate(
        plant, parse_controller("lqr:30"), parse_scenario("transparency:0", duration_s=10.0)
    )
    p = plant.params
    g, n, rm, rd, im = 5.25e-2, p.gear_ratio, 1.5e-4, 1.5e-4, 4.45e-7
    n1, n2 = (float(v) for v in lqr_gains(k))
    alpha = n * n * k / im + g * n * k / im * n1
    beta = (rm + n * n * rd) / im + g * n * k / im * n2
    s = 2j * np.pi * res.frequency_response.frequency_hz
    z = -(rm * k / im * s + k * s * s) / (s * s + beta * s + alpha)  # residual torque / load angle
    assert_allclose(res.frequency_response.magnitude_db, 20 * np.log10(np.abs(z)), atol=0.1)
    assert_allclose(
        res.metrics["impedance_10hz_db"],
        20 * np.log10(np.abs(np.interp(10.0, res.frequency_response.frequency_hz, np.abs(z)))),
        atol=0.1,
    )
    # at high frequency the motor cannot follow: the impedance tends to the spring stiffness
    assert res.metrics["max_impedance_db"] < 20 * math.log10(k) + 3.0
