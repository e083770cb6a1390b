"""The printed hubs as parts: one geometry definition for the CAD solids and the metrics.

The element model (:mod:`magsea.core.layout`) places the magnets; this module says
what the two printed hubs around them look like, so that the CAD export
(:mod:`magsea.export.cad`) builds exactly these solids and the element metrics (hub
volume, mass and inertia) integrate exactly these solids. Everything is closed form
and broadcasts, so design sweeps use it too.

Frame: z is the element axis, ``z = 0`` the magnets' mid-plane; the magnet layer is
``H = h A`` high (``|z| <= H/2``), the element ``T = H + axial_margin_m`` thick. The
inner hub's arm ``i`` is the wedge of angle ``beta`` centred at ``2 pi i / N``, the
outer hub's half a sector further on; the wedge edges (radial planes) are the arms'
contact faces, ``alpha`` apart at rest and touching at ``+-alpha``.

Each hub, with the running clearance ``g`` (radial ``g_r``, axial ``g_a``) between
the two:

- an end plate: the disc ``r <= R2 + rim``, ``axial_margin_m / 2 - g_a`` thick (the
  inner hub's at the bottom, ``z <= -H/2 - g_a``, the outer hub's at the top);
- in the magnet layer, ``H + g_a`` high so that it reaches the plate: the inner hub's
  core ``r <= Rc`` and arms out to ``R_arm``; the outer hub's arms from ``R_oi`` and its
  rim from ``R_rim`` to ``R2 + rim``;
- a magnet pocket per magnet, the magnet grown by the clearance ``c`` per side, open
  towards the other hub's plate and ``c`` deeper than the magnet at the bottom. Box
  magnets: in the frame of a wedge edge (``u`` along it, ``v`` into the wedge) the
  pocket is ``u in [R1 - c, R2 + c]``, ``v in [s - c, s + a + c]`` (s the face set-back),
  so ``s - c`` of wall stays between magnet and contact face (``s < c`` opens the pocket
  through the face; the opening is not counted as pocket). Arc magnets: ``R1 - c .. R2 +
  c`` over the magnet's span plus ``c / R1`` on each end (at most the wedge);
- a shaft interface inside ``Rc``, through all of that hub there: a bore with a
  keyway (the motor-side hub by default) or a centre bore with flange holes on a bolt
  circle (the output hub).

The radii follow from the pockets. Box magnets in the V of Okken (2021) Fig. 5.7 reach
``sqrt(R2^2 + (s + a)^2)`` at their far inner corner, a little outside R2, so the inner
hub's arms end at ``R_arm = sqrt((R2 + c)^2 + (s + a + c)^2) + w`` (w the pocket end
wall, arcs: ``R2 + c + w``) and the outer hub's rim starts ``g_r`` further out; at the
other end the outer hub's arms start at ``R_oi = R1 - c - w`` and the inner hub's core
ends ``g_r`` inside that. (The element model's rim ``R2 .. R2 + rim`` would cut through
the inner hub's magnets: for the prototype the rim left is 3.0 mm, not 6.)

Neglected, and bounded: where the two pockets of a V overlap at the bisector (only
when ``a + s`` is within ``~2 c`` of the Eq 2 limit) the overlap is subtracted twice,
a few ``c^2 H`` (below 1e-4 of a hub).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from magsea.errors import DesignError, input_error

Interface = Literal["bore_key", "flange"]
INTERFACES = ("bore_key", "flange")


@dataclass(frozen=True)
class HubGeometry:
    """Printing and assembly parameters of the two hubs (all lengths in m).

    Parameters
    ----------
    pocket_clearance_m : float
        Gap between a magnet and its pocket wall, per side (0.1 mm: a slip fit in PLA).
    running_clearance_m : float
        Radial gap between the two hubs (core to outer arms, inner arms to rim).
    axial_clearance_m : float
        Axial gap between one hub's layer and the other hub's end plate.
    pocket_wall_m : float
        Wall beyond the magnets' radial ends (holding them against the spin).
    motor_interface, output_interface : {"bore_key", "flange"}
        Shaft interface of the motor-side hub and of the output hub.
    bore_diameter_m : float
        Bore of a ``bore_key`` interface (the shaft).
    key_width_m, key_depth_m : float
        Keyway of a ``bore_key`` interface: its width and its depth beyond the bore.
    flange_hole_count : int
        Holes on the bolt circle of a ``flange`` interface.
    flange_hole_diameter_m : float
        Their diameter (4.5 mm: M4 clearance).
    flange_circle_radius_m : float
        Radius of the bolt circle.
    pilot_diameter_m : float
        Centre bore of a ``flange`` interface (a pilot or bearing seat), 0 for none.
    min_wall_m : float
        The thinnest wall (and smallest hole or key) the printer makes (0.4 mm: one
        line of a 0.4 mm nozzle). The pocket end wall, the features of the shaft
        interfaces, the material between them and the set-back wall between a pocket
        and the contact face (:func:`check_fits`) are refused below it, by name.

    Examples
    --------
    >>> HubGeometry().pocket_clearance_m
    0.0001
    """

    pocket_clearance_m: float = 1e-4
    running_clearance_m: float = 3e-4
    axial_clearance_m: float = 3e-4
    pocket_wall_m: float = 1e-3
    motor_interface: Interface = "bore_key"
    output_interface: Interface = "flange"
    bore_diameter_m: float = 8e-3
    key_width_m: float = 3e-3
    key_depth_m: float = 1.4e-3
    flange_hole_count: int = 4
    flange_hole_diameter_m: float = 4.5e-3
    flange_circle_radius_m: float = 12e-3
    pilot_diameter_m: float = 8e-3
    min_wall_m: float = 4e-4

    def __post_init__(self) -> None:
        positive = (
            "running_clearance_m", "axial_clearance_m", "pocket_wall_m", "bore_diameter_m",
            "flange_hole_diameter_m", "flange_circle_radius_m", "min_wall_m",
        )  # fmt: skip
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise input_error(name, "be a number larger than 0", value)
        for name in ("pocket_clearance_m", "key_width_m", "key_depth_m", "pilot_diameter_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise input_error(name, "be a number of at least 0", value)
        for name in ("motor_interface", "output_interface"):
            if getattr(self, name) not in INTERFACES:
                raise input_error(name, "be 'bore_key' or 'flange'", getattr(self, name),
                                  allowed="bore_key, flange")  # fmt: skip
        count = self.flange_hole_count
        if isinstance(count, bool) or not isinstance(count, int) or not 2 <= count <= 24:
            raise input_error("flange_hole_count", "be a whole number in [2, 24]", count,
                              allowed="[2, 24]")  # fmt: skip
        wall = self.min_wall_m
        for name in ("pocket_wall_m", "bore_diameter_m", "flange_hole_diameter_m"):
            if getattr(self, name) < wall:
                raise input_error(
                    name, f"be at least min_wall_m ({wall:g}): thinner does not print",
                    getattr(self, name), allowed=f"[{wall:g}, inf)",
                )  # fmt: skip
        for name in ("key_width_m", "key_depth_m", "pilot_diameter_m"):
            if 0 < getattr(self, name) < wall:
                raise input_error(name, f"be 0 (none) or at least min_wall_m ({wall:g}): "
                                  "smaller does not print", getattr(self, name),
                                  allowed=f"0 or [{wall:g}, inf)")  # fmt: skip
        if self.key_width_m >= self.bore_diameter_m:
            raise input_error("key_width_m", f"be smaller than bore_diameter_m "
                              f"({self.bore_diameter_m:g})", self.key_width_m)  # fmt: skip
        gap = 2.0 * self.flange_circle_radius_m * math.sin(math.pi / count)
        if gap - self.flange_hole_diameter_m < wall:
            raise input_error("flange_hole_diameter_m", f"be at most the hole spacing ({gap:.6g}) "
                              f"less min_wall_m ({wall:g})", self.flange_hole_diameter_m,
                              allowed=f"[{wall:g}, {gap - wall:.6g}]")  # fmt: skip
        room = self.flange_circle_radius_m - self.flange_hole_diameter_m / 2 - wall
        if self.pilot_diameter_m / 2 > room:
            raise input_error(
                "pilot_diameter_m", f"leave min_wall_m ({wall:g}) of material between it and "
                f"the flange holes: be at most {2 * room:.6g}", self.pilot_diameter_m,
                allowed=f"0 or [{wall:g}, {2 * room:.6g}]",
            )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> HubGeometry:
        """Build from a dict (unknown keys are an error naming them)."""
        data = dict(data or {})
        known = set(cls.__dataclass_fields__)
        for key in data:
            if key not in known:
                raise input_error(key, "be one of " + ", ".join(sorted(known)), data[key])
        return cls(**data)


def _np(x: Any) -> Any:
    return np.asarray(x, dtype=float)


def hub_radii(
    *, magnet_type: Any, n_arms: Any, beta_rad: Any, inner_radius_m: Any, outer_radius_m: Any,
    magnet_width_m: Any, face_setback_m: Any, rim_width_m: Any, geometry: HubGeometry,
) -> dict[str, Any]:  # fmt: skip
    """The hubs' radii (broadcasting), m: ``core``, ``outer_arm_inner``, ``arm_outer``,
    ``rim_inner``, ``outer``, and the pockets' ``pocket_far`` (largest radius).

    Examples
    --------
    >>> r = hub_radii(magnet_type="box", n_arms=3, beta_rad=math.radians(50),
    ...     inner_radius_m=0.03, outer_radius_m=0.06, magnet_width_m=0.012,
    ...     face_setback_m=0.0, rim_width_m=0.006, geometry=HubGeometry())
    >>> round(float(r["core"]) * 1e3, 3), round(float(r["rim_inner"]) * 1e3, 3)
    (28.6, 62.606)
    """
    c, w, g = geometry.pocket_clearance_m, geometry.pocket_wall_m, geometry.running_clearance_m
    r1, r2 = _np(inner_radius_m), _np(outer_radius_m)
    far_box = np.hypot(r2 + c, _np(face_setback_m) + _np(magnet_width_m) + c)
    far = np.where(np.asarray(magnet_type) == "box", far_box, r2 + c)
    arm_outer = far + w
    outer_arm_inner = r1 - c - w
    return {
        "core": outer_arm_inner - g,
        "outer_arm_inner": outer_arm_inner,
        "arm_outer": arm_outer,
        "rim_inner": arm_outer + g,
        "outer": r2 + _np(rim_width_m),
        "pocket_far": far,
    }


def pocket_area_m2(
    *, magnet_type: Any, beta_rad: Any, inner_radius_m: Any, outer_radius_m: Any,
    magnet_width_m: Any, face_setback_m: Any, geometry: HubGeometry,
) -> Any:  # fmt: skip
    """Footprint of one magnet pocket inside its arm (broadcasting), m^2.

    Examples
    --------
    >>> a = pocket_area_m2(magnet_type="box", beta_rad=math.radians(50),
    ...     inner_radius_m=0.03, outer_radius_m=0.06, magnet_width_m=0.012,
    ...     face_setback_m=0.002, geometry=HubGeometry())
    >>> round(float(a) * 1e6, 3)  # (30 + 0.2) x (12 + 0.2) mm
    368.44
    """
    c = geometry.pocket_clearance_m
    r1, r2, s = _np(inner_radius_m), _np(outer_radius_m), _np(face_setback_m)
    a, beta = _np(magnet_width_m), _np(beta_rad)
    box = (r2 - r1 + 2 * c) * (s + a + c - np.maximum(s - c, 0.0))
    half = np.minimum(_arc_half_span(beta, r1, s) + c / r1, 0.5 * beta)
    arc = half * ((r2 + c) ** 2 - (r1 - c) ** 2)
    return np.where(np.asarray(magnet_type) == "box", box, arc)


def _arc_half_span(beta: Any, r1: Any, s: Any) -> Any:
    return np.maximum(0.5 * beta - np.arcsin(np.minimum(s / r1, 1.0)), 0.0)


def arc_pocket_half_span_rad(design: Any, geometry: HubGeometry) -> float:
    """Half the angle of an arc magnet's pocket: the magnet's plus ``c / R1``, at most
    ``beta / 2``."""
    c, r1 = geometry.pocket_clearance_m, design.inner_radius_m
    half = float(_arc_half_span(design.beta_rad, r1, design.face_setback_m))
    return min(half + c / r1, 0.5 * design.beta_rad)


@functools.lru_cache(maxsize=4)
def _gauss_legendre(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gauss-Legendre nodes and weights on [-1, 1], computed once per order (an
    eigenvalue problem: recomputing it on every call dominated a physics sweep)."""
    x, w = np.polynomial.legendre.leggauss(n)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def _interface_area_and_moment(kind: str, geometry: HubGeometry) -> tuple[float, float]:
    """Area (m^2) and polar second moment (m^4) of the material an interface removes."""
    if kind == "bore_key":
        r = 0.5 * geometry.bore_diameter_m
        area, moment = math.pi * r * r, 0.5 * math.pi * r**4
        k, t = 0.5 * geometry.key_width_m, geometry.key_depth_m
        if k > 0 and t > 0:
            # the keyway: the strip |x| <= k, y <= r + t, outside the bore
            area += 2 * k * (r + t) - (k * math.sqrt(r * r - k * k) + r * r * math.asin(k / r))
            x, wts = _gauss_legendre(64)
            x, wts = k * x, k * wts
            y0 = np.sqrt(r * r - x * x)
            y1 = r + t
            moment += float(np.sum(wts * (x * x * (y1 - y0) + (y1**3 - y0**3) / 3.0)))
        return area, moment
    rh = 0.5 * geometry.flange_hole_diameter_m
    rb = geometry.flange_circle_radius_m
    n = geometry.flange_hole_count
    area = n * math.pi * rh * rh
    moment = n * math.pi * rh * rh * (0.5 * rh * rh + rb * rb)
    rp = 0.5 * geometry.pilot_diameter_m
    return area + math.pi * rp * rp, moment + 0.5 * math.pi * rp**4


def interface_radius_m(kind: str, geometry: HubGeometry) -> float:
    """The largest radius an interface cuts, m."""
    if kind == "bore_key":
        r = 0.5 * geometry.bore_diameter_m
        k = 0.5 * geometry.key_width_m
        return math.hypot(k, r + geometry.key_depth_m) if geometry.key_depth_m > 0 else r
    return geometry.flange_circle_radius_m + 0.5 * geometry.flange_hole_diameter_m


@dataclass(frozen=True)
class HubBody:
    """One printed hub as the CAD builds it: its parts, volume and polar second moment.

    Attributes
    ----------
    hub : {"inner", "outer"}
        Which hub.
    role : {"motor", "output"}
        Which side of the drive it is on.
    interface : {"bore_key", "flange"}
        Its shaft interface.
    volume_m3 : float
        Printed (solid) volume, m^3.
    second_moment_m5 : float
        ``integral r^2 dV`` of the printed solid about the axis, m^5.
    z_plate_m, z_layer_m : tuple of float
        Axial extent of its end plate and of its layer part (arms, core or rim), m.
    """

    hub: str
    role: str
    interface: str
    volume_m3: float
    second_moment_m5: float
    z_plate_m: tuple[float, float]
    z_layer_m: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


def check_fits(design: Any, geometry: HubGeometry) -> dict[str, float]:
    """The radii of :func:`hub_radii` for a design, or a DesignError when a part does not fit.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> r = check_fits(get_preset("okken2021-prototype-physics"), HubGeometry())
    >>> round(r["outer"] - r["rim_inner"], 4)  # the rim that is left, m
    0.003
    """
    radii = {k: float(v) for k, v in _design_radii(design, geometry).items()}
    wall = geometry.pocket_wall_m
    if radii["outer"] - radii["rim_inner"] < wall:
        need = radii["rim_inner"] + wall - design.outer_radius_m
        raise input_error(
            "rim_width_m", f"be at least {need:.6g} so that the outer hub keeps a rim of "
            f"pocket_wall_m outside the inner hub's arms", design.rim_width_m, cls=DesignError,
        )  # fmt: skip
    _check_setback_wall(design, geometry)
    tp = 0.5 * design.axial_margin_m - geometry.axial_clearance_m
    if tp < wall:
        raise input_error(
            "axial_margin_m", f"leave end plates of at least pocket_wall_m ({wall:g}) after "
            f"the axial clearance: be at least {2 * (wall + geometry.axial_clearance_m):.6g}",
            design.axial_margin_m, cls=DesignError,
        )  # fmt: skip
    if geometry.pocket_clearance_m > geometry.axial_clearance_m:
        limit = geometry.axial_clearance_m
        raise input_error("pocket_clearance_m", f"be at most axial_clearance_m ({limit:g})",
                          geometry.pocket_clearance_m)  # fmt: skip
    for kind, name in ((geometry.motor_interface, "motor"), (geometry.output_interface, "output")):
        _check_interface(kind, name, geometry, radii["core"] - wall)
    return radii


def _check_interface(kind: str, name: str, geometry: HubGeometry, limit: float) -> None:
    """Refuse an interface reaching beyond ``limit`` (the core less a wall), naming the
    input that takes it there and that input's largest value."""
    reach = interface_radius_m(kind, geometry)
    if reach <= limit:
        return
    where = f"{name} hub's {kind} interface (out to {reach:.6g} m)"
    inside = f"inside the core less pocket_wall_m ({limit:.6g} m)"
    if kind == "bore_key":
        r, k = 0.5 * geometry.bore_diameter_m, 0.5 * geometry.key_width_m
        depth = geometry.key_depth_m if geometry.key_depth_m > 0 else 0.0
        if k >= limit:
            field, value, top = "key_width_m", geometry.key_width_m, 2 * limit
        elif r > limit or r + depth <= limit:
            # with its keyway the bore may reach hypot(k, r + depth) = limit
            field, value = "bore_diameter_m", geometry.bore_diameter_m
            top = 2 * (math.sqrt(limit**2 - k**2) - depth) if depth > 0 else 2 * limit
        else:  # the keyway's corner at hypot(k, r + depth)
            field, value = "key_depth_m", geometry.key_depth_m
            top = math.sqrt(limit**2 - k**2) - r
    else:
        hole = 0.5 * geometry.flange_hole_diameter_m
        field, value, top = "flange_circle_radius_m", geometry.flange_circle_radius_m, limit - hole
    raise input_error(
        field,
        f"keep the {where} {inside}: be at most {max(top, 0.0):.6g} m",
        value,
        allowed=f"(0, {max(top, 0.0):.6g}]",
    )


def _check_setback_wall(design: Any, geometry: HubGeometry) -> None:
    """Refuse a wall between pocket and contact face thinner than ``min_wall_m``.

    Box pockets leave ``s - c`` (open through the face for ``s <= c``); arc pockets
    leave, at their inner end, ``(R1 - c) sin(asin(s / R1) - c / R1)`` (open for ``s <=
    R1 sin(c / R1)``).
    """
    c, wall, s = geometry.pocket_clearance_m, geometry.min_wall_m, design.face_setback_m
    if design.magnet_type == "box":
        opens, printable = c, c + wall
        thickness = s - c
    else:
        r1 = design.inner_radius_m
        opens = r1 * math.sin(min(c / r1, 0.5 * math.pi))
        printable = r1 * math.sin(min(math.asin(min(wall / (r1 - c), 1.0)) + c / r1, 0.5 * math.pi))
        if arc_pocket_half_span_rad(design, geometry) >= 0.5 * design.beta_rad:
            thickness = 0.0
        else:
            thickness = (r1 - c) * math.sin(math.asin(min(s / r1, 1.0)) - c / r1)
    if 0.0 < thickness < wall and s > opens:
        raise input_error(
            "face_setback_m", f"be at most {opens:.6g} (the pocket opens through the contact "
            f"face) or at least {printable:.6g}, so that the wall between pocket and contact "
            f"face is at least min_wall_m ({wall:g}); it would be {thickness:.6g}",
            s, allowed=f"[0, {opens:.6g}] or [{printable:.6g}, ...)", cls=DesignError,
        )  # fmt: skip


def _design_radii(design: Any, geometry: HubGeometry) -> dict[str, Any]:
    return hub_radii(
        magnet_type=design.magnet_type, n_arms=design.n_arms, beta_rad=design.beta_rad,
        inner_radius_m=design.inner_radius_m, outer_radius_m=design.outer_radius_m,
        magnet_width_m=design.magnet_width_m, face_setback_m=design.face_setback_m,
        rim_width_m=design.rim_width_m, geometry=geometry,
    )  # fmt: skip


def printed_hub_volumes_m3(
    *, magnet_type: Any, n_arms: Any, beta_rad: Any, inner_radius_m: Any, outer_radius_m: Any,
    magnet_width_m: Any, layer_height_m: Any, face_setback_m: Any, rim_width_m: Any,
    axial_margin_m: Any, motor_side_hub: str = "inner", geometry: HubGeometry | None = None,
) -> tuple[Any, Any]:  # fmt: skip
    """Printed volume of the inner and the outer hub (broadcasting), m^3.

    The solids of the module doc; a rim thinner than the clearances need is taken as
    none (the CAD export refuses such a design, :func:`check_fits`).

    Examples
    --------
    >>> vi, vo = printed_hub_volumes_m3(magnet_type="box", n_arms=3,
    ...     beta_rad=math.radians(50), inner_radius_m=0.03, outer_radius_m=0.06,
    ...     magnet_width_m=0.012, layer_height_m=0.012, face_setback_m=0.0,
    ...     rim_width_m=0.006, axial_margin_m=0.0275)
    >>> round(float(vi) * 1e6, 1), round(float(vo) * 1e6, 1)
    (237.1, 222.5)
    """
    geo = geometry or HubGeometry()
    parts = _parts(magnet_type, n_arms, beta_rad, inner_radius_m, outer_radius_m,
                   magnet_width_m, layer_height_m, face_setback_m, rim_width_m,
                   axial_margin_m, motor_side_hub, geo, power=0)  # fmt: skip
    return parts["inner"], parts["outer"]


def _parts(
    magnet_type: Any, n_arms: Any, beta_rad: Any, r1: Any, r2: Any, a: Any, height: Any,
    s: Any, rim: Any, margin: Any, motor_side_hub: str, geo: HubGeometry, power: int,
) -> dict[str, Any]:  # fmt: skip
    """Volume (``power=0``) or ``integral r^2 dV`` (``power=2``) of both hubs."""
    n, beta, h = _np(n_arms), _np(beta_rad), _np(height)
    radii = hub_radii(magnet_type=magnet_type, n_arms=n, beta_rad=beta, inner_radius_m=r1,
                      outer_radius_m=r2, magnet_width_m=a, face_setback_m=s, rim_width_m=rim,
                      geometry=geo)  # fmt: skip
    ro = radii["outer"]
    rim_in = np.minimum(radii["rim_inner"], ro)
    rc, roi, rao = radii["core"], radii["outer_arm_inner"], radii["arm_outer"]
    ga, c = geo.axial_clearance_m, geo.pocket_clearance_m
    plate_t = 0.5 * _np(margin) - ga
    layer_t = h + ga
    p = power + 2  # integral over r dr dphi of r^power

    def disc(r_out: Any, r_in: Any = 0.0) -> Any:  # full annulus
        return 2 * np.pi * (r_out**p - _np(r_in) ** p) / p

    def sectors(r_out: Any, r_in: Any) -> Any:  # N sectors of angle beta
        return n * beta * (r_out**p - r_in**p) / p

    # pockets: 2N box or N arc per hub, depth H + c
    r1, r2, s, a = _np(r1), _np(r2), _np(s), _np(a)
    box = np.asarray(magnet_type) == "box"
    u1, u2 = r1 - c, r2 + c
    v1, v2 = np.maximum(s - c, 0.0), s + a + c
    if power == 0:
        box_pocket = (u2 - u1) * (v2 - v1)
    else:
        box_pocket = (u2**3 - u1**3) / 3 * (v2 - v1) + (v2**3 - v1**3) / 3 * (u2 - u1)
    half = np.minimum(_arc_half_span(beta, r1, s) + c / r1, 0.5 * beta)
    arc_pocket = 2 * half * ((r2 + c) ** p - (r1 - c) ** p) / p
    pockets = np.where(box, 2 * n * box_pocket, n * arc_pocket) * (h + c)

    inner = (disc(ro) * plate_t + (disc(rc) + sectors(rao, rc)) * layer_t) - pockets
    outer = (disc(ro) * plate_t + (disc(ro, rim_in) + sectors(rim_in, roi)) * layer_t) - pockets
    kinds = {"inner": geo.motor_interface, "outer": geo.output_interface}
    if motor_side_hub == "outer":
        kinds = {"inner": geo.output_interface, "outer": geo.motor_interface}
    through = {"inner": plate_t + layer_t, "outer": plate_t}
    out = {"inner": inner, "outer": outer}
    for hub in ("inner", "outer"):
        area, moment = _interface_area_and_moment(kinds[hub], geo)
        out[hub] = out[hub] - (area if power == 0 else moment) * through[hub]
    return out


def hub_bodies(design: Any, geometry: HubGeometry | None = None) -> dict[str, HubBody]:
    """Both printed hubs of a design: volumes, second moments and axial extents.

    Parameters
    ----------
    design : ElementDesign
        The element.
    geometry : HubGeometry, optional
        Clearances and shaft interfaces (the defaults when omitted).

    Returns
    -------
    dict
        ``{"inner": HubBody, "outer": HubBody}``.

    Examples
    --------
    >>> from magsea.core.presets import get_preset
    >>> b = hub_bodies(get_preset("okken2021-prototype"))
    >>> b["inner"].role, b["outer"].interface, round(b["inner"].volume_m3 * 1e6, 1)
    ('motor', 'flange', 237.1)
    """
    geo = geometry or HubGeometry()
    h = design.magnet_height_m * design.thickness_scale
    args = (design.magnet_type, design.n_arms, design.beta_rad, design.inner_radius_m,
            design.outer_radius_m, design.magnet_width_m, h, design.face_setback_m,
            design.rim_width_m, design.axial_margin_m, design.motor_side_hub, geo)  # fmt: skip
    vol = _parts(*args, power=0)
    mom = _parts(*args, power=2)
    total = h + design.axial_margin_m
    ga = geo.axial_clearance_m
    z = {
        "inner": ((-0.5 * total, -0.5 * h - ga), (-0.5 * h - ga, 0.5 * h)),
        "outer": ((0.5 * h + ga, 0.5 * total), (-0.5 * h, 0.5 * h + ga)),
    }
    out = {}
    for hub in ("inner", "outer"):
        motor = hub == design.motor_side_hub
        out[hub] = HubBody(
            hub=hub,
            role="motor" if motor else "output",
            interface=geo.motor_interface if motor else geo.output_interface,
            volume_m3=float(vol[hub]),
            second_moment_m5=float(mom[hub]),
            z_plate_m=z[hub][0],
            z_layer_m=z[hub][1],
        )
    return out
