// Sweeps page: choose axes and ranges, start a sweep, follow its progress over the
// websocket, plot any two result columns coloured by a third, open a design.

import "./layout.js";
import { api, clearErrors, showError } from "./api.js";
import { baseLayout, draw, onClick, placeholder } from "./plots.js";
import { describeField, el, fmt, toSI } from "./units.js";
import { ReconnectingSocket } from "./ws.js";

const form = document.getElementById("sweep-form");
const progress = document.getElementById("progress");
const progressText = document.getElementById("progress-text");
const wsStatus = document.getElementById("ws-status");
const startButton = document.getElementById("start");
const cancelButton = document.getElementById("cancel");
const baseSelect = document.getElementById("base-design");
const selects = { x: document.getElementById("metric-x"), y: document.getElementById("metric-y"), c: document.getElementById("metric-c") };
const viewSelect = document.getElementById("view");

const GRADES = ["N35", "N42", "N45", "N48", "N52"];
const state = { sweepId: null, socket: null, rows: [], columns: [], plotted: [] };

// ---- the form -----------------------------------------------------------------------

for (const g of GRADES) {
  document.getElementById("grades").append(el("label", {}, el("input", { type: "checkbox", name: "grade", value: g, checked: g === "N52" }), ` ${g}`));
}

function rangeAxis(name) {
  const part = (p) => form.querySelector(`[data-range="${name}"][data-part="${p}"]`);
  const unit = part("start").dataset.unit || "";
  const start = toSI(Number(part("start").value), unit);
  const stop = toSI(Number(part("stop").value), unit);
  const num = Math.max(1, Math.round(Number(part("num").value)));
  if (num === 1 || start === stop) return [start];
  return Array.from({ length: num }, (_, i) => start + ((stop - start) * i) / (num - 1));
}

function listAxis(name) {
  const text = form.querySelector(`[name="${name}"]`).value;
  return text.split(/[,\s]+/).filter(Boolean).map(Number);
}

function checked(name) {
  return Array.from(form.querySelectorAll(`input[name="${name}"]:checked`), (i) => i.value);
}

function buildSpec() {
  const axes = {
    n_arms: listAxis("n_arms"),
    free_travel_rad: rangeAxis("free_travel_rad"),
    outer_radius_m: rangeAxis("outer_radius_m"),
    magnet_height_m: rangeAxis("magnet_height_m"),
    grade: checked("grade"),
    magnet_type: checked("magnet_type"),
  };
  const spec = { axes };
  if (baseSelect.value === "preset") spec.preset = "okken2021-prototype";
  else spec.design_id = Number(baseSelect.value);
  return spec;
}

function updateCount() {
  const axes = buildSpec().axes;
  const n = Object.values(axes).reduce((acc, values) => acc * Math.max(values.length, 1), 1);
  document.getElementById("design-count").textContent = `${n} designs`;
}
form.addEventListener("input", updateCount);

async function loadBaseDesigns() {
  baseSelect.replaceChildren(el("option", { value: "preset", text: "preset: Okken (2021) prototype" }));
  try {
    const list = await api.get("/api/designs");
    for (const d of Array.isArray(list) ? list : list.items || []) baseSelect.append(el("option", { value: String(d.id), text: `#${d.id} ${d.name}` }));
  } catch (err) {
    showError(err);
  }
}

// ---- running ---------------------------------------------------------------------------

function setProgress(fraction, status) {
  const pct = Math.round(fraction * 100);
  progress.value = pct;
  progressText.textContent = `${status}: ${pct} %`;
}

function follow(id) {
  if (state.socket) state.socket.close();
  state.sweepId = id;
  cancelButton.disabled = false;
  startButton.disabled = true;
  state.socket = new ReconnectingSocket(`/api/sweeps/${id}/progress`, {
    onMessage: (msg) => {
      if (!msg || typeof msg !== "object") return;
      setProgress(msg.progress ?? 0, msg.status);
      if (["done", "failed", "cancelled", "interrupted"].includes(msg.status)) finished(id, msg);
    },
    onStatus: (s, detail) => {
      wsStatus.textContent = s === "connected" ? "live" : s === "reconnecting" ? `reconnecting… ${detail}` : "";
    },
  });
}

async function finished(id, msg) {
  state.socket?.close();
  state.socket = null;
  startButton.disabled = false;
  cancelButton.disabled = true;
  if (msg.status === "failed" && msg.error) showError({ message: msg.error.message || "The sweep failed.", field: msg.error.field }, form);
  await loadSweepList();
  if (msg.status === "done") await showResults(id);
}

form.addEventListener("submit", async (event) => {
  event.preventDefault();
  clearErrors(form);
  setProgress(0, "starting");
  try {
    const created = await api.post("/api/sweeps", buildSpec());
    follow(created.id);
  } catch (err) {
    progressText.textContent = "not started";
    showError(err, form);
  }
});

cancelButton.addEventListener("click", async () => {
  if (state.sweepId === null) return;
  try {
    await api.del(`/api/sweeps/${state.sweepId}`);
  } catch (err) {
    showError(err, form);
  }
});

// ---- results ---------------------------------------------------------------------------

async function loadSweepList() {
  const tbody = document.querySelector("#sweep-list tbody");
  try {
    const list = await api.get("/api/sweeps");
    tbody.replaceChildren();
    for (const s of Array.isArray(list) ? list : list.items || []) {
      const row = el("tr", { class: "selectable", dataset: { id: s.id } },
        el("td", { text: `#${s.id}` }), el("td", { text: s.status }),
        el("td", { class: "num", text: `${s.n_feasible ?? "?"}/${s.n_designs ?? "?"} feasible` }));
      row.addEventListener("click", () => (s.status === "done" ? showResults(s.id) : follow(s.id)));
      tbody.append(row);
    }
  } catch (err) {
    showError(err);
  }
}

function isNumericColumn(rows, key) {
  return rows.some((r) => typeof r[key] === "number");
}

function fillMetricSelects(columns) {
  const defaults = { x: "min_stiffness_nm_per_rad", y: "torque_range_nm", c: "magnet_mass_kg" };
  for (const [axis, select] of Object.entries(selects)) {
    const previous = select.value;
    select.replaceChildren(...columns.map((c) => el("option", { value: c, text: describeField(c).label })));
    select.value = columns.includes(previous) ? previous : columns.includes(defaults[axis]) ? defaults[axis] : columns[0];
  }
}

async function showResults(id) {
  try {
    const sweep = await api.get(`/api/sweeps/${id}`);
    state.sweepId = id;
    state.rows = sweep.rows || [];
    setProgress(sweep.progress ?? 1, sweep.status);
    const columns = Object.keys(state.rows[0] || {}).filter((k) => isNumericColumn(state.rows, k));
    state.columns = columns;
    fillMetricSelects(columns);
    const feasible = state.rows.filter(feasibleRow).length;
    document.getElementById("result-summary").textContent = `sweep #${id}: ${state.rows.length} designs, ${feasible} feasible`;
    renderResults();
  } catch (err) {
    showError(err);
  }
}

function feasibleRow(r) {
  return Boolean(r.feasible ?? r.passed ?? r.pass);
}

function renderResults() {
  const rows = state.rows;
  if (!rows.length) {
    placeholder("sweep-plot", "No results yet: start a sweep or pick an earlier one.");
    return;
  }
  const [kx, ky, kc] = [selects.x.value, selects.y.value, selects.c.value];
  const [fx, fy, fc] = [describeField(kx), describeField(ky), describeField(kc)];
  const layout = baseLayout({ x: fx.label, y: fy.label });
  if (viewSelect.value === "heatmap") {
    const xs = [...new Set(rows.map((r) => r[kx] * fx.factor))].sort((a, b) => a - b);
    const ys = [...new Set(rows.map((r) => r[ky] * fy.factor))].sort((a, b) => a - b);
    const z = ys.map(() => xs.map(() => null));
    for (const r of rows) {
      const i = ys.indexOf(r[ky] * fy.factor);
      const j = xs.indexOf(r[kx] * fx.factor);
      const v = r[kc] * fc.factor;
      if (z[i][j] === null || v > z[i][j]) z[i][j] = v; // best value where several designs share a cell
    }
    state.plotted = [];
    draw("sweep-plot", [{ type: "heatmap", x: xs, y: ys, z, colorscale: "Viridis", colorbar: { title: { text: fc.label } }, name: fc.label }], layout);
    return;
  }
  const groups = [[true, "feasible", "circle"], [false, "infeasible", "x"]];
  const traces = [];
  state.plotted = [];
  for (const [ok, name, symbol] of groups) {
    const subset = rows.filter((r) => feasibleRow(r) === ok);
    state.plotted.push(subset);
    traces.push({
      type: "scatter",
      mode: "markers",
      name: `${name} (${subset.length})`,
      x: subset.map((r) => r[kx] * fx.factor),
      y: subset.map((r) => r[ky] * fy.factor),
      text: subset.map((r) => `N=${r.n_arms ?? "?"}, ${fmt(r[kc] * fc.factor)} ${fc.unit}`),
      marker: {
        symbol, size: ok ? 9 : 8,
        color: subset.map((r) => r[kc] * fc.factor),
        colorscale: "Viridis", cmin: Math.min(...rows.map((r) => r[kc] * fc.factor)), cmax: Math.max(...rows.map((r) => r[kc] * fc.factor)),
        showscale: ok, colorbar: { title: { text: fc.label } },
        line: { width: ok ? 0.5 : 1.5, color: ok ? "#1d2733" : undefined },
      },
    });
  }
  draw("sweep-plot", traces, layout).then(() => bindClicks());
}

let clicksBound = false;
function bindClicks() {
  if (clicksBound) return;
  clicksBound = true;
  onClick("sweep-plot", (event) => {
    const p = event.points && event.points[0];
    if (!p || !state.plotted[p.curveNumber]) return;
    const row = state.plotted[p.curveNumber][p.pointIndex];
    if (row) openDesign(row);
  });
}

function openDesign(row) {
  const params = new URLSearchParams();
  if (row.design) params.set("design", JSON.stringify(row.design));
  params.set("sweep", String(state.sweepId));
  params.set("row", String(row.position ?? state.rows.indexOf(row)));
  params.set("name", `sweep #${state.sweepId} design ${row.position ?? state.rows.indexOf(row)}`);
  location.href = `/design.html?${params}`;
}

for (const s of [...Object.values(selects), viewSelect]) s.addEventListener("change", renderResults);

// ---- start ---------------------------------------------------------------------------------

placeholder("sweep-plot", "No results yet: start a sweep or pick an earlier one.");
updateCount();
loadBaseDesigns();
loadSweepList();
