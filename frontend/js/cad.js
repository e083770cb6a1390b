// The Design page's parts card: a 3-D preview of both printed hubs with the magnets in
// their pockets (POST /api/cad/preview, drawn with Plotly's mesh3d) and the CAD download
// (POST /api/cad: STEP, STL, DXF and the checks as a zip). The server says (GET
// /api/meta, extras.cad) whether the CAD extra magsea[cad] is installed.

import { api, download, showError } from "./api.js";
import { meta } from "./meta.js";

const HUB_COLORS = { hub_motor: "#8c9bab", hub_output: "#c9b38a" };
// magnetised counter-clockwise (+1) or clockwise (-1)
const MAGNET_COLORS = { 1: "#c0392b", "-1": "#2e6da4" };

function meshTrace(mesh, name, color, { opacity = 1, legendgroup = name, showlegend = true } = {}) {
  const v = mesh.vertices_m;
  const f = mesh.faces;
  return {
    type: "mesh3d",
    name,
    legendgroup,
    showlegend,
    x: v.map((p) => p[0] * 1e3),
    y: v.map((p) => p[1] * 1e3),
    z: v.map((p) => p[2] * 1e3),
    i: f.map((t) => t[0]),
    j: f.map((t) => t[1]),
    k: f.map((t) => t[2]),
    color,
    opacity,
    flatshading: true,
    hoverinfo: "name",
  };
}

// All magnets of one polarity as one mesh (indices offset), so the legend has two entries.
function magnetTrace(magnets, polarity) {
  const mine = magnets.filter((m) => m.polarity === polarity);
  const vertices = [];
  const faces = [];
  for (const m of mine) {
    const offset = vertices.length;
    vertices.push(...m.vertices_m);
    for (const t of m.faces) faces.push([t[0] + offset, t[1] + offset, t[2] + offset]);
  }
  const label = polarity === 1 ? "magnets, N counter-clockwise" : "magnets, N clockwise";
  return meshTrace({ vertices_m: vertices, faces }, label, MAGNET_COLORS[polarity]);
}

function partsText(parts) {
  const g = (kg) => `${(kg * 1e3).toFixed(1)} g`;
  const cm3 = (m3) => `${(m3 * 1e6).toFixed(2)} cm³`;
  const m = parts.magnets;
  return (
    `Motor-side hub ${cm3(parts.hub_motor.volume_m3)}, ${g(parts.hub_motor.mass_kg)}; ` +
    `output hub ${cm3(parts.hub_output.volume_m3)}, ${g(parts.hub_output.mass_kg)} ` +
    `(printed: solid volume × density × fill fraction); ${m.count} magnets ${g(m.mass_kg)}.`
  );
}

// An edit makes a drawn preview out of date: said, and the figure dimmed, until it is
// built again (a build takes seconds, so it is not redone on every keystroke).
export function markCadStale() {
  const plot = document.getElementById("cad-plot");
  const status = document.getElementById("cad-status");
  if (!plot || !status || !plot.dataset.traces) return;
  plot.classList.add("stale");
  status.textContent = "out of date: the design changed; press Show 3-D preview again";
}

// Wire the card: ``source()`` returns the DesignSource the page evaluates.
export async function setupCad(source) {
  const previewButton = document.getElementById("cad-preview");
  const downloadButton = document.getElementById("cad-download");
  const status = document.getElementById("cad-status");
  const plot = document.getElementById("cad-plot");
  const summary = document.getElementById("cad-parts");
  if (!previewButton || !downloadButton) return;
  const info = await meta();
  const extras = info && info.extras;
  if (extras && !extras.cad) {
    previewButton.disabled = true;
    downloadButton.disabled = true;
    status.textContent = extras.cad_message || "CAD export is not installed on this server (magsea[cad]).";
    return;
  }
  previewButton.addEventListener("click", async () => {
    previewButton.disabled = true;
    status.textContent = "building the solids…";
    try {
      const body = await api.post("/api/cad/preview", source());
      const traces = body.hubs.map((h) =>
        meshTrace(h, h.name === "hub_motor" ? "motor-side hub" : "output hub", HUB_COLORS[h.name], {
          opacity: 0.45,
        }),
      );
      traces.push(magnetTrace(body.magnets, 1), magnetTrace(body.magnets, -1));
      const layout = {
        margin: { l: 0, r: 0, t: 10, b: 0 },
        scene: {
          aspectmode: "data",
          xaxis: { title: { text: "x [mm]" } },
          yaxis: { title: { text: "y [mm]" } },
          zaxis: { title: { text: "z [mm]" } },
        },
        legend: { orientation: "h" },
      };
      await Plotly.react(plot, traces, layout, { responsive: true, displaylogo: false });
      plot.dataset.traces = String(traces.length);
      plot.classList.remove("stale");
      summary.textContent = partsText(body.parts);
      status.textContent = `${body.hubs.length} hubs, ${body.magnets.length} magnets at rest`;
    } catch (err) {
      status.textContent = "not built: see the message";
      showError(err);
    } finally {
      previewButton.disabled = false;
    }
  });
  downloadButton.addEventListener("click", async () => {
    downloadButton.disabled = true;
    status.textContent = "building and checking the solids…";
    try {
      await download("/api/cad", "magsea-cad.zip", source());
      status.textContent = "downloaded magsea-cad.zip (STEP, STL, DXF, checks.json)";
    } catch (err) {
      status.textContent = "not built: see the message";
      showError(err);
    } finally {
      downloadButton.disabled = false;
    }
  });
}
