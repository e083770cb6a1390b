"""The datasheet: one self-contained HTML file whose numbers trace back to the design."""

from __future__ import annotations

import html
import json
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
from numpy.testing import assert_allclose
from tests.export.sheets import prototype_sheet

from magsea import __version__
from magsea.cli import main
from magsea.core.assumptions import assumption_set
from magsea.core.control import gain_schedule
from magsea.core.element import element_metrics
from magsea.core.presets import get_preset
from magsea.export.bom import build_bom
from magsea.export.datasheet import (
    DatasheetOptions,
    chromium_path,
    print_pdf,
    render_html,
    write_datasheet,
)

PHYSICS = "okken2021-prototype-physics"
#: Attributes through which a page loads or links something.
_URL_ATTRIBUTES = {"src", "href", "action", "formaction", "poster", "data", "srcset", "background"}

pytestmark = pytest.mark.slow  # the sheet simulates a step and a sweep (a few seconds)


class _Refs(HTMLParser):
    """Every URL-bearing attribute, every tag name and the text of style elements."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[tuple[str, str, str]] = []
        self.tags: list[str] = []
        self.styles: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self._in_style = tag == "style"
        for name, value in attrs:
            if name in _URL_ATTRIBUTES or name == "style":
                self.refs.append((tag, name, value or ""))

    def handle_endtag(self, tag: str) -> None:
        self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self.styles.append(data)


@pytest.fixture(scope="module")
def sheet() -> tuple[dict, str]:
    return prototype_sheet()


def test_html_references_no_url(sheet) -> None:
    _, text = sheet
    parser = _Refs()
    parser.feed(text)
    assert parser.refs == [], "the sheet links or loads something"
    assert "link" not in parser.tags and "iframe" not in parser.tags and "img" not in parser.tags
    assert not any("url(" in s for s in parser.styles)
    assert not re.search(r"@import", "".join(parser.styles))
    # plotly.js is inlined: the script of the installed package, not a CDN copy
    from plotly.offline import get_plotlyjs

    assert get_plotlyjs()[:2000] in text
    assert text.count("data-figure=") == 6  # geometry, torque, stiffness, N2, step, tracking


def test_every_number_traces_to_the_design_and_assumptions(sheet) -> None:
    data, text = sheet
    design = get_preset(PHYSICS)
    m = element_metrics(design)
    rep = data["report"]["metrics"]
    assert_allclose(rep["torque_range_nm"], m.torque_range_nm, rtol=1e-12)
    assert_allclose(rep["element_mass_kg"], m.element_mass_kg, rtol=1e-12)
    assert data["bom"] == build_bom(design).to_dict()
    aset = assumption_set("hardware", design=design)
    lo, hi = aset.schedule_range_nm_per_rad()
    fit = gain_schedule(lo, hi, params=aset.params).fit
    assert_allclose([data["controller"]["schedule"]["fit"][k] for k in "abc"],
                    [fit.a, fit.b, fit.c], rtol=1e-9)  # fmt: skip
    assert data["controller"]["discrete"]["sample_rate_hz"] == 10_000.0  # hardware: the dlqr table
    # the inputs table lists every design field, the version and the assumption set
    inputs = text[text.index('id="inputs"') :]
    for field in design.to_dict():
        if field not in ("force_curve", "model_basis_text"):
            assert f"<td>{field}</td>" in inputs, field
    assert f"<td>magsea</td><td>{__version__}</td>" in inputs
    assert "<td>assumptions</td><td>set</td><td>hardware</td>" in inputs
    assert PHYSICS in text and "10 kHz discrete LQR" in text
    # the simulated step is the one the inputs say: 0 -> half the torque range
    step = data["simulations"]["step"]
    assert step["scenario"]["tau1_nm"] == round(0.5 * m.torque_range_nm, 1)
    assert step["metrics"]["diverged"] is False
    torque = step["series"]["torque_nm"]
    assert_allclose(torque[-1], step["scenario"]["tau1_nm"], rtol=0.02)
    bw = data["simulations"]["tracking"]["metrics"]["bandwidth_hz"]
    assert 10.0 < bw < data["options"]["tracking_f1_hz"]
    # the drivetrain: the torque the motor holds continuously, from the thermal limit
    p, limits = aset.params, data["simulations"]["tracking"]["metrics"]["limits"]
    held = limits["continuous_current_a"] * p.torque_constant_nm_per_a / p.gear_ratio
    assert "<td>output torque held continuously (winding temperature)</td>" in text
    assert f'<td class="num">{held:.4g}</td>' in text
    assert held < data["simulations"]["tracking"]["scenario"]["offset_nm"]
    assert "not for sustained tracking at that torque" in text
    # verdicts and the demagnetisation check are on the sheet as computed
    assert "Demagnetisation" in text and rep["demagnetisation"]["verdict"] in text
    assert "Not computed for this sheet" in text  # no 3-D check was given


def test_the_sheet_carries_its_design_to_run_again(sheet, tmp_path: Path, capsys) -> None:
    _, text = sheet
    start = text.index('<pre id="design-json">') + len('<pre id="design-json">')
    design_json = html.unescape(text[start : text.index("</pre>", start)])
    path = tmp_path / "design.json"
    path.write_text(design_json, encoding="utf-8")
    assert main(["bom", "--design", str(path), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again == build_bom(get_preset(PHYSICS)).to_dict()


def test_a_given_3d_check_is_drawn_and_tabled(sheet) -> None:
    data, _ = sheet
    ver = {
        "deflection_rad": [0.05, 0.1], "torque_3d_nm": [1.5, 3.5], "torque_slice_nm": [1.4, 3.3],
        "ratio_3d_to_slice": [1.07, 1.06], "stiffness_3d_nm_per_rad": [42.0, 50.0],
        "stiffness_slice_nm_per_rad": [40.0, 48.0], "assumptions": "rigid magnets",
        "force_model": "physics", "face_points": 16,
    }  # fmt: skip
    text = render_html({**data, "verification": ver})
    assert "Not computed for this sheet" not in text
    assert "3-D model (every magnet)" in text and "rigid magnets; force model physics" in text
    assert f'<td class="num">{math.degrees(0.05):.4g}</td>' in text


def test_cli_writes_the_thesis_sheet_and_the_bom(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sheet"
    code = main(["datasheet", "--preset", "okken2021-prototype", "--assumptions", "thesis",
                 "--out", str(out), "--step", "1"])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "datasheet.html" in printed and "bom.csv" in printed
    text = (out / "datasheet.html").read_text(encoding="utf-8")
    assert "<td>assumptions</td><td>set</td><td>thesis</td>" in text
    assert "Discrete gain table" not in text  # the thesis' controller is continuous
    assert "thesis' force-curve fit" in text  # the K&J x 0.5 model is flagged
    assert "Step 0 -&gt; 1 Nm" in text or "Step 0 -> 1 Nm" in text
    assert (out / "bom.csv").read_text().startswith("item,category,")


def test_pdf_is_printed_when_chromium_is_there(sheet, tmp_path: Path) -> None:
    from tests.conftest import require_optional

    exe = chromium_path() or require_optional("chromium", "MAGSEA_REQUIRE_BROWSER")
    data, _ = sheet
    files = write_datasheet(data, tmp_path, pdf=True)
    assert files.pdf == tmp_path / "datasheet.pdf" and exe
    raw = files.pdf.read_bytes()
    assert raw.startswith(b"%PDF")
    assert len(raw) > 50_000  # figures drawn, not an empty page
    assert files.pdf_note == "printed by headless Chromium"


def test_without_chromium_the_sheet_says_so(sheet, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("MAGSEA_CHROMIUM", str(tmp_path / "no-such-browser"))
    data, _ = sheet
    files = write_datasheet(data, tmp_path, pdf=True)
    assert files.pdf is None and "not installed" in files.pdf_note
    assert (tmp_path / "datasheet.html").is_file()
    with pytest.raises(Exception, match="Chromium is not installed"):
        print_pdf(files.html, tmp_path / "x.pdf")


def test_options_are_checked() -> None:
    from magsea.errors import InputError

    with pytest.raises(InputError) as err:
        DatasheetOptions(assumptions="lab")
    assert err.value.field == "assumptions"
    assert json.dumps(DatasheetOptions().to_dict())


def test_a_force_curve_of_other_magnets_is_flagged(sheet) -> None:
    from magsea.export.datasheet import _curve_note

    data, text = sheet
    assert "The force curve is of" not in text  # the preset's curve is of its own magnets
    design = get_preset(PHYSICS)
    assert _curve_note(design.replace(thickness_scale=2.0).to_dict()) == ""  # a stack of them
    note = _curve_note(design.replace(magnet_height_m=0.01).to_dict())
    assert "12 x 30 x 12 mm magnets" in note and "12 x 30 x 10 mm" in note
    assert "arc segments" in _curve_note(design.replace(magnet_type="arc").to_dict())
    flagged = render_html({**data, "design": design.replace(magnet_height_m=0.01).to_dict()})
    assert '<p class="note">The force curve is of 12 x 30 x 12 mm magnets' in flagged
