// The viewer's state (the models as this page holds them, the time shown, the agents) and
// the page's status line and banner, shared by its modules.

export const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const token = params.get("token");
const base = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/`;
export const url = (extra = "") => {
  const q = new URLSearchParams();
  if (token) q.set("token", token);
  for (const [k, v] of Object.entries(extra)) q.set(k, v);
  const s = q.toString();
  return s ? `${base}?${s}` : base;
};

// ---- state ----------------------------------------------------------------------------
export const state = {
  models: new Map(), // model -> Map(key -> fact)
  changed: new Set(), // keys (model|s|p|o) of the last delta
  seq: 0,
  time: 0,
  past: null, // scene time shown from history, or null for live
  pastFacts: null, // model -> [facts]
  agents: new Map(), // id -> {eyes: {transform, fov}}
  picked: null,
  inset: null, // {left, top, width, height} of the agent's view on the page, while viewing as one
};
window.vantageViewer = state; // read by the browser test

export const keyOf = (f) => `${f.model}|${f.subject}|${f.predicate}|${f.object}`;

export function banner(text) {
  const b = $("banner");
  b.textContent = text;
  b.hidden = !text;
}
export function setStatus(kind, text) {
  const s = $("status");
  s.className = `status ${kind}`;
  s.textContent = text;
  s.dataset.state = kind;
}
