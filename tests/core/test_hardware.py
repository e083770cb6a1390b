"""The hardware assumptions: limits, the stop, the discrete LQR with delay, thermal model."""

from __future__ import annotations

import math
import re

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.assumptions import DESIGN_PRESETS, assumption_set
from magsea.core.control import Controller, discrete_lqr, parse_controller
from magsea.core.drivetrain import (
    Drivetrain,
    MechanicalStop,
    restitution_damping_ratio,
    restitution_of_damping_ratio,
    winding_temperature_rise,
)
from magsea.core.paper import prototype_spring
from magsea.core.plant import ActuatorParams, Plant
from magsea.core.simulate import Scenario, parse_scenario, simulate
from magsea.errors import ControlError

HW = assumption_set("hardware")


@pytest.fixture(scope="module")
def spring():
    return prototype_spring()


def test_each_set_of_assumptions_names_its_design_and_spring():
    """hardware models the physics preset (the default design), thesis the thesis fit:
    the spring, the stop and the names in the results follow."""
    from magsea.core.element import element_torque
    from magsea.core.presets import DEFAULT_PRESET, get_preset

    assert DESIGN_PRESETS == {"thesis": "okken2021-prototype", "hardware": DEFAULT_PRESET}
    thesis = assumption_set("thesis")
    assert (HW.design_name, thesis.design_name) == (DEFAULT_PRESET, "okken2021-prototype")
    assert HW.to_dict()["design"] == DEFAULT_PRESET
    physics = get_preset(DEFAULT_PRESET)
    assert HW.stop is not None and HW.stop.travel_rad == physics.free_travel_rad
    deflection = np.radians([-8.0, -2.0, 0.0, 3.0, 9.5])
    for aset, preset in ((HW, DEFAULT_PRESET), (thesis, "okken2021-prototype")):
        model = [float(element_torque(get_preset(preset), d)[0]) for d in deflection]
        assert_allclose(aset.spring().torque_nm(deflection), model, rtol=1e-6, atol=1e-9)
        assert_allclose(
            prototype_spring(aset.name).torque_nm(deflection), model, rtol=1e-6, atol=1e-9
        )
    assert prototype_spring() is prototype_spring("hardware")  # built once
    # a design given explicitly is "custom" and its own spring
    custom = assumption_set("hardware", design=physics.replace(face_setback_m=0.0))
    assert custom.design_name == "custom"
    assert custom.spring().torque_nm(0.1) > 1.1 * HW.spring().torque_nm(0.1)


def test_hardware_set_takes_the_hub_inertia_of_the_design():
    from magsea.core.element import hub_inertia
    from magsea.core.presets import DEFAULT_PRESET, get_preset

    hub = hub_inertia(get_preset(DEFAULT_PRESET))
    p = HW.params
    n = p.gear_ratio
    assert p.hub_inertia_motor_side_kg_m2 == hub.motor_side_kg_m2
    assert p.hub_inertia_output_side_kg_m2 == hub.output_side_kg_m2
    assert_allclose(p.motor_side_inertia_kg_m2, 4.45e-7 + n * n * hub.motor_side_kg_m2)
    # Table III leaves it out: several times the rotor's inertia once reflected
    assert n * n * hub.motor_side_kg_m2 > 3 * p.motor_inertia_kg_m2
    assert assumption_set("thesis").params == ActuatorParams()


def test_delay_augmented_dlqr_matches_python_controls_discrete_closed_loop():
    """The simulated discrete loop (linear plant, no limits) against an independent
    closed loop built with python-control (c2d, dlqr, delay states), sample by sample."""
    k, rate, delay = 300.0, 5000.0, 1
    p = HW.params
    design = discrete_lqr(k, p, sample_rate_hz=rate, delay_samples=delay)
    # independent: python-control's ZOH plant, its dlqr on the augmented system
    sysd = control.c2d(
        control.ss(
            [[0, 1], [-p.gear_ratio**2 * k / p.motor_side_inertia_kg_m2,
                      -(p.motor_damping_nms_per_rad + p.gear_ratio**2
                        * p.output_damping_nms_per_rad) / p.motor_side_inertia_kg_m2]],
            [[0], [p.torque_constant_nm_per_a * p.gear_ratio * k / p.motor_side_inertia_kg_m2]],
            [[1, 0]], [[0]],
        ),
        1 / rate, "zoh",
    )  # fmt: skip
    a = np.block([[sysd.A, sysd.B], [np.zeros((1, 3))]])
    b = np.array([[0.0], [0.0], [1.0]])
    kz, _, _ = control.dlqr(a, b, np.diag([1.0, 5e-8, 0.0]), [[1e-2]])
    assert_allclose([design.n1, design.n2, design.m[0]], np.ravel(kz), rtol=1e-6)
    nff = kz[0, 0] + p.gear_ratio / p.torque_constant_nm_per_a * (1 + kz[0, 2])
    cl = control.ss(a - b @ kz, b * nff, [[1, 0, 0]], [[0]], 1 / rate)
    steps = 60
    resp = control.forced_response(cl, np.arange(steps) / rate, np.ones(steps))
    # the simulator: plant Plant.linear(300) with the same controller, 0 -> 1 Nm
    plant = Plant.linear(k, p)
    ctrl = Controller(kind="lqr", stiffness_nm_per_rad=k, sample_rate_hz=rate,
                      discretisation="dlqr", delay_samples=delay)  # fmt: skip
    res = simulate(plant, ctrl, Scenario("step", 0.0, 1.0, duration_s=(steps - 1) / rate))
    t = res.series["time_s"]
    at_samples = np.searchsorted(t, np.arange(steps) / rate - 1e-12)
    assert_allclose(res.series["torque_nm"][at_samples], np.ravel(resp.outputs), atol=2e-6)
    assert res.assumptions == "thesis" and res.metrics["discrete_loop"]["stable"]


def test_emulated_continuous_gains_with_delay_are_flagged_unstable_at_5khz():
    """Okken (2021)'s continuous gains sampled with one sample of delay: unstable at
    k = 300 on Table III's inertia (the issue's claim), and reported so."""
    plant = Plant.linear(300.0)
    emu = Controller(kind="lqr", stiffness_nm_per_rad=300.0, sample_rate_hz=5000.0,
                     delay_samples=1)  # fmt: skip
    res = simulate(plant, emu, parse_scenario("step:4.5:5.5", duration_s=0.01), warn=False)
    assert not res.metrics["discrete_loop"]["stable"]
    assert any("unstable" in w for w in res.warnings)
    good = Controller(kind="lqr", stiffness_nm_per_rad=300.0, sample_rate_hz=5000.0,
                      delay_samples=1, discretisation="dlqr")  # fmt: skip
    res = simulate(plant, good, parse_scenario("step:4.5:5.5", duration_s=0.01), warn=False)
    assert res.metrics["discrete_loop"]["stable"]
    assert res.metrics["settling_time_s"] is not None and res.metrics["settling_time_s"] < 2e-3


@pytest.mark.parametrize("dt_s", [2e-6, 1e-5, 5e-5, 2e-4])
def test_contact_events_are_found_at_every_step_size(spring, dt_s):
    """lqr:300, 0 -> 10 Nm hits the stop: one contact, at any integrator step (up to
    the largest at which Runge-Kutta keeps the continuous loop itself stable)."""
    plant = HW.plant("nonlinear", spring)
    ctrl = Controller(kind="lqr", stiffness_nm_per_rad=300.0)  # continuous: dt is free
    res = simulate(plant, ctrl, parse_scenario("step:0:10", duration_s=0.02), dt_s=dt_s,
                   warn=False)  # fmt: skip
    m = res.metrics
    assert m["contact_events"] >= 1
    assert m["peak_impact_torque_nm"] > 1.0
    # deflection stays within the stop plus the arms' compliance under the peak torque
    travel = plant.stop.travel_rad
    squeeze = m["peak_impact_torque_nm"] / plant.stop.contact_stiffness_nm_per_rad
    assert m["max_abs_deflection_rad"] <= travel + 1.05 * squeeze + 1e-9
    assert any("mechanical stop" in w for w in res.warnings)


def test_contact_time_and_impact_converge_with_step_size(spring):
    plant = HW.plant("nonlinear", spring)
    ctrl = Controller(kind="lqr", stiffness_nm_per_rad=300.0)
    sc = parse_scenario("step:0:10", duration_s=0.02)
    fine = simulate(plant, ctrl, sc, dt_s=2e-6, warn=False).metrics
    coarse = simulate(plant, ctrl, sc, dt_s=5e-4, warn=False).metrics
    assert_allclose(coarse["contact_time_s"], fine["contact_time_s"], rtol=0.05)
    assert_allclose(coarse["peak_impact_torque_nm"], fine["peak_impact_torque_nm"], rtol=0.1)


def test_contact_model_creates_no_energy():
    """An inertia thrown at the stop with no motor torque (gains zero): the rebound
    energy is at most the impact energy, and about e^2 of it."""
    from scipy.integrate import solve_ivp

    stop = MechanicalStop(0.1, contact_stiffness_nm_per_rad=5000.0, restitution=0.5)
    j = 7e-4
    c = stop.damping_nms_per_rad(j)

    def rhs(_t, y):
        x = y[0] - stop.travel_rad
        f = max(stop.contact_stiffness_nm_per_rad * x + c * y[1], 0.0) if x > 0 else 0.0
        return [y[1], -f / j]

    v0 = 2.0
    sol = solve_ivp(rhs, (0, 0.05), [0.09, v0], max_step=1e-6, rtol=1e-10, atol=1e-12)
    v_end = sol.y[1, -1]
    assert v_end < 0  # bounced
    ratio = (v_end / v0) ** 2
    assert ratio <= 1.0
    assert_allclose(abs(v_end) / v0, 0.5, rtol=1e-4)  # the restitution asked for


@pytest.mark.parametrize("restitution", [0.05, 0.2, 0.5, 0.8, 0.95, 1.0])
def test_one_sided_contact_rebounds_with_the_restitution_asked_for(restitution):
    """The damping ratio of the stop against an independent one-sided contact (the arms
    part where the force reaches zero, an integrator event), and its closed form."""
    from scipy.integrate import solve_ivp

    zeta = restitution_damping_ratio(restitution)

    def rhs(_t, y):  # unit stiffness and inertia, contact from x = 0 at speed 1
        return [y[1], -max(y[0] + 2.0 * zeta * y[1], 0.0)]

    def parted(_t, y):
        return y[0] + 2.0 * zeta * y[1]

    parted.terminal, parted.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 100.0), [0.0, 1.0], events=parted, method="DOP853",
                    rtol=1e-12, atol=1e-14)  # fmt: skip
    v_out = sol.y_events[0][0][1] if sol.t_events[0].size else sol.y[1, -1]
    assert_allclose(-v_out, restitution, rtol=1e-6)
    assert_allclose(restitution_of_damping_ratio(zeta), restitution, rtol=1e-10)
    if restitution < 1.0:  # the linear oscillator's half period would rebound faster
        assert math.exp(-zeta * math.pi / math.sqrt(1 - min(zeta, 0.99) ** 2)) < restitution


@pytest.mark.parametrize("dt_s", [1e-6, 1e-4, 5e-4])
def test_the_loop_rebounds_from_the_stop_with_its_restitution(dt_s):
    """Drop test of the loop itself: the hub thrown at the stop with no current and
    no damping leaves it at e times its impact speed, at any step size."""
    import dataclasses

    from magsea.core.simulate.hardware_kernel import HARDWARE_SERIES, run_hardware_kernel
    from magsea.core.simulate.kernel import StepRecord
    from magsea.core.simulate.setup import (
        discrete_record,
        hardware_record,
        plant_record,
        scenario_record,
        spring_record,
    )

    p = dataclasses.replace(HW.params, motor_damping_nms_per_rad=0.0,
                            output_damping_nms_per_rad=0.0)  # fmt: skip
    n, travel, v0, duration = p.gear_ratio, 0.1, 2.0, 0.01
    for e in (1e-3, 0.1, 0.5, 0.9):
        stop = MechanicalStop(travel, restitution=e)
        plant = dataclasses.replace(Plant.linear(1e-6, p), stop=stop)
        ctrl = Controller(kind="lqr", stiffness_nm_per_rad=30.0, current_limit_a=1e-300)
        dc = discrete_record(plant, ctrl)
        dc = dc._replace(tab_g=np.zeros_like(dc.tab_g))  # no current at all
        rec, counters = run_hardware_kernel(
            plant_record(plant), spring_record(plant.spring), hardware_record(plant, ctrl), dc,
            scenario_record(Scenario("step", 0.0, 1e-9, duration_s=duration)),
            StepRecord(dt_s, round(duration / dt_s), 0, 1),
            np.array([(travel - 5e-4 * v0) / n, v0 / n, 0.0, 0.0]), 0.0,
        )  # fmt: skip
        speed = n * rec[HARDWARE_SERIES.index("motor_speed_rad_per_s")]
        assert counters[5] == 1  # one contact
        assert_allclose(-speed[-1] / v0, e, rtol=2e-3)
        assert np.all(np.abs(speed) <= v0 * (1 + 1e-9))  # no energy created


def test_simulated_contacts_create_no_energy():
    """The loop's own contact model: a linear spring released deep in contact with no
    motor current bounces between the stops; its mechanical energy never grows."""
    import dataclasses

    k, travel = 30.0, 0.05
    plant = dataclasses.replace(Plant.linear(k), stop=MechanicalStop(travel))
    ctrl = Controller(kind="lqr", stiffness_nm_per_rad=k, current_limit_a=1e-12)
    res = simulate(plant, ctrl, parse_scenario("step:3:0", duration_s=0.02), warn=False)
    s = res.series
    assert res.metrics["contact_events"] >= 2  # left the first contact, hit the other stop
    d, w = s["deflection_rad"], s["motor_speed_rad_per_s"]
    x = np.maximum(np.abs(d) - travel, 0.0)
    inside = np.minimum(np.abs(d), travel)
    kc = plant.stop.contact_stiffness_nm_per_rad
    energy = (
        0.5 * plant.params.motor_side_inertia_kg_m2 * w**2
        + 0.5 * k * inside**2
        + k * travel * x
        + 0.5 * kc * x**2
    )
    assert np.all(np.diff(energy) <= 1e-6 * energy[0])
    assert energy[-1] < 0.9 * energy[0]  # the contacts and the damping dissipated


def test_limits_are_never_exceeded(spring):
    plant = HW.plant("nonlinear", spring)
    for text, sc in (("lqr:300", "step:0:10"), ("scheduled", "step:10:0"), ("lqr:30", "step:0:1")):
        ctrl = HW.controller(text, spring=spring)
        res = simulate(plant, ctrl, parse_scenario(sc, duration_s=0.02), warn=False)
        lim = res.metrics["limits"]
        i = res.series["current_a"]
        v = res.series["voltage_v"]
        assert np.max(np.abs(i)) <= lim["current_limit_a"] * (1 + 1e-12)
        assert np.max(np.abs(v)) <= lim["supply_voltage_v"] * (1 + 1e-12)
        # the voltage the motor sees is R i + g w, the back-EMF included
        w = res.series["motor_speed_rad_per_s"]
        assert_allclose(v, p_r(plant) * i + plant.params.torque_constant_nm_per_a * w,
                        rtol=1e-9, atol=1e-9)  # fmt: skip
    ideal = simulate(Plant.nonlinear(spring), Controller(kind="lqr", stiffness_nm_per_rad=300.0),
                     parse_scenario("step:0:10"), warn=False)  # fmt: skip
    assert ideal.metrics["peak_current_a"] > 100.0  # the thesis' plant asks for >100 A


def p_r(plant):
    return plant.params.winding_resistance_ohm


def test_a_current_limit_hit_is_said_in_words(spring):
    plant = HW.plant("nonlinear", spring)
    res = simulate(plant, HW.controller("lqr:300", spring=spring), parse_scenario("step:0:10"),
                   warn=False)  # fmt: skip
    assert res.metrics["limit_hit"]
    assert res.metrics["limits"]["current_limited_pct"] > 0
    assert any("current limit" in w for w in res.warnings)


def test_thermal_model_against_its_analytic_step():
    d = Drivetrain()
    r = 3.44
    t = np.linspace(0.0, 5 * d.thermal_time_constant_s, 501)
    i = np.full(t.shape, 2.0)
    rise = winding_temperature_rise(t, i, r, d)
    exact = d.thermal_resistance_k_per_w * r * 4.0 * (1 - np.exp(-t / d.thermal_time_constant_s))
    assert_allclose(rise, exact, rtol=1e-12, atol=1e-12)
    # non-uniform sampling gives the same at the common times
    tt = np.concatenate([t[:250:7], t[250:]])
    assert_allclose(winding_temperature_rise(tt, np.full(tt.shape, 2.0), r, d),
                    exact[np.searchsorted(t, tt)], rtol=1e-9, atol=1e-12)  # fmt: skip
    assert_allclose(d.continuous_current_a(r) ** 2 * r * d.thermal_resistance_k_per_w,
                    d.max_winding_temperature_rise_k)  # fmt: skip


def test_kernel_temperature_follows_the_thermal_model(spring):
    """The winding temperature the loop records is the thermal model of its current."""
    plant = HW.plant("nonlinear", spring)
    res = simulate(
        plant,
        HW.controller("lqr:30", spring=spring),
        parse_scenario("tracking:5", duration_s=0.5, f0_hz=1, f1_hz=50),
        warn=False,
    )
    s = res.series
    ref = winding_temperature_rise(s["time_s"], s["current_a"], p_r(plant), plant.drivetrain)
    assert_allclose(s["winding_temperature_rise_k"], ref, rtol=0.02, atol=1e-4)


def test_friction_backlash_and_sensing_options_run_and_cost(spring):
    plant = HW.plant("nonlinear", spring)
    base = simulate(plant, HW.controller("lqr:30", spring=spring),
                    parse_scenario("step:4.5:5.5"), warn=False).metrics  # fmt: skip
    import dataclasses

    rough = dataclasses.replace(
        plant, drivetrain=Drivetrain(coulomb_friction_nm=5e-3, backlash_rad=2e-3)
    )
    r = simulate(rough, HW.controller("lqr:30", spring=spring, encoder_counts_per_rev=4096 * 4,
                 load_cell_noise_nm=0.01, torque_rate_estimator="difference"),
                 parse_scenario("step:4.5:5.5"), warn=False).metrics  # fmt: skip
    assert not r["diverged"]
    assert abs(r["final_error_nm"]) >= abs(base["final_error_nm"]) or (
        r["rms_current_a"] != base["rms_current_a"]
    )


def test_bad_hardware_inputs_name_the_field():
    with pytest.raises(ControlError, match="delay_samples"):
        Controller(kind="lqr", stiffness_nm_per_rad=30.0, sample_rate_hz=1e4, delay_samples=-1)
    with pytest.raises(ControlError, match="sample_rate_hz"):
        Controller(kind="lqr", stiffness_nm_per_rad=30.0, discretisation="dlqr")
    # the message names the range the check applies: a noise of 0 is accepted
    assert Controller(kind="lqr", stiffness_nm_per_rad=30.0, load_cell_noise_nm=0.0)
    with pytest.raises(ControlError, match=r"load_cell_noise_nm must be a finite number >= 0"):
        Controller(kind="lqr", stiffness_nm_per_rad=30.0, load_cell_noise_nm=-1.0)
    with pytest.raises(ControlError, match=r"estimator_cutoff_hz must be a finite number > 0"):
        Controller(kind="lqr", stiffness_nm_per_rad=30.0, estimator_cutoff_hz=0.0)
    with pytest.raises(ControlError, match="restitution"):
        MechanicalStop(0.1, restitution=1.5)
    with pytest.raises(ControlError, match=r"stop\.restitution must be in 0\.001\.\.1"):
        MechanicalStop(0.1, restitution=1e-4)  # a damper no step could follow
    with pytest.raises(ControlError, match="supply_voltage_v"):
        Drivetrain(supply_voltage_v=-1)
    # the CLI's --drivetrain goes through these: the same ranges as the API's
    from magsea.api.schemas.control import DrivetrainIn
    from magsea.core.drivetrain import DRIVETRAIN_MAXIMA

    for name, info in DrivetrainIn.model_fields.items():
        top = next(m.le for m in info.metadata if getattr(m, "le", None) is not None)
        assert DRIVETRAIN_MAXIMA[name] == top
        with pytest.raises(ControlError, match=rf"Input {name} must be .*{re.escape(f'{top:g}')};"):
            Drivetrain(**{name: 2 * top})
    with pytest.raises(ControlError, match="assumptions"):
        assumption_set("paper")
    with pytest.raises(ControlError, match=r"drivetrain\.volts"):
        Drivetrain.from_dict({"volts": 3})


def test_hardware_schedule_range_comes_from_the_spring(spring):
    c = HW.controller("scheduled", spring=spring)
    lo, hi = spring.stiffness_range_nm_per_rad()
    assert (c.k_min_nm_per_rad, c.k_max_nm_per_rad) == (lo, hi)
    assert c.discretisation == "dlqr" and c.delay_samples == 1 and c.sample_rate_hz == 1e4
    thesis = assumption_set("thesis").controller("scheduled", spring=spring)
    assert (thesis.k_min_nm_per_rad, thesis.k_max_nm_per_rad) == (30.0, 300.0)
    assert parse_controller("scheduled").sample_rate_hz is None


def test_winding_inductance_current_follows_its_loop_within_the_supply(spring):
    """With a winding inductance the current is a state: it lags the command by about
    the current loop's time constant and the terminal voltage stays within the supply."""
    import dataclasses

    plant = HW.plant("nonlinear", spring)
    lumped = dataclasses.replace(plant, drivetrain=Drivetrain(winding_inductance_h=5e-4))
    ctrl = HW.controller("lqr:30", spring=spring)
    sc = parse_scenario("step:0:1")
    res = simulate(lumped, ctrl, sc, warn=False)
    s = res.series
    assert np.max(np.abs(s["voltage_v"])) <= 48.0 * (1 + 1e-12)
    assert res.metrics["settling_time_s"] is not None
    # the current is not the held command at the first sample: it rises over ~1/(2 pi 2 kHz)
    lag = np.max(np.abs(s["current_a"] - s["current_command_a"]))
    assert lag > 0.1
    ideal = simulate(plant, ctrl, sc, warn=False).series
    assert np.max(np.abs(ideal["current_a"] - ideal["current_command_a"])) < lag


def test_scheduled_dlqr_table_interpolates_the_exact_design():
    from magsea.core.simulate.setup import gain_table

    plant = Plant.linear(100.0, HW.params)
    ctrl = HW.controller("scheduled", k_min_nm_per_rad=30.0, k_max_nm_per_rad=300.0)
    ks, tab = gain_table(plant, ctrl)
    for k in (47.3, 133.0, 281.9):
        exact = discrete_lqr(k, HW.params, sample_rate_hz=1e4, delay_samples=1).gains
        row = [np.interp(k, ks, tab[:, j]) for j in range(tab.shape[1])]
        assert_allclose(row, exact, rtol=5e-3)
