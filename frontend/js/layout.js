// The shared page frame: header, navigation, server health, page banners.
// Every page module imports this first; it marks the current page in the navigation.

import { api } from "./api.js";

const PAGES = [
  ["/", "Overview"],
  ["/design.html", "Design"],
  ["/magnets.html", "Magnets"],
  ["/sweeps.html", "Sweeps"],
  ["/control.html", "Control"],
  ["/simulation.html", "Simulation"],
  ["/bench.html", "Bench"],
  ["/sessions.html", "Sessions"],
];

function currentPath() {
  const path = location.pathname;
  return path === "/index.html" ? "/" : path;
}

export function mountLayout() {
  const header = document.createElement("header");
  header.className = "site-header";
  const brand = document.createElement("a");
  brand.className = "brand";
  brand.href = "/";
  brand.textContent = "magsea studio";
  const nav = document.createElement("nav");
  nav.setAttribute("aria-label", "Pages");
  for (const [href, label] of PAGES) {
    const a = document.createElement("a");
    a.href = href;
    a.textContent = label;
    if (href === currentPath()) a.setAttribute("aria-current", "page");
    nav.appendChild(a);
  }
  const health = document.createElement("span");
  health.className = "health";
  health.id = "health";
  health.textContent = "server: …";
  header.append(brand, nav, health);
  document.body.prepend(header);
  checkHealth(health);
}

async function checkHealth(el) {
  try {
    const h = await api.get("/api/health");
    const version = h.version ? ` ${h.version}` : "";
    el.textContent = `server: ${h.status || "ok"}${version}`;
  } catch (err) {
    el.textContent = "server unreachable";
    el.title = err.message;
  }
}

mountLayout();
