"""Identification of inertia, damping, friction, delay and the spring from a run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.assumptions import assumption_set
from magsea.core.drivetrain import Drivetrain
from magsea.core.excitation import Excitation
from magsea.core.frequency_response import predict
from magsea.core.identify import fit_motor, fit_spring, identify
from magsea.core.plant import ActuatorParams
from magsea.errors import InputError

ENCODER_COUNTS = 16384  # motor encoder counts per revolution of the simulated bench
LOAD_CELL_NOISE_NM = 0.01


def test_spring_fit_is_exact_on_a_polynomial_and_its_errors_are_honest():
    d = np.linspace(-0.08, 0.12, 400)
    truth = 40 * d + 900 * d**3 - 2e4 * d**5
    fit = fit_spring(d, truth + 0.05, degree=5)
    assert_allclose(fit.coefficients, [-2e4, 0, 900, 0, 40, 0], atol=1e-6)
    assert_allclose(fit.offset.value, 0.05, atol=1e-12)
    k, _ = fit.stiffness_nm_per_rad([0.0, 0.1])
    assert_allclose(k, [40, 40 + 2700 * 0.01 - 1e5 * 1e-4], rtol=1e-9)
    # with noise: the stated 1-sigma of the stiffness matches the scatter over records
    rng = np.random.default_rng(0)
    ks, stds = [], []
    for _ in range(200):
        f = fit_spring(d, truth + 0.02 * rng.standard_normal(d.size), degree=5)
        k, s = f.stiffness_nm_per_rad([0.05])
        ks.append(k[0])
        stds.append(s[0])
    assert_allclose(np.std(ks), np.mean(stds), rtol=0.15)


def test_spring_fit_refuses_a_run_that_does_not_move():
    with pytest.raises(InputError) as err:
        fit_spring(np.zeros(100), np.ones(100))
    assert err.value.field == "deflection_rad"
    with pytest.raises(InputError) as err:
        fit_spring(np.linspace(0, 1, 100), np.ones(100), degree=12)
    assert err.value.field == "spring_degree"


def test_motor_fit_on_an_exact_second_order_system():
    """J phi'' + c phi' = g i - n tau on a known linear system, current held per sample."""
    from scipy import signal

    fs, j, c, g, n = 2000.0, 4e-6, 2e-4, 0.05, 0.07
    t = np.arange(20_000) / fs
    rng = np.random.default_rng(1)
    i = np.repeat(rng.standard_normal(t.size // 4), 4)  # a held, random current
    tau = 0.02 * np.sin(2 * np.pi * 3 * t)  # the load cell's torque: an input here
    # exact discretisation (zero-order hold) of phi'' = (g i - n tau - c phi') / J
    sys = signal.StateSpace([[0, 1], [0, -c / j]], [[0, 0], [g / j, -n / j]], [[1, 0]], [[0, 0]])
    d = sys.to_discrete(1 / fs, method="zoh")
    _, y, _ = signal.dlsim(d, np.column_stack([i, tau]))
    fit = fit_motor(y[:, 0], tau, i, fs, gear_ratio=n, torque_constant_nm_per_a=g,
                    band_hz=(1.0, 600.0))  # fmt: skip
    assert_allclose(fit.inertia.value, j, rtol=2e-3)
    assert_allclose(fit.viscous.value, c, rtol=2e-2)
    assert abs(fit.delay.value) < 0.01 / fs
    assert abs(fit.coulomb.value) < 1e-4
    assert fit.r2 > 0.998


@pytest.fixture(scope="module")
def bench_run():
    """A chirp on the simulated hardware (2 kHz board loop, Coulomb friction), with the
    bench's encoder quantisation and load-cell noise."""
    aset = assumption_set("hardware")
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    plant = dataclasses.replace(plant, drivetrain=Drivetrain(coulomb_friction_nm=0.002))
    ctrl = aset.controller("scheduled", spring=spring, sample_rate_hz=2000.0)
    ex = Excitation("chirp", sample_rate_hz=2000, duration_s=8.0, f0_hz=1, f1_hz=300,
                    amplitude_nm=1.0, offset_nm=2.0)  # fmt: skip
    res = predict(plant, ctrl, ex)
    n = ex.n_samples
    s = {k: v[:n] for k, v in res.series.items()}
    p = plant.params
    quantum = 2 * np.pi / ENCODER_COUNTS
    phi = np.round((s["deflection_rad"] + s["load_angle_rad"]) / p.gear_ratio / quantum) * quantum
    rng = np.random.default_rng(7)
    torque = s["torque_nm"] + LOAD_CELL_NOISE_NM * rng.standard_normal(n)
    return plant, spring, ex, phi, s["load_angle_rad"], torque, s["current_a"]


def test_identified_inertia_and_stiffness_within_5_percent_of_the_truth(bench_run):
    plant, spring, ex, phi, q, torque, current = bench_run
    p = plant.params
    idn = identify(phi, q, torque, current, ex.sample_rate_hz, band_hz=ex.band_hz, params=p)
    j_true = p.motor_side_inertia_kg_m2
    assert_allclose(idn.motor.inertia.value, j_true, rtol=0.01)  # acceptance: 5 %
    c_true = p.motor_damping_nms_per_rad + p.gear_ratio**2 * p.output_damping_nms_per_rad
    assert_allclose(idn.motor.viscous.value, c_true, rtol=0.05)
    assert_allclose(idn.motor.coulomb.value, 0.002, rtol=0.1)
    assert abs(idn.motor.delay.value) < 0.05 / ex.sample_rate_hz
    lo, hi = idn.spring.deflection_range_rad
    grid = np.linspace(lo, hi, 50)[2:-2]
    k, k_std = idn.spring.stiffness_nm_per_rad(grid)
    assert_allclose(k, spring.stiffness_nm_per_rad(grid), rtol=0.02)  # acceptance: 5 %
    assert np.all(k_std < 0.02 * k)
    assert_allclose(idn.output_side_inertia_kg_m2.value, idn.motor.inertia.value / p.gear_ratio**2)

    # the plant parameter set: a hardware simulation adding the hub has the identified J
    out = idn.plant_parameter_set(p)
    rebuilt = ActuatorParams(
        **out["params"], hub_inertia_motor_side_kg_m2=p.hub_inertia_motor_side_kg_m2
    )
    assert_allclose(rebuilt.motor_side_inertia_kg_m2, idn.motor.inertia.value, rtol=1e-12)
    assert_allclose(out["params"]["motor_inertia_kg_m2"], p.motor_inertia_kg_m2, rtol=0.1)
    assert out["spring"]["source"] == "polynomial"
    assert out["drivetrain"]["coulomb_friction_nm"] == pytest.approx(idn.motor.coulomb.value)
    d = idn.to_dict()
    assert d["motor"]["inertia_kg_m2"]["value"] == pytest.approx(idn.motor.inertia.value)
    assert "J = " in d["summary"]


def test_a_delay_in_the_current_signal_is_found(bench_run):
    plant, _, ex, phi, q, torque, current = bench_run
    early = np.concatenate([current[2:], np.full(2, current[-1])])  # current two samples early
    idn = identify(phi, q, torque, early, ex.sample_rate_hz, band_hz=ex.band_hz,
                   params=plant.params)  # fmt: skip
    assert_allclose(idn.motor.delay.value, 2 / ex.sample_rate_hz, rtol=0.05)
    assert_allclose(idn.motor.inertia.value, plant.params.motor_side_inertia_kg_m2, rtol=0.02)


def test_bad_inputs_name_their_field():
    x = np.zeros(100)
    with pytest.raises(InputError) as err:
        identify(x, x[:-1], x, x, 1000.0, band_hz=(1, 100))
    assert err.value.field == "output_angle_rad"
    with pytest.raises(InputError) as err:
        fit_motor(np.sin(np.arange(100.0)), x, x, 1000.0, gear_ratio=0.1,
                  torque_constant_nm_per_a=0.05, band_hz=(600, 700))  # fmt: skip
    assert err.value.field == "band_hz"
