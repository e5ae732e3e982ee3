// Missions list and mission detail: status, progress, the plan's figures (C, CV, lower bound,
// minimum coverage, per-UAV length and share of the route), per-UAV upload state and flight
// progress. Pure rendering from the service's JSON (docs/CONTRACTS.md section 2).

import { el } from "./dom.js";

export const ACTIONS_BY_STATUS = {
  // which mission buttons make sense in which status (the service has the last word: 409)
  planning: [],
  planned: ["upload", "delete"],
  uploading: [],
  uploaded: ["upload", "start", "delete"],
  flying: ["pause", "abort"],
  paused: ["resume", "abort"],
  completed: ["upload", "delete"],
  aborted: ["upload", "delete"],
  failed: ["upload", "delete"],
};

const pct = (f, digits = 0) => (Number.isFinite(f) ? `${(f * 100).toFixed(digits)} %` : "–");
const metres = (m) => (Number.isFinite(m) ? `${m.toFixed(1)} m` : "–");

function progressBar(fraction, testid, label = null) {
  const f = Math.max(0, Math.min(1, Number(fraction) || 0));
  const wrap = el("div", { class: "progress", "data-testid": testid, "data-value": f.toFixed(3) });
  const bar = el("div", { class: "bar" });
  bar.style.width = `${(f * 100).toFixed(1)}%`;
  wrap.append(bar, el("span", { text: label ?? pct(f) }));
  return wrap;
}

/** The missions list, newest first; `onSelect(id)` on click. */
export function renderMissionList(ul, missions, selectedId, onSelect) {
  ul.replaceChildren();
  const sorted = [...missions].sort((a, b) => b.id - a.id);
  if (!sorted.length) ul.append(el("li", { class: "hint", text: "No missions yet." }));
  for (const m of sorted) {
    const li = el("li", {
      class: m.id === selectedId ? "selected" : "",
      "data-testid": "mission-item",
      "data-id": m.id,
      "data-status": m.status,
    });
    const btn = el("button", { type: "button", class: "mission-pick" });
    btn.append(
      el("span", { class: "mission-name", text: `#${m.id} ${m.name || ""}` }),
      el("span", { class: `status s-${m.status}`, text: m.status }),
    );
    const s = m.summary;
    if (s && Number.isFinite(s.cost)) {
      btn.append(el("span", { class: "hint", text: `C ${s.cost.toFixed(0)} m · ${s.uavs ?? "?"} UAVs · ${s.regions ?? "?"} regions` }));
    }
    btn.append(progressBar(m.progress, "mission-item-progress"));
    btn.addEventListener("click", () => onSelect(m.id));
    li.append(btn);
    ul.append(li);
  }
}

/** The plan's figures as a definition list. */
export function renderFigures(dl, plan) {
  dl.replaceChildren();
  if (!plan) return;
  const cov = plan.coverage ? Object.values(plan.coverage).filter(Number.isFinite) : [];
  const rows = [
    ["C (cost)", metres(plan.cost), "fig-cost"],
    ["CV", Number.isFinite(plan.cv) ? `${plan.cv.toFixed(2)} %` : "–", "fig-cv"],
    ["Lower bound", metres(plan.lower_bound), "fig-lb"],
    ["Coverage min", cov.length ? pct(Math.min(...cov), 2) : "–", "fig-coverage"],
    ["Total length", metres(plan.total_length), "fig-total"],
    ["Pattern", `${plan.pattern ?? "?"} / ${plan.assigner ?? "?"} / ${plan.spiral_finish ?? "?"}`, "fig-pattern"],
    ["Lane width", metres(plan.lane_width), "fig-lane"],
    ["Regions", `${(plan.order || []).length}`, "fig-regions"],
  ];
  const cam = plan.camera;
  if (cam && typeof cam === "object") {
    const num = (x, d, unit) => (Number.isFinite(x) ? `${x.toFixed(d)} ${unit}` : "–");
    rows.push(
      ["Camera", `${cam.name ?? "?"} at ${num(cam.altitude, 0, "m")}`, "fig-camera"],
      ["GSD", Number.isFinite(cam.gsd_m) ? `${(cam.gsd_m * 100).toFixed(2)} cm/px` : "–", "fig-gsd"],
      ["Footprint", `${num(cam.footprint_w, 1, "m")} × ${num(cam.footprint_h, 1, "m")}`, "fig-footprint"],
      ["Trigger every", num(cam.trigger_distance, 2, "m"), "fig-trigger"],
      ["Overlap", `side ${pct(cam.side_overlap)} · front ${pct(cam.front_overlap)}`, "fig-overlap"],
    );
  }
  for (const [k, v, id] of rows) dl.append(el("dt", { text: k }), el("dd", { text: v, "data-testid": id }));
}

/** Upload cell: queued / uploading k/N / verified / failed: reason. */
export function uploadText(a) {
  if (!a || !a.state) return "–";
  if (a.state === "uploading") return `uploading ${a.sent ?? 0}/${a.total ?? "?"}`;
  if (a.state === "failed") return `failed: ${a.error || "unknown reason"}`;
  return a.state;
}

/**
 * Per-UAV rows: plan length and share, the assigned vehicle (a picker before upload), upload
 * state and flight progress. `choices` are the known vehicle system ids; `picked` the
 * operator's uav -> system choice (mutated by the pickers).
 */
export function renderUavTable(tbody, detail, choices, picked) {
  tbody.replaceChildren();
  const plan = detail.plan || {};
  const total = plan.total_length || 0;
  const byUav = new Map((detail.assignments || []).map((a) => [a.uav, a]));
  const uavs = (plan.uavs || []).map((u) => u.id);
  for (const a of detail.assignments || []) if (!uavs.includes(a.uav)) uavs.push(a.uav);
  const editable = ["planned", "uploaded", "completed", "aborted", "failed"].includes(detail.status);
  for (const id of uavs) {
    const u = (plan.uavs || []).find((x) => x.id === id) || {};
    const a = byUav.get(id);
    const share = u.share && total ? (u.share[1] - u.share[0]) / total : null;
    const tr = el("tr", { "data-testid": "uav-row", "data-uav": id });
    tr.append(el("td", { text: id }));
    const shareText = share === null ? (u.waypoints?.length ? "" : " (idle)") : ` (${pct(share, 1)})`;
    tr.append(el("td", {
      text: `${metres(u.cost)}${shareText}`,
      title: `transit ${metres(u.transit)} + coverage ${metres(u.length)}`,
      "data-testid": "uav-length",
    }));
    const vcell = el("td");
    if (editable && u.waypoints?.length) {
      const sel = el("select", { "data-testid": "assign", "data-uav": id, "aria-label": `vehicle for ${id}` });
      sel.append(el("option", { value: "", text: a?.system ? `auto (#${a.system})` : "auto" }));
      for (const s of choices) sel.append(el("option", { value: String(s), text: `#${s}` }));
      sel.value = picked[id] ? String(picked[id]) : "";
      sel.addEventListener("change", () => {
        if (sel.value) picked[id] = Number(sel.value);
        else delete picked[id];
      });
      vcell.append(sel);
    } else vcell.textContent = a?.system ? `#${a.system}` : "–";
    tr.append(vcell);
    const state = a?.state || "";
    tr.append(el("td", { class: `upload u-${state}`, "data-testid": "upload-state", "data-uav": id, "data-state": state, text: uploadText(a) }));
    const p = a?.progress || {};
    const ptd = el("td");
    const label = `${pct(p.fraction)}${Number.isFinite(p.cross_track_m) ? ` · xt ${p.cross_track_m.toFixed(1)} m` : ""}`;
    ptd.append(progressBar(p.fraction, "uav-progress", label));
    if (p.status) ptd.title = p.status;
    tr.append(ptd);
    tbody.append(tr);
  }
}

/** Colour of each UAV's path (from the export), for the vehicles drawn on the map. */
export function uavColours(detail) {
  const out = {};
  for (const f of detail?.geojson?.features || []) {
    const p = f.properties || {};
    if (p.role === "path" && p.colour) out[p.uav] = p.colour;
  }
  return out;
}

export { progressBar, pct };
