"""The fixed-point C variant of an exported controller, for boards without an FPU.

Every value is an ``int32_t`` in a stated Q format (``Qm.f``: ``f`` fraction bits, the
value is ``raw / 2^f``); products are taken in ``int64_t`` and rounded back; the
command saturates at the current limit and at the ``int32_t`` range. Formats:

=====================  =========  ==========================================
quantity               format     range / resolution
=====================  =========  ==========================================
torque, reference      Q11.20     +-2048 Nm / 9.5e-7 Nm
torque rate            Q19.12     +-5.2e5 Nm/s / 2.4e-4 Nm/s
current (and history)  Q11.20     +-2048 A / 9.5e-7 A
stiffness              Q15.16     +-32768 Nm/rad / 1.5e-5 Nm/rad
deflection             counts     the encoder quantum, or 2^-28 rad without one
gain column j          Q(31-f).f  ``f`` chosen per column from its largest value
estimator alpha        Q1.30
=====================  =========  ==========================================

Two approximations against the float step, both stated in the generated header: the
stiffness model is resampled to a uniform table in deflection counts (linear
interpolation; its largest deviation from the model is computed and written down),
and a fraction schedule is replaced by its table (the fit's values at the grid).
"""

from __future__ import annotations

import math
from string import Template

import numpy as np
from numpy.typing import NDArray

from magsea.core.controller_step import ExportedController
from magsea.errors import ControlError

__all__ = ["FIXED_FORMATS", "FixedLayout", "fixed_layout", "fixed_point_sources"]

#: Fraction bits of the signals (see the module table).
FIXED_FORMATS = {"torque": 20, "rate": 12, "current": 20, "stiffness": 16, "alpha": 30}
#: Deflection LSB without an encoder quantum, rad.
FREE_DEFLECTION_LSB_RAD = 2.0**-28
#: Largest number of intervals of the resampled stiffness table.
STIFFNESS_TABLE_INTERVALS = 1024


def _q(value: float, bits: int) -> int:
    """``round(value 2^bits)`` as an int32 (raises if it does not fit)."""
    raw = round(float(value) * 2.0**bits)
    if not -(2**31) <= raw < 2**31:
        msg = f"The value {value:g} does not fit a Q{31 - bits}.{bits} int32."
        raise ControlError(msg, field="fixed_point", value=value)
    return int(raw)


def _column_bits(col: NDArray[np.float64]) -> int:
    """Fraction bits that put a column's largest magnitude in 2^29..2^30."""
    top = float(np.max(np.abs(col)))
    if top == 0.0:
        return 30
    return int(30 - math.ceil(math.log2(top * (1.0 + 1e-12))))


class FixedLayout:
    """The integer tables and formats of the fixed-point step (what the C holds)."""

    def __init__(self, ex: ExportedController) -> None:
        fm = FIXED_FORMATS
        self.lsb_rad = ex.deflection_quantum_rad or FREE_DEFLECTION_LSB_RAD
        self.gain_bits = [_column_bits(ex.gains[:, j]) for j in range(ex.gains.shape[1])]
        signal_bits = [fm["torque"], fm["rate"], fm["torque"]] + [fm["current"]] * ex.delay_samples
        self.shifts = [
            g + s - fm["current"] for g, s in zip(self.gain_bits, signal_bits, strict=True)
        ]
        if min(self.shifts) < 1:
            msg = "A gain is too large for the fixed-point formats (shift < 1)."
            raise ControlError(msg, field="fixed_point", value=self.gain_bits)
        self.gain_k = [_q(k, fm["stiffness"]) for k in ex.stiffness_grid_nm_per_rad]
        self.gains = [[_q(v, b) for v, b in zip(row, self.gain_bits, strict=True)]
                      for row in ex.gains]  # fmt: skip
        lo, hi = ex.stiffness_model.breakpoints_rad[[0, -1]]
        c_lo = math.floor(lo / self.lsb_rad)
        c_hi = math.ceil(hi / self.lsb_rad)
        span = c_hi - c_lo
        step = max(1, span // STIFFNESS_TABLE_INTERVALS)
        n = -(-span // step)
        self.x0_counts, self.step_counts, self.intervals = c_lo, step, n
        if c_lo < -(2**31) or c_lo + n * step >= 2**31:
            msg = "The model's deflection range does not fit int32 encoder counts."
            raise ControlError(msg, field="fixed_point", value=[lo, hi])
        counts = c_lo + step * np.arange(n + 1)
        k_tab = np.array([ex.stiffness_model(c * self.lsb_rad) for c in counts])
        self.stiffness = [_q(k, fm["stiffness"]) for k in k_tab]
        # the table's largest deviation from the model between its points (none when
        # every count is a point)
        fine = np.linspace(counts[0], counts[-1], 8 * n + 1)
        exact = np.array([ex.stiffness_model(c * self.lsb_rad) for c in fine])
        approx = np.interp(fine, counts, k_tab)
        self.stiffness_error = (
            0.0 if step == 1 else float(np.max(np.abs(approx - exact) / np.abs(exact)))
        )
        kr = ex.deflection_quantum_rad * ex.sample_rate_hz if ex.deflection_quantum_rad else (
            self.lsb_rad * ex.sample_rate_hz)  # fmt: skip
        self.rate_per_count = kr  # rad/s of deflection rate per count per sample
        self.alpha = _q(ex.estimator_alpha, fm["alpha"])
        inf = 2**31 - 1
        self.peak = inf if ex.peak_current_a is None else _q(ex.peak_current_a, fm["current"])
        self.cont = (inf if ex.continuous_current_a is None
                     else _q(ex.continuous_current_a, fm["current"]))  # fmt: skip


def fixed_layout(ex: ExportedController) -> FixedLayout:
    """The integer tables and formats of ``ex``'s fixed-point step."""
    return FixedLayout(ex)


def _ints(values: list[int], per_line: int = 6) -> str:
    items = [f"{v}" for v in values]
    lines = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
    return ",\n".join("    " + ln for ln in lines)


_H = Template(
    r"""$comment
/*
 * Fixed-point variant of magsea_controller.h for boards without an FPU: the same
 * control law in int32_t values and int64_t products. Q formats (raw = value * 2^f):
 *
 *   torque, reference  Q11.20 (MAGSEA_FX_TORQUE_BITS)   +-2048 Nm
 *   torque rate        Q19.12 (MAGSEA_FX_RATE_BITS)     +-524288 Nm/s
 *   current            Q11.20 (MAGSEA_FX_CURRENT_BITS)  +-2048 A
 *   stiffness          Q15.16 (MAGSEA_FX_STIFFNESS_BITS)
 *   deflection         int32_t counts of MAGSEA_FX_DEFLECTION_LSB_RAD
 *   gains              column j in Q(31-f).f with f = magsea_fx_gain_bits[j]
 *
 * Every product is rounded to nearest; the command saturates at the current limit
 * (and the int32_t range). Approximations against the float step: the stiffness model
 * is a uniform table of $intervals intervals in deflection counts (largest relative
 * deviation from the model between its points: $stiff_err)$fraction_note.
 */
#ifndef MAGSEA_CONTROLLER_FIXED_H
#define MAGSEA_CONTROLLER_FIXED_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MAGSEA_FX_SAMPLE_RATE_HZ $rate
#define MAGSEA_FX_DELAY_SAMPLES $delay
#define MAGSEA_FX_GAIN_ROWS $rows
#define MAGSEA_FX_GAIN_COLUMNS $cols
#define MAGSEA_FX_TORQUE_BITS $torque_bits
#define MAGSEA_FX_RATE_BITS $rate_bits
#define MAGSEA_FX_CURRENT_BITS $current_bits
#define MAGSEA_FX_STIFFNESS_BITS $stiffness_bits
#define MAGSEA_FX_DEFLECTION_LSB_RAD $lsb  /* rad per count */
#define MAGSEA_FX_RATE_DIFFERENCE $difference

/* What the board measures at a sample (fixed point). */
typedef struct {
    int32_t reference_q20;        /* torque reference, Nm, Q11.20 */
    int32_t torque_q20;           /* measured torque, Nm, Q11.20 */
    int32_t deflection_counts;    /* measured deflection, counts of the LSB above */
    int32_t torque_rate_q12;      /* measured torque rate, Nm/s, Q19.12 (measured only) */
    int thermal_limited;          /* nonzero: the continuous current limit holds */
} magsea_fx_measurement;

typedef struct {
    int32_t history_q20[MAGSEA_FX_DELAY_SAMPLES + 1];
    int32_t rate_estimate_q12;
    int32_t previous_counts;
    int started;
    int32_t stiffness_estimate_q16;
    int32_t command_q20;
    int held;
    int clamped;
} magsea_fx_controller;

void magsea_fx_controller_reset(magsea_fx_controller *ctl, int32_t holding_current_q20);

/* One sample: returns the current to apply now, A in Q11.20. */
int32_t magsea_fx_controller_step(magsea_fx_controller *ctl, const magsea_fx_measurement *m);

/* Model stiffness at a deflection in counts, Nm/rad in Q15.16. */
int32_t magsea_fx_model_stiffness(int32_t deflection_counts);

#ifdef __cplusplus
}
#endif

#endif /* MAGSEA_CONTROLLER_FIXED_H */
"""
)

_C = Template(
    r"""$comment
#include "magsea_controller_fixed.h"

static const int32_t gain_k_q16[MAGSEA_FX_GAIN_ROWS] = {
$gain_k
};
/* Fraction bits of each gain column, and the right shift of its product to Q20. */
static const int gain_shift[MAGSEA_FX_GAIN_COLUMNS] = {$shifts};
static const int32_t gain_table[MAGSEA_FX_GAIN_ROWS][MAGSEA_FX_GAIN_COLUMNS] = {
$gain_table
};

/* Stiffness at counts X0 + i STEP, Nm/rad Q15.16 (held beyond the ends). */
#define STIFF_X0_COUNTS $x0
#define STIFF_STEP_COUNTS $step
#define STIFF_INTERVALS $intervals
static const int32_t stiffness_q16[STIFF_INTERVALS + 1] = {
$stiffness
};

#define ALPHA_Q30 $alpha
#define PEAK_Q20 $peak
#define CONTINUOUS_Q20 $cont
/* Deflection rate per count per sample (q f_s, rad/s) in Q(63-$rpc_bits).$rpc_bits */
#define RATE_PER_COUNT $rpc
#define RATE_PER_COUNT_BITS $rpc_bits

static int32_t sat32(int64_t v)
{
    if (v > INT32_MAX) {
        return INT32_MAX;
    }
    if (v < INT32_MIN) {
        return INT32_MIN;
    }
    return (int32_t)v;
}

/* (a b) >> s, rounded to nearest (s >= 1). */
static int64_t mul_shift(int64_t a, int64_t b, int s)
{
    return (a * b + ((int64_t)1 << (s - 1))) >> s;
}

int32_t magsea_fx_model_stiffness(int32_t deflection_counts)
{
    int64_t off = (int64_t)deflection_counts - STIFF_X0_COUNTS;
    int64_t idx;
    int64_t rem;
    if (off <= 0) {
        return stiffness_q16[0];
    }
    idx = off / STIFF_STEP_COUNTS;
    if (idx >= STIFF_INTERVALS) {
        return stiffness_q16[STIFF_INTERVALS];
    }
    rem = off - idx * STIFF_STEP_COUNTS;
    return (int32_t)(stiffness_q16[idx]
                     + ((int64_t)stiffness_q16[idx + 1] - stiffness_q16[idx]) * rem
                           / STIFF_STEP_COUNTS);
}

/* Gains at stiffness k (Q16), column j in its own format; returns 1 when held. */
static int gains_at(int32_t k, int32_t gains[MAGSEA_FX_GAIN_COLUMNS])
{
    const int m = MAGSEA_FX_GAIN_ROWS;
    int lo = 0;
    int hi = m - 1;
    int j;
    int64_t f;
    if (m == 1 || k <= gain_k_q16[0]) {
        for (j = 0; j < MAGSEA_FX_GAIN_COLUMNS; ++j) {
            gains[j] = gain_table[0][j];
        }
        return m > 1 && k < gain_k_q16[0];
    }
    if (k >= gain_k_q16[m - 1]) {
        for (j = 0; j < MAGSEA_FX_GAIN_COLUMNS; ++j) {
            gains[j] = gain_table[m - 1][j];
        }
        return k > gain_k_q16[m - 1];
    }
    while (hi - lo > 1) {
        int mid = (lo + hi) >> 1;
        if (gain_k_q16[mid] <= k) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    /* fraction of the interval, Q30 */
    f = ((int64_t)(k - gain_k_q16[lo]) << 30) / (gain_k_q16[hi] - gain_k_q16[lo]);
    for (j = 0; j < MAGSEA_FX_GAIN_COLUMNS; ++j) {
        const int64_t d = (int64_t)gain_table[hi][j] - gain_table[lo][j];
        gains[j] = (int32_t)(gain_table[lo][j] + mul_shift(d, f, 30));
    }
    return 0;
}

void magsea_fx_controller_reset(magsea_fx_controller *ctl, int32_t holding_current_q20)
{
    int j;
    for (j = 0; j <= MAGSEA_FX_DELAY_SAMPLES; ++j) {
        ctl->history_q20[j] = holding_current_q20;
    }
    ctl->rate_estimate_q12 = 0;
    ctl->previous_counts = 0;
    ctl->started = 0;
    ctl->stiffness_estimate_q16 = 0;
    ctl->command_q20 = holding_current_q20;
    ctl->held = 0;
    ctl->clamped = 0;
}

int32_t magsea_fx_controller_step(magsea_fx_controller *ctl, const magsea_fx_measurement *m)
{
    int32_t gains[MAGSEA_FX_GAIN_COLUMNS];
    const int32_t k = magsea_fx_model_stiffness(m->deflection_counts);
    int32_t rate;
    int32_t lim = PEAK_Q20;
    int64_t u;
    int j;
#if MAGSEA_FX_RATE_DIFFERENCE
    {
        int64_t raw = 0;
        if (ctl->started) {
            /* k (Q16) x rate per count (Q RATE_PER_COUNT_BITS): Nm/s per count, Q24;
             * times the counts moved: Nm/s, Q12 */
            const int64_t dc = (int64_t)m->deflection_counts - ctl->previous_counts;
            const int64_t k_rate = mul_shift(k, RATE_PER_COUNT, RATE_PER_COUNT_BITS - 8);
            raw = sat32(mul_shift(k_rate, dc, 12));
        }
        rate = sat32(mul_shift(ALPHA_Q30, ctl->rate_estimate_q12, 30)
                     + mul_shift(((int64_t)1 << 30) - ALPHA_Q30, raw, 30));
    }
#else
    rate = m->torque_rate_q12;
#endif
    ctl->previous_counts = m->deflection_counts;
    ctl->started = 1;
    for (j = MAGSEA_FX_DELAY_SAMPLES; j > 0; --j) {
        ctl->history_q20[j] = ctl->history_q20[j - 1];
    }
    ctl->held = gains_at(k, gains);
    u = mul_shift(gains[2], m->reference_q20, gain_shift[2])
        - mul_shift(gains[0], m->torque_q20, gain_shift[0])
        - mul_shift(gains[1], rate, gain_shift[1]);
    for (j = 1; j <= MAGSEA_FX_DELAY_SAMPLES; ++j) {
        u -= mul_shift(gains[2 + j], ctl->history_q20[j], gain_shift[2 + j]);
    }
    if (m->thermal_limited && CONTINUOUS_Q20 < lim) {
        lim = CONTINUOUS_Q20;
    }
    ctl->clamped = 0;
    if (u > lim) {
        u = lim;
        ctl->clamped = 1;
    } else if (u < -(int64_t)lim) {
        u = -(int64_t)lim;
        ctl->clamped = 1;
    }
    ctl->history_q20[0] = sat32(u);
    ctl->rate_estimate_q12 = rate;
    ctl->stiffness_estimate_q16 = k;
    ctl->command_q20 = ctl->history_q20[0];
    return ctl->history_q20[MAGSEA_FX_DELAY_SAMPLES];
}
"""
)


def fixed_point_sources(ex: ExportedController) -> dict[str, str]:
    """``magsea_controller_fixed.h`` and ``.c`` for ``ex`` (see the module docstring).

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> from magsea.core.controller_step import export_controller
    >>> from magsea.core.plant import ActuatorParams
    >>> from magsea.core.springs import okken2021_polynomial_spring
    >>> ex = export_controller(parse_controller("lqr:30", sample_rate_hz=5e3),
    ...                        ActuatorParams(), okken2021_polynomial_spring())
    >>> sorted(fixed_point_sources(ex))
    ['magsea_controller_fixed.c', 'magsea_controller_fixed.h']
    """
    from magsea.export.firmware import _f, _header_comment

    lay = FixedLayout(ex)
    fm = FIXED_FORMATS
    # the deflection rate per count, in as many fraction bits as fit 2^30
    rpc_bits = _column_bits(np.array([lay.rate_per_count]))
    rpc = _q(lay.rate_per_count, rpc_bits)
    if rpc_bits < 9:  # the step shifts k * rpc by rpc_bits - 8 to Q24
        msg = "The deflection rate per count is too large for the fixed-point estimator."
        raise ControlError(msg, field="fixed_point", value=lay.rate_per_count)
    note = (
        "; the fraction schedule is its table (the fit's values at the grid)"
        if ex.schedule == "fraction" else ""
    )  # fmt: skip
    comment_h = _header_comment(ex, "magsea_controller_fixed.h", "fixed-point controller step")
    comment_c = _header_comment(ex, "magsea_controller_fixed.c", "fixed-point controller step")
    header = _H.substitute(
        comment=comment_h,
        intervals=lay.intervals,
        stiff_err=f"{lay.stiffness_error:.2e}",
        fraction_note=note,
        rate=_f(ex.sample_rate_hz),
        delay=ex.delay_samples,
        rows=ex.gains.shape[0],
        cols=ex.gains.shape[1],
        torque_bits=fm["torque"],
        rate_bits=fm["rate"],
        current_bits=fm["current"],
        stiffness_bits=fm["stiffness"],
        lsb=f"{lay.lsb_rad!r}",
        difference=int(ex.torque_rate_estimator == "difference"),
    )
    source = _C.substitute(
        comment=comment_c,
        gain_k=_ints(lay.gain_k),
        shifts=", ".join(str(s) for s in lay.shifts),
        gain_table=",\n".join("    {" + ", ".join(str(v) for v in row) + "}" for row in lay.gains),
        x0=lay.x0_counts,
        step=lay.step_counts,
        intervals=lay.intervals,
        stiffness=_ints(lay.stiffness),
        alpha=lay.alpha,
        peak=lay.peak,
        cont=lay.cont,
        rpc=rpc,
        rpc_bits=rpc_bits,
    )
    return {"magsea_controller_fixed.h": header, "magsea_controller_fixed.c": source}
