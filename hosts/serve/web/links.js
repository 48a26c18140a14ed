// The viewer's two connections to the server: vantage.v1 (the models, kept by deltas,
// resumed after a drop; requests) and foxglove.websocket.v1 (/scene and /tf). What they
// receive goes to the hooks the page sets (setHooks).
import { $, banner, keyOf, setStatus, state, url } from "./viewer_state.js";

// What the page does with what arrives: the facts changed, a scene update, transforms.
let hooks = { factsChanged: () => {}, sceneUpdate: () => {}, transforms: () => {} };
export function setHooks(h) {
  hooks = { ...hooks, ...h };
}

let vantage = null;
let nextId = 1;
const pending = new Map();
export function request(message) {
  const id = `v${nextId++}`;
  return new Promise((resolve, reject) => {
    pending.set(id, { resolve, reject });
    vantage.send(JSON.stringify({ ...message, id }));
  });
}
function applyDelta(d) {
  if (d.seq <= state.seq && state.seq !== 0) return; // already had it
  state.changed = new Set();
  for (const c of d.changes) {
    if (!state.models.has(c.model)) state.models.set(c.model, new Map());
    const facts = state.models.get(c.model);
    if (c.op === "remove") facts.delete(keyOf(c));
    else {
      const { op, ...fact } = c;
      facts.set(keyOf(fact), fact);
      state.changed.add(keyOf(fact));
    }
  }
  state.seq = d.seq;
  state.time = d.time;
  updateClock();
  if (state.past === null) {
    hooks.factsChanged();
  }
}
function applySnapshot(s) {
  state.models = new Map(Object.entries(s.models).map(([m, facts]) => [m, new Map(facts.map((f) => [keyOf(f), f]))]));
  state.seq = s.seq;
  state.time = s.time;
  updateClock();
  hooks.factsChanged();
}
export function updateClock() {
  const from = state.past !== null && state.posesFrom != null ? `; 3D as this page saw it from t = ${state.posesFrom.toFixed(2)}` : "";
  $("clock").textContent =
    state.past !== null ? `t = ${Number(state.past).toFixed(2)} (history${from})` : `t = ${Number(state.time).toFixed(2)}, seq ${state.seq}`;
  $("clock").classList.toggle("history", state.past !== null);
  const t = $("timeline");
  t.max = String(state.time);
  if (state.past === null) t.value = String(state.time);
}
async function refreshAgents() {
  const s = await request({ op: "scene" });
  for (const e of s.entities) {
    if (e.kind === "object") continue;
    state.agents.set(e.id, e);
    for (const [select, text] of [[$("view-as"), `as ${e.id}`], [$("tint"), `seen by ${e.id}`]]) {
      if ([...select.options].some((o) => o.value === e.id)) continue;
      const o = document.createElement("option");
      o.value = e.id;
      o.textContent = text;
      select.append(o);
    }
  }
}

let retry = 0;
export function connectVantage() {
  setStatus("connecting", "connecting");
  // Coming back after a drop: every delta after the last one handled, or a gap and a snapshot.
  const ws = new WebSocket(state.seq ? url({ resume_from: state.seq }) : url(), ["vantage.v1"]);
  vantage = ws;
  let first = !state.seq;
  ws.onmessage = async (ev) => {
    const m = JSON.parse(ev.data);
    if (m.id && pending.has(m.id)) {
      const p = pending.get(m.id);
      pending.delete(m.id);
      if (m.op === "error") p.reject(new Error(m.message));
      else p.resolve(m);
      if (m.op === "error") banner(`server: ${m.field ? `${m.field}: ` : ""}${m.message}`);
      return;
    }
    switch (m.op) {
      case "welcome":
        retry = 0;
        setStatus("live", "live");
        banner("");
        if (first) {
          first = false;
          applySnapshot(await request({ op: "snapshot" }));
        }
        refreshAgents();
        break;
      case "facts":
        applyDelta(m);
        // A new model is a new agent: it can be looked through.
        if ([...state.models.keys()].some((a) => !state.agents.has(a))) refreshAgents().catch(() => {});
        break;
      case "gap":
        banner(`missed updates: ${m.message}; reloaded the models`);
        break;
      case "snapshot":
        applySnapshot(m);
        break;
      case "status":
        banner(`server: ${m.message}`);
        break;
      case "error":
        banner(`server: ${m.field ? `${m.field}: ` : ""}${m.message}`);
        break;
    }
  };
  ws.onclose = () => {
    for (const p of pending.values()) p.reject(new Error("connection lost"));
    pending.clear();
    setStatus("offline", "offline, reconnecting");
    setTimeout(connectVantage, Math.min(5000, 250 * 2 ** retry++));
  };
}

// ---- foxglove.websocket.v1: /scene and /tf ---------------------------------------------
export function connectFoxglove() {
  const ws = new WebSocket(url(), ["foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  const subscriptions = new Map(); // subscription id -> topic
  let next = 1;
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") {
      const m = JSON.parse(ev.data);
      if (m.op === "advertise") {
        const wanted = m.channels.filter((c) => c.topic === "/scene" || c.topic === "/tf");
        const subs = wanted.map((c) => ({ id: next++, channelId: c.id }));
        wanted.forEach((c, i) => subscriptions.set(subs[i].id, c.topic));
        if (subs.length) ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs }));
      } else if (m.op === "status" && m.level >= 2) banner(`server: ${m.message}`);
      return;
    }
    // Message data: opcode 1, subscription id (u32 LE), timestamp (u64 LE), payload.
    const view = new DataView(ev.data);
    if (view.getUint8(0) !== 1) return;
    const topic = subscriptions.get(view.getUint32(1, true));
    const payload = JSON.parse(new TextDecoder().decode(new Uint8Array(ev.data, 13)));
    if (topic === "/scene") hooks.sceneUpdate(payload);
    else if (topic === "/tf") hooks.transforms(payload);
  };
  ws.onclose = () => {
    // Geometry comes again whole on the next subscription.
    setTimeout(connectFoxglove, 1000);
  };
}
