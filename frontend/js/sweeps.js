// Sweeps page: choose axes and ranges, start a sweep, follow its progress over the
// websocket, plot any two result columns coloured by a third, open a design.

import "./layout.js";
import { ApiError, api, clearErrors, debounce, showError } from "./api.js";
import { baseLayout, draw, onClick, placeholder } from "./plots.js";
import { designOptions, inlineCurve } from "./designs.js";
import { describeField, el, fmt, toSI, unitOf } from "./units.js";
import { watchJob } from "./jobs.js";
import { meta } from "./meta.js";

const form = document.getElementById("sweep-form");
const progress = document.getElementById("progress");
const progressText = document.getElementById("progress-text");
const wsStatus = document.getElementById("ws-status");
const startButton = document.getElementById("start");
const cancelButton = document.getElementById("cancel");
const baseSelect = document.getElementById("base-design");
const selects = {
  x: document.getElementById("metric-x"),
  y: document.getElementById("metric-y"),
  c: document.getElementById("metric-c"),
};
const viewSelect = document.getElementById("view");
const paretoSelects = { a: document.getElementById("pareto-a"), b: document.getElementById("pareto-b") };
const paretoDirs = { a: document.getElementById("pareto-a-dir"), b: document.getElementById("pareto-b-dir") };
const rangeFilters = [1, 2].map((i) => ({
  column: document.getElementById(`range-${i}-column`),
  from: document.getElementById(`range-${i}-from`),
  to: document.getElementById(`range-${i}-to`),
}));

const GRADES = ["N35", "N42", "N45", "N48", "N52"];
const state = {
  sweepId: null,
  job: null,
  cancelling: false,
  rows: [],
  shown: [],
  columns: [],
  plotted: [],
  baseDesign: null,
  spec: null,
  limit: null, // the server's MAGSEA_MAX_SWEEP_DESIGNS, from /api/meta
  blockStart: 0, // first row of the block of rows held (sweeps of more than BLOCK_ROWS)
  sort: { key: null, dir: 1 },
};

// ---- the form -----------------------------------------------------------------------

for (const g of GRADES) {
  document
    .getElementById("grades")
    .append(
      el("label", {}, el("input", { type: "checkbox", name: "grade", value: g, checked: g === "N52" }), ` ${g}`),
    );
}

function rangeAxis(name) {
  const part = (p) => form.querySelector(`[data-range="${name}"][data-part="${p}"]`);
  const unit = unitOf(part("start"));
  const start = toSI(Number(part("start").value), unit);
  const stop = toSI(Number(part("stop").value), unit);
  const num = Math.max(1, Math.round(Number(part("num").value)));
  if (num === 1 || start === stop) return [start];
  return Array.from({ length: num }, (_, i) => start + ((stop - start) * i) / (num - 1));
}

function listAxis(name) {
  const text = form.querySelector(`[name="${name}"]`).value;
  return text
    .split(/[,\s]+/)
    .filter(Boolean)
    .map(Number);
}

function checked(name) {
  return Array.from(form.querySelectorAll(`input[name="${name}"]:checked`), (i) => i.value);
}

const BASE_DEFAULTS = { grade: ["N52"], magnet_type: ["box"] };

// Only axes with more than one value, or one value unlike the base's, are swept.
function gridAxes() {
  const axes = {
    n_arms: listAxis("n_arms").map(Math.round),
    free_travel_rad: rangeAxis("free_travel_rad"),
    outer_radius_m: rangeAxis("outer_radius_m"),
    magnet_height_m: rangeAxis("magnet_height_m"),
    grade: checked("grade"),
    magnet_type: checked("magnet_type"),
  };
  const base = state.baseDesign || {};
  const grid = {};
  for (const [name, values] of Object.entries(axes)) {
    if (values.length === 0) continue;
    const baseValue = name in BASE_DEFAULTS ? BASE_DEFAULTS[name][0] : base[name];
    const same =
      values.length === 1 &&
      (typeof baseValue === "number"
        ? Math.abs(values[0] - baseValue) <= 1e-12 * Math.abs(baseValue)
        : values[0] === baseValue);
    if (!same) grid[name] = values;
  }
  return grid;
}

// Arms are whole numbers: say so next to the field instead of sending a null.
function checkArms() {
  const text = form.querySelector('[name="n_arms"]').value;
  const bad = text.split(/[,\s]+/).filter((t) => t && !/^\d+$/.test(t));
  if (bad.length) {
    throw new ApiError({
      code: "input",
      field: "grid.n_arms",
      message: `Input n_arms must be whole numbers separated by commas; instead received '${bad[0]}'.`,
    });
  }
}

async function buildSpec() {
  checkArms();
  const spec = {
    grid: gridAxes(),
    sizing: form.querySelector("#sizing").value,
    force_model: form.querySelector("#force-model").value,
  };
  const name = form.querySelector("#sweep-name").value.trim();
  if (name) spec.name = name;
  if (baseSelect.value === "preset" || baseSelect.value === "") {
    spec.preset = "okken2021-prototype";
  } else {
    // A stored design: send its fields and its force curve inline.
    const saved = await api.get(`/api/designs/${baseSelect.value}`);
    const { force_curve: fc, ...fields } = saved.design;
    spec.design = { ...fields, force_curve: inlineCurve(fc) };
  }
  return spec;
}

function updateCount() {
  const grid = gridAxes();
  const n = Object.values(grid).reduce((acc, values) => acc * Math.max(values.length, 1), 1);
  const names =
    Object.keys(grid)
      .map((k) => describeField(k).label)
      .join(", ") || "nothing swept";
  const count = document.getElementById("design-count");
  const over = state.limit !== null && n > state.limit;
  const limit = state.limit === null ? "" : `; this server runs at most ${state.limit} per sweep`;
  count.textContent = `${n} designs (${names})${limit}${over ? ": reduce the steps before starting" : ""}`;
  count.classList.toggle("bad", over);
  if (state.job === null) {
    startButton.disabled = over;
    startButton.title = over ? `At most ${state.limit} designs per sweep (MAGSEA_MAX_SWEEP_DESIGNS)` : "";
  }
}
form.addEventListener("input", updateCount);

async function showLimit() {
  const m = await meta();
  state.limit = m && m.limits ? m.limits.max_sweep_designs : null;
  updateCount();
}

async function loadBaseDesigns() {
  try {
    const presets = await api.get("/api/element/presets");
    state.baseDesign = presets[0] ? presets[0].design : null;
    updateCount();
  } catch (err) {
    showError(err);
  }
  await designOptions(baseSelect);
}

// ---- running ---------------------------------------------------------------------------

function setProgress(fraction, status) {
  const pct = Math.round(fraction * 100);
  progress.value = pct;
  progressText.textContent = `${status}: ${pct} %`;
}

function follow(id) {
  state.job?.close();
  state.sweepId = id;
  setAddress(id);
  cancelButton.disabled = false;
  cancelButton.textContent = "Cancel";
  startButton.disabled = true;
  const job = watchJob(`/api/sweeps/${id}/progress`, {
    onProgress: (fraction, status) => {
      setProgress(fraction, state.cancelling && status === "running" ? "cancelling" : status);
      markListRow(id, status);
    },
    onStatus: (s, detail) => {
      wsStatus.textContent = s === "connected" ? "live" : s === "reconnecting" ? `reconnecting… ${detail}` : "";
    },
  });
  state.job = job;
  job.done.then((msg) => {
    if (state.job === job && !msg.closed) finished(id, msg);
  });
}

async function finished(id, msg) {
  state.job = null;
  state.cancelling = false;
  startButton.disabled = false;
  cancelButton.disabled = true;
  cancelButton.textContent = "Cancel";
  updateCount();
  if (msg.status === "failed" && msg.error)
    showError({ message: msg.error.message || "The sweep failed.", field: msg.error.field }, form);
  await loadSweepList();
  if (msg.status === "done") await showResults(id);
}

form.addEventListener("submit", async (event) => {
  event.preventDefault();
  clearErrors(form);
  setProgress(0, "starting");
  try {
    const created = await api.post("/api/sweeps", await buildSpec());
    follow(created.id);
    await loadSweepList(); // the new sweep is listed while it runs
  } catch (err) {
    progressText.textContent = "not started";
    showError(err, form);
  }
});

cancelButton.addEventListener("click", async () => {
  if (state.sweepId === null) return;
  state.cancelling = true;
  cancelButton.disabled = true;
  cancelButton.textContent = "Cancelling…";
  progressText.textContent = `cancelling: ${progress.value} %`;
  try {
    await api.del(`/api/sweeps/${state.sweepId}`);
  } catch (err) {
    state.cancelling = false;
    cancelButton.disabled = false;
    cancelButton.textContent = "Cancel";
    showError(err, form);
  }
});

// ---- earlier sweeps --------------------------------------------------------------------

function markListRow(id, status) {
  const cell = document.querySelector(`#sweep-list tr[data-id="${id}"] td[data-status]`);
  if (cell) cell.textContent = status;
}

async function loadSweepList() {
  const tbody = document.querySelector("#sweep-list tbody");
  try {
    const list = await api.get("/api/sweeps");
    tbody.replaceChildren();
    for (const s of Array.isArray(list) ? list : list.items || []) {
      const open = () => (s.status === "done" ? showResults(s.id) : follow(s.id));
      const row = el(
        "tr",
        { class: "selectable", dataset: { id: s.id }, tabindex: "0" },
        el("td", { text: `#${s.id}${s.name ? ` ${s.name}` : ""}` }),
        el("td", { text: s.status, dataset: { status: "" } }),
        el("td", { class: "num", text: `${s.n_feasible ?? "?"}/${s.n_designs ?? "?"} feasible` }),
      );
      row.addEventListener("click", open);
      row.addEventListener("keydown", (e) => {
        if (e.key === "Enter" || e.key === " ") {
          e.preventDefault();
          open();
        }
      });
      tbody.append(row);
    }
    if (!tbody.children.length) {
      tbody.append(el("tr", {}, el("td", { colspan: 3, class: "muted", text: "No sweeps yet: start one above." })));
    }
  } catch (err) {
    showError(err);
  }
}

// ---- results: filters, Pareto front, table, plot -----------------------------------------

function isNumericColumn(rows, key) {
  return rows.some((r) => typeof r[key] === "number");
}

function fillColumnSelect(select, columns, fallback, { blank = null } = {}) {
  const previous = select.value;
  const options = columns.map((c) => el("option", { value: c, text: describeField(c).label }));
  if (blank !== null) options.unshift(el("option", { value: "", text: blank }));
  select.replaceChildren(...options);
  const values = [...select.options].map((o) => o.value);
  select.value =
    values.includes(previous) && previous !== "" ? previous : values.includes(fallback) ? fallback : values[0];
}

function fillColumnSelects(columns) {
  fillColumnSelect(selects.x, columns, "min_stiffness_nm_per_rad");
  fillColumnSelect(selects.y, columns, "torque_range_nm");
  fillColumnSelect(selects.c, columns, "element_mass_kg");
  fillColumnSelect(paretoSelects.a, columns, "", { blank: "(no Pareto front)" });
  fillColumnSelect(paretoSelects.b, columns, "", { blank: "(no Pareto front)" });
  for (const f of rangeFilters) fillColumnSelect(f.column, columns, "", { blank: "(no range)" });
}

// Rows the page holds at a time (the address's ?block=, at least 100; default 20,000): a
// larger sweep (its rows in a Parquet file on the server) is shown a block at a time,
// paged with the block buttons.
export const BLOCK_ROWS = blockRows(new URLSearchParams(location.search).get("block"));
const PAGE = 1000;

function blockRows(text) {
  const n = Math.round(Number(text));
  return text !== null && Number.isFinite(n) && n >= 100 ? n : 20000;
}

async function fetchRows(id, start) {
  const rows = [];
  let sweep;
  for (let offset = start; offset < start + BLOCK_ROWS; offset += PAGE) {
    const limit = Math.min(PAGE, start + BLOCK_ROWS - offset);
    sweep = await api.get(`/api/sweeps/${id}?offset=${offset}&limit=${limit}`);
    rows.push(...sweep.rows);
    if (sweep.rows.length < limit || start + rows.length >= sweep.n_rows) break;
  }
  return { sweep, rows };
}

const blockButtons = {
  previous: document.getElementById("block-previous"),
  next: document.getElementById("block-next"),
};

function describeBlock(sweep, start, count) {
  const total = sweep.n_rows;
  const block = document.getElementById("block-text");
  const paged = total > BLOCK_ROWS;
  document.getElementById("block-pager").hidden = !paged;
  block.textContent = paged
    ? `designs ${start + 1}–${start + count} of ${total}: the plot, filters and table show this block`
    : "";
  blockButtons.previous.disabled = start === 0;
  blockButtons.next.disabled = start + count >= total;
}

function engineText(summary) {
  if (!summary || !summary.engine) return "";
  const e = summary.engine;
  const where = e.engine === "dask" ? `Dask (${e.cluster}${e.workers ? `, ${e.workers} workers` : ""})` : "local";
  return `; ran on ${where}${summary.storage === "parquet" ? ", rows in a Parquet file" : ""}`;
}

async function showResults(id, start = 0) {
  try {
    const { sweep, rows } = await fetchRows(id, start);
    state.sweepId = id;
    state.blockStart = start;
    setAddress(id);
    state.rows = rows;
    state.spec = sweep.spec;
    setProgress(sweep.progress ?? 1, sweep.status);
    const columns = Object.keys(rows[0] || {}).filter((k) => k !== "index" && isNumericColumn(rows, k));
    state.columns = columns;
    fillColumnSelects(columns);
    // counts of the whole sweep: the server's summary when it has one, else the rows here
    const summary = sweep.summary;
    const total = sweep.n_rows;
    const passed = summary ? summary.n_passed : rows.filter((r) => r.all_passed).length;
    const infeasible = rows.filter((r) => !r.feasible);
    const nInfeasible = total - sweep.n_feasible;
    document.getElementById("result-summary").textContent =
      `sweep #${id}: ${total} designs, ${passed} meet every requirement, ${nInfeasible} infeasible` +
      engineText(summary);
    const flagged = summary ? summary.n_flagged : rows.filter((r) => r.force_model_note).length;
    document.getElementById("force-model-note").textContent = flagged
      ? `${flagged} of ${total} designs have magnets not shaped like the base magnet: the scaled ` +
        "force model's stiffness can be off by tens of percent for them. " +
        "Run the sweep again with the force model physics for numbers to build from."
      : "";
    describeBlock(sweep, start, rows.length);
    renderInfeasible(infeasible);
    renderResults();
  } catch (err) {
    showError(err);
  }
}

blockButtons.previous.addEventListener("click", () =>
  showResults(state.sweepId, Math.max(0, state.blockStart - BLOCK_ROWS)),
);
blockButtons.next.addEventListener("click", () => showResults(state.sweepId, state.blockStart + BLOCK_ROWS));

function renderInfeasible(rows) {
  const tbody = document.querySelector("#infeasible-table tbody");
  tbody.replaceChildren();
  for (const r of rows.slice(0, 50)) {
    const alpha = fmt((r.free_travel_rad * 180) / Math.PI);
    const where = `N=${r.n_arms}, α=${alpha}°, R2=${fmt(r.outer_radius_m * 1e3)} mm`;
    tbody.append(
      el("tr", {}, el("td", { text: `#${r.index}` }), el("td", { text: where }), el("td", { text: r.reason })),
    );
  }
  document.getElementById("infeasible-card").hidden = rows.length === 0;
}

// Range filters: a column and a from/to in the column's display unit.
function rangeOf(filter) {
  const key = filter.column.value;
  if (!key) return null;
  const f = describeField(key);
  const lo = filter.from.value.trim() === "" ? -Infinity : Number(filter.from.value) / f.factor;
  const hi = filter.to.value.trim() === "" ? Infinity : Number(filter.to.value) / f.factor;
  return { key, lo, hi };
}

function filteredRows() {
  const passingOnly = document.getElementById("filter-passing").checked;
  const ranges = rangeFilters.map(rangeOf).filter(Boolean);
  return state.rows.filter((r) => {
    if (passingOnly && !(r.feasible && r.all_passed)) return false;
    for (const { key, lo, hi } of ranges) {
      const v = r[key];
      if (typeof v !== "number" || v < lo || v > hi) return false;
    }
    return true;
  });
}

// The designs no other design beats in both objectives (each maximised or minimised).
export function paretoFront(rows, a, b, maxA, maxB) {
  const sa = maxA ? 1 : -1;
  const sb = maxB ? 1 : -1;
  const usable = rows.filter((r) => Number.isFinite(r[a]) && Number.isFinite(r[b]));
  usable.sort((p, q) => sa * q[a] - sa * p[a] || sb * q[b] - sb * p[b]);
  const front = [];
  let best = -Infinity;
  for (const r of usable) {
    if (sb * r[b] > best) {
      front.push(r);
      best = sb * r[b];
    }
  }
  return front;
}

function paretoSet(rows) {
  const [a, b] = [paretoSelects.a.value, paretoSelects.b.value];
  if (!a || !b || a === b) return { front: [], ids: new Set() };
  const feasible = rows.filter((r) => r.feasible);
  const front = paretoFront(feasible, a, b, paretoDirs.a.value === "max", paretoDirs.b.value === "max");
  return { front, ids: new Set(front.map((r) => r.index)) };
}

const TABLE_LIMIT = 200;

function tableColumns() {
  const wanted = [
    "n_arms",
    "free_travel_rad",
    "outer_radius_m",
    "inner_radius_m",
    "magnet_width_m",
    "magnet_height_m",
    "torque_range_nm",
    "min_stiffness_nm_per_rad",
    "max_stiffness_nm_per_rad",
    "element_mass_kg",
  ];
  const extra = [selects.x.value, selects.y.value, selects.c.value, paretoSelects.a.value, paretoSelects.b.value];
  const cols = wanted.filter((c) => state.columns.includes(c));
  for (const c of extra) if (c && state.columns.includes(c) && !cols.includes(c)) cols.push(c);
  return cols;
}

function sortedRows(rows) {
  const { key, dir } = state.sort;
  if (!key) return rows;
  const out = [...rows];
  const val = (r) => (typeof r[key] === "number" && Number.isFinite(r[key]) ? r[key] : null);
  out.sort((p, q) => {
    const [a, b] = [val(p), val(q)];
    if (a === null && b === null) return p.index - q.index;
    if (a === null) return 1; // missing values last in either direction
    if (b === null) return -1;
    return dir * (a - b) || p.index - q.index;
  });
  return out;
}

function renderTable(rows, pareto) {
  const table = document.getElementById("results-table");
  const cols = tableColumns();
  const head = el("tr", {}, el("th", { scope: "col", text: "design" }));
  for (const c of cols) {
    const f = describeField(c);
    const sorted = state.sort.key === c;
    const button = el("button", {
      type: "button",
      class: "sort",
      text: `${f.label}${sorted ? (state.sort.dir > 0 ? " ▲" : " ▼") : ""}`,
      onclick: () => {
        state.sort = { key: c, dir: state.sort.key === c ? -state.sort.dir : 1 };
        renderResults();
      },
    });
    head.append(
      el(
        "th",
        {
          scope: "col",
          class: "num",
          dataset: { column: c },
          "aria-sort": sorted ? (state.sort.dir > 0 ? "ascending" : "descending") : "none",
        },
        button,
      ),
    );
  }
  head.append(el("th", { scope: "col", text: "requirements" }));
  const body = el("tbody");
  for (const r of rows.slice(0, TABLE_LIMIT)) {
    const status = !r.feasible ? "infeasible" : r.all_passed ? "pass" : "fail";
    const tr = el("tr", {
      class: `selectable ${status}${pareto.ids.has(r.index) ? " pareto" : ""}`,
      dataset: { index: r.index },
      tabindex: "0",
      title: "Open on the Design page",
    });
    tr.append(el("td", { text: `#${r.index}` }));
    for (const c of cols) {
      const f = describeField(c);
      tr.append(el("td", { class: "num", text: typeof r[c] === "number" ? fmt(r[c] * f.factor) : "–" }));
    }
    const badge = el("span", { class: `badge ${status === "pass" ? "pass" : "fail"}`, text: status });
    const cell = el("td", {}, badge);
    if (pareto.ids.has(r.index)) cell.append(" ", el("span", { class: "badge pareto", text: "Pareto" }));
    tr.append(cell);
    tr.addEventListener("click", () => openDesign(r));
    tr.addEventListener("keydown", (e) => {
      if (e.key === "Enter") openDesign(r);
    });
    body.append(tr);
  }
  table.replaceChildren(el("thead", {}, head), body);
  const shown = Math.min(rows.length, TABLE_LIMIT);
  document.getElementById("table-summary").textContent =
    rows.length > TABLE_LIMIT
      ? `${rows.length} designs match the filters; the table lists the first ${shown} in this order, ` +
        "the plot and the CSV export hold all of them."
      : `${rows.length} designs match the filters.`;
}

// Three groups: infeasible geometry, feasible but failing a requirement, meeting every
// requirement; drawn in that order so that the passing designs lie on top.
const GROUPS = [
  { key: "infeasible", name: "infeasible geometry", test: (r) => !r.feasible, symbol: "x" },
  { key: "fail", name: "fails a requirement", test: (r) => r.feasible && !r.all_passed, symbol: "circle-open" },
  { key: "pass", name: "meets every requirement", test: (r) => r.feasible && r.all_passed, symbol: "circle" },
];

function heatmap(rows, kx, ky, kc, fx, fy, fc, layout) {
  const agg = document.getElementById("heat-aggregate").value;
  const value = (r, k, f) => (typeof r[k] === "number" && Number.isFinite(r[k]) ? r[k] * f.factor : null);
  const usable = rows.filter((r) => value(r, kx, fx) !== null && value(r, ky, fy) !== null);
  const xs = [...new Set(usable.map((r) => value(r, kx, fx)))].sort((a, b) => a - b);
  const ys = [...new Set(usable.map((r) => value(r, ky, fy)))].sort((a, b) => a - b);
  const cells = ys.map(() => xs.map(() => []));
  for (const r of usable) {
    const v = value(r, kc, fc);
    if (v !== null) cells[ys.indexOf(value(r, ky, fy))][xs.indexOf(value(r, kx, fx))].push(v);
  }
  const reduce = {
    max: (vs) => Math.max(...vs),
    min: (vs) => Math.min(...vs),
    mean: (vs) => vs.reduce((a, b) => a + b, 0) / vs.length,
  }[agg];
  const z = cells.map((row) => row.map((vs) => (vs.length ? reduce(vs) : null)));
  const counts = cells.map((row) => row.map((vs) => vs.length));
  const most = Math.max(0, ...counts.flat());
  state.plotted = [];
  const words = { max: "largest", min: "smallest", mean: "mean" }[agg];
  setCaption(
    most > 1
      ? `Each cell shows the ${words} ${fc.label} of the up to ${most} designs that share its ${fx.label} and ` +
          `${fy.label} (they differ in the other swept parameters); hover a cell for its count. ` +
          "Empty cells hold no design with a value. Filters apply."
      : `Each cell is one design, coloured by ${fc.label}. Empty cells hold no design with a value. Filters apply.`,
  );
  return draw(
    "sweep-plot",
    [
      {
        type: "heatmap",
        x: xs,
        y: ys,
        z,
        customdata: counts,
        hovertemplate:
          `%{x}, %{y}<br>${words} ${fc.label}: %{z}<br>` + "designs in this cell: %{customdata}<extra></extra>",
        colorscale: "Viridis",
        colorbar: { title: { text: fc.label } },
        name: fc.label,
        hoverongaps: false,
      },
    ],
    layout,
  );
}

function scatter(rows, pareto, kx, ky, kc, fx, fy, fc, layout) {
  const value = (r, k, f) => (typeof r[k] === "number" && Number.isFinite(r[k]) ? r[k] * f.factor : null);
  const usable = rows.filter((r) => value(r, kx, fx) !== null && value(r, ky, fy) !== null);
  const colours = usable.map((r) => value(r, kc, fc)).filter((v) => v !== null);
  const [cmin, cmax] = [Math.min(...colours), Math.max(...colours)];
  // Designs that share one spot: say how many, and list them all on hover.
  const spots = new Map();
  for (const r of usable) {
    const key = `${value(r, kx, fx)}|${value(r, ky, fy)}`;
    spots.set(key, (spots.get(key) || []).concat(r));
  }
  const hidden = usable.length - spots.size;
  const traces = [];
  state.plotted = [];
  for (const g of GROUPS) {
    const subset = usable.filter(g.test);
    state.plotted.push(subset);
    traces.push({
      type: "scatter",
      mode: "markers",
      name: `${g.name} (${subset.length})`,
      x: subset.map((r) => value(r, kx, fx)),
      y: subset.map((r) => value(r, ky, fy)),
      text: subset.map((r) => {
        const here = spots.get(`${value(r, kx, fx)}|${value(r, ky, fy)}`);
        const more =
          here.length > 1 ? `<br>${here.length} designs here: #${here.map((h) => h.index).join(", #")}` : "";
        return `design #${r.index}: N=${r.n_arms}, ${fc.label} = ${fmt(value(r, kc, fc))}${more}`;
      }),
      hoverinfo: "text+x+y",
      marker: {
        symbol: g.symbol,
        size: 10,
        color: g.key === "infeasible" ? "#b42318" : subset.map((r) => value(r, kc, fc)),
        colorscale: "Viridis",
        cmin,
        cmax,
        showscale: g.key === "pass" || (g.key === "fail" && !usable.some(GROUPS[2].test)),
        colorbar: { title: { text: fc.label } },
        line: { width: g.key === "fail" ? 2 : 0.5, color: g.key === "pass" ? "#1d2733" : undefined },
      },
    });
  }
  const front = pareto.front.filter((r) => value(r, kx, fx) !== null && value(r, ky, fy) !== null);
  if (front.length) {
    state.plotted.push(front);
    traces.push({
      type: "scatter",
      mode: "markers",
      name: `Pareto front of ${describeField(paretoSelects.a.value).label} and ${
        describeField(paretoSelects.b.value).label
      } (${front.length})`,
      x: front.map((r) => value(r, kx, fx)),
      y: front.map((r) => value(r, ky, fy)),
      text: front.map((r) => `design #${r.index} (Pareto)`),
      hoverinfo: "text+x+y",
      marker: { symbol: "diamond-open", size: 16, color: "#d1242f", line: { width: 2, color: "#d1242f" } },
    });
  }
  setCaption(
    "Filled circles meet every requirement and are drawn on top; open circles fail at least one; red crosses " +
      "are geometrically infeasible (they have values only for design parameters). Red diamonds mark the Pareto " +
      "front when two objectives are chosen. " +
      (hidden > 0
        ? `${hidden} designs share a spot with another one (they differ in a parameter not on these axes); ` +
          "hover lists them all, and the table and filters separate them. "
        : "No two designs share a spot. ") +
      "Click a design to open it on the Design page.",
  );
  return draw("sweep-plot", traces, layout).then(() => bindClicks());
}

function setCaption(text) {
  document.getElementById("plot-caption").textContent = text;
}

function renderResults() {
  if (!state.rows.length) {
    placeholder("sweep-plot", "No results yet: start a sweep or pick an earlier one.");
    return;
  }
  const rows = filteredRows();
  const pareto = paretoSet(rows);
  state.shown = sortedRows(rows);
  renderTable(state.shown, pareto);
  const [kx, ky, kc] = [selects.x.value, selects.y.value, selects.c.value];
  const [fx, fy, fc] = [describeField(kx), describeField(ky), describeField(kc)];
  const layout = baseLayout({ x: fx.label, y: fy.label });
  document.getElementById("heat-aggregate-field").hidden = viewSelect.value !== "heatmap";
  if (viewSelect.value === "heatmap") heatmap(rows, kx, ky, kc, fx, fy, fc, layout);
  else scatter(rows, pareto, kx, ky, kc, fx, fy, fc, layout);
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
  location.href = `/design.html?sweep=${state.sweepId}&row=${row.index}`;
}

// The rows shown (filtered, in the table's order) as CSV, SI units in the headers.
function exportShown() {
  const rows = state.shown || [];
  if (!rows.length) return;
  const cols = ["index", ...Object.keys(state.rows[0]).filter((k) => k !== "index")];
  const cell = (v) => {
    if (v === null || v === undefined || (typeof v === "number" && !Number.isFinite(v))) return "";
    const text = String(v);
    return /[",\n]/.test(text) ? `"${text.replace(/"/g, '""')}"` : text;
  };
  const lines = [cols.join(","), ...rows.map((r) => cols.map((c) => cell(r[c])).join(","))];
  const a = el("a", {
    href: URL.createObjectURL(new Blob([lines.join("\n") + "\n"], { type: "text/csv" })),
    download: `sweep-${state.sweepId}-shown.csv`,
  });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

// ---- the address keeps the sweep shown ---------------------------------------------------

function setAddress(id) {
  const url = new URL(location.href);
  url.searchParams.set("sweep", String(id));
  history.replaceState(null, "", url);
}

for (const s of [...Object.values(selects), viewSelect, ...Object.values(paretoSelects), ...Object.values(paretoDirs)])
  s.addEventListener("change", renderResults);
document.getElementById("heat-aggregate").addEventListener("change", renderResults);
document.getElementById("filters").addEventListener("input", debounce(renderResults, 150));
document.getElementById("export-shown").addEventListener("click", exportShown);

// ---- start ---------------------------------------------------------------------------------

async function start() {
  placeholder("sweep-plot", "No results yet: start a sweep or pick an earlier one.");
  updateCount();
  await Promise.all([loadBaseDesigns(), loadSweepList(), showLimit()]);
  const wanted = Number(new URLSearchParams(location.search).get("sweep"));
  if (Number.isInteger(wanted) && wanted > 0) {
    try {
      const sweep = await api.get(`/api/sweeps/${wanted}?limit=1`);
      if (sweep.status === "done") await showResults(wanted);
      else if (sweep.status === "queued" || sweep.status === "running") follow(wanted);
      else setProgress(sweep.progress ?? 0, sweep.status);
    } catch (err) {
      showError(err);
    }
  }
}

document.addEventListener("magsea:units", () => {
  updateCount();
  if (state.rows.length) {
    fillColumnSelects(state.columns);
    renderResults();
  }
});

start();
