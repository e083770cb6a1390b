"""Bill of materials: counts, masses and pockets consistent with the design's model."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from magsea.cli import main
from magsea.core.element import element_metrics
from magsea.core.hub_geometry import HubGeometry, hub_bodies
from magsea.core.layout import element_layout
from magsea.core.presets import get_preset
from magsea.core.tables import csv_rows
from magsea.errors import InputError
from magsea.export.bom import BOM_COLUMNS, Fasteners, SparePolicy, build_bom

PHYSICS = "okken2021-prototype-physics"


@pytest.fixture(scope="module")
def proto():
    return get_preset(PHYSICS)


@pytest.mark.parametrize(
    ("magnet_type", "n_arms", "per_arm"),
    [("box", 3, 4), ("box", 4, 4), ("arc", 3, 2), ("arc", 5, 2)],
)
def test_magnet_count_and_pockets_follow_the_layout(proto, magnet_type, n_arms, per_arm) -> None:
    design = proto.replace(magnet_type=magnet_type, n_arms=n_arms, free_travel_rad=math.radians(8),
                           magnet_width_m=0.008)  # fmt: skip
    bom = build_bom(design)
    magnets = bom.row("magnet")
    assert magnets.quantity == per_arm * n_arms == design.magnet_count
    assert len(bom.pockets) == magnets.quantity == element_layout(design).count
    # spare policy: 10 %, at least 2
    assert magnets.order_quantity == magnets.quantity + max(2, math.ceil(0.1 * magnets.quantity))
    assert len({p["pocket"] for p in bom.pockets}) == magnets.quantity  # every pocket named once


def test_masses_and_volumes_agree_with_the_metrics(proto) -> None:
    for design in (proto, proto.replace(magnet_type="arc", hub_fill_fraction=0.8,
                                        hardware_mass_kg=0.05, thickness_scale=1.5)):  # fmt: skip
        m = element_metrics(design)
        bom = build_bom(design)
        magnets = bom.row("magnet")
        assert_allclose(magnets.mass_kg, m.magnet_mass_kg, rtol=1e-12)
        assert_allclose(magnets.mass_each_kg * magnets.quantity, m.magnet_mass_kg, rtol=1e-12)
        assert_allclose(magnets.volume_each_m3 * magnets.quantity, m.magnet_volume_m3, rtol=1e-12)
        hubs = [bom.row("hub_motor"), bom.row("hub_output")]
        assert_allclose(sum(h.mass_kg for h in hubs), m.hub_mass_kg, rtol=1e-12)
        for h in hubs:  # mass = solid volume x density x fill
            assert_allclose(h.mass_kg, h.volume_each_m3 * design.hub_density_kg_per_m3
                            * design.hub_fill_fraction, rtol=1e-12)  # fmt: skip
        assert_allclose(bom.element_mass_kg, m.element_mass_kg, rtol=1e-12)
        assert bom.hardware_mass_kg == design.hardware_mass_kg


def test_the_motor_hub_is_the_one_the_design_names(proto) -> None:
    inner = build_bom(proto)
    outer = build_bom(proto.replace(motor_side_hub="outer"))
    assert "inner hub" in inner.row("hub_motor").description
    assert "outer hub" in outer.row("hub_motor").description
    # the same outer hub, but the shaft interfaces follow the roles (magsea.core.hub_geometry:
    # bore and key on the motor side, flange holes on the output side)
    assert_allclose(outer.row("hub_motor").volume_each_m3, inner.row("hub_output").volume_each_m3,
                    rtol=1e-2)  # fmt: skip
    assert outer.row("hub_motor").volume_each_m3 != inner.row("hub_motor").volume_each_m3


def test_faces_across_every_gap_repel_and_the_v_pairs_attract(proto) -> None:
    """Across a gap both magnets show the same pole (north to north or south to south);
    the two magnets of one wedge are magnetised the same way (one shows north to its
    contact face, the other south), so they attract (Okken (2021), Fig. 5.7)."""
    pockets = {p["pocket"]: p for p in build_bom(proto).pockets}
    n = proto.n_arms
    for i in range(n):
        inner_ccw, outer_cw = pockets[f"inner-{i}-ccw"], pockets[f"outer-{i}-cw"]
        assert inner_ccw["north_face"] == outer_cw["north_face"]
        # the next gap: outer arm i's ccw edge faces inner arm i+1's cw edge
        outer_ccw, inner_cw = pockets[f"outer-{i}-ccw"], pockets[f"inner-{(i + 1) % n}-cw"]
        assert outer_ccw["north_face"] == inner_cw["north_face"]
        for hub in ("inner", "outer"):
            a, b = pockets[f"{hub}-{i}-cw"], pockets[f"{hub}-{i}-ccw"]
            assert a["north_face"] != b["north_face"]
            # same tangential sense: the two directions differ by the wedge angle beta
            turn = (b["magnetisation_angle_deg"] - a["magnetisation_angle_deg"]) % 360
            assert_allclose(turn, math.degrees(proto.beta_rad), atol=1e-9)


def test_csv_reads_back_with_the_columns_and_assumptions(proto) -> None:
    bom = build_bom(proto)
    text = bom.to_csv()
    rows = csv_rows(text, comments=True)
    assert tuple(rows[0][1]) == BOM_COLUMNS
    data = [dict(zip(BOM_COLUMNS, cells, strict=True)) for _, cells in rows[1:]]
    assert [d["item"] for d in data] == [r.item for r in bom.rows]
    magnet = data[0]
    assert int(magnet["quantity"]) == 12 and int(magnet["order_quantity"]) == 14
    assert float(magnet["mass_kg"]) == bom.row("magnet").mass_kg  # repr round-trips
    comments = [line for line in text.splitlines() if line.startswith('"# ')]
    assert len(comments) == len(bom.assumptions) >= 4
    assert "spares" in bom.to_dict()["spare_policy"]["text"]


def test_printed_parts_are_the_cad_solids_of_any_geometry(proto) -> None:
    geometry = HubGeometry(motor_interface="flange", pocket_clearance_m=2e-4, bore_diameter_m=0.01)
    bom = build_bom(proto, geometry=geometry)
    bodies = {b.role: b for b in hub_bodies(proto, geometry).values()}
    for role in ("motor", "output"):
        assert bom.row(f"hub_{role}").volume_each_m3 == bodies[role].volume_m3
    assert bom.to_dict()["geometry"] == geometry.to_dict()


def test_fasteners_follow_the_shaft_interfaces(proto) -> None:
    default = build_bom(proto)  # keyed bore on the motor hub, flange on the output hub
    items = [r.item for r in default.rows]
    assert default.row("flange_screw").quantity == HubGeometry().flange_hole_count == 4
    assert default.row("flange_screw").size_mm.startswith("M4 x ")  # 4.5 mm holes (ISO 273)
    assert "key" in items and "clamp_screw" not in items  # the shaft runs through the centre
    assert any("pilot_diameter_m" in note for note in default.assumptions)  # 8 mm: no seat
    both = build_bom(proto, geometry=HubGeometry(motor_interface="flange", flange_hole_count=6,
                                                 flange_hole_diameter_m=3.4e-3))  # fmt: skip
    assert both.row("flange_screw").quantity == both.row("flange_nut").quantity == 12
    assert both.row("flange_screw").size_mm.startswith("M3 x ")
    assert "key" not in [r.item for r in both.rows]
    clamp = both.row("clamp_screw")  # the prototype's clamp: as long as the element, rounded up
    length = float(clamp.size_mm.split(" x ")[1])
    assert length >= 1e3 * element_metrics(proto).thickness_m - 5
    assert both.fastener_mass_estimate_kg > default.fastener_mass_estimate_kg > 0
    # a key as long as the bore: the inner (motor) hub's plate and layer
    body = hub_bodies(proto)["inner"]
    key_len = float(default.row("key").size_mm.split(" x ")[2])
    assert_allclose(key_len, 1e3 * (body.z_layer_m[1] - body.z_plate_m[0]), atol=0.5)


@pytest.mark.parametrize(
    ("make", "field"),
    [(lambda: Fasteners(clamp_screw="M7"), "clamp_screw"),
     (lambda: Fasteners(mating_flange_thickness_m=-1.0), "mating_flange_thickness_m"),
     (lambda: build_bom(get_preset(PHYSICS), geometry=HubGeometry(flange_hole_diameter_m=0.002)),
      "flange_hole_diameter_m")],
)  # fmt: skip
def test_bad_fastener_inputs_name_the_field(make, field) -> None:
    with pytest.raises(InputError) as err:
        make()
    assert err.value.field == field


def test_spare_policy() -> None:
    assert SparePolicy(fraction=0.25, minimum=1).spares(12) == 3
    with pytest.raises(InputError):
        SparePolicy(fraction=2.0)


def test_cli_bom_csv_and_errors(capsys) -> None:
    assert main(["bom", "--preset", PHYSICS, "--csv", "--spare-minimum", "4"]) == 0
    rows = csv_rows(capsys.readouterr().out, comments=True)
    magnet = dict(zip(BOM_COLUMNS, rows[1][1], strict=True))
    assert (magnet["item"], magnet["quantity"], magnet["order_quantity"]) == ("magnet", "12", "16")
    assert main(["bom", "--clamp-screw", "M7"]) == 2
    assert "clamp_screw" in capsys.readouterr().err
    assert main(["bom", "--geometry", "motor_interface=flange", "--json"]) == 0
    assert "clamp_screw" in capsys.readouterr().out
    assert main(["bom", "--preset", PHYSICS]) == 0
    out = capsys.readouterr().out
    assert "north face" in out and "element mass" in out
