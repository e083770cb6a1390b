// Design page: edit an element design, see its torque/stiffness curves, requirement
// margins, fit and force curve; save, duplicate and export designs.

import "./layout.js";
import { ApiError, api, clearErrors, debounce, download, showError } from "./api.js";
import { baseLayout, COLORS, draw, line, placeholder, points, toDeg } from "./plots.js";
import { markCadStale, setupCad } from "./cad.js";
import { designOptions, inlineCurve } from "./designs.js";
import { waitForJob } from "./jobs.js";
import { gradeOptions, meta } from "./meta.js";
import { describeField, display, el, emptyFields, fieldLabel, fmt, readFields, writeFields } from "./units.js";

// The presets the API lists, the default (physics) first; the thesis' own model is one
// of them, picked explicitly ("preset:okken2021-prototype"), never the silent default.
let PRESETS = [];
const presetName = (value) => (value.startsWith("preset:") ? value.slice(7) : PRESETS[0]?.name);
const form = document.getElementById("design-form");
const pick = document.getElementById("design-pick");
const nameInput = document.getElementById("design-name");
const curveSource = document.getElementById("curve-source");
const curveScale = document.getElementById("curve-scale");
const gradeSelect = document.getElementById("curve-grade");
const reqSetSelect = document.getElementById("requirement-set");
const curveStatus = document.getElementById("curve-status");
const results = document.getElementById("design-results");

const state = {
  designId: null, // id of the saved design shown, or null for an unsaved one
  preset: null, // the preset the design is based on, or null
  base: null, // the full design dict shown (ElementDesign.to_dict() from the API)
  datasets: [], // force-curve datasets from /api/magnets
  lastCurve: null,
  magpylibCurve: null, // a Magpylib curve for the current magnets, computed on request
  requestSeq: 0,
  dirty: false, // edits not saved yet
  compare: null, // {id, name, curve} of a design shown beside this one
  verify: null, // the last 3-D check of the design shown (cleared by an edit)
};

// ---- the design source sent to the API ------------------------------------------------

// {preset?, magnet_id?, design: {...}}: the DesignSource of the API.
// Fields the server derives from the others (sent back they would have to agree).
const DERIVED = ["beta_rad", "magnet_length_m", "magnet_count", "model_basis", "model_basis_text", "force_curve"];

function designSource() {
  // The design shown keeps the fields the form does not show (e.g. the face set-back of
  // a stored design), under the fields as edited.
  const kept = {};
  if (!state.preset && state.base) {
    for (const [k, v] of Object.entries(state.base)) if (!DERIVED.includes(k) && v !== null) kept[k] = v;
  }
  const design = { ...kept, ...readFields(form) };
  const scale = Number(curveScale.value);
  if (curveScale.value.trim() !== "") design.force_curve_scale = scale;
  const body = { design };
  if (state.preset) body.preset = state.preset;
  const choice = curveSource.value;
  if (choice.startsWith("dataset:")) body.magnet_id = Number(choice.slice(8));
  else if (choice === "magpylib" && state.magpylibCurve) design.force_curve = inlineCurve(state.magpylibCurve);
  else if (!state.preset && state.base) design.force_curve = inlineCurve(state.base.force_curve);
  return body;
}

function updateDerived() {
  const v = readFields(form);
  writeFields(form, { magnet_length_m: v.outer_radius_m - v.inner_radius_m });
}

function fillSourceOptions(current) {
  const previous = curveSource.value;
  curveSource.replaceChildren(
    el("option", {
      value: "base",
      text: `${state.preset ? "preset" : "this design"}: ${current.label || "force curve"}`,
    }),
  );
  for (const d of state.datasets)
    curveSource.append(el("option", { value: `dataset:${d.id}`, text: `dataset: ${d.name}` }));
  if (state.magpylibCurve)
    curveSource.append(
      el("option", {
        value: "magpylib",
        text: /magpylib/i.test(state.magpylibCurve.label)
          ? state.magpylibCurve.label
          : `Magpylib: ${state.magpylibCurve.label}`,
      }),
    );
  if ([...curveSource.options].some((o) => o.value === previous)) curveSource.value = previous;
}

curveSource.addEventListener("change", () => {
  const choice = curveSource.value;
  const d = choice.startsWith("dataset:") ? state.datasets.find((x) => `dataset:${x.id}` === choice) : null;
  const fc = d || (choice === "magpylib" ? state.magpylibCurve : state.base?.force_curve);
  if (fc) curveScale.value = fc.scale ?? 1;
  updateCurveNote();
  scheduleCurve();
});

// ---- loading designs ---------------------------------------------------------------

// Say in words what the model rests on: physics, the thesis' fit, or measured data.
function showBasis(design) {
  const note = document.getElementById("basis-note");
  note.textContent = design.model_basis_text || "";
  note.className = `hint${design.model_basis === "thesis-fit" ? " warn" : ""}`;
}

function showDesign(design, { id = null, name = null, preset = null, magnetId = null } = {}) {
  showBasis(design);
  state.base = design;
  state.designId = id;
  state.preset = preset;
  state.magpylibCurve = null;
  writeFields(form, design);
  if (name) nameInput.value = name;
  const fc = design.force_curve || {};
  fillSourceOptions(fc);
  curveSource.value =
    magnetId !== null && state.datasets.some((d) => d.id === magnetId) ? `dataset:${magnetId}` : "base";
  curveScale.value = fc.scale ?? 1;
  updateHelpers();
  updateExportButtons();
}

async function openDesign(value) {
  clearErrors(form);
  try {
    if (value === "preset" || value.startsWith("preset:")) {
      const preset = PRESETS.find((p) => p.name === presetName(value)) || PRESETS[0];
      const thesis = preset.design.model_basis === "thesis-fit";
      showDesign(preset.design, {
        name: `Okken (2021) prototype${thesis ? " (thesis fit)" : ""}`,
        preset: preset.name,
      });
      setAddress(preset === PRESETS[0] ? {} : { preset: preset.name });
    } else {
      const saved = await api.get(`/api/designs/${value}`);
      showDesign(saved.design, { id: saved.id, name: saved.name, magnetId: saved.magnet_dataset_id });
      if (saved.requirement_set_id !== null) reqSetSelect.value = String(saved.requirement_set_id);
      setAddress({ id: saved.id });
    }
    markClean(value);
    await refreshCurve();
  } catch (err) {
    showError(err, form);
  }
}

function presetOptions() {
  const note = (p, i) =>
    i === 0 ? " (default, physics)" : p.design.model_basis === "thesis-fit" ? " (thesis fit)" : "";
  return PRESETS.map((p, i) => [i === 0 ? "preset" : `preset:${p.name}`, `preset: ${p.name}${note(p, i)}`]);
}

async function loadDesignList(selected = null) {
  if (!PRESETS.length) PRESETS = await api.get("/api/element/presets");
  await designOptions(pick, { first: presetOptions(), selected: selected === null ? "preset" : String(selected) });
  await designOptions(comparePick, { first: presetOptions() });
}

// Unsaved edits are never lost silently: switching designs asks, leaving the page warns.
let shownPick = "preset";
pick.addEventListener("change", () => {
  if (state.dirty && !confirm("The design shown has unsaved changes. Open another design and drop them?")) {
    pick.value = shownPick;
    return;
  }
  openDesign(pick.value);
});

window.addEventListener("beforeunload", (event) => {
  if (!state.dirty) return;
  event.preventDefault();
  event.returnValue = "";
});

// The address names what is shown (?id=7, or ?sweep=3&row=12), so a reload or a shared
// link brings it back.
function setAddress(params) {
  const url = new URL(location.href);
  url.search = new URLSearchParams(params).toString();
  history.replaceState(null, "", url);
}

function markClean(pickValue) {
  state.dirty = false;
  shownPick = pickValue;
  document.getElementById("save-status").textContent = "";
  updateSheetButtons();
}

// ---- Eq 1 / Eq 2 helpers -------------------------------------------------------------

function helperValues() {
  const v = readFields(form);
  const beta = Math.PI / v.n_arms - v.free_travel_rad;
  const r2 = v.outer_radius_m;
  const b = r2 / 2;
  // Eq 2 with the magnet faces set back by s behind the contact faces: a <= R1 tan(beta/2) - s.
  const s = v.face_setback_m ?? state.base?.face_setback_m ?? 0;
  const a = (r2 - b) * Math.tan(beta / 2) - s;
  const r1 = (v.magnet_width_m + s) / Math.tan(beta / 2);
  return { beta, r1, b, a };
}

// The force curve in use is of one magnet size; say so when the magnets differ from it.
function currentCurve() {
  const choice = curveSource.value;
  if (choice.startsWith("dataset:")) return state.datasets.find((x) => `dataset:${x.id}` === choice) || null;
  if (choice === "magpylib") return state.magpylibCurve;
  return state.base?.force_curve || null;
}

function updateCurveNote() {
  const note = document.getElementById("curve-note");
  const fc = currentCurve();
  const size = fc && fc.magnet_size_m;
  const v = readFields(form);
  if (!size || v.magnet_type === "arc" || !(v.magnet_width_m > 0)) {
    note.hidden = true;
    return;
  }
  const mine = [v.magnet_width_m, v.outer_radius_m - v.inner_radius_m, v.magnet_height_m];
  const differs = mine.some((x, i) => Math.abs(x - size[i]) > 1e-6 * Math.max(Math.abs(size[i]), 1e-9));
  note.hidden = !differs;
  if (!differs) return;
  const L = display("length");
  const text = (dims) => dims.map((x) => fmt(x * L.factor)).join(" x ");
  note.textContent =
    `The force curve is of ${text(size)} ${L.unit} magnets (a x b x h); these magnets are ${text(mine)} ` +
    `${L.unit}. The model uses that curve unchanged (times the force scale): add the Magpylib curve for ` +
    "these magnets below and pick it, or pick a dataset measured for them.";
}

function updateHelpers() {
  updateDerived();
  updateCurveNote();
  const { beta, r1, b, a } = helperValues();
  const ok = Number.isFinite(beta) && beta > 0;
  document.getElementById("eq-beta").textContent = Number.isFinite(beta) ? fmt((beta * 180) / Math.PI) : "–";
  document.getElementById("eq-r1").textContent = ok ? fmt(r1 * display("length").factor) : "–";
  document.getElementById("eq-b").textContent = ok ? fmt(b * display("length").factor) : "–";
  document.getElementById("eq-a").textContent = ok ? fmt(a * display("length").factor) : "–";
  document.getElementById("eq-beta").style.color = ok ? "" : "var(--bad)";
}

document.getElementById("apply-eq").addEventListener("click", () => {
  const { beta, b, a } = helperValues();
  if (!(beta > 0)) return;
  const r2 = readFields(form).outer_radius_m;
  writeFields(form, { magnet_width_m: a, inner_radius_m: r2 - b });
  onEdit();
});

document.getElementById("apply-r1").addEventListener("click", () => {
  const { beta, r1 } = helperValues();
  if (!(beta > 0)) return;
  writeFields(form, { inner_radius_m: r1 });
  onEdit();
});

// ---- the curve ---------------------------------------------------------------------

// Empty number fields are named, not silently replaced by the preset's value.
function checkEmpty() {
  const empty = emptyFields(form);
  for (const control of empty) {
    showError(
      new ApiError({
        code: "empty",
        field: control.dataset.field,
        message: `${fieldLabel(control)} is empty: enter a value.`,
      }),
      form,
    );
  }
  return empty.length === 0;
}

// Plots that hold no result yet say why instead of "loading…".
function explainEmptyPlots(reason) {
  if (state.lastCurve) return;
  for (const id of ["torque-plot", "stiffness-plot", "force-plot"]) placeholder(id, `Not computed: ${reason}`);
}

async function refreshCurve() {
  const seq = ++state.requestSeq;
  clearErrors(form);
  if (!checkEmpty()) {
    curveStatus.textContent = "not computed: a field is empty";
    results.classList.toggle("stale", state.lastCurve !== null);
    explainEmptyPlots("a field is empty.");
    return;
  }
  curveStatus.textContent = "computing…";
  const body = designSource();
  if (reqSetSelect.value) body.requirement_set_id = Number(reqSetSelect.value);
  try {
    const curve = await api.post("/api/element/curve", body);
    if (seq !== state.requestSeq) return; // a newer edit is on its way
    state.lastCurve = curve;
    curveStatus.textContent = `${curve.deflection_rad.length} points`;
    results.classList.remove("stale");
    document.getElementById("export-all").disabled = false;
    renderCurve(curve);
    renderRequirements(curve.requirements);
    renderMetrics(curve.metrics);
    renderBom(curve);
    renderFit(curve.fit);
    renderForceCurve(curve);
    renderComparison();
    if (!document.getElementById("reqset-add-metric").options.length) fillReqSetEditor();
  } catch (err) {
    if (seq !== state.requestSeq) return;
    curveStatus.textContent = state.lastCurve
      ? "not computed: results below are of the last valid design"
      : "not computed: see the message at the field";
    results.classList.toggle("stale", state.lastCurve !== null);
    showError(err, form);
    explainEmptyPlots("this design is refused (see the message at the field).");
  }
}

const scheduleCurve = debounce(refreshCurve, 250);

function onEdit() {
  state.verify = null;
  markCadStale();
  document.getElementById("verify-status").textContent = "";
  updateHelpers();
  scheduleCurve();
}

form.addEventListener("input", (event) => {
  if (event.target === pick || event.target.id === "sheet-assumptions") return;
  state.dirty = true;
  document.getElementById("save-status").textContent = "unsaved changes";
  updateSheetButtons();
  if (event.target === nameInput) return;
  onEdit();
});

function polyval(coefficients, x) {
  let y = 0;
  for (const c of coefficients) y = y * x + c;
  return y;
}

function renderCurve(curve) {
  const x = toDeg(curve.deflection_rad);
  const tq = display("torque");
  const st = display("stiffness");
  const scale = (arr, f) => Array.from(arr, (v) => v * f);
  const traces = [line(x, scale(curve.torque_nm, tq.factor), "model", { color: COLORS[0] })];
  const stiff = [line(x, scale(curve.stiffness_nm_per_rad, st.factor), "model", { color: COLORS[0] })];
  const c = curve.fit && curve.fit.coefficients;
  if (c && c.length) {
    // The fit's polynomial (highest degree first) and its derivative, for comparison.
    const dc = c.slice(0, -1).map((v, i) => v * (c.length - 1 - i));
    const name = `degree-${c.length - 1} polynomial fit`;
    const fitStyle = { color: COLORS[1], dash: "dash" };
    traces.push(
      line(
        x,
        curve.deflection_rad.map((d) => polyval(c, d) * tq.factor),
        name,
        fitStyle,
      ),
    );
    stiff.push(
      line(
        x,
        curve.deflection_rad.map((d) => polyval(dc, d) * st.factor),
        `derivative of the ${name}`,
        fitStyle,
      ),
    );
  }
  const check = state.verify;
  if (check) {
    const dx = toDeg(check.deflection_rad);
    traces.push(
      points(dx, scale(check.torque_3d_nm, tq.factor), "3-D model, every magnet (Magpylib)", {
        color: COLORS[2],
        size: 10,
        symbol: "diamond",
      }),
      points(dx, scale(check.torque_slice_nm, tq.factor), "slice model at the same deflections", {
        color: COLORS[0],
        size: 9,
        symbol: "circle-open",
      }),
    );
    if (check.stiffness_3d_nm_per_rad) {
      stiff.push(
        points(dx, scale(check.stiffness_3d_nm_per_rad, st.factor), "3-D model, every magnet (Magpylib)", {
          color: COLORS[2],
          size: 10,
          symbol: "diamond",
        }),
        points(dx, scale(check.stiffness_slice_nm_per_rad, st.factor), "slice model at the same deflections", {
          color: COLORS[0],
          size: 9,
          symbol: "circle-open",
        }),
      );
    }
  }
  const other = state.compare;
  if (other) {
    const ox = toDeg(other.curve.deflection_rad);
    const style = { color: COLORS[3], dash: "dot" };
    traces.push(line(ox, scale(other.curve.torque_nm, tq.factor), `compared: ${other.name}`, style));
    stiff.push(line(ox, scale(other.curve.stiffness_nm_per_rad, st.factor), `compared: ${other.name}`, style));
  }
  draw("torque-plot", traces, baseLayout({ x: "deflection δ [deg]", y: `torque τ [${tq.unit}]` }));
  draw("stiffness-plot", stiff, baseLayout({ x: "deflection δ [deg]", y: `stiffness k [${st.unit}]` }));
}

function requirementRows(requirements) {
  if (!requirements) return [];
  if (Array.isArray(requirements)) return requirements;
  if (Array.isArray(requirements.results)) return requirements.results;
  if (Array.isArray(requirements.items)) return requirements.items;
  return Object.entries(requirements).map(([name, r]) => ({ name, ...r }));
}

function limitText(r) {
  const parts = [];
  const f = describeField(r.metric || r.name || r.field || "");
  const conv = (v) => fmt(v * f.factor);
  if (r.minimum !== undefined && r.minimum !== null) parts.push(`≥ ${conv(r.minimum)}`);
  if (r.maximum !== undefined && r.maximum !== null) parts.push(`≤ ${conv(r.maximum)}`);
  if (r.limit !== undefined && parts.length === 0) parts.push(fmt(r.limit));
  return parts.join(", ");
}

function marginText(r, f) {
  const abs = fmt((r.margin ?? NaN) * f.factor);
  if (r.margin_relative === null || r.margin_relative === undefined) return abs;
  const pct = r.margin_relative * 100;
  return `${abs} (${pct >= 0 ? "+" : ""}${pct.toFixed(0)} %)`;
}

function renderRequirements(requirements) {
  const tbody = document.querySelector("#requirements-table tbody");
  tbody.replaceChildren();
  for (const r of requirementRows(requirements)) {
    const name = r.metric || r.name || r.field;
    const f = describeField(name);
    const passed = Boolean(r.passed ?? r.pass ?? r.ok);
    tbody.append(
      el(
        "tr",
        { class: passed ? "pass" : "fail", dataset: { requirement: name } },
        el("td", { text: r.label ? `${r.label} [${f.unit || "-"}]` : f.label }),
        el("td", { class: "num", text: fmt((r.value ?? NaN) * f.factor) }),
        el("td", { class: "num", text: limitText(r) }),
        el("td", { class: "num", text: marginText(r, f) }),
        el("td", {}, el("span", { class: `badge ${passed ? "pass" : "fail"}`, text: passed ? "pass" : "fail" })),
      ),
    );
  }
}

// What to buy and print for the design shown, from its metrics and fields.
function renderBom(curve) {
  const list = document.getElementById("bom");
  const m = curve.metrics || {};
  const d = curve.design || {};
  const L = display("length");
  const items = [];
  if (typeof m.magnet_count === "number") {
    const size =
      d.magnet_type === "box"
        ? `${[d.magnet_width_m, d.magnet_length_m, d.magnet_height_m].map((x) => fmt(x * L.factor)).join(" x ")} ` +
          `${L.unit} (a x b x h) blocks`
        : "arc segments";
    const per = d.magnet_type === "box" ? `${2 * d.n_arms} per hub` : `${d.n_arms} per hub`;
    items.push(`${m.magnet_count} × ${d.magnet_grade || ""} ${size}, ${per}, ${fmt(m.magnet_mass_kg * 1e3)} g`);
  }
  if (typeof m.hub_mass_kg === "number") items.push(`2 printed hubs, ${fmt(m.hub_mass_kg * 1e3)} g together`);
  if (typeof d.hardware_mass_kg === "number") items.push(`hardware, ${fmt(d.hardware_mass_kg * 1e3)} g`);
  if (typeof m.element_mass_kg === "number") items.push(`element in all: ${fmt(m.element_mass_kg * 1e3)} g`);
  list.replaceChildren(...items.map((t) => el("li", { text: t })));
}

function renderMetrics(metrics) {
  const tbody = document.querySelector("#metrics-table tbody");
  tbody.replaceChildren();
  for (const [name, value] of Object.entries(metrics || {})) {
    if (typeof value !== "number") continue;
    const f = describeField(name);
    tbody.append(
      el(
        "tr",
        { dataset: { metric: name } },
        el("td", { text: f.label }),
        el("td", { class: "num", text: fmt(value * f.factor) }),
      ),
    );
  }
}

function renderFit(fit) {
  const errors = document.getElementById("fit-errors");
  const tbody = document.querySelector("#fit-table tbody");
  errors.replaceChildren();
  tbody.replaceChildren();
  if (!fit) return;
  for (const key of [
    "torque_rmse_nm",
    "torque_max_error_nm",
    "stiffness_rmse_nm_per_rad",
    "stiffness_max_error_nm_per_rad",
  ]) {
    if (fit[key] === undefined) continue;
    const f = describeField(key);
    errors.append(
      el(
        "div",
        { class: "readout" },
        el("div", { class: "label", text: f.label }),
        el("div", { class: "value", text: fmt(fit[key]) }),
      ),
    );
  }
  const coefficients = fit.coefficients || [];
  const degree = coefficients.length - 1;
  coefficients.forEach((c, i) => {
    if (c === 0) return; // an odd fit has exact zeros for the even powers
    tbody.append(
      el("tr", {}, el("td", { text: `δ^${degree - i}` }), el("td", { class: "num", text: c.toExponential(8) })),
    );
  });
}

// ---- the force curve: data points, spline, and on request Magpylib ------------------

function renderForceCurve(curve) {
  const fc = curve.design?.force_curve || state.base?.force_curve;
  if (!fc) {
    placeholder("force-plot", "The API returned no force curve for this design.");
    return;
  }
  const scale = fc.scale ?? 1;
  const L = display("length");
  const F = display("force");
  const traces = [];
  if (fc.gaps_m && fc.forces_n) {
    traces.push(
      points(
        fc.gaps_m.map((g) => g * L.factor),
        fc.forces_n.map((f) => f * scale * F.factor),
        `data × ${fmt(scale)} (${fc.label || fc.source})`,
        { color: COLORS[0] },
      ),
    );
  }
  const design = curve.design || {};
  // The largest gap the model needs: the far side at full deflection, 2 R2 sin(alpha).
  const needed = 2 * design.outer_radius_m * Math.sin(design.free_travel_rad);
  // The curve as the model evaluates it, sampled by the server (spline, linear extension, clamp).
  if (curve.force_spline && curve.force_spline.gap_m) {
    const s = curve.force_spline;
    traces.push(
      line(
        s.gap_m.map((g) => g * L.factor),
        s.force_n.map((f) => f * F.factor),
        "spline, linear beyond the data",
        { color: COLORS[0] },
      ),
    );
  }
  const shapes = Number.isFinite(needed)
    ? [
        {
          type: "line",
          xref: "x",
          yref: "paper",
          x0: needed * L.factor,
          x1: needed * L.factor,
          y0: 0,
          y1: 1,
          line: { color: "#8c959f", dash: "dot", width: 1 },
        },
      ]
    : [];
  const annotations = Number.isFinite(needed)
    ? [
        {
          x: needed * L.factor,
          y: 1,
          xref: "x",
          yref: "paper",
          text: "largest gap used",
          showarrow: false,
          xanchor: "right",
          font: { size: 11, color: "#5b6877" },
        },
      ]
    : [];
  if (state.magpylibCurve) {
    const m = state.magpylibCurve;
    traces.push(
      line(
        m.gaps_m.map((g) => g * L.factor),
        m.forces_n.map((f) => f * (m.scale ?? 1) * F.factor),
        /magpylib/i.test(m.label || "") ? m.label : `Magpylib (${m.label || "box pair"})`,
        { color: COLORS[2], dash: "dot" },
      ),
    );
  }
  draw(
    "force-plot",
    traces,
    baseLayout({
      x: `gap between magnet faces [${L.unit}]`,
      y: `repelling force F [${F.unit}]`,
      extra: { shapes, annotations },
    }),
  );
}

document.getElementById("magpylib").addEventListener("click", async () => {
  clearErrors(form);
  const v = readFields(form);
  // The facing surface of a box magnet is its radial length times its axial height.
  const body = {
    width_m: v.magnet_width_m,
    length_m: v.outer_radius_m - v.inner_radius_m,
    height_m: v.magnet_height_m,
    grade: gradeSelect.value,
  };
  const button = document.getElementById("magpylib");
  button.disabled = true;
  button.textContent = "computing Magpylib curve…";
  try {
    state.magpylibCurve = await api.post("/api/magnets/physics", body);
    fillSourceOptions(state.base?.force_curve || {});
    updateCurveNote();
    if (state.lastCurve) renderForceCurve(state.lastCurve);
  } catch (err) {
    showError(err, form);
  } finally {
    button.disabled = false;
    button.textContent = "Add Magpylib curve for these magnets";
  }
});

// ---- save, duplicate, export -----------------------------------------------------------

function updateExportButtons() {
  const saved = state.designId !== null;
  for (const id of ["export-csv", "export-json", "duplicate"]) {
    const button = document.getElementById(id);
    button.disabled = !saved;
    button.title = saved ? "" : "Save the design first";
  }
  updateSheetButtons();
}

// ---- datasheet and bill of materials ---------------------------------------------------

// Where the sheets of the design shown come from: the stored design, the preset as it is,
// or (edited and not saved) the design as on the page, sent to /api/designs/draft: that
// sheet says it is an edit and what it started from.
function sheetBase() {
  if (!state.dirty && state.designId !== null) return { path: `/api/designs/${state.designId}` };
  if (!state.dirty && state.preset) return { path: `/api/element/presets/${encodeURIComponent(state.preset)}` };
  const based =
    state.designId !== null ? `stored design #${state.designId}` : state.preset ? `preset ${state.preset}` : null;
  const body = { ...designSource(), name: nameInput.value.trim() || "edited design" };
  if (based) body.based_on = based;
  if (reqSetSelect.value) body.requirement_set_id = Number(reqSetSelect.value);
  return { path: "/api/designs/draft", body };
}

const SHEET_BUTTONS = ["datasheet", "datasheet-pdf", "bom-csv"];
const EDITED = "Edited, not saved: the sheets are of the design as shown, and say so.";
let sheetsEdited = false;
// Whether the server prints PDFs (headless Chromium), from /api/meta; null until known.
let pdfMissing = null;

function updateSheetButtons() {
  const edited = state.dirty || (state.designId === null && !state.preset);
  for (const id of SHEET_BUTTONS) document.getElementById(id).disabled = false;
  const pdf = document.getElementById("datasheet-pdf");
  if (pdfMissing) {
    pdf.disabled = true;
    pdf.title = pdfMissing;
  }
  const status = document.getElementById("sheet-status");
  // said when the page turns to an edit (a download's own message stays until then)
  if (edited && !sheetsEdited) status.textContent = EDITED;
  else if (!edited && status.textContent === EDITED) status.textContent = "";
  sheetsEdited = edited;
}

meta().then((info) => {
  const sheet = info && info.datasheet;
  if (sheet && !sheet.pdf) {
    pdfMissing = sheet.pdf_message || "No PDF: headless Chromium is not installed on the server.";
    document
      .getElementById("datasheet-pdf")
      .insertAdjacentElement(
        "afterend",
        el("span", { class: "muted", id: "pdf-note", text: "(no PDF on this server: no headless Chromium)" }),
      );
    updateSheetButtons();
  }
});

async function sheetDownload(button, path, fallback, what, body) {
  const status = document.getElementById("sheet-status");
  for (const id of SHEET_BUTTONS) document.getElementById(id).disabled = true;
  button.setAttribute("aria-busy", "true");
  status.textContent = `${what}: computing (the datasheet simulates a step and a sweep, a few seconds) ...`;
  try {
    await download(path, fallback, body);
    status.textContent = `${what} downloaded.`;
  } catch (err) {
    status.textContent = "";
    showError(err, form);
  } finally {
    button.removeAttribute("aria-busy");
    updateSheetButtons();
  }
}

for (const [id, file, what] of [
  ["datasheet", "datasheet.html", "Datasheet"],
  ["datasheet-pdf", "datasheet.pdf", "Datasheet (PDF)"],
  ["bom-csv", "bom.csv", "Bill of materials"],
]) {
  const button = document.getElementById(id);
  button.addEventListener("click", () => {
    const base = sheetBase();
    const assumptions = document.getElementById("sheet-assumptions").value;
    const query = file.startsWith("datasheet") ? `?assumptions=${assumptions}` : "";
    sheetDownload(button, `${base.path}/${file}${query}`, file, what, base.body);
  });
}

async function save({ copy = false } = {}) {
  clearErrors(form);
  const status = document.getElementById("save-status");
  let name = nameInput.value.trim();
  if (copy) name = `${name} (copy)`;
  const body = { name, ...designSource() };
  if (reqSetSelect.value) body.requirement_set_id = Number(reqSetSelect.value);
  try {
    const saved =
      state.designId !== null && !copy
        ? await api.put(`/api/designs/${state.designId}`, body)
        : await api.post("/api/designs", body);
    // From now on the stored design (with its inline curve) is the base.
    showDesign(saved.design, { id: saved.id, name: saved.name, magnetId: saved.magnet_dataset_id });
    markClean(String(saved.id));
    setAddress({ id: saved.id });
    status.textContent = `${copy ? "Duplicated" : "Saved"} as design #${saved.id} “${saved.name}”.`;
    await loadDesignList(saved.id);
    updateExportButtons();
  } catch (err) {
    showError(err, form);
  }
}

document.getElementById("save").addEventListener("click", () => save());
document.getElementById("duplicate").addEventListener("click", () => save({ copy: true }));
document
  .getElementById("export-csv")
  .addEventListener("click", () =>
    download(`/api/designs/${state.designId}/export.csv`, `design-${state.designId}.csv`).catch((e) =>
      showError(e, form),
    ),
  );
document
  .getElementById("export-json")
  .addEventListener("click", () =>
    download(`/api/designs/${state.designId}/export.json`, `design-${state.designId}.json`).catch((e) =>
      showError(e, form),
    ),
  );

// Everything shown, saved or not: the design's parameters, its metrics, the requirement
// verdicts and the curves, as one CSV of blocks (SI units in every name).
function csvCell(v) {
  if (v === null || v === undefined || (typeof v === "number" && !Number.isFinite(v))) return "";
  const text = typeof v === "object" ? JSON.stringify(v) : String(v);
  return /[",\n]/.test(text) ? `"${text.replace(/"/g, '""')}"` : text;
}

export function designCsv(curve, name) {
  const lines = [`design,${csvCell(name)}`, "", "parameter,value"];
  const design = curve.design || {};
  for (const [k, v] of Object.entries(design)) if (k !== "force_curve") lines.push(`${k},${csvCell(v)}`);
  const fc = design.force_curve || {};
  for (const k of ["label", "source", "scale", "remanence_t"])
    if (k in fc) lines.push(`force_curve_${k},${csvCell(fc[k])}`);
  lines.push("", "metric,value");
  for (const [k, v] of Object.entries(curve.metrics || {}))
    if (typeof v !== "object") lines.push(`${k},${csvCell(v)}`);
  lines.push("", "requirement,value,minimum,maximum,margin,passed");
  for (const r of requirementRows(curve.requirements)) {
    const cells = [r.metric || r.name, r.value, r.minimum, r.maximum, r.margin, r.passed ?? r.pass];
    lines.push(cells.map(csvCell).join(","));
  }
  lines.push("", "deflection_rad,torque_nm,stiffness_nm_per_rad");
  curve.deflection_rad.forEach((x, i) => {
    lines.push([x, curve.torque_nm[i], curve.stiffness_nm_per_rad[i]].map(csvCell).join(","));
  });
  if (fc.gaps_m && fc.forces_n) {
    lines.push("", "force_curve_gap_m,force_curve_force_n");
    fc.gaps_m.forEach((g, i) => lines.push(`${csvCell(g)},${csvCell(fc.forces_n[i] * (fc.scale ?? 1))}`));
  }
  return `${lines.join("\n")}\n`;
}

document.getElementById("export-all").addEventListener("click", () => {
  if (!state.lastCurve) return;
  const name = nameInput.value.trim() || "design";
  const blob = new Blob([designCsv(state.lastCurve, name)], { type: "text/csv" });
  const a = el("a", { href: URL.createObjectURL(blob), download: `${name.replace(/[^\w.-]+/g, "_")}.csv` });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
});

// ---- "verify in 3-D": the slice model against the 3-D model of every magnet (a job) ----------

document.getElementById("verify3d").addEventListener("click", async () => {
  const status = document.getElementById("verify-status");
  const button = document.getElementById("verify3d");
  button.disabled = true;
  status.textContent = "3-D check queued…";
  try {
    const accepted = await api.post("/api/element/verify", designSource());
    status.dataset.run = String(accepted.id);
    const final = await waitForJob(accepted.progress_url, {
      onProgress: (p) => {
        status.textContent = `3-D check: ${Math.round(p * 100)} %`;
      },
    });
    const run = await api.get(accepted.url);
    if (final.status !== "done" || !run.result)
      throw new Error(run.error?.message || `The check ended ${final.status}.`);
    state.verify = run.result;
    const worst = Math.max(...run.result.ratio_3d_to_slice.map((r) => Math.abs(r - 1)));
    status.textContent = `3-D check: within ${fmt(worst * 100, 3)} % of the slice model (diamonds) `;
    if (state.lastCurve) renderCurve(state.lastCurve);
  } catch (err) {
    status.textContent = `3-D check not done: ${err.message}`;
  } finally {
    button.disabled = false;
  }
});

// ---- compare designs side by side ----------------------------------------------------------

const comparePick = document.getElementById("compare-pick");

function renderComparison() {
  const table = document.getElementById("compare-table");
  const other = state.compare;
  const mine = state.lastCurve;
  if (!other || !mine) {
    table.replaceChildren();
    return;
  }
  const head = el(
    "tr",
    {},
    el("th", { scope: "col", text: "metric" }),
    el("th", { scope: "col", class: "num", text: nameInput.value.trim() || "this design" }),
    el("th", { scope: "col", class: "num", text: other.name }),
    el("th", { scope: "col", class: "num", text: "difference (compared − this)" }),
  );
  const body = el("tbody");
  for (const [k, v] of Object.entries(mine.metrics || {})) {
    const w = other.curve.metrics?.[k];
    if (typeof v !== "number" || typeof w !== "number") continue;
    const f = describeField(k);
    const diff = (w - v) * f.factor;
    const rel = v !== 0 ? ` (${w >= v ? "+" : ""}${(((w - v) / Math.abs(v)) * 100).toFixed(1)} %)` : "";
    body.append(
      el(
        "tr",
        { dataset: { metric: k } },
        el("td", { text: f.label }),
        el("td", { class: "num", text: fmt(v * f.factor) }),
        el("td", { class: "num", text: fmt(w * f.factor) }),
        el("td", { class: "num", text: `${fmt(diff)}${rel}` }),
      ),
    );
  }
  table.replaceChildren(el("thead", {}, head), body);
}

document.getElementById("compare").addEventListener("click", async () => {
  const status = document.getElementById("compare-status");
  const value = comparePick.value;
  status.textContent = "computing…";
  try {
    const points = state.lastCurve ? state.lastCurve.deflection_rad.length : 401;
    const curve =
      value === "preset" || value.startsWith("preset:")
        ? await api.post("/api/element/curve", { preset: presetName(value), points })
        : await api.get(`/api/designs/${value}/curve?points=${points}`);
    const name = comparePick.options[comparePick.selectedIndex].text;
    state.compare = { id: value, name, curve };
    status.textContent = `Compared with ${name}: dotted curves above, metrics below.`;
    document.getElementById("compare-clear").disabled = false;
    if (state.lastCurve) renderCurve(state.lastCurve);
    renderComparison();
  } catch (err) {
    status.textContent = `Cannot compare: ${err.message}`;
  }
});

document.getElementById("compare-clear").addEventListener("click", () => {
  state.compare = null;
  document.getElementById("compare-clear").disabled = true;
  document.getElementById("compare-status").textContent = "Comparison cleared.";
  if (state.lastCurve) renderCurve(state.lastCurve);
  renderComparison();
});

// ---- requirement sets --------------------------------------------------------------------

async function loadRequirementSets(selected = null) {
  // The empty value is the API's default set (Okken (2021), Table 2.2), stored built in too.
  const previous = selected ?? reqSetSelect.value;
  reqSetSelect.replaceChildren();
  try {
    state.requirementSets = await api.get("/api/requirement-sets");
    const sets = state.requirementSets;
    if (!sets.some((x) => x.builtin)) reqSetSelect.append(el("option", { value: "", text: "Okken (2021) Table 2.2" }));
    for (const x of sets)
      reqSetSelect.append(el("option", { value: String(x.id), text: x.builtin ? `${x.name} (built in)` : x.name }));
    if ([...reqSetSelect.options].some((o) => o.value === String(previous))) reqSetSelect.value = String(previous);
  } catch (err) {
    showError(err);
  }
  fillReqSetEditor();
}
reqSetSelect.addEventListener("change", () => {
  fillReqSetEditor();
  refreshCurve();
});

// ---- editing requirement sets: limits in the metric's display unit ----------------------

const reqForm = document.getElementById("reqset-form");
const reqTable = document.querySelector("#reqset-table tbody");
const reqStatus = document.getElementById("reqset-status");

function selectedSet() {
  const sets = state.requirementSets || [];
  return sets.find((x) => String(x.id) === reqSetSelect.value) || sets.find((x) => x.builtin) || null;
}

function limitInput(r, side) {
  const f = describeField(r.metric);
  const v = r[side];
  return el("input", {
    type: "number",
    step: "any",
    value: v === null || v === undefined ? "" : String(Number((v * f.factor).toPrecision(8))),
    "aria-label": `${side} of ${r.label || f.label} [${f.unit || "-"}]`,
    dataset: { side },
  });
}

function reqRow(r) {
  const f = describeField(r.metric);
  const remove = el("button", { type: "button", text: "Remove", "aria-label": `Remove ${r.label || f.label}` });
  const tr = el(
    "tr",
    { dataset: { metric: r.metric, label: r.label || "" } },
    el("td", { text: `${r.label || f.label} [${f.unit || "-"}]` }),
    el("td", { class: "num" }, limitInput(r, "minimum")),
    el("td", { class: "num" }, limitInput(r, "maximum")),
    el("td", {}, remove),
  );
  remove.addEventListener("click", () => tr.remove());
  return tr;
}

function fillReqSetEditor() {
  const set = selectedSet();
  if (!set) return;
  document.getElementById("reqset-name").value = set.name;
  reqTable.replaceChildren(...set.requirements.map(reqRow));
  const builtin = Boolean(set.builtin);
  document.getElementById("reqset-save").disabled = builtin;
  document.getElementById("reqset-delete").disabled = builtin;
  document.getElementById("reqset-note").textContent = builtin
    ? "The built-in set (Okken (2021) Table 2.2) stays as published: copy it to change its limits."
    : "Limits are in each requirement's unit; leave a side empty for no bound.";
  const metrics = Object.keys(state.lastCurve?.metrics || {}).filter(
    (k) => typeof state.lastCurve.metrics[k] === "number",
  );
  document
    .getElementById("reqset-add-metric")
    .replaceChildren(...metrics.map((m) => el("option", { value: m, text: describeField(m).label })));
  reqStatus.textContent = "";
}

function editedSet() {
  const requirements = [];
  for (const tr of reqTable.querySelectorAll("tr")) {
    const f = describeField(tr.dataset.metric);
    const side = (name) => {
      const input = tr.querySelector(`input[data-side="${name}"]`);
      return input.value.trim() === "" ? null : Number(input.value) / f.factor;
    };
    const r = { metric: tr.dataset.metric, minimum: side("minimum"), maximum: side("maximum") };
    if (tr.dataset.label) r.label = tr.dataset.label;
    requirements.push(r);
  }
  return { name: document.getElementById("reqset-name").value.trim(), requirements };
}

async function storeSet(create) {
  clearErrors(reqForm);
  const body = editedSet();
  const set = selectedSet();
  if (create && set && body.name === set.name) body.name = `${set.name} (copy)`;
  try {
    const stored = create
      ? await api.post("/api/requirement-sets", body)
      : await api.put(`/api/requirement-sets/${set.id}`, body);
    await loadRequirementSets(stored.id);
    reqStatus.textContent = `${create ? "Stored" : "Saved"} set #${stored.id} “${stored.name}”.`;
    await refreshCurve();
  } catch (err) {
    showError(err, reqForm);
    if (!reqForm.querySelector("[aria-invalid=true]")) reqStatus.textContent = err.message;
  }
}

document.getElementById("reqset-copy").addEventListener("click", () => storeSet(true));
document.getElementById("reqset-save").addEventListener("click", () => storeSet(false));
document.getElementById("reqset-add").addEventListener("click", () => {
  const metric = document.getElementById("reqset-add-metric").value;
  if (metric) reqTable.append(reqRow({ metric, minimum: null, maximum: null }));
});
document.getElementById("reqset-delete").addEventListener("click", async () => {
  const set = selectedSet();
  if (!set || set.builtin || !confirm(`Delete the requirement set “${set.name}”?`)) return;
  try {
    await api.del(`/api/requirement-sets/${set.id}`);
    await loadRequirementSets("");
    await refreshCurve();
  } catch (err) {
    reqStatus.textContent = err.message;
  }
});

// ---- start -----------------------------------------------------------------------------

async function loadDatasets() {
  try {
    const list = await api.get("/api/magnets");
    state.datasets = Array.isArray(list) ? list : list.items || [];
  } catch (err) {
    showError(err);
  }
}

async function start() {
  setupCad(designSource);
  placeholder("torque-plot", "loading…");
  placeholder("stiffness-plot", "loading…");
  placeholder("force-plot", "loading…");
  await Promise.all([
    loadDatasets(),
    loadRequirementSets(),
    gradeOptions(form.querySelector("[name=magnet_grade]")),
    gradeOptions(gradeSelect),
  ]);
  const params = new URLSearchParams(location.search);
  const wantedPreset = params.get("preset") ? `preset:${params.get("preset")}` : null;
  await loadDesignList(params.get("id") || wantedPreset);
  if (params.get("optimisation") && params.get("design")) {
    try {
      await openOptimisationDesign(Number(params.get("optimisation")), params.get("design"));
      return;
    } catch (err) {
      showError(err, form);
    }
  }
  if (params.get("sweep") && params.get("row")) {
    try {
      await openSweepRow(Number(params.get("sweep")), Number(params.get("row")));
      return;
    } catch (err) {
      showError(err, form);
    }
  }
  const preset = wantedPreset && [...pick.options].some((o) => o.value === wantedPreset) ? wantedPreset : "preset";
  await openDesign(params.get("id") || preset);
}

// A design of an optimisation's Pareto front (index), or the closest design when none
// passes ("closest"): the server stored it whole, with the force curve the optimiser
// evaluated it with (Magpylib for its magnets, or the scaled base curve).
async function openOptimisationDesign(id, index) {
  const record = await api.get(`/api/optimisations/${id}`);
  const result = record.result;
  const closest = index === "closest";
  const entry = result && (closest ? result.closest : result.front[Number(index)]);
  const what = closest ? "closest design" : `front design #${index}`;
  if (!entry || !entry.design) throw new Error(`Optimisation #${id} has no ${what}.`);
  showDesign(entry.design, { name: `optimisation #${id}, ${closest ? "closest design" : `design #${index}`}` });
  await refreshCurve();
}

// A design of a sweep: the sweep's base design with the row's geometry. With the
// sweep's "scaled" force model the base force curve is scaled by the facing-area
// ratio (b h)/(b0 h0) and by (Br/Br0)^2, as the sweep evaluated it.
async function openSweepRow(sweepId, index) {
  const sweep = await api.get(`/api/sweeps/${sweepId}?offset=${index}&limit=1`);
  const row = sweep.rows[0];
  if (!row) throw new Error(`Sweep #${sweepId} has no design #${index}.`);
  const base = sweep.spec.base;
  const design = { ...base };
  for (const k of [
    "magnet_type",
    "n_arms",
    "free_travel_rad",
    "inner_radius_m",
    "outer_radius_m",
    "magnet_width_m",
    "magnet_height_m",
  ])
    design[k] = row[k];
  const fc = { ...base.force_curve };
  const model = sweep.spec.sweep.force_model || "scaled";
  if (model === "scaled") {
    // The sweep's similarity law (core.sweep): F(x) = (b h)/(b0 h0) (J/J0)^2 F0(x / s_a),
    // s_a = a/a0 the width along the magnetisation; as an inline curve, the base curve's
    // gaps times s_a and its forces times the area and remanence ratios.
    const [a0, b0, h0] = fc.magnet_size_m || [base.magnet_width_m, base.magnet_length_m, base.magnet_height_m];
    const br0 = fc.remanence_t || 1.45;
    const r1 = row.inner_radius_m;
    const setback = row.face_setback_m ?? base.face_setback_m ?? 0;
    const arcWidth = 0.5 * (r1 + row.outer_radius_m) * (row.beta_rad - 2 * Math.asin(Math.min(setback / r1, 1)));
    const sA = (row.magnet_type === "box" ? row.magnet_width_m : arcWidth) / a0;
    const area = (row.magnet_length_m * row.magnet_height_m) / (b0 * h0);
    fc.gaps_m = fc.gaps_m.map((g) => g * sA);
    fc.scale = (fc.scale ?? 1) * area * (row.remanence_t / br0) ** 2;
    fc.magnet_size_m = [a0 * sA, row.magnet_length_m, row.magnet_height_m];
    fc.label = `${fc.label || "base curve"}, scaled to ${fmt(row.magnet_width_m * 1e3)} x ${fmt(
      row.magnet_length_m * 1e3,
    )} x ${fmt(row.magnet_height_m * 1e3)} mm as the sweep did`;
  }
  design.force_curve = fc;
  showDesign(design, { name: `sweep #${sweepId}, design #${index}` });
  if (model !== "scaled") {
    document.getElementById("page-info").textContent =
      "This sweep used a Magpylib curve per magnet size; the Design page shows the base force curve. " +
      "Add the Magpylib curve below and pick it as the force curve to match.";
  }
  await refreshCurve();
}

// A change of display units redraws what is shown (the form re-shows itself).
document.addEventListener("magsea:units", () => {
  updateHelpers();
  if (!state.lastCurve) return;
  const curve = state.lastCurve;
  renderCurve(curve);
  renderRequirements(curve.requirements);
  renderMetrics(curve.metrics);
  renderForceCurve(curve);
  renderComparison();
});

start();
