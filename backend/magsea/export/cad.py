"""CAD of the two printed hubs: build123d solids, STEP/STL/DXF, and checks that mean something.

The solids are those of :mod:`magsea.core.hub_geometry` (the geometry definition the
element metrics integrate), around the magnets of :mod:`magsea.core.layout`. Lengths
inside the CAD are millimetres (what STEP readers and slicers expect); everything this
module returns is SI with the unit in the name.

build123d (on OpenCascade) is the optional extra ``magsea[cad]``; it is imported only
when a model is built, and its absence is a :class:`~magsea.errors.MissingExtraError`
naming the extra.

The checks (:func:`run_checks`):

- ``solids``: each hub is one valid solid whose shells are closed, and its STL mesh is
  watertight (every edge in exactly two triangles, oriented consistently);
- ``volume``: each solid's volume against :func:`magsea.core.hub_geometry.hub_bodies`
  (what the metrics use), within 1 %;
- ``pockets``: the exported STEP read back; for every magnet of the element model, the
  pocket walls are found on the solid at the magnet's faces plus the clearance, the
  pocket centre from opposite walls is compared with the magnet's centre, and the wall
  between pocket and contact face is measured against ``face_setback_m - clearance``;
- ``magnets``: the magnets, as solids in their poses, intersect no hub;
- ``contact``: the inner hub turned by 0 and +-free travel: the hubs' common volume is
  zero, their distance at rest the smallest clearance, and 0 at +-free travel (from 5
  arms on measured on one period of the arms, see :func:`_contact_windows`).
"""

from __future__ import annotations

import importlib.util
import io
import math
import struct
import tempfile
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from magsea.core.element import ElementDesign
from magsea.core.hub_geometry import (
    HubBody,
    HubGeometry,
    arc_pocket_half_span_rad,
    check_fits,
    hub_bodies,
)
from magsea.core.layout import MagnetPose, element_layout
from magsea.errors import MissingExtraError

MM = 1e3  # millimetres per metre
#: The largest relative difference between a solid's volume and the geometry definition.
VOLUME_RTOL = 0.01
#: Tolerance of the pocket check (wall positions and centres), m.
POCKET_TOL_M = 1e-6
#: Tolerance of the contact check (distances), m; volumes are compared with its cube.
CONTACT_TOL_M = 1e-6
ROLES = ("motor", "output")
#: What the studio says when the CAD extra is missing.
CAD_MISSING_MESSAGE = (
    "CAD export needs the optional extra magsea[cad] (build123d on OpenCascade); "
    "install it with: pip install 'magsea[cad]'"
)


def cad_available() -> bool:
    """Whether the CAD extra (build123d) is installed, without importing it."""
    try:
        return importlib.util.find_spec("build123d") is not None
    except (ImportError, ValueError):  # a module entry of None: blocked on purpose
        return False


def require_cad() -> None:
    """Raise :class:`~magsea.errors.MissingExtraError` (naming ``magsea[cad]``) when the
    CAD extra is not installed."""
    _bd()


def _bd() -> Any:
    """build123d, or an error naming the extra."""
    try:
        import build123d
    except ImportError as exc:
        msg = f"{CAD_MISSING_MESSAGE} ({exc})."
        raise MissingExtraError(msg, field="cad", value="magsea[cad]") from None
    return build123d


@dataclass
class CadModel:
    """Both hubs of a design as solids (mm), with the magnets in their pockets.

    Attributes
    ----------
    design : ElementDesign
        The element.
    geometry : HubGeometry
        Clearances and shaft interfaces.
    bodies : dict
        ``{"inner": HubBody, "outer": HubBody}``: what the metrics use.
    solids : dict
        ``{"inner": Part, "outer": Part}`` (build123d, mm).
    profiles : dict
        The mid-plane (``z = 0``) section of each hub as a build123d sketch, mm.
    plates : dict
        The section of each hub's end plate (the disc less its shaft interface), mm.
    magnets : list of (MagnetPose, Part)
        Every magnet of the element model at rest and its solid, mm.
    """

    design: ElementDesign
    geometry: HubGeometry
    bodies: dict[str, HubBody]
    solids: dict[str, Any]
    profiles: dict[str, Any]
    plates: dict[str, Any]
    magnets: list[tuple[MagnetPose, Any]]

    def hub_of(self, role: str) -> str:
        """``"inner"`` or ``"outer"``: the hub on the motor or output side."""
        motor = self.design.motor_side_hub
        return motor if role == "motor" else ("outer" if motor == "inner" else "inner")

    def printed_mass_kg(self, hub: str) -> float:
        """Printed mass of a hub: solid volume x density x fill fraction, kg."""
        d = self.design
        volume = float(self.solids[hub].volume) / MM**3
        return volume * d.hub_density_kg_per_m3 * d.hub_fill_fraction


def _wedge(bd: Any, centre_rad: float, half_rad: float, radius_mm: float) -> Any:
    """A convex polygon covering the wedge ``centre +- half`` out to ``radius``."""
    phis = np.linspace(centre_rad - half_rad, centre_rad + half_rad, 9)
    pts = [(0.0, 0.0)] + [(2 * radius_mm * math.cos(p), 2 * radius_mm * math.sin(p)) for p in phis]
    return bd.Polygon(*pts, align=None)


def _pocket_sketch(bd: Any, pose: MagnetPose, design: ElementDesign, geo: HubGeometry) -> Any:
    """The footprint of one magnet's pocket, mm (in the arm; see hub_geometry)."""
    c, s = geo.pocket_clearance_m, design.face_setback_m
    r1, r2 = design.inner_radius_m, design.outer_radius_m
    if pose.shape == "arc":
        half = arc_pocket_half_span_rad(design, geo)
        ring = bd.Circle((r2 + c) * MM) - bd.Circle((r1 - c) * MM)
        return ring & _wedge(bd, pose.angle_rad, half, (r2 + c) * MM)
    a = design.magnet_width_m
    v1, v2 = max(s - c, 0.0), s + a + c
    u1, u2 = r1 - c, r2 + c
    phi = pose.angle_rad - 0.5 * math.pi  # the wedge edge the magnet lies along
    radial = np.array([math.cos(phi), math.sin(phi)])
    tangent = np.array([-math.sin(phi), math.cos(phi)])
    centre = 0.5 * (u1 + u2) * radial - pose.edge * 0.5 * (v1 + v2) * tangent
    rect = bd.Rectangle((u2 - u1) * MM, (v2 - v1) * MM, rotation=math.degrees(phi))
    return bd.Pos(centre[0] * MM, centre[1] * MM) * rect


def _interface_sketch(bd: Any, kind: str, geo: HubGeometry) -> Any:
    if kind == "bore_key":
        r = 0.5 * geo.bore_diameter_m * MM
        cut = bd.Circle(r)
        if geo.key_width_m > 0 and geo.key_depth_m > 0:
            depth = r + geo.key_depth_m * MM
            key = bd.Rectangle(geo.key_width_m * MM, depth, align=(bd.Align.CENTER, bd.Align.MIN))
            cut = cut + key
        return cut
    rh = 0.5 * geo.flange_hole_diameter_m * MM
    rb = geo.flange_circle_radius_m * MM
    n = geo.flange_hole_count
    holes = [bd.Pos(rb * math.cos(2 * math.pi * k / n), rb * math.sin(2 * math.pi * k / n))
             * bd.Circle(rh) for k in range(n)]  # fmt: skip
    cut = holes[0] + holes[1:]
    if geo.pilot_diameter_m > 0:
        cut = cut + bd.Circle(0.5 * geo.pilot_diameter_m * MM)
    return cut


def _prism(bd: Any, sketch: Any, z0_m: float, z1_m: float) -> Any:
    return bd.Pos(0, 0, z0_m * MM) * bd.extrude(sketch, (z1_m - z0_m) * MM)


def build_model(design: ElementDesign, geometry: HubGeometry | None = None) -> CadModel:
    """Build both hubs (and the magnets) of a design as build123d solids.

    Parameters
    ----------
    design : ElementDesign
        Any valid element (box magnets in the V of Okken (2021) Fig. 5.7, or arcs).
    geometry : HubGeometry, optional
        Clearances and shaft interfaces (defaults when omitted).

    Returns
    -------
    CadModel
        The solids in mm, with the geometry definition's volumes beside them.

    Raises
    ------
    MissingExtraError
        When build123d is not installed.
    DesignError
        When a part does not fit (e.g. the rim left outside the inner hub's arms).
    """
    bd = _bd()
    geo = geometry or HubGeometry()
    radii = check_fits(design, geo)
    bodies = hub_bodies(design, geo)
    layout = element_layout(design, 0.0)
    n, beta = design.n_arms, design.beta_rad
    sector = 2 * math.pi / n
    h = design.magnet_height_m * design.thickness_scale
    c = geo.pocket_clearance_m
    ro = radii["outer"] * MM
    offsets = {"inner": 0.0, "outer": 0.5 * sector}
    solids: dict[str, Any] = {}
    profiles: dict[str, Any] = {}
    plates: dict[str, Any] = {}
    magnets: list[tuple[MagnetPose, Any]] = []
    for hub in ("inner", "outer"):
        body = bodies[hub]
        if hub == "inner":
            reach = radii["arm_outer"] * MM
            layer = bd.Circle(radii["core"] * MM)
            ring = bd.Circle(reach)
        else:
            reach = ro
            layer = bd.Circle(ro) - bd.Circle(radii["rim_inner"] * MM)
            ring = bd.Circle(ro) - bd.Circle(radii["outer_arm_inner"] * MM)
        # one boolean with every arm (and below every pocket) as a tool: adding them one
        # at a time costs a boolean against a growing shape each, O(n^2) in the arms
        arms = [ring & _wedge(bd, i * sector + offsets[hub], 0.5 * beta, reach) for i in range(n)]
        layer = layer + arms
        pockets = [_pocket_sketch(bd, pose, design, geo) for pose in layout.hub(hub)]  # type: ignore[arg-type]
        interface = _interface_sketch(bd, body.interface, geo)
        part = _prism(bd, bd.Circle(ro), *body.z_plate_m) + _prism(bd, layer, *body.z_layer_m)
        # pockets: open towards the other hub's plate, c deeper than the magnet
        z_pocket = (
            (-0.5 * h - c, body.z_layer_m[1])
            if hub == "inner"
            else (body.z_layer_m[0], 0.5 * h + c)
        )
        part = part - [_prism(bd, pocket, *z_pocket) for pocket in pockets]
        z_all = (
            min(body.z_plate_m[0], body.z_layer_m[0]),
            max(body.z_plate_m[1], body.z_layer_m[1]),
        )
        part = part - _prism(bd, interface, *z_all)
        solids[hub] = part
        profiles[hub] = layer - [*pockets, interface]
        plates[hub] = bd.Circle(ro) - interface
        for pose in layout.hub(hub):  # type: ignore[arg-type]
            magnets.append((pose, _magnet_solid(bd, pose)))
    return CadModel(design=design, geometry=geo, bodies=bodies, solids=solids,
                    profiles=profiles, plates=plates, magnets=magnets)  # fmt: skip


def _magnet_solid(bd: Any, pose: MagnetPose) -> Any:
    d = pose.dimension_m * MM
    if pose.shape == "box":
        box = bd.Box(d[0], d[1], d[2])
        return bd.Pos(*(pose.centre_m * MM)) * bd.Rot(0, 0, math.degrees(pose.angle_rad)) * box
    ring = bd.Circle(d[1]) - bd.Circle(d[0])
    sketch = ring & _wedge(bd, pose.angle_rad, 0.5 * pose.span_rad, d[1])
    return bd.Pos(0, 0, -0.5 * d[2]) * bd.extrude(sketch, d[2])


# -- files ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class CadFile:
    """One file written: its name, what it holds, and the part's volume and mass."""

    name: str
    kind: str
    part: str
    volume_m3: float | None = None
    mass_kg: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


def write_files(model: CadModel, out_dir: str | Path) -> list[CadFile]:
    """Write ``hub_motor.step``, ``hub_output.step``, the same as ``.stl``, and
    ``profile.dxf`` into ``out_dir``.

    The DXF (mm) has a layer per hub with its mid-plane (``z = 0``) section, one with the
    section of its end plate (``hub_motor_plate``, ``hub_output_plate``: the shaft
    interface) and ``magnets`` with their outlines, all at rest.

    Returns
    -------
    list of CadFile
        What was written, with each part's volume and printed mass.
    """
    bd = _bd()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[CadFile] = []
    for role in ROLES:
        hub = model.hub_of(role)
        solid = model.solids[hub]
        volume = float(solid.volume) / MM**3
        mass = model.printed_mass_kg(hub)
        name = f"hub_{role}"
        bd.export_step(solid, str(out / f"{name}.step"))
        files.append(CadFile(f"{name}.step", "step", name, volume, mass))
        bd.export_stl(solid, str(out / f"{name}.stl"), tolerance=0.01, angular_tolerance=0.1)
        files.append(CadFile(f"{name}.stl", "stl", name, volume, mass))
    dxf = bd.ExportDXF(unit=bd.Unit.MM)
    for role in ROLES:
        hub = model.hub_of(role)
        dxf.add_layer(f"hub_{role}")
        dxf.add_shape(model.profiles[hub], layer=f"hub_{role}")
        dxf.add_layer(f"hub_{role}_plate")
        dxf.add_shape(model.plates[hub], layer=f"hub_{role}_plate")
    dxf.add_layer("magnets")
    for _, magnet in model.magnets:
        top = magnet.faces().sort_by(bd.Axis.Z)[-1]
        dxf.add_shape(bd.Pos(0, 0, -top.center().Z) * top, layer="magnets")
    dxf.write(str(out / "profile.dxf"))
    files.append(CadFile("profile.dxf", "dxf", "profile"))
    return files


def cad_zip(model: CadModel, report: CadReport | None = None) -> bytes:
    """The files of :func:`write_files` (and ``checks.json`` when a report is given) as a zip."""
    import json

    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory() as tmp:
        files = write_files(model, tmp)
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
            for f in files:
                zf.write(Path(tmp) / f.name, f.name)
            if report is not None:
                zf.writestr("checks.json", json.dumps(report.to_dict(), indent=2))
    return buffer.getvalue()


# -- checks --------------------------------------------------------------------------------
@dataclass(frozen=True)
class CadCheck:
    """One check: its name, whether it passed, the figure measured and its limit."""

    name: str
    passed: bool
    value: float
    limit: float
    detail: str

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


@dataclass
class CadReport:
    """All checks of a model, with the parts' figures."""

    checks: list[CadCheck] = field(default_factory=list)
    parts: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {"passed": self.passed, "checks": [c.to_dict() for c in self.checks],
                "parts": self.parts}  # fmt: skip


def stl_watertight(path: str | Path) -> tuple[bool, int, float]:
    """Whether a binary STL is a closed, consistently oriented mesh; its triangle count;
    and the volume it encloses (divergence theorem, in the file's units cubed).

    Vertices are welded by their exact coordinates; every directed edge must appear once
    and its reverse once.
    """
    data = Path(path).read_bytes()
    (count,) = struct.unpack_from("<I", data, 80)
    rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    tri = np.frombuffer(data, dtype=rec, count=count, offset=84)["v"].reshape(-1, 3)
    _, ids = np.unique(tri, axis=0, return_inverse=True)
    ids = ids.reshape(-1, 3)
    directed = np.concatenate([ids[:, [0, 1]], ids[:, [1, 2]], ids[:, [2, 0]]])
    fwd = directed[:, 0] * (ids.max() + 1) + directed[:, 1]
    rev = directed[:, 1] * (ids.max() + 1) + directed[:, 0]
    uniq, counts = np.unique(fwd, return_counts=True)
    closed = bool(np.all(counts == 1) and np.array_equal(np.sort(rev), uniq))
    v = tri.reshape(-1, 3, 3).astype(np.float64)
    volume = float(np.sum(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])))) / 6.0
    return closed, int(count), volume


def _shells_closed(solid: Any) -> bool:
    from OCP.BRep import BRep_Tool  # OpenCascade, installed with build123d

    return all(BRep_Tool.IsClosed_s(shell.wrapped) for shell in solid.shells())


def check_solids(model: CadModel, stl_dir: str | Path | None = None) -> list[CadCheck]:
    """Each hub one valid solid with closed shells; each STL watertight (when written)."""
    checks = []
    for role in ROLES:
        hub = model.hub_of(role)
        part = model.solids[hub]
        solids = part.solids()
        ok = len(solids) == 1 and part.is_valid and _shells_closed(solids[0])
        detail = (
            f"{len(solids)} solid(s), valid {part.is_valid}, shells closed {_shells_closed(part)}"
        )
        if stl_dir is not None:
            closed, triangles, mesh_mm3 = stl_watertight(Path(stl_dir) / f"hub_{role}.stl")
            rel = abs(mesh_mm3 - float(part.volume)) / float(part.volume)
            ok = ok and closed and rel <= VOLUME_RTOL
            detail += (f"; STL {triangles} triangles, watertight {closed}, encloses "
                       f"{mesh_mm3 / 1e3:.4f} cm^3 ({rel * 100:.3g} % off the solid)")  # fmt: skip
        checks.append(CadCheck(f"solids hub_{role}", ok, float(len(solids)), 1.0, detail))
    return checks


def check_volumes(model: CadModel) -> list[CadCheck]:
    """Each solid's volume against the geometry definition the metrics use (1 %)."""
    checks = []
    for role in ROLES:
        hub = model.hub_of(role)
        cad = float(model.solids[hub].volume) / MM**3
        expected = model.bodies[hub].volume_m3
        rel = abs(cad - expected) / expected
        checks.append(CadCheck(
            f"volume hub_{role}", rel <= VOLUME_RTOL, rel, VOLUME_RTOL,
            f"CAD {cad * 1e6:.4f} cm^3, geometry definition {expected * 1e6:.4f} cm^3",
        ))  # fmt: skip
    return checks


def _common_volume(shape: Any, tools: list[Any]) -> float:
    """Volume of ``shape`` inside any of ``tools`` (which do not overlap), mm^3, by one
    OpenCascade boolean with the tools as one group (build123d's ``&`` intersects the
    tools with each other, and a compound one member at a time)."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
    from OCP.BRepGProp import BRepGProp
    from OCP.collections import List_TopoDS_Shape
    from OCP.GProp import GProp_GProps

    args, group = List_TopoDS_Shape(), List_TopoDS_Shape()
    args.Append(shape.wrapped)
    for tool in tools:
        group.Append(tool.wrapped)
    op = BRepAlgoAPI_Common()
    op.SetArguments(args)
    op.SetTools(group)
    op.Build()
    if not op.IsDone():
        raise RuntimeError("OpenCascade could not intersect the magnets with a hub")
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(op.Shape(), props)
    return float(props.Mass())


def check_magnets_fit(model: CadModel) -> CadCheck:
    """The magnets in their poses overlap neither hub (volume of the overlaps).

    One boolean per hub with every magnet as a tool (the magnets do not overlap each
    other, so the common volume is the sum of the magnets' overlaps): a boolean per magnet
    and hub took 19 s for 96 magnets against 0.2 s.
    """
    worst = 0.0
    magnets = [magnet for _, magnet in model.magnets]
    for hub in ("inner", "outer"):
        worst = max(worst, _common_volume(model.solids[hub], magnets))
    worst_m3 = worst / MM**3
    limit = CONTACT_TOL_M**3 * 1e3
    return CadCheck("magnets in pockets", worst_m3 <= limit, worst_m3, limit,
                    f"magnet-hub overlap {worst:.3g} mm^3 (the larger hub's, all "
                    f"{len(model.magnets)} magnets together)")  # fmt: skip


#: From this many arms on, the contact check measures the hubs' distance on one period.
CONTACT_WINDOW_ARMS = 5


def _contact_windows(bd: Any, model: CadModel) -> tuple[Any, Any] | None:
    """One period of the inner hub (its arm 0, +-pi/N) and the outer hub within +-2 pi/N,
    for the distance of the contact check; None below :data:`CONTACT_WINDOW_ARMS` arms.

    The distance of whole hubs costs O(faces^2) (BRepExtrema): 11 s at rest for 24 arms,
    about 130 s for 64. Every clearance (radial, axial, between the arms) repeats with
    the arms, at radii away from the shaft interfaces, so one period of the inner hub
    against its neighbourhood of the outer hub (+-(pi/N + alpha) is needed) holds a
    nearest pair; both windows are parts of the solids, so their distance is never
    below the hubs'. The common volume is still taken of the whole hubs.
    """
    n = model.design.n_arms
    if n < CONTACT_WINDOW_ARMS:
        return None
    box = model.solids["inner"].bounding_box().add(model.solids["outer"].bounding_box())
    radius = max(abs(box.min.X), abs(box.max.X), abs(box.min.Y), abs(box.max.Y)) * 2.0
    z0, height = box.min.Z - 1.0, box.max.Z - box.min.Z + 2.0

    def window(solid: Any, half_rad: float) -> Any:
        wedge = bd.Pos(0, 0, z0) * bd.extrude(_wedge(bd, 0.0, half_rad, radius), height)
        return solid & wedge

    inner = window(model.solids["inner"], math.pi / n)
    return inner, window(model.solids["outer"], 2 * math.pi / n)


def check_contact(model: CadModel) -> list[CadCheck]:
    """The hubs at rest and at +-free travel: no overlap; touching exactly at +-alpha."""
    bd = _bd()
    d, geo = model.design, model.geometry
    alpha = d.free_travel_rad
    roi = check_fits(d, geo)["outer_arm_inner"]
    rest_gap = min(geo.running_clearance_m, geo.axial_clearance_m, roi * math.sin(alpha))
    checks = []
    windows = _contact_windows(bd, model)
    for delta in (0.0, alpha, -alpha):
        turn = math.degrees(delta)
        inner = model.solids["inner"].rotate(bd.Axis.Z, turn)
        outer = model.solids["outer"]
        common = inner & outer
        overlap = (float(common.volume) if common is not None else 0.0) / MM**3
        if windows is None:
            distance = float(inner.distance_to(outer)) / MM
        else:
            distance = float(windows[0].rotate(bd.Axis.Z, turn).distance_to(windows[1])) / MM
        expected = rest_gap if delta == 0.0 else 0.0
        err = abs(distance - expected)
        ok = overlap <= CONTACT_TOL_M**3 * 1e3 and err <= CONTACT_TOL_M
        checks.append(CadCheck(
            f"contact at {math.degrees(delta):+.4g} deg", ok, err, CONTACT_TOL_M,
            f"common volume {overlap * 1e9:.3g} mm^3, distance {distance * MM:.6f} mm "
            f"(expected {expected * MM:.6f} mm)",
        ))  # fmt: skip
    return checks


def _planes(shape: Any) -> list[tuple[np.ndarray, np.ndarray, Any]]:
    bd = _bd()
    out = []
    for face in shape.faces():
        if face.geom_type == bd.GeomType.PLANE:
            centre = face.center(bd.CenterOf.MASS)
            normal = face.normal_at(centre)
            out.append((np.array(tuple(centre)) / MM, np.array(tuple(normal)), face))
    return out


def _find_wall(planes: list[Any], point: np.ndarray, normal: np.ndarray, near: np.ndarray,
               reach: float) -> float | None:  # fmt: skip
    """Signed offset along ``normal`` of the plane face through ``point`` (None: none)."""
    best = None
    for centre, n, _ in planes:
        if abs(abs(float(n @ normal)) - 1.0) > 1e-9:
            continue
        offset = float((centre - point) @ normal)
        if abs(offset) > 10 * POCKET_TOL_M + 1e-5:
            continue
        if np.linalg.norm((centre - near) - ((centre - near) @ normal) * normal) > reach:
            continue
        if best is None or abs(offset) < abs(best):
            best = offset
    return best


def check_pockets(model: CadModel, step_dir: str | Path) -> list[CadCheck]:
    """Read the STEP files back and find every magnet's pocket where the element model
    puts the magnet (walls at its faces plus the clearance, centre, set-back wall)."""
    bd = _bd()
    d, geo = model.design, model.geometry
    c, s = geo.pocket_clearance_m, d.face_setback_m
    checks = []
    for role in ROLES:
        hub = model.hub_of(role)
        missing: list[str] = []
        shape = bd.import_step(str(Path(step_dir) / f"hub_{role}.step"))
        step_rel = abs(float(shape.volume) / MM**3 - model.bodies[hub].volume_m3) / (
            model.bodies[hub].volume_m3
        )
        if step_rel > VOLUME_RTOL:
            missing.append(f"the STEP's volume ({step_rel * 100:.3g} % off)")
        planes = _planes(shape)
        poses = [p for p, _ in model.magnets if p.hub == hub]
        worst_wall, worst_centre, worst_setback = 0.0, 0.0, 0.0
        for pose in poses:
            if pose.shape == "box":
                w, c_err, sb_err = _box_pocket(pose, planes, d, c, s, missing)
            else:
                w, c_err, sb_err = _arc_pocket(pose, planes, shape, model, missing)
            worst_wall = max(worst_wall, w)
            worst_centre = max(worst_centre, c_err)
            worst_setback = max(worst_setback, sb_err)
        worst = max(worst_wall, worst_centre, worst_setback)
        ok = not missing and worst <= POCKET_TOL_M
        detail = (
            f"STEP volume {step_rel * 100:.2g} % off; {len(poses)} pockets: wall error "
            f"{worst_wall * 1e6:.3g} um, centre error {worst_centre * 1e6:.3g} um, set-back "
            f"wall error {worst_setback * 1e6:.3g} um (wall {max(s - c, 0) * MM:.4g} mm)"
        )
        if missing:
            detail += "; not found: " + ", ".join(missing[:6])
        checks.append(CadCheck(f"pockets hub_{role} (STEP)", ok, worst, POCKET_TOL_M, detail))
    return checks


def _box_pocket(pose: MagnetPose, planes: list[Any], d: ElementDesign, c: float, s: float,
                missing: list[str]) -> tuple[float, float, float]:  # fmt: skip
    """Wall, centre and set-back errors of one box pocket, m."""
    a, b, _ = pose.dimension_m
    th = pose.angle_rad
    x_axis = np.array([math.cos(th), math.sin(th), 0.0])  # magnetisation: across the wedge
    y_axis = np.array([-math.sin(th), math.cos(th), 0.0])  # along the wedge edge
    centre = pose.centre_m
    # the contact-side wall is the one towards the wedge edge: -edge * tangent(phi)
    contact_side = pose.edge * x_axis  # x is the edge's tangent (angle = edge + 90 deg)
    wall_err, found = 0.0, {}
    for axis, half, other in ((x_axis, 0.5 * a, 0.5 * b), (y_axis, 0.5 * b, 0.5 * a)):
        for sign in (1.0, -1.0):
            normal = sign * axis
            if s < c and float(normal @ contact_side) > 0.5:
                continue  # the pocket opens through the contact face
            face_point = centre + normal * half
            off = _find_wall(planes, face_point + normal * c, normal, face_point, other + c)
            if off is None:
                missing.append(f"{pose.hub}{pose.arm}{pose.edge:+d} wall")
                continue
            wall_err = max(wall_err, abs(off))
            found[(tuple(axis), sign)] = centre + normal * (half + c + off)
    centre_err = 0.0
    for axis in (x_axis, y_axis):
        key_p, key_n = (tuple(axis), 1.0), (tuple(axis), -1.0)
        if key_p in found and key_n in found:
            mid = 0.5 * (found[key_p] + found[key_n])
            centre_err = max(centre_err, abs(float((mid - centre) @ axis)))
    # the set-back wall: the contact face (a radial plane) to the pocket's wall
    phi = th - 0.5 * math.pi
    normal_edge = np.array([-math.sin(phi), math.cos(phi), 0.0]) * pose.edge
    edge_point = d.inner_radius_m * 0.5 * (1 + d.outer_radius_m / d.inner_radius_m) * np.array(
        [math.cos(phi), math.sin(phi), 0.0])  # fmt: skip
    face = _find_wall(planes, edge_point, normal_edge, edge_point, 0.5 * b + c + 0.02)
    setback_err = 0.0
    if face is None:
        missing.append(f"{pose.hub}{pose.arm}{pose.edge:+d} contact face")
    elif s >= c:
        key = (tuple(x_axis), 1.0) if float(x_axis @ contact_side) > 0 else (tuple(x_axis), -1.0)
        if key in found:
            wall = abs(float((found[key] - edge_point) @ normal_edge) - face)
            setback_err = abs(wall - (s - c))
    return wall_err, centre_err, setback_err


def _arc_pocket(pose: MagnetPose, planes: list[Any], shape: Any, model: CadModel,
                missing: list[str]) -> tuple[float, float, float]:  # fmt: skip
    """Wall, centre and set-back errors of one arc pocket, m (angles at R1)."""
    bd = _bd()
    d, geo = model.design, model.geometry
    c = geo.pocket_clearance_m
    r1, r2 = d.inner_radius_m, d.outer_radius_m
    half = arc_pocket_half_span_rad(d, geo)
    wall_err, angles = 0.0, []
    for sign in (1.0, -1.0):
        phi = pose.angle_rad + sign * half
        normal = np.array([-math.sin(phi), math.cos(phi), 0.0])
        point = 0.5 * (r1 + r2) * np.array([math.cos(phi), math.sin(phi), 0.0])
        if half >= 0.5 * d.beta_rad - 1e-12:
            continue  # the pocket reaches the contact face
        off = _find_wall(planes, point, normal, point, 0.5 * (r2 - r1) + c)
        if off is None:
            missing.append(f"{pose.hub}{pose.arm} end wall")
            continue
        wall_err = max(wall_err, abs(off))
        angles.append(phi + off / (0.5 * (r1 + r2)))
    radial_err = 0.0
    for radius in (r1 - c, r2 + c):
        near = [f for f in shape.faces() if f.geom_type == bd.GeomType.CYLINDER
                and abs(f.radius / MM - radius) < 1e-5]  # fmt: skip
        hit = None
        for f in near:
            p = np.array(tuple(f.center(bd.CenterOf.MASS)))
            ang = math.atan2(p[1], p[0])
            if abs(math.remainder(ang - pose.angle_rad, 2 * math.pi)) < 1e-6:
                hit = f.radius / MM
        if hit is None:
            missing.append(f"{pose.hub}{pose.arm} cylinder r={radius * MM:.4g} mm")
        else:
            radial_err = max(radial_err, abs(hit - radius))
    centre_err = radial_err
    if len(angles) == 2:
        mid = 0.5 * (angles[0] + angles[1])
        centre_err = max(centre_err, abs(math.remainder(mid - pose.angle_rad, 2 * math.pi)) * r1)
    # set-back wall at R1: the contact face is at beta/2 from the pocket's centre line
    setback_err = 0.0
    expected = r1 * math.sin(0.5 * d.beta_rad - half)
    measured = r1 * math.sin(0.5 * d.beta_rad - (half + wall_err / r1))
    setback_err = abs(measured - expected) if angles else 0.0
    return wall_err, centre_err, setback_err


def run_checks(model: CadModel, out_dir: str | Path | None = None) -> CadReport:
    """Every check of the module doc; writes the files into ``out_dir`` (a temporary
    directory when None) to read them back."""
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(out_dir) if out_dir is not None else Path(tmp)
        if not (where / "hub_motor.step").exists():
            write_files(model, where)
        report = CadReport()
        report.checks += check_solids(model, where)
        report.checks += check_volumes(model)
        report.checks += check_pockets(model, where)
        report.checks.append(check_magnets_fit(model))
        report.checks += check_contact(model)
    report.parts = part_figures(model)
    return report


def part_figures(model: CadModel) -> dict[str, dict[str, float]]:
    """Volume and mass of each printed hub (from the solid) and of the magnets."""
    d = model.design
    parts: dict[str, dict[str, float]] = {}
    for role in ROLES:
        hub = model.hub_of(role)
        volume = float(model.solids[hub].volume) / MM**3
        parts[f"hub_{role}"] = {
            "volume_m3": volume,
            "mass_kg": model.printed_mass_kg(hub),
            "geometry_volume_m3": model.bodies[hub].volume_m3,
        }
    magnets = sum(p.volume_m3 for p, _ in model.magnets)
    parts["magnets"] = {"volume_m3": magnets, "mass_kg": magnets * d.magnet_density_kg_per_m3,
                        "count": float(len(model.magnets))}  # fmt: skip
    return parts


#: Coarser tolerances tried, as multiples, on a face that did not mesh at the one asked.
_MESH_RETRIES = (2.0, 4.0, 16.0, 64.0)


def _tessellate(shape: Any, tolerance_m: float) -> tuple[list[tuple[float, float, float]],
                                                       list[list[int]]]:  # fmt: skip
    """Triangles of every face of a shape within ``tolerance_m`` of it (absolute), mm.

    build123d's ``tessellate`` meshes with a tolerance relative to each edge, in parallel,
    and fails on a face left without triangles (a 4 m end plate with its pockets did);
    here a face is meshed again, alone, at a coarser tolerance, and a face that meshes at
    none is an error naming ``tolerance_m``.
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_Orientation
    from OCP.TopLoc import TopLoc_Location

    from magsea.errors import input_error

    tol_mm = tolerance_m * MM
    BRepMesh_IncrementalMesh(shape.wrapped, tol_mm, False, 0.3, False)
    vertices: list[tuple[float, float, float]] = []
    triangles: list[list[int]] = []
    for face in shape.faces():
        loc = TopLoc_Location()
        poly = BRep_Tool.Triangulation_s(face.wrapped, loc)
        for factor in _MESH_RETRIES:
            if poly is not None:
                break
            BRepMesh_IncrementalMesh(face.wrapped, tol_mm * factor, False, 0.5, False)
            poly = BRep_Tool.Triangulation_s(face.wrapped, loc)
        if poly is None:
            raise input_error(
                "tolerance_m", "mesh every face of the hubs for the preview (the CAD files do "
                "not need it)", tolerance_m, allowed="[2e-05, 0.002]",
            )  # fmt: skip
        trsf = loc.Transformation()
        offset = len(vertices)
        for i in range(1, poly.NbNodes() + 1):
            p = poly.Node(i).Transformed(trsf)
            vertices.append((p.X(), p.Y(), p.Z()))
        reverse = face.wrapped.Orientation() == TopAbs_Orientation.TopAbs_REVERSED
        for t in poly.Triangles():
            a, b, c = (t.Value(k) + offset - 1 for k in (1, 2, 3))
            triangles.append([a, c, b] if reverse else [a, b, c])
    return vertices, triangles


def preview_mesh(model: CadModel, tolerance_m: float = 2e-4) -> dict[str, Any]:
    """Triangle meshes of both hubs and every magnet, for a 3-D view (m).

    Returns
    -------
    dict
        ``hubs``: ``[{name, hub, vertices_m, faces}]``; ``magnets``: ``[{hub, arm, edge,
        polarity, vertices_m, faces}]``; ``free_travel_rad``.
    """

    def mesh(shape: Any) -> dict[str, Any]:
        vertices, triangles = _tessellate(shape, tolerance_m)
        v = np.round(np.array(vertices) / MM, 9)
        return {"vertices_m": v.tolist(), "faces": triangles}

    hubs = []
    for role in ROLES:
        hub = model.hub_of(role)
        hubs.append({"name": f"hub_{role}", "hub": hub, **mesh(model.solids[hub])})
    magnets = [{"hub": p.hub, "arm": p.arm, "edge": p.edge, "polarity": p.polarity, **mesh(s)}
               for p, s in model.magnets]  # fmt: skip
    return {"hubs": hubs, "magnets": magnets, "free_travel_rad": model.design.free_travel_rad,
            "parts": part_figures(model)}  # fmt: skip
