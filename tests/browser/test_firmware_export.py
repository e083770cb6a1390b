"""Control page: "Export for firmware" downloads the C sources and the JSON of the API."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


@pytest.mark.slow
def test_export_for_firmware_downloads_the_controller(page, console) -> None:
    console.allow(r"status of 422")
    page.goto("/control.html")
    page.wait_for_selector("#control-status:text('grid points')")
    page.wait_for_selector("#firmware-preset option[value='okken2021-prototype-physics']",
                           state="attached")  # fmt: skip
    # the zip: float and fixed-point C pairs and the JSON, of the hardware default
    with page.expect_download() as info:
        page.click("#export-firmware")
    assert info.value.suggested_filename == "magsea-controller-okken2021-prototype-physics.zip"
    with zipfile.ZipFile(info.value.path()) as zf:
        names = set(zf.namelist())
        data = json.loads(zf.read("magsea_controller.json"))
    assert {"magsea_controller.h", "magsea_controller.c", "magsea_controller_fixed.c"} <= names
    assert data["sample_rate_hz"] == 10000.0 and data["delay_samples"] == 1
    page.wait_for_selector("#firmware-status:text('Exported')")
    # a fixed LQR at k min, for the thesis-fit design, without the fixed-point pair
    page.select_option("#save-kind", "lqr-low")
    page.select_option("#firmware-preset", "okken2021-prototype")
    with page.expect_download() as info:
        page.click("#export-firmware-json")
    data = json.loads(Path(info.value.path()).read_text())
    assert data["info"]["design"] == "okken2021-prototype"
    assert data["info"]["controller"]["code"] == "lqr:30" and len(data["schedule"]["gains"]) == 1
    # the thesis assumptions need a loop rate: the API's words next to its field
    page.select_option("#assumptions", "thesis")
    page.wait_for_selector("#control-status:text('grid points')")
    page.click("#export-firmware-json")
    error = page.locator('[data-field="controller.sample_rate_hz"] ~ .field-error')
    error.wait_for()
    assert "sample_rate_hz" in error.inner_text()
    page.fill("#save-rate", "5000")
    page.select_option("#firmware-estimator", "difference")
    page.fill("#firmware-counts", "16384")
    with page.expect_download() as info:
        page.click("#export-firmware-json")
    data = json.loads(Path(info.value.path()).read_text())
    assert data["sample_rate_hz"] == 5000.0 and data["info"]["assumptions"] == "thesis"
    assert data["estimator"]["torque_rate"] == "difference"
    assert data["estimator"]["deflection_quantum_rad"] == pytest.approx(2 * math.pi / 16384)


@pytest.mark.slow
def test_an_exported_fixed_lqr_has_the_gains_the_page_shows(page, console) -> None:
    # hardware: the table showed only the continuous LQR (N1 8.73682 at 40 Nm/rad) while
    # the export held the discrete one (8.23213), with nothing on the page to say so
    page.goto("/control.html")
    page.wait_for_selector("#control-status:text('grid points')")
    page.fill('input[data-field="k_min_nm_per_rad"]', "40")
    page.locator('input[data-field="k_min_nm_per_rad"]').press("Enter")
    row = page.locator('#gains-table tr[data-k-discrete="40"] td')
    row.first.wait_for()
    assert "discrete (10000 Hz, 1 sample delay" in row.nth(0).inner_text()
    shown = [float(row.nth(i).inner_text()) for i in (1, 2, 3)]
    page.select_option("#save-kind", "lqr-low")
    with page.expect_download() as info:
        page.click("#export-firmware-json")
    data = json.loads(Path(info.value.path()).read_text())
    assert data["info"]["controller"]["code"] == "lqr:40"
    assert data["schedule"]["columns"][:3] == ["n1_a_per_nm", "n2_a_s_per_nm", "n_ff_a_per_nm"]
    exported = data["schedule"]["gains"][0][:3]
    for page_value, value in zip(shown, exported, strict=True):
        assert value == pytest.approx(page_value, rel=5e-5)  # the page shows 5-6 digits
    continuous = float(page.locator('#gains-table tr[data-k="40"] td').nth(1).inner_text())
    assert continuous == pytest.approx(8.73682, rel=1e-5) and exported[0] < 0.95 * continuous
