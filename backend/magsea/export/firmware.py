"""The controller as firmware: C99 sources and JSON of an exported controller.

:func:`exported_for_design` builds the :class:`~magsea.core.controller_step.
ExportedController` of a design under a set of assumptions (the controller the
simulator runs for it); :func:`c_sources` writes it as a header + source pair
``magsea_controller.h`` / ``magsea_controller.c``: one control step in ``float``, no
dynamic allocation, no libm, the tables ``static const``. :func:`fixed_sources` writes
the same controller in fixed point (``int32_t`` values in stated Q formats, ``int64_t``
products, saturation) for boards without an FPU, as ``magsea_controller_fixed.h/.c``.
:func:`controller_json` is the JSON form for other tools; :func:`write_controller` and
:func:`firmware_zip` put them on disk or in a zip.

The C step is the arithmetic of :class:`~magsea.core.controller_step.ControllerStep`
(and so of the simulator's discrete controller) in single precision, with one change
for the precision float leaves: with an encoder quantum the deflection difference of
the torque-rate estimator is taken in whole counts (exact), not in radians.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from string import Template
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from magsea import __version__
from magsea.core.controller_step import ExportedController, export_controller
from magsea.errors import input_error

__all__ = [
    "c_sources",
    "controller_json",
    "exported_for_design",
    "firmware_zip",
    "fixed_sources",
    "write_controller",
]

FORMATS = ("c", "json")


def exported_for_design(
    preset: str | None = None,
    *,
    controller: str = "scheduled",
    assumptions: str = "hardware",
    sample_rate_hz: float | None = None,
    design: Any = None,
    design_name: str | None = None,
    params: Any = None,
    options: dict[str, Any] | None = None,
) -> ExportedController:
    """The exported controller of a design under a set of assumptions.

    Parameters
    ----------
    preset : str, optional
        A built-in design (default: the one the assumptions model).
    controller : str
        ``scheduled[:fraction|table|exact]`` or ``lqr:K`` (K in Nm/rad).
    assumptions : {"hardware", "thesis"}
        ``hardware``: the design's hub inertia, drivetrain limits and stop, a 10 kHz
        discrete LQR with one sample of delay; ``thesis``: Okken (2021)'s continuous
        controller, which needs ``sample_rate_hz`` to become firmware.
    sample_rate_hz : float, optional
        Loop rate (overrides the assumptions' default).
    design : ElementDesign, optional
        A design instead of a preset (``design_name`` names it, default ``custom``).
    params : ActuatorParams, optional
        Motor and gearbox parameters (Table III defaults).
    options : dict, optional
        Further :class:`~magsea.core.control.Controller` fields (``q1``, ``q2``, ``r``,
        ``k_min_nm_per_rad``, ``current_limit_a``, ...); None values take the defaults.

    Returns
    -------
    ExportedController
    """
    from magsea.core.assumptions import assumption_set
    from magsea.core.presets import get_preset

    if design is None and preset is not None:
        design, design_name = get_preset(preset), preset
    aset = assumption_set(assumptions, design=design, params=params, design_name=design_name)
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctl = aset.controller(
        controller, spring=spring, sample_rate_hz=sample_rate_hz, **(options or {})
    )
    return export_controller(
        ctl, plant.params, spring, drivetrain=plant.drivetrain, stop=plant.stop,
        info={"design": aset.design_name, "assumptions": aset.name,
              "magsea_version": __version__, "spring": spring.label},
    )  # fmt: skip


def controller_json(ex: ExportedController) -> str:
    """The JSON form (:meth:`ExportedController.to_dict`), indented."""
    return json.dumps(ex.to_dict(), indent=1, allow_nan=False) + "\n"


# ---------------------------------------------------------------------------- float C


def _f(value: float) -> str:
    """A float literal that rounds to the nearest single-precision value."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"not finite: {v}")
    text = f"{v:.9g}"
    if "e" not in text and "." not in text:
        text += ".0"
    return text + "f"


def _rows(values: NDArray[np.float64], fmt: Any, per_line: int = 4, indent: str = "    ") -> str:
    """A C initialiser body: ``values`` (1-D, or 2-D as nested braces)."""
    arr = np.asarray(values)
    if arr.ndim == 1:
        items = [fmt(v) for v in arr]
        lines = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
        return ",\n".join(indent + line for line in lines)
    return ",\n".join(indent + "{" + ", ".join(fmt(v) for v in row) + "}" for row in arr)


def _header_comment(ex: ExportedController, name: str, what: str) -> str:
    info = ex.info
    ctl = info.get("controller", {})
    lines = [
        f"{name} -- {what}",
        f"Generated by magsea {info.get('magsea_version', __version__)} "
        "(magsea export-controller); do not edit, regenerate.",
        "",
        f"Design: {info.get('design', '?')}; assumptions: {info.get('assumptions', '?')}; "
        f"controller: {ctl.get('code', '?')} ({ctl.get('label', '')}, "
        f"{ctl.get('discretisation', '?')}).",
        f"Stiffness model: {ex.stiffness_model.label or '?'}.",
        f"Loop rate {ex.sample_rate_hz:g} Hz, computation delay {ex.delay_samples} sample(s), "
        f"torque rate {ex.torque_rate_estimator}.",
    ]
    for note in info.get("notes", []):
        lines.append(f"Note: {note}.")
    return "/*\n" + "\n".join((" * " + ln).rstrip() for ln in lines) + "\n */\n"


_H = Template(
    r"""$comment
/*
 * The control law (Okken (2021), Eq 14, discrete, with the delayed commands):
 *
 *   u_k = N_FF tau_ref - N1 tau - N2 dtau/dt - sum_{j=1..D} M_j u_(k-j)
 *
 * clamped to +-peak current (+-continuous current while the winding is hot) and
 * applied D = MAGSEA_DELAY_SAMPLES samples after it is computed. The gains are
 * interpolated linearly over a stiffness grid (the nearest row outside it) at the
 * stiffness the model spring has at the measured deflection. The torque rate is
 * measured, or estimated as alpha r + (1 - alpha) k_model (d - d_prev) f_s.
 *
 * Usage: call magsea_controller_reset() once (with the holding current of the
 * starting torque, n tau / g, or 0), then magsea_controller_step() every
 * 1 / MAGSEA_SAMPLE_RATE_HZ s and apply the current it returns. SI units: Nm, rad,
 * Nm/s, A. No dynamic allocation; no libm; all state is in magsea_controller.
 */
#ifndef MAGSEA_CONTROLLER_H
#define MAGSEA_CONTROLLER_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MAGSEA_SAMPLE_RATE_HZ $rate
#define MAGSEA_DELAY_SAMPLES $delay
#define MAGSEA_GAIN_ROWS $rows       /* stiffness grid points (1: fixed gains) */
#define MAGSEA_GAIN_COLUMNS $cols    /* N1, N2, N_FF, M_1..M_D */
#define MAGSEA_SCHEDULE_FRACTION $fraction  /* 1: N2 = (a k + b) / (k + c) */
#define MAGSEA_MODEL_PIECES $pieces   /* stiffness model: polynomial pieces */
#define MAGSEA_MODEL_TERMS $terms     /* coefficients per piece */
#define MAGSEA_RATE_DIFFERENCE $difference  /* 1: estimate dtau/dt from the deflection */
#define MAGSEA_ESTIMATOR_ALPHA $alpha
#define MAGSEA_HAS_DEFLECTION_QUANTUM $has_quantum  /* 1: round to the encoder quantum */
#define MAGSEA_DEFLECTION_QUANTUM_RAD $quantum
#define MAGSEA_HAS_PEAK_LIMIT $has_peak
#define MAGSEA_PEAK_CURRENT_A $peak
#define MAGSEA_HAS_CONTINUOUS_LIMIT $has_cont
#define MAGSEA_CONTINUOUS_CURRENT_A $cont

/* What the board measures at a sample. */
typedef struct {
    float reference_nm;          /* torque reference, Nm */
    float torque_nm;             /* measured torque (load cell), Nm */
    float deflection_rad;        /* measured deflection, rad */
    float torque_rate_nm_per_s;  /* measured torque rate, Nm/s (unused by the estimator) */
    int thermal_limited;         /* nonzero: the winding is at its maximum temperature rise */
} magsea_measurement;

/* The controller's state (and what the last step computed). */
typedef struct {
    float history_a[MAGSEA_DELAY_SAMPLES + 1];  /* [0]: this sample's command */
    float rate_estimate_nm_per_s;
    float previous_deflection_rad;
    int32_t previous_counts;
    int started;
    float stiffness_estimate_nm_per_rad;
    float command_a;   /* the clamped command computed at the last step */
    int held;          /* the stiffness was outside the grid (nearest gains held) */
    int clamped;       /* the command was limited */
} magsea_controller;

/* Fill the delay line with holding_current_a and clear the estimator. */
void magsea_controller_reset(magsea_controller *ctl, float holding_current_a);

/* One sample: returns the current to apply now, A. */
float magsea_controller_step(magsea_controller *ctl, const magsea_measurement *m);

/* Stiffness of the model spring at a deflection, Nm/rad. */
float magsea_model_stiffness(float deflection_rad);

/* Gains [N1, N2, N_FF, M_1..] at a stiffness; returns 1 when held at the grid's edge. */
int magsea_gains(float stiffness_nm_per_rad, float gains[MAGSEA_GAIN_COLUMNS]);

#ifdef __cplusplus
}
#endif

#endif /* MAGSEA_CONTROLLER_H */
"""
)

_C = Template(
    r"""$comment
#include "magsea_controller.h"

#if !MAGSEA_SCHEDULE_FRACTION
/* Gain table: stiffness grid (Nm/rad) and rows [N1 A/Nm, N2 A s/Nm, N_FF A/Nm, M_j A/A]. */
static const float gain_k[MAGSEA_GAIN_ROWS] = {
$gain_k
};
static const float gain_table[MAGSEA_GAIN_ROWS][MAGSEA_GAIN_COLUMNS] = {
$gain_table
};
#endif
$fraction_block
/* Stiffness model: per piece i, k(d) = sum_j c[i][j] (d - x_i)^(T-1-j), Nm/rad;
 * beyond the ends the end stiffness is held. */
static const float model_x[MAGSEA_MODEL_PIECES + 1] = {
$model_x
};
static const float model_c[MAGSEA_MODEL_PIECES][MAGSEA_MODEL_TERMS] = {
$model_c
};
#define MODEL_INVERSE_SPACING $inv_spacing  /* 1/spacing if uniform, else 0 */

float magsea_model_stiffness(float deflection_rad)
{
    int i;
    int j;
    float dx;
    float k;
    const int m = MAGSEA_MODEL_PIECES;
    if (deflection_rad <= model_x[0]) {
        i = 0;
        dx = 0.0f;
    } else if (deflection_rad >= model_x[m]) {
        i = m - 1;
        dx = model_x[m] - model_x[m - 1];
    } else {
        if (MODEL_INVERSE_SPACING > 0.0f) {
            i = (int)((deflection_rad - model_x[0]) * MODEL_INVERSE_SPACING);
            if (i > m - 1) {
                i = m - 1;
            }
        } else {
            int lo = 0;
            int hi = m;
            while (hi - lo > 1) {
                int mid = (lo + hi) >> 1;
                if (model_x[mid] <= deflection_rad) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            i = lo;
        }
        dx = deflection_rad - model_x[i];
    }
    k = model_c[i][0];
    for (j = 1; j < MAGSEA_MODEL_TERMS; ++j) {
        k = k * dx + model_c[i][j];
    }
    return k;
}

int magsea_gains(float stiffness_nm_per_rad, float gains[MAGSEA_GAIN_COLUMNS])
{
    const float k = stiffness_nm_per_rad;
    int j;
#if MAGSEA_SCHEDULE_FRACTION
    float kh = k;
    int held = 0;
    if (kh < FRACTION_K_MIN) {
        kh = FRACTION_K_MIN;
        held = 1;
    } else if (kh > FRACTION_K_MAX) {
        kh = FRACTION_K_MAX;
        held = 1;
    }
    gains[0] = FRACTION_N1;
    gains[1] = (FRACTION_A * kh + FRACTION_B) / (kh + FRACTION_C);
    gains[2] = FRACTION_N_FF;
    for (j = 3; j < MAGSEA_GAIN_COLUMNS; ++j) {
        gains[j] = 0.0f;
    }
    return held;
#else
    const int m = MAGSEA_GAIN_ROWS;
    int lo = 0;
    int hi = m - 1;
    float f;
    if (m == 1 || k <= gain_k[0]) {
        for (j = 0; j < MAGSEA_GAIN_COLUMNS; ++j) {
            gains[j] = gain_table[0][j];
        }
        return m > 1 && k < gain_k[0];
    }
    if (k >= gain_k[m - 1]) {
        for (j = 0; j < MAGSEA_GAIN_COLUMNS; ++j) {
            gains[j] = gain_table[m - 1][j];
        }
        return k > gain_k[m - 1];
    }
    while (hi - lo > 1) {
        int mid = (lo + hi) >> 1;
        if (gain_k[mid] <= k) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    f = (k - gain_k[lo]) / (gain_k[hi] - gain_k[lo]);
    for (j = 0; j < MAGSEA_GAIN_COLUMNS; ++j) {
        gains[j] = gain_table[lo][j] + f * (gain_table[hi][j] - gain_table[lo][j]);
    }
    return 0;
#endif
}

void magsea_controller_reset(magsea_controller *ctl, float holding_current_a)
{
    int j;
    for (j = 0; j <= MAGSEA_DELAY_SAMPLES; ++j) {
        ctl->history_a[j] = holding_current_a;
    }
    ctl->rate_estimate_nm_per_s = 0.0f;
    ctl->previous_deflection_rad = 0.0f;
    ctl->previous_counts = 0;
    ctl->started = 0;
    ctl->stiffness_estimate_nm_per_rad = 0.0f;
    ctl->command_a = holding_current_a;
    ctl->held = 0;
    ctl->clamped = 0;
}

#if MAGSEA_HAS_DEFLECTION_QUANTUM
/* floor(d / q + 1/2): the encoder count nearest the deflection. */
static int32_t counts_of(float deflection_rad)
{
    const float y = deflection_rad / MAGSEA_DEFLECTION_QUANTUM_RAD + 0.5f;
    int32_t c = (int32_t)y;
    if ((float)c > y) {
        c -= 1;
    }
    return c;
}
#endif

float magsea_controller_step(magsea_controller *ctl, const magsea_measurement *m)
{
    float gains[MAGSEA_GAIN_COLUMNS];
    float d = m->deflection_rad;
    float k_est;
    float rate;
    float u;
    float lim = 0.0f;
    int limited = 0;
    int j;
#if MAGSEA_HAS_DEFLECTION_QUANTUM
    const int32_t counts = counts_of(d);
    d = (float)counts * MAGSEA_DEFLECTION_QUANTUM_RAD;
#endif
    k_est = magsea_model_stiffness(d);
#if MAGSEA_RATE_DIFFERENCE
    {
        float raw = 0.0f;
        if (ctl->started) {
#if MAGSEA_HAS_DEFLECTION_QUANTUM
            raw = k_est * (float)(counts - ctl->previous_counts)
                  * (MAGSEA_DEFLECTION_QUANTUM_RAD * MAGSEA_SAMPLE_RATE_HZ);
#else
            raw = k_est * (d - ctl->previous_deflection_rad) * MAGSEA_SAMPLE_RATE_HZ;
#endif
        }
        rate = MAGSEA_ESTIMATOR_ALPHA * ctl->rate_estimate_nm_per_s
               + (1.0f - MAGSEA_ESTIMATOR_ALPHA) * raw;
    }
#else
    rate = m->torque_rate_nm_per_s;
#endif
#if MAGSEA_HAS_DEFLECTION_QUANTUM
    ctl->previous_counts = counts;
#endif
    ctl->previous_deflection_rad = d;
    ctl->started = 1;
    for (j = MAGSEA_DELAY_SAMPLES; j > 0; --j) {
        ctl->history_a[j] = ctl->history_a[j - 1];
    }
    ctl->held = magsea_gains(k_est, gains);
    u = gains[2] * m->reference_nm - gains[0] * m->torque_nm;
    u -= gains[1] * rate;
    for (j = 1; j <= MAGSEA_DELAY_SAMPLES; ++j) {
        u -= gains[2 + j] * ctl->history_a[j];
    }
#if MAGSEA_HAS_PEAK_LIMIT
    lim = MAGSEA_PEAK_CURRENT_A;
    limited = 1;
#endif
#if MAGSEA_HAS_CONTINUOUS_LIMIT
    if (m->thermal_limited && (!limited || MAGSEA_CONTINUOUS_CURRENT_A < lim)) {
        lim = MAGSEA_CONTINUOUS_CURRENT_A;
        limited = 1;
    }
#else
    (void)m->thermal_limited;
#endif
    ctl->clamped = 0;
    if (limited) {
        if (u > lim) {
            u = lim;
            ctl->clamped = 1;
        } else if (u < -lim) {
            u = -lim;
            ctl->clamped = 1;
        }
    }
    (void)lim;
    ctl->history_a[0] = u;
    ctl->rate_estimate_nm_per_s = rate;
    ctl->stiffness_estimate_nm_per_rad = k_est;
    ctl->command_a = u;
    return ctl->history_a[MAGSEA_DELAY_SAMPLES];
}
"""
)

_FRACTION = Template(
    r"""
/* Fraction schedule (Okken (2021), Eq 15): N2 = (a k + b) / (k + c), k held in k_min..k_max. */
#define FRACTION_A $a
#define FRACTION_B $b
#define FRACTION_C $c
#define FRACTION_N1 $n1
#define FRACTION_N_FF $n_ff
#define FRACTION_K_MIN $k_min
#define FRACTION_K_MAX $k_max
"""
)


def c_sources(ex: ExportedController) -> dict[str, str]:
    """``magsea_controller.h`` and ``.c``: one control step in float (C99).

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> from magsea.core.controller_step import export_controller
    >>> from magsea.core.plant import ActuatorParams
    >>> from magsea.core.springs import okken2021_polynomial_spring
    >>> ex = export_controller(parse_controller("lqr:30", sample_rate_hz=5e3),
    ...                        ActuatorParams(), okken2021_polynomial_spring())
    >>> files = c_sources(ex)
    >>> sorted(files), "#define MAGSEA_SAMPLE_RATE_HZ 5000.0f" in files["magsea_controller.h"]
    (['magsea_controller.c', 'magsea_controller.h'], True)
    """
    model = ex.stiffness_model
    frac = ex.fraction
    fraction_block = ""
    if ex.schedule == "fraction" and frac is not None:
        fraction_block = _FRACTION.substitute(
            a=_f(frac.a), b=_f(frac.b), c=_f(frac.c), n1=_f(frac.n1), n_ff=_f(frac.n_ff),
            k_min=_f(frac.k_min_nm_per_rad), k_max=_f(frac.k_max_nm_per_rad),
        )  # fmt: skip
    peak, cont = ex.peak_current_a, ex.continuous_current_a
    header = _H.substitute(
        comment=_header_comment(ex, "magsea_controller.h", "one step of a magsea controller"),
        rate=_f(ex.sample_rate_hz),
        delay=ex.delay_samples,
        rows=ex.gains.shape[0],
        cols=ex.gains.shape[1],
        fraction=int(ex.schedule == "fraction"),
        pieces=model.coefficients.shape[0],
        terms=model.coefficients.shape[1],
        difference=int(ex.torque_rate_estimator == "difference"),
        alpha=_f(ex.estimator_alpha),
        has_quantum=int(ex.deflection_quantum_rad > 0.0),
        quantum=_f(ex.deflection_quantum_rad),
        has_peak=int(peak is not None),
        peak=_f(peak or 0.0),
        has_cont=int(cont is not None),
        cont=_f(cont or 0.0),
    )
    source = _C.substitute(
        comment=_header_comment(ex, "magsea_controller.c", "one step of a magsea controller"),
        gain_k=_rows(ex.stiffness_grid_nm_per_rad, _f),
        gain_table=_rows(ex.gains, _f),
        fraction_block=fraction_block,
        model_x=_rows(model.breakpoints_rad, _f),
        model_c=_rows(model.coefficients, _f),
        inv_spacing=_f(model.inverse_spacing_per_rad),
    )
    return {"magsea_controller.h": header, "magsea_controller.c": source}


def fixed_sources(ex: ExportedController) -> dict[str, str]:
    """``magsea_controller_fixed.h`` and ``.c``: the step in fixed point (see module)."""
    from magsea.export.firmware_fixed import fixed_point_sources

    return fixed_point_sources(ex)


def write_controller(
    ex: ExportedController,
    out_dir: str | Path,
    *,
    fmt: Literal["c", "json"] = "c",
    fixed_point: bool = False,
) -> list[Path]:
    """Write the C sources (``fmt="c"``, with the fixed-point pair if asked) or the JSON."""
    if fmt not in FORMATS:
        raise input_error("format", f"be one of {list(FORMATS)}", fmt)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if fmt == "json":
        files = {"magsea_controller.json": controller_json(ex)}
    else:
        files = c_sources(ex)
        if fixed_point:
            files.update(fixed_sources(ex))
    paths = []
    for name, text in files.items():
        path = out / name
        path.write_text(text)
        paths.append(path)
    return paths


def firmware_zip(ex: ExportedController, *, fixed_point: bool = True) -> bytes:
    """A zip of the C sources (float and, by default, fixed point) and the JSON."""
    files = {**c_sources(ex), "magsea_controller.json": controller_json(ex)}
    if fixed_point:
        files.update(fixed_sources(ex))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, text in files.items():
            zf.writestr(name, text)
    return buf.getvalue()
