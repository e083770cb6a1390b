"""Design synthesis: from a requirement set and one to three objectives to a Pareto front.

Okken (2021) iterated N, alpha, R2 and the magnet sizes by hand until Table 2.2 passed.
:func:`optimize` searches that space with a multi-objective evolutionary algorithm:

- **Variables** (:class:`OptimizeSpec`): the number of arms ``n_arms`` (integer), the
  free travel ``free_travel_rad``, the inner radius ``inner_radius_m``, the magnet
  (``magnet_sizes="catalogue"``: one of :data:`STANDARD_MAGNETS`, standard NdFeB blocks in
  both orientations, the radial length fixing ``R2 = R1 + b``; ``"free"``: the outer
  radius ``outer_radius_m``, the width ``magnet_width_m`` and height ``magnet_height_m``
  as continuous variables), the grade (categorical, :mod:`magsea.core.grades`), the
  magnet type (categorical, box or arc) and the face set-back ``face_setback_m``.
  Every other field comes from the base design (rim, axial margin, hub material, ...).
- **Constraints**: every requirement of the set, and the geometry (Eq 1: beta > 0;
  Eq 2: the magnet fits its wedge with the set-back; R2 > R1), as normalised violations
  ``g <= 0`` with their magnitude (``(bound - value) / |bound|``), never as penalties on
  the objectives: pymoo's constrained dominance prefers a feasible design to any
  infeasible one and, among infeasible ones, the smaller total violation. A design
  whose geometry does not close has no metrics; each requirement counts as violated
  by 1 (its whole bound) on top of the geometric violation. The demagnetisation margin
  (when the set bounds it) is computed for the designs that pass everything else; the
  others carry a null margin and verdict (not checked) and count as violating it by 1.
- **Objectives**: ``min:`` or ``max:`` of any metric of a sweep row
  (:data:`OBJECTIVE_METRICS`), e.g. ``min:element_mass_kg``, ``max:torque_range_nm``.
- **Evaluation**: each generation's designs are evaluated in chunks through an
  ``executor`` (anything with ``submit(fn, *args)``, as :func:`magsea.core.sweep.run_sweep`
  takes; by default in the calling thread), with the sweep's vectorised slice model
  (:func:`magsea.core.sweep.evaluate_columns`). Force model ``"physics"`` (default):
  one Magpylib pair-force curve per distinct magnet size, computed once and kept for
  the whole run (a catalogue has a few dozen sizes: about half a second in all);
  ``"scaled"``: the base design's curve carried over by the similarity law, fast but off
  by tens of percent for magnets not similar to the base magnet (which an optimiser
  seeks out: each such design carries the sweep's ``force_model_note``).
- **3-D check** of the final front (``check_3d`` designs, the best of each objective
  first): the torque at the stop and the stiffness at rest and at the stop from the 3-D
  model (:mod:`magsea.core.element3d`, every magnet pair), against the requirements.

Why pymoo: it is the maintained Python library of evolutionary multi-objective
optimisation (NSGA-II/III, constrained dominance, mixed-variable operators, seeded
``numpy.random.Generator`` state, ask-and-tell runs). Which algorithm: NSGA-II for two
or three objectives (its crowding distance still spreads three objectives well; NSGA-III
pays off from about four), a single-objective genetic algorithm for one, both with
pymoo's mixed-variable machinery: SBX crossover and polynomial mutation on the reals,
the same with rounding on the integer, uniform crossover and random re-draw on the
categorical variables, and duplicate elimination on the whole design. The seed fixes
the run: the same spec, seed and budget give the same front.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from magsea.core.element import MAX_ARMS, MIN_ARMS, ElementDesign
from magsea.core.encoding import plain
from magsea.core.grades import GRADE_NAMES, get_grade
from magsea.core.magnets import ForceCurve
from magsea.core.requirements import (
    METRIC_UNITS,
    THESIS_TABLE_2_2,
    Requirement,
    RequirementSet,
    requirement_set_named,
)
from magsea.core.sweep import (
    _METRIC_COLUMNS,
    SCALED_NOT_SIMILAR_NOTE,
    Executor,
    ForceModel,
    InlineExecutor,
    SharingExecutor,
    SizeKey,
    _base_remanence,
    _cancel_check,
    _curves_of,
    _model_width,
    _physics_curve,
    _reference_size,
    _size_keys,
    evaluate_columns,
)
from magsea.errors import InputError, JobCancelled, input_error

Sense = Literal["min", "max"]
MagnetSizes = Literal["catalogue", "free"]

#: Metrics an objective may name (the numeric metrics of a sweep row).
OBJECTIVE_METRICS: tuple[str, ...] = ("free_travel_rad", *_METRIC_COLUMNS)
#: Metrics of the requirement sets the evaluation computes for every design (the sweep's
#: metrics, and the demagnetisation margin, computed per design when a set bounds it).
REQUIREMENT_METRICS: tuple[str, ...] = (*OBJECTIVE_METRICS, "demagnetisation_margin")

#: Standard NdFeB blocks (mm: thickness along the magnetisation x the two other sides),
#: sizes sold by the common catalogues; each is used in both orientations (radial length
#: and height swapped). The prototype's 12 x 30 x 12 mm block is one of them.
STANDARD_BLOCKS_MM: tuple[tuple[float, float, float], ...] = (
    (2, 10, 5), (2, 20, 10), (3, 10, 10), (3, 20, 10), (3, 30, 10), (4, 20, 10),
    (5, 10, 10), (5, 15, 5), (5, 20, 10), (5, 25, 10), (5, 30, 10), (5, 40, 10),
    (6, 25, 12), (8, 20, 8), (10, 20, 10), (10, 20, 20), (10, 30, 10), (10, 40, 10),
    (10, 40, 20), (12, 30, 12), (15, 30, 10), (20, 40, 10),
)  # fmt: skip


def _magnet_label(a: float, b: float, h: float) -> str:
    return f"{a * 1e3:g}x{b * 1e3:g}x{h * 1e3:g}"


def _standard_magnets() -> dict[str, tuple[float, float, float]]:
    out: dict[str, tuple[float, float, float]] = {}
    for a, l1, l2 in STANDARD_BLOCKS_MM:
        for b, h in ((l1, l2), (l2, l1)):
            size = (a * 1e-3, b * 1e-3, h * 1e-3)
            out.setdefault(_magnet_label(*size), size)
    return out


#: The catalogue: label ``"a x b x h"`` (mm; a along the magnetisation, b radial, h axial)
#: -> ``(a, b, h)`` in m.
STANDARD_MAGNETS: dict[str, tuple[float, float, float]] = _standard_magnets()

#: Variables with a numeric range, and their default range (SI units). R1 and R2 up to
#: what a 132 mm disc holds; the set-back from 1 mm, the thinnest printed wall that holds
#: a magnet (the prototype's fitted set-back is 1.84 mm).
DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "n_arms": (2, 8),
    "free_travel_rad": (0.05, 0.35),
    "inner_radius_m": (0.010, 0.060),
    "outer_radius_m": (0.020, 0.090),
    "magnet_width_m": (0.002, 0.020),
    "magnet_height_m": (0.003, 0.030),
    "face_setback_m": (0.001, 0.003),
}
#: Absolute limits of each range (what a design can hold at all).
RANGE_LIMITS: dict[str, tuple[float, float]] = {
    "n_arms": (MIN_ARMS, MAX_ARMS),
    "free_travel_rad": (1e-4, math.pi / 2),
    "inner_radius_m": (0.002, 1.0),
    "outer_radius_m": (0.004, 2.0),
    "magnet_width_m": (1e-4, 0.2),
    "magnet_height_m": (1e-4, 0.5),
    "face_setback_m": (0.0, 0.05),
}
#: The variables of each magnet-size mode that have a range.
_RANGED: dict[str, tuple[str, ...]] = {
    "catalogue": ("n_arms", "free_travel_rad", "inner_radius_m", "face_setback_m"),
    "free": (
        "n_arms", "free_travel_rad", "inner_radius_m", "outer_radius_m", "magnet_width_m",
        "magnet_height_m", "face_setback_m",
    ),
}  # fmt: skip
MAX_BUDGET = 200_000
MAX_OBJECTIVES = 3
#: Allowed ranges of the integer settings (the budget: from the population to MAX_BUDGET).
INT_LIMITS: dict[str, tuple[int, int]] = {
    "population": (4, 1000),
    "seed": (0, 2**32 - 1),
    "points": (11, 2001),
    "check_3d": (0, 50),
}
#: Relative tolerance of the geometric constraints written as strict inequalities.
_STRICT = 1e-9
#: Objective value of a design without metrics (its geometry does not close).
_NO_VALUE = 1e30


@dataclass(frozen=True)
class Objective:
    """Minimise or maximise one metric.

    Examples
    --------
    >>> Objective.parse("max:torque_range_nm")
    Objective(metric='torque_range_nm', sense='max')
    """

    metric: str
    sense: Sense = "min"

    def __post_init__(self) -> None:
        if self.metric not in OBJECTIVE_METRICS:
            raise input_error(
                "objective", f"name a metric ({', '.join(OBJECTIVE_METRICS)})", self.metric,
                allowed=", ".join(OBJECTIVE_METRICS),
            )  # fmt: skip
        if self.sense not in ("min", "max"):
            raise input_error("objective", "begin with 'min:' or 'max:'", self.sense)

    @classmethod
    def parse(cls, text: str) -> Objective:
        """``"min:element_mass_kg"`` or ``"max:torque_range_nm"``."""
        sense, sep, metric = str(text).partition(":")
        if not sep or sense not in ("min", "max"):
            raise input_error(
                "objective", "look like min:METRIC or max:METRIC", text,
                allowed="min:METRIC, max:METRIC",
            )  # fmt: skip
        return cls(metric=metric.strip(), sense=sense)  # type: ignore[arg-type]

    @property
    def text(self) -> str:
        """``"sense:metric"``."""
        return f"{self.sense}:{self.metric}"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict with the metric's unit."""
        return {"metric": self.metric, "sense": self.sense, "unit": METRIC_UNITS.get(self.metric)}


@dataclass(frozen=True)
class OptimizeSpec:
    """What to optimise.

    Parameters
    ----------
    base : ElementDesign
        Every field that is not a variable (rim, axial margin, hub material, temperature,
        hardware mass, ...), and the base force curve of the ``scaled`` model.
    objectives : sequence of Objective
        One to three.
    requirements : RequirementSet, optional
        The constraints; default Okken (2021), Table 2.2.
    ranges : mapping of str to (low, high), optional
        Overrides of :data:`DEFAULT_RANGES` (only the variables of the size mode).
    magnet_sizes : {"catalogue", "free"}, optional
    magnets : sequence of str, optional
        Catalogue labels to choose from (default all of :data:`STANDARD_MAGNETS`).
    grades : sequence of str, optional
        Grades to choose from (default every grade).
    magnet_types : sequence of str, optional
        Default ``("box",)``; arc magnets are made to order and their physics curve is
        the sweep's box approximation (one curve per design).
    force_model : {"physics", "scaled"}, optional
    budget : int, optional
        Evaluations (the last generation is completed, so up to one population more).
    population : int, optional
        Designs per generation.
    seed : int, optional
    points : int, optional
        Deflection points per torque curve.
    check_3d : int, optional
        Front designs checked with the 3-D model (0 for none).
    """

    base: ElementDesign
    objectives: tuple[Objective, ...]
    requirements: RequirementSet = THESIS_TABLE_2_2
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    magnet_sizes: MagnetSizes = "catalogue"
    magnets: tuple[str, ...] = tuple(STANDARD_MAGNETS)
    grades: tuple[str, ...] = GRADE_NAMES
    magnet_types: tuple[str, ...] = ("box",)
    force_model: ForceModel = "physics"
    budget: int = 2000
    population: int = 40
    seed: int = 0
    points: int = 101
    check_3d: int = 3

    def __post_init__(self) -> None:
        objectives = tuple(self.objectives)
        object.__setattr__(self, "objectives", objectives)
        if not 1 <= len(objectives) <= MAX_OBJECTIVES:
            raise input_error("objectives", f"number 1 to {MAX_OBJECTIVES}", len(objectives))
        if len({o.metric for o in objectives}) != len(objectives):
            raise input_error("objectives", "name each metric once", [o.text for o in objectives])
        if self.magnet_sizes not in ("catalogue", "free"):
            raise input_error("magnet_sizes", "be 'catalogue' or 'free'", self.magnet_sizes,
                              allowed="catalogue, free")  # fmt: skip
        if self.force_model not in ("physics", "scaled"):
            raise input_error("force_model", "be 'physics' or 'scaled'", self.force_model,
                              allowed="physics, scaled")  # fmt: skip
        for req in self.requirements.requirements:
            if req.metric not in REQUIREMENT_METRICS:
                raise input_error("requirements", "bound only metrics the optimiser computes",
                                  req.metric, allowed=", ".join(REQUIREMENT_METRICS))  # fmt: skip
        ranges = {}
        for name, pair in dict(self.ranges).items():
            if name not in _RANGED[self.magnet_sizes]:
                allowed = ", ".join(_RANGED[self.magnet_sizes])
                raise input_error("ranges", f"name only {allowed} (magnet_sizes "
                                  f"'{self.magnet_sizes}')", name, allowed=allowed)  # fmt: skip
            ranges[name] = _check_range(name, pair)
        object.__setattr__(self, "ranges", {**_defaults(self.magnet_sizes), **ranges})
        _check_choices("magnets", self.magnets, tuple(STANDARD_MAGNETS))
        _check_choices("grades", self.grades, GRADE_NAMES)
        _check_choices("magnet_types", self.magnet_types, ("box", "arc"))
        object.__setattr__(self, "magnets", tuple(self.magnets))
        object.__setattr__(self, "grades", tuple(get_grade(g).name for g in self.grades))
        object.__setattr__(self, "magnet_types", tuple(self.magnet_types))
        _check_int("population", self.population, *INT_LIMITS["population"])
        _check_int("budget", self.budget, self.population, MAX_BUDGET,
                   f" (at least one generation: the population, {self.population})")  # fmt: skip
        for name in ("seed", "points", "check_3d"):
            _check_int(name, getattr(self, name), *INT_LIMITS[name])

    @property
    def variables(self) -> tuple[str, ...]:
        """Names of the variables, in order."""
        ranged = _RANGED[self.magnet_sizes]
        sized = ("magnet",) if self.magnet_sizes == "catalogue" else ()
        return (*ranged, *sized, "grade", "magnet_type")

    @property
    def algorithm_name(self) -> str:
        """The pymoo algorithm the run uses."""
        return "NSGA-II (pymoo)" if len(self.objectives) > 1 else "GA (pymoo)"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the base design as :meth:`ElementDesign.to_dict`)."""
        return {
            "objectives": [o.text for o in self.objectives],
            "requirements": self.requirements.to_dict(),
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "magnet_sizes": self.magnet_sizes,
            "magnets": list(self.magnets),
            "grades": list(self.grades),
            "magnet_types": list(self.magnet_types),
            "force_model": self.force_model,
            "budget": self.budget,
            "population": self.population,
            "seed": self.seed,
            "points": self.points,
            "check_3d": self.check_3d,
        }


def _defaults(mode: str) -> dict[str, tuple[float, float]]:
    return {k: DEFAULT_RANGES[k] for k in _RANGED[mode]}


def _check_int(name: str, value: Any, lo: int, hi: int, why: str = "") -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise input_error(name, f"be an integer in [{lo}, {hi}]{why}", value,
                          allowed=f"[{lo}, {hi}]")  # fmt: skip


def _check_choices(name: str, values: Any, allowed: Sequence[str]) -> None:
    if isinstance(values, str) or not isinstance(values, Sequence) or not values:
        raise input_error(name, "be a non-empty list", values)
    known = {a.upper() for a in allowed}
    for v in values:
        if not isinstance(v, str) or v.upper() not in known:
            text = ", ".join(allowed)
            raise input_error(name, f"hold only {text}", v, allowed=text)


def _check_range(name: str, pair: Any) -> tuple[float, float]:
    lo_lim, hi_lim = RANGE_LIMITS[name]
    where = f"ranges.{name}"
    if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
        raise input_error(where, "be a [low, high] pair", pair)
    for v in pair:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise input_error(where, "hold finite numbers", v)
        if not lo_lim <= v <= hi_lim:
            raise input_error(where, f"lie in [{lo_lim:g}, {hi_lim:g}]", v,
                              allowed=f"[{lo_lim:g}, {hi_lim:g}]")  # fmt: skip
    lo, hi = float(pair[0]), float(pair[1])
    if lo > hi:
        raise input_error(where, f"have low <= high ({hi:g})", lo)
    if name == "n_arms" and not (lo.is_integer() and hi.is_integer()):
        raise input_error(where, "hold integers", list(pair))
    return (lo, hi)


# -- the designs of a population ------------------------------------------------------------
@dataclass(frozen=True)
class _Settings:
    """What :func:`magsea.core.sweep.evaluate_columns` needs (picklable for workers)."""

    base: ElementDesign
    points: int
    requirements: RequirementSet
    force_model: ForceModel


def _columns(spec: OptimizeSpec, xs: Sequence[Mapping[str, Any]]) -> dict[str, NDArray[Any]]:
    """Resolved geometry of each design (a sweep's columns) from the variables."""
    base = spec.base

    def col(name: str) -> NDArray[np.float64]:
        return np.asarray([float(x[name]) for x in xs], dtype=float)

    n = col("n_arms")
    alpha = col("free_travel_rad")
    r1 = col("inner_radius_m")
    if spec.magnet_sizes == "catalogue":
        sizes = np.asarray([STANDARD_MAGNETS[str(x["magnet"])] for x in xs], dtype=float)
        width, length, height = sizes[:, 0], sizes[:, 1], sizes[:, 2]
        r2 = r1 + length
    else:
        width, height, r2 = col("magnet_width_m"), col("magnet_height_m"), col("outer_radius_m")
    temperature = base.operating_temperature_c
    br = np.asarray([get_grade(str(x["grade"])).remanence_at_t(temperature) for x in xs])
    return {
        "magnet_type": np.asarray([str(x["magnet_type"]) for x in xs], dtype=object),
        "n_arms": n,
        "free_travel_rad": alpha,
        "beta_rad": np.pi / n - alpha,
        "inner_radius_m": r1,
        "outer_radius_m": r2,
        "magnet_width_m": width,
        "magnet_length_m": r2 - r1,
        "magnet_height_m": height,
        "remanence_t": br,
        "face_setback_m": col("face_setback_m"),
        # grades of one base grade share Br but not Hcj: the demagnetisation check and the
        # front's designs need the name (the sweep's evaluation ignores the column)
        "grade": np.asarray([get_grade(str(x["grade"])).name for x in xs], dtype=object),
    }


def _geometry_violations(cols: Mapping[str, NDArray[Any]]) -> NDArray[np.float64]:
    """Normalised violations (``<= 0`` when met) of Eq 1, Eq 2 and R2 > R1, shape (d, 3)."""
    n, alpha, beta = cols["n_arms"], cols["free_travel_rad"], cols["beta_rad"]
    r1, r2 = cols["inner_radius_m"], cols["outer_radius_m"]
    s, width = cols["face_setback_m"], cols["magnet_width_m"]
    wedge = alpha * n / np.pi - 1.0 + _STRICT  # beta > 0 (Eq 1)
    radii = (r1 - r2) / r2 + _STRICT  # R2 > R1
    half = np.maximum(beta, 1e-12) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        box_fit = (width + s) / (r1 * np.tan(half)) - 1.0  # Eq 2 with the set-back
        arc_fit = 2.0 * s / (r1 * np.sin(np.minimum(2.0 * half, np.pi / 2))) - 1.0 + _STRICT
    fit = np.where(cols["magnet_type"] == "box", box_fit, arc_fit)
    fit = np.where(beta > 0, np.minimum(fit, 1e6), 1.0)
    return np.column_stack([wedge, radii, fit])


def _requirement_violations(
    requirements: RequirementSet, rows: Sequence[Mapping[str, Any]]
) -> NDArray[np.float64]:
    """Normalised violation of each bound (``<= 0`` when met), shape (d, bounds).

    ``(minimum - value) / |minimum|`` and ``(value - maximum) / |maximum|``; 1 for a design
    without metrics. A design meets a bound exactly when the sweep's verdict passes it.
    """
    columns = []
    for req in requirements.requirements:
        value = np.asarray([_number(r.get(req.metric)) for r in rows], dtype=float)
        for bound, sign in ((req.minimum, 1.0), (req.maximum, -1.0)):
            if bound is None:
                continue
            scale = abs(bound) if bound else 1.0
            g = sign * (bound - value) / scale
            # exactly on the bound passes (the verdict's >=, <=): a tiny negative margin
            g = np.where(g == 0.0, -_STRICT, g)
            columns.append(np.where(np.isfinite(value), g, 1.0))
    return np.column_stack(columns) if columns else np.zeros((len(rows), 0))


def _number(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _evaluate_rows(
    settings: _Settings,
    cols: Mapping[str, NDArray[Any]],
    physics: Mapping[SizeKey, ForceCurve] | None,
    demagnetisation: Requirement | None,
) -> list[dict[str, Any]]:
    """Rows of a chunk of designs (runs in a worker): the sweep's, and the demagnetisation
    margin and verdict when the requirement set bounds it.

    The demagnetisation check (10-70 ms a design) runs for the designs that pass every
    other requirement; the others are not checked: margin and verdict null (not a
    failure found, none looked for). As a constraint the missing margin counts as violated
    by 1, the same for all of them, so it does not change their order; they fail the set
    anyway (``all_passed`` false).
    """
    rows = evaluate_columns(settings, cols, physics)
    if demagnetisation is None:
        return rows
    from magsea.core.demag import demagnetisation_check

    for j, row in enumerate(rows):
        if not row["all_passed"]:
            row["demagnetisation_margin"] = None
            row["pass_demagnetisation_margin"] = None  # not checked
            continue
        design = _design(settings, {k: v[j] for k, v in cols.items()}, physics)
        margin = demagnetisation_check(design).margin
        ok = math.isfinite(margin)
        if demagnetisation.minimum is not None:
            ok = ok and margin >= demagnetisation.minimum
        if demagnetisation.maximum is not None:
            ok = ok and margin <= demagnetisation.maximum
        row["demagnetisation_margin"] = margin if math.isfinite(margin) else None
        row["pass_demagnetisation_margin"] = ok
        row["all_passed"] = ok
    return rows


def _design(
    settings: _Settings,
    g: Mapping[str, Any],
    physics: Mapping[SizeKey, ForceCurve] | None,
    grade: str | None = None,
) -> ElementDesign:
    """The :class:`ElementDesign` of one resolved design, with the force curve the model used.

    Physics: the Magpylib curve of its magnet size at 1 T (the design's grade sets
    ``Br^2``). Scaled: the base curve carried over as the sweep does, its gaps times
    ``s_a`` and its forces times the facing-area ratio (the grade's ``Br^2`` through the
    design's force factor).
    """
    base = settings.base
    one = {k: np.asarray([v]) for k, v in g.items()}
    if grade is None:
        grade = str(g["grade"]) if "grade" in g else _grade_for(base, float(g["remanence_t"]))
    if settings.force_model == "physics":
        assert physics is not None
        curve = physics[_size_keys(one)[0]]
    else:
        a0, b0, h0 = _reference_size(base.force_curve, base)
        s_a = float(_model_width(one)[0]) / a0
        area = float(g["magnet_length_m"]) * float(g["magnet_height_m"]) / (b0 * h0)
        fc = base.force_curve
        grade_obj = get_grade(grade)
        dt = base.operating_temperature_c - 20.0
        # a data curve: the design's force factor is only the temperature factor of its
        # grade, so the remanence ratio of the similarity law is in the scale
        temperature = (1.0 + grade_obj.br_temperature_coefficient_per_k * dt) ** 2
        ratio = (float(g["remanence_t"]) / _base_remanence(base)) ** 2
        size = (
            float(g["magnet_width_m"]),
            float(g["magnet_length_m"]),
            float(g["magnet_height_m"]),
        )
        curve = ForceCurve(
            gaps_m=fc.gaps_m * s_a,
            forces_n=fc.forces_n,
            source="points",
            label=f"{fc.label or 'base curve'}, scaled by the similarity law to "
            f"{_magnet_label(*size)} mm",
            scale=fc.scale * base.force_factor * area * ratio / temperature,
            # the base magnet scaled by s_a, at J0 / s_a: the dipole tail beyond the last gap
            # is then the base tail at x / s_a times the scale, as in the sweep (an
            # equivalent magnet for the tail, not the design's: that is in the label)
            magnet_size_m=(a0 * s_a, b0 * s_a, h0 * s_a),
            remanence_t=None if fc.remanence_t is None else fc.remanence_t / s_a,
            extension=fc.extension,
        )
    return base.replace(
        force_curve=curve,
        magnet_type=str(g["magnet_type"]),
        n_arms=int(g["n_arms"]),
        free_travel_rad=float(g["free_travel_rad"]),
        inner_radius_m=float(g["inner_radius_m"]),
        outer_radius_m=float(g["outer_radius_m"]),
        magnet_width_m=float(g["magnet_width_m"]),
        magnet_height_m=float(g["magnet_height_m"]),
        face_setback_m=float(g["face_setback_m"]),
        magnet_grade=grade,
    )


def _grade_for(base: ElementDesign, remanence_t: float) -> str:
    temperature = base.operating_temperature_c
    for name in GRADE_NAMES:
        if abs(get_grade(name).remanence_at_t(temperature) - remanence_t) < 1e-12:
            return name
    return base.magnet_grade  # pragma: no cover - remanence always comes from a grade


# -- the evaluator --------------------------------------------------------------------------
class _Evaluator:
    """Evaluates populations: geometry, force curves (cached), chunks through the executor."""

    def __init__(
        self,
        spec: OptimizeSpec,
        executor: Executor,
        chunk_size: int,
        cancelled: Callable[[], bool],
        progress: Callable[[float], None] | None,
    ) -> None:
        self.spec = spec
        demag = [r for r in spec.requirements.requirements if r.metric == "demagnetisation_margin"]
        self.demagnetisation = demag[0] if demag else None
        slice_reqs = tuple(
            r for r in spec.requirements.requirements if r.metric != "demagnetisation_margin"
        )
        self.settings = _Settings(
            base=spec.base,
            points=spec.points,
            requirements=RequirementSet(spec.requirements.name, slice_reqs),
            force_model=spec.force_model,
        )
        self.executor = executor
        self.chunk_size = chunk_size
        self.cancelled = cancelled
        self.progress = progress
        self.curves: dict[SizeKey, ForceCurve] = {}
        #: the executor's handles of the curves it holds (SharingExecutor.share)
        self.shared: dict[SizeKey, Any] = {}
        self.evaluations = 0
        self.first_passing: int | None = None
        r = spec.ranges
        if spec.magnet_sizes == "catalogue":
            longest = max(STANDARD_MAGNETS[m][1] for m in spec.magnets)
            r2_max = r["inner_radius_m"][1] + longest
        else:
            r2_max = r["outer_radius_m"][1]
        alpha_max = min(r["free_travel_rad"][1], math.pi / 2)
        #: every curve reaches the largest gap a design of the ranges can have
        self.reach_m = 2.0 * r2_max * math.sin(alpha_max) + 2.0 * r["face_setback_m"][1]

    def check_cancel(self) -> None:
        if self.cancelled():
            raise JobCancelled("The optimisation was cancelled.", field="optimisation")

    def _ensure_curves(self, cols: Mapping[str, NDArray[Any]], feasible: NDArray[np.bool_]) -> None:
        if self.spec.force_model != "physics":
            return
        keys = _size_keys(cols)
        if isinstance(self.executor, InlineExecutor):
            for j in np.flatnonzero(feasible):
                if keys[j] not in self.curves:
                    self.check_cancel()
                    self.curves[keys[j]] = _physics_curve(keys[j], self.reach_m)
            return
        # elsewhere: the new sizes are computed there, a few a task, and (an executor
        # that can) each is placed with the workers once; chunks then carry its handle
        missing = {keys[j]: self.reach_m for j in np.flatnonzero(feasible)}
        missing = {k: v for k, v in missing.items() if k not in self.curves}
        if not missing:
            return
        self.check_cancel()
        new = _curves_of(missing, progress=None, cancel=self.cancelled, executor=self.executor)
        self.curves.update(new)
        if isinstance(self.executor, SharingExecutor):
            handles = self.executor.share_many(list(new.values()))
            self.shared.update(zip(new, handles, strict=True))

    def rows(self, xs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
        """Rows of designs given by their variables, in order (cancellable)."""
        self.check_cancel()
        cols = _columns(self.spec, xs)
        feasible = np.all(_geometry_violations(cols) <= 0, axis=1)
        self._ensure_curves(cols, feasible)
        keys = _size_keys(cols) if self.spec.force_model == "physics" else []
        futures: list[cf.Future[Any]] = []
        for start in range(0, len(xs), self.chunk_size):
            part = {k: v[start : start + self.chunk_size] for k, v in cols.items()}
            physics = None
            if keys:
                wanted = {keys[j] for j in range(start, min(start + self.chunk_size, len(xs)))}
                physics = {
                    k: self.shared.get(k, self.curves[k]) for k in wanted if k in self.curves
                }
            futures.append(
                self.executor.submit(
                    _evaluate_rows, self.settings, part, physics, self.demagnetisation
                )
            )
        rows: list[dict[str, Any]] = []
        for future in futures:
            if self.cancelled():
                for f in futures:
                    f.cancel()
                self.check_cancel()
            rows.extend(future.result())
        for x, row in zip(xs, rows, strict=True):
            row.update(_variable_columns(self.spec, x))
            self.evaluations += 1
            row["evaluation"] = self.evaluations
            if self.first_passing is None and row["all_passed"]:
                self.first_passing = self.evaluations
        return rows

    def objectives(self, rows: Sequence[Mapping[str, Any]]) -> NDArray[np.float64]:
        """Objective values to minimise, shape (d, objectives)."""
        out = np.empty((len(rows), len(self.spec.objectives)))
        for i, obj in enumerate(self.spec.objectives):
            value = np.asarray([_number(r.get(obj.metric)) for r in rows], dtype=float)
            value = value if obj.sense == "min" else -value
            out[:, i] = np.where(np.isfinite(value), value, _NO_VALUE)
        return out

    def constraints(
        self, xs: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]
    ) -> NDArray[np.float64]:
        """Normalised constraint values (``<= 0`` when met), shape (d, constraints)."""
        geometry = _geometry_violations(_columns(self.spec, xs))
        reqs = _requirement_violations(self.spec.requirements, rows)
        feasible = np.asarray([bool(r["feasible"]) for r in rows])
        # the sweep's checks are the reference: a design it refuses is infeasible here too
        refused = ~feasible & np.all(geometry <= 0, axis=1)
        geometry[refused, 2] = _STRICT
        return np.column_stack([geometry, reqs])


def _variable_columns(spec: OptimizeSpec, x: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"grade": str(x["grade"]), "face_setback_m": float(x["face_setback_m"])}
    if spec.magnet_sizes == "catalogue":
        out["magnet"] = str(x["magnet"])
    return out


def _variables(spec: OptimizeSpec) -> dict[str, Any]:
    from pymoo.core.variable import Choice, Integer, Real

    out: dict[str, Any] = {}
    for name in _RANGED[spec.magnet_sizes]:
        lo, hi = spec.ranges[name]
        out[name] = (
            Integer(bounds=(int(lo), int(hi))) if name == "n_arms" else Real(bounds=(lo, hi))
        )
    if spec.magnet_sizes == "catalogue":
        out["magnet"] = Choice(options=list(spec.magnets))
    out["grade"] = Choice(options=list(spec.grades))
    out["magnet_type"] = Choice(options=list(spec.magnet_types))
    return out


def _problem(spec: OptimizeSpec, evaluator: _Evaluator, archive: list[dict[str, Any]]) -> Any:
    from pymoo.core.problem import Problem

    n_constraints = 3 + sum(
        (r.minimum is not None) + (r.maximum is not None) for r in spec.requirements.requirements
    )

    class DesignProblem(Problem):
        def __init__(self) -> None:
            super().__init__(
                vars=_variables(spec), n_obj=len(spec.objectives), n_ieq_constr=n_constraints
            )

        def _evaluate(self, X: Any, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            xs = [dict(x) for x in X]
            rows = evaluator.rows(xs)
            archive.extend(rows)
            out["F"] = evaluator.objectives(rows)
            out["G"] = evaluator.constraints(xs, rows)
            if evaluator.progress is not None:
                evaluator.progress(min(0.95, 0.95 * evaluator.evaluations / spec.budget))

    return DesignProblem()


def _minimum_inner_radius(spec: OptimizeSpec, x: Mapping[str, Any]) -> float:
    """The smallest R1 at which a design's magnet fits its wedge (Eq 2 with the set-back)."""
    beta = math.pi / float(x["n_arms"]) - float(x["free_travel_rad"])
    if beta <= 0:
        return math.inf
    s = float(x["face_setback_m"])
    if str(x["magnet_type"]) == "arc":
        return 2.0 * s / math.sin(min(beta, math.pi / 2)) * (1.0 + 1e-6)
    if spec.magnet_sizes == "catalogue":
        width = STANDARD_MAGNETS[str(x["magnet"])][0]
    else:
        width = float(x["magnet_width_m"])
    return (width + s) / math.tan(beta / 2.0) * (1.0 + 1e-9)


def _repair(spec: OptimizeSpec) -> Any:
    """A pymoo repair: R1 raised to the smallest radius the magnet fits (Eq 2), within its
    range, so that the search spends no evaluations on magnets that cannot be mounted."""
    from pymoo.core.repair import Repair

    r1_hi = spec.ranges["inner_radius_m"][1]

    class FitMagnets(Repair):
        def _do(self, problem: Any, X: Any, **kwargs: Any) -> Any:
            for x in X:
                need = _minimum_inner_radius(spec, x)
                if float(x["inner_radius_m"]) < need <= r1_hi:
                    x["inner_radius_m"] = need
            return X

    return FitMagnets()


def _algorithm(spec: OptimizeSpec) -> Any:
    from pymoo.algorithms.moo.nsga2 import NSGA2, binary_tournament
    from pymoo.core.mixed import (
        MixedVariableDuplicateElimination,
        MixedVariableGA,
        MixedVariableMating,
        MixedVariableSampling,
    )
    from pymoo.operators.selection.tournament import TournamentSelection

    duplicates = MixedVariableDuplicateElimination()
    repair = _repair(spec)
    if len(spec.objectives) == 1:
        return MixedVariableGA(
            pop_size=spec.population,
            mating=MixedVariableMating(eliminate_duplicates=duplicates, repair=repair),
            eliminate_duplicates=duplicates,
            repair=repair,
        )
    return NSGA2(
        pop_size=spec.population,
        sampling=MixedVariableSampling(),
        mating=MixedVariableMating(
            selection=TournamentSelection(func_comp=binary_tournament),
            eliminate_duplicates=duplicates,
            repair=repair,
        ),
        eliminate_duplicates=duplicates,
        repair=repair,
    )


# -- the run ----------------------------------------------------------------------------------
@dataclass
class OptimizeResult:
    """A finished optimisation.

    Attributes
    ----------
    spec : OptimizeSpec
    front : list of dict
        The Pareto front of every evaluated design that passes every requirement, sorted by
        the first objective: ``row`` (the sweep row: parameters, metrics, verdicts, and the
        variables ``grade``, ``magnet``, ``face_setback_m``), ``objectives`` (metric ->
        value), ``design`` (an :meth:`ElementDesign.to_dict` with the force curve the model
        used, to open on the Design page), ``check_3d`` (None, or the 3-D check).
    best : dict
        Objective text (``"min:element_mass_kg"``) -> index into ``front`` of the best
        design for that objective alone.
    closest : dict or None
        When no design passes: the row with the smallest total constraint violation.
    evaluations : int
        Designs evaluated.
    generations : int
    first_passing_evaluation : int or None
        The evaluation at which the first design passing every requirement appeared.
    history : list of dict
        Per generation: ``evaluations``, ``passing`` (designs so far that pass), ``best``
        (objective text -> best value so far among them).
    curves_computed : int
        Physics force curves computed (one per magnet size).
    warnings : list of str
    algorithm : str
        What searched: the pymoo algorithm, or ``"random search"``.
    """

    spec: OptimizeSpec
    front: list[dict[str, Any]]
    best: dict[str, int]
    closest: dict[str, Any] | None
    evaluations: int
    generations: int
    first_passing_evaluation: int | None
    history: list[dict[str, Any]]
    curves_computed: int
    warnings: list[str]
    algorithm: str = ""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite numbers become None)."""
        return plain(
            {
                "spec": self.spec.to_dict(),
                "algorithm": self.algorithm or self.spec.algorithm_name,
                "objectives": [o.to_dict() for o in self.spec.objectives],
                "front": self.front,
                "best": self.best,
                "closest": self.closest,
                "evaluations": self.evaluations,
                "generations": self.generations,
                "first_passing_evaluation": self.first_passing_evaluation,
                "history": self.history,
                "curves_computed": self.curves_computed,
                "warnings": self.warnings,
                "assumptions": ASSUMPTIONS,
            }
        )


#: What the results rest on, stated with every result.
ASSUMPTIONS = (
    "Slice model of the sweeps (magsea.core.sweep) for every design: force model 'physics' "
    "= one Magpylib pair-force curve per magnet size (rigid magnets at Br of the grade at "
    "the base design's temperature); 'scaled' = the base curve by the similarity law. Arc "
    "magnets use the sweep's box approximation (mean tangential width). Every field that is "
    "not a variable (rim, axial margin, hub material and fill, hardware) is the base "
    "design's. Requirements and geometry are constraints (constrained dominance), not "
    "penalties. The 3-D check computes the torque at the stop and the stiffness at rest "
    "and at the stop with every magnet pair (magsea.core.element3d)."
)


def optimize(
    spec: OptimizeSpec,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: threading.Event | Callable[[], bool] | None = None,
    executor: Executor | None = None,
    chunk_size: int = 256,
) -> OptimizeResult:
    """Search the design space for the Pareto front of the objectives under the requirements.

    Parameters
    ----------
    spec : OptimizeSpec
    progress : callable, optional
        Called with the fraction done (0..1) after each generation and at the end.
    cancel : threading.Event or callable, optional
        When set (or returning True), raises :class:`~magsea.errors.JobCancelled`; checked
        before each generation, between chunks and between magnet sizes.
    executor : Executor, optional
        Where chunks of designs are evaluated (anything with ``submit(fn, *args)``, e.g. a
        process pool or a Dask client's executor); default: the calling thread.
    chunk_size : int, optional
        Designs per chunk.

    Returns
    -------
    OptimizeResult

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = OptimizeSpec(base=get_preset("okken2021-prototype-physics"),
    ...     objectives=(Objective.parse("min:element_mass_kg"),), budget=40, population=20,
    ...     check_3d=0)
    >>> result = optimize(spec)
    >>> result.evaluations, result.spec.algorithm_name
    (40, 'GA (pymoo)')
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2  # noqa: F401  (imports pymoo's config)
    from pymoo.config import Config

    Config.warnings["not_compiled"] = False
    if not 1 <= chunk_size <= 100_000:
        raise input_error("chunk_size", "lie in [1, 100000]", chunk_size)
    cancelled = _cancel_check(cancel)
    evaluator = _Evaluator(spec, executor or InlineExecutor(), chunk_size, cancelled, progress)
    archive: list[dict[str, Any]] = []
    problem = _problem(spec, evaluator, archive)
    algorithm = _algorithm(spec)
    algorithm.setup(problem, termination=("n_eval", spec.budget), seed=spec.seed, verbose=False)
    history = _History(spec, archive, evaluator)
    while algorithm.has_next():
        evaluator.check_cancel()
        algorithm.next()
        history.update()
    return _finish(spec, evaluator, archive, history, progress, spec.algorithm_name)


def random_search(
    spec: OptimizeSpec,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: threading.Event | Callable[[], bool] | None = None,
    executor: Executor | None = None,
    chunk_size: int = 256,
) -> OptimizeResult:
    """The baseline of :func:`optimize`: ``spec.budget`` designs drawn at random.

    Uniform over the same variables (pymoo's mixed-variable sampling with the seed's
    generator), with the same repair (R1 raised until the magnet fits), evaluated in
    batches of ``spec.population`` by the same evaluator; the front, best designs and
    3-D checks are taken as :func:`optimize` takes them. Parameters as :func:`optimize`.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = OptimizeSpec(base=get_preset("okken2021-prototype-physics"),
    ...     objectives=(Objective.parse("min:element_mass_kg"),), budget=40, population=20,
    ...     check_3d=0)
    >>> random_search(spec).evaluations
    40
    """
    from pymoo.core.mixed import MixedVariableSampling

    if not 1 <= chunk_size <= 100_000:
        raise input_error("chunk_size", "lie in [1, 100000]", chunk_size)
    evaluator = _Evaluator(
        spec, executor or InlineExecutor(), chunk_size, _cancel_check(cancel), progress
    )
    archive: list[dict[str, Any]] = []
    problem = _problem(spec, evaluator, archive)
    sampling, repair = MixedVariableSampling(), _repair(spec)
    rng = np.random.default_rng(spec.seed)
    history = _History(spec, archive, evaluator)
    while evaluator.evaluations < spec.budget:
        evaluator.check_cancel()
        count = min(spec.population, spec.budget - evaluator.evaluations)
        pop = repair.do(problem, sampling.do(problem, count, random_state=rng))
        problem.evaluate(pop.get("X"), return_values_of=["F", "G"])
        history.update()
    return _finish(spec, evaluator, archive, history, progress, "random search")


class _History:
    """Per generation: evaluations so far, designs passing so far, best value per objective."""

    def __init__(
        self, spec: OptimizeSpec, archive: list[dict[str, Any]], evaluator: _Evaluator
    ) -> None:
        self.spec, self.archive, self.evaluator = spec, archive, evaluator
        self.entries: list[dict[str, Any]] = []
        self.best: dict[str, float] = {}
        self.passing = 0
        self.seen = 0

    def update(self) -> None:
        for row in self.archive[self.seen :]:
            if not row["all_passed"]:
                continue
            self.passing += 1
            for obj in self.spec.objectives:
                value = float(row[obj.metric])
                old = self.best.get(obj.text)
                if old is None or (value < old if obj.sense == "min" else value > old):
                    self.best[obj.text] = value
        self.seen = len(self.archive)
        self.entries.append(
            {
                "evaluations": self.evaluator.evaluations,
                "passing": self.passing,
                "best": dict(self.best),
            }
        )


def _finish(
    spec: OptimizeSpec,
    evaluator: _Evaluator,
    archive: Sequence[dict[str, Any]],
    history: _History,
    progress: Callable[[float], None] | None,
    algorithm: str,
) -> OptimizeResult:
    evaluator.check_cancel()
    front, best, closest = _front(spec, evaluator, archive)
    if spec.check_3d:
        order = sorted(set(best.values()), key=list(best.values()).index)
        order += [i for i in range(len(front)) if i not in order]
        for i in order[: spec.check_3d]:
            evaluator.check_cancel()
            front[i]["check_3d"] = check_3d(
                ElementDesign.from_dict(front[i]["design"]), spec.requirements, front[i]["row"]
            )
    if progress is not None:
        progress(1.0)
    return OptimizeResult(
        spec=spec,
        front=front,
        best=best,
        closest=closest,
        evaluations=evaluator.evaluations,
        generations=len(history.entries),
        first_passing_evaluation=evaluator.first_passing,
        history=history.entries,
        curves_computed=len(evaluator.curves),
        warnings=_warnings(spec, front, closest),
        algorithm=algorithm,
    )


def _front(
    spec: OptimizeSpec, evaluator: _Evaluator, archive: Sequence[dict[str, Any]]
) -> tuple[list[dict[str, Any]], dict[str, int], dict[str, Any] | None]:
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    unique: dict[tuple[Any, ...], dict[str, Any]] = {}
    for row in archive:
        if row["all_passed"]:
            key = tuple(_key_value(row[c]) for c in (*_IDENTITY, *_variable_columns(spec, row)))
            unique.setdefault(key, row)
    rows = list(unique.values())
    if not rows:
        closest = None
        if archive:
            xs = [_x_of(spec, r) for r in archive]
            cv = np.sum(np.maximum(evaluator.constraints(xs, archive), 0.0), axis=1)
            closest = _entry(spec, evaluator, archive[int(np.argmin(cv))])
        return [], {}, closest
    values = evaluator.objectives(rows)
    first = NonDominatedSorting().do(values, only_non_dominated_front=True)
    members = sorted((int(i) for i in first), key=lambda i: (*values[i], rows[i]["evaluation"]))
    front = [_entry(spec, evaluator, rows[i]) for i in members]
    best = {}
    for k, obj in enumerate(spec.objectives):
        best[obj.text] = int(min(range(len(members)), key=lambda m: (values[members[m], k], m)))
    return front, best, None


_IDENTITY = ("magnet_type", "n_arms", "free_travel_rad", "inner_radius_m", "outer_radius_m",
             "magnet_width_m", "magnet_height_m")  # fmt: skip


def _key_value(v: Any) -> Any:
    return round(v, 12) if isinstance(v, float) else v


def _x_of(spec: OptimizeSpec, row: Mapping[str, Any]) -> dict[str, Any]:
    """The variables of an evaluated row."""
    x = {name: row[name] for name in _RANGED[spec.magnet_sizes]}
    x.update(grade=row["grade"], magnet_type=row["magnet_type"])
    if spec.magnet_sizes == "catalogue":
        x["magnet"] = row["magnet"]
    return x


def _entry(spec: OptimizeSpec, evaluator: _Evaluator, row: dict[str, Any]) -> dict[str, Any]:
    g = {k: row[k] for k in (*_IDENTITY, "beta_rad", "magnet_length_m", "remanence_t")}
    g["face_setback_m"] = row["face_setback_m"]
    design = None
    if row["feasible"]:
        curves = evaluator.curves if spec.force_model == "physics" else None
        design = _design(evaluator.settings, g, curves, grade=row["grade"]).to_dict()
    return {
        "row": plain(row),
        "objectives": {o.metric: row.get(o.metric) for o in spec.objectives},
        "design": design,
        "check_3d": None,
    }


def check_3d(
    design: ElementDesign,
    requirements: RequirementSet = THESIS_TABLE_2_2,
    row: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The 3-D model's torque at the stop and stiffness at rest and at the stop of a design.

    Parameters
    ----------
    design : ElementDesign
    requirements : RequirementSet, optional
        The requirements on ``torque_range_nm``, ``base_stiffness_nm_per_rad``,
        ``min_stiffness_nm_per_rad``, ``max_stiffness_nm_per_rad`` and ``dynamic_range``
        are checked against the 3-D figures (the minimum stiffness taken as the smaller of
        the two, the dynamic range as their ratio: the element stiffens towards the stop).
    row : mapping, optional
        The slice model's metrics, for the ratios.

    Returns
    -------
    dict
        ``metrics`` (the 3-D figures), ``ratio_to_slice``, ``verdicts`` (metric -> passed),
        ``passed``.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> c = check_3d(get_preset("okken2021-prototype-physics"))
    >>> c["passed"], round(c["metrics"]["torque_range_nm"], 1)
    (True, 11.1)
    """
    from magsea.core.element3d import element_torque_3d, stiffness_3d

    alpha = float(design.free_travel_rad)
    tau = element_torque_3d(design, [alpha], check_convergence=False)
    k_rest, k_stop = (float(v) for v in stiffness_3d(design, [0.0, alpha]))
    metrics = {
        "torque_range_nm": abs(float(tau.torque_nm[0])),
        "base_stiffness_nm_per_rad": k_rest,
        "min_stiffness_nm_per_rad": min(k_rest, k_stop),
        "max_stiffness_nm_per_rad": max(k_rest, k_stop),
        "dynamic_range": max(k_rest, k_stop) / k_rest if k_rest > 0 else math.inf,
    }
    verdicts = {}
    for req in requirements.requirements:
        if req.metric in metrics:
            v = metrics[req.metric]
            ok = math.isfinite(v)
            ok = ok and (req.minimum is None or v >= req.minimum)
            ok = ok and (req.maximum is None or v <= req.maximum)
            verdicts[req.metric] = bool(ok)
    ratios = {}
    if row is not None:
        for k, v in metrics.items():
            slice_value = _number(row.get(k))
            ratios[k] = v / slice_value if slice_value and math.isfinite(slice_value) else None
    return plain(
        {
            "metrics": metrics,
            "ratio_to_slice": ratios,
            "verdicts": verdicts,
            "passed": all(verdicts.values()),
        }
    )


def _warnings(
    spec: OptimizeSpec, front: Sequence[Mapping[str, Any]], closest: Mapping[str, Any] | None
) -> list[str]:
    out = []
    if not front:
        out.append(
            f"No design of the {spec.budget} evaluated passes every requirement of "
            f"'{spec.requirements.name}'; 'closest' is the one with the smallest violation. "
            "Widen the ranges, relax a requirement or raise the budget."
        )
    flagged = sum(1 for e in front if e["row"].get("force_model_note") == SCALED_NOT_SIMILAR_NOTE)
    if flagged:
        out.append(
            f"Force model 'scaled': {flagged} of {len(front)} front designs have magnets that "
            "are not geometrically similar to the base magnet; their stiffness can be off by "
            "tens of percent. Run with force_model 'physics' (one curve per magnet size)."
        )
    failed = [i for i, e in enumerate(front) if e["check_3d"] and not e["check_3d"]["passed"]]
    if failed:
        out.append(
            f"The 3-D check fails front designs {', '.join(map(str, failed))}: the slice "
            "model passes them, the 3-D model (every magnet pair) does not."
        )
    return out


def optimize_from_dict(base: ElementDesign, data: Mapping[str, Any]) -> OptimizeSpec:
    """Build an :class:`OptimizeSpec` from a JSON-style dict (the API's and CLI's input).

    Keys: ``objectives`` (list of ``"min:METRIC"``/``"max:METRIC"``), ``requirements`` (a
    :meth:`RequirementSet.to_dict`, or a name of
    :func:`magsea.core.requirements.requirement_set_named`), and the
    optional fields of :class:`OptimizeSpec` (``ranges``, ``magnet_sizes``, ``magnets``,
    ``grades``, ``magnet_types``, ``force_model``, ``budget``, ``population``, ``seed``,
    ``points``, ``check_3d``).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = optimize_from_dict(get_preset("okken2021-prototype-physics"),
    ...     {"objectives": ["min:element_mass_kg", "max:torque_range_nm"], "budget": 400})
    >>> spec.algorithm_name, spec.ranges["n_arms"]
    ('NSGA-II (pymoo)', (2, 8))
    """
    known = {f.name for f in dataclasses.fields(OptimizeSpec)} - {"base"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise input_error("optimisation", f"have only the keys {', '.join(sorted(known))}",
                          unknown[0])  # fmt: skip
    fields: dict[str, Any] = {k: v for k, v in data.items() if v is not None}
    objectives = fields.pop("objectives", None)
    if isinstance(objectives, str) or not isinstance(objectives, Sequence) or not objectives:
        raise input_error("objectives", "be a list such as ['min:element_mass_kg']", objectives)
    fields["objectives"] = tuple(
        o if isinstance(o, Objective) else Objective.parse(o) for o in objectives
    )
    reqs = fields.pop("requirements", None)
    if isinstance(reqs, str):
        fields["requirements"] = requirement_set_named(reqs)
    elif isinstance(reqs, Mapping):
        fields["requirements"] = RequirementSet.from_dict(reqs)
    elif reqs is not None:
        raise input_error("requirements", "be a requirement set or its name", reqs)
    if "ranges" in fields:
        ranges = fields["ranges"]
        if not isinstance(ranges, Mapping):
            raise input_error("ranges", "be an object of [low, high] pairs", ranges)
        fields["ranges"] = {str(k): v for k, v in ranges.items()}
    for name in ("magnets", "grades", "magnet_types"):
        if name in fields and isinstance(fields[name], list):
            fields[name] = tuple(fields[name])
    try:
        return OptimizeSpec(base=base, **fields)
    except TypeError as exc:  # pragma: no cover - the keys are checked above
        raise InputError(str(exc), field="optimisation") from None


__all__ = (
    "ASSUMPTIONS", "DEFAULT_RANGES", "INT_LIMITS", "MAX_BUDGET", "OBJECTIVE_METRICS",
    "RANGE_LIMITS", "STANDARD_MAGNETS",
    "Objective", "OptimizeResult", "OptimizeSpec", "check_3d", "optimize", "optimize_from_dict",
    "random_search",
)  # fmt: skip
