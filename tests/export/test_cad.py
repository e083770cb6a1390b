"""CAD export of the two hubs: the solids against the element model, numerically.

One model per design is built for the module (CAD booleans take a second or two).
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from tests.conftest import require_optional

from magsea.core.element import element_metrics, hub_inertia
from magsea.core.hub_geometry import HubGeometry, check_fits
from magsea.core.layout import element_layout
from magsea.core.presets import DEFAULT_PRESET, get_preset
from magsea.errors import DesignError, InputError, MissingExtraError


@pytest.fixture(scope="module")
def bd():
    return require_optional("build123d", "MAGSEA_REQUIRE_CAD", module="build123d")


@pytest.fixture(scope="module")
def cad(bd):
    from magsea.export import cad

    return cad


@pytest.fixture(scope="module")
def proto(cad, tmp_path_factory):
    """The default (physics) prototype: model, files and checks."""
    model = cad.build_model(get_preset(DEFAULT_PRESET))
    out = tmp_path_factory.mktemp("proto")
    files = cad.write_files(model, out)
    return model, out, files, cad.run_checks(model, out)


@pytest.fixture(scope="module")
def arc(cad, tmp_path_factory):
    """An arc design with the interfaces swapped (flange on the motor hub, on the outer hub)."""
    design = get_preset(DEFAULT_PRESET).replace(magnet_type="arc", n_arms=4,
                                                motor_side_hub="outer")  # fmt: skip
    geometry = HubGeometry(motor_interface="flange", output_interface="bore_key")
    model = cad.build_model(design, geometry)
    out = tmp_path_factory.mktemp("arc")
    cad.write_files(model, out)
    return model, out, cad.run_checks(model, out)


def test_every_check_passes_for_the_prototype(proto):
    _, out, files, report = proto
    names = [c.name for c in report.checks]
    assert report.passed, [c.to_dict() for c in report.checks if not c.passed]
    for expected in ("solids hub_motor", "volume hub_output", "pockets hub_motor (STEP)",
                     "magnets in pockets", "contact at +0 deg", "contact at +10 deg",
                     "contact at -10 deg"):  # fmt: skip
        assert expected in names
    assert sorted(f.name for f in files) == sorted(
        ["hub_motor.step", "hub_motor.stl", "hub_output.step", "hub_output.stl", "profile.dxf"]
    )
    for f in files:
        assert (out / f.name).stat().st_size > 1000


def test_volumes_and_masses_agree_with_the_element_metrics(proto):
    model, _, files, report = proto
    design = model.design
    metrics = element_metrics(design)
    cad_hubs = sum(f.mass_kg for f in files if f.kind == "step")
    assert_allclose(cad_hubs, metrics.hub_mass_kg, rtol=0.01)
    assert_allclose(cad_hubs, metrics.hub_mass_kg, rtol=1e-9)  # the same geometry
    assert_allclose(report.parts["magnets"]["mass_kg"], metrics.magnet_mass_kg, rtol=1e-12)
    # the solids' own polar moments (OpenCascade) are what hub_inertia integrates
    from OCP.BRepGProp import BRepGProp
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt
    from OCP.GProp import GProp_GProps

    rho = design.hub_density_kg_per_m3 * design.hub_fill_fraction
    magnets = {"inner": 0.0, "outer": 0.0}
    for pose in element_layout(design).magnets:
        magnets[pose.hub] += pose.axial_second_moment_m5 * design.magnet_density_kg_per_m3
    j = hub_inertia(design)
    for hub, expected in (("inner", j.inner_kg_m2), ("outer", j.outer_kg_m2)):
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(model.solids[hub].wrapped, props)
        moment = props.MomentOfInertia(gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1))) * 1e-15
        assert_allclose(rho * moment + magnets[hub], expected, rtol=1e-6)


def test_the_printed_stl_is_closed_and_holds_the_solid_volume(proto, cad):
    model, out, _, _ = proto
    for role in ("motor", "output"):
        closed, triangles, mesh_mm3 = cad.stl_watertight(out / f"hub_{role}.stl")
        assert closed and triangles > 500
        assert_allclose(mesh_mm3, model.solids[model.hub_of(role)].volume, rtol=2e-3)


def test_pockets_read_back_from_step_sit_at_the_magnets(proto, cad, bd):
    model, out, _, report = proto
    design, geo = model.design, model.geometry
    pockets = [c for c in report.checks if c.name.startswith("pockets")]
    assert len(pockets) == 2 and all(c.passed and c.value < 1e-9 for c in pockets)
    # independently: a point just inside each pocket, on the magnet's centre, is empty;
    # one just behind the set-back wall (between pocket and contact face) is printed
    step = {role: bd.import_step(str(out / f"hub_{role}.step")) for role in ("motor", "output")}
    s, c = design.face_setback_m, geo.pocket_clearance_m
    for pose in element_layout(design).magnets:
        role = "motor" if pose.hub == design.motor_side_hub else "output"
        solid = step[role].solids()[0]
        centre = pose.centre_m * 1e3
        assert not solid.is_inside(bd.Vector(*centre))
        towards_face = pose.edge * np.array([math.cos(pose.angle_rad), math.sin(pose.angle_rad), 0])
        wall = centre + towards_face * (0.5 * pose.dimension_m[0] + c + 0.5 * (s - c)) * 1e3
        assert solid.is_inside(bd.Vector(*wall))


def test_the_pocket_check_fails_when_the_magnets_are_elsewhere(proto, cad, tmp_path):
    model, out, _, _ = proto
    moved = get_preset(DEFAULT_PRESET).replace(face_setback_m=0.001)
    other = cad.CadModel(
        design=model.design, geometry=model.geometry, bodies=model.bodies,
        solids=model.solids, profiles=model.profiles, plates=model.plates,
        magnets=[(pose, None) for pose in element_layout(moved).magnets],
    )  # fmt: skip
    checks = cad.check_pockets(other, out)
    assert not any(c.passed for c in checks)


def test_hubs_touch_exactly_at_the_free_travel_and_overlap_beyond(proto, bd):
    model, _, _, report = proto
    contact = {c.name: c for c in report.checks if c.name.startswith("contact")}
    assert all(c.passed for c in contact.values())
    alpha = math.degrees(model.design.free_travel_rad)
    inner, outer = model.solids["inner"], model.solids["outer"]
    assert inner.rotate(bd.Axis.Z, alpha).distance_to(outer) < 1e-6
    # half a degree further the arms overlap: the check could fail
    common = inner.rotate(bd.Axis.Z, alpha + 0.5) & outer
    assert common.volume > 100.0  # mm^3
    # half a degree short they are apart by the arc of the outer arms' inner end
    gap = inner.rotate(bd.Axis.Z, alpha - 0.5).distance_to(outer)
    roi = check_fits(model.design, model.geometry)["outer_arm_inner"] * 1e3
    assert_allclose(gap, min(0.3, roi * math.sin(math.radians(0.5))), rtol=1e-6)


@pytest.mark.slow
def test_an_arc_design_passes_every_check(arc):
    model, _, report = arc
    assert report.passed, [c.to_dict() for c in report.checks if not c.passed]
    assert model.hub_of("motor") == "outer" and len(model.magnets) == 8
    assert model.bodies["outer"].interface == "flange"


def test_profile_dxf_has_the_sections_of_both_hubs_and_the_magnets(proto):
    ezdxf = pytest.importorskip("ezdxf")  # build123d depends on it
    _, out, _, _ = proto
    doc = ezdxf.readfile(out / "profile.dxf")
    layers = {e.dxf.layer for e in doc.modelspace()}
    assert {"hub_motor", "hub_output", "hub_motor_plate", "hub_output_plate", "magnets"} <= layers
    lines = [e for e in doc.modelspace() if e.dxf.layer == "magnets"]
    assert len(lines) == 4 * 12  # a rectangle per box magnet
    # the output plate has its 4 flange holes and the pilot as circles
    circles = [e for e in doc.modelspace() if e.dxf.layer == "hub_output_plate"
               and e.dxftype() == "CIRCLE"]  # fmt: skip
    assert sorted(round(e.dxf.radius, 3) for e in circles) == [2.25] * 4 + [4.0, 66.0]


def test_a_design_whose_rim_cannot_hold_the_inner_arms_is_refused():
    design = get_preset(DEFAULT_PRESET).replace(rim_width_m=0.003)
    with pytest.raises(DesignError, match="rim_width_m") as exc:
        check_fits(design, HubGeometry())
    assert exc.value.field == "rim_width_m"
    with pytest.raises(InputError, match="bore_diameter_m"):
        check_fits(get_preset(DEFAULT_PRESET), HubGeometry(bore_diameter_m=0.06))
    with pytest.raises(InputError, match="flange_hole_count"):
        HubGeometry(flange_hole_count=1)


def test_missing_extra_names_it(monkeypatch):
    from magsea.export import cad

    monkeypatch.setitem(sys.modules, "build123d", None)  # as if not installed
    with pytest.raises(MissingExtraError, match=r"magsea\[cad\]"):
        cad.build_model(get_preset(DEFAULT_PRESET))


@pytest.mark.slow
def test_cli_writes_the_files_and_prints_volumes_masses_and_checks(bd, tmp_path, capsys):
    from magsea.cli import main

    rc = main(["cad", "--preset", "okken2021-prototype", "--out", str(tmp_path),
               "--geometry", "pocket_clearance_mm=0.15"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0, out
    for name in ("hub_motor.step", "hub_output.step", "hub_motor.stl", "hub_output.stl",
                 "profile.dxf", "checks.json"):  # fmt: skip
        assert (tmp_path / name).exists()
        assert f"wrote {tmp_path / name}" in out
    assert "hub_motor: volume " in out and " g (1200 kg/m^3 x fill 0.4)" in out
    assert out.count("check PASS") == 10 and "FAIL" not in out
    # a wider clearance is a larger pocket: less printed volume than the default
    default = element_metrics(get_preset("okken2021-prototype"))
    line = next(x for x in out.splitlines() if "hub_motor.step" in x)
    motor_g = float(line.split("mass ")[1].split(" g")[0])
    output_g = float(next(x for x in out.splitlines() if "hub_output.step" in x)
                     .split("mass ")[1].split(" g")[0])  # fmt: skip
    assert motor_g + output_g < default.hub_mass_kg * 1e3
    assert_allclose(motor_g + output_g, default.hub_mass_kg * 1e3, rtol=0.01)
    rc = main(["cad", "--out", str(tmp_path), "--geometry", "bore_diameter_mm=80"])
    assert rc == 2
    assert "bore_diameter_m" in capsys.readouterr().err


def test_cli_names_an_unwritable_out_and_an_unprintable_wall(tmp_path, capsys):
    from magsea.cli import main

    (tmp_path / "a_file").write_text("x")
    assert main(["cad", "--out", str(tmp_path / "a_file")]) == 2  # was a traceback
    assert capsys.readouterr().err.startswith("magsea: error: Input --out must be a directory")
    rc = main(["cad", "--out", str(tmp_path / "x"), "--geometry", "pocket_wall_mm=0.01"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "pocket_wall_m" in err and "min_wall_m (0.0004)" in err


def _many_arms(n_arms: int, magnet_type: str = "box"):
    """A valid design with many narrow arms on a larger radius (small free travel)."""
    return get_preset(DEFAULT_PRESET).replace(
        n_arms=n_arms, magnet_type=magnet_type, free_travel_rad=0.001, magnet_width_m=0.0005,
        inner_radius_m=0.2, outer_radius_m=0.25,
    )  # fmt: skip


def test_a_build_takes_as_many_booleans_for_twelve_arms_as_for_four(cad, bd, monkeypatch):
    # one boolean with every arm or pocket as a tool; one at a time the build grew as
    # O(n^2) (64 arms: 125 s for the preview, against 11 s)
    # (an arm's own wedge is a small boolean of its own: counted are those on a shape of
    # more than 10 edges, a hub or a layer that grows with the arms)
    calls: list[int] = []
    real = bd.Shape._bool_op

    def counted(self, args, tools, operation):
        calls.append(sum(len(a.edges()) for a in args))
        return real(self, args, tools, operation)

    monkeypatch.setattr(bd.Shape, "_bool_op", counted)
    counts = []
    for n in (4, 12):
        calls.clear()
        cad.build_model(_many_arms(n))
        counts.append(sum(edges > 10 for edges in calls))
    assert counts[0] == counts[1], counts


@pytest.mark.slow
def test_the_contact_check_measures_one_period_of_many_arms(cad, bd, monkeypatch):
    # the distance of whole hubs costs O(faces^2): 28 s for 24 arms, 395 s for 64
    model = cad.build_model(_many_arms(8))
    measured: list[int] = []
    real = bd.Shape.distance_to

    def recorded(self, other):
        measured.append(len(self.faces()) + len(other.faces()))
        return real(self, other)

    monkeypatch.setattr(bd.Shape, "distance_to", recorded)
    checks = cad.check_contact(model)
    assert all(c.passed for c in checks), [c.detail for c in checks]
    whole = len(model.solids["inner"].faces()) + len(model.solids["outer"].faces())
    assert len(measured) == 3 and max(measured) < whole / 2, (measured, whole)
    # the windows' distance is the whole hubs' at rest (here the arms' gap, R sin(alpha)
    # of the outer arms' inner end, below the 0.3 mm clearances) and between
    monkeypatch.setattr(bd.Shape, "distance_to", real)
    inner, outer = cad._contact_windows(bd, model)
    roi = check_fits(model.design, model.geometry)["outer_arm_inner"] * 1e3
    for turn in (0.0, 0.5 * math.degrees(model.design.free_travel_rad)):
        whole_mm = model.solids["inner"].rotate(bd.Axis.Z, turn).distance_to(model.solids["outer"])
        window_mm = inner.rotate(bd.Axis.Z, turn).distance_to(outer)
        assert window_mm == pytest.approx(whole_mm, abs=1e-9)
        expected = roi * math.sin(model.design.free_travel_rad - math.radians(turn))
        assert whole_mm == pytest.approx(expected, rel=1e-6) and expected < 0.3


def test_the_magnet_check_finds_a_magnet_in_a_wall(proto, cad, bd):
    model, _, _, _ = proto
    moved = get_preset(DEFAULT_PRESET).replace(face_setback_m=0.001)
    other = cad.CadModel(
        design=model.design, geometry=model.geometry, bodies=model.bodies,
        solids=model.solids, profiles=model.profiles, plates=model.plates,
        magnets=[(p, cad._magnet_solid(bd, p)) for p in element_layout(moved).magnets],
    )  # fmt: skip
    check = cad.check_magnets_fit(other)
    assert not check.passed and check.value > 1e-9  # m^3: every magnet 1 mm into its arm
    assert cad.check_magnets_fit(model).passed


def test_the_preview_meshes_every_face_of_a_large_element(cad):
    # R2 = 2 m, 1 m thick: one end plate came back without triangles (a 500: 'NoneType'
    # object has no attribute 'NbNodes')
    design = get_preset(DEFAULT_PRESET).replace(
        inner_radius_m=1.9, outer_radius_m=2.0, magnet_width_m=0.5, magnet_height_m=1.0,
        rim_width_m=1.0, axial_margin_m=1.0,
    )  # fmt: skip
    model = cad.build_model(design)
    preview = cad.preview_mesh(model, 2e-4)
    for hub in preview["hubs"]:
        v = np.array(hub["vertices_m"])
        t = v[np.array(hub["faces"])]
        area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
        solid = model.solids[hub["hub"]]
        assert_allclose(area, solid.area / 1e6, rtol=2e-3)  # m^2: every face is there
        # absolute tolerance: every vertex on the 2.0 m or 3.0 m circles is within it
        r = np.hypot(v[:, 0], v[:, 1])
        assert r.max() == pytest.approx(3.0, abs=1e-9)


def test_an_interface_too_large_names_the_input_that_takes_it_out_and_its_largest_value():
    # a 0.4 m key depth was blamed on the 8 mm bore, with no number to go by
    design = get_preset(DEFAULT_PRESET)
    limit = check_fits(design, HubGeometry())["core"] - HubGeometry().pocket_wall_m
    for geometry, field, top in (
        (HubGeometry(key_depth_m=0.4), "key_depth_m", math.sqrt(limit**2 - 0.0015**2) - 0.004),
        (HubGeometry(bore_diameter_m=0.2), "bore_diameter_m",
         2 * (math.sqrt(limit**2 - 0.0015**2) - 0.0014)),
        (HubGeometry(motor_interface="flange", flange_circle_radius_m=0.3),
         "flange_circle_radius_m", limit - 0.00225),
    ):  # fmt: skip
        with pytest.raises(InputError) as exc:
            check_fits(design, geometry)
        assert exc.value.field == field, str(exc.value)
        assert f"be at most {top:.6g} m" in str(exc.value)
        # the bound is the largest that fits: just inside passes, just outside does not
        check_fits(design, dataclasses.replace(geometry, **{field: top * (1 - 1e-9)}))
