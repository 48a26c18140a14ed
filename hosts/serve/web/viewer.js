// The Vantage viewer: the scene from the server's Foxglove channels (/scene, /tf), each
// agent's model and its history over vantage.v1. Served by `vantage serve` at `/`, offline:
// three.js comes from the server too.
//
// The Foxglove side needs only subscribe and the 13-byte message header, written here: the
// @foxglove/ws-protocol package's browser build is not loadable without a bundler.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const token = params.get("token");
const base = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/`;
const url = (extra = "") => {
  const q = new URLSearchParams();
  if (token) q.set("token", token);
  for (const [k, v] of Object.entries(extra)) q.set(k, v);
  const s = q.toString();
  return s ? `${base}?${s}` : base;
};

// ---- state ----------------------------------------------------------------------------
const state = {
  models: new Map(), // model -> Map(key -> fact)
  changed: new Set(), // keys (model|s|p|o) of the last delta
  seq: 0,
  time: 0,
  past: null, // scene time shown from history, or null for live
  pastFacts: null, // model -> [facts]
  agents: new Map(), // id -> {eyes: {transform, fov}}
  picked: null,
};
window.vantageViewer = state; // read by the browser test

const keyOf = (f) => `${f.model}|${f.subject}|${f.predicate}|${f.object}`;

function banner(text) {
  const b = $("banner");
  b.textContent = text;
  b.hidden = !text;
}
function setStatus(kind, text) {
  const s = $("status");
  s.className = `status ${kind}`;
  s.textContent = text;
  s.dataset.state = kind;
}

// ---- 3D -----------------------------------------------------------------------------------
const canvas = $("scene");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0x30343b);
THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
const camera = new THREE.PerspectiveCamera(50, 1, 0.02, 200);
camera.up.set(0, 0, 1);
camera.position.set(-2.6, -2.2, 2.2);
const controls = new OrbitControls(camera, canvas);
controls.target.set(0, 0, 0.7);
controls.update();
scene3.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(2, -3, 5);
scene3.add(sun);
const grid = new THREE.GridHelper(8, 16, 0x555555, 0x444444);
grid.rotation.x = Math.PI / 2;
scene3.add(grid);
const agentCamera = new THREE.PerspectiveCamera(45, 1, 0.02, 200);
agentCamera.up.set(0, 0, 1);

const frames = new Map(); // frame id -> THREE.Matrix4 (world)
const entities = new Map(); // SceneEntity id -> {group, frame, meta}

function colorOf(c) {
  return { color: new THREE.Color(c.r, c.g, c.b), opacity: c.a, transparent: c.a < 1 };
}
function poseMatrix(p) {
  const m = new THREE.Matrix4();
  m.compose(
    new THREE.Vector3(p.position.x, p.position.y, p.position.z),
    new THREE.Quaternion(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w),
    new THREE.Vector3(1, 1, 1),
  );
  return m;
}
function place(obj, pose) {
  obj.matrixAutoUpdate = false;
  obj.matrix.copy(poseMatrix(pose));
}
function label(text, color) {
  const c = document.createElement("canvas");
  c.width = 256;
  c.height = 48;
  const g = c.getContext("2d");
  g.font = "bold 28px system-ui, sans-serif";
  g.fillStyle = `rgb(${color.r * 255},${color.g * 255},${color.b * 255})`;
  g.textAlign = "center";
  g.fillText(text, 128, 34);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c), depthTest: false }));
  sprite.scale.set(0.32, 0.06, 1);
  return sprite;
}

function buildEntity(e) {
  const group = new THREE.Group();
  group.matrixAutoUpdate = false;
  const meta = Object.fromEntries(e.metadata.map((kv) => [kv.key, kv.value]));
  const solid = (geometry, prim) => {
    const mesh = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ ...colorOf(prim.color), roughness: 0.8 }));
    place(mesh, prim.pose);
    mesh.userData.entity = meta.agent ?? e.id;
    group.add(mesh);
  };
  for (const c of e.cubes) solid(new THREE.BoxGeometry(c.size.x, c.size.y, c.size.z), c);
  for (const s of e.spheres) solid(new THREE.SphereGeometry(s.size.x / 2, 24, 16), s);
  for (const c of e.cylinders) {
    // Foxglove's cylinders stand along z, three's along y.
    const geometry = new THREE.CylinderGeometry(c.size.x / 2, c.size.x / 2, c.size.z, 24);
    geometry.rotateX(Math.PI / 2);
    solid(geometry, c);
  }
  for (const t of e.triangles) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(t.points.flatMap((p) => [p.x, p.y, p.z]), 3));
    geometry.setIndex(t.indices);
    geometry.computeVertexNormals();
    solid(geometry, t);
  }
  for (const l of e.lines) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(l.points.flatMap((p) => [p.x, p.y, p.z]), 3));
    const line = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial(colorOf(l.color)));
    place(line, l.pose);
    group.add(line);
  }
  for (const a of e.arrows) {
    const c = colorOf(a.color).color;
    const arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), a.shaft_length + a.head_length, c, a.head_length, a.head_diameter);
    place(arrow, a.pose);
    group.add(arrow);
  }
  for (const t of e.texts) {
    const sprite = label(t.text, t.color);
    sprite.position.set(t.pose.position.x, t.pose.position.y, t.pose.position.z);
    group.add(sprite);
  }
  return { group, frame: e.frame_id, meta };
}

function applySceneUpdate(update) {
  for (const d of update.deletions) {
    const ids = d.type === 1 ? [...entities.keys()] : [d.id];
    for (const id of ids) {
      const old = entities.get(id);
      if (old) scene3.remove(old.group);
      entities.delete(id);
    }
  }
  for (const e of update.entities) {
    const old = entities.get(e.id);
    if (old) scene3.remove(old.group);
    const built = buildEntity(e);
    entities.set(e.id, built);
    scene3.add(built.group);
  }
  refreshLayers();
  placeEntities();
}

function applyTransforms(tf) {
  for (const f of tf.transforms) {
    const m = new THREE.Matrix4();
    m.compose(
      new THREE.Vector3(f.translation.x, f.translation.y, f.translation.z),
      new THREE.Quaternion(f.rotation.x, f.rotation.y, f.rotation.z, f.rotation.w),
      new THREE.Vector3(1, 1, 1),
    );
    frames.set(f.child_frame_id, m);
  }
  placeEntities();
}

function placeEntities() {
  for (const e of entities.values()) {
    const m = frames.get(e.frame);
    e.group.visible = !!m && layerVisible(e.meta);
    if (m) e.group.matrix.copy(m);
  }
}

// Layers: per agent, its fields of view and attention, gaze and pointing.
const layerKinds = [
  ["eyes", "field of view"],
  ["attention", "field of attention"],
  ["gaze", "gaze"],
  ["pointing", "pointing"],
];
const layers = new Map(); // "AGENT/kind" -> checkbox
function layerKey(meta) {
  if (meta.kind === "view") return `${meta.agent}/${meta.view === "pointing" ? "pointing" : meta.view}`;
  if (meta.kind === "gaze" || meta.kind === "pointing") return `${meta.agent}/${meta.kind}`;
  return null;
}
function layerVisible(meta) {
  const key = layerKey(meta);
  return !key || !layers.has(key) || layers.get(key).checked;
}
function refreshLayers() {
  const agents = new Set([...entities.values()].filter((e) => e.meta.agent).map((e) => e.meta.agent));
  const box = $("layers");
  for (const agent of agents) {
    if ([...layers.keys()].some((k) => k.startsWith(`${agent}/`))) continue;
    for (const [kind, text] of layerKinds) {
      const id = `layer-${agent}-${kind}`;
      const l = document.createElement("label");
      const cb = document.createElement("input");
      cb.type = "checkbox";
      cb.id = id;
      cb.checked = kind !== "eyes";
      cb.addEventListener("change", placeEntities);
      l.append(cb, ` ${agent} ${text}`);
      box.append(l);
      layers.set(`${agent}/${kind}`, cb);
    }
  }
}

function resize() {
  const w = canvas.clientWidth,
    h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = agentCamera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
  }
}
function viewingAs() {
  const id = $("view-as").value;
  const frame = id && frames.get(`${id}/eyes`);
  if (!frame) return null;
  // The eyes look along +x with z up; a three camera looks along -z with y up.
  const toCamera = new THREE.Matrix4().makeBasis(new THREE.Vector3(0, -1, 0), new THREE.Vector3(0, 0, 1), new THREE.Vector3(-1, 0, 0));
  agentCamera.matrixAutoUpdate = false;
  agentCamera.matrixWorld.copy(frame).multiply(toCamera);
  agentCamera.matrixWorldInverse.copy(agentCamera.matrixWorld).invert();
  const fov = state.agents.get(id)?.eyes?.fov ?? [60, 45];
  agentCamera.fov = Math.min(fov[1], 120);
  agentCamera.aspect = canvas.clientWidth / Math.max(1, canvas.clientHeight);
  agentCamera.updateProjectionMatrix();
  return agentCamera;
}
function render() {
  resize();
  const cam = viewingAs();
  // The viewer's own head would fill the picture: hide its body while looking through it.
  const as = $("view-as").value;
  for (const e of entities.values()) if (e.meta.agent === as && e.meta.part) e.group.visible = !cam && !!frames.get(e.frame);
  renderer.render(scene3, cam ?? camera);
  requestAnimationFrame(render);
}
requestAnimationFrame(render);

// Where a world point is on the page (for tests and tools).
state.project = ([x, y, z]) => {
  const v = new THREE.Vector3(x, y, z).project(viewingAs() ?? camera);
  const r = canvas.getBoundingClientRect();
  return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
};

// Click an object: its facts in every model, and what hides it from whom.
const raycaster = new THREE.Raycaster();
canvas.addEventListener("click", (ev) => {
  const r = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, viewingAs() ?? camera);
  const hit = raycaster.intersectObjects([...entities.values()].filter((e) => e.group.visible).map((e) => e.group), true)
    .find((h) => h.object.userData.entity);
  pick(hit ? hit.object.userData.entity : null);
});
function pick(id) {
  state.picked = id;
  renderPicked();
}
function renderPicked() {
  const box = $("picked");
  const id = state.picked;
  box.hidden = !id;
  if (!id) return;
  box.replaceChildren();
  const h = document.createElement("h2");
  h.textContent = id;
  box.append(h);
  const lines = [];
  for (const [model, facts] of shownModels())
    for (const f of facts) if (f.subject === id || f.object === id) lines.push(`[${model}] ${f.subject} ${f.predicate} ${f.object}`);
  for (const [model, facts] of shownModels())
    for (const f of facts)
      if (f.subject === id && f.predicate === "isVisible" && f.object === "false") {
        const m = f.measurement ?? {};
        const why = m.reason === "occluded" ? `hidden by ${(m.occluders ?? []).join(", ") || "?"}` : m.reason === "out_of_field" ? "out of the field of view" : m.reason ?? "";
        lines.push(`${model} cannot see ${id}: ${why} (ratio ${Number(m.ratio ?? 0).toFixed(2)})`);
      }
  for (const [model, facts] of shownModels())
    for (const f of facts)
      if (f.subject === id && f.predicate === "isReachable") {
        const m = f.measurement ?? {};
        const how = f.object === "true" ? `with ${m.end_effector ?? "a hand"}` : f.object === "false+" ? `only in postures that collide with ${(m.blockers ?? []).join(", ") || "something"}` : "too far";
        lines.push(`${model} ${f.object === "true" ? "can" : "cannot"} reach ${id}: ${how} (${Number(m.distance ?? 0).toFixed(2)} m)`);
      }
  const ul = document.createElement("ul");
  for (const l of lines) {
    const li = document.createElement("li");
    li.textContent = l;
    ul.append(li);
  }
  box.append(ul);
}

// ---- facts tables ---------------------------------------------------------------------
function shownModels() {
  if (state.past !== null && state.pastFacts) return state.pastFacts;
  return new Map([...state.models].map(([m, facts]) => [m, [...facts.values()]]));
}
function measurementText(m) {
  return Object.entries(m ?? {})
    .map(([k, v]) => `${k}=${Array.isArray(v) ? `[${v.join(",")}]` : typeof v === "number" ? +v.toFixed(3) : v}`)
    .join(" ");
}
function renderTables() {
  const filter = $("filter").value.trim().toLowerCase();
  const root = $("tables");
  root.replaceChildren();
  for (const [model, facts] of [...shownModels()].sort(([a], [b]) => a.localeCompare(b))) {
    const h = document.createElement("h2");
    h.textContent = `${model}'s model${state.past !== null ? ` at t = ${state.past}` : ""}`;
    const table = document.createElement("table");
    table.dataset.model = model;
    table.innerHTML = "<thead><tr><th>subject</th><th>predicate</th><th>object</th><th>measurement</th><th>since</th><th>source</th></tr></thead>";
    const body = document.createElement("tbody");
    const sorted = [...facts].sort((a, b) => keyOf(a).localeCompare(keyOf(b)));
    for (const f of sorted) {
      const text = `${f.subject} ${f.predicate} ${f.object}`.toLowerCase();
      if (filter && !text.includes(filter)) continue;
      const tr = document.createElement("tr");
      tr.dataset.fact = `${f.subject} ${f.predicate} ${f.object}`;
      if (state.past === null && state.changed.has(keyOf(f))) tr.className = "changed";
      if (state.past !== null) tr.className = "past";
      const source = f.inferred ? `rule ${f.rule}` : f.relation;
      for (const [cls, v] of [["", f.subject], ["", f.predicate], ["", f.object], ["m", measurementText(f.measurement)], ["", Number(f.since).toFixed(2)], ["", source]]) {
        const td = document.createElement("td");
        if (cls) td.className = cls;
        td.textContent = v;
        tr.append(td);
      }
      body.append(tr);
    }
    table.append(body);
    root.append(h, table);
  }
  renderPicked();
}
$("filter").addEventListener("input", renderTables);

// ---- vantage.v1 -----------------------------------------------------------------------
let vantage = null;
let nextId = 1;
const pending = new Map();
function request(message) {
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
  if (state.past === null) renderTables();
}
function applySnapshot(s) {
  state.models = new Map(Object.entries(s.models).map(([m, facts]) => [m, new Map(facts.map((f) => [keyOf(f), f]))]));
  state.seq = s.seq;
  state.time = s.time;
  updateClock();
  renderTables();
}
function updateClock() {
  $("clock").textContent = `t = ${Number(state.time).toFixed(2)}, seq ${state.seq}`;
  const t = $("timeline");
  t.max = String(state.time);
  if (state.past === null) t.value = String(state.time);
}
async function refreshAgents() {
  const s = await request({ op: "scene" });
  const select = $("view-as");
  for (const e of s.entities) {
    if (e.kind === "object") continue;
    state.agents.set(e.id, e);
    if (![...select.options].some((o) => o.value === e.id)) {
      const o = document.createElement("option");
      o.value = e.id;
      o.textContent = `as ${e.id}`;
      select.append(o);
    }
  }
}

let retry = 0;
function connectVantage() {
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
function connectFoxglove() {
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
    if (topic === "/scene") applySceneUpdate(payload);
    else if (topic === "/tf") applyTransforms(payload);
  };
  ws.onclose = () => {
    // Geometry comes again whole on the next subscription.
    setTimeout(connectFoxglove, 1000);
  };
}

// ---- the past -------------------------------------------------------------------------
const timeline = $("timeline");
let historyRequest = 0;
async function showPast(t) {
  const mine = ++historyRequest;
  const models = [...state.models.keys()];
  const answers = await Promise.all(models.map((model) => request({ op: "history", model, pattern: "?s ?p ?o", at: t })));
  if (mine !== historyRequest) return;
  state.pastFacts = new Map(answers.map((a) => [a.model, a.facts]));
  state.past = t;
  $("timeline-value").textContent = `t = ${t.toFixed(2)}`;
  $("live").disabled = false;
  renderTables();
}
timeline.addEventListener("input", () => {
  const t = Number(timeline.value);
  if (t >= Number(timeline.max)) return goLive();
  showPast(t).catch((e) => banner(`history: ${e.message}`));
});
function goLive() {
  historyRequest++;
  state.past = null;
  state.pastFacts = null;
  $("timeline-value").textContent = "live";
  $("live").disabled = true;
  timeline.value = timeline.max;
  renderTables();
}
$("live").addEventListener("click", goLive);
$("view-as").addEventListener("change", () => {
  controls.enabled = !$("view-as").value;
});

connectVantage();
connectFoxglove();
