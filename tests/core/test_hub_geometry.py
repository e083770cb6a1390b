"""Printable hubs: walls and features thinner than the printer makes are refused by name."""

from __future__ import annotations

import math

import pytest

from magsea.core.hub_geometry import HubGeometry, check_fits
from magsea.core.presets import DEFAULT_PRESET, get_preset
from magsea.errors import InputError


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"pocket_wall_m": 1e-9}, "pocket_wall_m"),
        ({"pocket_wall_m": 3e-4}, "pocket_wall_m"),
        ({"bore_diameter_m": 1e-300, "key_width_m": 0.0}, "bore_diameter_m"),
        ({"key_depth_m": 1e-5}, "key_depth_m"),
        ({"flange_hole_diameter_m": 1e-7}, "flange_hole_diameter_m"),
        ({"pilot_diameter_m": 1e-6}, "pilot_diameter_m"),
        # 4 holes of 4.5 mm on a 3.3 mm radius leave 0.17 mm between them
        ({"flange_circle_radius_m": 3.3e-3, "pilot_diameter_m": 0.0}, "flange_hole_diameter_m"),
        # 0.1 mm of material between the pilot bore and the holes
        ({"pilot_diameter_m": 2 * (12e-3 - 2.25e-3 - 1e-4)}, "pilot_diameter_m"),
        ({"min_wall_m": 0.0}, "min_wall_m"),
    ],
)
def test_features_below_the_printable_wall_are_refused(fields, name):
    with pytest.raises(InputError) as err:
        HubGeometry(**fields)
    assert err.value.field == name
    assert err.value.value == fields.get(name, getattr(HubGeometry(), name))
    assert "min_wall_m" in str(err.value) or name == "min_wall_m"


def test_the_defaults_are_printable():
    geo = HubGeometry()
    assert geo.min_wall_m == 4e-4
    assert geo.pocket_wall_m >= geo.min_wall_m


@pytest.mark.parametrize("magnet_type", ["box", "arc"])
def test_a_set_back_wall_thinner_than_printable_names_the_set_back(magnet_type):
    geo = HubGeometry()
    c = geo.pocket_clearance_m
    base = get_preset(DEFAULT_PRESET).replace(magnet_type=magnet_type)
    # 10 um of wall between pocket and contact face: not printable
    with pytest.raises(InputError) as err:
        check_fits(base.replace(face_setback_m=c + 1e-5), geo)
    assert err.value.field == "face_setback_m"
    assert err.value.value == pytest.approx(c + 1e-5)
    assert "min_wall_m" in str(err.value)
    # the limits it names are the two ends of the refused range
    low, high = _limits(base.inner_radius_m, c, geo.min_wall_m, magnet_type)
    check_fits(base.replace(face_setback_m=0.999 * low), geo)  # opens through the face
    check_fits(base.replace(face_setback_m=1.001 * high), geo)  # a printable wall
    with pytest.raises(InputError):
        check_fits(base.replace(face_setback_m=0.999 * high), geo)
    assert f"{high:.6g}" in str(err.value)


def _limits(r1: float, c: float, wall: float, magnet_type: str) -> tuple[float, float]:
    if magnet_type == "box":
        return c, c + wall
    return r1 * math.sin(c / r1), r1 * math.sin(math.asin(wall / (r1 - c)) + c / r1)


def test_the_presets_fit():
    for name in ("okken2021-prototype", "okken2021-prototype-physics"):
        check_fits(get_preset(name), HubGeometry())
