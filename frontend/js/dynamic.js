// Dynamic page: choose an experiment (signal, amplitude, duration, output), run it on the
// dynamic bench (the emulator by default), watch it live over the websocket, then see its
// frequency response next to the simulator's prediction of the same experiment (Bode plot,
// bandwidth with its interval), the identified plant, and save it as a plant parameter set
// the Control and Simulation pages pick.

import "./layout.js";
import { api, clearErrors, showError, showInfo } from "./api.js";
import { baseLayout, COLORS, draw, extend, line, placeholder } from "./plots.js";
import { el, fmt, readFields } from "./units.js";
import { waitForJob } from "./jobs.js";
import { ReconnectingSocket } from "./ws.js";

const $ = (id) => document.getElementById(id);
const LIVE_POINTS = 3000; // points kept on the live chart (about 30 s at 100 frames/s)
const LIVE_REDRAW_MS = 250;
const KIND_FIELDS = {
  step: ["step_time_s"],
  chirp: ["f0_hz", "f1_hz", "sweep"],
  multisine: ["f0_hz", "f1_hz", "lines", "period_s"],
  prbs: ["prbs_order", "clock_divider"],
};
const COMMON_FIELDS = ["kind", "amplitude_nm", "offset_nm", "duration_s"];
const NO_LEGEND = { showlegend: false };
const SIMULATED = { color: COLORS[1], dash: "dash" };

const state = {
  status: null,
  runId: null, // the run this page started and is following
  liveT0: null,
  liveStarted: false,
  analysis: null, // the last analysis result
  analysedRun: null,
  pending: [], // live frames not drawn yet
  dropped: 0,
  flushTimer: null,
};

// ---- board status ----------------------------------------------------------------------

function showStatus(st) {
  state.status = st;
  const connected = Boolean(st && st.connected);
  $("status-dot").className = `status-dot ${connected ? "connected" : "disconnected"}`;
  const where = st && st.emulator ? "the emulator" : (st && st.port) || "";
  let text = connected ? `connected to ${where}` : "not connected";
  if (st && st.error) text += ` (${st.error})`;
  $("status-text").textContent = text;
  const b = st && st.board;
  const firmware = b ? `${b.fw_major}.${b.fw_minor}.${b.fw_patch}` : "";
  $("board-detail").textContent = b
    ? `${b.name || "board"}: protocol v${b.protocol_version}, firmware ${firmware}, ${b.rate_hz} frames/s`
    : "";
  const run = st && st.run;
  if (run) {
    const played = `${run.played ?? 0} of ${run.n_samples} samples played`;
    $("run-status").textContent = `run ${run.id}: ${played}, ${run.stored ?? 0} stored, ${run.lost ?? 0} lost`;
  }
  $("stop").disabled = !run;
  $("connect").disabled = connected;
  $("disconnect").disabled = !connected;
}

async function refreshStatus() {
  try {
    showStatus(await api.get("/api/dynamic/status"));
  } catch (err) {
    showError(err);
  }
}

// ---- the experiment form ---------------------------------------------------------------

function showKindFields() {
  const kind = $("kind").value;
  for (const label of document.querySelectorAll("#experiment-fields [data-for]")) {
    const on = label.dataset.for.split(" ").includes(kind);
    label.hidden = !on;
    for (const c of label.querySelectorAll("input, select")) c.disabled = !on;
  }
  if (!$("run-name").dataset.touched) $("run-name").value = kind;
}

function excitationFromForm() {
  const values = readFields($("experiment-fields"));
  const kind = values.kind;
  const out = {};
  for (const key of [...COMMON_FIELDS, ...KIND_FIELDS[kind]]) if (key in values) out[key] = values[key];
  return out;
}

// The driven output's velocity chirp (empty fields are sent as null: the API names them).
function outputFromForm() {
  const number = (id) => {
    const text = $(id).value.trim();
    return text === "" ? null : Number(text);
  };
  return {
    kind: "driven",
    velocity_amplitude_rad_per_s: number("drive-amplitude"),
    f0_hz: number("drive-f0"),
    f1_hz: number("drive-f1"),
    sweep: $("drive-sweep").value,
  };
}

function showOutputFields() {
  const driven = $("output").value === "driven";
  for (const label of document.querySelectorAll("#experiment-fields [data-output]")) {
    label.hidden = !driven;
    for (const c of label.querySelectorAll("input, select")) c.disabled = !driven;
  }
  $("output-hint").hidden = !driven;
}

async function runExperiment(event) {
  event.preventDefault();
  const form = $("experiment-form");
  clearErrors(form);
  clearErrors(document);
  const body = { mode: "torque", excitation: excitationFromForm(), name: $("run-name").value };
  if ($("output").value === "driven") body.output = outputFromForm();
  $("run").disabled = true;
  try {
    const run = await api.post("/api/dynamic/runs", body);
    state.runId = run.id;
    resetLive();
    $("run-status").textContent = `run ${run.id} started (${run.n_samples} samples at ${run.rate_hz} Hz)`;
    const final = await waitForRun(run.id);
    $("run-status").textContent = runWords(final);
    await loadRuns(final.id);
    if (final.frames_stored > 64) await analyseRun(final.id);
  } catch (err) {
    showError(err, form);
  } finally {
    $("run").disabled = false;
    refreshStatus();
  }
}

function runWords(run) {
  let words = `run ${run.id} ${run.status}: ${run.frames_stored} frames stored, ${run.frames_lost} lost`;
  if (run.trip_reason) words += `; tripped (${run.trip_reason}): ${run.message}`;
  else if (run.message) words += ` (${run.message})`;
  return words;
}

async function waitForRun(id) {
  for (;;) {
    const run = await api.get(`/api/dynamic/runs/${id}`);
    if (run.status !== "running") return run;
    await new Promise((resolve) => setTimeout(resolve, 400));
  }
}

async function stopRun() {
  try {
    await api.post("/api/dynamic/stop", {});
  } catch (err) {
    showError(err);
  }
  refreshStatus();
}

// ---- live chart ------------------------------------------------------------------------

function liveLayout() {
  return baseLayout({ x: "time [s]", y: "torque [Nm]" });
}

function resetLive() {
  state.liveT0 = null;
  state.liveStarted = true;
  const traces = [
    line([], [], "set-point", { color: COLORS[7], dash: "dot" }),
    line([], [], "measured torque", { color: COLORS[0] }),
  ];
  draw($("live-plot"), traces, liveLayout());
}

function onStream(msg) {
  if (!msg || typeof msg !== "object") return;
  if (msg.type === "status") {
    showStatus(msg.status);
    return;
  }
  if (msg.type !== "frames" || !msg.frames.length) return;
  state.pending.push(...msg.frames);
  state.dropped = msg.dropped || 0;
  if (!state.flushTimer) state.flushTimer = setTimeout(flushLive, LIVE_REDRAW_MS);
}

// Frames arrive about 100 per second; the chart is redrawn a few times a second with all
// that came in between (one Plotly redraw per message would keep the page busy).
function flushLive() {
  state.flushTimer = null;
  const frames = state.pending;
  state.pending = [];
  if (!frames.length) return;
  if (!state.liveStarted) resetLive();
  if (state.liveT0 === null) state.liveT0 = frames[0].t_s;
  const t = frames.map((f) => f.t_s - state.liveT0);
  const y = [frames.map((f) => f.setpoint), frames.map((f) => f.torque_nm)];
  extend($("live-plot"), { x: [t, t], y }, [0, 1], LIVE_POINTS);
  $("stream-status").textContent = state.dropped ? `${state.dropped} display frame(s) skipped (all are stored)` : "";
}

// ---- stored runs and the analysis ------------------------------------------------------

async function loadRuns(select = null) {
  try {
    const runs = await api.get("/api/dynamic/runs");
    const sel = $("run-select");
    sel.replaceChildren();
    for (const r of runs) {
      const exc = r.excitation || {};
      const what = `${exc.kind || "samples"} · ${r.status} · ${r.frames_stored} frames`;
      const text = `#${r.id} ${r.name || exc.kind || ""} · ${what}`;
      sel.append(el("option", { value: String(r.id), text }));
    }
    if (select !== null) sel.value = String(select);
    $("analyse").disabled = runs.length === 0;
  } catch (err) {
    showError(err);
  }
}

async function analyseRun(id) {
  clearErrors(document);
  $("analysis-status").textContent = `analysing run ${id}: simulating the same experiment…`;
  $("analyse").disabled = true;
  try {
    const job = await api.post(`/api/dynamic/runs/${id}/analysis`, {});
    const final = await waitForJob(job.progress_url, {
      onProgress: (p) => {
        $("analysis-status").textContent = `analysing run ${id}: ${Math.round(100 * p)} %`;
      },
    });
    const record = await api.get(job.url);
    if (record.status !== "done") {
      const message = (record.error && record.error.message) || (final.error && final.error.message) || record.status;
      throw new Error(`The analysis of run ${id} ended ${record.status}: ${message}`);
    }
    state.analysis = record.result;
    state.analysedRun = id;
    showAnalysis(record.result);
    $("analysis-status").textContent = `run ${id} analysed`;
  } catch (err) {
    $("analysis-status").textContent = "";
    showError(err);
  } finally {
    $("analyse").disabled = false;
  }
}

function num(v, digits = 4) {
  return v === null || v === undefined ? "–" : fmt(v, digits);
}

function showAnalysis(result) {
  const a = result.analysis || {};
  const m = a.measured;
  const s = a.simulated;
  const c = a.comparison || {};
  $("bw-measured").textContent = m ? num(m.bandwidth_hz) : "–";
  $("bw-simulated").textContent = s ? num(s.bandwidth_hz) : "–";
  $("bw-error").textContent = num(c.bandwidth_error_pct, 3);
  $("bw-phase").textContent = m ? num(m.phase_at_bandwidth_deg, 3) : "–";
  if (m && m.bandwidth_hz) {
    const pct = Math.round(100 * m.confidence);
    const interval = `${num(m.bandwidth_low_hz)} .. ${num(m.bandwidth_high_hz)} Hz`;
    const phase = `phase ± ${num(m.phase_halfwidth_deg, 2)} deg`;
    const averages = `${num(m.averages, 3)} averages of ${m.segment_samples} samples, ${m.window} window`;
    let inside = "";
    if (c.bandwidth_within_interval === true) inside = " The simulated bandwidth lies inside the interval.";
    if (c.bandwidth_within_interval === false) inside = " The simulated bandwidth lies outside the interval.";
    $("bw-detail").textContent =
      `${pct} % interval of the measured bandwidth: ${interval} (${phase}); ${averages}; ` +
      `bins with coherence below ${m.min_coherence} are left out.${inside}`;
  } else if (a.step) {
    const st = a.step;
    const ss = a.simulated_step || {};
    const ms = (v) => num(v === null || v === undefined ? null : v * 1e3, 3);
    $("bw-detail").textContent =
      `Step: rise ${ms(st.rise_time_s)} ms (simulated ${ms(ss.rise_time_s)}), ` +
      `settling ${ms(st.settling_time_s)} ms (simulated ${ms(ss.settling_time_s)}), ` +
      `overshoot ${num(st.overshoot_pct, 3)} % (simulated ${num(ss.overshoot_pct, 3)}).`;
  } else {
    $("bw-detail").textContent = "";
  }
  const tr = result.transparency;
  $("transparency").textContent = tr
    ? `Transparency (driven output, speed ${num(tr.output_velocity_rms_rad_per_s, 3)} rad/s rms): ` +
      `interaction torque ${num(tr.interaction_torque_rms_nm, 3)} Nm rms ` +
      "(measured minus the locked-output prediction)."
    : "";
  drawBode(m, s);
  drawTime(result.series);
  const notes = $("analysis-notes");
  const lines = [...(result.notes || []), result.alignment].filter(Boolean);
  notes.replaceChildren(...lines.map((n) => el("li", { text: n })));
  showIdentification(result.identification, result.truth);
}

function drawBode(m, s) {
  const node = $("bode-plot");
  if (!m) {
    placeholder(node, "a step has no frequency response: see the step metrics above");
    return;
  }
  const traces = [
    line(m.frequency_hz, m.magnitude_low_db, "measured, interval", {
      color: COLORS[0],
      width: 0,
      extra: { showlegend: false, hoverinfo: "skip" },
    }),
    line(m.frequency_hz, m.magnitude_high_db, "measured, 95 % interval", {
      color: COLORS[0],
      width: 0,
      extra: { fill: "tonexty", fillcolor: "rgba(31,111,235,0.15)", hoverinfo: "skip" },
    }),
    line(m.frequency_hz, m.magnitude_db, "measured", { color: COLORS[0] }),
    line(m.frequency_hz, m.phase_deg, "measured phase", { color: COLORS[0], yaxis: "y2", extra: NO_LEGEND }),
    line(m.frequency_hz, m.coherence, "coherence", { color: COLORS[7], dash: "dot", width: 1, yaxis: "y3" }),
  ];
  if (s) {
    traces.push(line(s.frequency_hz, s.magnitude_db, "simulated", { color: COLORS[1], dash: "dash" }));
    traces.push(line(s.frequency_hz, s.phase_deg, "simulated phase", { ...SIMULATED, yaxis: "y2", extra: NO_LEGEND }));
  }
  const layout = baseLayout({
    x: "frequency [Hz]",
    y: "gain [dB]",
    extra: {
      xaxis: { type: "log", anchor: "y2", title: { text: "frequency [Hz]" }, gridcolor: "#e6eaee", automargin: true },
      margin: { l: 60, r: 60, t: 14, b: 46 },
      yaxis: { title: { text: "gain τ/τ_ref [dB]" }, domain: [0.45, 1], gridcolor: "#e6eaee", automargin: true },
      yaxis2: { title: { text: "phase [deg]" }, domain: [0, 0.38], gridcolor: "#e6eaee", automargin: true },
      yaxis3: { title: { text: "coherence" }, overlaying: "y", side: "right", range: [0, 1.05], showgrid: false },
      shapes: bandwidthMarks(m, s),
    },
  });
  draw(node, traces, layout);
}

function bandwidthMarks(m, s) {
  const marks = [];
  const mark = (x, color) => ({
    type: "line",
    xref: "x",
    yref: "paper",
    x0: x,
    x1: x,
    y0: 0,
    y1: 1,
    line: { color, width: 1, dash: "dot" },
  });
  if (m && m.bandwidth_hz) marks.push(mark(m.bandwidth_hz, COLORS[0]));
  if (s && s.bandwidth_hz) marks.push(mark(s.bandwidth_hz, COLORS[1]));
  return marks;
}

function drawTime(series) {
  const node = $("time-plot");
  if (!series) return;
  const traces = [
    line(series.time_s, series.setpoint_nm, "set-point", { color: COLORS[7], dash: "dot", width: 1 }),
    line(series.time_s, series.torque_nm, "measured torque", { color: COLORS[0], width: 1 }),
  ];
  if (series.simulated_torque_nm) {
    const look = { color: COLORS[1], width: 1, dash: "dash" };
    traces.push(line(series.time_s, series.simulated_torque_nm, "simulated torque", look));
  }
  draw(node, traces, baseLayout({ x: "time [s]", y: "torque [Nm]" }));
}

function showIdentification(idn, truth) {
  const body = $("identification-table").querySelector("tbody");
  body.replaceChildren();
  if (!idn) {
    $("identification-summary").textContent = "No identification (see the notes).";
    $("save-plant").disabled = true;
    return;
  }
  $("save-plant").disabled = false;
  const t = truth || {};
  const m = idn.motor;
  const n2 = idn.gear_ratio * idn.gear_ratio;
  const rows = [
    ["reflected inertia J at the motor [kg·m²]", m.inertia_kg_m2, t.inertia_kg_m2],
    ["reflected inertia J / n² at the output [kg·m²]", idn.output_side_inertia_kg_m2, t.inertia_kg_m2 / n2],
    ["viscous damping c at the motor [N·m·s/rad]", m.viscous_damping_nms_per_rad, null],
    ["Coulomb friction at the motor [N·m]", m.coulomb_friction_nm, t.coulomb_friction_nm],
    ["delay, current to torque [s]", m.delay_s, null],
  ];
  for (const [label, est, truthValue] of rows) {
    body.append(
      el(
        "tr",
        {},
        el("td", { text: label }),
        el("td", { class: "num", text: num(est.value) }),
        el("td", { class: "num", text: num(est.std, 2) }),
        el("td", { class: "num", text: num(truthValue) }),
      ),
    );
  }
  const errs = [];
  if (t.inertia_error_pct !== undefined) errs.push(`inertia ${num(t.inertia_error_pct, 3)} %`);
  if (t.stiffness_max_error_pct !== undefined) {
    errs.push(`stiffness at most ${num(t.stiffness_max_error_pct, 3)} % over the measured deflections`);
  }
  const against = errs.length ? ` Against the emulator's truth: ${errs.join(", ")}.` : "";
  const idNotes = idn.notes.length ? ` ${idn.notes.join(" ")}` : "";
  $("identification-summary").textContent = idn.summary + against + idNotes;
  const curve = idn.spring.curve;
  const traces = [
    line(curve.deflection_rad, curve.stiffness_nm_per_rad, "identified", { color: COLORS[0] }),
    line(
      curve.deflection_rad,
      curve.stiffness_nm_per_rad.map((k, i) => k + 2 * curve.stiffness_std_nm_per_rad[i]),
      "± 2σ",
      { color: COLORS[0], dash: "dot", width: 1 },
    ),
    line(
      curve.deflection_rad,
      curve.stiffness_nm_per_rad.map((k, i) => k - 2 * curve.stiffness_std_nm_per_rad[i]),
      "",
      { color: COLORS[0], dash: "dot", width: 1, extra: { showlegend: false } },
    ),
  ];
  if (t.stiffness_deflection_rad) {
    const look = { color: COLORS[2], dash: "dash" };
    traces.push(line(t.stiffness_deflection_rad, t.stiffness_true_nm_per_rad, "emulator's truth", look));
  }
  draw($("stiffness-plot"), traces, baseLayout({ x: "deflection [rad]", y: "stiffness [N·m/rad]" }));
}

async function savePlant(event) {
  event.preventDefault();
  const form = $("save-form");
  clearErrors(form);
  if (!state.analysedRun) return;
  const body = readFields(form);
  $("save-plant").disabled = true;
  try {
    const out = await api.post(`/api/dynamic/runs/${state.analysedRun}/identify`, body);
    const where = "the Control and Simulation pages list it under saved plant parameters";
    $("save-status").textContent = `saved as plant parameter set #${out.saved.id} “${out.saved.name}”: ${where}.`;
  } catch (err) {
    if (err.status === 409) err.message = `${err.message} Choose another name.`;
    showError(err, form);
  } finally {
    $("save-plant").disabled = false;
  }
}

// ---- wiring ----------------------------------------------------------------------------

$("kind").addEventListener("change", showKindFields);
$("run-name").addEventListener("input", () => {
  $("run-name").dataset.touched = "1";
});
$("output").addEventListener("change", showOutputFields);
$("experiment-form").addEventListener("submit", runExperiment);
$("stop").addEventListener("click", stopRun);
$("connect").addEventListener("click", async () => {
  clearErrors(document);
  try {
    showStatus(await api.post("/api/dynamic/connect", { port: "emulator" }));
  } catch (err) {
    showError(err);
  }
});
$("disconnect").addEventListener("click", async () => {
  try {
    showStatus(await api.post("/api/dynamic/disconnect", {}));
  } catch (err) {
    showError(err);
  }
});
$("analyse").addEventListener("click", () => {
  const id = Number($("run-select").value);
  if (id) analyseRun(id);
});
$("save-form").addEventListener("submit", savePlant);

showKindFields();
showOutputFields();
placeholder($("live-plot"), "run an experiment: its set-point and torque appear here live");
placeholder($("bode-plot"), "the measured and simulated frequency responses appear here after a run");
showInfo("");
refreshStatus();
loadRuns();
new ReconnectingSocket("/api/dynamic/stream", {
  onMessage: onStream,
  onStatus: (st, detail) => {
    $("stream-status").textContent = st === "connected" ? "" : `live stream: ${st}${detail ? ` (${detail})` : ""}`;
  },
});
