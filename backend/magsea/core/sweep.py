"""Design sweeps: many element designs evaluated at once.

A sweep varies some of the design parameters of a base design, as a full grid or a
random sample, and returns one row per design: the design's parameters, its metrics
and its verdict per requirement. Designs that violate the geometry (Eq 1, Eq 2) are
kept as rows with ``feasible = False`` and the reason.

Axes (:data:`AXES`): ``n_arms``, ``free_travel_rad`` (or ``beta_rad``: the wedge held
and the free travel following from Eq 1), ``outer_radius_m``, ``magnet_height_m``,
``remanence_t`` or ``grade``, ``magnet_type``.

Sizing (``sizing``): with ``"eq2"`` (the default when ``outer_radius_m`` is an axis)
box magnets are sized for each design by Eq 2 at the best length ``b = R2/2``
(``R1 = R2/2``, ``a = R1 tan(beta/2)``), as Okken (2021) did for Fig. 5a; arc magnets
fill the wedge from the base design's R1. With ``"fixed"`` every design keeps the base
design's magnets and radii (a design whose magnet no longer fits is infeasible).

Force model (``force_model``):

- ``"scaled"`` (default, fast): the base design's force curve ``F0`` carried over to
  each design's magnets by the similarity law of rigid magnets. Scaling every length
  by ``s`` (the gap included) scales the force by ``s^2``, and the polarisation ``J``
  scales it by ``J^2``: ``F(x) = s^2 F0(x/s)``, exactly. For magnets that are not
  geometrically similar to the base ones, the gap scale follows the width along the
  magnetisation, ``s_a = a/a0``, and the facing-area ratio ``(b h)/(b0 h0)`` replaces
  ``s^2`` (the aspect-ratio correction)::

      F(x) = (b h)/(b0 h0) * (J/J0)^2 * F0(x / s_a)

  which is the exact law when ``b/b0 = h/h0 = a/a0``. The element model integrates it
  exactly with the base curve at radii and set-back divided by ``s_a``. Against the
  Magpylib curve of the actual magnets it is exact for similar magnets and off by the
  amounts the README lists for others (a thinner or thicker magnet along the
  magnetisation at the same face, a different face aspect). Arc magnets use their
  mean tangential width ``(R1 + R2)/2 * beta`` as ``a``. A design whose magnet's aspect
  ratios ``b/a`` or ``h/a`` differ from the base magnet's by more than
  :data:`SIMILARITY_TOLERANCE` gets a ``force_model_note`` (its stiffness can be off by
  tens of percent), and :attr:`SweepResult.warnings` counts them.
- ``"physics"``: a Magpylib (surface-charge) force curve of every distinct magnet size,
  computed once per size at 1 T (scaled by ``J^2``) on a gap grid reaching the largest
  gap of the designs that use it, with the dipole far-field tail. The sizes are
  computed first, in the calling thread, with a progress call after each size and a
  cancellation check between sizes; then the designs are evaluated as usual.

Designs sharing a force curve are evaluated together with array operations
(:func:`evaluate_designs`); large sweeps are split in chunks handed to an executor
(local processes by default), with a progress callback and cancellation between chunks.
The executor only needs ``submit(fn, *args) -> Future`` (:class:`Executor`), so a
distributed engine with a ``concurrent.futures``-style interface can be plugged in
(``magsea.compute.engines`` wraps a Dask cluster). At most a window of chunks is in
flight at a time and their rows come back in sweep order (:func:`iter_sweep`), so a
sweep of a million designs never holds all of them outside the caller. On an executor
that is not the calling thread, the physics curves are computed there too, each size
once (up to :data:`CURVES_PER_TASK` sizes a task), and an executor with ``share(value)``
(:class:`SharingExecutor`; Dask's scatter) receives them once, so the chunks refer to one
shared copy instead of carrying the curves each (up to :data:`SHARE_SIZES_MAX` sizes;
beyond, and on other executors, each chunk carries the curves of its own designs only).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import functools
import io
import itertools
import math
import os
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from magsea.core.element import (
    FIT_RELATIVE_TOLERANCE,
    MAGNET_TYPES,
    ElementDesign,
    _moments_cached,
    _one_magnet_volume,
    _pair_torque,
)
from magsea.core.encoding import plain
from magsea.core.grades import get_grade
from magsea.core.hub_geometry import printed_hub_volumes_m3
from magsea.core.magnets import GRADE_REMANENCE_T, ForceCurve, box_pair_force_curve
from magsea.core.requirements import THESIS_TABLE_2_2, RequirementSet
from magsea.errors import DesignError, InputError, JobCancelled, input_error

#: Parameters a sweep can vary, with their allowed range.
AXES: dict[str, tuple[float, float] | tuple[str, ...]] = {
    "n_arms": (2, 64),
    "free_travel_rad": (1e-4, math.pi),
    "beta_rad": (1e-4, math.pi),
    "outer_radius_m": (0.005, 2.0),
    "magnet_height_m": (0.0005, 0.5),
    "remanence_t": (0.1, 1.6),
    "grade": tuple(GRADE_REMANENCE_T),
    "magnet_type": MAGNET_TYPES,
}
MAX_DESIGNS = 2_000_000
ForceModel = Literal["scaled", "physics"]
Sizing = Literal["eq2", "fixed"]

_PARAM_COLUMNS = (
    "magnet_type", "n_arms", "free_travel_rad", "beta_rad", "inner_radius_m", "outer_radius_m",
    "magnet_width_m", "magnet_length_m", "magnet_height_m", "remanence_t",
)  # fmt: skip
_METRIC_COLUMNS = (
    "torque_range_nm", "base_stiffness_nm_per_rad", "min_stiffness_nm_per_rad",
    "max_stiffness_nm_per_rad", "dynamic_range", "magnet_count", "magnet_volume_m3",
    "magnet_mass_kg", "hub_mass_kg", "element_mass_kg", "torque_density_nm_per_m3",
    "stiffness_density_nm_per_rad_m3", "element_torque_density_nm_per_m3",
    "element_stiffness_density_nm_per_rad_m3", "outer_diameter_m", "thickness_m",
    "deflection_limit_rad", "min_gap_m",
)  # fmt: skip


class Executor(Protocol):
    """What a sweep needs of an executor (``concurrent.futures.Executor`` fits)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future[Any]:
        """Schedule ``fn(*args)`` and return a future."""
        ...


@runtime_checkable
class SharingExecutor(Executor, Protocol):
    """An executor that can place a value with its workers once (Dask's scatter).

    ``share(value)`` returns a handle that stands for ``value`` in the arguments of
    later :meth:`submit` calls (also inside a dict or list argument); ``share_many`` does
    so for several values at once; ``window`` is the number of tasks worth keeping in
    flight.
    """

    window: int

    def share(self, value: Any) -> Any:
        """Place ``value`` with the workers; return the handle to pass instead."""
        ...

    def share_many(self, values: Sequence[Any]) -> list[Any]:
        """:meth:`share` of each value, in one exchange with the workers."""
        ...


#: Most magnet sizes a physics sweep shares with the workers as one scattered copy of all
#: its curves (about 1.1 kB each: 11 MB per worker at the limit). A sweep with more
#: sizes (nearly a size per design) hands each chunk the curves of its own designs, so no
#: worker holds every curve.
SHARE_SIZES_MAX = 10_000

#: Chunks in flight on an executor without a ``window`` of its own: enough to keep every
#: local core busy while finished chunks are collected.
DEFAULT_WINDOW = 2 * (os.cpu_count() or 1) + 2


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Parameters
    ----------
    base : ElementDesign
        Values of every parameter that is not swept.
    grid : mapping of str to sequence, optional
        Grid mode: the values of each axis; the sweep is their Cartesian product.
    ranges : mapping of str to (low, high) or sequence of choices, optional
        Random mode: numeric axes sampled uniformly in ``[low, high]`` (``n_arms``
        as integers), categorical axes (``magnet_type``, ``grade``) from the choices.
    samples : int, optional
        Number of random designs.
    seed : int, optional
        Random seed.
    points : int, optional
        Deflection points per curve.
    requirements : RequirementSet, optional
        Default Okken (2021), Table 2.2.
    sizing : {"eq2", "fixed"}, optional
        Default ``"eq2"`` when ``outer_radius_m`` is swept, else ``"fixed"``.
    force_model : {"scaled", "physics"}, optional
    """

    base: ElementDesign
    grid: Mapping[str, Sequence[Any]] | None = None
    ranges: Mapping[str, Sequence[Any]] | None = None
    samples: int = 0
    seed: int = 0
    points: int = 201
    requirements: RequirementSet = THESIS_TABLE_2_2
    sizing: Sizing | None = None
    force_model: ForceModel = "scaled"

    def __post_init__(self) -> None:
        if (self.grid is None) == (self.ranges is None):
            raise InputError(
                "Input sweep must give either grid or ranges; instead received "
                + ("both." if self.grid is not None else "neither."),
                field="grid",
            )
        axes = dict(self.grid or self.ranges or {})
        if not axes:
            raise input_error("axes", "name at least one axis", [])
        if "grade" in axes and "remanence_t" in axes:
            raise input_error("axes", "not hold both grade and remanence_t", sorted(axes))
        if "beta_rad" in axes and "free_travel_rad" in axes:
            raise input_error("axes", "not hold both beta_rad and free_travel_rad", sorted(axes))
        for name, values in axes.items():
            _check_axis(name, values, random=self.ranges is not None)
        if self.ranges is not None and not 1 <= self.samples <= MAX_DESIGNS:
            raise input_error("samples", f"lie in [1, {MAX_DESIGNS}]", self.samples)
        if not 3 <= self.points <= 2001:
            raise input_error("points", "lie in [3, 2001]", self.points)
        if self.sizing not in (None, "eq2", "fixed"):
            raise input_error("sizing", "be 'eq2' or 'fixed'", self.sizing)
        if self.force_model not in ("scaled", "physics"):
            raise input_error("force_model", "be 'scaled' or 'physics'", self.force_model)
        if self.size > MAX_DESIGNS:
            raise input_error("designs", f"number at most {MAX_DESIGNS}", self.size)

    @functools.cached_property
    def axes(self) -> tuple[str, ...]:
        """Names of the swept parameters."""
        return tuple((self.grid or self.ranges or {}).keys())

    @property
    def size(self) -> int:
        """Number of designs in the sweep."""
        if self.grid is not None:
            return math.prod(len(v) for v in self.grid.values())
        return self.samples

    @property
    def effective_sizing(self) -> Sizing:
        """The sizing rule in force."""
        if self.sizing is not None:
            return self.sizing
        return "eq2" if "outer_radius_m" in self.axes else "fixed"


def _check_axis(name: str, values: Sequence[Any], *, random: bool) -> None:
    if name not in AXES:
        raise input_error("axis", f"be one of {', '.join(AXES)}", name, allowed=", ".join(AXES))
    allowed = AXES[name]
    if isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
        raise input_error(name, "be a list of values", values)
    if len(values) == 0:
        raise input_error(name, "hold at least one value", list(values))
    if isinstance(allowed[0], str):
        for v in values:
            if v not in allowed:
                raise input_error(name, f"hold only {', '.join(map(str, allowed))}", v)
        return
    lo, hi = float(allowed[0]), float(allowed[1])
    if random and len(values) != 2:
        raise input_error(name, "be a [low, high] pair in random mode", list(values))
    for v in values:
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float | np.number)
            or not math.isfinite(v)
        ):
            raise input_error(name, "hold finite numbers", v)
        if not lo <= v <= hi:
            raise input_error(
                name, f"hold values in [{lo:g}, {hi:g}]", v, allowed=f"[{lo:g}, {hi:g}]"
            )
        if name == "n_arms" and not float(v).is_integer():
            raise input_error(name, "hold integers", v)
    if random and values[0] > values[1]:
        raise input_error(name, f"have low <= high ({values[1]})", values[0])


#: Relative difference of the magnet's aspect ratios (b/a, h/a) from the base magnet's
#: beyond which the ``scaled`` force model flags a design. Measured on the physics preset
#: against the ``physics`` model: 2 % thinner magnets are off by under 1 % in stiffness,
#: 10 % by about 3 %, 50 % by +42 % in k(0).
SIMILARITY_TOLERANCE = 0.02

#: The ``force_model_note`` of a design the ``scaled`` model cannot be trusted for.
SCALED_NOT_SIMILAR_NOTE = (
    "The magnet is not geometrically similar to the base magnet: the scaled force model's "
    "stiffness can be off by tens of percent; use force_model 'physics'."
)


def scaled_similarity(
    spec: EvaluationSettings, cols: Mapping[str, Any]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Relative aspect-ratio differences of each design's magnet from the base magnet.

    The ``scaled`` force model is the exact similarity law only for magnets whose width
    along the magnetisation ``a``, length ``b`` and height ``h`` are in the same ratios as
    the base magnet's (``a0``, ``b0``, ``h0``, the base force curve's magnet).

    Returns
    -------
    tuple of ndarray
        ``(b/a)/(b0/a0) - 1`` and ``(h/a)/(h0/a0) - 1`` per design.
    """
    a0, b0, h0 = _reference_size(spec.base.force_curve, spec.base)
    a = _model_width(cols)
    with np.errstate(invalid="ignore", divide="ignore"):
        length = (cols["magnet_length_m"] / a) / (b0 / a0) - 1.0
        height = (cols["magnet_height_m"] / a) / (h0 / a0) - 1.0
    return np.asarray(length, dtype=float), np.asarray(height, dtype=float)


@dataclass
class SweepResult:
    """Rows of a finished sweep, one per design (dicts of plain values).

    A row's ``force_model_note`` is empty, or (``scaled`` model, a magnet not similar to
    the base magnet) says that its stiffness is not to be trusted; :attr:`warnings`
    sums the notes up for the whole sweep.
    """

    spec: SweepSpec
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def warnings(self) -> list[str]:
        """What the caller should know about the rows (empty when nothing)."""
        return sweep_warnings(self.spec, self.rows)

    @property
    def columns(self) -> list[str]:
        """Column names, in order."""
        return list(self.rows[0]) if self.rows else list(_row_columns(self.spec))

    def to_csv(self) -> str:
        """The rows as CSV text; non-finite numbers are empty cells (as the API's export)."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(_json_row(r) for r in self.rows)
        return buf.getvalue()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite numbers become None)."""
        return {
            "columns": self.columns,
            "rows": [_json_row(r) for r in self.rows],
            "warnings": self.warnings,
        }


def sweep_warnings(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The sweep-level warnings of a sweep's rows (:attr:`SweepResult.warnings`).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = SweepSpec(base=get_preset("okken2021-prototype-physics"),
    ...                  grid={"magnet_height_m": [0.006, 0.012]})
    >>> len(run_sweep(spec).warnings), run_sweep(spec).rows[1]["force_model_note"]
    (1, '')
    """
    flagged = sum(1 for r in rows if r.get("force_model_note"))
    return warnings_for(spec, flagged=flagged, total=len(rows))


def warnings_for(spec: SweepSpec, *, flagged: int, total: int) -> list[str]:
    """The sweep-level warnings when ``flagged`` of ``total`` rows carry a force-model note
    (for rows streamed past the caller, counted on the way: :class:`SweepTally`)."""
    if not flagged:
        return []
    a0, b0, h0 = _reference_size(spec.base.force_curve, spec.base)
    return [
        f"Force model 'scaled': {flagged} of {total} designs have magnets that are not "
        f"geometrically similar to the base magnet ({a0 * 1e3:.3g} x {b0 * 1e3:.3g} x "
        f"{h0 * 1e3:.3g} mm along the magnetisation x length x height; aspect ratios "
        f"differ by more than {SIMILARITY_TOLERANCE:.0%}). Their stiffness can be off by "
        "tens of percent (measured against physics: k(0) +16 % and k_max -16 % for Eq 2 "
        "magnets at R2 = 90 mm, +123 % and -50 % at 250 mm, +42 % k(0) for half-height "
        "magnets). Use force_model 'physics' (one Magpylib curve per magnet size)."
    ]


def _json_row(row: Mapping[str, Any]) -> dict[str, Any]:
    return plain(dict(row))


@dataclass
class SweepTally:
    """Counts of rows seen so far (rows that are streamed, not kept)."""

    rows: int = 0
    feasible: int = 0
    passed: int = 0
    flagged: int = 0

    def add(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Count a chunk of rows."""
        for r in rows:
            self.rows += 1
            self.feasible += bool(r.get("feasible"))
            self.passed += bool(r.get("all_passed"))
            self.flagged += bool(r.get("force_model_note"))

    def to_dict(self) -> dict[str, int]:
        """``n_rows``, ``n_feasible``, ``n_passed``, ``n_flagged``."""
        return {
            "n_rows": self.rows,
            "n_feasible": self.feasible,
            "n_passed": self.passed,
            "n_flagged": self.flagged,
        }


def write_csv(
    stream: Any, spec: SweepSpec, chunks: Iterable[Sequence[Mapping[str, Any]]]
) -> SweepTally:
    """Write rows chunk by chunk as :meth:`SweepResult.to_csv` does, holding one chunk.

    Parameters
    ----------
    stream : text file
        Where the CSV goes.
    spec : SweepSpec
        The sweep the rows belong to (its columns).
    chunks : iterable of sequences of dict
        The rows, in order (:func:`iter_sweep`).

    Returns
    -------
    SweepTally
        What was written.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = SweepSpec(base=get_preset("okken2021-prototype"), grid={"n_arms": [2, 3]})
    >>> buf = io.StringIO()
    >>> write_csv(buf, spec, iter_sweep(spec)).rows, buf.getvalue() == run_sweep(spec).to_csv()
    (2, True)
    """
    tally = SweepTally()

    def counted() -> Iterator[Sequence[Mapping[str, Any]]]:
        for rows in chunks:
            tally.add(rows)
            yield rows

    for text in iter_csv(spec, counted()):
        stream.write(text)
    return tally


def iter_csv(spec: SweepSpec, chunks: Iterable[Sequence[Mapping[str, Any]]]) -> Iterator[str]:
    """The CSV text of :func:`write_csv` in pieces: the header, then one piece per chunk.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = SweepSpec(base=get_preset("okken2021-prototype"), grid={"n_arms": [2, 3]})
    >>> "".join(iter_csv(spec, iter_sweep(spec))) == run_sweep(spec).to_csv()
    True
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_row_columns(spec), lineterminator="\n")
    writer.writeheader()
    for rows in itertools.chain([()], chunks):
        writer.writerows(_json_row(r) for r in rows)
        yield buf.getvalue()
        buf.seek(0)
        buf.truncate()


def column_types(spec: SweepSpec) -> dict[str, str]:
    """Every column of a sweep's rows with its kind: ``"int"``, ``"float"``, ``"bool"`` or
    ``"str"`` (for columnar storage; ints and floats may be missing: None or NaN).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> kinds = column_types(SweepSpec(base=get_preset("okken2021-prototype"),
    ...                                grid={"n_arms": [2, 3]}))
    >>> kinds["index"], kinds["magnet_type"], kinds["torque_range_nm"], kinds["feasible"]
    ('int', 'str', 'float', 'bool')
    """
    kinds = {}
    for name in _row_columns(spec):
        if name in ("index", "n_arms", "magnet_count"):
            kinds[name] = "int"
        elif name in ("magnet_type", "reason", "force_model_note"):
            kinds[name] = "str"
        elif name.startswith("pass_") or name in ("all_passed", "feasible"):
            kinds[name] = "bool"
        else:
            kinds[name] = "float"
    return kinds


def _row_columns(spec: SweepSpec) -> list[str]:
    verdicts = [f"pass_{r.metric}" for r in spec.requirements.requirements]
    return [
        "index",
        *_PARAM_COLUMNS,
        *_METRIC_COLUMNS,
        *verdicts,
        "all_passed",
        "feasible",
        "reason",
        "force_model_note",
    ]


# -- building the designs -------------------------------------------------------------------
def design_parameters(spec: SweepSpec) -> list[dict[str, Any]]:
    """The swept parameter values of every design, in sweep order.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = SweepSpec(base=get_preset("okken2021-prototype"), grid={"n_arms": [2, 3]})
    >>> [p["n_arms"] for p in design_parameters(spec)]
    [2, 3]
    """
    return [p for chunk in _param_chunks(spec, MAX_DESIGNS) for _, p in chunk]


def _param_chunks(spec: SweepSpec, chunk_size: int) -> Iterator[list[tuple[int, dict[str, Any]]]]:
    """The designs' ``(index, parameters)`` in chunks, built as they are asked for."""
    if spec.grid is not None:
        names = list(spec.grid)
        combos = enumerate(itertools.product(*spec.grid.values()))
        while chunk := list(itertools.islice(combos, chunk_size)):
            yield [(i, dict(zip(names, combo, strict=True))) for i, combo in chunk]
        return
    rng = np.random.default_rng(spec.seed)
    assert spec.ranges is not None
    columns: dict[str, Any] = {}  # numbers for every design, dicts only per chunk
    for name, values in spec.ranges.items():
        if isinstance(AXES[name][0], str):
            columns[name] = rng.integers(0, len(values), spec.samples)
        elif name == "n_arms":
            columns[name] = rng.integers(int(values[0]), int(values[1]) + 1, spec.samples)
        else:
            columns[name] = rng.uniform(float(values[0]), float(values[1]), spec.samples)
    for start in range(0, spec.samples, chunk_size):
        part = {}
        for name, column in columns.items():
            values = column[start : start + chunk_size].tolist()
            if isinstance(AXES[name][0], str):
                choices = spec.ranges[name]
                values = [choices[i] for i in values]
            part[name] = values
        yield [
            (start + j, {n: part[n][j] for n in part})
            for j in range(len(next(iter(part.values()))))
        ]


def _base_remanence(base: ElementDesign) -> float:
    """Br [T] the base design's effective force curve stands for."""
    if base.force_curve.source == "magpylib":
        return base.remanence_t
    br = base.force_curve.remanence_t or GRADE_REMANENCE_T["N52"]
    return br * math.sqrt(base.force_factor)


def _resolve_columns(spec: SweepSpec, params: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Geometry of every design of a chunk, as arrays, from the base design and the rules."""
    base = spec.base
    count = len(params)

    def column(name: str, default: Any, dtype: Any = float) -> NDArray[Any]:
        if name in spec.axes:
            return np.asarray([p[name] for p in params], dtype=dtype)
        return np.full(count, default, dtype=dtype)

    mtype = column("magnet_type", base.magnet_type, dtype=object)
    n = column("n_arms", base.n_arms)
    if "beta_rad" in spec.axes:  # the wedge is held, the free travel follows (Eq 1)
        alpha = np.pi / n - column("beta_rad", base.beta_rad)
    else:
        alpha = column("free_travel_rad", base.free_travel_rad)
    r2 = column("outer_radius_m", base.outer_radius_m)
    h = column("magnet_height_m", base.magnet_height_m)
    if "grade" in spec.axes:
        temperature = base.operating_temperature_c  # Br of each grade at the base's temperature
        br = np.asarray([get_grade(p["grade"]).remanence_at_t(temperature) for p in params])
    else:
        br = column("remanence_t", _base_remanence(base))
    r1 = np.full(count, base.inner_radius_m)
    width = np.full(count, base.magnet_width_m)
    beta = np.pi / n - alpha
    if spec.effective_sizing == "eq2":
        box = (mtype == "box") & (beta > 0)
        r1 = np.where(box, r2 / 2.0, r1)
        # the widest magnet (Eq 2 with the set-back); it passes the check's tolerance
        width = np.where(box, r1 * np.tan(np.maximum(beta, 0.0) / 2.0) - base.face_setback_m, width)
    return {
        "magnet_type": mtype,
        "n_arms": n,
        "free_travel_rad": alpha,
        "beta_rad": beta,
        "inner_radius_m": r1,
        "outer_radius_m": r2,
        "magnet_width_m": width,
        "magnet_length_m": r2 - r1,
        "magnet_height_m": h,
        "remanence_t": br,
        "face_setback_m": np.full(count, base.face_setback_m),
    }


def _feasible(cols: Mapping[str, Any]) -> NDArray[np.bool_]:
    """The checks of :meth:`ElementDesign.validate`, vectorised (geometry only)."""
    n, alpha, beta = cols["n_arms"], cols["free_travel_rad"], cols["beta_rad"]
    r1, r2, width = cols["inner_radius_m"], cols["outer_radius_m"], cols["magnet_width_m"]
    ok = (alpha > 0) & (beta > 0) & (n >= 1) & (r1 > 0) & (r2 > r1) & (r2 <= 2.0)
    ok &= cols["magnet_height_m"] > 0
    box = cols["magnet_type"] == "box"
    setback = cols.get("face_setback_m", 0.0)
    with np.errstate(invalid="ignore"):
        room = r1 * np.tan(beta / 2.0) - setback
        fits = (width > 0) & (room > 0) & (width <= room * (1 + FIT_RELATIVE_TOLERANCE))
        arc_ok = 2.0 * setback < r1 * np.sin(beta)
    return ok & np.where(box, fits, arc_ok)


def _reference_size(curve: ForceCurve, base: ElementDesign) -> tuple[float, float, float]:
    if curve.magnet_size_m is not None:
        return curve.magnet_size_m
    return (base.magnet_width_m, base.magnet_length_m, base.magnet_height_m)


#: Gauss-Legendre nodes per face side of the physics sweep's pair force (the quadrature
#: changes the force by less than about 1e-4 against 24 nodes for common magnet shapes).
SWEEP_FACE_POINTS = 16


def _model_width(cols: Mapping[str, Any]) -> NDArray[np.float64]:
    """Width along the magnetisation: the box width, or an arc's mean tangential width."""
    r1, r2, beta = cols["inner_radius_m"], cols["outer_radius_m"], cols["beta_rad"]
    with np.errstate(invalid="ignore"):
        span = beta - 2.0 * np.arcsin(np.minimum(cols["face_setback_m"] / r1, 1.0))
    arc = 0.5 * (r1 + r2) * span
    return np.where(cols["magnet_type"] == "box", cols["magnet_width_m"], arc)


def _max_gap(cols: Mapping[str, Any]) -> NDArray[np.float64]:
    """Largest gap of each design (ElementDesign.max_gap_m, vectorised)."""
    alpha, r1, r2 = cols["free_travel_rad"], cols["inner_radius_m"], cols["outer_radius_m"]
    s = cols["face_setback_m"]
    box = 2.0 * r2 * np.sin(alpha) + 2.0 * s * np.cos(alpha)
    with np.errstate(invalid="ignore"):
        arc = 2.0 * r2 * np.sin(alpha + np.arcsin(np.minimum(s / r1, 1.0)))
    return np.where(cols["magnet_type"] == "box", box, arc)


SizeKey = tuple[float, float, float]


def _size_keys(cols: Mapping[str, Any]) -> list[SizeKey]:
    width = _model_width(cols)
    return [
        (round(float(w), 9), round(float(b), 9), round(float(h), 9))
        for w, b, h in zip(width, cols["magnet_length_m"], cols["magnet_height_m"], strict=True)
    ]


def _physics_curve(key: SizeKey, max_gap_m: float) -> ForceCurve:
    """Magpylib curve at 1 T of one magnet size, on a grid reaching ``max_gap_m``."""
    width, length, height = key
    return box_pair_force_curve(
        width_m=width, length_m=length, height_m=height, remanence_t=1.0,
        max_gap_m=min(1.05 * max_gap_m, 1.0), face_points=SWEEP_FACE_POINTS,
    )  # fmt: skip


def physics_curves(
    spec: SweepSpec,
    params: Sequence[Mapping[str, Any]],
    *,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    executor: Executor | None = None,
) -> dict[SizeKey, ForceCurve]:
    """The physics force curve of every distinct magnet size of a sweep, once each.

    Parameters
    ----------
    spec : SweepSpec
    params : sequence of dict
        The designs' swept values (:func:`design_parameters`).
    progress : callable, optional
        Called with the fraction of sizes done after each size.
    cancel : callable, optional
        Checked before each size (while waiting, on an executor); when it returns True,
        :class:`JobCancelled` is raised.
    executor : Executor, optional
        Where the sizes are computed (a few a task); default the calling thread.

    Returns
    -------
    dict
        ``(width, length, height)`` in m (rounded to nm) -> curve at 1 T.
    """
    reach = _size_reach(spec, [list(enumerate(params))])
    return _curves_of(reach, progress=progress, cancel=cancel, executor=executor)


def _size_reach(
    spec: SweepSpec, chunks: Iterable[Sequence[tuple[int, Mapping[str, Any]]]]
) -> dict[SizeKey, float]:
    """The largest gap each distinct magnet size of the feasible designs meets."""
    reach: dict[SizeKey, float] = {}
    for chunk in chunks:
        cols = _resolve_columns(spec, [p for _, p in chunk])
        feasible = _feasible(cols)
        keys = _size_keys(cols)
        gaps = _max_gap(cols)
        for j in np.flatnonzero(feasible):
            reach[keys[j]] = max(reach.get(keys[j], 0.0), float(gaps[j]))
    return reach


def _curves_of(
    reach: Mapping[SizeKey, float],
    *,
    progress: Callable[[float], None] | None,
    cancel: Callable[[], bool] | None,
    executor: Executor | None,
) -> dict[SizeKey, ForceCurve]:
    out: dict[SizeKey, ForceCurve] = {}
    if executor is None or isinstance(executor, InlineExecutor):
        for done, (key, gap) in enumerate(reach.items(), start=1):
            if cancel is not None and cancel():
                raise JobCancelled("The sweep was cancelled.", field="sweep")
            out[key] = _physics_curve(key, gap)
            if progress is not None:
                progress(done / len(reach))
        return out
    # a few sizes per task: enough tasks to fill the window, none shorter than it must be
    # (a task costs the scheduler and the round trip more than a tenth of a curve)
    window = max(1, int(getattr(executor, "window", DEFAULT_WINDOW)))
    per_task = max(1, min(CURVES_PER_TASK, math.ceil(len(reach) / window)))
    items = list(reach.items())
    batches = [items[i : i + per_task] for i in range(0, len(items), per_task)]
    calls = ((_physics_curves, (batch,)) for batch in batches)
    results = _in_order(executor, calls, cancel=_cancel_check(cancel))
    for batch, curves in zip(batches, results, strict=True):
        out.update(zip((key for key, _ in batch), curves, strict=True))
        if progress is not None:
            progress(len(out) / len(reach))
    return out


#: Most magnet sizes one task computes on an executor (:func:`_curves_of`).
CURVES_PER_TASK = 8


def _physics_curves(items: Sequence[tuple[SizeKey, float]]) -> list[ForceCurve]:
    """:func:`_physics_curve` of each ``(size, largest gap)`` (one task on a worker)."""
    return [_physics_curve(key, gap) for key, gap in items]


def _design_of(spec: EvaluationSettings, g: Mapping[str, Any]) -> ElementDesign:
    return spec.base.replace(
        magnet_type=g["magnet_type"],
        n_arms=int(g["n_arms"]),
        free_travel_rad=float(g["free_travel_rad"]),
        inner_radius_m=float(g["inner_radius_m"]),
        outer_radius_m=float(g["outer_radius_m"]),
        magnet_width_m=float(g["magnet_width_m"]),
        magnet_height_m=float(g["magnet_height_m"]),
        face_setback_m=float(g.get("face_setback_m", spec.base.face_setback_m)),
    )


def _reason(spec: EvaluationSettings, g: Mapping[str, Any]) -> str:
    """Why a design is infeasible, in the words of :meth:`ElementDesign.validate`."""
    try:
        _design_of(spec, g)
    except DesignError as exc:
        return str(exc)
    return "Design is outside the sweep's feasible region."  # pragma: no cover


# -- vectorised evaluation -------------------------------------------------------------------
def evaluate_designs(
    curve: ForceCurve,
    magnet_type: str,
    *,
    n_arms: NDArray[np.float64],
    free_travel_rad: NDArray[np.float64],
    inner_radius_m: NDArray[np.float64],
    outer_radius_m: NDArray[np.float64],
    scale: NDArray[np.float64],
    parallel_stiffness_nm_per_rad: float = 0.0,
    points: int = 201,
    face_setback_m: float | NDArray[np.float64] = 0.0,
    structural_stiffness_nm_per_rad: float | None = None,
) -> dict[str, NDArray[np.float64]]:
    """Torque and stiffness curves of many designs sharing one force curve.

    Parameters
    ----------
    curve : ForceCurve
        The shared force curve.
    magnet_type : {"box", "arc"}
    n_arms, free_travel_rad, inner_radius_m, outer_radius_m, scale : ndarray, shape (d,)
        Per design; ``scale`` multiplies the torque (thickness, area, remanence).
    parallel_stiffness_nm_per_rad : float, optional
    points : int, optional
        Deflection points per curve, ends included.
    face_setback_m : float or ndarray, shape (d,), optional
        Face set-back (:class:`~magsea.core.element.ElementDesign`), m.
    structural_stiffness_nm_per_rad : float, optional
        Series structural stiffness; the curves are then given at the magnets'
        deflections (``deflection_rad`` holds the element's), stiffness combined in series.

    Returns
    -------
    dict
        ``deflection_rad``, ``torque_nm``, ``stiffness_nm_per_rad`` of shape (d, points),
        ``base_stiffness_nm_per_rad`` of shape (d,).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> d = get_preset("okken2021-prototype")
    >>> out = evaluate_designs(d.force_curve, "box", n_arms=np.array([3.0]),
    ...     free_travel_rad=np.array([d.free_travel_rad]), inner_radius_m=np.array([0.03]),
    ...     outer_radius_m=np.array([0.06]), scale=np.array([1.0]), points=5)
    >>> round(float(out["torque_nm"][0, -1]), 3)
    11.382
    """
    moments = _moments_cached(curve, magnet_type)
    alpha = free_travel_rad[:, None]
    r1 = inner_radius_m[:, None]
    r2 = outer_radius_m[:, None]
    frac = np.linspace(0.0, 1.0, points)[None, :]
    theta = 2.0 * alpha * frac
    setback = np.broadcast_to(np.asarray(face_setback_m, dtype=float), free_travel_rad.shape)
    t, dt = _pair_torque(moments, magnet_type, theta, r1, r2, setback[:, None])
    gain = (n_arms * scale)[:, None]
    torque = gain * (t[:, ::-1] - t)
    stiffness = -gain * (dt[:, ::-1] + dt)
    delta = alpha * (2.0 * frac - 1.0)
    _, dt0 = _pair_torque(
        moments, magnet_type, free_travel_rad, inner_radius_m, outer_radius_m, setback
    )
    kp = parallel_stiffness_nm_per_rad
    torque = torque + kp * delta
    stiffness = stiffness + kp
    k0 = -2.0 * n_arms * scale * dt0 + kp
    ks = structural_stiffness_nm_per_rad
    if ks is not None:
        delta = delta + torque / ks
        stiffness = 1.0 / (1.0 / stiffness + 1.0 / ks)
        k0 = 1.0 / (1.0 / k0 + 1.0 / ks)
    return {
        "deflection_rad": delta,
        "torque_nm": torque,
        "stiffness_nm_per_rad": stiffness,
        "base_stiffness_nm_per_rad": k0,
    }


class EvaluationSettings(Protocol):
    """What the evaluation of resolved designs needs (a :class:`SweepSpec` has it)."""

    @property
    def base(self) -> ElementDesign: ...
    @property
    def points(self) -> int: ...
    @property
    def requirements(self) -> RequirementSet: ...
    @property
    def force_model(self) -> ForceModel: ...


def _evaluate_chunk(
    spec: SweepSpec,
    indexed: Sequence[tuple[int, dict[str, Any]]],
    physics: Mapping[SizeKey, ForceCurve] | None = None,
) -> list[dict[str, Any]]:
    """Rows of a chunk of designs (runs in a worker)."""
    params = [p for _, p in indexed]
    if spec.force_model == "physics" and physics is None:
        physics = physics_curves(spec, params)
    rows = evaluate_columns(spec, _resolve_columns(spec, params), physics)
    return [{"index": i, **row} for (i, _), row in zip(indexed, rows, strict=True)]


def evaluate_columns(
    spec: EvaluationSettings,
    cols: Mapping[str, NDArray[Any]],
    physics: Mapping[SizeKey, ForceCurve] | None = None,
) -> list[dict[str, Any]]:
    """Rows (parameters, metrics, verdicts) of designs given as resolved columns.

    Parameters
    ----------
    spec : SweepSpec or EvaluationSettings
        The base design (every field not in ``cols``), points, requirements, force model.
    cols : mapping of str to ndarray, shape (d,)
        ``magnet_type``, ``n_arms``, ``free_travel_rad``, ``beta_rad``, ``inner_radius_m``,
        ``outer_radius_m``, ``magnet_width_m``, ``magnet_length_m``, ``magnet_height_m``,
        ``remanence_t``, ``face_setback_m`` of each design (what a sweep resolves).
    physics : mapping, optional
        Force model ``"physics"``: the curve at 1 T of every feasible design's magnet size.

    Returns
    -------
    list of dict
        One row per design, as a sweep's rows without ``index``.
    """
    base = spec.base
    cols = dict(cols)
    count = len(cols["n_arms"])
    feasible = _feasible(cols)
    # the torque factor of each design: stacking, and the force model's scaling; the
    # model geometry is the design's, or (scaled) the design's divided by s_a
    scale = np.full(count, base.thickness_scale)
    curves: list[ForceCurve] = [base.effective_force_curve] * count
    cols["_r1"], cols["_r2"] = cols["inner_radius_m"], cols["outer_radius_m"]
    cols["_setback"] = cols["face_setback_m"]
    if spec.force_model == "scaled":
        a0, b0, h0 = _reference_size(base.force_curve, base)
        with np.errstate(invalid="ignore", divide="ignore"):
            s_a = np.where(feasible, _model_width(cols) / a0, 1.0)
        area = cols["magnet_length_m"] * cols["magnet_height_m"] / (b0 * h0)
        scale = scale * area * s_a * (cols["remanence_t"] / _base_remanence(base)) ** 2
        cols["_r1"], cols["_r2"] = cols["inner_radius_m"] / s_a, cols["outer_radius_m"] / s_a
        cols["_setback"] = cols["face_setback_m"] / s_a
    else:
        if physics is None:
            raise input_error("physics", "hold the force curves of the physics model", None)
        keys = _size_keys(cols)
        for j in np.flatnonzero(feasible):
            curves[j] = physics[keys[j]]
        scale = scale * cols["remanence_t"] ** 2
    metrics = {name: np.full(count, np.nan) for name in _METRIC_COLUMNS}
    groups: dict[tuple[ForceCurve, str], list[int]] = {}
    for j in np.flatnonzero(feasible):
        groups.setdefault((curves[j], cols["magnet_type"][j]), []).append(int(j))
    for (curve, mtype), members in groups.items():
        sel = np.asarray(members)
        part = _group_metrics(spec, curve, mtype, {k: v[sel] for k, v in cols.items()}, scale[sel])
        for name, values in part.items():
            metrics[name][sel] = values
    metrics["free_travel_rad"] = cols["free_travel_rad"]
    passes = {}
    for req in spec.requirements.requirements:
        value = metrics[req.metric]
        ok = feasible.copy()
        if req.minimum is not None:
            ok &= value >= req.minimum
        if req.maximum is not None:
            ok &= value <= req.maximum
        passes[f"pass_{req.metric}"] = ok
    all_ok = np.logical_and.reduce([feasible, *passes.values()])
    table = {c: cols[c].tolist() for c in _PARAM_COLUMNS}
    table["n_arms"] = [int(v) for v in table["n_arms"]]
    table.update({c: metrics[c].tolist() for c in _METRIC_COLUMNS})
    table["magnet_count"] = [int(v) if v == v else None for v in table["magnet_count"]]
    table.update({c: v.tolist() for c, v in passes.items()})
    table["all_passed"] = all_ok.tolist()
    table["feasible"] = feasible.tolist()
    table["reason"] = [
        "" if ok else _reason(spec, {k: v[j] for k, v in cols.items()})
        for j, ok in enumerate(table["feasible"])
    ]
    flagged = np.zeros(count, dtype=bool)
    if spec.force_model == "scaled":
        d_length, d_height = scaled_similarity(spec, cols)
        flagged = feasible & (
            (np.abs(d_length) > SIMILARITY_TOLERANCE) | (np.abs(d_height) > SIMILARITY_TOLERANCE)
        )
    table["force_model_note"] = [SCALED_NOT_SIMILAR_NOTE if f else "" for f in flagged]
    names = list(table)
    return [{name: table[name][pos] for name in names} for pos in range(count)]


def _group_metrics(
    spec: EvaluationSettings,
    curve: ForceCurve,
    magnet_type: str,
    cols: Mapping[str, NDArray[Any]],
    scale: NDArray[np.float64],
) -> dict[str, NDArray[np.float64]]:
    """Metrics of designs sharing a force curve and magnet type."""
    base = spec.base
    n, alpha = cols["n_arms"], cols["free_travel_rad"]
    r1, r2 = cols["inner_radius_m"], cols["outer_radius_m"]
    out = evaluate_designs(
        curve, magnet_type, n_arms=n, free_travel_rad=alpha, inner_radius_m=cols["_r1"],
        outer_radius_m=cols["_r2"], scale=scale,
        parallel_stiffness_nm_per_rad=base.parallel_stiffness_nm_per_rad, points=spec.points,
        face_setback_m=cols["_setback"],
        structural_stiffness_nm_per_rad=base.structural_stiffness_nm_per_rad,
    )  # fmt: skip
    k = out["stiffness_nm_per_rad"]
    torque_range = np.max(np.abs(out["torque_nm"]), axis=1)
    k0 = out["base_stiffness_nm_per_rad"]
    k_max = np.max(k, axis=1)
    h = cols["magnet_height_m"] * base.thickness_scale
    setback = cols["face_setback_m"]
    one = _one_magnet_volume(
        magnet_type, cols["magnet_width_m"], r2 - r1, h, cols["beta_rad"], r1, r2, setback
    )
    count = (4 if magnet_type == "box" else 2) * n
    volume = count * one
    mass = volume * base.magnet_density_kg_per_m3
    v_inner, v_outer = printed_hub_volumes_m3(
        magnet_type=magnet_type, n_arms=n, beta_rad=cols["beta_rad"], inner_radius_m=r1,
        outer_radius_m=r2, magnet_width_m=cols["magnet_width_m"], layer_height_m=h,
        face_setback_m=setback, rim_width_m=base.rim_width_m,
        axial_margin_m=base.axial_margin_m, motor_side_hub=base.motor_side_hub,
    )  # fmt: skip
    hubs = (v_inner + v_outer) * base.hub_density_kg_per_m3 * base.hub_fill_fraction
    disc = np.pi * r2**2 * h
    return {
        "torque_range_nm": torque_range,
        "base_stiffness_nm_per_rad": k0,
        "min_stiffness_nm_per_rad": np.min(k, axis=1),
        "max_stiffness_nm_per_rad": k_max,
        "dynamic_range": np.divide(k_max, k0, out=np.full_like(k0, np.inf), where=k0 > 0),
        "magnet_count": count,
        "magnet_volume_m3": volume,
        "magnet_mass_kg": mass,
        "hub_mass_kg": hubs,
        "element_mass_kg": mass + hubs + base.hardware_mass_kg,
        "torque_density_nm_per_m3": torque_range / volume,
        "stiffness_density_nm_per_rad_m3": k0 / volume,
        "element_torque_density_nm_per_m3": torque_range / disc,
        "element_stiffness_density_nm_per_rad_m3": k0 / disc,
        "outer_diameter_m": 2.0 * (r2 + base.rim_width_m),
        "thickness_m": h + base.axial_margin_m,
        "deflection_limit_rad": np.max(out["deflection_rad"], axis=1),
        "min_gap_m": 2.0 * setback,
    }


# -- running ---------------------------------------------------------------------------------
class InlineExecutor:
    """Runs each task in the calling thread (small sweeps, tests, debugging)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future[Any]:
        """Run ``fn(*args)`` now and return a finished future."""
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args))
        except BaseException as exc:  # handed to the caller through the future
            future.set_exception(exc)
        return future


def run_sweep(
    spec: SweepSpec,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: threading.Event | Callable[[], bool] | None = None,
    executor: Executor | None = None,
    chunk_size: int = 4096,
) -> SweepResult:
    """Evaluate every design of a sweep.

    Parameters
    ----------
    spec : SweepSpec
        What to sweep.
    progress : callable, optional
        Called with the finished fraction (0..1) after each chunk, and with the physics
        model after each magnet size (the sizes count as the first 90 %).
    cancel : threading.Event or callable, optional
        When set (or returning True), the sweep stops and raises
        :class:`~magsea.errors.JobCancelled`; checked between chunks and between magnet
        sizes (and while waiting for an executor's tasks).
    executor : Executor, optional
        Where chunks run. Default: a pool of local processes for scaled sweeps larger
        than two chunks, otherwise the calling thread. On any other executor than the
        calling thread, the physics curves are computed there too (a few sizes a task).
    chunk_size : int, optional
        Designs per chunk.

    Returns
    -------
    SweepResult

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = SweepSpec(base=get_preset("okken2021-prototype"), grid={"n_arms": [3, 9]})
    >>> [r["feasible"] for r in run_sweep(spec).rows]
    [True, False]
    """
    chunks = iter_sweep(
        spec, progress=progress, cancel=cancel, executor=executor, chunk_size=chunk_size
    )
    return SweepResult(spec=spec, rows=[row for rows in chunks for row in rows])


def iter_sweep(
    spec: SweepSpec,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: threading.Event | Callable[[], bool] | None = None,
    executor: Executor | None = None,
    chunk_size: int = 4096,
) -> Iterator[list[dict[str, Any]]]:
    """The rows of a sweep chunk by chunk, in sweep order, as they are computed.

    Takes the arguments of :func:`run_sweep`. No more than the executor's ``window``
    (:data:`DEFAULT_WINDOW` without one) chunks are submitted and not yet handed over
    at any time, so memory stays bounded however large the sweep; closing the iterator
    early cancels the chunks still in flight.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> spec = SweepSpec(base=get_preset("okken2021-prototype"), grid={"n_arms": [2, 3, 4]})
    >>> [len(rows) for rows in iter_sweep(spec, chunk_size=2)]
    [2, 1]
    """
    if not 1 <= chunk_size <= 1_000_000:
        raise input_error("chunk_size", "lie in [1, 1000000]", chunk_size)
    return _iter_sweep(spec, progress, _cancel_check(cancel), executor, chunk_size)


def _iter_sweep(
    spec: SweepSpec,
    progress: Callable[[float], None] | None,
    is_cancelled: Callable[[], bool],
    executor: Executor | None,
    chunk_size: int,
) -> Iterator[list[dict[str, Any]]]:
    n_chunks = math.ceil(spec.size / chunk_size)
    physics: Any = None  # the curves, or the executor's handle of them
    subset = False
    share = 0.0  # of the progress taken by the physics curves
    if spec.force_model == "physics":
        share = 0.9

        def size_progress(fraction: float) -> None:
            if progress is not None:
                progress(share * fraction)

        reach = _size_reach(spec, _param_chunks(spec, chunk_size))
        physics = _curves_of(reach, progress=size_progress, cancel=is_cancelled, executor=executor)
        if isinstance(executor, SharingExecutor) and len(physics) <= SHARE_SIZES_MAX:
            physics = executor.share(physics)
        elif executor is not None and not isinstance(executor, InlineExecutor):
            subset = True  # each chunk carries the curves of its own designs only
    own_pool = None
    if executor is None:
        if n_chunks > 2 and spec.force_model == "scaled":
            workers = max(1, min(n_chunks, os.cpu_count() or 1))
            own_pool = cf.ProcessPoolExecutor(max_workers=workers)
            executor = own_pool
        else:
            executor = InlineExecutor()
    try:
        calls = (
            (
                _evaluate_chunk,
                (spec, chunk, _curves_for(spec, chunk, physics) if subset else physics),
            )
            for chunk in _param_chunks(spec, chunk_size)
        )
        for done, rows in enumerate(_in_order(executor, calls, cancel=is_cancelled), start=1):
            yield rows
            if progress is not None:
                progress(share + (1.0 - share) * done / n_chunks)
        if progress is not None and not n_chunks:
            progress(1.0)
    finally:
        if own_pool is not None:
            own_pool.shutdown(wait=True, cancel_futures=True)


def _curves_for(
    spec: SweepSpec,
    chunk: Sequence[tuple[int, Mapping[str, Any]]],
    curves: Mapping[SizeKey, ForceCurve],
) -> dict[SizeKey, ForceCurve]:
    """The curves the feasible designs of a chunk use."""
    cols = _resolve_columns(spec, [p for _, p in chunk])
    keys = _size_keys(cols)
    return {keys[j]: curves[keys[j]] for j in np.flatnonzero(_feasible(cols))}


def _in_order(
    executor: Executor,
    calls: Iterable[tuple[Callable[..., Any], tuple[Any, ...]]],
    *,
    cancel: Callable[[], bool],
) -> Iterator[Any]:
    """Results of ``fn(*args)`` for each call, in order, with a bounded window in flight.

    On the calling thread each call runs when its result is asked for (cancel is checked
    before each). Elsewhere at most ``window`` calls are submitted and not yet yielded:
    results that finish out of order wait (within the window) for the ones before them.
    Cancel is checked while waiting; on cancel, an error or an early close the calls in
    flight are cancelled.
    """
    if isinstance(executor, InlineExecutor):
        for fn, args in calls:
            if cancel():
                raise JobCancelled("The sweep was cancelled.", field="sweep")
            yield fn(*args)
        return
    window = max(1, int(getattr(executor, "window", DEFAULT_WINDOW)))
    source = iter(calls)
    pending: dict[cf.Future[Any], int] = {}
    finished: dict[int, Any] = {}
    submitted = handed = 0
    exhausted = False
    try:
        while True:
            while not exhausted and submitted < handed + window:
                call = next(source, None)
                if call is None:
                    exhausted = True
                    break
                fn, args = call
                pending[executor.submit(fn, *args)] = submitted
                submitted += 1
            if handed in finished:
                yield finished.pop(handed)
                handed += 1
                continue
            if exhausted and not pending:
                return
            if cancel():
                raise JobCancelled("The sweep was cancelled.", field="sweep")
            done, _ = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
            for future in done:
                finished[pending.pop(future)] = future.result()
    finally:
        for future in pending:
            future.cancel()


def _cancel_check(cancel: threading.Event | Callable[[], bool] | None) -> Callable[[], bool]:
    if cancel is None:
        return lambda: False
    if isinstance(cancel, threading.Event):
        return cancel.is_set
    return cancel


def sweep_from_dict(base: ElementDesign, data: Mapping[str, Any]) -> SweepSpec:
    """Build a :class:`SweepSpec` from a JSON-style dict (the API's and CLI's input).

    Keys: ``grid`` or ``ranges`` (+ ``samples``, ``seed``), ``points``, ``sizing``,
    ``force_model``, ``requirements`` (a :meth:`RequirementSet.to_dict`).

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> sweep_from_dict(get_preset("okken2021-prototype"), {"grid": {"n_arms": [2, 3]}}).size
    2
    """
    known = {"grid", "ranges", "samples", "seed", "points", "sizing", "force_model", "requirements"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise input_error("sweep", f"have only the keys {', '.join(sorted(known))}", unknown[0])
    reqs = data.get("requirements")
    return SweepSpec(
        base=base,
        grid=data.get("grid"),
        ranges=data.get("ranges"),
        samples=int(data.get("samples", 0)),
        seed=int(data.get("seed", 0)),
        points=int(data.get("points", 201)),
        requirements=RequirementSet.from_dict(reqs) if reqs else THESIS_TABLE_2_2,
        sizing=data.get("sizing"),
        force_model=data.get("force_model", "scaled"),
    )


def iter_values(low: float, high: float, count: int) -> list[float]:
    """``count`` evenly spaced values from ``low`` to ``high`` (for grid axes).

    Examples
    --------
    >>> iter_values(1, 2, 3)
    [1.0, 1.5, 2.0]
    """
    if not 1 <= count <= 100_000:
        raise input_error("count", "lie in [1, 100000]", count)
    return np.linspace(low, high, count).tolist()


__all__ = (
    "AXES", "DEFAULT_WINDOW", "SCALED_NOT_SIMILAR_NOTE", "SIMILARITY_TOLERANCE",
    "EvaluationSettings", "Executor", "InlineExecutor", "SharingExecutor", "SweepResult",
    "SweepSpec", "SweepTally", "column_types", "design_parameters", "evaluate_columns",
    "evaluate_designs", "iter_csv", "iter_sweep", "iter_values", "run_sweep",
    "scaled_similarity", "sweep_from_dict", "sweep_warnings", "warnings_for", "write_csv",
)  # fmt: skip
