"""The datasheet of a design: one self-contained HTML file (and a PDF of it).

:func:`datasheet_data` evaluates a design the way the studio does and collects every
number the sheet shows, with the inputs behind them, as one JSON-ready dict;
:func:`render_html` turns that dict into one HTML file with plotly.js inlined from the
installed ``plotly`` package (it opens offline and loads nothing); :func:`print_pdf`
prints that file with headless Chromium when one is installed.

What the sheet holds, and where each number comes from:

- the geometry drawing (:func:`magsea.core.layout.element_layout` at rest);
- torque and stiffness over the deflection (:func:`magsea.core.report.element_report`:
  exact slice model, 401 points) with the odd polynomial fit, and the 3-D check
  (:func:`magsea.core.element3d.verify_element`) where one was computed;
- the metrics, requirement verdicts and the demagnetisation verdict
  (:func:`magsea.core.demag.demagnetisation_check`);
- the bill of materials (:func:`magsea.export.bom.build_bom`);
- the scheduled LQR of the assumption set (:mod:`magsea.core.assumptions`): the fraction
  fit of N2 (Okken (2021), Eq 15) and the gain table over the schedule range (under the
  hardware assumptions also the discrete 10 kHz table the loop runs);
- a simulated step and a torque-tracking sweep of the non-linear element with that
  controller (:func:`magsea.core.simulate.simulate`);
- an inputs table listing every input above, the magsea version and the assumption set.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import html
import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from magsea import __version__
from magsea.core.assumptions import assumption_set
from magsea.core.control import gain_schedule
from magsea.core.element import ElementDesign
from magsea.core.encoding import plain
from magsea.core.layout import element_layout
from magsea.core.report import element_report
from magsea.core.requirements import THESIS_TABLE_2_2, RequirementSet
from magsea.core.simulate import Scenario, simulate
from magsea.errors import MagseaError, input_error
from magsea.export.bom import Fasteners, SparePolicy, bom_csv, build_bom

__all__ = [
    "DatasheetOptions",
    "chromium_path",
    "datasheet_data",
    "print_pdf",
    "render_html",
    "write_datasheet",
]

#: Libraries whose versions the sheet records beside magsea's.
_LIBRARIES = ("numpy", "scipy", "control", "magpylib", "numba", "plotly")
#: Width of every figure, px: fits an A4 page printed with Chromium's default margins.
FIGURE_WIDTH_PX = 700
#: Points per simulated series kept on the sheet.
_SERIES_POINTS = 1500


@dataclass(frozen=True)
class DatasheetOptions:
    """What the sheet evaluates beyond the design itself.

    Parameters
    ----------
    assumptions : {"hardware", "thesis"}
        The set of assumptions of the plant and controller (:mod:`magsea.core.assumptions`).
    step_nm : float or None
        Step ``0 -> step_nm`` simulated; None: half the element's torque range, rounded
        to 0.1 Nm.
    tracking_offset_nm, tracking_amplitude_nm : float or None
        Swept-sine torque tracking about an offset; None: half and a tenth of the torque
        range (0.1 Nm rounding).
    tracking_f0_hz, tracking_f1_hz, tracking_duration_s : float
        The log sweep (default 2 Hz to 500 Hz in 2 s; Okken (2021) sweeps 1 Hz to 1 kHz in
        100 s). The short sweep keeps the sheet within seconds; 500 Hz is several times
        the bandwidth of the prototype's loop, and the drivetrain limits of the hardware
        assumptions are met well before 1 kHz with a 1 Nm amplitude.
    points, fit_degree : int
        Deflection points of the curve and degree of the odd torque polynomial.
    """

    assumptions: str = "hardware"
    step_nm: float | None = None
    tracking_offset_nm: float | None = None
    tracking_amplitude_nm: float | None = None
    tracking_f0_hz: float = 2.0
    tracking_f1_hz: float = 500.0
    tracking_duration_s: float = 2.0
    points: int = 401
    fit_degree: int = 11

    def __post_init__(self) -> None:
        if self.assumptions not in ("hardware", "thesis"):
            raise input_error("assumptions", "be 'hardware' or 'thesis'", self.assumptions,
                              allowed="hardware, thesis")  # fmt: skip
        if not (math.isfinite(self.tracking_duration_s) and 0 < self.tracking_duration_s <= 20):
            raise input_error("tracking_duration_s", "lie in (0, 20] s", self.tracking_duration_s,
                              allowed="(0, 20]")  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dataclasses.asdict(self)


def _round01(value: float) -> float:
    return max(0.1, round(value, 1))


def _versions() -> dict[str, str]:
    out = {"magsea": __version__}
    for name in _LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:  # pragma: no cover - every one is a dependency
            out[name] = "not installed"
    return out


def _series(result: Any, names: tuple[str, ...]) -> dict[str, Any]:
    d = result.to_dict(max_points=_SERIES_POINTS)
    d["series"] = {k: v for k, v in d["series"].items() if k in names}
    return d


def datasheet_data(
    design: ElementDesign,
    *,
    name: str,
    preset: str | None = None,
    options: DatasheetOptions | None = None,
    requirements: RequirementSet = THESIS_TABLE_2_2,
    geometry: Any = None,
    fasteners: Fasteners | None = None,
    spares: SparePolicy | None = None,
    verification: dict[str, Any] | None = None,
    source: str = "",
) -> dict[str, Any]:
    """Evaluate a design for its datasheet: every section's numbers and their inputs.

    Parameters
    ----------
    design : ElementDesign
        The element.
    name : str
        What to call it on the sheet.
    preset : str, optional
        The built-in design it is (None for a stored or edited one).
    options : DatasheetOptions, optional
        Assumption set, simulated scenarios, curve points.
    requirements : RequirementSet, optional
        What the verdicts check (default Okken (2021) Table 2.2).
    geometry, fasteners, spares : optional
        Bill-of-materials inputs (:func:`magsea.export.bom.build_bom`): the hubs'
        :class:`~magsea.core.hub_geometry.HubGeometry`, the fastener choices, the spares.
    verification : dict, optional
        A 3-D check of this design (:meth:`VerificationReport.to_dict`), when computed.
    source : str, optional
        Where the design came from in words (``preset okken2021-prototype``, ``design #3``).

    Returns
    -------
    dict
        JSON-ready; :func:`render_html` draws it.
    """
    opts = options or DatasheetOptions()
    report = element_report(
        design, points=opts.points, fit_degree=opts.fit_degree, requirements=requirements
    )
    rep = report.to_dict(include_design=False)
    torque_range = float(report.metrics.torque_range_nm)
    aset = assumption_set(opts.assumptions, design=design, design_name=preset or "custom")
    spring = aset.spring()
    k_min, k_max = aset.schedule_range_nm_per_rad()
    schedule = gain_schedule(k_min, k_max, params=aset.params)
    # the discrete table (hardware) at the rows the sheet shows: each point solves a DARE
    shown = schedule.stiffness_nm_per_rad[_rows_every(len(schedule.stiffness_nm_per_rad), 12)]
    discrete = aset.discrete_schedule(shown, schedule.q1, schedule.q2, schedule.r)
    if discrete is not None:
        discrete["stiffness_nm_per_rad"] = shown.tolist()
    controller = aset.controller("scheduled", spring=spring)
    plant = aset.plant("nonlinear", spring)
    step_nm = opts.step_nm if opts.step_nm is not None else _round01(0.5 * torque_range)
    offset = (
        opts.tracking_offset_nm
        if opts.tracking_offset_nm is not None
        else _round01(0.5 * torque_range)
    )
    amplitude = (
        opts.tracking_amplitude_nm
        if opts.tracking_amplitude_nm is not None
        else _round01(0.1 * torque_range)
    )
    step = Scenario("step", tau0_nm=0.0, tau1_nm=step_nm)
    tracking = Scenario(
        "tracking", offset_nm=offset, amplitude_nm=amplitude, f0_hz=opts.tracking_f0_hz,
        f1_hz=opts.tracking_f1_hz, duration_s=opts.tracking_duration_s,
    )  # fmt: skip
    step_result = simulate(plant, controller, step, warn=False)
    tracking_result = simulate(plant, controller, tracking, warn=False)
    keep = ("time_s", "torque_nm", "reference_nm", "current_a", "stiffness_nm_per_rad",
            "deflection_rad")  # fmt: skip
    bom = build_bom(design, geometry=geometry, fasteners=fasteners, spares=spares)
    data = {
        "title": f"magsea datasheet: {name}",
        "name": name,
        "preset": preset,
        "source": source or (f"preset {preset}" if preset else "custom design"),
        "generated_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "versions": _versions(),
        "options": opts.to_dict(),
        "assumptions": aset.to_dict(),
        "design": design.to_dict(),
        "requirement_set": requirements.to_dict(),
        "report": rep,
        "layout": element_layout(design, 0.0).to_dict(),
        "verification": verification,
        "bom": bom.to_dict(),
        "controller": {
            "settings": controller.to_dict(),
            "schedule": schedule.to_dict(),
            "discrete": discrete,
            "k_range_nm_per_rad": [k_min, k_max],
            "spring": spring.to_dict() if hasattr(spring, "to_dict") else str(spring),
        },
        "simulations": {
            "step": _series(step_result, keep),
            "tracking": tracking_result.to_dict(include_series=False),
        },
    }
    return plain(data)


# -- HTML ----------------------------------------------------------------------------------
def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _num(value: Any, digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value == 0:
            return "0"
        return f"{value:.{digits}g}"
    return _e(value)


def _table(header: list[str], rows: list[list[Any]], *, cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = []
    for row in rows:
        cells = []
        for v in row:
            numeric = isinstance(v, int | float) and not isinstance(v, bool)
            cells.append(f'<td class="num">{_num(v)}</td>' if numeric else f"<td>{_num(v)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    klass = f' class="{cls}"' if cls else ""
    return f"<table{klass}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _figure(fig_id: str, fig: Any, label: str) -> str:
    fig.update_layout(
        width=FIGURE_WIDTH_PX, margin={"l": 60, "r": 20, "t": 40, "b": 50},
        template="plotly_white", font={"family": "sans-serif", "size": 12},
    )  # fmt: skip
    spec = fig.to_plotly_json()
    payload = json.dumps(
        {"data": spec.get("data", []), "layout": spec.get("layout", {})},
        default=_json_default, allow_nan=False,
    )  # fmt: skip
    payload = payload.replace("</", "<\\/")  # no "</script>" inside the JSON
    return (
        f'<div class="figure" id="{_e(fig_id)}" role="figure" aria-label="{_e(label)}"></div>'
        f'<script type="application/json" data-figure="{_e(fig_id)}">{payload}</script>'
    )


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _geometry_figure(data: dict[str, Any]) -> Any:
    import plotly.graph_objects as go

    d = data["design"]
    fig = go.Figure()
    r1, r2 = d["inner_radius_m"] * 1e3, d["outer_radius_m"] * 1e3
    ro = r2 + d["rim_width_m"] * 1e3
    t = np.linspace(0, 2 * np.pi, 241)
    for r, label in ((r1, "R1"), (r2, "R2"), (ro, "outer rim")):
        fig.add_trace(go.Scatter(x=r * np.cos(t), y=r * np.sin(t), mode="lines", name=label,
                                 line={"color": "#888", "width": 1, "dash": "dot"},
                                 hoverinfo="name"))  # fmt: skip
    n, beta = d["n_arms"], d["beta_rad"]
    sector = 2 * math.pi / n
    for hub, offset, colour in (("inner", 0.0, "#1f77b4"), ("outer", 0.5 * sector, "#ff7f0e")):
        xs: list[float | None] = []
        ys: list[float | None] = []
        for i in range(n):
            c = i * sector + offset
            arc = np.linspace(c - beta / 2, c + beta / 2, 30)
            pts = np.concatenate(
                [r1 * np.exp(1j * arc), r2 * np.exp(1j * arc[::-1]), [r1 * np.exp(1j * arc[0])]]
            )
            xs += [*pts.real.tolist(), None]
            ys += [*pts.imag.tolist(), None]
        fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines", name=f"{hub} hub arms",
                                 line={"color": colour, "width": 1.5}))  # fmt: skip
    xs, ys = [], []
    for m in data["layout"]["magnets"]:
        pts = _footprint(m)
        xs += [*(1e3 * pts[:, 0]).tolist(), float(1e3 * pts[0, 0]), None]
        ys += [*(1e3 * pts[:, 1]).tolist(), float(1e3 * pts[0, 1]), None]
    fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines", fill="toself", name="magnets",
                             line={"color": "#444", "width": 1},
                             fillcolor="rgba(120,120,120,0.35)"))  # fmt: skip
    for m in data["layout"]["magnets"]:
        c = np.array(m["centre_m"][:2]) * 1e3
        u = np.array(m["magnetisation_direction"][:2])
        size = (m["dimension_m"][0] if m["shape"] == "box" else 0.3 * (r2 - r1) * 1e-3) * 1e3
        tail, head = c - 0.35 * size * u, c + 0.35 * size * u
        fig.add_annotation(x=head[0], y=head[1], ax=tail[0], ay=tail[1], xref="x", yref="y",
                           axref="x", ayref="y", showarrow=True, arrowhead=2, arrowsize=1,
                           arrowwidth=1.5, arrowcolor="#d62728", text="")  # fmt: skip
    fig.update_layout(
        title="Geometry at rest (magnetisation S -> N in red)", height=620,
        xaxis={"title": "x [mm]", "scaleanchor": "y", "scaleratio": 1},
        yaxis={"title": "y [mm]"}, legend={"orientation": "h", "y": -0.12},
    )  # fmt: skip
    return fig


def _footprint(m: dict[str, Any]) -> np.ndarray:
    d = m["dimension_m"]
    if m["shape"] == "box":
        half = 0.5 * np.array([[-d[0], -d[1]], [d[0], -d[1]], [d[0], d[1]], [-d[0], d[1]]])
        c, s = math.cos(m["angle_rad"]), math.sin(m["angle_rad"])
        return np.array(m["centre_m"][:2]) + half @ np.array([[c, -s], [s, c]]).T
    phi = np.linspace(
        m["angle_rad"] - 0.5 * m["span_rad"], m["angle_rad"] + 0.5 * m["span_rad"], 24
    )
    outer = d[1] * np.column_stack([np.cos(phi), np.sin(phi)])
    inner = d[0] * np.column_stack([np.cos(phi[::-1]), np.sin(phi[::-1])])
    return np.vstack([outer, inner])


def _curve_figures(data: dict[str, Any]) -> tuple[Any, Any]:
    import plotly.graph_objects as go

    rep = data["report"]
    x = np.asarray(rep["deflection_rad"], dtype=float)
    deg = np.degrees(x)
    coeff = np.asarray(rep["fit"]["coefficients"], dtype=float)
    fit_t = np.polyval(coeff, x)
    fit_k = np.polyval(np.polyder(coeff), x)
    torque = go.Figure()
    torque.add_trace(go.Scatter(x=deg, y=rep["torque_nm"], name="slice model"))
    fit_name = f"odd polynomial, degree {rep['fit']['degree']}"
    torque.add_trace(go.Scatter(x=deg, y=fit_t, name=fit_name, line={"dash": "dash"}))
    stiff = go.Figure()
    stiff.add_trace(go.Scatter(x=deg, y=rep["stiffness_nm_per_rad"], name="slice model"))
    stiff.add_trace(go.Scatter(x=deg, y=fit_k, name="derivative of the fit", line={"dash": "dash"}))
    ver = data.get("verification")
    if ver:
        vd = np.degrees(np.asarray(ver["deflection_rad"], dtype=float))
        torque.add_trace(go.Scatter(x=vd, y=ver["torque_3d_nm"], mode="markers",
                                    name="3-D model (every magnet)"))  # fmt: skip
        stiff.add_trace(go.Scatter(x=vd, y=ver["stiffness_3d_nm_per_rad"], mode="markers",
                                   name="3-D model (every magnet)"))  # fmt: skip
    torque.update_layout(title="Torque", height=360, xaxis_title="deflection [deg]",
                         yaxis_title="torque [Nm]")  # fmt: skip
    stiff.update_layout(title="Stiffness", height=360, xaxis_title="deflection [deg]",
                        yaxis_title="stiffness [Nm/rad]")  # fmt: skip
    return torque, stiff


def _schedule_figure(data: dict[str, Any]) -> Any:
    import plotly.graph_objects as go

    s = data["controller"]["schedule"]
    f = s["fit"]
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=s["stiffness_nm_per_rad"], y=s["n2"], name="N2, LQR at each k"))
    fig.add_trace(go.Scatter(x=s["stiffness_nm_per_rad"], y=s["fraction_n2"], name="fraction fit",
                             line={"dash": "dash"}))  # fmt: skip
    disc = data["controller"]["discrete"]
    if disc:
        fig.add_trace(
            go.Scatter(
                x=disc["stiffness_nm_per_rad"],
                y=disc["n2"],
                mode="lines+markers",
                name=f"N2, discrete LQR at {disc['sample_rate_hz']:g} Hz",
            )
        )
    fig.update_layout(
        title=f"N2 = ({f['a']:.4g} k + {f['b']:.4g}) / (k + {f['c']:.4g})", height=360,
        xaxis_title="stiffness k [Nm/rad]", yaxis_title="N2 [A s/Nm]",
    )  # fmt: skip
    return fig


def _step_figure(data: dict[str, Any]) -> Any:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    s = data["simulations"]["step"]["series"]
    t = [1e3 * v for v in s["time_s"]]
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    fig.add_trace(go.Scatter(x=t, y=s["reference_nm"], name="reference", line={"dash": "dot"}),
                  row=1, col=1)  # fmt: skip
    fig.add_trace(go.Scatter(x=t, y=s["torque_nm"], name="spring torque"), row=1, col=1)
    fig.add_trace(go.Scatter(x=t, y=s["current_a"], name="motor current"), row=2, col=1)
    fig.update_yaxes(title_text="torque [Nm]", row=1, col=1)
    fig.update_yaxes(title_text="current [A]", row=2, col=1)
    fig.update_xaxes(title_text="time [ms]", row=2, col=1)
    scen = data["simulations"]["step"]["scenario"]
    fig.update_layout(title=f"Step {scen['tau0_nm']:g} -> {scen['tau1_nm']:g} Nm", height=480)
    return fig


def _tracking_figure(data: dict[str, Any]) -> Any:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    tr = data["simulations"]["tracking"]
    fr = tr.get("frequency_response") or {}
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    fig.add_trace(go.Scatter(x=fr.get("frequency_hz", []), y=fr.get("magnitude_db", []),
                             name="magnitude"), row=1, col=1)  # fmt: skip
    fig.add_trace(go.Scatter(x=fr.get("frequency_hz", []), y=fr.get("phase_deg", []),
                             name="phase"), row=2, col=1)  # fmt: skip
    fig.update_xaxes(type="log")
    fig.update_xaxes(title_text="frequency [Hz]", row=2, col=1)
    fig.update_yaxes(title_text="torque / reference [dB]", row=1, col=1)
    fig.update_yaxes(title_text="phase [deg]", row=2, col=1)
    sc = tr["scenario"]
    fig.update_layout(
        title=f"Torque tracking, {sc['offset_nm']:g} +- {sc['amplitude_nm']:g} Nm, "
        f"{sc['f0_hz']:g}..{sc['f1_hz']:g} Hz", height=480,
    )  # fmt: skip
    return fig


_METRIC_LABELS = {
    "free_travel_rad": ("free travel", "deg", math.degrees),
    "beta_rad": ("wedge angle beta", "deg", math.degrees),
    "torque_range_nm": ("torque range", "Nm", None),
    "base_stiffness_nm_per_rad": ("stiffness at rest", "Nm/rad", None),
    "min_stiffness_nm_per_rad": ("minimum stiffness", "Nm/rad", None),
    "max_stiffness_nm_per_rad": ("maximum stiffness", "Nm/rad", None),
    "dynamic_range": ("stiffness dynamic range", "-", None),
    "magnet_count": ("magnets", "-", None),
    "magnet_volume_m3": ("magnet volume", "mm^3", lambda v: v * 1e9),
    "magnet_mass_kg": ("magnet mass", "g", lambda v: v * 1e3),
    "hub_mass_kg": ("printed hubs mass", "g", lambda v: v * 1e3),
    "element_mass_kg": ("element mass", "g", lambda v: v * 1e3),
    "torque_density_nm_per_m3": ("torque density (magnet volume)", "Nm/m^3", None),
    "stiffness_density_nm_per_rad_m3": ("stiffness density (magnet volume)", "Nm/(rad m^3)", None),
    "element_torque_density_nm_per_m3": ("torque density (disc volume)", "Nm/m^3", None),
    "element_stiffness_density_nm_per_rad_m3": (
        "stiffness density (disc volume)",
        "Nm/(rad m^3)",
        None,
    ),
    "outer_diameter_m": ("outer diameter", "mm", lambda v: v * 1e3),
    "thickness_m": ("thickness", "mm", lambda v: v * 1e3),
    "deflection_limit_rad": ("deflection at contact", "deg", math.degrees),
    "min_gap_m": ("smallest magnetic gap", "mm", lambda v: v * 1e3),
    "remanence_t": ("Br at the operating temperature", "T", None),
}


def _metrics_rows(metrics: dict[str, Any]) -> list[list[Any]]:
    rows = []
    for key, value in metrics.items():
        if key not in _METRIC_LABELS or value is None:
            continue
        label, unit, conv = _METRIC_LABELS[key]
        rows.append([label, conv(value) if conv else value, unit, key, value])
    return rows


def _flat_rows(metrics: dict[str, Any]) -> list[list[Any]]:
    """``name, value`` rows of a metrics dict, nested dicts one level flattened."""
    rows: list[list[Any]] = []
    for key, value in metrics.items():
        if isinstance(value, dict):
            rows += [[f"{key}.{k}", v] for k, v in value.items() if not isinstance(v, dict | list)]
        elif isinstance(value, list):
            rows.append([key, ", ".join(_num(v) for v in value)])
        else:
            rows.append([key, value])
    return rows


def _inputs_rows(data: dict[str, Any]) -> list[list[Any]]:
    rows: list[list[Any]] = []
    d = data["design"]
    for key, value in d.items():
        if key in ("force_curve", "model_basis_text"):
            continue
        rows.append(["design", key, value])
    fc = d["force_curve"]
    for key in ("source", "label", "scale", "remanence_t", "magnet_size_m", "extension"):
        if key in fc:
            rows.append(
                ["force curve", key, json.dumps(fc[key]) if isinstance(fc[key], list) else fc[key]]
            )
    rows.append(
        ["force curve", "points (gap_m, force_n)", f"{len(fc.get('gaps_m', []))}, listed below"]
    )
    o = data["options"]
    rows.append(["evaluation", "method", "default (exact slice model)"])
    rows.append(["evaluation", "points", o["points"]])
    rows.append(["evaluation", "fit", f"odd polynomial, degree {o['fit_degree']}"])
    rows.append(["requirements", "set", data["requirement_set"]["name"]])
    a = data["assumptions"]
    rows.append(["assumptions", "set", a["name"]])
    rows.append(["assumptions", "design modelled", a["design"]])
    for key, value in (a.get("params") or {}).items():
        rows.append(["actuator", key, value])
    for section in ("drivetrain", "stop"):
        for key, value in (a.get(section) or {}).items():
            rows.append([section, key, value])
    for key, value in data["controller"]["settings"].items():
        if key in ("label", "code"):
            continue
        rows.append(["controller", key, value])
    for which in ("step", "tracking"):
        sc = data["simulations"][which]["scenario"]
        keys = ("tau0_nm", "tau1_nm", "duration_s") if which == "step" else (
            "offset_nm", "amplitude_nm", "f0_hz", "f1_hz", "duration_s", "sweep"
        )  # fmt: skip
        for key in keys:
            rows.append([f"{which} scenario", key, sc[key]])
        rows.append(
            [f"{which} scenario", "integrator step dt_s", data["simulations"][which]["dt_s"]]
        )
    b = data["bom"]
    for key, value in b["geometry"].items():
        rows.append(["hub geometry", key, value])
    for key, value in b["fasteners"].items():
        rows.append(["fasteners", key, value])
    rows.append(["spare magnets", "policy", b["spare_policy"]["text"]])
    for name, version in data["versions"].items():
        rows.append(["software", name, version])
    return rows


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:24px auto;
max-width:980px;color:#1a1a1a;line-height:1.4}
h1{font-size:1.6em;margin-bottom:0}h2{border-bottom:2px solid #1f77b4;padding-bottom:2px;
margin-top:1.6em}h3{margin-bottom:.3em}
table{border-collapse:collapse;margin:.5em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
td.num{text-align:right;font-variant-numeric:tabular-nums}
th{background:#f0f4f8}.muted{color:#555}.pass{color:#17692a;font-weight:600}
.fail{color:#b00020;font-weight:600}.note{background:#fff8e1;border-left:4px solid #f0ad00;
padding:4px 8px}.figure{width:700px;margin:.5em 0}
section{page-break-inside:auto}.figure,table{page-break-inside:avoid}
@media print{body{margin:0;max-width:none}details{display:block}
details>summary{list-style:none}h2{page-break-after:avoid}}
"""

_DRAW = """
(function(){
  var specs = document.querySelectorAll('script[data-figure]');
  for (var i = 0; i < specs.length; i++) {
    var id = specs[i].getAttribute('data-figure');
    var spec = JSON.parse(specs[i].textContent);
    Plotly.newPlot(document.getElementById(id), spec.data, spec.layout,
      {displaylogo: false, responsive: false, staticPlot: false});
  }
  document.documentElement.setAttribute('data-figures-drawn', String(specs.length));
})();
"""


def _verdict_rows(requirements: list[dict[str, Any]]) -> str:
    body = []
    for v in requirements:
        limit = []
        if v["minimum"] is not None:
            limit.append(f">= {_num(v['minimum'])}")
        if v["maximum"] is not None:
            limit.append(f"<= {_num(v['maximum'])}")
        mark = '<td class="pass">pass</td>' if v["passed"] else '<td class="fail">FAIL</td>'
        body.append(
            f'<tr><td>{_e(v["label"])}</td><td class="num">{_num(v["value"])}</td>'
            f"<td>{_e(v['unit'])}</td><td>{_e(' and '.join(limit))}</td>"
            f'<td class="num">{_num(v["margin"])}</td>{mark}</tr>'
        )
    head = "".join(f"<th>{h}</th>" for h in ("requirement", "value", "unit", "limit", "margin", ""))
    head = f"<tr>{head}</tr>"
    return f"<table><thead>{head}</thead><tbody>{''.join(body)}</tbody></table>"


def render_html(data: dict[str, Any]) -> str:
    """One self-contained HTML page of :func:`datasheet_data` output.

    plotly.js is inlined from the installed ``plotly`` package; the page references no
    URL and loads nothing (it opens offline). Figures are drawn by an inline script on
    load; ``<html data-figures-drawn="N">`` says when they are.
    """
    from plotly.offline import get_plotlyjs

    rep, bom, ctrl = data["report"], data["bom"], data["controller"]
    design, metrics = data["design"], rep["metrics"]
    parts: list[str] = []
    add = parts.append
    a = data["assumptions"]
    add(f"<h1>{_e(data['name'])}</h1>")
    add(
        f'<p class="muted">magsea {_e(data["versions"]["magsea"])} datasheet, generated '
        f"{_e(data['generated_utc'])}; source: {_e(data['source'])}; assumptions "
        f"<b>{_e(a['name'])}</b> (plant and controller: {_e(_ASSUMPTION_TEXT[a['name']])}); "
        f"element model: {_e(design.get('model_basis_text', ''))}</p>"
    )
    if design.get("model_basis") == "thesis-fit":
        add('<p class="note">This design uses the thesis\' force-curve fit (the K&amp;J table '
            "x 0.5, Okken (2021) appendix B.3); physics does not support that factor. Prefer the "
            "physics preset for hardware.</p>")  # fmt: skip
    curve_note = _curve_note(design)
    if curve_note:
        add(f'<p class="note">{_e(curve_note)}</p>')
    passed = rep["all_requirements_passed"]
    demag = metrics.get("demagnetisation") or {}
    add("<h2>Summary</h2>")
    add(_table(
        ["figure", "value", "unit"],
        [
            ["torque range", metrics["torque_range_nm"], "Nm"],
            ["stiffness at rest .. at contact", f"{_num(metrics['base_stiffness_nm_per_rad'])} .. "
             f"{_num(metrics['max_stiffness_nm_per_rad'])}", "Nm/rad"],
            ["free travel", math.degrees(metrics["free_travel_rad"]), "deg"],
            ["element mass", metrics["element_mass_kg"] * 1e3, "g"],
            ["outer diameter x thickness", f"{_num(metrics['outer_diameter_m'] * 1e3)} x "
             f"{_num(metrics['thickness_m'] * 1e3)}", "mm"],
            [f"requirements ({rep['requirement_set']})",
             "all pass" if passed else "NOT all pass", ""],
            ["demagnetisation", demag.get("verdict", "not checked"), ""],
            ["step rise / settling (5 %)", _step_text(data), "ms"],
            ["torque tracking -3 dB bandwidth",
             data["simulations"]["tracking"]["metrics"].get("bandwidth_hz"), "Hz"],
            *_drive_rows(data),
        ],
    ))  # fmt: skip
    limits_note = _limits_note(data)
    if limits_note:
        add(f'<p class="note">{_e(limits_note)}</p>')

    add('<section id="geometry"><h2>Geometry</h2>')
    add(_figure("fig-geometry", _geometry_figure(data), "Geometry of the element at rest"))
    add(
        f'<p class="muted">{design["n_arms"]} arms per hub, R1 = '
        f"{_num(design['inner_radius_m'] * 1e3)} mm, R2 = "
        f"{_num(design['outer_radius_m'] * 1e3)} mm, beta = "
        f"{_num(math.degrees(design['beta_rad']))} deg, free travel "
        f"{_num(math.degrees(design['free_travel_rad']))} deg, face set-back "
        f"{_num(design['face_setback_m'] * 1e3)} mm (magsea.core.layout).</p></section>"
    )

    add('<section id="curves"><h2>Torque and stiffness</h2>')
    tfig, kfig = _curve_figures(data)
    add(_figure("fig-torque", tfig, "Torque over deflection with the polynomial fit"))
    add(_figure("fig-stiffness", kfig, "Stiffness over deflection with the fit's derivative"))
    fit = rep["fit"]
    powers = list(range(fit["degree"], -1, -1))
    add("<h3>Polynomial fit (torque in Nm, deflection in rad)</h3>")
    add(
        _table(
            ["power", "coefficient"],
            [[p, c] for p, c in zip(powers, fit["coefficients"], strict=True) if c != 0.0],
        )
    )
    add(
        f'<p class="muted">torque RMSE {_num(fit["torque_rmse_nm"])} Nm (max '
        f"{_num(fit['torque_max_error_nm'])}), stiffness RMSE "
        f"{_num(fit['stiffness_rmse_nm_per_rad'])} Nm/rad (max "
        f"{_num(fit['stiffness_max_error_nm_per_rad'])}).</p>"
    )
    add("<h3>3-D check</h3>")
    ver = data.get("verification")
    if ver:
        add(_table(
            ["deflection [deg]", "torque 3-D [Nm]", "torque slice [Nm]", "ratio 3-D / slice",
             "stiffness 3-D [Nm/rad]", "stiffness slice [Nm/rad]"],
            [[math.degrees(x), t3, ts, r, k3, ks] for x, t3, ts, r, k3, ks in zip(
                ver["deflection_rad"], ver["torque_3d_nm"], ver["torque_slice_nm"],
                ver["ratio_3d_to_slice"], ver["stiffness_3d_nm_per_rad"],
                ver["stiffness_slice_nm_per_rad"], strict=True)],
        ))  # fmt: skip
        add(f'<p class="muted">{_e(ver.get("assumptions", ""))}; force model '
            f"{_e(ver.get('force_model'))}, {ver.get('face_points')} face points.</p>")  # fmt: skip
    else:
        add("<p>Not computed for this sheet (run <code>magsea datasheet --verify-3d</code>, "
            "<code>magsea verify</code> or “Verify in 3-D” on the Design page; a stored "
            "check of the same design is included).</p>")  # fmt: skip
    add("</section>")

    add('<section id="metrics"><h2>Metrics</h2>')
    add(_table(["metric", "value", "unit", "field", "SI value"], _metrics_rows(metrics)))
    add(f"<h2>Requirements: {_e(rep['requirement_set'])}</h2>")
    add(_verdict_rows(rep["requirements"]))
    add("<h3>Demagnetisation</h3>")
    if demag:
        cls = "pass" if demag["verdict"] == "ok" else "fail"
        add(
            f'<p><span class="{cls}">{_e(demag["verdict"])}</span>: worst reverse field '
            f"{_num(demag['worst_field_a_per_m'] / 1e3)} kA/m against Hcj "
            f"{_num(demag['coercivity_a_per_m'] / 1e3)} kA/m ({_e(demag['grade'])} at "
            f"{_num(demag['temperature_c'])} C), margin {_num(demag['margin'])}; at "
            f"{_e(demag['where'])}. {_e(demag.get('suggestion') or '')}</p>"
            f'<p class="muted">{_e(demag["method"])}.</p>'
        )
    else:
        add("<p>Not checked.</p>")
    add("</section>")

    add('<section id="bom"><h2>Bill of materials</h2>')
    add(_table(
        ["item", "description", "qty", "order", "size [mm]", "material", "mass each [g]",
         "mass [g]", "notes"],
        [[r["item"], r["description"], r["quantity"], r["order_quantity"], r["size_mm"],
          r["material"], None if r["mass_each_kg"] is None else r["mass_each_kg"] * 1e3,
          None if r["mass_kg"] is None else r["mass_kg"] * 1e3, r["notes"]] for r in bom["rows"]],
    ))  # fmt: skip
    add(
        f"<p>Magnets {_num(bom['magnet_mass_kg'] * 1e3)} g + printed parts "
        f"{_num(bom['printed_mass_kg'] * 1e3)} g + hardware (design) "
        f"{_num(bom['hardware_mass_kg'] * 1e3)} g = {_num(bom['element_mass_kg'] * 1e3)} g "
        f"(the metrics' element mass); fasteners and bearing estimated at "
        f"{_num(bom['fastener_mass_estimate_kg'] * 1e3)} g.</p>"
    )
    add("<h3>Magnet pockets (at rest; x towards the inner hub's arm 0)</h3>")
    add(_table(
        ["pocket", "centre x [mm]", "centre y [mm]", "magnetisation [deg]", "north face"],
        [[p["pocket"], p["centre_x_m"] * 1e3, p["centre_y_m"] * 1e3, p["magnetisation_angle_deg"],
          p["north_face"]] for p in bom["pockets"]],
    ))  # fmt: skip
    add(
        "<h3>Assumptions</h3><ul>"
        + "".join(f"<li>{_e(t)}</li>" for t in bom["assumptions"])
        + "</ul>"
    )
    add("</section>")

    add('<section id="controller"><h2>Controller: gain-scheduled LQR</h2>')
    s = ctrl["schedule"]
    f = s["fit"]
    lo, hi = ctrl["k_range_nm_per_rad"]
    add(
        f"<p>LQR weights Q1 = {_num(s['q1'])}, Q2 = {_num(s['q2'])}, R = {_num(s['r'])} "
        f"(Okken (2021) Table IV); schedule over {_num(lo)} .. {_num(hi)} Nm/rad "
        f"({len(s['stiffness_nm_per_rad'])} points), stiffness inferred from the measured "
        f"deflection through the element's spring model. N1 = {_num(float(np.mean(s['n1'])), 6)} "
        f"A/Nm (relative variation {_num(s['n1_relative_variation'])}); N2 fraction fit "
        f"(Okken (2021) Eq 15): N2 = ({_num(f['a'], 6)} k + {_num(f['b'], 6)}) / (k + "
        f"{_num(f['c'], 6)}) A s/Nm, max relative error {_num(100 * f['max_rel_error'])} %; "
        f"every scheduled loop stable: {_num(s['all_stable'])}.</p>"
    )
    add(_figure("fig-schedule", _schedule_figure(data), "Scheduled gain N2 over stiffness"))
    idx = _rows_every(len(s["stiffness_nm_per_rad"]), 12)
    header = ["k [Nm/rad]", "N1 [A/Nm]", "N2 LQR [A s/Nm]", "N2 fit [A s/Nm]", "N_FF [A/Nm]"]
    table = [[s["stiffness_nm_per_rad"][i], s["n1"][i], s["n2"][i], s["fraction_n2"][i],
              s["n_ff"][i]] for i in idx]  # fmt: skip
    add("<h3>Continuous gain table</h3>" + _table(header, table))
    add(
        '<p class="muted">For the board: <code>magsea export-controller</code> writes this '
        "controller (gain table, fraction fit and the spring's stiffness model) as C and JSON "
        "with the same assumptions.</p>"
    )
    disc = ctrl["discrete"]
    if disc:
        m_cols = [f"M{j + 1}" for j in range(len(disc["m"]))]
        add(f"<h3>Discrete gain table ({_num(disc['sample_rate_hz'])} Hz, "
            f"{disc['delay_samples']} sample delay; the loop the hardware runs)</h3>")  # fmt: skip
        add(_table(
            ["k [Nm/rad]", "N1", "N2", "N_FF", *m_cols],
            [[k, disc["n1"][i], disc["n2"][i], disc["n_ff"][i], *[col[i] for col in disc["m"]]]
             for i, k in enumerate(disc["stiffness_nm_per_rad"])],
        ))  # fmt: skip
    add("</section>")

    add('<section id="simulation"><h2>Simulated step and tracking</h2>')
    step = data["simulations"]["step"]
    add(_figure("fig-step", _step_figure(data), "Simulated step response"))
    add(_table(["metric", "value"], _flat_rows(step["metrics"])))
    tr = data["simulations"]["tracking"]
    add(_figure("fig-tracking", _tracking_figure(data), "Simulated torque tracking"))
    add(_table(["metric", "value"], _flat_rows(tr["metrics"])))
    notes = [*step.get("warnings", []), *tr.get("warnings", [])]
    if notes:
        add("<ul>" + "".join(f"<li>{_e(n)}</li>" for n in notes) + "</ul>")
    add("</section>")

    add('<section id="inputs"><h2>Inputs</h2>')
    add('<p class="muted">Every input of the numbers above; SI units as in the field names. '
        "Re-run with <code>magsea datasheet</code> and these inputs to get the same "
        "numbers.</p>")  # fmt: skip
    add(_table(["section", "input", "value"], _inputs_rows(data), cls="inputs"))
    fc = design["force_curve"]
    add("<details open><summary>Force curve points of one magnet pair</summary>")
    add(_table(["gap [m]", "force [N]"], [[g, v] for g, v in zip(
        fc.get("gaps_m", []), fc.get("forces_n", []), strict=False)]))  # fmt: skip
    add("</details>")
    # the design as `magsea datasheet --design FILE` reads it (derived fields dropped)
    derived = ("magnet_length_m", "beta_rad", "magnet_count", "model_basis", "model_basis_text")
    design_json = json.dumps({k: v for k, v in design.items() if k not in derived}, indent=1)
    add(
        "<details><summary>The design as JSON (save as a file for <code>magsea datasheet "
        f'--design FILE</code>)</summary><pre id="design-json">{_e(design_json)}</pre></details>'
    )
    req = data["requirement_set"]["requirements"]
    add(
        _table(
            ["requirement", "metric", "minimum", "maximum", "unit"],
            [[r["label"], r["metric"], r["minimum"], r["maximum"], r["unit"]] for r in req],
        )
    )
    add("</section>")

    body = "\n".join(parts)
    return (
        '<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(data['title'])}</title><style>{_CSS}</style>"
        f"<script>{get_plotlyjs()}</script></head><body>\n{body}\n"
        f"<script>{_DRAW}</script></body></html>\n"
    )


def _drive(data: dict[str, Any]) -> dict[str, float] | None:
    """Output torque the drivetrain holds continuously (thermal) and at its current limit,
    Nm, from the hardware runs' limits; None under the thesis assumptions (no limits)."""
    limits = data["simulations"]["tracking"]["metrics"].get("limits")
    params = data["assumptions"].get("params") or {}
    if not limits or not params.get("torque_constant_nm_per_a"):
        return None
    amps_per_nm = params["gear_ratio"] / params["torque_constant_nm_per_a"]  # steady state
    return {
        "amps_per_nm": amps_per_nm,
        "continuous_nm": limits["continuous_current_a"] / amps_per_nm,
        "peak_nm": limits["current_limit_a"] / amps_per_nm,
        "continuous_current_a": limits["continuous_current_a"],
        "current_limit_a": limits["current_limit_a"],
    }


def _drive_rows(data: dict[str, Any]) -> list[list[Any]]:
    drive = _drive(data)
    if drive is None:
        return []
    return [
        ["output torque held continuously (winding temperature)", drive["continuous_nm"], "Nm"],
        ["output torque at the current limit", drive["peak_nm"], "Nm"],
    ]


def _limits_note(data: dict[str, Any]) -> str:
    """What the drivetrain limits mean for the simulated figures, in words ("" if nothing)."""
    drive = _drive(data)
    tr = data["simulations"]["tracking"]
    if drive is None or not tr["metrics"].get("limit_hit"):
        return ""
    sc, lim = tr["scenario"], tr["metrics"]["limits"]
    text = (
        "The tracking run met the drivetrain limits (current limit "
        f"{_num(lim['current_limited_pct'])} %, supply voltage "
        f"{_num(lim['voltage_limited_pct'])} %, winding temperature "
        f"{_num(lim['thermal_limited_pct'])} % of the time)."
    )
    if sc["offset_nm"] > drive["continuous_nm"]:
        text += (
            f" Its offset ({_num(sc['offset_nm'])} Nm) is above the torque the motor holds "
            f"continuously ({_num(drive['continuous_nm'])} Nm: "
            f"{_num(drive['continuous_current_a'])} A at {_num(drive['amps_per_nm'])} A/Nm), "
            "so the winding heats towards its limit "
            f"during the {_num(sc['duration_s'])} s sweep: the bandwidth holds for bursts that "
            "short, not for sustained tracking at that torque (a longer sweep at that offset "
            "runs thermally limited)."
        )
    return text


def _curve_note(design: dict[str, Any]) -> str:
    """A warning when the force curve is of other magnets than the design's (as the Design
    page says it), else ``""``."""
    size = design["force_curve"].get("magnet_size_m")
    if not size:
        return ""
    text = " x ".join(f"{v * 1e3:.4g}" for v in size)
    if design["magnet_type"] == "arc":
        return (
            f"The force curve is of {text} mm box magnets (a x b x h); these magnets are arc "
            "segments. The model uses that curve unchanged (times the force scale): measure "
            "or compute a pair curve of these magnets for numbers to build on."
        )
    # per layer: the stacking factor scales the torque of these magnets (Okken (2021) §II-B2)
    mine = [design["magnet_width_m"], design["magnet_length_m"], design["magnet_height_m"]]
    if all(abs(x - y) <= 1e-6 * max(abs(y), 1e-9) for x, y in zip(mine, size, strict=True)):
        return ""
    return (
        f"The force curve is of {text} mm magnets (a x b x h); these magnets are "
        f"{' x '.join(f'{v * 1e3:.4g}' for v in mine)} mm. The model uses that curve unchanged "
        "(times the force scale): use a curve of these magnets (Magpylib or measured)."
    )


_ASSUMPTION_TEXT = {
    "thesis": "Okken (2021) Table III as printed, continuous control, no limits, no stop",
    "hardware": "hub inertia from the design, drivetrain limits, the mechanical stop, a 10 kHz "
    "discrete LQR with one sample of delay",
}


def _rows_every(n: int, count: int) -> list[int]:
    if n <= count:
        return list(range(n))
    return sorted({round(i * (n - 1) / (count - 1)) for i in range(count)})


def _step_text(data: dict[str, Any]) -> str:
    m = data["simulations"]["step"]["metrics"]
    rise, settle = m.get("rise_time_s"), m.get("settling_time_s")
    rise_ms = None if rise is None else rise * 1e3
    settle_ms = None if settle is None else settle * 1e3
    return f"{_num(rise_ms)} / {_num(settle_ms)}"


# -- files and PDF --------------------------------------------------------------------------
def chromium_path() -> str | None:
    """The headless Chromium to print PDFs with: ``MAGSEA_CHROMIUM``, else ``chromium`` (or
    ``chromium-browser``, ``google-chrome``) on PATH; None when there is none."""
    given = os.environ.get("MAGSEA_CHROMIUM")
    if given:
        path = Path(given)
        if path.is_file() and os.access(path, os.X_OK):
            return str(path)
        return shutil.which(given)
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def print_pdf(html_path: Path, pdf_path: Path, *, chromium: str | None = None,
              timeout_s: float = 120.0) -> Path:  # fmt: skip
    """Print an HTML file to PDF with headless Chromium.

    Raises
    ------
    MagseaError
        When no Chromium is installed (the message says so) or printing fails.
    """
    exe = chromium or chromium_path()
    if exe is None:
        raise MagseaError(
            "No PDF: headless Chromium is not installed (install chromium or set "
            "MAGSEA_CHROMIUM); the HTML datasheet is complete without it.",
            field="pdf",
        )
    pdf_path = Path(pdf_path)
    with tempfile.TemporaryDirectory(prefix="magsea-chromium-") as profile:
        cmd = [
            exe, "--headless", "--no-sandbox", "--disable-gpu", f"--print-to-pdf={pdf_path}",
            "--no-pdf-header-footer", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
            "--virtual-time-budget=10000", Path(html_path).resolve().as_uri(),
        ]  # fmt: skip
        try:
            proc = subprocess.run(cmd, capture_output=True, timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            raise MagseaError(f"Chromium did not print the PDF within {timeout_s:g} s.",
                              field="pdf") from None  # fmt: skip
    if proc.returncode != 0 or not pdf_path.is_file() or pdf_path.stat().st_size == 0:
        tail = proc.stderr.decode(errors="replace").strip().splitlines()[-3:]
        raise MagseaError(f"Chromium could not print the PDF (exit {proc.returncode}): "
                          f"{' / '.join(tail)}", field="pdf")  # fmt: skip
    return pdf_path


@dataclass(frozen=True)
class DatasheetFiles:
    """What :func:`write_datasheet` wrote: the HTML, the PDF (or why not) and the BOM CSV."""

    html: Path
    pdf: Path | None
    pdf_note: str
    bom_csv: Path


def write_datasheet(data: dict[str, Any], out_dir: Path, *, pdf: bool = False,
                    stem: str = "datasheet") -> DatasheetFiles:  # fmt: skip
    """Write ``<stem>.html`` (and ``<stem>.pdf`` when asked and Chromium is there) and
    ``bom.csv`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    html_path = out / f"{stem}.html"
    html_path.write_text(render_html(data), encoding="utf-8")
    bom_path = out / "bom.csv"
    bom_path.write_text(bom_csv(data["bom"]["rows"], data["bom"]["assumptions"]), encoding="utf-8")
    pdf_path: Path | None = None
    note = "not requested"
    if pdf:
        if chromium_path() is None:
            note = (
                "not written: headless Chromium is not installed (install chromium or set "
                "MAGSEA_CHROMIUM)"
            )
        else:
            pdf_path = print_pdf(html_path, out / f"{stem}.pdf")
            note = "printed by headless Chromium"
    return DatasheetFiles(html_path, pdf_path, note, bom_path)
