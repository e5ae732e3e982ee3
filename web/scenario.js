// The "New mission" form: where the scenario comes from (a file sent as multipart, pasted
// JSON/GeoJSON, polygons drawn on the map, or a bundled plant) and the planning options; it
// builds the body of POST /api/missions (docs/CONTRACTS.md section 2).
//
// Drawn regions and starts are kept in WGS84 and sent as a GeoJSON FeatureCollection whose
// `properties.origin` is the map's origin, so the plan comes back in the frame it was drawn in.

import { request } from "./api.js";

const REGION_IDS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ";

export class ScenarioForm {
  /** `map`: the MetricMap; `vehicles()`: the current vehicle objects. */
  constructor(map, vehicles) {
    this.map = map;
    this.vehicles = vehicles;
    this.source = "file";
    this.draft = { regions: [], current: [], starts: [] };
    this.$ = (id) => document.getElementById(id);
    for (const b of document.querySelectorAll(".tabs [data-source]")) {
      b.addEventListener("click", () => this.setSource(b.dataset.source));
    }
    this.$("draw-region").addEventListener("click", () => this.setTool("region"));
    this.$("draw-start").addEventListener("click", () => this.setTool("start"));
    this.$("close-region").addEventListener("click", () => this.closeRegion());
    this.$("draw-undo").addEventListener("click", () => this.undo());
    this.$("draw-clear").addEventListener("click", () => this.clear());
    this.$("starts-fleet").addEventListener("click", () => this.startsAtFleet());
    this.$("opt-camera").addEventListener("change", () => this.cameraChanged());
    this.updateDraft();
    this.cameraChanged();
    this.camerasLoaded = this.loadCameras();
  }

  /** The camera choice from GET /api/cameras (the presets the service plans with); when the
   * call fails the choice is "none" only (planning without a camera still works). The
   * select's `data-state` tells which: loaded | failed. */
  async loadCameras() {
    const sel = this.$("opt-camera");
    let cams = [];
    try {
      cams = (await request("GET", "/api/cameras", undefined, { timeoutMs: 10000 })) || [];
    } catch {
      cams = [];
    }
    const keep = sel.value;
    const none = document.createElement("option");
    none.value = "";
    none.textContent = "none";
    const opts = [none];
    for (const c of cams) {
      const o = document.createElement("option");
      o.value = c.key;
      o.textContent = `${c.name} (${c.key})`;
      const [w, h] = c.resolution || [];
      const fov = Number.isFinite(c.hfov_deg) ? `, FOV ${c.hfov_deg.toFixed(1)}° × ${c.vfov_deg.toFixed(1)}°` : "";
      o.title = `${w} × ${h} px, focal ${c.focal_mm} mm${fov}`;
      opts.push(o);
    }
    sel.replaceChildren(...opts);
    sel.value = opts.some((o) => o.value === keep) ? keep : "";
    sel.dataset.state = cams.length ? "loaded" : "failed";
    this.cameraChanged();
  }

  /** With a camera the lane width comes from it (altitude, side overlap): the field shows
   * the value the plan returned and cannot be edited; without one the overlaps do not apply. */
  cameraChanged() {
    const on = this.$("opt-camera").value !== "";
    const lane = this.$("opt-lane");
    if (on && !lane.disabled) this.laneTyped = lane.value;
    if (!on && lane.disabled) lane.value = this.laneTyped ?? "";
    if (on) lane.value = "";
    lane.disabled = on;
    lane.placeholder = on ? "from the camera" : "file's";
    lane.title = on ? "derived from the camera, altitude and side overlap (shown after Plan)" : "";
    for (const id of ["opt-side", "opt-front"]) this.$(id).disabled = !on;
    this.$("opt-lane").closest("fieldset").classList.toggle("has-camera", on);
  }

  /** After planning: the derived lane width of a camera plan into the disabled field. */
  showPlan(plan) {
    const cam = plan?.camera;
    if (cam && this.$("opt-camera").value !== "" && Number.isFinite(cam.lane_width)) {
      this.$("opt-lane").value = String(Number(cam.lane_width.toFixed(2)));
    }
  }

  setSource(source) {
    this.source = source;
    for (const b of document.querySelectorAll(".tabs [data-source]")) {
      b.classList.toggle("active", b.dataset.source === source);
      b.setAttribute("aria-selected", String(b.dataset.source === source));
    }
    for (const p of document.querySelectorAll(".source[data-pane]")) p.hidden = p.dataset.pane !== source;
    if (source !== "draw") this.setTool("pan");
  }

  setTool(tool) {
    this.tool = tool;
    this.map.setTool(tool);
    this.$("draw-region").classList.toggle("active", tool === "region");
    this.$("draw-start").classList.toggle("active", tool === "start");
    this.updateDraft();
  }

  /** A click or double-click on the map while a draw tool is on. */
  pick(kind, lonlat) {
    if (this.tool === "region") {
      if (kind === "click") this.draft.current.push(lonlat);
      else this.closeRegion(true);
    } else if (this.tool === "start" && kind === "click") {
      this.draft.starts.push({ id: `uav${this.draft.starts.length + 1}`, coord: lonlat });
    }
    this.updateDraft();
  }

  closeRegion(fromDoubleClick = false) {
    const cur = this.draft.current;
    if (fromDoubleClick) {
      // the two clicks of a double-click each added a vertex at the same spot: keep one
      const tol = 6 / this.map.view.scale; // 6 px in metres
      while (cur.length >= 2 && this.map.metresBetween(cur.at(-1), cur.at(-2)) < tol) cur.pop();
    }
    if (cur.length < 3) {
      this.status = `a region needs at least 3 corners (${cur.length} so far)`;
      this.updateDraft(false);
      return;
    }
    const id = REGION_IDS[this.draft.regions.length % REGION_IDS.length] +
      (this.draft.regions.length >= REGION_IDS.length ? String(this.draft.regions.length) : "");
    this.draft.regions.push({ id, ring: [...cur, cur[0]] });
    this.draft.current = [];
    this.updateDraft();
  }

  undo() {
    if (this.draft.current.length) this.draft.current.pop();
    else if (this.tool === "start" && this.draft.starts.length) this.draft.starts.pop();
    else if (this.draft.regions.length) this.draft.regions.pop();
    else this.draft.starts.pop();
    this.updateDraft();
  }

  clear() {
    this.draft = { regions: [], current: [], starts: [] };
    this.updateDraft();
  }

  startsAtFleet() {
    const vs = this.vehicles().filter((v) => Number.isFinite(v.lat) && Number.isFinite(v.lon));
    this.draft.starts = vs
      .sort((a, b) => a.system - b.system)
      .map((v, k) => ({ id: `uav${k + 1}`, coord: [v.lon, v.lat] }));
    this.status = vs.length ? null : "no vehicle positions known yet";
    this.updateDraft(false);
  }

  updateDraft(clearStatus = true) {
    if (clearStatus) this.status = null;
    this.map.setDraft(this.draft);
    const d = this.draft;
    const tool = { region: "drawing regions", start: "placing starts", pan: "pan/zoom" }[this.tool || "pan"];
    const text = `${d.regions.length} region(s), ${d.current.length} open corner(s), ` +
      `${d.starts.length} start(s); ${tool}`;
    this.$("draw-status").textContent = this.status ? `${text}. ${this.status}` : text;
  }

  /** The planning options from the form; empty fields are left to the service's defaults. */
  options() {
    const o = {
      pattern: this.$("opt-pattern").value,
      assigner: this.$("opt-assigner").value,
      spiral_finish: this.$("opt-finish").value,
    };
    const camera = this.$("opt-camera").value;
    const fields = [["altitude", "opt-alt"], ["speed", "opt-speed"]];
    if (!camera) fields.push(["lane_width", "opt-lane"]); // else the camera gives it
    for (const [key, id] of fields) {
      const raw = this.$(id).value.trim();
      if (raw !== "") o[key] = Number(raw);
    }
    if (camera) {
      o.camera = camera;
      const overlap = {};
      for (const [key, id] of [["side", "opt-side"], ["front", "opt-front"]]) {
        const raw = this.$(id).value.trim();
        if (raw !== "") overlap[key] = Number(raw);
      }
      if (Object.keys(overlap).length) o.overlap = overlap;
    }
    return o;
  }

  draftGeoJSON() {
    const d = this.draft;
    if (!d.regions.length) throw new Error("draw at least one region (and close it) first");
    if (!d.starts.length) throw new Error("add at least one UAV start (or use Starts at fleet)");
    const features = [
      ...d.regions.map((r) => ({
        type: "Feature",
        properties: { id: r.id, role: "region" },
        geometry: { type: "Polygon", coordinates: [r.ring] },
      })),
      ...d.starts.map((s) => ({
        type: "Feature",
        properties: { id: s.id, role: "uav" },
        geometry: { type: "Point", coordinates: s.coord },
      })),
    ];
    const o = this.map.frame.origin;
    const lane = this.options().lane_width;
    const properties = { origin: { lat: o.lat, lon: o.lon, alt: o.alt || 0 }, lane_width: lane ?? 5 };
    return { type: "FeatureCollection", properties, features };
  }

  /**
   * The request for POST /api/missions: a FormData (file upload) or a JSON object. Throws an
   * Error with a readable message when the form is not filled in.
   */
  request() {
    const options = this.options();
    const name = this.$("opt-name").value.trim() || undefined;
    if (this.source === "file") {
      const f = this.$("scenario-file").files[0];
      if (!f) throw new Error("choose a scenario file first");
      const fd = new FormData();
      fd.append("file", f, f.name);
      fd.append("options", JSON.stringify(options));
      if (name) fd.append("name", name);
      return fd;
    }
    if (this.source === "paste") {
      const text = this.$("scenario-text").value.trim();
      if (!text) throw new Error("paste a scenario (JSON or GeoJSON) first");
      let scenario;
      try {
        scenario = JSON.parse(text);
      } catch (e) {
        throw new Error(`the pasted text is not JSON: ${e.message}`);
      }
      return { name, scenario, options };
    }
    if (this.source === "draw") return { name: name || "drawn", scenario: this.draftGeoJSON(), options };
    const plant = this.$("plant").value;
    if (plant === "") throw new Error("no bundled plant to pick (the list did not load)");
    const uavs = Number(this.$("opt-uavs").value) || undefined;
    return { name, plant: Number(plant), uavs, options };
  }

  setPlants(plants) {
    const sel = this.$("plant");
    sel.replaceChildren();
    for (const p of plants) {
      const o = document.createElement("option");
      o.value = String(p.index);
      const ha = Number.isFinite(p.area_m2) ? `, ${(p.area_m2 / 1e4).toFixed(1)} ha` : "";
      o.textContent = `${p.name} (${p.regions} regions${ha})`;
      sel.append(o);
    }
  }
}
