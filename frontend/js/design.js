// Design page: edit an element design, see its torque/stiffness curves, requirement
// margins, fit and force curve; save, duplicate and export designs.

import "./layout.js";
import { api, clearErrors, debounce, download, showError } from "./api.js";
import { baseLayout, COLORS, draw, line, placeholder, points, toDeg } from "./plots.js";
import { describeField, el, fmt, readFields, writeFields } from "./units.js";

const PRESET = "okken2021-prototype";
const form = document.getElementById("design-form");
const pick = document.getElementById("design-pick");
const nameInput = document.getElementById("design-name");
const curveSource = document.getElementById("curve-source");
const curveScale = document.getElementById("curve-scale");
const remanence = document.getElementById("curve-remanence");
const reqSetSelect = document.getElementById("requirement-set");
const curveStatus = document.getElementById("curve-status");

const state = {
  designId: null, // id of the saved design shown, or null for an unsaved one
  base: null, // the last full design dict (from a preset or a saved design)
  datasets: [], // force-curve datasets from /api/magnets
  grades: {}, // grade -> remanence_t
  lastCurve: null,
  magpylibCurve: null,
  requestSeq: 0,
};

// ---- the force-curve reference -----------------------------------------------------

function forceCurveFromForm() {
  const value = curveSource.value;
  const scale = Number(curveScale.value || 1);
  if (value.startsWith("dataset:")) {
    return { dataset_id: Number(value.slice(8)), scale };
  }
  if (value.startsWith("grade:")) {
    return { grade: value.slice(6), remanence_t: Number(remanence.value), scale };
  }
  // "current": the curve the loaded design came with, rescaled.
  return { ...(state.base?.force_curve || {}), scale };
}

function designFromForm() {
  const values = readFields(form);
  return { ...(state.base || {}), ...values, force_curve: forceCurveFromForm() };
}

function fillSourceOptions(current) {
  curveSource.replaceChildren();
  if (current) {
    curveSource.append(el("option", { value: "current", text: `this design: ${current.label || current.source || "force curve"}` }));
  }
  for (const d of state.datasets) {
    curveSource.append(el("option", { value: `dataset:${d.id}`, text: `dataset: ${d.name || d.label}` }));
  }
  for (const [grade, br] of Object.entries(state.grades)) {
    curveSource.append(el("option", { value: `grade:${grade}`, text: `Magpylib, grade ${grade} (Br ${br} T)` }));
  }
}

curveSource.addEventListener("change", () => {
  const value = curveSource.value;
  remanence.disabled = !value.startsWith("grade:");
  if (value.startsWith("grade:")) remanence.value = state.grades[value.slice(6)];
  scheduleCurve();
});

// ---- loading designs ---------------------------------------------------------------

function showDesign(design, { id = null, name = null } = {}) {
  state.base = design;
  state.designId = id;
  state.magpylibCurve = null;
  writeFields(form, design);
  if (name) nameInput.value = name;
  const fc = design.force_curve || {};
  fillSourceOptions(fc);
  curveSource.value = "current";
  curveScale.value = fc.scale ?? 1;
  remanence.disabled = true;
  updateHelpers();
  updateExportButtons();
}

async function loadPreset() {
  const preset = await api.get(`/api/presets/${PRESET}`).catch(() => null);
  if (preset && preset.design) return preset.design;
  const curve = await api.post("/api/element/curve", { preset: PRESET });
  return curve.design;
}

async function openDesign(value) {
  clearErrors(form);
  try {
    if (value === "preset") {
      const design = await loadPreset();
      showDesign(design, { name: "Okken (2021) prototype" });
    } else {
      const saved = await api.get(`/api/designs/${value}`);
      showDesign(saved.design, { id: saved.id, name: saved.name });
    }
    await refreshCurve();
  } catch (err) {
    showError(err, form);
  }
}

async function loadDesignList(selected = null) {
  pick.replaceChildren(el("option", { value: "preset", text: "preset: Okken (2021) prototype" }));
  try {
    const list = await api.get("/api/designs");
    const items = Array.isArray(list) ? list : list.items || [];
    for (const d of items) pick.append(el("option", { value: String(d.id), text: `#${d.id} ${d.name}` }));
  } catch (err) {
    showError(err);
  }
  pick.value = selected === null ? "preset" : String(selected);
}

pick.addEventListener("change", () => openDesign(pick.value));

// ---- Eq 1 / Eq 2 helpers -------------------------------------------------------------

function helperValues() {
  const v = readFields(form);
  const beta = Math.PI / v.n_arms - v.free_travel_rad;
  const r2 = v.outer_radius_m;
  const b = r2 / 2;
  const a = (r2 - b) * Math.tan(beta / 2);
  const r1 = v.magnet_width_m / Math.tan(beta / 2);
  return { beta, r1, b, a };
}

function updateHelpers() {
  const { beta, r1, b, a } = helperValues();
  const ok = Number.isFinite(beta) && beta > 0;
  document.getElementById("eq-beta").textContent = Number.isFinite(beta) ? fmt((beta * 180) / Math.PI) : "–";
  document.getElementById("eq-r1").textContent = ok ? fmt(r1 * 1e3) : "–";
  document.getElementById("eq-b").textContent = ok ? fmt(b * 1e3) : "–";
  document.getElementById("eq-a").textContent = ok ? fmt(a * 1e3) : "–";
  document.getElementById("eq-beta").style.color = ok ? "" : "var(--bad)";
}

document.getElementById("apply-eq").addEventListener("click", () => {
  const { beta, b, a } = helperValues();
  if (!(beta > 0)) return;
  const r2 = readFields(form).outer_radius_m;
  writeFields(form, { magnet_length_m: b, magnet_width_m: a, inner_radius_m: r2 - b });
  onEdit();
});

document.getElementById("apply-r1").addEventListener("click", () => {
  const { beta, r1 } = helperValues();
  if (!(beta > 0)) return;
  writeFields(form, { inner_radius_m: r1 });
  onEdit();
});

// ---- the curve ---------------------------------------------------------------------

async function refreshCurve() {
  const seq = ++state.requestSeq;
  clearErrors(form);
  curveStatus.textContent = "computing…";
  const body = { design: designFromForm() };
  if (reqSetSelect.value) body.requirement_set_id = Number(reqSetSelect.value);
  try {
    const curve = await api.post("/api/element/curve", body);
    if (seq !== state.requestSeq) return; // a newer edit is on its way
    state.lastCurve = curve;
    curveStatus.textContent = `${curve.deflection_rad.length} points`;
    renderCurve(curve);
    renderRequirements(curve.requirements);
    renderMetrics(curve.metrics);
    renderFit(curve.fit);
    renderForceCurve(curve);
  } catch (err) {
    if (seq !== state.requestSeq) return;
    curveStatus.textContent = "not computed";
    showError(err, form);
  }
}

const scheduleCurve = debounce(refreshCurve, 250);

function onEdit() {
  updateHelpers();
  scheduleCurve();
}

form.addEventListener("input", (event) => {
  if (event.target === pick || event.target === nameInput) return;
  onEdit();
});

function renderCurve(curve) {
  const x = toDeg(curve.deflection_rad);
  const traces = [line(x, curve.torque_nm, "model", { color: COLORS[0] })];
  const stiff = [line(x, curve.stiffness_nm_per_rad, "model", { color: COLORS[0] })];
  if (curve.fit && curve.fit.torque_nm) {
    traces.push(line(x, curve.fit.torque_nm, "polynomial fit", { color: COLORS[1], dash: "dash" }));
  }
  if (curve.fit && curve.fit.stiffness_nm_per_rad) {
    stiff.push(line(x, curve.fit.stiffness_nm_per_rad, "polynomial fit", { color: COLORS[1], dash: "dash" }));
  }
  draw("torque-plot", traces, baseLayout({ x: "deflection δ [deg]", y: "torque τ [Nm]" }));
  draw("stiffness-plot", stiff, baseLayout({ x: "deflection δ [deg]", y: "stiffness k [Nm/rad]" }));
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
  const f = describeField(r.name || r.field || "");
  const conv = (v) => fmt(v * f.factor);
  if (r.minimum !== undefined && r.minimum !== null) parts.push(`≥ ${conv(r.minimum)}`);
  if (r.maximum !== undefined && r.maximum !== null) parts.push(`≤ ${conv(r.maximum)}`);
  if (r.limit !== undefined && parts.length === 0) parts.push(fmt(r.limit));
  return parts.join(", ");
}

function renderRequirements(requirements) {
  const tbody = document.querySelector("#requirements-table tbody");
  tbody.replaceChildren();
  for (const r of requirementRows(requirements)) {
    const name = r.name || r.field || r.metric;
    const f = describeField(name);
    const passed = Boolean(r.passed ?? r.pass ?? r.ok);
    tbody.append(
      el("tr", { class: passed ? "pass" : "fail", dataset: { requirement: name } },
        el("td", { text: r.label || f.label }),
        el("td", { class: "num", text: fmt((r.value ?? NaN) * f.factor) }),
        el("td", { class: "num", text: limitText(r) }),
        el("td", { class: "num", text: fmt((r.margin ?? NaN) * f.factor) }),
        el("td", {}, el("span", { class: `badge ${passed ? "pass" : "fail"}`, text: passed ? "pass" : "fail" })),
      ),
    );
  }
}

function renderMetrics(metrics) {
  const tbody = document.querySelector("#metrics-table tbody");
  tbody.replaceChildren();
  for (const [name, value] of Object.entries(metrics || {})) {
    if (typeof value !== "number") continue;
    const f = describeField(name);
    tbody.append(el("tr", { dataset: { metric: name } }, el("td", { text: f.label }), el("td", { class: "num", text: fmt(value * f.factor) })));
  }
}

function renderFit(fit) {
  const errors = document.getElementById("fit-errors");
  const tbody = document.querySelector("#fit-table tbody");
  errors.replaceChildren();
  tbody.replaceChildren();
  if (!fit) return;
  for (const key of ["torque_rmse_nm", "torque_max_error_nm", "stiffness_rmse_nm_per_rad", "stiffness_max_error_nm_per_rad"]) {
    if (fit[key] === undefined) continue;
    const f = describeField(key);
    errors.append(el("div", { class: "readout" }, el("div", { class: "label", text: f.label }), el("div", { class: "value", text: fmt(fit[key]) })));
  }
  const coefficients = fit.coefficients || [];
  const degree = coefficients.length - 1;
  coefficients.forEach((c, i) => {
    if (c === 0) return; // an odd fit has exact zeros for the even powers
    tbody.append(el("tr", {}, el("td", { text: `δ^${degree - i}` }), el("td", { class: "num", text: c.toExponential(8) })));
  });
}

// ---- the force curve: data points, spline, and on request Magpylib ------------------

function renderForceCurve(curve) {
  const fc = curve.force_curve || curve.design?.force_curve || state.base?.force_curve;
  if (!fc) {
    placeholder("force-plot", "The API returned no force curve for this design.");
    return;
  }
  const scale = fc.scale ?? 1;
  const traces = [];
  if (fc.gaps_m && fc.forces_n) {
    traces.push(points(fc.gaps_m.map((g) => g * 1e3), fc.forces_n.map((f) => f * scale), `data × ${fmt(scale)} (${fc.label || fc.source})`, { color: COLORS[0] }));
  }
  const spline = curve.force_spline || fc.spline;
  if (spline && spline.gap_m) {
    traces.push(line(spline.gap_m.map((g) => g * 1e3), spline.force_n, "spline (used by the model)", { color: COLORS[0] }));
  }
  if (state.magpylibCurve) {
    const m = state.magpylibCurve;
    traces.push(line(m.gaps_m.map((g) => g * 1e3), m.forces_n.map((f) => f * (m.scale ?? 1)), `Magpylib (${m.label || "box pair"})`, { color: COLORS[2], dash: "dot" }));
  }
  draw("force-plot", traces, baseLayout({ x: "gap between magnet faces [mm]", y: "repelling force F [N]" }));
}

document.getElementById("magpylib").addEventListener("click", async () => {
  clearErrors(form);
  const v = readFields(form);
  const grade = curveSource.value.startsWith("grade:") ? curveSource.value.slice(6) : "N52";
  const body = {
    width_m: v.magnet_width_m,
    length_m: v.magnet_length_m,
    height_m: v.magnet_height_m,
    grade,
  };
  const button = document.getElementById("magpylib");
  button.disabled = true;
  button.textContent = "computing Magpylib curve…";
  try {
    state.magpylibCurve = await api.post("/api/magnets/physics", body);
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
  for (const id of ["export-csv", "export-json", "duplicate"]) document.getElementById(id).disabled = !saved;
}

async function save({ copy = false } = {}) {
  clearErrors(form);
  const status = document.getElementById("save-status");
  let name = nameInput.value.trim();
  if (copy) name = `${name} (copy)`;
  const body = { name, design: designFromForm() };
  try {
    const saved = state.designId !== null && !copy
      ? await api.put(`/api/designs/${state.designId}`, body)
      : await api.post("/api/designs", body);
    state.designId = saved.id;
    nameInput.value = saved.name;
    status.textContent = `${copy ? "Duplicated" : "Saved"} as design #${saved.id} “${saved.name}”.`;
    await loadDesignList(saved.id);
    updateExportButtons();
  } catch (err) {
    showError(err, form);
  }
}

document.getElementById("save").addEventListener("click", () => save());
document.getElementById("duplicate").addEventListener("click", () => save({ copy: true }));
document.getElementById("export-csv").addEventListener("click", () =>
  download(`/api/designs/${state.designId}/export.csv`, `design-${state.designId}.csv`).catch((e) => showError(e, form)));
document.getElementById("export-json").addEventListener("click", () =>
  download(`/api/designs/${state.designId}/export.json`, `design-${state.designId}.json`).catch((e) => showError(e, form)));

// ---- requirement sets --------------------------------------------------------------------

async function loadRequirementSets() {
  reqSetSelect.replaceChildren(el("option", { value: "", text: "default (Okken 2021, Table 2.2)" }));
  try {
    const sets = await api.get("/api/requirement-sets");
    const items = Array.isArray(sets) ? sets : sets.items || [];
    for (const s of items) if (s.id !== undefined) reqSetSelect.append(el("option", { value: String(s.id), text: s.name }));
  } catch (err) {
    showError(err);
  }
}
reqSetSelect.addEventListener("change", () => refreshCurve());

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
  placeholder("torque-plot", "loading…");
  placeholder("stiffness-plot", "loading…");
  placeholder("force-plot", "loading…");
  await Promise.all([loadDatasets(), loadRequirementSets()]);
  const params = new URLSearchParams(location.search);
  await loadDesignList(params.get("id"));
  if (params.get("design")) {
    // Opened from the Sweeps page with a full design in the URL.
    try {
      showDesign(JSON.parse(params.get("design")), { name: params.get("name") || "design from sweep" });
      await refreshCurve();
      return;
    } catch (err) {
      showError(err, form);
    }
  }
  await openDesign(params.get("id") || "preset");
}

start();
