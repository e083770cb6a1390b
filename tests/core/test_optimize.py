"""Design synthesis: Table 2.2 met lighter than the prototype, constraints, seeds, executors."""

from __future__ import annotations

import concurrent.futures as cf
import json
import threading

import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.cli import main
from magsea.core.demag import demagnetisation_check
from magsea.core.element import ElementDesign, element_curve, element_metrics
from magsea.core.optimize import (
    STANDARD_MAGNETS,
    Objective,
    OptimizeSpec,
    _columns,
    _geometry_violations,
    _requirement_violations,
    optimize,
    optimize_from_dict,
    random_search,
)
from magsea.core.presets import get_preset
from magsea.core.requirements import (
    TABLE_2_2_WITH_DEMAGNETISATION,
    THESIS_TABLE_2_2,
    Requirement,
    RequirementSet,
    evaluate,
)
from magsea.core.sweep import evaluate_columns
from magsea.errors import InputError, JobCancelled

MASS = Objective.parse("min:element_mass_kg")
TORQUE = Objective.parse("max:torque_range_nm")


@pytest.fixture(scope="module")
def base() -> ElementDesign:
    return get_preset("okken2021-prototype-physics")


@pytest.fixture(scope="module")
def prototype_mass_kg(base: ElementDesign) -> float:
    return element_metrics(base).element_mass_kg


@pytest.fixture(scope="module")
def table_2_2_run(base: ElementDesign):
    spec = OptimizeSpec(base=base, objectives=(MASS, TORQUE), budget=2000, seed=0)
    return optimize(spec)


@pytest.mark.slow
def test_finds_a_design_meeting_table_2_2_lighter_than_the_prototype(
    table_2_2_run, prototype_mass_kg: float
) -> None:
    result = table_2_2_run
    assert result.evaluations == 2000
    assert result.first_passing_evaluation is not None
    best = result.front[result.best["min:element_mass_kg"]]
    # checked again, independently of the vectorised model: the design as the Design page
    # would open it, its metrics and verdicts
    design = ElementDesign.from_dict(best["design"])
    metrics = element_metrics(design)
    assert all(v.passed for v in evaluate(metrics, THESIS_TABLE_2_2))
    # lighter than the prototype by the same mass model (0.609 kg) and than the 565 g
    # Okken (2021) weighed (Table 7.1)
    assert metrics.element_mass_kg < prototype_mass_kg - 0.05
    assert metrics.element_mass_kg < 0.565
    assert best["check_3d"]["passed"]
    assert design.model_basis == "physics"


@pytest.mark.slow
def test_front_is_non_dominated_and_every_design_passes(table_2_2_run) -> None:
    front = table_2_2_run.front
    assert len(front) >= 3
    values = np.array([[e["row"]["element_mass_kg"], -e["row"]["torque_range_nm"]] for e in front])
    for i, v in enumerate(values):
        assert all(e["row"]["all_passed"] for e in front)
        dominated = np.all(values <= v, axis=1) & np.any(values < v, axis=1)
        assert not dominated.any(), i
    # sorted by the first objective; the best of each objective is its extreme
    assert np.all(np.diff(values[:, 0]) >= 0)
    assert table_2_2_run.best == {"min:element_mass_kg": 0, "max:torque_range_nm": len(front) - 1}
    history = table_2_2_run.history
    assert [h["evaluations"] for h in history][-1] == 2000
    masses = [h["best"]["min:element_mass_kg"] for h in history if h["best"]]
    assert np.all(np.diff(masses) <= 0)  # the best so far only improves


@pytest.mark.parametrize("force_model", ["physics", "scaled"])
def test_front_designs_reproduce_their_rows_with_the_element_model(base, force_model) -> None:
    spec = OptimizeSpec(
        base=base, objectives=(MASS, TORQUE), budget=400, seed=3, force_model=force_model,
        check_3d=0,
    )  # fmt: skip
    result = optimize(spec)
    assert result.front
    rtol = 1e-9 if force_model == "physics" else 1e-7
    for entry in result.front[:4]:
        design = ElementDesign.from_dict(entry["design"])
        m = element_metrics(design, element_curve(design, points=spec.points))
        row = entry["row"]
        for name in ("torque_range_nm", "min_stiffness_nm_per_rad", "dynamic_range",
                     "element_mass_kg", "outer_diameter_m"):  # fmt: skip
            # scaled: the curve's tail beyond the base curve's last gap is fitted, not carried
            assert_allclose(getattr(m, name), row[name], rtol=rtol, err_msg=name)
    if force_model == "scaled":  # catalogue magnets are not similar to the 12x30x12 block
        assert any("not geometrically similar" in w for w in result.warnings)


@pytest.mark.slow
def test_same_seed_same_front_other_seed_other_front(base) -> None:
    def run(seed: int):
        spec = OptimizeSpec(base=base, objectives=(MASS, TORQUE), budget=600, seed=seed,
                            check_3d=0)  # fmt: skip
        return optimize(spec).to_dict()

    first, again, other = run(1), run(1), run(4)
    assert len(first["front"]) >= 2 and other["front"]
    assert json.dumps(first) == json.dumps(again)
    assert json.dumps(first["front"]) != json.dumps(other["front"])
    assert first["history"] != other["history"]


def test_a_process_pool_gives_the_same_front_as_the_calling_thread(base) -> None:
    spec = OptimizeSpec(base=base, objectives=(MASS, TORQUE), budget=160, seed=2, check_3d=0)
    here = optimize(spec, chunk_size=16).to_dict()
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        there = optimize(spec, executor=pool, chunk_size=16).to_dict()
    assert json.dumps(here["front"]) == json.dumps(there["front"])


def test_impossible_requirements_give_no_front_but_the_closest_design(base) -> None:
    reqs = RequirementSet("too much", (Requirement("torque_range_nm", "Torque", minimum=500.0),))
    spec = OptimizeSpec(base=base, objectives=(MASS,), requirements=reqs, budget=120,
                        check_3d=0)  # fmt: skip
    result = optimize(spec)
    assert result.front == [] and result.best == {}
    assert result.first_passing_evaluation is None
    assert result.closest is not None and result.closest["row"]["feasible"]
    assert "No design" in result.warnings[0]
    # constrained dominance drives towards the bound: the closest is the strongest design
    assert result.closest["row"]["torque_range_nm"] > 20.0


def test_violations_have_magnitudes_and_match_the_sweep_verdicts(base) -> None:
    spec = OptimizeSpec(base=base, objectives=(MASS,), check_3d=0)
    rng = np.random.default_rng(5)
    xs = [
        {
            "n_arms": int(rng.integers(2, 9)),
            "free_travel_rad": float(rng.uniform(0.05, 0.35)),
            "inner_radius_m": float(rng.uniform(0.01, 0.06)),
            "face_setback_m": float(rng.uniform(0.001, 0.003)),
            "magnet": str(rng.choice(list(STANDARD_MAGNETS))),
            "grade": "N52",
            "magnet_type": "box",
        }
        for _ in range(300)
    ]
    cols = _columns(spec, xs)
    geometry = _geometry_violations(cols)
    from magsea.core.optimize import _Settings

    rows = evaluate_columns(_Settings(base, 51, THESIS_TABLE_2_2, "scaled"), cols)
    feasible = np.array([r["feasible"] for r in rows])
    assert 0 < feasible.sum() < len(rows)
    assert np.array_equal(np.all(geometry <= 0, axis=1), feasible)
    g = _requirement_violations(THESIS_TABLE_2_2, rows)
    passed = np.array([r["all_passed"] for r in rows])
    assert np.array_equal(np.all(g <= 0, axis=1) & feasible, passed)
    # magnitudes: relative to the bound, e.g. torque 5 Nm against >= 10 Nm is 0.5
    one = _requirement_violations(
        RequirementSet("t", (Requirement("torque_range_nm", "T", minimum=10.0),
                             Requirement("element_mass_kg", "m", maximum=0.8))),
        [{"torque_range_nm": 5.0, "element_mass_kg": 1.2}, {"torque_range_nm": None,
                                                             "element_mass_kg": None}],
    )  # fmt: skip
    assert_allclose(one, [[0.5, 0.5], [1.0, 1.0]])


def test_demagnetisation_is_a_constraint_when_the_set_bounds_it(base) -> None:
    spec = OptimizeSpec(
        base=base, objectives=(MASS,), requirements=TABLE_2_2_WITH_DEMAGNETISATION,
        budget=600, seed=2, check_3d=0,
    )  # fmt: skip
    result = optimize(spec)
    assert result.front
    best = result.front[0]
    check = demagnetisation_check(ElementDesign.from_dict(best["design"]))
    assert check.margin >= 0.0 and best["row"]["pass_demagnetisation_margin"]
    assert_allclose(best["row"]["demagnetisation_margin"], check.margin, rtol=1e-9)
    # the prototype itself (N52, 1.84 mm set-back) is at risk: the grade changed
    assert demagnetisation_check(base).margin < 0
    assert best["row"]["grade"] != "N52"


def test_designs_failing_other_requirements_get_no_demagnetisation_check(base) -> None:
    from magsea.core.optimize import _evaluate_rows, _physics_curve, _Settings, _size_keys

    spec = OptimizeSpec(base=base, objectives=(MASS,), check_3d=0)
    prototype = {"n_arms": 3, "free_travel_rad": 0.1745, "inner_radius_m": 0.03,
                 "face_setback_m": 0.00184, "magnet": "12x30x12", "magnet_type": "box"}  # fmt: skip
    xs = [
        {**prototype, "grade": "N52"},
        {**prototype, "grade": "N48H"},  # same Br as N48: only the name tells them apart
        {**prototype, "grade": "N52", "inner_radius_m": 0.05},  # 172 mm across
    ]
    cols = _columns(spec, xs)
    physics = {k: _physics_curve(k, 0.05) for k in set(_size_keys(cols))}
    demag = TABLE_2_2_WITH_DEMAGNETISATION.requirements[-1]
    # as the evaluator calls it: the slice model's requirements, and the demagnetisation one
    reqs = RequirementSet("d", (Requirement("outer_diameter_m", "D", maximum=0.132),))
    rows = _evaluate_rows(_Settings(base, 101, reqs, "physics"), cols, physics, demag)
    # the prototype in N52 is at risk, in N48H it passes (Hcj 1353 against 876 kA/m)
    assert rows[0]["demagnetisation_margin"] < 0 and not rows[0]["all_passed"]
    assert rows[1]["demagnetisation_margin"] > 0 and rows[1]["all_passed"]
    # the wide one fails the diameter and is not checked
    assert not rows[2]["pass_outer_diameter_m"]
    assert rows[2]["demagnetisation_margin"] is None and not rows[2]["all_passed"]
    assert rows[2]["pass_demagnetisation_margin"] is None  # not checked, not a failure found
    # as a constraint the missing margin counts as violated by its whole bound
    g = _requirement_violations(TABLE_2_2_WITH_DEMAGNETISATION, rows)
    assert g[2, -1] == 1.0 and g[0, -1] > 0 and g[1, -1] < 0


def test_cancel_stops_the_run(base) -> None:
    stop = threading.Event()
    seen: list[float] = []

    def progress(fraction: float) -> None:
        seen.append(fraction)
        if len(seen) == 2:
            stop.set()

    spec = OptimizeSpec(base=base, objectives=(MASS, TORQUE), budget=4000, check_3d=0)
    with pytest.raises(JobCancelled):
        optimize(spec, progress=progress, cancel=stop)
    assert len(seen) == 2


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"objectives": []}, "objectives"),
        ({"objectives": ["min:element_mass_kg"] * 2}, "objectives"),
        ({"objectives": ["lowest:element_mass_kg"]}, "objective"),
        ({"objectives": ["min:colour"]}, "objective"),
        ({"objectives": ["min:element_mass_kg"], "ranges": {"n_arms": [1, 4]}}, "ranges.n_arms"),
        ({"objectives": ["min:element_mass_kg"], "ranges": {"outer_radius_m": [0.02, 0.05]}},
         "ranges"),
        ({"objectives": ["min:element_mass_kg"], "budget": 10}, "budget"),
        ({"objectives": ["min:element_mass_kg"], "grades": ["N99"]}, "grades"),
        ({"objectives": ["min:element_mass_kg"], "requirements": "table-9"}, "requirements"),
        ({"objectives": ["min:element_mass_kg"], "colour": 1}, "optimisation"),
    ],
)  # fmt: skip
def test_bad_input_names_the_field(base, data, field) -> None:
    with pytest.raises(InputError) as err:
        optimize_from_dict(base, data)
    assert err.value.field == field


def test_cli_prints_the_front_as_json(capsys) -> None:
    code = main(["optimize", "--objective", "min:element_mass_kg", "--objective",
                 "max:torque_range_nm", "--budget", "200", "--seed", "4", "--check-3d", "1",
                 "--json"])  # fmt: skip
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["evaluations"] == 200 and out["spec"]["seed"] == 4
    assert out["algorithm"] == "NSGA-II (pymoo)"
    assert [o["metric"] for o in out["objectives"]] == ["element_mass_kg", "torque_range_nm"]
    assert all(e["row"]["all_passed"] for e in out["front"])


def test_cli_refuses_bad_input_with_exit_2(capsys) -> None:
    assert main(["optimize", "--range", "n_arms=2"]) == 2
    assert "ranges.n_arms" in capsys.readouterr().err
    assert main(["optimize", "--objective", "max:colour"]) == 2


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--objective", "min:nosuchmetric"], ["objective", "'nosuchmetric'", "element_mass_kg"]),
        (["--objective", "foo"], ["objective", "'foo'", "min:METRIC or max:METRIC"]),
        (
            [
                f"--objective=max:{m}"
                for m in ("torque_range_nm", "dynamic_range", "outer_diameter_m", "element_mass_kg")
            ],
            ["objectives", "1 to 3", "received 4"],
        ),
        (["--budget", "0"], ["budget", "[40, 200000]", "received 0"]),
        (["--budget", "1e12"], ["budget", "[40, 200000]", "received 1000000000000"]),
        (["--budget", "abc"], ["budget", "[40, 200000]", "'abc'"]),
        (["--budget", "10", "--population", "20"], ["budget", "[20, 200000]", "received 10"]),
        (["--seed", "-1"], ["seed", "[0, 4294967295]", "received -1"]),
        (["--seed", "1.5"], ["seed", "[0, 4294967295]", "'1.5'"]),
        (["--population", "2"], ["population", "[4, 1000]", "received 2"]),
        (["--check-3d", "x"], ["check_3d", "[0, 50]", "'x'"]),
        (["--requirements", "nosuch"], ["requirements", "'nosuch'", "okken2021-table-2.2"]),
        (["--requirements", "nosuch.json"], ["requirements", "nosuch.json", "okken2021-table-2.2"]),
    ],
)
def test_cli_hostile_input_is_exit_2_naming_field_value_and_range(capsys, args, expected) -> None:
    code = main(["optimize", "--json", *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and err.startswith("magsea: error: Input ")
    for text in expected:
        assert text in err, (text, err)


def test_cli_takes_integers_written_with_an_exponent(capsys) -> None:
    code = main(["optimize", "--budget", "4e1", "--population", "2e1", "--seed", "1e0",
                 "--check-3d", "0", "--json"])  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["evaluations"] == 40 and out["spec"]["seed"] == 1


def test_random_search_is_the_same_problem_drawn_at_random(base) -> None:
    spec = OptimizeSpec(base=base, objectives=(MASS,), budget=80, population=20, seed=3,
                        check_3d=0)  # fmt: skip
    first, again = random_search(spec).to_dict(), random_search(spec).to_dict()
    assert first == again
    assert first["algorithm"] == "random search" and first["evaluations"] == 80
    assert [h["evaluations"] for h in first["history"]] == [20, 40, 60, 80]
