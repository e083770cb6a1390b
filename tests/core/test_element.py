"""The element model: thesis reproduction, physics consistency, geometry validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import quad

from magsea.core.element import (
    ElementDesign,
    best_magnet_length,
    element_curve,
    element_metrics,
    element_torque,
    free_travel_for_wedge,
    inner_radius_for_full_coverage,
    magnet_width_for,
    wedge_angle_rad,
)
from magsea.core.fitting import fit_polynomial
from magsea.core.presets import get_preset
from magsea.errors import DesignError, InputError, NotFoundError

# SPEC §3: odd coefficients of the thesis' degree-11 fit (thesis sign convention)
THESIS_ODD = {11: -7.77772615e9, 9: 5.20096632e8, 7: -1.29786991e7,
              5: 1.32015020e5, 3: -1.06866936e3, 1: -3.09627710e1}  # fmt: skip


@pytest.fixture(scope="module")
def proto() -> ElementDesign:
    return get_preset("okken2021-prototype")


def test_thesis_polynomial_reproduced_to_six_digits(proto):
    curve = element_curve(proto, points=1001, method="thesis")
    fit = fit_polynomial(curve.deflection_rad, curve.torque_nm, degree=11, odd=False)
    for power, published in THESIS_ODD.items():
        ours = fit.coefficients[11 - power]
        # this project's sign convention is opposite to the thesis'
        assert_allclose(-ours, published, rtol=5e-7, err_msg=f"degree {power}")


def test_reference_values_of_spec(proto):
    curve = element_curve(proto, points=1001, method="thesis")
    assert_allclose(curve.torque_nm[-1], 11.37, atol=0.01)
    fit = fit_polynomial(curve.deflection_rad, curve.torque_nm, degree=11, odd=False)
    assert_allclose(fit.torque(curve.deflection_rad[-1]), 11.18, atol=0.01)
    _, k0 = element_torque(proto, 0.0)
    assert_allclose(k0, 31.7, atol=0.05)
    c = element_curve(proto, points=1001)
    k = c.stiffness_nm_per_rad[500:]
    assert np.all(np.diff(k) > 0)  # progressive: stiffness rises towards contact
    assert 300 < k[-1] < 400  # about 300 Nm/rad near contact (the 30-300 design range)


def _reference_pair_torque(design: ElementDesign, theta: float) -> float:
    """Converged adaptive quadrature of the slice integral (SPEC §3)."""
    r1, r2 = design.inner_radius_m, design.outer_radius_m
    f = design.force_curve.force_n
    breaks = design.force_curve.gaps_m / max(2 * math.sin(theta / 2), 1e-300)
    pts = [b for b in breaks if r1 < b < r2]
    if design.magnet_type == "box":
        val, _ = quad(lambda r: r * f(2 * r * math.sin(theta / 2)), r1, r2,
                      points=pts or None, epsabs=0, epsrel=1e-13, limit=400)  # fmt: skip
        return val / (r2 - r1)
    val, _ = quad(lambda r: r * r * f(2 * r * math.sin(theta / 2)), r1, r2,
                  points=pts or None, epsabs=0, epsrel=1e-13, limit=400)  # fmt: skip
    return 2 * val / (r2**2 - r1**2)


@pytest.mark.parametrize("magnet_type", ["box", "arc"])
def test_default_method_agrees_with_converged_quadrature(proto, magnet_type):
    design = proto.replace(magnet_type=magnet_type)
    deltas = np.linspace(-0.99, 0.99, 9) * design.free_travel_rad
    tau, _ = element_torque(design, deltas)
    a = design.free_travel_rad
    ref = [design.n_arms * (_reference_pair_torque(design, a - d)
                            - _reference_pair_torque(design, a + d)) for d in deltas]  # fmt: skip
    assert_allclose(tau, ref, rtol=1e-4, atol=1e-9)
    assert_allclose(tau, ref, rtol=1e-9, atol=1e-9)  # in fact exact to rounding


def test_thesis_and_default_methods_agree_closely(proto):
    fast = element_curve(proto, points=1001)
    slow = element_curve(proto, points=1001, method="thesis")
    assert_allclose(slow.torque_nm, fast.torque_nm, atol=0.02)


@pytest.mark.parametrize("magnet_type", ["box", "arc"])
def test_stiffness_is_the_derivative_of_torque(proto, magnet_type):
    design = proto.replace(magnet_type=magnet_type, parallel_stiffness_nm_per_rad=5.0)
    c = element_curve(design, points=20001)
    numeric = np.gradient(c.torque_nm, c.deflection_rad)
    inner = slice(5, -5)
    assert_allclose(c.stiffness_nm_per_rad[inner], numeric[inner], rtol=2e-4)


designs = st.builds(
    dict,
    magnet_type=st.sampled_from(["box", "arc"]),
    n_arms=st.integers(1, 12),
    alpha_frac=st.floats(0.05, 0.95),
    r1=st.floats(0.01, 0.1),
    length=st.floats(0.005, 0.1),
    width_frac=st.floats(0.1, 1.0),
    scale=st.floats(0.1, 3.0),
)


def _design(proto: ElementDesign, p: dict) -> ElementDesign:
    alpha = p["alpha_frac"] * math.pi / p["n_arms"]
    beta = math.pi / p["n_arms"] - alpha
    width = p["width_frac"] * p["r1"] * math.tan(beta / 2)
    return proto.replace(
        magnet_type=p["magnet_type"], n_arms=p["n_arms"], free_travel_rad=alpha,
        inner_radius_m=p["r1"], outer_radius_m=p["r1"] + p["length"], magnet_width_m=width,
        thickness_scale=p["scale"],
    )  # fmt: skip


@given(p=designs, frac=st.floats(0.0, 1.0))
def test_torque_is_odd_and_stiffness_even_and_positive(p, frac):
    proto = get_preset("okken2021-prototype")
    design = _design(proto, p)
    delta = frac * design.free_travel_rad
    tau_p, k_p = element_torque(design, delta)
    tau_m, k_m = element_torque(design, -delta)
    assert_allclose(tau_m, -tau_p, rtol=1e-12, atol=1e-12)
    assert_allclose(k_m, k_p, rtol=1e-12)
    assert k_p >= 0
    assert tau_p >= 0
    closing_gap = 2 * design.inner_radius_m * math.sin((design.free_travel_rad - delta) / 2)
    if design.force_curve.force_n(closing_gap) > 0:  # magnets within reach of each other
        assert k_p > 0
        if frac > 1e-6:
            assert tau_p > 0


@given(p=designs, factor=st.floats(0.2, 5.0))
def test_torque_scales_linearly_with_thickness_and_force_scale(p, factor):
    proto = get_preset("okken2021-prototype")
    design = _design(proto, p)
    delta = np.linspace(-1, 1, 7) * design.free_travel_rad * 0.9
    tau, k = element_torque(design, delta)
    thick = design.replace(thickness_scale=design.thickness_scale * factor)
    tau2, k2 = element_torque(thick, delta)
    assert_allclose(tau2, factor * tau, rtol=1e-10, atol=1e-12)
    assert_allclose(k2, factor * k, rtol=1e-10)
    curve = design.force_curve
    scaled = design.replace(force_curve=curve.with_scale(curve.scale * factor))
    tau3, _ = element_torque(scaled, delta)
    assert_allclose(tau3, factor * tau, rtol=1e-10, atol=1e-12)


@given(n=st.integers(1, 40), frac=st.floats(0.01, 0.99))
def test_eq1_round_trip(n, frac):
    alpha = frac * math.pi / n
    beta = wedge_angle_rad(n, alpha)
    assert beta > 0
    assert_allclose(free_travel_for_wedge(n, beta), alpha, rtol=1e-12)


@given(r2=st.floats(0.01, 1.0), beta=st.floats(0.01, 3.0))
def test_eq2_round_trip(r2, beta):
    b = best_magnet_length(r2)
    a = magnet_width_for(r2, b, beta)
    assert_allclose(inner_radius_for_full_coverage(a, beta), r2 - b, rtol=1e-12)
    # b = R2/2 maximises the area tan(beta/2) (b R2 - b^2)
    area = lambda bb: math.tan(beta / 2) * (bb * r2 - bb * bb)  # noqa: E731
    assert area(b) >= max(area(0.9 * b), area(1.1 * b))


def test_prototype_geometry(proto):
    assert_allclose(math.degrees(proto.beta_rad), 50.0)
    assert proto.magnet_length_m == pytest.approx(0.03)
    assert proto.magnet_width_m <= proto.inner_radius_m * math.tan(proto.beta_rad / 2)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"outer_radius_m": -1.0}, "outer_radius_m"),
        ({"outer_radius_m": 0.02}, "outer_radius_m"),
        ({"free_travel_rad": math.pi / 3}, "free_travel_rad"),
        ({"free_travel_rad": 0.0}, "free_travel_rad"),
        ({"free_travel_rad": float("nan")}, "free_travel_rad"),
        ({"n_arms": 0}, "n_arms"),
        ({"n_arms": 2.5}, "n_arms"),
        ({"magnet_type": "disc"}, "magnet_type"),
        ({"magnet_width_m": 0.02}, "magnet_width_m"),
        ({"inner_radius_m": 0.0}, "inner_radius_m"),
        ({"thickness_scale": -1.0}, "thickness_scale"),
        ({"parallel_stiffness_nm_per_rad": -3.0}, "parallel_stiffness_nm_per_rad"),
    ],
)
def test_invalid_designs_raise_naming_field_and_range(proto, changes, field):
    with pytest.raises(DesignError) as exc:
        proto.replace(**changes)
    assert exc.value.field == field
    msg = str(exc.value)
    assert msg.startswith(f"Input {field} must")
    assert "instead received" in msg


def test_free_travel_message_gives_the_range(proto):
    with pytest.raises(DesignError, match=r"\(0, 1\.0472\) rad"):
        proto.replace(free_travel_rad=1.2)


def test_wedge_fit_message_suggests_the_inner_radius(proto):
    with pytest.raises(DesignError, match="Eq 2"):
        proto.replace(free_travel_rad=math.radians(45))


def test_deflection_beyond_contact_is_refused(proto):
    with pytest.raises(InputError) as exc:
        element_torque(proto, 0.2)
    assert exc.value.field == "deflection_rad"


def test_design_round_trips_through_dict(proto):
    assert ElementDesign.from_dict(proto.to_dict()) == proto
    with pytest.raises(DesignError):
        ElementDesign.from_dict(proto.to_dict() | {"magnet_length_m": 0.01})


def test_unknown_preset():
    with pytest.raises(NotFoundError) as exc:
        get_preset("nope")
    assert exc.value.field == "preset"


def test_metrics_of_the_prototype(proto):
    m = element_metrics(proto)
    assert m.magnet_count == 6
    assert_allclose(m.magnet_volume_m3, 6 * 0.03 * 0.012 * 0.012)
    assert_allclose(m.magnet_mass_kg, 6 * 4.32e-6 * 7500)
    assert_allclose(m.outer_diameter_m, 0.132)
    assert_allclose(m.thickness_m, 0.0395)
    assert_allclose(m.element_mass_kg, 0.565)
    assert_allclose(m.dynamic_range, m.max_stiffness_nm_per_rad / m.base_stiffness_nm_per_rad)
    assert_allclose(m.torque_range_nm, element_torque(proto, proto.free_travel_rad)[0])
    assert_allclose(m.torque_density_nm_per_m3, m.torque_range_nm / m.magnet_volume_m3)


def test_arc_magnets_fill_the_wedge(proto):
    arc = proto.replace(magnet_type="arc")
    m = element_metrics(arc)
    assert_allclose(m.magnet_volume_m3, 6 * 0.5 * arc.beta_rad * (0.06**2 - 0.03**2) * 0.012)
    # slices further out weigh more: the arc's torque exceeds the box model's
    assert m.torque_range_nm > element_metrics(proto).torque_range_nm
