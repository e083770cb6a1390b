"""Bill of materials of an element design: magnets, printed parts and fasteners.

Every figure comes from the core's model of the design (:mod:`magsea.core.element`,
:mod:`magsea.core.layout`), so the BOM agrees with the metrics by construction:

- Magnets: the count, size and grade of :func:`magsea.core.element.bill_of_materials`
  and, per pocket, the magnetisation direction of :func:`magsea.core.layout.
  element_layout` at rest, said the way it is assembled (which face is north). The order
  quantity adds spares by a stated policy (:class:`SparePolicy`).
- Printed parts: the two hubs, ``hub_motor`` (the hub ``design.motor_side_hub`` names)
  and ``hub_output``, with the solid volume of the hubs the CAD export builds
  (:func:`magsea.core.hub_geometry.hub_bodies`, which the metrics integrate too), the
  material density and the fill fraction (infill and walls) the design states; mass =
  volume x density x fill, the metrics' hub mass for the default geometry.
- Fasteners: from the hubs' shaft interfaces (:class:`magsea.core.hub_geometry.
  HubGeometry`: a keyed bore, or flange holes on a bolt circle) and :class:`Fasteners`,
  after the prototype of Okken (2021), ch. III-A (a central flanged bearing, one clamp
  bolt into an embedded nut, nuts epoxied into the hubs to attach motor and load).
  Lengths are rounded up to the ISO 4762 series; masses are estimates (steel, stated
  below), reported beside the design's own ``hardware_mass_kg``, which is what the
  metrics count.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from magsea.core.element import (
    PLA_DENSITY_KG_PER_M3,
    ElementDesign,
    bill_of_materials,
)
from magsea.core.encoding import plain
from magsea.core.hub_geometry import HubBody, HubGeometry, hub_bodies
from magsea.core.layout import MagnetPose, element_layout
from magsea.core.presets import CF_NYLON_DENSITY_KG_PER_M3
from magsea.errors import input_error

__all__ = [
    "BOM_COLUMNS",
    "BillOfMaterials",
    "BomRow",
    "Fasteners",
    "SparePolicy",
    "bom_csv",
    "build_bom",
    "flange_screw",
    "pocket_table",
]

#: Columns of the BOM CSV, units in the names.
BOM_COLUMNS = (
    "item", "category", "description", "quantity", "order_quantity", "size_mm", "material",
    "mass_each_kg", "mass_kg", "volume_each_m3", "notes",
)  # fmt: skip
#: Standard lengths of ISO 4762 socket head cap screws, mm.
ISO_4762_LENGTHS_MM = (6, 8, 10, 12, 16, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 80, 90, 100)
#: ISO metric coarse threads magsea sizes fasteners with: nominal diameter -> (hex nut
#: width across flats, nut height, head diameter, head height), mm (ISO 4032, ISO 4762).
METRIC_SIZES_MM: dict[str, tuple[float, float, float, float, float]] = {
    # name: (diameter, nut across flats, nut height, head diameter, head height)
    "M2.5": (2.5, 5.0, 2.0, 4.5, 2.5),
    "M3": (3.0, 5.5, 2.4, 5.5, 3.0),
    "M4": (4.0, 7.0, 3.2, 7.0, 4.0),
    "M5": (5.0, 8.0, 4.7, 8.5, 5.0),
    "M6": (6.0, 10.0, 5.2, 10.0, 6.0),
    "M8": (8.0, 13.0, 6.8, 13.0, 8.0),
}
#: Density of steel fasteners for the mass estimate, kg/m^3.
STEEL_DENSITY_KG_PER_M3 = 7850.0
#: Known hub materials by density (the design states a density, not a name).
_MATERIALS = {
    PLA_DENSITY_KG_PER_M3: "PLA",
    CF_NYLON_DENSITY_KG_PER_M3: "carbon-fibre-filled nylon (Okken (2021), ch. 3)",
}


@dataclass(frozen=True)
class SparePolicy:
    """How many magnets to order beyond the count: ``max(minimum, ceil(fraction x count))``.

    Sintered NdFeB blocks chip when they snap together and a pocket glued with the wrong
    pole out is hard to undo, so a few spares of the same batch (same Br) belong in the
    order. Default: 10 %, at least 2.

    Examples
    --------
    >>> SparePolicy().spares(12), SparePolicy(fraction=0.0, minimum=0).spares(12)
    (2, 0)
    """

    fraction: float = 0.10
    minimum: int = 2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fraction) and 0 <= self.fraction <= 1):
            raise input_error("spare_fraction", "lie in [0, 1]", self.fraction, allowed="[0, 1]")
        if (
            isinstance(self.minimum, bool)
            or not isinstance(self.minimum, int)
            or not (0 <= self.minimum <= 100)
        ):
            raise input_error("spare_minimum", "be an integer in 0..100", self.minimum)

    def spares(self, count: int) -> int:
        """Spares to order for ``count`` magnets."""
        return max(self.minimum, math.ceil(self.fraction * count - 1e-9))

    @property
    def text(self) -> str:
        """The policy in words."""
        return (
            f"order quantity = count + max({self.minimum}, ceil({self.fraction:g} x count)) "
            "spares of the same batch (chipping, a pole glued the wrong way)"
        )


@dataclass(frozen=True)
class Fasteners:
    """What the hub geometry does not fix about the fasteners.

    The shaft interfaces themselves (bore and keyway, flange holes on a bolt circle, the
    centre bore) are those of :class:`magsea.core.hub_geometry.HubGeometry`, the one
    definition the CAD solids, the metrics and this BOM share.

    Parameters
    ----------
    mating_flange_thickness_m : float
        Thickness of the motor or load flange the flange screws pass through, m.
    clamp_screw : str
        Thread of the central clamp screw of Okken (2021), ch. III-A (``M2.5`` .. ``M8``),
        used when neither hub has a keyed bore (the centre is free).
    """

    mating_flange_thickness_m: float = 5e-3
    clamp_screw: str = "M5"

    def __post_init__(self) -> None:
        value = self.mating_flange_thickness_m
        if not (_is_number(value) and 0 < value < 0.5):
            raise input_error("mating_flange_thickness_m", "lie in (0, 0.5) m", value,
                              allowed="(0, 0.5)")  # fmt: skip
        if self.clamp_screw not in METRIC_SIZES_MM:
            raise input_error("clamp_screw", f"be one of {', '.join(METRIC_SIZES_MM)}",
                              self.clamp_screw, allowed=", ".join(METRIC_SIZES_MM))  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dataclasses.asdict(self)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


#: ISO 273 medium clearance holes, mm, by thread.
ISO_273_MEDIUM_MM = {"M2.5": 2.9, "M3": 3.4, "M4": 4.5, "M5": 5.5, "M6": 6.6, "M8": 9.0}


def flange_screw(hole_diameter_m: float) -> str:
    """The largest thread whose ISO 273 medium clearance hole fits ``hole_diameter_m``.

    Examples
    --------
    >>> flange_screw(4.5e-3), flange_screw(3.5e-3)
    ('M4', 'M3')
    """
    best = None
    for name, hole in ISO_273_MEDIUM_MM.items():
        if hole <= hole_diameter_m * 1e3 + 1e-9:
            best = name
    if best is None:
        raise input_error("flange_hole_diameter_m", "fit an M2.5 screw at least (>= 2.9 mm)",
                          hole_diameter_m, allowed="[0.0029, 0.5)")  # fmt: skip
    return best


@dataclass(frozen=True)
class BomRow:
    """One line of the bill of materials (SI units; ``size_mm`` for people)."""

    item: str
    category: Literal["magnet", "printed part", "fastener", "bearing", "consumable"]
    description: str
    quantity: int
    order_quantity: int
    size_mm: str = ""
    material: str = ""
    mass_each_kg: float | None = None
    mass_kg: float | None = None
    volume_each_m3: float | None = None
    notes: str = ""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return plain(dataclasses.asdict(self))


@dataclass(frozen=True)
class BillOfMaterials:
    """The rows, the magnet pockets and the assumptions behind them.

    Attributes
    ----------
    rows : tuple of BomRow
        Magnets first, then printed parts, fasteners, bearing and consumables.
    pockets : list of dict
        One per magnet (:func:`pocket_table`).
    assumptions : list of str
        Every assumption the rows rest on, in words.
    magnet_mass_kg, printed_mass_kg : float
        Totals; equal to the metrics' magnet and hub mass.
    fastener_mass_estimate_kg : float
        Estimated steel mass of the fasteners and bearing (not in the metrics).
    hardware_mass_kg : float
        The design's ``hardware_mass_kg``, which the metrics' element mass includes.
    element_mass_kg : float
        Magnets + printed parts + ``hardware_mass_kg`` (= the metrics' element mass).
    geometry : HubGeometry
        The hubs' clearances and shaft interfaces.
    fasteners : Fasteners
    spare_policy : SparePolicy
    """

    rows: tuple[BomRow, ...]
    pockets: list[dict[str, Any]]
    assumptions: list[str]
    magnet_mass_kg: float
    printed_mass_kg: float
    fastener_mass_estimate_kg: float
    hardware_mass_kg: float
    element_mass_kg: float
    geometry: HubGeometry
    fasteners: Fasteners
    spare_policy: SparePolicy = field(default_factory=SparePolicy)

    def row(self, item: str) -> BomRow:
        """The row named ``item``."""
        for r in self.rows:
            if r.item == item:
                return r
        raise input_error("item", f"name a BOM row ({', '.join(r.item for r in self.rows)})", item)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict: ``rows``, ``pockets``, ``assumptions`` and the totals."""
        return plain(
            {
                "rows": [r.to_dict() for r in self.rows],
                "pockets": self.pockets,
                "assumptions": list(self.assumptions),
                "magnet_mass_kg": self.magnet_mass_kg,
                "printed_mass_kg": self.printed_mass_kg,
                "fastener_mass_estimate_kg": self.fastener_mass_estimate_kg,
                "hardware_mass_kg": self.hardware_mass_kg,
                "element_mass_kg": self.element_mass_kg,
                "geometry": self.geometry.to_dict(),
                "fasteners": self.fasteners.to_dict(),
                "spare_policy": dataclasses.asdict(self.spare_policy)
                | {"text": self.spare_policy.text},
            }
        )

    def to_csv(self) -> str:
        """The rows as CSV (:data:`BOM_COLUMNS`), then the assumptions as ``#`` comments.

        The comment lines are skipped by :func:`magsea.core.tables.csv_rows` with
        ``comments=True``, so the file reads back as data.
        """
        return bom_csv([dataclasses.asdict(r) for r in self.rows], self.assumptions)


def bom_csv(rows: list[dict[str, Any]], assumptions: list[str]) -> str:
    """BOM rows (dicts with the :data:`BOM_COLUMNS`) as CSV, the assumptions as ``#`` lines.

    Examples
    --------
    >>> print(bom_csv([{"item": "magnet", "quantity": 12, "mass_kg": 0.5}], ["spares: 2"]))
    item,category,description,quantity,order_quantity,size_mm,material,mass_each_kg,mass_kg,volume_each_m3,notes
    magnet,,,12,,,,,0.5,,
    # spares: 2
    <BLANKLINE>
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(BOM_COLUMNS)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in BOM_COLUMNS])
    for text in assumptions:
        writer.writerow([f"# {text}"])
    return buf.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _mm(*values: float) -> str:
    return " x ".join(f"{v * 1e3:.4g}" for v in values)


def _material(density: float) -> str:
    for known, name in _MATERIALS.items():
        if abs(density - known) < 1e-9:
            return name
    return f"printed polymer ({density:g} kg/m^3)"


def pocket_table(design: ElementDesign) -> list[dict[str, Any]]:
    """Every magnet pocket at rest with the way its magnet goes in.

    Box magnets are magnetised through their width ``a``; the north face is the one the
    magnetisation points to. ``north_face`` says whether it faces the arm's contact face
    (the gap to the other hub) or the other magnet of the same wedge. Arc magnets are
    magnetised along the arc; ``north_face`` names the end face (counter-clockwise or
    clockwise) that is north.

    Returns
    -------
    list of dict
        ``pocket`` (e.g. ``inner-0-ccw``), ``hub``, ``arm``, ``edge``, ``centre_x_m``,
        ``centre_y_m``, ``magnetisation_angle_deg`` (direction of M in the element frame,
        x towards the inner hub's arm 0), ``north_face``.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> rows = pocket_table(get_preset("okken2021-prototype"))
    >>> len(rows), rows[0]["pocket"], rows[0]["north_face"]
    (12, 'inner-0-cw', 'towards the other magnet of the wedge')
    """
    rows = []
    for pose in element_layout(design, 0.0).magnets:
        rows.append(_pocket(pose))
    return rows


def _pocket(pose: MagnetPose) -> dict[str, Any]:
    m = pose.magnetisation_direction
    cx, cy = float(pose.centre_m[0]), float(pose.centre_m[1])
    if pose.shape == "box":
        phi = math.atan2(cy, cx)
        # the gap side of a magnet on edge e is e times the counter-clockwise tangent
        gapward = pose.edge * np.array([-math.sin(phi), math.cos(phi), 0.0])
        to_gap = float(np.dot(m, gapward)) > 0
        north = (
            "towards the contact face (gap)" if to_gap else "towards the other magnet of the wedge"
        )
        edge = "ccw" if pose.edge > 0 else "cw"
        name = f"{pose.hub}-{pose.arm}-{edge}"
    else:
        north = "counter-clockwise end face" if pose.polarity > 0 else "clockwise end face"
        name = f"{pose.hub}-{pose.arm}"
    return {
        "pocket": name,
        "hub": pose.hub,
        "arm": pose.arm,
        "edge": pose.edge,
        "centre_x_m": cx,
        "centre_y_m": cy,
        "magnetisation_angle_deg": math.degrees(math.atan2(float(m[1]), float(m[0]))),
        "north_face": north,
    }


def _screw_length_mm(need_mm: float) -> int:
    for length in ISO_4762_LENGTHS_MM:
        if length >= need_mm - 1e-9:
            return length
    return ISO_4762_LENGTHS_MM[-1]


def _screw_mass_kg(size: str, length_mm: float) -> float:
    d, _, _, head_d, head_h = METRIC_SIZES_MM[size]
    shank = math.pi / 4 * (0.85 * d) ** 2 * length_mm  # stress area ~ (0.85 d)^2
    head = math.pi / 4 * head_d**2 * head_h * 0.85  # less the hex socket
    return (shank + head) * 1e-9 * STEEL_DENSITY_KG_PER_M3


def _nut_mass_kg(size: str) -> float:
    d, s, m, _, _ = METRIC_SIZES_MM[size]
    hexagon = math.sqrt(3) / 2 * s**2
    return (hexagon - math.pi / 4 * d**2) * m * 1e-9 * STEEL_DENSITY_KG_PER_M3


def _fastener_rows(
    design: ElementDesign, geometry: HubGeometry, fasteners: Fasteners,
    bodies: dict[str, HubBody], notes: list[str],
) -> tuple[list[BomRow], float]:  # fmt: skip
    rows: list[BomRow] = []
    mass = 0.0
    by_role = {b.role: b for b in bodies.values()}
    flanges = [b for b in by_role.values() if b.interface == "flange"]
    keyed = [b for b in by_role.values() if b.interface == "bore_key"]
    thickness_mm = (design.magnet_height_m * design.thickness_scale + design.axial_margin_m) * 1e3
    if flanges:
        size = flange_screw(geometry.flange_hole_diameter_m)
        d, _, nut_h, _, _ = METRIC_SIZES_MM[size]
        # the holes run through the flange hub's end plate; the nut sits at its far side
        plate_mm = min(1e3 * (b.z_plate_m[1] - b.z_plate_m[0]) for b in flanges)
        need = fasteners.mating_flange_thickness_m * 1e3 + min(plate_mm, 1.5 * d + nut_h)
        length = _screw_length_mm(need)
        count = len(flanges) * geometry.flange_hole_count
        each = _screw_mass_kg(size, length)
        where = " and ".join(f"hub_{b.role}" for b in flanges)
        rows.append(BomRow(
            "flange_screw", "fastener", f"socket head cap screw ISO 4762 {size} x {length}",
            count, count, f"{size} x {length}", "steel 8.8", each, each * count, None,
            f"{geometry.flange_hole_count} per flange hub ({where}) in "
            f"{geometry.flange_hole_diameter_m * 1e3:g} mm holes on a "
            f"{2 * geometry.flange_circle_radius_m * 1e3:.4g} mm bolt circle",
        ))  # fmt: skip
        nut = _nut_mass_kg(size)
        rows.append(BomRow(
            "flange_nut", "fastener", f"hex nut ISO 4032 {size}, embedded", count, count, size,
            "steel 8", nut, nut * count, None,
            "epoxied into nut pockets behind the flange holes (Okken (2021), ch. III-A)",
        ))  # fmt: skip
        mass += count * (each + nut)
        notes.append(
            f"Flange screws: thread from the {geometry.flange_hole_diameter_m * 1e3:g} mm "
            f"clearance holes (ISO 273 medium: {size}); length = load flange "
            f"{fasteners.mating_flange_thickness_m * 1e3:g} mm + engagement min(end plate "
            f"{plate_mm:.4g} mm, 1.5 d + nut height) = {need:.3g} mm, rounded up to the ISO "
            f"4762 series ({length} mm)."
        )
    if keyed and geometry.key_width_m > 0 and geometry.key_depth_m > 0:
        kw = geometry.key_width_m * 1e3
        kh = 2.0 * geometry.key_depth_m * 1e3  # as deep in the shaft as in the hub
        for body in keyed:
            # the bore runs through the hub's plate and, for the inner hub, its layer part
            top = body.z_layer_m[1] if body.hub == "inner" else body.z_plate_m[1]
            key_len = 1e3 * (top - body.z_plate_m[0])
            key_mass = kw * kh * key_len * 1e-9 * STEEL_DENSITY_KG_PER_M3
            rows.append(BomRow(
                "key", "fastener", f"parallel key DIN 6885 A {kw:g} x {kh:.3g} x {key_len:.0f} "
                "(cut to length)", 1, 1, f"{kw:g} x {kh:.3g} x {key_len:.0f}", "steel C45",
                key_mass, key_mass, None,
                f"in the {geometry.bore_diameter_m * 1e3:g} mm bore of hub_{body.role}",
            ))  # fmt: skip
            mass += key_mass
            notes.append(
                f"Key: width of the keyway ({kw:g} mm), height twice its depth beyond the bore "
                f"({kh:.3g} mm, half in the shaft), length the hub's bore ({key_len:.4g} mm); "
                "check against DIN 6885 for the shaft you use."
            )
    if not keyed:  # the centre is free: the prototype's clamp screw (Okken (2021), ch. III-A)
        clamp = fasteners.clamp_screw
        _, _, clamp_nut_h, _, _ = METRIC_SIZES_MM[clamp]
        length = _screw_length_mm(thickness_mm - 0.5 * clamp_nut_h)
        each = _screw_mass_kg(clamp, length)
        rows.append(BomRow(
            "clamp_screw", "fastener", f"socket head cap screw ISO 4762 {clamp} x {length}", 1,
            1, f"{clamp} x {length}", "steel 8.8", each, each, None,
            "through the upper hub into the nut embedded in the lower hub (Okken (2021), "
            "ch. III-A)",
        ))  # fmt: skip
        nut = _nut_mass_kg(clamp)
        rows.append(BomRow(
            "clamp_nut", "fastener", f"hex nut ISO 4032 {clamp}, embedded", 1, 1, clamp,
            "steel 8", nut, nut, None, "epoxied into the lower hub",
        ))  # fmt: skip
        mass += each + nut
        notes.append(
            f"Clamp screw: length about the element thickness {thickness_mm:.4g} mm less half "
            f"a nut, rounded up to the ISO 4762 series ({length} mm)."
        )
        shaft_d = METRIC_SIZES_MM[clamp][0] * 1e-3
        carried = f"the {clamp} clamp screw"
    else:
        notes.append(
            "No clamp screw: the motor shaft runs through the keyed bore at the centre; hold "
            "the hubs axially on the shaft (a retaining ring or a shaft-end screw, not listed)."
        )
        shaft_d = geometry.bore_diameter_m
        carried = "the motor shaft"
    bore = shaft_d * 1e3
    outer = max(2.0 * bore, bore + 8.0)
    width = max(4.0, 0.5 * bore)
    ring = math.pi / 4 * (outer**2 - bore**2) * width * 1e-9
    bearing_mass = ring * STEEL_DENSITY_KG_PER_M3 * 0.6  # rings, balls and cage ~60 % full
    rows.append(BomRow(
        "bearing", "bearing", f"flanged deep-groove ball bearing, bore {bore:g} mm", 1, 1,
        f"{bore:g} x ~{outer:g} x ~{width:g}", "steel", bearing_mass, bearing_mass, None,
        f"in the centre on {carried}, the two hubs turning against each other on it (Okken "
        "(2021), ch. III-A); outer diameter and width typical: choose the part and its seat",
    ))  # fmt: skip
    mass += bearing_mass
    if flanges and keyed and geometry.pilot_diameter_m < outer * 1e-3:
        notes.append(
            f"The flange hub's centre bore (pilot_diameter_m = {geometry.pilot_diameter_m * 1e3:g}"
            f" mm) is no seat for a bearing on a {bore:g} mm shaft (about {outer:g} mm outside):"
            " widen it to the bearing chosen, or carry the hubs another way."
        )
    rows.append(BomRow(
        "epoxy", "consumable", "two-part epoxy for the embedded nuts (and magnets, if glued)",
        1, 1, "", "epoxy", None, None, None, "",
    ))  # fmt: skip
    notes.append(
        f"Fastener masses are estimates (steel {STEEL_DENSITY_KG_PER_M3:g} kg/m^3, screw shank "
        "at the stress area); the metrics' element mass counts the design's hardware_mass_kg "
        f"({design.hardware_mass_kg * 1e3:.4g} g) instead."
    )
    return rows, mass


def build_bom(
    design: ElementDesign,
    *,
    geometry: HubGeometry | None = None,
    fasteners: Fasteners | None = None,
    spares: SparePolicy | None = None,
) -> BillOfMaterials:
    """The bill of materials of a design.

    Parameters
    ----------
    design : ElementDesign
        The element.
    geometry : HubGeometry, optional
        Clearances and shaft interfaces of the printed hubs (the CAD export's; defaults
        when omitted, which is what the metrics integrate).
    fasteners : Fasteners, optional
        Load flange thickness and clamp screw (defaults: :class:`Fasteners`).
    spares : SparePolicy, optional
        Spare magnets to order (default 10 %, at least 2).

    Returns
    -------
    BillOfMaterials

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> bom = build_bom(get_preset("okken2021-prototype"))
    >>> m = bom.row("magnet")
    >>> m.quantity, m.order_quantity, m.size_mm
    (12, 14, '12 x 30 x 12')
    """
    geometry = geometry or HubGeometry()
    fasteners = fasteners or Fasteners()
    spares = spares or SparePolicy()
    core = bill_of_materials(design)
    count = int(core["magnet_count"])
    notes: list[str] = [f"Magnets: {spares.text}."]
    if design.magnet_type == "box":
        a, b, h = core["magnet_size_m"]
        size = _mm(a, b, h)
        desc = (
            f"NdFeB block {design.magnet_grade}, {size} mm (a x b x h), magnetised through "
            f"a = {a * 1e3:.4g} mm"
        )
        per_hub = f"{2 * design.n_arms} per hub, two per arm in a V (Okken (2021) Fig. 5.7)"
    else:
        r1, r2, h = core["magnet_size_m"]
        span = math.degrees(core["magnet_span_rad"])
        size = f"R{r1 * 1e3:.4g} - R{r2 * 1e3:.4g} x {span:.4g} deg x {h * 1e3:.4g}"
        desc = (
            f"NdFeB arc segment {design.magnet_grade}, radii {r1 * 1e3:.4g}..{r2 * 1e3:.4g} mm, "
            f"span {span:.4g} deg, height {h * 1e3:.4g} mm, magnetised along the arc"
        )
        per_hub = f"{design.n_arms} per hub, one per arm"
    if design.thickness_scale != 1.0:
        notes.append(
            f"Magnet height is h x thickness_scale = {design.magnet_height_m * 1e3:.4g} x "
            f"{design.thickness_scale:g} mm, as the model stacks it; a stack of standard "
            "blocks of that total height behaves the same."
        )
    each = float(core["magnet_mass_each_kg"])
    volume_each = each / design.magnet_density_kg_per_m3
    rows = [
        BomRow(
            "magnet", "magnet", desc, count, count + spares.spares(count), size,
            f"sintered NdFeB {design.magnet_grade} ({design.magnet_density_kg_per_m3:g} kg/m^3)",
            each, float(core["magnet_mass_kg"]), volume_each,
            f"{per_hub}; faces across every gap repel (north facing north); see the pocket table",
        )
    ]  # fmt: skip
    density, fill = design.hub_density_kg_per_m3, design.hub_fill_fraction
    material = _material(density)
    bodies = hub_bodies(design, geometry)
    ro = design.outer_radius_m + design.rim_width_m
    printed = 0.0
    for body in sorted(bodies.values(), key=lambda b: b.role != "motor"):
        volume = body.volume_m3
        mass = volume * density * fill
        printed += mass
        height = max(body.z_plate_m[1], body.z_layer_m[1]) - min(body.z_plate_m[0],
                                                                  body.z_layer_m[0])  # fmt: skip
        side = "motor" if body.role == "motor" else "load"
        rows.append(BomRow(
            f"hub_{body.role}", "printed part",
            f"{body.hub} hub (the {side} side, {body.interface.replace('_', ' + ')}), printed",
            1, 1, f"D{2 * ro * 1e3:.4g} x {height * 1e3:.4g}", material, mass, mass, volume,
            f"solid volume x {density:g} kg/m^3 x fill {fill:g}; the CAD export's hub_"
            f"{body.role}.stl",
        ))  # fmt: skip
    notes.append(
        f"Printed parts: solid volume of the hubs as the CAD export builds them "
        f"(magsea.core.hub_geometry: pockets with {geometry.pocket_clearance_m * 1e3:g} mm "
        f"clearance, running clearances, the shaft interfaces) x density {density:g} kg/m^3 "
        f"({material}) x effective fill {fill:g} (walls and infill; 0.4 is about 3 "
        "perimeters, 4 top/bottom layers and 20 % infill on these sections)."
    )
    hardware, fastener_mass = _fastener_rows(design, geometry, fasteners, bodies, notes)
    rows.extend(hardware)
    magnet_mass = float(core["magnet_mass_kg"])
    return BillOfMaterials(
        rows=tuple(rows),
        pockets=pocket_table(design),
        assumptions=notes,
        magnet_mass_kg=magnet_mass,
        printed_mass_kg=printed,
        fastener_mass_estimate_kg=fastener_mass,
        hardware_mass_kg=design.hardware_mass_kg,
        element_mass_kg=magnet_mass + printed + design.hardware_mass_kg,
        geometry=geometry,
        fasteners=fasteners,
        spare_policy=spares,
    )
