// Fetch wrapper for the magsea REST API.
//
// Every error the API returns has the shape
//   {"error": {"code": ..., "message": ..., "field": ..., "details": ...}}
// and becomes an ApiError. showError() puts its message in words next to the form
// control the error names (data-field="outer_radius_m"), or in the page banner when
// no control on the page matches.

import { display, fieldLabel, fmt, fromSI, unitOf } from "./units.js";

export class ApiError extends Error {
  constructor({ status = 0, code = "error", message = "Request failed", field = null, details = null }) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.code = code;
    this.field = field;
    this.details = details;
  }
}

async function parseError(response) {
  let body;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  const err = body && body.error ? body.error : {};
  let message = err.message;
  if (!message) {
    message =
      response.status === 404
        ? `Not found: ${response.url.replace(location.origin, "")} (HTTP 404).`
        : `The server answered HTTP ${response.status}.`;
  }
  return new ApiError({
    status: response.status,
    code: err.code || `http_${response.status}`,
    message,
    field: err.field ?? null,
    details: err.details ?? null,
  });
}

// The API token (when the server was started with MAGSEA_API_TOKEN), kept in this
// browser's local storage and sent as a bearer token; websockets send it as ?token=.
const TOKEN_KEY = "magsea.api_token";

export function apiToken() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

export function setApiToken(token) {
  if (token) localStorage.setItem(TOKEN_KEY, token);
  else localStorage.removeItem(TOKEN_KEY);
}

export async function request(method, path, body = undefined, { raw = false } = {}) {
  const init = { method, headers: { Accept: "application/json" } };
  const token = apiToken();
  if (token) init.headers.Authorization = `Bearer ${token}`;
  if (body instanceof FormData) {
    init.body = body;
  } else if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (cause) {
    throw new ApiError({ code: "network", message: `Cannot reach the magsea server (${cause.message}).` });
  }
  if (!response.ok) {
    const err = await parseError(response);
    if (response.status === 401) document.dispatchEvent(new CustomEvent("magsea:unauthorized", { detail: err }));
    throw err;
  }
  if (raw) return response;
  if (response.status === 204) return null;
  const type = response.headers.get("content-type") || "";
  return type.includes("json") ? response.json() : response.text();
}

export const api = {
  get: (path) => request("GET", path),
  post: (path, body = {}) => request("POST", path, body),
  put: (path, body = {}) => request("PUT", path, body),
  patch: (path, body = {}) => request("PATCH", path, body),
  del: (path) => request("DELETE", path),
  upload: (path, formData) => request("POST", path, formData),
  text: async (path) => (await request("GET", path, undefined, { raw: true })).text(),
};

// ---- placing errors next to the field they concern ----

function fieldCandidates(field) {
  // "body.design.outer_radius_m" -> ["body.design.outer_radius_m", "design.outer_radius_m", "outer_radius_m"]
  if (!field) return [];
  const parts = String(field)
    .split(/[./]/)
    .filter((p) => p !== "" && p !== "body");
  const out = [];
  for (let i = 0; i < parts.length; i += 1) out.push(parts.slice(i).join("."));
  // "grid.n_arms.1" (one item of a list) falls back to the list's field, "grid.n_arms".
  let end = parts.length;
  while (end > 1 && /^\d+$/.test(parts[end - 1])) end -= 1;
  if (end < parts.length) for (let i = 0; i < end; i += 1) out.push(parts.slice(i, end).join("."));
  return out;
}

function findControl(root, field) {
  for (const name of fieldCandidates(field)) {
    const el = root.querySelector(`[data-field="${CSS.escape(name)}"]`);
    if (el) return el;
  }
  return null;
}

function errorSlotFor(control) {
  const label = control.closest(".field") || control.parentElement;
  let slot = label.querySelector(".field-error");
  if (!slot) {
    slot = document.createElement("span");
    slot.className = "field-error";
    slot.setAttribute("role", "alert");
    label.appendChild(slot);
  }
  return slot;
}

export function clearErrors(root = document) {
  for (const el of root.querySelectorAll("[aria-invalid='true']")) el.removeAttribute("aria-invalid");
  for (const el of root.querySelectorAll(".field-error")) el.textContent = "";
  const banner = bannerIn(root);
  if (banner && banner.classList.contains("error")) banner.textContent = "";
}

function bannerIn(root) {
  return (root.querySelector && root.querySelector(".banner.error")) || document.getElementById("page-error");
}

// On a form marked data-speak-labels, an API message is said in the form's words: API
// field names become the fields' labels, SI lengths and angles become mm and deg, and
// the value received is given in the field's own unit.
const NUMBER = String.raw`-?\d+(?:\.\d+)?(?:e[-+]?\d+)?`;

function speak(message, control, form) {
  let text = message;
  for (const c of form.querySelectorAll("[data-field]")) {
    const name = c.dataset.field.split(".").pop();
    const label = fieldLabel(c);
    if (!name.includes("_") || !label) continue;
    const unit = unitOf(c);
    // "inner_radius_m (0.03)" -> "“Inner radius R1” (30 mm)"
    text = text.replace(new RegExp(String.raw`(?<![\w.])(?:\w+\.)*${name}\b(?: \((${NUMBER})\))?`, "g"), (_, v) =>
      v !== undefined && unit ? `“${label}” (${fmt(fromSI(Number(v), unit), 6)} ${unit})` : `“${label}”`,
    );
  }
  const unit = unitOf(control);
  if (unit) {
    text = text.replace(
      new RegExp(`instead received (${NUMBER})(?![\\d.]* ?(?:m|rad|mm|deg)\\b)`),
      (_, v) => `instead received ${fmt(fromSI(Number(v), unit), 7)} ${unit}`,
    );
  }
  const len = display("length");
  text = text.replace(new RegExp(`(${NUMBER}) m\\b`, "g"), (_, v) => `${fmt(Number(v) * len.factor, 6)} ${len.unit}`);
  text = text.replace(new RegExp(`(${NUMBER}) rad\\b`, "g"), (_, v) => `${fmt((Number(v) * 180) / Math.PI, 6)} deg`);
  return text.replace(/^Input “/, "“");
}

function markControl(control, message) {
  control.setAttribute("aria-invalid", "true");
  const slot = errorSlotFor(control);
  const form = control.closest("[data-speak-labels]");
  if (form) {
    message = speak(message, control, form);
  } else if (control.dataset.unit && control.value !== "" && /instead received/.test(message)) {
    // The API names values in SI units; say how this field's value reads in its own unit.
    message = `${message} (SI units; entered here as ${control.value} ${control.dataset.unit})`;
  }
  slot.textContent = slot.textContent ? `${slot.textContent} ${message}` : message;
}

export function showError(err, root = document) {
  const message = err && typeof err.message === "string" ? err.message : String(err);
  const control = err && err.field ? findControl(root, err.field) : null;
  if (control) {
    markControl(control, message);
    // A validation error lists every problem; mark the other fields it names too.
    if (Array.isArray(err.details)) {
      for (const d of err.details.slice(1)) {
        const other = d && d.field ? findControl(root, d.field) : null;
        if (other && other !== control) markControl(other, d.message || "");
      }
    }
    return control;
  }
  const banner = bannerIn(root);
  if (banner) {
    banner.className = "banner error";
    banner.textContent = message;
  }
  return banner;
}

export function showInfo(message, id = "page-info") {
  const el = document.getElementById(id);
  if (el) el.textContent = message;
}

// Download a file from the API (CSV/JSON exports) keeping the server's filename; with a
// body, the file is the answer to a POST of it.
export async function download(path, fallbackName, body = undefined) {
  const response = await request(body === undefined ? "GET" : "POST", path, body, { raw: true });
  const blob = await response.blob();
  const disposition = response.headers.get("content-disposition") || "";
  const match = /filename="?([^";]+)"?/.exec(disposition);
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = match ? match[1] : fallbackName;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

export function debounce(fn, ms) {
  let timer = null;
  return (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => fn(...args), ms);
  };
}
