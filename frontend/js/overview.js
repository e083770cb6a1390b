// Overview page: links to every page with a short count of what is stored.

import "./layout.js";
import { api } from "./api.js";

function count(list) {
  if (Array.isArray(list)) return list.length;
  if (list && Array.isArray(list.items)) return list.total ?? list.items.length;
  return null;
}

async function show(key, path, label) {
  const slot = document.querySelector(`[data-count="${key}"]`);
  try {
    const n = count(await api.get(path));
    if (n !== null) slot.textContent = `${n} ${label}`;
  } catch (err) {
    slot.textContent = err.message;
  }
}

async function bench() {
  const slot = document.querySelector('[data-count="bench"]');
  try {
    const status = await api.get("/api/bench/status");
    slot.textContent = status.connected ? `connected to ${status.port || "the emulator"}` : "not connected";
  } catch (err) {
    slot.textContent = err.message;
  }
}

show("designs", "/api/designs", "saved designs");
show("magnets", "/api/magnets", "force-curve datasets");
show("sessions", "/api/sessions", "stored sessions");
bench();
