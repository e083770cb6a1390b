"""Sweeps: thesis trends (Fig. 3, 4, 5), feasibility, executors, progress and cancel."""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.element import element_metrics
from magsea.core.presets import get_preset
from magsea.core.sweep import (
    InlineExecutor,
    SweepSpec,
    iter_sweep,
    iter_values,
    run_sweep,
    sweep_from_dict,
)
from magsea.errors import InputError, JobCancelled

BETA_10 = math.radians(10)


@pytest.fixture(scope="module")
def proto():
    return get_preset("okken2021-prototype")


def test_fig3_alpha_beta_trade_off(proto):
    """beta = pi/N - alpha: straight lines of slope -1, lower for larger N."""
    alphas = iter_values(0.02, 0.3, 8)
    rows = run_sweep(
        SweepSpec(base=proto, grid={"n_arms": [2, 3, 4, 6], "free_travel_rad": alphas})
    ).rows
    for n in (2, 3, 4, 6):
        mine = [r for r in rows if r["n_arms"] == n]
        beta = np.array([r["beta_rad"] for r in mine])
        assert_allclose(np.diff(beta) / np.diff(alphas), -1.0, rtol=1e-9)
        assert_allclose(beta[0], math.pi / n - alphas[0])
    at = {
        n: next(
            r["beta_rad"] for r in rows if r["n_arms"] == n and r["free_travel_rad"] == alphas[0]
        )
        for n in (2, 3, 4, 6)
    }
    assert at[2] > at[3] > at[4] > at[6]


def test_fig4_more_arms_more_torque_and_stiffness_less_travel(proto):
    """Okken (2021) Fig. 4: magnets 30x2.6x12 mm, beta = 10 deg, R2 = 60 mm.

    Physics curves: at N = 3 the gaps at rest (about 90 mm) are far beyond any table, where
    a table's linear extension has long reached zero and only the dipole tail is left.
    """
    base = proto.replace(magnet_width_m=0.0026)
    grid = {"n_arms": [3, 4, 5, 6, 8, 10], "beta_rad": [BETA_10]}
    rows = run_sweep(SweepSpec(base=base, grid=grid, force_model="physics")).rows
    assert all(r["feasible"] for r in rows)
    for key in ("torque_range_nm", "base_stiffness_nm_per_rad", "max_stiffness_nm_per_rad"):
        values = [r[key] for r in rows]
        assert np.all(np.diff(values) > 0), key
    assert np.all(np.diff([r["free_travel_rad"] for r in rows]) < 0)


@pytest.mark.parametrize("magnet_type", ["box", "arc"])
def test_fig5_larger_radius_more_torque_and_base_stiffness(proto, magnet_type):
    """Okken (2021) Fig. 5: N = 10, beta = 10 deg; box sized by Eq 2, arc from R1 = 24 mm."""
    base = proto.replace(magnet_type="arc", inner_radius_m=0.024) if magnet_type == "arc" else proto
    radii = [0.05, 0.1, 0.15, 0.2, 0.25]
    spec = SweepSpec(
        base=base, force_model="physics",
        grid={"outer_radius_m": radii, "n_arms": [10], "beta_rad": [BETA_10]},
    )  # fmt: skip
    rows = run_sweep(spec).rows
    assert all(r["feasible"] for r in rows)
    for key in ("torque_range_nm", "base_stiffness_nm_per_rad"):
        assert np.all(np.diff([r[key] for r in rows]) > 0), key
    if magnet_type == "box":  # Eq 2 at b = R2/2
        assert_allclose([r["inner_radius_m"] for r in rows], np.array(radii) / 2)
        assert_allclose(
            [r["magnet_width_m"] for r in rows], np.array(radii) / 2 * math.tan(BETA_10 / 2)
        )


def test_arc_uses_the_area_better_than_box(proto):
    grid = {"outer_radius_m": [0.1], "n_arms": [10], "beta_rad": [BETA_10]}
    box = run_sweep(SweepSpec(base=proto, force_model="physics", grid=grid)).rows[0]
    arc_base = proto.replace(magnet_type="arc", inner_radius_m=0.05)
    arc = run_sweep(SweepSpec(base=arc_base, force_model="physics", grid=grid)).rows[0]
    assert arc["magnet_volume_m3"] > box["magnet_volume_m3"]
    assert arc["element_torque_density_nm_per_m3"] > box["element_torque_density_nm_per_m3"]


def test_sweep_rows_match_the_single_design_model(proto):
    rows = run_sweep(
        SweepSpec(base=proto, grid={"n_arms": [3], "magnet_height_m": [0.012, 0.024]}, points=401)
    ).rows
    m = element_metrics(proto)
    assert_allclose(rows[0]["torque_range_nm"], m.torque_range_nm, rtol=1e-12)
    assert_allclose(rows[0]["base_stiffness_nm_per_rad"], m.base_stiffness_nm_per_rad, rtol=1e-12)
    assert_allclose(rows[0]["max_stiffness_nm_per_rad"], m.max_stiffness_nm_per_rad, rtol=1e-12)
    assert_allclose(rows[0]["element_mass_kg"], m.element_mass_kg)
    assert rows[0]["all_passed"] is True
    # twice the height: twice the facing area, so twice the torque (scaled force model)
    assert_allclose(rows[1]["torque_range_nm"], 2 * m.torque_range_nm, rtol=1e-12)


def test_remanence_scales_force_with_its_square(proto):
    rows = run_sweep(SweepSpec(base=proto, grid={"remanence_t": [1.45, 1.45 / 2]})).rows
    assert_allclose(rows[1]["torque_range_nm"], rows[0]["torque_range_nm"] / 4, rtol=1e-12)
    graded = run_sweep(SweepSpec(base=proto, grid={"grade": ["N35", "N52"]})).rows
    assert graded[0]["torque_range_nm"] < graded[1]["torque_range_nm"]


def test_infeasible_designs_are_kept_with_the_reason(proto):
    rows = run_sweep(
        SweepSpec(base=proto, grid={"n_arms": [3, 18], "free_travel_rad": [0.1, 0.5]})
    ).rows
    assert len(rows) == 4
    bad = [r for r in rows if not r["feasible"]]
    assert {(r["n_arms"], r["free_travel_rad"]) for r in bad} == {(3, 0.5), (18, 0.1), (18, 0.5)}
    for r in bad:
        assert r["reason"].startswith("Input ")
        assert r["all_passed"] is False
        assert math.isnan(r["torque_range_nm"])
    good = next(r for r in rows if r["feasible"])
    assert good["reason"] == ""


def test_random_mode_is_reproducible_and_in_range(proto):
    spec = SweepSpec(
        base=proto, ranges={"n_arms": [2, 6], "free_travel_rad": [0.05, 0.2]}, samples=200, seed=7
    )
    a, b = run_sweep(spec).rows, run_sweep(spec).rows
    # every value equal, NaN of infeasible rows included (json spells NaN the same each time)
    assert json.dumps(a) == json.dumps(b)
    other = run_sweep(replace(spec, seed=8)).rows
    assert [r["free_travel_rad"] for r in other] != [r["free_travel_rad"] for r in a]
    ns = {r["n_arms"] for r in a}
    assert ns <= {2, 3, 4, 5, 6} and len(ns) > 3
    assert all(0.05 <= r["free_travel_rad"] <= 0.2 for r in a)


def test_process_pool_gives_the_same_rows_as_inline(proto):
    spec = SweepSpec(
        base=proto, grid={"n_arms": [2, 3, 4], "free_travel_rad": iter_values(0.05, 0.3, 30)}
    )
    inline = run_sweep(spec, executor=InlineExecutor(), chunk_size=16).rows
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        pooled = run_sweep(spec, executor=pool, chunk_size=16).rows
    assert [r["index"] for r in pooled] == list(range(spec.size))
    for x, y in zip(inline, pooled, strict=True):
        assert x["torque_range_nm"] == y["torque_range_nm"] or (
            math.isnan(x["torque_range_nm"]) and math.isnan(y["torque_range_nm"])
        )


def test_rows_stream_in_order_with_a_bounded_window(proto):
    """iter_sweep keeps at most the executor's window of chunks submitted and not yet
    handed over, and hands them over in sweep order even when they finish out of order."""
    spec = SweepSpec(base=proto, grid={"free_travel_rad": iter_values(0.05, 0.3, 60)})

    class Windowed:
        window = 3

        def __init__(self, pool: cf.Executor) -> None:
            self.pool, self.submitted = pool, 0

        def submit(self, fn, *args):
            self.submitted += 1
            delay = 0.02 if self.submitted % 2 else 0.0  # odd chunks finish last

            def slow():
                time.sleep(delay)
                return fn(*args)

            return self.pool.submit(slow)

    with cf.ThreadPoolExecutor(3) as pool:
        executor = Windowed(pool)
        seen, most = [], 0
        for handed, rows in enumerate(iter_sweep(spec, executor=executor, chunk_size=4), 1):
            most = max(most, executor.submitted - handed + 1)
            seen.extend(r["index"] for r in rows)
    assert seen == list(range(60)) and executor.submitted == 15
    assert most <= 3


def test_physics_curves_are_shared_once_or_handed_per_chunk_beyond_the_limit(monkeypatch):
    """A sharing executor gets all curves once; with more sizes than SHARE_SIZES_MAX each
    chunk carries only its own designs' curves. The rows are the inline ones either way."""
    import magsea.core.sweep as sweep_module

    base = get_preset("okken2021-prototype-physics")
    spec = SweepSpec(base=base, force_model="physics",
                     grid={"magnet_height_m": [0.008, 0.010, 0.012], "n_arms": [2, 3]})  # fmt: skip

    class Sharing:
        window = 4

        def __init__(self, pool: cf.Executor) -> None:
            self.pool, self.shared, self.chunks = pool, [], []

        def share(self, value):
            self.shared.append(value)
            return value

        def share_many(self, values):
            return list(values)

        def submit(self, fn, *args):
            if fn is sweep_module._evaluate_chunk:
                self.chunks.append(args)
            return self.pool.submit(fn, *args)

    inline = run_sweep(spec).rows
    with cf.ThreadPoolExecutor(2) as pool:
        once = Sharing(pool)
        assert run_sweep(spec, executor=once, chunk_size=2).rows == inline
        [curves] = once.shared
        assert len(curves) == 3 and all(args[2] is curves for args in once.chunks)
        monkeypatch.setattr(sweep_module, "SHARE_SIZES_MAX", 2)
        each = Sharing(pool)
        assert run_sweep(spec, executor=each, chunk_size=2).rows == inline
        assert each.shared == []
        # grid order: n_arms varies fastest, so each chunk of 2 holds one height
        assert [len(args[2]) for args in each.chunks] == [1, 1, 1]


def test_physics_curves_on_an_executor_go_a_few_sizes_per_task():
    import magsea.core.sweep as sweep_module

    base = get_preset("okken2021-prototype-physics")
    spec = SweepSpec(base=base, force_model="physics",
                     grid={"magnet_height_m": iter_values(0.006, 0.012, 20)})  # fmt: skip
    tasks = []

    class Counting:
        window = 2

        def __init__(self, pool: cf.Executor) -> None:
            self.pool = pool

        def submit(self, fn, *args):
            if fn is sweep_module._physics_curves:
                tasks.append([key for key, _ in args[0]])
            return self.pool.submit(fn, *args)

    seen: list[float] = []
    with cf.ThreadPoolExecutor(2) as pool:
        rows = run_sweep(spec, executor=Counting(pool), progress=seen.append).rows
    assert rows == run_sweep(spec).rows
    # 20 sizes, a window of 2: CURVES_PER_TASK (8) a task, each size once
    assert [len(t) for t in tasks] == [8, 8, 4]
    assert len({k for t in tasks for k in t}) == 20
    assert seen[:3] == pytest.approx([0.9 * 8 / 20, 0.9 * 16 / 20, 0.9])


def test_progress_reaches_one_and_cancel_stops(proto):
    spec = SweepSpec(base=proto, grid={"free_travel_rad": iter_values(0.05, 0.3, 100)})
    seen: list[float] = []
    run_sweep(spec, progress=seen.append, chunk_size=10, executor=InlineExecutor())
    assert seen[-1] == 1.0 and len(seen) == 10 and seen == sorted(seen)
    stop = threading.Event()

    def progress(fraction: float) -> None:
        if fraction >= 0.3:
            stop.set()

    with pytest.raises(JobCancelled):
        run_sweep(spec, progress=progress, cancel=stop, chunk_size=10, executor=InlineExecutor())


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"grid": {"n_arms": [0]}}, "n_arms"),
        ({"grid": {"colour": [1]}}, "axis"),
        ({"grid": {"outer_radius_m": [float("nan")]}}, "outer_radius_m"),
        ({"grid": {"magnet_type": ["disc"]}}, "magnet_type"),
        ({"ranges": {"n_arms": [2, 5]}, "samples": 0}, "samples"),
        ({"grid": {"n_arms": [3]}, "points": 1}, "points"),
        ({"grid": {"n_arms": [3]}, "ranges": {"n_arms": [2, 3]}}, "grid"),
        ({"grid": {"n_arms": [3]}, "bogus": 1}, "sweep"),
    ],
)
def test_invalid_sweeps_name_the_field(proto, data, field):
    with pytest.raises(InputError) as exc:
        sweep_from_dict(proto, data)
    assert exc.value.field == field


def test_csv_has_one_row_per_design(proto):
    result = run_sweep(SweepSpec(base=proto, grid={"n_arms": [2, 3, 4]}))
    lines = result.to_csv().strip().splitlines()
    assert len(lines) == 4 and lines[0].startswith("index,magnet_type,n_arms")
    assert result.to_dict()["rows"][0]["index"] == 0


# -- force models: the similarity law and physics curves per magnet size ----------------
def _eq2_physics_base():
    """The prototype with Eq 2 magnets (a = R1 tan(beta/2)) and their physics curve."""
    from magsea.core.magnets import physics_force_curve_for

    proto = get_preset("okken2021-prototype-physics").replace(face_setback_m=0.0)
    width = 0.03 * math.tan(proto.beta_rad / 2)
    sized = proto.replace(magnet_width_m=width)
    return sized.replace(force_curve=physics_force_curve_for(sized))


METRICS = ("torque_range_nm", "base_stiffness_nm_per_rad", "max_stiffness_nm_per_rad")


def test_scaled_model_is_the_exact_similarity_law_for_similar_magnets():
    base = _eq2_physics_base()
    # R2 and h doubled with Eq 2 sizing: every length of the magnets doubles
    grid = {"outer_radius_m": [0.12], "magnet_height_m": [0.024]}
    scaled = run_sweep(SweepSpec(base=base, grid=grid, force_model="scaled")).rows[0]
    physics = run_sweep(SweepSpec(base=base, grid=grid, force_model="physics")).rows[0]
    assert scaled["magnet_width_m"] == pytest.approx(2 * base.magnet_width_m)
    for key in ("torque_range_nm", "base_stiffness_nm_per_rad"):
        assert scaled[key] == pytest.approx(physics[key], rel=2e-3), key
    # at contact with no set-back dF/dx is unbounded in physics (~log x: the charged faces'
    # edges meet), so the maximum stiffness depends on each curve's gap grid
    assert scaled["max_stiffness_nm_per_rad"] == pytest.approx(
        physics["max_stiffness_nm_per_rad"], rel=0.15
    )
    # and the old area-ratio rule would have been 2x off in torque (it kept the gap scale)
    assert physics["torque_range_nm"] == pytest.approx(
        8 * run_sweep(SweepSpec(base=base, grid={"n_arms": [3]})).rows[0]["torque_range_nm"],
        rel=2e-3,
    )


def test_scaled_model_error_for_a_different_aspect_ratio_is_what_the_readme_says():
    """Half and double height at the same face width: the area law keeps the torque
    within about 16 % but misses the stiffness by up to about 42 % (README, sweeps)."""
    base = get_preset("okken2021-prototype-physics")
    grid = {"magnet_height_m": [0.006, 0.024]}
    scaled = run_sweep(SweepSpec(base=base, grid=grid, force_model="scaled")).rows
    physics = run_sweep(SweepSpec(base=base, grid=grid, force_model="physics")).rows
    for s, p in zip(scaled, physics, strict=True):
        assert abs(s["torque_range_nm"] / p["torque_range_nm"] - 1) < 0.17
        for key in METRICS[1:]:
            assert abs(s[key] / p[key] - 1) < 0.45, (s["magnet_height_m"], key)


def test_physics_sweep_computes_each_magnet_size_once_with_progress_and_cancel(monkeypatch):
    import magsea.core.sweep as sweep_module

    base = get_preset("okken2021-prototype-physics")
    grid = {"magnet_height_m": [0.008, 0.010, 0.012], "n_arms": [2, 3],
            "free_travel_rad": [0.15, 0.17]}  # fmt: skip
    computed = []
    real = sweep_module._physics_curve

    def counting(key, gap):
        computed.append(key)
        return real(key, gap)

    monkeypatch.setattr(sweep_module, "_physics_curve", counting)
    seen: list[float] = []
    rows = run_sweep(SweepSpec(base=base, grid=grid, force_model="physics"),
                     progress=seen.append).rows  # fmt: skip
    assert len(rows) == 12 and all(r["feasible"] for r in rows)
    assert len(computed) == len(set(computed)) == 3  # one per height
    assert seen[:3] == pytest.approx([0.3, 0.6, 0.9]) and seen[-1] == 1.0
    # the rows equal single-design evaluations with a physics curve of the same magnets
    from magsea.core.element import element_metrics as metrics_of
    from magsea.core.magnets import physics_force_curve_for

    row = rows[-1]
    d = base.replace(n_arms=row["n_arms"], free_travel_rad=row["free_travel_rad"],
                     magnet_height_m=row["magnet_height_m"])  # fmt: skip
    d = d.replace(force_curve=physics_force_curve_for(d))
    assert row["base_stiffness_nm_per_rad"] == pytest.approx(
        metrics_of(d).base_stiffness_nm_per_rad, rel=2e-3
    )
    # cancelling after the first size stops before the second one is computed
    computed.clear()
    calls = {"n": 0}

    def cancel_after_first() -> bool:
        calls["n"] += 1
        return calls["n"] > 1

    with pytest.raises(JobCancelled):
        run_sweep(SweepSpec(base=base, grid=grid | {"magnet_height_m": [0.007, 0.009]},
                            force_model="physics"), cancel=cancel_after_first)  # fmt: skip
    assert len(computed) == 1


def test_grade_axis_takes_br_at_the_base_temperature_and_force_follows_br_squared():
    from magsea.core.element import element_torque
    from magsea.core.grades import get_grade

    base = get_preset("okken2021-prototype-physics").replace(operating_temperature_c=60.0)
    rows = run_sweep(SweepSpec(base=base, grid={"grade": ["N52", "N42SH"]},
                               force_model="physics")).rows  # fmt: skip
    br = [get_grade(g).remanence_at_t(60.0) for g in ("N52", "N42SH")]
    assert [r["remanence_t"] for r in rows] == pytest.approx(br)
    ratio = rows[1]["torque_range_nm"] / rows[0]["torque_range_nm"]
    assert ratio == pytest.approx((br[1] / br[0]) ** 2, rel=1e-6)
    # and the N52 row is the design's own element model at 60 C
    tau, _ = element_torque(base, base.free_travel_rad)
    assert rows[0]["torque_range_nm"] == pytest.approx(float(tau), rel=2e-3)


# -- the scaled model says when it is not to be trusted ----------------------------------
def test_similar_magnets_get_no_force_model_note():
    base = _eq2_physics_base()
    # every length of the magnets doubles (R2 and h with Eq 2 sizing), or they stay
    for grid in ({"outer_radius_m": [0.12], "magnet_height_m": [0.024]}, {"n_arms": [2, 3]}):
        result = run_sweep(SweepSpec(base=base, grid=grid, force_model="scaled"))
        assert all(r["feasible"] for r in result.rows), grid
        assert [r["force_model_note"] for r in result.rows] == [""] * len(result.rows)
        assert result.warnings == [] and result.to_dict()["warnings"] == []


def test_eq2_sized_radius_sweep_flags_the_designs_the_scaled_model_gets_wrong():
    base = get_preset("okken2021-prototype-physics")
    grid = {"outer_radius_m": [0.06, 0.09, 0.25]}
    result = run_sweep(SweepSpec(base=base, grid=grid, force_model="scaled"))
    physics = run_sweep(SweepSpec(base=base, grid=grid, force_model="physics")).rows
    notes = [r["force_model_note"] for r in result.rows]
    # R2 = 60 mm: Eq 2 gives a 12.15 mm magnet for the 12 mm base, within the tolerance
    assert notes[0] == "" and notes[1] and notes[2] and "physics" in notes[1]
    for s, p, note in zip(result.rows, physics, notes, strict=True):
        k0_error = abs(s["base_stiffness_nm_per_rad"] / p["base_stiffness_nm_per_rad"] - 1)
        assert (k0_error > 0.1) == bool(note), (s["outer_radius_m"], k0_error)
        assert p["force_model_note"] == ""
    (warning,) = result.warnings
    assert "2 of 3 designs" in warning and "'physics'" in warning
    assert result.to_dict()["warnings"] == [warning]
    assert "force_model_note" in result.to_csv().splitlines()[0]


def test_similarity_tolerance_separates_slightly_and_clearly_different_magnets():
    from magsea.core.sweep import SIMILARITY_TOLERANCE

    base = get_preset("okken2021-prototype-physics")
    h0 = base.magnet_height_m
    heights = [h0 * (1 - 0.8 * SIMILARITY_TOLERANCE), h0 * (1 - 1.25 * SIMILARITY_TOLERANCE)]
    rows = run_sweep(SweepSpec(base=base, grid={"magnet_height_m": heights})).rows
    assert [bool(r["force_model_note"]) for r in rows] == [False, True]
