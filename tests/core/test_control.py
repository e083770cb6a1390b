"""LQR, gain schedules and controller descriptions against SPEC §5."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.actuator import ActuatorParams, linear_plant
from magsea.core.control import (
    Controller,
    ScheduleRangeWarning,
    closed_loop,
    fit_fraction,
    gain_schedule,
    lqr,
    lqr_gains,
    parse_controller,
)
from magsea.errors import ControlError


@pytest.fixture(scope="module")
def schedule():
    return gain_schedule(30.0, 300.0)


def test_lqr_reference_values_spec_5():
    low, high = lqr(30.0), lqr(300.0)
    assert_allclose(low.n1, 8.73682, rtol=1e-6)
    assert_allclose(high.n1, 8.73682, rtol=1e-6)
    assert_allclose(low.n2, 7.3854e-3, rtol=1e-4)
    assert_allclose(high.n2, 3.3238e-3, rtol=1e-4)
    assert_allclose(low.n_ff, 10.0913, rtol=1e-5)
    assert_allclose(
        sorted(low.poles, key=lambda p: p.imag), [-1098.8 - 1154.3j, -1098.8 + 1154.3j], atol=0.1
    )
    assert_allclose(
        sorted(high.poles, key=lambda p: p.imag), [-4352.2 - 2541.0j, -4352.2 + 2541.0j], atol=0.1
    )
    assert low.stable and high.stable


def test_n_ff_gives_zero_steady_state_error():
    for k in (30.0, 120.0, 300.0):
        res = lqr(k, analyse=False)
        sys = closed_loop(k, res.n1, res.n2, res.n_ff)
        assert_allclose(control.dcgain(sys)[0, 0], 1.0, rtol=1e-12)


def test_closed_form_gains_equal_python_control_lqr():
    k = np.array([5.0, 30.0, 77.0, 300.0, 2000.0])
    for q1, q2, r in ((1.0, 5e-8, 1e-2), (3.0, 1e-6, 1e-3), (0.2, 0.0, 1.0)):
        n1, n2 = lqr_gains(k, None, q1, q2, r)
        for kv, a, b in zip(k, n1, n2, strict=True):
            plant = linear_plant(kv)
            gain, *_ = control.lqr(plant.A, plant.B, np.diag([q1, q2]), [[r]])
            assert_allclose([a, b], np.asarray(gain).ravel(), rtol=1e-7)


def test_lqr_analysis_matches_python_control():
    res = lqr(30.0)
    sys = closed_loop(30.0, res.n1, res.n2, res.n_ff)[0, 0]
    assert_allclose(res.bandwidth_hz * 2 * np.pi, control.bandwidth(sys), rtol=1e-9)
    info = control.step_info(sys, SettlingTimeThreshold=0.05)
    assert_allclose(res.step["settling_time_s"], info["SettlingTime"], rtol=0.02)
    assert_allclose(res.step["overshoot_pct"], info["Overshoot"], rtol=0.02)
    # peak current of a 1 Nm step is the feed-forward kick N_FF
    assert_allclose(res.step["peak_current_a"], res.n_ff, rtol=1e-9)
    d = res.to_dict()
    assert set(d) >= {"n1", "n2", "n_ff", "poles", "damping_ratio", "bode", "step"}
    assert len(d["bode"]["frequency_hz"]) == len(d["bode"]["magnitude_db"])
    # stiffer plant, faster loop (Okken (2021), Fig. 18)
    assert lqr(300.0).step["rise_time_s"] < res.step["rise_time_s"] / 2


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"k": 0.0}, "stiffness_nm_per_rad"),
        ({"k": 30.0, "r": 0.0}, "r"),
        ({"k": 30.0, "q2": -1.0}, "q2"),
    ],
)
def test_lqr_rejects_bad_inputs(kwargs, field):
    with pytest.raises(ControlError) as info:
        lqr(**kwargs)
    assert info.value.field == field


def test_schedule_n1_constant_n2_falls_fit_close_to_eq15(schedule):
    assert np.ptp(schedule.n1) / np.mean(schedule.n1) < 1e-6
    assert np.all(np.diff(schedule.n2) < 0)
    fit = schedule.fit
    for got, thesis in ((fit.a, 2.482e-3), (fit.b, 3.533e-1), (fit.c, 2.826e1)):
        assert abs(got / thesis - 1) < 0.03
    assert fit.max_rel_error < 0.02
    assert all(schedule.stable.values())
    assert np.all(schedule.poles.real < 0)


def test_fraction_fit_recovers_known_coefficients():
    k = np.linspace(10, 500, 200)
    fit = fit_fraction(k, (0.003 * k + 0.5) / (k + 40.0))
    assert_allclose([fit.a, fit.b, fit.c], [0.003, 0.5, 40.0], rtol=1e-8)
    assert fit.max_rel_error < 1e-10


def test_schedule_methods_agree_and_hold_outside_grid(schedule):
    k = np.array([30.0, 64.5, 150.0, 299.0])
    exact = schedule.gains(k, "exact")[1]
    assert_allclose(schedule.gains(k, "table")[1], exact, rtol=1e-4)
    assert_allclose(
        schedule.gains(k, "fraction")[1], exact, rtol=schedule.fit.max_rel_error + 1e-12
    )
    with pytest.warns(ScheduleRangeWarning, match="outside"):
        held = schedule.gains(1000.0, "exact")
    assert_allclose(held[1], lqr(300.0, analyse=False).n2, rtol=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        schedule.gains(300.0, "table")  # the edge itself is inside


def test_schedule_rejects_bad_grid():
    with pytest.raises(ControlError, match="k_max_nm_per_rad"):
        gain_schedule(300.0, 30.0)
    with pytest.raises(ControlError, match="points"):
        gain_schedule(30.0, 300.0, points=2)


def test_schedule_with_other_params_is_stable_everywhere():
    p = ActuatorParams(motor_inertia_kg_m2=2e-6, gear_ratio=0.02)
    s = gain_schedule(5.0, 1000.0, points=100, params=p, q1=10.0, r=1e-3)
    assert all(s.stable.values())


def test_controller_parsing_and_validation():
    c = parse_controller("lqr:300")
    assert (c.kind, c.stiffness_nm_per_rad, c.code) == ("lqr", 300.0, "lqr:300")
    assert parse_controller("scheduled:exact").schedule_method == "exact"
    with pytest.raises(ControlError, match="controller"):
        parse_controller("pid")
    with pytest.raises(ControlError, match="sample_rate_hz"):
        Controller(sample_rate_hz=-5)
    with pytest.raises(ControlError, match="current_limit_a"):
        Controller(current_limit_a=0)
