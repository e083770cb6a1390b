"""Requirement sets and the evaluation of a design's metrics against them.

The default set is Okken (2021), Table 2.2. Each requirement bounds one metric of
:class:`magsea.core.element.ElementMetrics` from below, above or both; the verdict
gives pass/fail and the margin to the nearest bound (positive when passing), in the
metric's unit and relative to the bound.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from magsea.errors import InputError, input_error

#: Metrics a requirement may bound, with their units.
METRIC_UNITS: dict[str, str] = {
    "free_travel_rad": "rad",
    "torque_range_nm": "Nm",
    "base_stiffness_nm_per_rad": "Nm/rad",
    "min_stiffness_nm_per_rad": "Nm/rad",
    "max_stiffness_nm_per_rad": "Nm/rad",
    "dynamic_range": "-",
    "magnet_volume_m3": "m^3",
    "magnet_mass_kg": "kg",
    "element_mass_kg": "kg",
    "torque_density_nm_per_m3": "Nm/m^3",
    "stiffness_density_nm_per_rad_m3": "Nm/(rad m^3)",
    "outer_diameter_m": "m",
    "thickness_m": "m",
    # 1 - worst reverse field / Hcj (magsea.core.demag); >= 0 means no magnet is at risk
    "demagnetisation_margin": "-",
}


@dataclass(frozen=True)
class Requirement:
    """A bound on one metric.

    Parameters
    ----------
    metric : str
        A key of :data:`METRIC_UNITS`.
    label : str
        Human-readable name.
    minimum, maximum : float or None
        Inclusive bounds; at least one is given.
    """

    metric: str
    label: str
    minimum: float | None = None
    maximum: float | None = None

    def __post_init__(self) -> None:
        if self.metric not in METRIC_UNITS:
            raise input_error("metric", f"be one of {', '.join(METRIC_UNITS)}", self.metric)
        if self.minimum is None and self.maximum is None:
            raise InputError(
                f"Requirement {self.metric} must have a minimum or a maximum; instead received "
                "neither.",
                field="minimum",
            )
        for name in ("minimum", "maximum"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise input_error(name, "be a finite number", v)
        if self.minimum is not None and self.maximum is not None and self.minimum > self.maximum:
            raise input_error("maximum", f"be at least minimum ({self.minimum})", self.maximum)

    @property
    def unit(self) -> str:
        """Unit of the metric."""
        return METRIC_UNITS[self.metric]


@dataclass(frozen=True)
class RequirementSet:
    """A named list of requirements."""

    name: str
    requirements: tuple[Requirement, ...]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "name": self.name,
            "requirements": [dataclasses.asdict(r) | {"unit": r.unit} for r in self.requirements],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RequirementSet:
        """Build from :meth:`to_dict` output (``unit`` is ignored)."""
        items = data.get("requirements")
        if not isinstance(items, list | tuple):
            raise input_error("requirements", "be a list", items)
        reqs = []
        for item in items:
            fields = {k: item.get(k) for k in ("metric", "label", "minimum", "maximum")}
            fields["label"] = fields["label"] or fields["metric"]
            reqs.append(Requirement(**fields))
        return cls(name=str(data.get("name", "custom")), requirements=tuple(reqs))


#: Okken (2021), Table 2.2.
THESIS_TABLE_2_2 = RequirementSet(
    name="Okken (2021) Table 2.2",
    requirements=(
        Requirement("free_travel_rad", "Deflection (one direction)", 0.08, 0.27),
        Requirement("torque_range_nm", "Torque range", minimum=10.0),
        Requirement("min_stiffness_nm_per_rad", "Minimum stiffness", minimum=25.0),
        Requirement("dynamic_range", "Stiffness dynamic range", minimum=2.0),
        Requirement("outer_diameter_m", "Outer diameter", maximum=0.132),
        Requirement("thickness_m", "Thickness", maximum=0.050),
        Requirement("element_mass_kg", "Element mass", maximum=0.800),
    ),
)


#: No magnet sees a reverse field above its coercivity (:mod:`magsea.core.demag`); add it
#: to a set to have the demagnetisation verdict among the requirements.
DEMAGNETISATION_REQUIREMENT = Requirement(
    "demagnetisation_margin", "Demagnetisation (reverse field below Hcj)", minimum=0.0
)

#: Okken (2021), Table 2.2, and the demagnetisation requirement.
TABLE_2_2_WITH_DEMAGNETISATION = RequirementSet(
    name="Okken (2021) Table 2.2 + demagnetisation",
    requirements=(*THESIS_TABLE_2_2.requirements, DEMAGNETISATION_REQUIREMENT),
)


#: Built-in requirement sets by the name the command line and the API take (the database
#: seeds Table 2.2 under the same name).
REQUIREMENT_SETS: dict[str, RequirementSet] = {
    "okken2021-table-2.2": THESIS_TABLE_2_2,
    "okken2021-table-2.2-demagnetisation": TABLE_2_2_WITH_DEMAGNETISATION,
}


def requirement_set_named(name: str) -> RequirementSet:
    """A built-in requirement set by name (:data:`REQUIREMENT_SETS`).

    Examples
    --------
    >>> requirement_set_named("okken2021-table-2.2").name
    'Okken (2021) Table 2.2'
    """
    if name not in REQUIREMENT_SETS:
        known = ", ".join(REQUIREMENT_SETS)
        raise input_error("requirements", f"be one of {known}", name, allowed=known)
    return REQUIREMENT_SETS[name]


# bounds are inclusive up to rounding (2 * (0.06 + 0.006) is not exactly 0.132)
_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Verdict:
    """Outcome of one requirement."""

    metric: str
    label: str
    unit: str
    value: float
    minimum: float | None
    maximum: float | None
    passed: bool
    margin: float
    margin_relative: float | None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (infinite values become None)."""
        out = dataclasses.asdict(self)
        for k, v in out.items():
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
        return out


def evaluate(metrics: Any, requirements: RequirementSet = THESIS_TABLE_2_2) -> list[Verdict]:
    """Evaluate metrics against a requirement set.

    Parameters
    ----------
    metrics : ElementMetrics or mapping
        Object with the metric attributes, or a dict of them.
    requirements : RequirementSet, optional
        Default Okken (2021), Table 2.2.

    Returns
    -------
    list of Verdict
        One per requirement, in order. ``margin`` is the distance to the nearest
        bound in the metric's unit, positive when passing.

    Examples
    --------
    >>> v = evaluate({"torque_range_nm": 11.0, "free_travel_rad": 0.1,
    ...               "min_stiffness_nm_per_rad": 30, "dynamic_range": 3,
    ...               "outer_diameter_m": 0.13, "thickness_m": 0.04, "element_mass_kg": 0.5})
    >>> [x.passed for x in v]
    [True, True, True, True, True, True, True]
    >>> round(v[1].margin, 6)
    1.0
    """
    get = metrics.get if isinstance(metrics, Mapping) else lambda k: getattr(metrics, k, None)
    out = []
    for req in requirements.requirements:
        value = get(req.metric)
        if value is None:
            raise input_error("metrics", f"include {req.metric}", None)
        value = float(value)
        margins = []
        if req.minimum is not None:
            margins.append((value - req.minimum, req.minimum))
        if req.maximum is not None:
            margins.append((req.maximum - value, req.maximum))
        margin, bound = min(margins, key=lambda m: m[0])
        rel = margin / abs(bound) if bound else None
        out.append(
            Verdict(
                metric=req.metric,
                label=req.label,
                unit=req.unit,
                value=value,
                minimum=req.minimum,
                maximum=req.maximum,
                # A metric that is not finite (a diverged or broken model) never passes.
                passed=bool(math.isfinite(value) and margin >= -_TOLERANCE * max(abs(bound), 1.0)),
                margin=margin,
                margin_relative=rel,
            )
        )
    return out
