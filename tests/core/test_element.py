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
    n_arms=st.integers(2, 12),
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


def test_too_large_set_back_message_gives_the_largest_set_back_that_fits(proto):
    """The set-back the user changed is named with the value that fits (R1 tan(beta/2) - a)."""
    with pytest.raises(DesignError) as exc:
        proto.replace(face_setback_m=0.003)
    msg = str(exc.value)
    assert "or lower face_setback_m to" in msg and "instead received 0.012" in msg
    largest = float(msg.split("or lower face_setback_m to ")[1].split(" m")[0])
    assert largest == pytest.approx(0.030 * math.tan(math.radians(25.0)) - 0.012, rel=1e-5)
    assert proto.replace(face_setback_m=largest).face_setback_m == largest  # it fits
    with pytest.raises(DesignError):
        proto.replace(face_setback_m=largest * 1.001)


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
    # two box magnets per wedge (Okken (2021) Fig. 5.7, Eq 5.18), 2N wedges: 4N = 12
    assert m.magnet_count == 12
    assert_allclose(m.magnet_volume_m3, 12 * 0.03 * 0.012 * 0.012)
    assert_allclose(m.magnet_mass_kg, 12 * 4.32e-6 * 7500)
    assert_allclose(m.outer_diameter_m, 0.132)
    assert_allclose(m.thickness_m, 0.0395)
    # the printed hubs as the CAD builds them (magsea.core.hub_geometry), by hand, in mm:
    # pockets 0.1 per side, 0.3 running gaps, 1 mm end walls, 8 mm bore + 3 x 1.4 keyway
    # on the motor (inner) hub, 8 mm pilot + 4 x 4.5 mm holes on the output hub
    ro, t, h, beta = 66.0, 13.75 - 0.3, 12.0 + 0.3, proto.beta_rad
    r_arm = math.hypot(60.1, 12.1) + 1.0  # the V magnets' far corner, plus the end wall
    rc, r_oi, r_rim = 28.6, 28.9, r_arm + 0.3
    plate = math.pi * ro**2 * t
    pockets = 6 * 30.2 * 12.1 * 12.1  # no set-back: open through the contact face
    key = 3 * (4 + 1.4) - (1.5 * math.sqrt(16 - 1.5**2) + 16 * math.asin(1.5 / 4))
    inner = plate + h * (math.pi * rc**2 + 3 * beta / 2 * (r_arm**2 - rc**2)) - pockets
    inner -= (math.pi * 16 + key) * (t + h)
    outer = plate + h * (math.pi * (ro**2 - r_rim**2) + 3 * beta / 2 * (r_rim**2 - r_oi**2))
    outer -= pockets + (4 * math.pi * 2.25**2 + math.pi * 16) * t
    hubs = (inner + outer) * 1e-9 * proto.hub_density_kg_per_m3 * proto.hub_fill_fraction
    assert_allclose(m.hub_mass_kg, hubs, rtol=1e-9)
    # 2.6 % less than the envelope less the magnets and the free gaps (the clearances,
    # the shaft interfaces, the pockets' clearance)
    air = 2 * 3 * 0.5 * proto.free_travel_rad * (0.06**2 - 0.03**2) * 0.012
    envelope = math.pi * 0.066**2 * 0.0395 - m.magnet_volume_m3 - air
    ratio = m.hub_mass_kg / (envelope * proto.hub_density_kg_per_m3 * proto.hub_fill_fraction)
    assert 0.96 < ratio < 0.99
    assert_allclose(m.element_mass_kg, m.magnet_mass_kg + hubs + proto.hardware_mass_kg)
    assert_allclose(m.dynamic_range, m.max_stiffness_nm_per_rad / m.base_stiffness_nm_per_rad)
    assert_allclose(m.torque_range_nm, element_torque(proto, proto.free_travel_rad)[0])
    assert_allclose(m.torque_density_nm_per_m3, m.torque_range_nm / m.magnet_volume_m3)


def test_arc_magnets_fill_the_wedge(proto):
    arc = proto.replace(magnet_type="arc")
    m = element_metrics(arc)
    assert_allclose(m.magnet_volume_m3, 6 * 0.5 * arc.beta_rad * (0.06**2 - 0.03**2) * 0.012)
    # slices further out weigh more: the arc's torque exceeds the box model's
    assert m.torque_range_nm > element_metrics(proto).torque_range_nm


# -- face set-back, structural stiffness, grade and temperature, hub inertia -------------
def _slice_torque_by_quad(design, theta):
    """Box slice torque of one pair by adaptive quadrature of the set-back gap."""
    from scipy.integrate import quad

    r1, r2, s = design.inner_radius_m, design.outer_radius_m, design.face_setback_m
    curve = design.effective_force_curve

    def integrand(r):
        gap = 2 * r * math.sin(theta / 2) + 2 * s * math.cos(theta / 2)
        return r * float(curve.force_n(gap))

    return quad(integrand, r1, r2, limit=200, epsabs=1e-12, epsrel=1e-10)[0] / (r2 - r1)


@pytest.mark.parametrize("setback", [0.0005, 0.0019])
def test_setback_torque_matches_quadrature_of_the_offset_gap(proto, setback):
    d = proto.replace(face_setback_m=setback)
    alpha = d.free_travel_rad
    for delta in (0.0, 0.05, alpha * 0.999, alpha):
        expected = d.n_arms * (
            _slice_torque_by_quad(d, alpha - delta) - _slice_torque_by_quad(d, alpha + delta)
        )
        assert_allclose(element_torque(d, delta)[0], expected, rtol=1e-7, atol=1e-9)


def test_setback_stiffness_is_the_derivative_of_torque(proto):
    d = proto.replace(face_setback_m=0.0015)
    x = np.linspace(-d.free_travel_rad * 0.99, d.free_travel_rad * 0.99, 41)
    h = 1e-6
    numeric = (element_torque(d, x + h)[0] - element_torque(d, x - h)[0]) / (2 * h)
    assert_allclose(element_torque(d, x)[1], numeric, rtol=1e-5)
    # near contact (the first-order branch) too
    a = d.free_travel_rad
    near = np.array([a - 1e-9, a - 1e-7])
    numeric = (element_torque(d, near)[0] - element_torque(d, near - 1e-7)[0]) / 1e-7
    assert_allclose(element_torque(d, near - 5e-8)[1], numeric, rtol=1e-4)


def test_setback_lowers_torque_and_sets_the_smallest_gap(proto):
    d = proto.replace(face_setback_m=0.001)
    assert d.min_gap_m == 0.002
    assert element_metrics(d).torque_range_nm < element_metrics(proto).torque_range_nm
    # the thesis method with a set-back agrees with the exact one
    exact = element_curve(d, points=201)
    thesis = element_curve(d, points=201, method="thesis")
    assert_allclose(thesis.torque_nm, exact.torque_nm, rtol=2e-3, atol=2e-3)


def test_arc_setback_turns_the_end_faces(proto):
    arc = proto.replace(magnet_type="arc")
    s = 0.001
    turned = arc.replace(face_setback_m=s)
    # torque at rest equals the unset-back arc at the gap angles widened by 2 asin(s/R1)
    shift = 2 * math.asin(s / arc.inner_radius_m)
    from magsea.core.element import _moments_cached, _pair_torque

    mom = _moments_cached(arc.effective_force_curve, "arc")
    t_open, _ = _pair_torque(mom, "arc", np.array([2 * arc.free_travel_rad + shift]), 0.03, 0.06)
    t_close, _ = _pair_torque(mom, "arc", np.array([shift]), 0.03, 0.06)
    tau, _ = element_torque(turned, turned.free_travel_rad)
    assert_allclose(tau, 3 * (t_close[0] - t_open[0]), rtol=1e-12)


def test_structural_stiffness_acts_in_series(proto):
    ks = 400.0
    d = proto.replace(structural_stiffness_nm_per_rad=ks)
    # at a magnets' deflection dm the element deflects dm + tau/ks
    dm = np.linspace(0.0, proto.free_travel_rad, 9)
    tau_m, k_m = element_torque(proto, dm)
    tau, k = element_torque(d, dm + tau_m / ks)
    assert_allclose(tau, tau_m, rtol=1e-9, atol=1e-12)
    assert_allclose(k, k_m * ks / (k_m + ks), rtol=1e-9)
    assert_allclose(d.deflection_limit_rad, proto.free_travel_rad + tau_m[-1] / ks)
    curve = element_curve(d, points=101)
    assert curve.deflection_rad[-1] == pytest.approx(d.deflection_limit_rad)
    m = element_metrics(d)
    assert m.max_stiffness_nm_per_rad < ks
    assert m.torque_range_nm == pytest.approx(element_metrics(proto).torque_range_nm)
    with pytest.raises(DesignError, match="structural_stiffness_nm_per_rad"):
        proto.replace(structural_stiffness_nm_per_rad=-1.0)


def test_temperature_scales_data_curves_by_br_squared(proto):
    hot = proto.replace(operating_temperature_c=70.0)
    factor = (1 - 0.0012 * 50) ** 2
    assert_allclose(element_torque(hot, 0.1)[0], factor * element_torque(proto, 0.1)[0])
    with pytest.raises(DesignError, match="operating_temperature_c"):
        proto.replace(operating_temperature_c=1000.0)
    with pytest.raises(DesignError, match="magnet_grade"):
        proto.replace(magnet_grade="N99")


def test_width_suggestion_never_repeats_the_current_value(proto):
    limit = proto.inner_radius_m * math.tan(proto.beta_rad / 2)
    # a width 2 ppm over the limit: the suggested R1 must print differently from 0.03
    with pytest.raises(DesignError) as exc:
        proto.replace(magnet_width_m=limit * (1 + 2e-6))
    text = str(exc.value)
    suggested = text.split("raise inner_radius_m to ")[1].split(" m")[0]
    assert float(suggested) > proto.inner_radius_m
    # what a form shows (5 decimals in mm) still validates
    assert proto.replace(magnet_width_m=round(limit * 1e3, 5) / 1e3)
    from magsea.core.element import best_magnet_length, magnet_width_for

    b = best_magnet_length(0.06)
    proto.replace(magnet_width_m=magnet_width_for(0.06, b, proto.beta_rad), inner_radius_m=0.03)
    sb = proto.replace(face_setback_m=0.001)
    sb.replace(magnet_width_m=magnet_width_for(0.06, b, proto.beta_rad, 0.001))
    with pytest.raises(DesignError, match="face_setback_m"):
        sb.replace(magnet_width_m=magnet_width_for(0.06, b, proto.beta_rad) * 0.999)


def test_hub_inertia_from_magnets_and_printed_body(proto):
    from magsea.core.element import hub_inertia
    from magsea.core.layout import element_layout

    j = hub_inertia(proto)
    assert j.motor_side_hub == "inner"
    assert j.motor_side_kg_m2 == j.inner_kg_m2
    # the magnets alone: 6 per hub, point masses at their centres plus their own inertia
    mags = [m for m in element_layout(proto).magnets if m.hub == "inner"]
    mass = 0.03 * 0.012 * 0.012 * proto.magnet_density_kg_per_m3
    own = mass * (0.012**2 + 0.03**2) / 12
    point = sum(mass * float(m.centre_m[0] ** 2 + m.centre_m[1] ** 2) + own for m in mags)
    light = proto.replace(hub_density_kg_per_m3=1e-6)
    assert_allclose(hub_inertia(light).inner_kg_m2, point, rtol=1e-6)
    # reflected through the gear it is several times the rotor's 4.45e-7 kg m^2
    assert (16 / 225) ** 2 * j.motor_side_kg_m2 > 3 * 4.45e-7
    swapped = hub_inertia(proto.replace(motor_side_hub="outer"))
    assert swapped.motor_side_kg_m2 == swapped.outer_kg_m2
    # the shaft interfaces follow the roles (bore and key on the motor side): a small change
    assert swapped.motor_side_kg_m2 != j.output_side_kg_m2
    assert_allclose(swapped.motor_side_kg_m2, j.output_side_kg_m2, rtol=1e-3)
    with pytest.raises(DesignError, match="motor_side_hub"):
        proto.replace(motor_side_hub="left")


def test_hub_inertia_equals_the_closed_form_of_plates_core_rim_arms_and_magnets():
    """Okken (2021) prototype, physics preset (set-back 1.84 mm), by hand.

    Printed (density x fill), the solids of magsea.core.hub_geometry: an end plate out to
    R2 + rim, the inner hub's core r < Rc and arms out to R_arm, or the outer hub's rim
    R_rim .. R2 + rim and arms from R_oi, less the pockets (each magnet plus the
    clearance c, u = R1 - c .. R2 + c along its wedge edge, v = s - c .. s + a + c off it,
    H + c deep) and the shaft interface; magnets: 2N per hub, each b x a x h with its
    face along a wedge edge (u = R1..R2) and its width from s to s + a off the edge, so
    integral (u^2 + v^2) dV = h (a (R2^3 - R1^3)/3 + b ((s + a)^3 - s^3)/3).
    """
    from magsea.core.element import hub_inertia

    d = get_preset("okken2021-prototype-physics")
    r1, r2, h, n, a = 0.03, 0.06, 0.012, 3, 0.012
    s, b, ro = d.face_setback_m, r2 - r1, r2 + d.rim_width_m
    c, g, w = 1e-4, 3e-4, 1e-3
    rho = d.hub_density_kg_per_m3 * d.hub_fill_fraction
    tp, tl = d.axial_margin_m / 2 - g, h + g
    r_arm = math.hypot(r2 + c, s + a + c) + w
    rc, r_oi, r_rim = r1 - c - w - g, r1 - c - w, r_arm + g
    plate = 0.5 * math.pi * tp * ro**4
    core = 0.5 * math.pi * tl * rc**4 + tl * n * d.beta_rad / 4 * (r_arm**4 - rc**4)
    rim = 0.5 * math.pi * tl * (ro**4 - r_rim**4) + tl * n * d.beta_rad / 4 * (r_rim**4 - r_oi**4)
    u1, u2, v1, v2 = r1 - c, r2 + c, s - c, s + a + c
    pocket = (h + c) * ((u2**3 - u1**3) / 3 * (v2 - v1) + (v2**3 - v1**3) / 3 * (u2 - u1))
    bore = 0.5 * math.pi * 0.004**4 * (tp + tl)  # the keyway: 2.5e-12 m^5 more, left out
    flange = (
        4 * math.pi * 0.00225**2 * (0.00225**2 / 2 + 0.012**2) + 0.5 * math.pi * 0.004**4
    ) * tp
    magnets = 2 * n * h * (a * (r2**3 - r1**3) / 3 + b * ((s + a) ** 3 - s**3) / 3)
    j = hub_inertia(d)
    inner = d.magnet_density_kg_per_m3 * magnets + rho * (plate + core - 2 * n * pocket - bore)
    outer = d.magnet_density_kg_per_m3 * magnets + rho * (plate + rim - 2 * n * pocket - flange)
    assert_allclose(j.inner_kg_m2, inner, rtol=3e-6)  # the keyway is 1.9e-6 of it
    assert_allclose(j.outer_kg_m2, outer, rtol=1e-9)
    # the magnets are two thirds of it; reflected through 16/225 about 7x the rotor's
    assert 0.6 < (d.magnet_density_kg_per_m3 * magnets) / j.inner_kg_m2 < 0.7
    assert 7.0 < (16 / 225) ** 2 * j.inner_kg_m2 / 4.45e-7 < 7.6


def test_one_arm_is_refused_naming_the_range():
    # One arm has no opposite arm to balance its magnet forces (issue 12, "N = 1 accepted").
    with pytest.raises(DesignError, match=r"n_arms must lie in \[2, 64\].*instead received 1"):
        get_preset("okken2021-prototype").replace(n_arms=1)
    assert get_preset("okken2021-prototype").replace(n_arms=2).n_arms == 2


def test_bill_of_materials_agrees_with_the_metrics_and_the_inertia(proto):
    from magsea.core.element import bill_of_materials, hub_inertia

    for design in (proto, proto.replace(magnet_type="arc", face_setback_m=0.001)):
        bom = bill_of_materials(design)
        m = element_metrics(design)
        assert bom["magnet_count"] == m.magnet_count
        assert_allclose(bom["magnet_mass_each_kg"] * bom["magnet_count"], m.magnet_mass_kg)
        assert_allclose(bom["element_mass_kg"], m.element_mass_kg)
        assert_allclose(bom["hub_mass_kg"], m.hub_mass_kg)
        assert bom["hub_inertia"] == hub_inertia(design).to_dict()
    assert bill_of_materials(proto)["magnet_size_m"] == [0.012, 0.03, 0.012]
