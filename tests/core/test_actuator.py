"""Actuator parameters, springs and the two plants."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.actuator import (
    ActuatorParams,
    Plant,
    Spring,
    electrical,
    element_spring,
    linear_plant,
    linear_spring,
    okken2021_polynomial_spring,
    polynomial_spring,
    spline_spring,
)
from magsea.core.presets import get_preset
from magsea.errors import ControlError, DataError


def test_defaults_are_table_iii():
    p = ActuatorParams()
    assert p.torque_constant_nm_per_a == 5.25e-2
    assert p.motor_damping_nms_per_rad == 1.5e-4
    assert p.output_damping_nms_per_rad == 1.5e-4
    assert p.motor_inertia_kg_m2 == 4.45e-7
    assert_allclose(p.gear_ratio, 7.1111e-2, rtol=1e-4)
    assert p.winding_resistance_ohm == 3.44


@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan, "x"])
def test_params_reject_bad_values_naming_the_field(value):
    with pytest.raises(ControlError, match="motor_inertia_kg_m2") as info:
        ActuatorParams(motor_inertia_kg_m2=value)
    assert info.value.field == "motor_inertia_kg_m2"


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("torque_constant_nm_per_a", 2.6e-305),  # once a 500 from the fraction fit
        ("torque_constant_nm_per_a", 1e9),
        ("gear_ratio", 1e-300),
        ("motor_inertia_kg_m2", 1e-200),
        ("hub_inertia_motor_side_kg_m2", 1e300),
        ("motor_damping_nms_per_rad", -1e-9),
        ("output_damping_nms_per_rad", 1e9),
    ],
)
def test_params_outside_their_physical_range_are_refused_with_the_range(name, value):
    with pytest.raises(ControlError, match=name) as info:
        ActuatorParams(**{name: value})
    assert info.value.field == name
    assert ".." in str(info.value)


def test_an_undamped_plant_is_a_plant() -> None:
    """Zero viscous damping is physical (the loop damps it): the LQR is stable, a step settles."""
    from magsea.core.control import Controller
    from magsea.core.plant import Plant
    from magsea.core.simulate import parse_scenario, simulate

    p = ActuatorParams(motor_damping_nms_per_rad=0.0, output_damping_nms_per_rad=0.0)
    res = simulate(Plant.linear(30.0, p), Controller(kind="lqr", stiffness_nm_per_rad=30.0),
                   parse_scenario("step:0:1"), warn=False)  # fmt: skip
    assert res.metrics["settling_time_s"] is not None
    assert abs(res.series["torque_nm"][-1] - 1.0) < 0.02


def test_params_from_dict_rejects_unknown_keys():
    assert ActuatorParams.from_dict({"gear_ratio": 0.1}).gear_ratio == 0.1
    with pytest.raises(ControlError, match="gear"):
        ActuatorParams.from_dict({"gear": 0.1})


def test_linear_plant_matrices_are_eq7():
    p = ActuatorParams()
    g, n, rm, rd, im = 5.25e-2, 16 / 225, 1.5e-4, 1.5e-4, 4.45e-7
    sys = linear_plant(300.0, p)
    assert_allclose(sys.A, [[0, 1], [-(n**2) * 300 / im, -(rm + n**2 * rd) / im]], rtol=1e-14)
    assert_allclose(sys.B, [[0], [g * n * 300 / im]], rtol=1e-14)
    assert_allclose(sys.C, [[1, 0]])
    # DC: a current i holds torque g i / n against a fixed load
    assert_allclose(control.dcgain(sys), g / n, rtol=1e-12)
    with pytest.raises(ControlError, match="stiffness_nm_per_rad"):
        linear_plant(0.0)


def test_polynomial_spring_matches_polyval_inside_and_extends_linearly():
    s = okken2021_polynomial_spring()
    coef = np.array(s.meta["polynomial"])
    d = np.linspace(-0.17, 0.17, 101)
    assert_allclose(s.torque_nm(d), np.polyval(coef, d), rtol=1e-9, atol=1e-10)
    assert_allclose(s.stiffness_nm_per_rad(d), np.polyval(np.polyder(coef), d), rtol=1e-8)
    hi = s.deflection_range_rad[1]
    tau_hi, k_hi = s.torque_nm(hi), s.stiffness_nm_per_rad(hi)
    assert_allclose(s.torque_nm(hi + 0.01), tau_hi + 0.01 * k_hi, rtol=1e-12)
    assert_allclose(s.stiffness_nm_per_rad(hi + 0.05), k_hi, rtol=1e-12)
    # odd torque, even stiffness, SPEC §3 reference values
    assert_allclose(s.torque_nm(-d), -s.torque_nm(d), atol=1e-9)
    assert_allclose(s.torque_nm(math.radians(10)), 11.18, atol=0.01)
    assert_allclose(s.stiffness_nm_per_rad(0.0), 30.96, atol=0.01)


def test_spline_spring_from_measured_points():
    rng = np.random.default_rng(1)
    d = np.linspace(-0.15, 0.15, 41)
    true = 40 * d + 1500 * d**3
    s = spline_spring(d[::-1], true[::-1])  # order does not matter
    x = np.linspace(-0.15, 0.15, 7)
    assert_allclose(s.torque_nm(x), 40 * x + 1500 * x**3, atol=2e-4)
    assert_allclose(s.stiffness_nm_per_rad(x[1:-1]), 40 + 4500 * x[1:-1] ** 2, rtol=2e-2)
    noisy = spline_spring(d, true + rng.normal(0, 0.02, d.size), smooth=True)
    assert noisy.stiffness_range_nm_per_rad()[0] > 0
    assert_allclose(noisy.torque_nm(0.1), 40 * 0.1 + 1500 * 0.1**3, atol=0.05)
    # the inverse used for equilibria
    assert_allclose(s.torque_nm(s.deflection_at_torque(2.5)), 2.5, atol=1e-10)


def test_spline_spring_rejects_bad_data_with_field_names():
    with pytest.raises(DataError, match="at least 4 distinct"):
        spline_spring([0, 0.1, 0.2], [0, 1, 2])
    with pytest.raises(DataError, match="torque_nm"):
        spline_spring([0, 0.1, 0.2, 0.3], [0, 1, 0.5, 2])  # falls: negative stiffness
    with pytest.raises(DataError, match="row 2"):
        spline_spring([0, 0.1, 0.2, 0.3], [0, 1, math.nan, 2])
    with pytest.raises(DataError, match="breakpoints_rad"):
        Spring(np.array([0.0, 0.0]), np.zeros((2, 1)))


def test_spring_round_trips_through_dict():
    s = okken2021_polynomial_spring()
    back = Spring.from_dict(s.to_dict())
    d = np.linspace(-0.2, 0.2, 9)
    assert_allclose(back.torque_nm(d), s.torque_nm(d), rtol=1e-15)


def test_element_spring_matches_the_element_model():
    from magsea.core.element import element_torque

    design = get_preset("okken2021-prototype")
    s = element_spring(design)
    d = np.linspace(-0.17, 0.17, 23)
    tau, k = element_torque(design, d)
    assert_allclose(s.torque_nm(d), tau, atol=1e-5)
    assert_allclose(s.stiffness_nm_per_rad(d), k, rtol=1e-3)
    assert s.source == "element"


def test_nonlinear_plant_with_linear_spring_has_the_linear_dynamics():
    lin = Plant.linear(30.0)
    nl = Plant.nonlinear(linear_spring(30.0))
    n = nl.params.gear_ratio
    # same physical state expressed in each plant's coordinates
    phi, dphi, q, v, acc, u = 0.02, 3.0, 0.001, 0.5, 20.0, 1.3
    tau = 30.0 * (n * phi - q)
    dtau = 30.0 * (n * dphi - v)
    d_nl = nl.derivative([phi, dphi, q], u, v, acc)
    d_lin = lin.derivative([tau, dtau, q], u, v, acc)
    # tau'' = k (n phi'' - q'')
    assert_allclose(d_lin[1], 30.0 * (n * d_nl[1] - acc), rtol=1e-12)
    assert_allclose(nl.measure([phi, dphi, q], v)[:2], (tau, dtau), rtol=1e-12)


def test_nonlinear_plant_linearised_at_rest_is_the_linear_plant_at_k0():
    spring = okken2021_polynomial_spring()
    nl = Plant.nonlinear(spring)
    k0 = spring.stiffness_nm_per_rad(0.0)
    lin = linear_plant(k0)
    n = nl.params.gear_ratio
    eps = 1e-7
    # Jacobian of [tau, dtau] dynamics by finite differences of the non-linear plant
    x0 = nl.equilibrium(0.0)

    def tau_rates(x, u):
        _, dtau, _ = nl.measure(x)
        d = nl.derivative(x, u)
        k = spring.stiffness_nm_per_rad(n * x[0])
        return np.array([dtau, k * n * d[1]])

    base = tau_rates(x0, 0.0)
    # perturb torque (through phi) and torque rate (through dphi)
    jac = np.empty((2, 2))
    jac[:, 0] = (tau_rates(x0 + np.array([eps / (k0 * n), 0, 0]), 0.0) - base) / eps
    jac[:, 1] = (tau_rates(x0 + np.array([0, eps / (k0 * n), 0]), 0.0) - base) / eps
    b = (tau_rates(x0, 1e-6) - base) / 1e-6
    assert_allclose(jac, lin.A, rtol=1e-5, atol=1e-6)
    assert_allclose(b, lin.B.ravel(), rtol=1e-6)


def test_electrical_side():
    out = electrical([2.0, -1.0], [100.0, 0.0])
    assert_allclose(out["winding_loss_w"], [3.44 * 4, 3.44])
    assert_allclose(out["voltage_v"], [3.44 * 2 + 0.0525 * 100, -3.44])


def test_polynomial_spring_validates_range():
    with pytest.raises(DataError, match="deflection_range_rad"):
        polynomial_spring([1.0, 0.0], deflection_range_rad=(0.1, 0.2))
