// The payload's map layers: image footprints (one translucent path per capture, in its UAV's
// colour, in the map's world group: local metres, drawn once and moved by the view's
// transform), the gaps the images left (from the report) and the defect markers (a symbol per
// kind, placed in screen pixels, with a tooltip of kind and ΔT). New footprints are queued
// and added in one DocumentFragment per animation frame, so a burst of capture messages costs
// one DOM update. Everything is kept in WGS84 (lon, lat) and projected with the map's frame.

import { node } from "./map.js";

// as gcs.payload.report.KIND_COLOURS / KIND_LABELS
export const KIND_COLOURS = {
  hot_spot: "#d62728",
  substring: "#ff7f0e",
  hot_module: "#9467bd",
  soiling: "#8c564b",
};
export const KIND_LABELS = {
  hot_spot: "hot spot",
  substring: "substring",
  hot_module: "hot module",
  soiling: "soiling",
};

// marker outlines in pixels around (0, 0): circle, square, diamond, triangle
const SYMBOLS = {
  hot_spot: (g) => node("circle", { r: 6 }, g),
  hot_module: (g) => node("rect", { x: -5.5, y: -5.5, width: 11, height: 11 }, g),
  substring: (g) => node("polygon", { points: "0,-8 7,0 0,8 -7,0" }, g),
  soiling: (g) => node("polygon", { points: "0,-8 7.5,6 -7.5,6" }, g),
};

export function deltaText(dt) {
  return Number.isFinite(dt) ? `ΔT ${dt.toFixed(1)} K` : "ΔT ?";
}

export function findingText(f) {
  const region = f.region !== null && f.region !== undefined ? ` · region ${f.region}` : "";
  return `${KIND_LABELS[f.kind] || f.kind} · ${deltaText(f.delta_t_k)}${region}`;
}

export class PayloadLayers {
  /** `map`: the MetricMap; `tooltip`: an absolutely placed element over the map. */
  constructor(map, tooltip) {
    this.map = map;
    this.tooltip = tooltip;
    this.gGaps = node("g", { class: "gaps", "data-layer": "gaps" }, map.gPayload);
    this.gFootprints = node("g", { class: "footprints", "data-layer": "footprints" }, map.gPayload);
    this.gDefects = node("g", { class: "defects", "data-layer": "defects" }, map.gMarkers);
    this.footprints = new Map(); // key -> {ring, colour, uav, el}
    this.pending = new Set(); // keys waiting for the next frame
    this.frameRequested = false;
    this.gaps = []; // [{region, area_m2, ring}]
    this.defects = []; // [{finding, el}]
    this.selected = null;
    this.visible = { footprints: true, defects: true, gaps: true };
    map.addLayer(this);
  }

  // -- data ----------------------------------------------------------------------------
  clear() {
    this.footprints.clear();
    this.pending.clear();
    this.gFootprints.replaceChildren();
    this.setGaps([]);
    this.setFindings([]);
  }

  /** Add or update a capture's footprint (`capture.footprint`: closed [lon, lat] ring). */
  addFootprint(key, ring, colour, uav) {
    if (!Array.isArray(ring) || ring.length < 3) return;
    const old = this.footprints.get(key);
    this.footprints.set(key, { ring, colour, uav, el: old?.el || null });
    this.pending.add(key);
    if (!this.frameRequested) {
      this.frameRequested = true;
      requestAnimationFrame(() => this.flush());
    }
  }

  /** Draw the queued footprints (one fragment per frame). */
  flush() {
    this.frameRequested = false;
    const frag = document.createDocumentFragment();
    for (const key of this.pending) {
      const fp = this.footprints.get(key);
      if (!fp) continue;
      if (!fp.el) {
        fp.el = node("path", { class: "footprint", "data-testid": "footprint", "data-key": key }, frag);
      }
      fp.el.setAttribute("d", this.pathOf(fp.ring));
      fp.el.setAttribute("fill", fp.colour);
      fp.el.setAttribute("stroke", fp.colour);
      if (fp.uav) fp.el.dataset.uav = fp.uav;
    }
    this.pending.clear();
    this.gFootprints.append(frag);
  }

  /** Gaps: [{region, area_m2, geometry: GeoJSON Polygon|MultiPolygon}]. */
  setGaps(gaps) {
    this.gaps = [];
    for (const g of gaps) {
      const geom = g.geometry || {};
      const polys = geom.type === "MultiPolygon" ? geom.coordinates : geom.type === "Polygon" ? [geom.coordinates] : [];
      for (const rings of polys) this.gaps.push({ region: g.region, area_m2: g.area_m2, rings });
    }
    this.renderGaps();
  }

  /** Findings: [{id, kind, lat, lon, delta_t_k, area_m2, region}] (replaces the markers). */
  setFindings(findings) {
    this.defects = [];
    this.gDefects.replaceChildren();
    for (const f of findings) this.addFinding(f, false);
    this.renderView();
  }

  /** One finding more (or an update of one with the same id). */
  addFinding(f, render = true) {
    if (!Number.isFinite(f.lat) || !Number.isFinite(f.lon)) return;
    const known = this.defects.find((d) => d.finding.id !== undefined && d.finding.id === f.id);
    if (known) known.el.remove();
    const el = node("g", {
      class: `defect k-${f.kind}`,
      "data-testid": "defect",
      "data-kind": f.kind,
      "data-id": f.id,
      fill: KIND_COLOURS[f.kind] || "#000",
    }, this.gDefects);
    (SYMBOLS[f.kind] || SYMBOLS.hot_spot)(el);
    node("title", {}, el, findingText(f));
    el.addEventListener("pointerenter", () => this.showTip(f, el));
    el.addEventListener("pointerleave", () => this.hideTip());
    if (known) known.el = el;
    else this.defects.push({ finding: f, el });
    if (known) known.finding = f;
    if (render) this.placeDefect(known || this.defects.at(-1));
  }

  /** Highlight one finding (by id) and centre the map on it. */
  select(id) {
    this.selected = id;
    for (const d of this.defects) d.el.classList.toggle("selected", d.finding.id === id);
    const d = this.defects.find((x) => x.finding.id === id);
    if (d) this.map.zoomTo([d.finding.lon, d.finding.lat], 12);
  }

  setVisible(layer, on) {
    this.visible[layer] = on;
    const g = { footprints: this.gFootprints, defects: this.gDefects, gaps: this.gGaps }[layer];
    if (g) g.style.display = on ? "" : "none";
    if (layer === "defects" && !on) this.hideTip();
  }

  // -- drawing (MetricMap layer interface) ---------------------------------------------
  pathOf(ring) {
    let d = "";
    for (let i = 0; i < ring.length; i++) {
      const [x, y] = this.map.frame.toLocal(ring[i][0], ring[i][1]);
      d += `${i ? "L" : "M"}${x.toFixed(2)},${y.toFixed(2)}`;
    }
    return `${d}Z`;
  }

  /** The frame changed: every footprint and gap again (in one go). */
  renderData() {
    if (!this.footprints) return; // called by addLayer before the constructor ended
    for (const key of this.footprints.keys()) this.pending.add(key);
    if (this.pending.size) this.flush();
    this.renderGaps();
  }

  renderGaps() {
    this.gGaps.replaceChildren();
    for (const g of this.gaps) {
      const d = g.rings.map((r) => this.pathOf(r)).join("");
      const title = `gap in region ${g.region}: ${Number.isFinite(g.area_m2) ? g.area_m2.toFixed(1) : "?"} m²`;
      const el = node("path", { d, class: "gap", "data-testid": "gap", "data-region": g.region, "fill-rule": "evenodd" }, this.gGaps);
      node("title", {}, el, title);
    }
  }

  placeDefect(d) {
    const [px, py] = this.map.lonLatToPixel([d.finding.lon, d.finding.lat]);
    d.el.setAttribute("transform", `translate(${px.toFixed(1)} ${py.toFixed(1)})`);
  }

  /** After a pan/zoom: the markers move (same elements, so hover and clicks are kept). */
  renderView() {
    if (!this.defects) return;
    for (const d of this.defects) this.placeDefect(d);
    if (this.tipFor) this.showTip(this.tipFor.finding, this.tipFor.el);
  }

  showTip(f, el) {
    if (!this.tooltip) return;
    this.tipFor = { finding: f, el };
    const [px, py] = this.map.lonLatToPixel([f.lon, f.lat]);
    const t = this.tooltip;
    t.textContent = `${findingText(f)} · ${f.lat.toFixed(6)}, ${f.lon.toFixed(6)}`;
    t.style.left = `${Math.round(px + 10)}px`;
    t.style.top = `${Math.round(py + 10)}px`;
    t.hidden = false;
  }

  hideTip() {
    this.tipFor = null;
    if (this.tooltip) this.tooltip.hidden = true;
  }
}
