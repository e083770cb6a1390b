// Control page: LQR weights and plant parameters; gains over stiffness with the N2
// fraction fit (Okken (2021), Fig. 20), closed-loop poles over the schedule, and step
// responses of the linear plants for the low, high and scheduled gains (Fig. 18/21).

import "./layout.js";
import { api, clearErrors, download, showError } from "./api.js";
import { baseLayout, COLORS, draw, line, placeholder, points } from "./plots.js";
import { el, fmt } from "./units.js";
import { simulateAll } from "./simjobs.js";
import { CONTROLLERS, PLANTS, saveNamed } from "./saved.js";
import { assumptionsValue, mountAssumptions } from "./assumptions.js";
import { presets, presetText } from "./presets.js";

const form = document.getElementById("control-form");

// {assumptions: "hardware"} when the switch is shown, else nothing (the API has no field).
function withAssumptions() {
  const value = assumptionsValue(document.getElementById("assumptions"));
  return value === undefined ? {} : { assumptions: value };
}
const status = document.getElementById("control-status");

// Read the form into {q1, q2, r, k_min..., points, params: {...}} (dotted data-field names).
function readControlForm() {
  const out = { params: {} };
  for (const input of form.querySelectorAll("[data-field]")) {
    if (input.dataset.skip !== undefined || input.value.trim() === "") continue;
    const value = input.dataset.int !== undefined ? Math.round(Number(input.value)) : Number(input.value);
    const [head, tail] = input.dataset.field.split(".");
    if (tail) out[head][tail] = value;
    else out[head] = value;
  }
  return out;
}

function gainsTable(low, high) {
  const tbody = document.querySelector("#gains-table tbody");
  tbody.replaceChildren();
  for (const r of [low, high]) {
    const poles = r.poles.map((p) => `${fmt(p.real)} ${p.imag >= 0 ? "+" : "−"} ${fmt(Math.abs(p.imag))}j`).join(", ");
    tbody.append(
      el(
        "tr",
        { dataset: { k: r.stiffness_nm_per_rad } },
        el("td", { text: fmt(r.stiffness_nm_per_rad) }),
        el("td", { class: "num", text: fmt(r.n1, 6) }),
        el("td", { class: "num", text: fmt(r.n2, 5) }),
        el("td", { class: "num", text: fmt(r.n_ff, 6) }),
        el("td", { text: `${poles}${r.stable ? "" : " (unstable)"}` }),
      ),
    );
    // hardware: the discrete LQR the simulator runs and "Export for firmware" writes
    // (at 10 kHz with a sample of delay N1 is about 6 % below the continuous one)
    const d = r.discrete && r.discrete.dlqr;
    if (!d) continue;
    tbody.append(
      el(
        "tr",
        { dataset: { kDiscrete: d.stiffness_nm_per_rad } },
        el("td", {
          text:
            `${fmt(d.stiffness_nm_per_rad)}, discrete (${fmt(d.sample_rate_hz)} Hz, ` +
            `${d.delay_samples} sample delay: simulated and exported)`,
        }),
        el("td", { class: "num", text: fmt(d.n1, 6) }),
        el("td", { class: "num", text: fmt(d.n2, 5) }),
        el("td", { class: "num", text: fmt(d.n_ff, 6) }),
        el("td", { text: `largest |z| ${fmt(d.max_pole_magnitude, 4)}${d.stable ? "" : " (unstable)"}` }),
      ),
    );
  }
}

function fractionFit(schedule) {
  const box = document.getElementById("fraction-fit");
  box.replaceChildren();
  const f = schedule.fit;
  const add = (label, value, id) =>
    box.append(
      el(
        "div",
        { class: "readout" },
        el("div", { class: "label", text: label }),
        el("div", { class: "value", id, text: value }),
      ),
    );
  add("a [As/Nm]", fmt(f.a, 4), "fit-a");
  add("b [As/rad]", fmt(f.b, 4), "fit-b");
  add("c [Nm/rad]", fmt(f.c, 4), "fit-c");
  add("max rel. error [%]", fmt(f.max_rel_error * 100, 3), "fit-max-error");
  add(
    "N1 variation [%]",
    schedule.n1_relative_variation * 100 < 1e-3 ? "< 0.001" : fmt(schedule.n1_relative_variation * 100, 3),
    "n1-variation",
  );
  add("every scheduled loop stable", schedule.all_stable ? "yes" : "no", "all-stable");
}

// N1 is constant to rounding: show it from 0 so that the numerical noise stays flat.
function gainLayout(s) {
  const layout = baseLayout({ x: "stiffness k [Nm/rad]", y: "N1 [A/Nm]", y2: "N2 [As/Nm]" });
  layout.yaxis.range = [0, 1.25 * Math.max(...s.n1)];
  layout.yaxis2.range = [0, 1.25 * Math.max(...s.n2)];
  // Round tick values of its own on the N2 axis (its grid lines would clash with N1's).
  Object.assign(layout.yaxis2, { tickmode: "auto", nticks: 6, showgrid: false, exponentformat: "power" });
  return layout;
}

function gainsPlot(s) {
  const k = s.stiffness_nm_per_rad;
  draw(
    "gains-plot",
    [
      line(k, s.n1, "N1 [A/Nm]", { color: COLORS[0] }),
      points(k, s.n2, "N2 LQR [As/Nm]", { color: COLORS[1], size: 5, extra: { yaxis: "y2" } }),
      line(k, s.fraction_n2, "N2 fraction fit", { color: COLORS[2], yaxis: "y2", dash: "dash" }),
    ],
    gainLayout(s),
  );
}

function polesPlot(s) {
  // One trace per closed-loop pole branch, coloured by the stiffness of the grid point.
  const k = s.stiffness_nm_per_rad;
  const traces = [0, 1].map((branch) => ({
    type: "scatter",
    mode: "markers",
    name: branch === 0 ? "poles (colour: k [Nm/rad])" : "conjugates",
    showlegend: branch === 0,
    x: s.poles.map((row) => row[branch].real),
    y: s.poles.map((row) => row[branch].imag),
    text: k.map((v) => `k = ${fmt(v)} Nm/rad`),
    marker: {
      size: 6,
      color: k,
      colorscale: "Viridis",
      showscale: branch === 0,
      colorbar: { title: { text: "k [Nm/rad]" } },
    },
  }));
  draw("poles-plot", traces, baseLayout({ x: "real part [rad/s]", y: "imaginary part [rad/s]" }));
}

// The linear plants at both ends of the range, each with the LQR tuned at the low
// stiffness, the LQR tuned at the high stiffness and the gain-scheduled LQR.
async function stepResponses(body) {
  const note = document.getElementById("step-note");
  const kLow = body.k_min_nm_per_rad;
  const kHigh = body.k_max_nm_per_rad;
  const weights = { q1: body.q1, q2: body.q2, r: body.r };
  const controllers = [
    { kind: "lqr", stiffness_nm_per_rad: kLow, ...weights },
    { kind: "lqr", stiffness_nm_per_rad: kHigh, ...weights },
    { kind: "scheduled", k_min_nm_per_rad: kLow, k_max_nm_per_rad: kHigh, ...weights },
  ];
  const bodies = [];
  for (const k of [kLow, kHigh]) {
    for (const controller of controllers) {
      bodies.push({
        plant: { kind: "linear", stiffness_nm_per_rad: k },
        controller,
        scenario: { kind: "step", tau0_nm: 0, tau1_nm: 1 },
        params: body.params,
        ...withAssumptions(),
      });
    }
  }
  note.textContent = "simulating…";
  try {
    const runs = await simulateAll(bodies, {
      onProgress: (p) => (note.textContent = `simulating… ${Math.round(p * 100)} %`),
    });
    const traces = runs.map((run, i) => {
      const r = run.result;
      return line(
        r.series.time_s.map((t) => t * 1e3),
        r.series.torque_nm,
        `${r.plant.label} · ${r.controller.label}`,
        {
          color: COLORS[i % 3],
          dash: i < 3 ? "solid" : "dash",
        },
      );
    });
    draw("step-plot", traces, baseLayout({ x: "time [ms]", y: "torque τ [Nm]" }));
    note.textContent = "1 Nm step from rest; solid: low-stiffness plant, dashed: high-stiffness plant";
  } catch (err) {
    note.textContent = "";
    showError(err);
    placeholder("step-plot", "The step responses could not be simulated.");
  }
}

const results = document.getElementById("control-results");

async function compute() {
  clearErrors(form);
  const v = readControlForm();
  const body = {
    q1: v.q1,
    q2: v.q2,
    r: v.r,
    params: v.params,
    k_min_nm_per_rad: v.k_min_nm_per_rad,
    k_max_nm_per_rad: v.k_max_nm_per_rad,
    points: v.points,
    ...withAssumptions(),
  };
  status.textContent = "computing…";
  try {
    const lqrBody = (k) => ({
      stiffness_nm_per_rad: k,
      q1: v.q1,
      q2: v.q2,
      r: v.r,
      params: v.params,
      analyse: false,
      ...withAssumptions(),
    });
    const [schedule, low, high] = await Promise.all([
      api.post("/api/control/schedule", body),
      api.post("/api/control/lqr", lqrBody(body.k_min_nm_per_rad)),
      api.post("/api/control/lqr", lqrBody(body.k_max_nm_per_rad)),
    ]);
    gainsTable(low, high);
    fractionFit(schedule);
    gainsPlot(schedule);
    polesPlot(schedule);
    status.textContent = `${schedule.stiffness_nm_per_rad.length} grid points`;
    await stepResponses(body);
    results.classList.remove("stale");
  } catch (err) {
    // Results still on the page belong to the last valid inputs: grey them out.
    status.textContent = "not computed: results are of the last valid inputs";
    results.classList.add("stale");
    showError(err, form);
  }
}

form.addEventListener("submit", (event) => {
  event.preventDefault();
  compute();
});

// ---- saved plant parameter sets (e.g. identified on the Dynamic page) -------------------

const savedPlants = { list: [] };

async function loadSavedPlants() {
  const select = document.getElementById("saved-plant");
  try {
    savedPlants.list = await api.get(PLANTS);
  } catch (err) {
    showError(err);
    return;
  }
  const value = select.value;
  const items = savedPlants.list.map((x) => el("option", { value: String(x.id), text: `#${x.id} ${x.name}` }));
  select.replaceChildren(select.options[0], ...items);
  if (savedPlants.list.some((x) => String(x.id) === value)) select.value = value;
}

// A picked set fills the plant parameters and recomputes.
document.getElementById("saved-plant").addEventListener("change", () => {
  const id = document.getElementById("saved-plant").value;
  const set = savedPlants.list.find((x) => String(x.id) === id);
  if (!set) return;
  for (const input of form.querySelectorAll("input[data-field^='params.']")) {
    const key = input.dataset.field.split(".")[1];
    if (key in set.params && set.params[key] !== null) input.value = String(set.params[key]);
  }
  compute();
});

loadSavedPlants();

placeholder("gains-plot", "computing…");
placeholder("poles-plot", "computing…");
placeholder("step-plot", "computing…");
// The assumptions switch (shown when the API has the field), then the first computation.
mountAssumptions(document.getElementById("assumptions"), "ScheduleIn").finally(compute);
document.getElementById("assumptions").addEventListener("change", compute);

// ---- save and send to the Simulation page ----------------------------------------------

const saveForm = document.getElementById("save-form");
const saveStatus = document.getElementById("save-status");

const optionalNumber = (id) => {
  const text = document.getElementById(id).value.trim();
  return text === "" ? null : Number(text);
};

// The controller and plant parameters as POST /api/simulations takes them.
function controllerToSave() {
  const v = readControlForm();
  const kind = document.getElementById("save-kind").value;
  const controller = {
    kind: kind === "scheduled" ? "scheduled" : "lqr",
    q1: v.q1,
    q2: v.q2,
    r: v.r,
    k_min_nm_per_rad: v.k_min_nm_per_rad,
    k_max_nm_per_rad: v.k_max_nm_per_rad,
    schedule_method: document.getElementById("save-method").value,
    sample_rate_hz: optionalNumber("save-rate"),
    current_limit_a: optionalNumber("save-limit"),
  };
  if (kind === "lqr-low") controller.stiffness_nm_per_rad = v.k_min_nm_per_rad;
  if (kind === "lqr-high") controller.stiffness_nm_per_rad = v.k_max_nm_per_rad;
  return { controller, params: v.params };
}

async function saveController() {
  const { controller } = controllerToSave();
  const name = document.getElementById("save-name").value.trim();
  return saveNamed(CONTROLLERS, name, { controller });
}

async function savePlant() {
  const { params } = controllerToSave();
  const name = document.getElementById("save-plant-name").value.trim();
  try {
    const saved = await saveNamed(PLANTS, name, { params });
    await loadSavedPlants();
    return saved;
  } catch (err) {
    if (err.field === "name") err.field = "plant_name";
    throw err;
  }
}

// Errors about the weights and plant parameters belong to the form above.
function showSaveError(err) {
  const field = String(err.field || "");
  showError(err, /^(controller\.(q1|q2|r|k_m)|params\.)/.test(field) ? form : saveForm);
}

document.getElementById("save-controller").addEventListener("click", async () => {
  clearErrors(saveForm);
  clearErrors(form);
  saveStatus.textContent = "saving…";
  try {
    const saved = await saveController();
    saveStatus.textContent = `Saved controller #${saved.id} “${saved.name}”: ${saved.label}.`;
  } catch (err) {
    saveStatus.textContent = "";
    showSaveError(err);
  }
});

// One click: save the controller and the plant parameters, then open the Simulation page
// with both selected.
document.getElementById("send-to-simulation").addEventListener("click", async () => {
  clearErrors(saveForm);
  clearErrors(form);
  saveStatus.textContent = "saving…";
  try {
    const controller = await saveController();
    const plant = await savePlant();
    saveStatus.textContent = `Saved controller #${controller.id} and plant parameters #${plant.id}; opening…`;
    const a = withAssumptions().assumptions;
    location.href = `/simulation.html?controller=${controller.id}&plant=${plant.id}${a ? `&assumptions=${a}` : ""}`;
  } catch (err) {
    saveStatus.textContent = "";
    showSaveError(err);
  }
});

// ---- export for firmware --------------------------------------------------------------

const firmwareForm = document.getElementById("firmware-form");
const firmwareStatus = document.getElementById("firmware-status");

presets().then((list) => {
  const select = document.getElementById("firmware-preset");
  for (const p of list) select.append(el("option", { value: p.name, text: presetText(p) }));
});

// POST /api/control/firmware: the controller of the save form, with this form's design.
function firmwareBody(format) {
  const { controller, params } = controllerToSave();
  const text =
    controller.kind === "scheduled"
      ? `scheduled:${controller.schedule_method}`
      : `lqr:${controller.stiffness_nm_per_rad}`;
  const body = {
    controller: text,
    q1: controller.q1,
    q2: controller.q2,
    r: controller.r,
    k_min_nm_per_rad: controller.k_min_nm_per_rad,
    k_max_nm_per_rad: controller.k_max_nm_per_rad,
    sample_rate_hz: controller.sample_rate_hz,
    current_limit_a: controller.current_limit_a,
    params,
    format,
    torque_rate_estimator: document.getElementById("firmware-estimator").value,
    encoder_counts_per_rev: optionalNumber("firmware-counts"),
    fixed_point: document.getElementById("firmware-fixed").checked,
    ...withAssumptions(),
  };
  const preset = document.getElementById("firmware-preset").value;
  if (preset) body.preset = preset;
  return body;
}

// Errors about the weights and parameters belong to the top form, about the loop rate
// and limit to the save form, the rest (the design) here.
function showFirmwareError(err) {
  const field = String(err.field || "");
  if (/^(sample_rate_hz|current_limit_a)$/.test(field)) {
    err.field = `controller.${field}`;
    showError(err, saveForm);
  } else if (/^(q1|q2|r|k_m|params\.)/.test(field)) {
    showError(err, form);
  } else {
    showError(err, firmwareForm);
  }
}

async function exportFirmware(format) {
  for (const f of [form, saveForm, firmwareForm]) clearErrors(f);
  firmwareStatus.textContent = "exporting…";
  const name = format === "zip" ? "magsea-controller.zip" : "magsea-controller.json";
  try {
    await download("/api/control/firmware", name, firmwareBody(format));
    firmwareStatus.textContent = `Exported ${format === "zip" ? "the C sources and JSON" : "the JSON"}.`;
  } catch (err) {
    firmwareStatus.textContent = "";
    showFirmwareError(err);
  }
}

document.getElementById("export-firmware").addEventListener("click", () => exportFirmware("zip"));
document.getElementById("export-firmware-json").addEventListener("click", () => exportFirmware("json"));
