// The shared page frame: header, navigation, server health, page banners.
// Every page module imports this first; it marks the current page in the navigation.

import { api, apiToken, setApiToken } from "./api.js";
import { relabel, setUnitPrefs, unitPrefs } from "./units.js";

const PAGES = [
  ["/", "Overview"],
  ["/design.html", "Design"],
  ["/magnets.html", "Magnets"],
  ["/sweeps.html", "Sweeps"],
  ["/optimize.html", "Optimise"],
  ["/control.html", "Control"],
  ["/simulation.html", "Simulation"],
  ["/bench.html", "Bench"],
  ["/dynamic.html", "Dynamic"],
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
  header.append(brand, nav, health, unitsControl(), tokenControl());
  document.body.prepend(header);
  // Keyboard users skip the navigation: the first Tab lands here.
  const main = document.querySelector("main");
  if (main) {
    main.id = main.id || "content";
    main.tabIndex = -1;
    const skip = document.createElement("a");
    skip.className = "skip-link";
    skip.href = `#${main.id}`;
    skip.textContent = "Skip to the content";
    skip.addEventListener("click", (event) => {
      event.preventDefault();
      main.focus();
    });
    document.body.prepend(skip);
  }
  relabel();
  // Scrolling tables can be reached and scrolled with the keyboard.
  for (const box of document.querySelectorAll(".table-scroll")) box.tabIndex = 0;
  checkHealth(health);
}

// Display units, kept per user in this browser: lengths mm | in, forces N | lbf.
function unitsControl() {
  const box = document.createElement("span");
  box.className = "units";
  const prefs = unitPrefs();
  const make = (id, label, options, value, key) => {
    const select = document.createElement("select");
    select.id = id;
    select.setAttribute("aria-label", label);
    for (const [v, text] of options) {
      const o = document.createElement("option");
      o.value = v;
      o.textContent = text;
      select.append(o);
    }
    select.value = value;
    select.addEventListener("change", () => setUnitPrefs({ [key]: select.value }));
    return select;
  };
  box.append(
    make(
      "units-length",
      "Length unit",
      [
        ["mm", "mm"],
        ["in", "in"],
      ],
      prefs.length,
      "length",
    ),
    make(
      "units-force",
      "Force and torque unit",
      [
        ["N", "N, Nm"],
        ["lbf", "lbf, lbf·in"],
      ],
      prefs.force,
      "force",
    ),
  );
  return box;
}

// A server started with an API token refuses changes without it: the token is entered
// here once and kept in this browser.
function tokenControl() {
  const box = document.createElement("details");
  box.className = "token";
  box.id = "token-box";
  const summary = document.createElement("summary");
  summary.textContent = apiToken() ? "API token ✓" : "API token";
  const input = document.createElement("input");
  input.type = "password";
  input.id = "api-token";
  input.autocomplete = "off";
  input.setAttribute("aria-label", "API token");
  input.value = apiToken();
  const save = document.createElement("button");
  save.type = "button";
  save.id = "api-token-save";
  save.textContent = "Use";
  save.addEventListener("click", () => {
    setApiToken(input.value.trim());
    summary.textContent = apiToken() ? "API token ✓" : "API token";
    box.open = false;
  });
  box.append(summary, input, save);
  document.addEventListener("magsea:unauthorized", () => {
    box.open = true;
    summary.textContent = "API token needed";
  });
  return box;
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
