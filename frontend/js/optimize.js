// Optimise page: objectives, requirement set and variable ranges, start an optimisation,
// follow its progress over the websocket, plot the Pareto front (parallel coordinates
// for three objectives), open a front design on the Design page, cancel.

import "./layout.js";
import { api, clearErrors, showError } from "./api.js";
import { baseLayout, draw, onClick, placeholder } from "./plots.js";
import { describeField, el, fmt, fromSI, toSI, unitOf } from "./units.js";
import { watchJob } from "./jobs.js";

const form = document.getElementById("opt-form");
const progress = document.getElementById("progress");
const progressText = document.getElementById("progress-text");
const wsStatus = document.getElementById("ws-status");
const startButton = document.getElementById("start");
const cancelButton = document.getElementById("cancel");
const reqSelect = document.getElementById("requirements");
const sizesSelect = document.getElementById("magnet-sizes");
const warnings = document.getElementById("warnings");

// Labels and display units of the variables (the ranges themselves come from the server).
const VARIABLES = {
  n_arms: ["Arms N [-]", ""],
  free_travel_rad: ["Free travel α_free [deg]", "deg"],
  inner_radius_m: ["Inner radius R1 [mm]", "mm"],
  outer_radius_m: ["Outer radius R2 [mm]", "mm"],
  magnet_width_m: ["Magnet width a [mm]", "mm"],
  magnet_height_m: ["Magnet height h [mm]", "mm"],
  face_setback_m: ["Face set-back s [mm]", "mm"],
};
const DEFAULT_OBJECTIVES = [
  ["min", "element_mass_kg"],
  ["max", "torque_range_nm"],
  ["", "dynamic_range"],
];

const state = { options: null, id: null, job: null, cancelling: false, result: null };

// ---- the form -----------------------------------------------------------------------

function objectiveRows(metrics) {
  const box = document.getElementById("objectives");
  box.replaceChildren();
  DEFAULT_OBJECTIVES.forEach(([sense, metric], i) => {
    const senseSelect = el(
      "select",
      { "aria-label": `Objective ${i + 1} direction`, dataset: { objective: String(i), part: "sense" } },
      el("option", { value: "", text: "—" }),
      el("option", { value: "min", text: "minimise" }),
      el("option", { value: "max", text: "maximise" }),
    );
    senseSelect.value = sense;
    const metricSelect = el("select", {
      "aria-label": `Objective ${i + 1} metric`,
      dataset: { objective: String(i), part: "metric" },
    });
    for (const m of metrics)
      metricSelect.append(el("option", { value: m.metric, text: describeField(m.metric).label }));
    metricSelect.value = metric;
    box.append(el("div", { class: "row" }, senseSelect, metricSelect));
  });
}

function objectives() {
  const out = [];
  for (let i = 0; i < DEFAULT_OBJECTIVES.length; i++) {
    const sense = form.querySelector(`[data-objective="${i}"][data-part="sense"]`).value;
    const metric = form.querySelector(`[data-objective="${i}"][data-part="metric"]`).value;
    if (sense) out.push(`${sense}:${metric}`);
  }
  return out;
}

function rangeRows() {
  const box = document.getElementById("ranges");
  const opts = state.options;
  const names = sizesSelect.value === "catalogue" ? opts.catalogue_variables : Object.keys(opts.default_ranges);
  box.replaceChildren();
  for (const name of names) {
    const [label, unit] = VARIABLES[name] || [name, ""];
    const [lo, hi] = opts.default_ranges[name];
    const input = (part, value) => {
      const node = el("input", {
        type: "number",
        step: "any",
        dataset: { range: name, part, unit },
        "aria-label": `${label.replace(/ \[.*\]$/, "")} ${part}`,
      });
      if (part === "low") node.dataset.field = `ranges.${name}`;
      node.value = String(Number(fromSI(value, unitOf(node)).toPrecision(6)));
      return node;
    };
    box.append(
      el("span", { class: "muted", text: label }),
      el("label", { class: "field" }, el("span", { text: "from" }), input("low", lo)),
      el("label", { class: "field" }, el("span", { text: "to" }), input("high", hi)),
    );
  }
}

function ranges() {
  const out = {};
  for (const low of form.querySelectorAll('[data-part="low"][data-range]')) {
    const name = low.dataset.range;
    const high = form.querySelector(`[data-range="${name}"][data-part="high"]`);
    out[name] = [low, high].map((n) => toSI(Number(n.value), unitOf(n)));
  }
  return out;
}

// A built-in set as the API takes it inline (its units are the metrics' own).
function requirementSet(set) {
  const requirements = set.requirements.map(({ metric, label, minimum, maximum }) => ({
    metric,
    label,
    minimum,
    maximum,
  }));
  return { name: set.name, requirements };
}

function body() {
  const number = (id) => Number(document.getElementById(id).value);
  const out = {
    objectives: objectives(),
    magnet_sizes: sizesSelect.value,
    force_model: document.getElementById("force-model").value,
    budget: number("budget"),
    population: number("population"),
    seed: number("seed"),
    check_3d: number("check-3d"),
    ranges: ranges(),
    requirements: requirementSet(state.options.requirement_sets[reqSelect.value]),
  };
  const name = document.getElementById("opt-name").value.trim();
  if (name) out.name = name;
  return out;
}

// ---- running --------------------------------------------------------------------------

function setProgress(fraction, status) {
  progress.value = Math.round(100 * fraction);
  progressText.textContent = `${status}: ${Math.round(100 * fraction)} %`;
}

form.addEventListener("submit", async (event) => {
  event.preventDefault();
  clearErrors(form);
  startButton.disabled = true;
  try {
    const accepted = await api.post("/api/optimisations", body());
    follow(accepted.id);
  } catch (err) {
    startButton.disabled = false;
    showError(err, form);
  }
});

cancelButton.addEventListener("click", async () => {
  if (state.id === null) return;
  state.cancelling = true;
  cancelButton.disabled = true;
  cancelButton.textContent = "Cancelling…";
  try {
    await api.del(`/api/optimisations/${state.id}`);
  } catch (err) {
    showError(err, form);
  }
});

function follow(id) {
  if (state.job) state.job.close();
  state.id = id;
  state.cancelling = false;
  startButton.disabled = true;
  cancelButton.disabled = false;
  cancelButton.textContent = "Cancel";
  setProgress(0, "queued");
  const job = watchJob(`/api/optimisations/${id}/progress`, {
    onProgress: (fraction, status) =>
      setProgress(fraction, state.cancelling && status === "running" ? "cancelling" : status),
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
  startButton.disabled = false;
  cancelButton.disabled = true;
  cancelButton.textContent = "Cancel";
  if (msg.status === "failed" && msg.error)
    showError({ message: msg.error.message || "The optimisation failed.", field: msg.error.field }, form);
  await loadList();
  if (msg.status === "done") await showResult(id);
}

async function loadList() {
  const list = await api.get("/api/optimisations");
  const tbody = document.querySelector("#opt-list tbody");
  tbody.replaceChildren();
  for (const o of list) {
    const row = el(
      "tr",
      { tabindex: "0", class: "selectable" },
      el("td", { text: `#${o.id}` }),
      el("td", { text: o.name || "" }),
      el("td", { text: o.status }),
      el("td", { text: `${o.n_front} on the front` }),
    );
    const open = () => (o.status === "done" ? showResult(o.id) : follow(o.id));
    row.addEventListener("click", open);
    row.addEventListener("keydown", (e) => {
      if (e.key === "Enter") open();
    });
    tbody.append(row);
  }
}

// ---- results ------------------------------------------------------------------------

function designUrl(id, index) {
  return `/design.html?optimisation=${id}&design=${index}`;
}

function label(metric) {
  return describeField(metric);
}

async function showResult(id) {
  const record = await api.get(`/api/optimisations/${id}`);
  state.id = id;
  state.result = record.result;
  setProgress(record.progress ?? 1, record.status);
  const r = record.result;
  if (!r) return;
  const first = r.first_passing_evaluation;
  document.getElementById("result-summary").textContent =
    `#${id}: ${r.evaluations} evaluations, ${r.front.length} designs on the front` +
    (first ? `, first passing design at evaluation ${first}` : ", no design passes");
  warnings.textContent = r.warnings.join(" ");
  drawFront(id, r);
  fillTable(id, r);
  drawHistory(r);
}

function drawFront(id, r) {
  const objs = r.objectives;
  const parallel = document.getElementById("parallel-plot");
  parallel.hidden = objs.length !== 3 || !r.front.length;
  if (!r.front.length) {
    placeholder("front-plot", "No design meets every requirement: see the warning.");
    return;
  }
  const value = (o) => r.front.map((e) => e.row[o.metric] * label(o.metric).factor);
  const text = r.front.map((e, i) => `#${i} N=${e.row.n_arms} ${e.row.magnet || ""} ${e.row.grade}`);
  const x = objs[0];
  const y = objs[1] || { metric: "torque_range_nm" };
  const best = new Set(Object.values(r.best));
  draw(
    "front-plot",
    [
      {
        type: "scatter",
        mode: "markers+lines",
        x: value(x),
        y: value(y),
        text,
        name: "Pareto front",
        marker: { size: r.front.map((_, i) => (best.has(i) ? 13 : 9)), color: "#1f6feb" },
        line: { width: 1, dash: "dot" },
        hovertemplate: "%{text}<br>%{x}, %{y}<extra></extra>",
      },
    ],
    baseLayout({ x: label(x.metric).label, y: label(y.metric).label }),
  );
  const plot = document.getElementById("front-plot");
  plot.removeAllListeners?.("plotly_click");
  onClick(plot, (ev) => {
    const p = ev.points && ev.points[0];
    if (p) location.href = designUrl(id, p.pointIndex);
  });
  if (objs.length === 3) {
    draw(
      "parallel-plot",
      [
        {
          type: "parcoords",
          line: { color: value(objs[0]), colorscale: "Viridis" },
          dimensions: objs.map((o) => ({ label: label(o.metric).label, values: value(o) })),
        },
      ],
      baseLayout({ extra: { margin: { l: 60, r: 60, t: 40, b: 20 } } }),
    );
  }
}

// A metric in display units (a missing one stays missing, not 0).
function shown(row, metric) {
  const v = row[metric];
  return v === null || v === undefined ? null : v * label(metric).factor;
}

// The requirements a row fails, and the ones not checked (null verdict: the
// demagnetisation check runs only for designs that pass everything else).
function verdicts(row, r) {
  const failed = [];
  const unchecked = [];
  for (const req of r.spec.requirements.requirements) {
    const ok = row[`pass_${req.metric}`];
    if (ok === null) unchecked.push(req.label || req.metric);
    else if (ok === false) failed.push(req.label || req.metric);
  }
  return { failed, unchecked };
}

function fillTable(id, r) {
  const table = document.getElementById("front-table");
  const objs = r.objectives.map((o) => o.metric);
  const heads = ["#", "N", "magnet", "grade", "free travel [deg]", "R1 [mm]", "R2 [mm]", "set-back [mm]"];
  table.tHead.replaceChildren(
    el("tr", {}, ...[...heads, ...objs.map((m) => label(m).label), "3-D check", ""].map((h) => el("th", { text: h }))),
  );
  const tbody = table.tBodies[0];
  tbody.replaceChildren();
  const cells = (row, first) => {
    const mm = (v) => fmt(v * 1e3);
    return [
      el("td", { text: first }),
      el("td", { text: String(row.n_arms) }),
      el("td", {
        text: row.magnet || `${mm(row.magnet_width_m)}×${mm(row.magnet_length_m)}×${mm(row.magnet_height_m)}`,
      }),
      el("td", { text: row.grade }),
      el("td", { text: fmt((row.free_travel_rad * 180) / Math.PI) }),
      el("td", { text: mm(row.inner_radius_m) }),
      el("td", { text: mm(row.outer_radius_m) }),
      el("td", { text: mm(row.face_setback_m) }),
      ...objs.map((m) => el("td", { text: fmt(shown(row, m)) })),
    ];
  };
  r.front.forEach((e, i) => {
    const check = e.check_3d;
    const link = el("a", { href: designUrl(id, i), text: "Open in Design", class: "open-design" });
    const tr = el(
      "tr",
      { dataset: { index: String(i) }, class: "selectable" },
      ...cells(e.row, String(i)),
      el("td", { text: check ? (check.passed ? "passes" : "fails") : "–" }),
      el("td", {}, link),
    );
    // the whole row opens the design, as the plot's markers do (the link for keyboards)
    tr.addEventListener("click", (ev) => {
      if (!ev.target.closest("a")) location.href = designUrl(id, i);
    });
    tbody.append(tr);
  });
  if (!r.front.length && r.closest) {
    const c = r.closest;
    const width = heads.length + objs.length + 2;
    const { failed, unchecked } = verdicts(c.row, r);
    let why = failed.length ? `fails ${failed.join(", ")}` : "its geometry does not close";
    if (unchecked.length) why += `; not checked: ${unchecked.join(", ")}`;
    tbody.append(
      el("tr", {}, el("td", { colspan: String(width), text: `No design passes; the closest one (${why}):` })),
    );
    const link = c.design
      ? el("a", { href: designUrl(id, "closest"), text: "Open in Design", class: "open-design" })
      : el("span", { class: "muted", text: "no design to open" });
    tbody.append(
      el("tr", { class: "closest" }, ...cells(c.row, "closest"), el("td", { text: "–" }), el("td", {}, link)),
    );
  }
}

function drawHistory(r) {
  const traces = r.objectives.map((o) => {
    const key = `${o.sense}:${o.metric}`;
    const hist = r.history.filter((h) => h.best[key] !== undefined);
    return {
      type: "scatter",
      mode: "lines+markers",
      x: hist.map((h) => h.evaluations),
      y: hist.map((h) => h.best[key] * label(o.metric).factor),
      name: `best ${label(o.metric).label}`,
      yaxis: o === r.objectives[0] ? "y" : "y2",
    };
  });
  if (!traces.length || !traces[0].x.length) {
    placeholder("history-plot", "No design met every requirement.");
    return;
  }
  const y2 = r.objectives[1] ? label(r.objectives[1].metric).label : null;
  draw(
    "history-plot",
    traces.slice(0, 2),
    baseLayout({ x: "evaluations [-]", y: label(r.objectives[0].metric).label, y2 }),
  );
}

// ---- start ----------------------------------------------------------------------------

async function start() {
  placeholder("front-plot", "No results yet: start an optimisation or pick an earlier one.");
  placeholder("history-plot", "No results yet.");
  try {
    state.options = await api.get("/api/optimisations/options");
  } catch (err) {
    showError(err);
    return;
  }
  const opts = state.options;
  for (const name of Object.keys(opts.requirement_sets))
    reqSelect.append(el("option", { value: name, text: opts.requirement_sets[name].name }));
  document.getElementById("budget").max = String(opts.max_budget);
  objectiveRows(opts.objective_metrics);
  rangeRows();
  sizesSelect.addEventListener("change", rangeRows);
  await loadList();
  const wanted = Number(new URLSearchParams(location.search).get("optimisation"));
  if (Number.isInteger(wanted) && wanted > 0) {
    try {
      const record = await api.get(`/api/optimisations/${wanted}`);
      if (record.status === "done") await showResult(wanted);
      else if (record.status === "queued" || record.status === "running") follow(wanted);
      else setProgress(record.progress ?? 0, record.status);
    } catch (err) {
      showError(err);
    }
  }
}

document.addEventListener("magsea:units", () => {
  if (state.result && state.id !== null) showResult(state.id);
});

start();
