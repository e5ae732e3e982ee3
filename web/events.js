// The events list, newest first, from GET /api/events and the WebSocket's event frames.

const MAX_EVENTS = 300;

function summary(detail) {
  if (detail === null || detail === undefined) return "";
  if (typeof detail !== "object") return String(detail);
  return Object.entries(detail)
    .map(([k, v]) => `${k}=${typeof v === "object" ? JSON.stringify(v) : v}`)
    .join(" ");
}

export class EventList {
  constructor(ol) {
    this.ol = ol;
    this.byId = new Map();
  }

  /** The highest event id seen (for `GET /api/events?since=`). */
  get lastId() {
    let m = 0;
    for (const id of this.byId.keys()) m = Math.max(m, id);
    return m;
  }

  add(events) {
    let changed = false;
    for (const e of events) {
      if (!e || e.id === undefined || this.byId.has(e.id)) continue;
      this.byId.set(e.id, e);
      changed = true;
    }
    if (!changed) return;
    if (this.byId.size > MAX_EVENTS) {
      const keep = [...this.byId.keys()].sort((a, b) => b - a).slice(0, MAX_EVENTS);
      this.byId = new Map(keep.map((id) => [id, this.byId.get(id)]));
    }
    this.render();
  }

  render() {
    const items = [...this.byId.values()].sort((a, b) => b.id - a.id);
    this.ol.replaceChildren();
    for (const e of items) {
      const li = document.createElement("li");
      li.setAttribute("data-testid", "event");
      li.dataset.kind = e.kind;
      li.dataset.id = e.id;
      const time = document.createElement("time");
      const t = e.time ? new Date(e.time) : null;
      time.textContent = t && !Number.isNaN(t.getTime()) ? t.toLocaleTimeString() : "";
      time.dateTime = e.time || "";
      const kind = document.createElement("strong");
      kind.textContent = e.kind;
      const who = [e.system ? `#${e.system}` : "", e.mission_id ? `mission ${e.mission_id}` : ""]
        .filter(Boolean)
        .join(" ");
      const rest = document.createElement("span");
      rest.textContent = ` ${who} ${summary(e.detail)}`;
      li.append(time, " ", kind, rest);
      this.ol.append(li);
    }
  }
}
