// The Vantage viewer: the scene from the server's Foxglove channels (/scene, /tf), each
// agent's model and its history over vantage.v1. Served by `vantage serve` at `/`, offline:
// three.js comes from the server too.
//
// The Foxglove side needs only subscribe and the 13-byte message header, written here: the
// @foxglove/ws-protocol package's browser build is not loadable without a bundler.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { $, banner, state } from "./viewer_state.js";
import { renderTables as renderFactTables, shownModels } from "./facts_tables.js";
import { connectFoxglove, connectVantage, request, setHooks, updateClock } from "./links.js";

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
// Labels are HTML over the canvas: legible at any zoom, kept apart from each other, and, in
// an agent's view, hidden where something stands between its eyes and the thing labelled.
const labelLayer = $("labels");
const labels = new Set(); // {group, local, entity, agent, main: element, inset: element}
function makeLabel(text, color, group, local, entity, agent) {
  const css = `rgb(${Math.round(color.r * 255)},${Math.round(color.g * 255)},${Math.round(color.b * 255)})`;
  const element = (cls) => {
    const el = document.createElement("div");
    el.className = `label${agent ? " agent" : ""}${cls ? ` ${cls}` : ""}`;
    el.textContent = text;
    el.style.setProperty("--c", css);
    el.dataset.entity = entity;
    el.hidden = true;
    labelLayer.append(el);
    return el;
  };
  const l = { group, local, entity, agent, main: element(""), inset: element("inset") };
  labels.add(l);
  return l;
}
function dropLabels(built) {
  for (const l of built.labels) {
    l.main.remove();
    l.inset.remove();
    labels.delete(l);
  }
}

function buildEntity(e) {
  const group = new THREE.Group();
  group.matrixAutoUpdate = false;
  const meta = Object.fromEntries(e.metadata.map((kv) => [kv.key, kv.value]));
  const built = { id: e.id, group, frame: e.frame_id, meta, labels: [], arrows: [], meshes: [] };
  const solid = (geometry, prim) => {
    const mesh = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ ...colorOf(prim.color), roughness: 0.8 }));
    place(mesh, prim.pose);
    mesh.userData.entity = meta.agent ?? e.id;
    mesh.userData.own = mesh.material.color.clone();
    group.add(mesh);
    built.meshes.push(mesh);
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
    // An arrow points along its pose's +x: the pose goes on a holder, so that the helper keeps
    // its own rotation (from its +y to the direction given).
    const c = colorOf(a.color).color;
    const length = a.shaft_length + a.head_length;
    const holder = new THREE.Group();
    place(holder, a.pose);
    holder.add(new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), length, c, a.head_length, a.head_diameter));
    group.add(holder);
    built.arrows.push({ holder, length });
  }
  for (const t of e.texts) {
    const local = new THREE.Vector3(t.pose.position.x, t.pose.position.y, t.pose.position.z);
    built.labels.push(makeLabel(t.text, t.color, group, local, meta.agent ?? e.id, !!meta.agent));
  }
  return built;
}

function applySceneUpdate(update) {
  for (const d of update.deletions) {
    const ids = d.type === 1 ? [...entities.keys()] : [d.id];
    for (const id of ids) {
      const old = entities.get(id);
      if (old) {
        scene3.remove(old.group);
        dropLabels(old);
      }
      entities.delete(id);
    }
  }
  for (const e of update.entities) {
    const old = entities.get(e.id);
    if (old) {
      scene3.remove(old.group);
      dropLabels(old);
    }
    const built = buildEntity(e);
    entities.set(e.id, built);
    scene3.add(built.group);
  }
  refreshLayers();
  placeEntities();
  applyTint();
}

// Every pose each frame had, by scene time (the stamp /tf gives): the timeline puts the 3D
// scene back where it was, for as long as this page has been connected.
const frameHistory = new Map(); // frame id -> [{t, m}], in time order
const kFramesKept = 5000;
function applyTransforms(tf) {
  for (const f of tf.transforms) {
    const m = new THREE.Matrix4();
    m.compose(
      new THREE.Vector3(f.translation.x, f.translation.y, f.translation.z),
      new THREE.Quaternion(f.rotation.x, f.rotation.y, f.rotation.z, f.rotation.w),
      new THREE.Vector3(1, 1, 1),
    );
    frames.set(f.child_frame_id, m);
    const t = f.timestamp ? f.timestamp.sec + f.timestamp.nsec / 1e9 : state.time;
    if (!frameHistory.has(f.child_frame_id)) frameHistory.set(f.child_frame_id, []);
    const h = frameHistory.get(f.child_frame_id);
    if (h.length && h[h.length - 1].t >= t) h[h.length - 1] = { t: Math.max(t, h[h.length - 1].t), m };
    else h.push({ t, m });
    if (h.length > kFramesKept) h.splice(0, h.length - kFramesKept);
  }
  placeEntities();
}
// A frame's pose now, or at the time the timeline shows (none before it first appeared).
// Before the page's first pose of a frame (it connected later), its first pose stands in, and
// the header says from when the 3D scene is the page's own record.
function frameOf(id) {
  if (state.past === null) return frames.get(id);
  const h = frameHistory.get(id);
  if (!h || !h.length) return undefined;
  if (state.past < h[0].t) {
    state.posesFrom = Math.max(state.posesFrom ?? -Infinity, h[0].t);
    return h[0].m;
  }
  let lo = 0,
    hi = h.length - 1,
    found;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    if (h[mid].t <= state.past + 1e-9) {
      found = h[mid].m;
      lo = mid + 1;
    } else hi = mid - 1;
  }
  return found;
}

function placeEntities() {
  state.posesFrom = null;
  for (const e of entities.values()) {
    const m = frameOf(e.frame);
    e.group.visible = !!m && layerVisible(e.meta);
    if (m) e.group.matrix.copy(m);
  }
}

// Colours: each object its own (from the server), or, "seen by" an agent, what that agent's
// model says of it: seen, occluded, out of its field, or not in its model at all.
const tintColors = { seen: 0x4caf50, occluded: 0xff9800, out: 0x5c7a99, unknown: 0x3a3d42 };
function visibilityFor(agent, id) {
  const facts = shownModels().get(agent) ?? [];
  let state_ = "unknown";
  for (const f of facts) {
    if (f.subject !== id || f.predicate !== "isVisible") continue;
    if (f.object === "true") return "seen";
    state_ = f.measurement?.reason === "occluded" ? "occluded" : "out";
  }
  return state_;
}
function applyTint() {
  const agent = $("tint").value;
  for (const e of entities.values()) {
    if (e.meta.kind !== "object") continue;
    const v = agent ? visibilityFor(agent, e.id) : null;
    for (const mesh of e.meshes) mesh.material.color.copy(v ? new THREE.Color(tintColors[v]) : mesh.userData.own);
  }
  const legend = $("legend");
  legend.hidden = !agent;
  if (agent)
    legend.innerHTML = `as ${agent} sees it:` + Object.entries({ seen: "seen", occluded: "occluded", out: "out of view", unknown: "not in its model" })
      .map(([k, text]) => `<span style="background:#${tintColors[k].toString(16).padStart(6, "0")}"></span>${text}`).join("");
}
$("tint").addEventListener("change", applyTint);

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
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
  }
}
// The agent's field, horizontal and vertical, in degrees (a cone: as wide as high).
function agentField(id) {
  const fov = state.agents.get(id)?.eyes?.fov ?? [60, 45];
  return [fov[0], fov[1] ?? fov[0]];
}
// What a flat picture can show of it: past 120 degrees a perspective stretches the edges into
// nothing, so a person's 170 x 135 degrees is shown as its central 120 x 120.
const kPictureMaxDeg = 120;
function pictureField(id) {
  return agentField(id).map((d) => Math.min(d, kPictureMaxDeg));
}
// The camera at the agent's eyes, with the agent's own field and so its aspect.
function viewingAs() {
  const id = $("view-as").value;
  const frame = id && frameOf(`${id}/eyes`);
  if (!frame) return null;
  // The eyes look along +x with z up; a three camera looks along -z with y up.
  const toCamera = new THREE.Matrix4().makeBasis(new THREE.Vector3(0, -1, 0), new THREE.Vector3(0, 0, 1), new THREE.Vector3(-1, 0, 0));
  agentCamera.matrixAutoUpdate = false;
  agentCamera.matrixWorld.copy(frame).multiply(toCamera);
  agentCamera.matrixWorldInverse.copy(agentCamera.matrixWorld).invert();
  const [h, v] = pictureField(id);
  agentCamera.fov = v;
  agentCamera.aspect = Math.tan((h * Math.PI) / 360) / Math.tan((v * Math.PI) / 360);
  agentCamera.updateProjectionMatrix();
  return agentCamera;
}
// Where the agent's view goes: an inset at the bottom right, of the agent's aspect.
function insetRect(aspect) {
  const w = canvas.clientWidth,
    h = canvas.clientHeight;
  let width = Math.min(0.45 * w, 520),
    height = width / aspect;
  if (height > 0.55 * h) {
    height = 0.55 * h;
    width = height * aspect;
  }
  return { left: w - width - 10, top: h - height - 10, width, height };
}
function render() {
  resize();
  const w = canvas.clientWidth,
    h = canvas.clientHeight;
  renderer.setScissorTest(false);
  renderer.setViewport(0, 0, w, h);
  renderer.render(scene3, camera);
  placeLabels(camera, { left: 0, top: 0, width: w, height: h }, "main", false);
  const cam = viewingAs();
  const frameBox = $("inset-frame");
  if (cam) {
    const r = insetRect(cam.aspect);
    state.inset = { ...r, field: pictureField($("view-as").value) };
    // The agent's own body would fill its view: hidden while looking through its eyes.
    const as = $("view-as").value;
    const own = [...entities.values()].filter((e) => e.meta.agent === as && e.meta.part && e.group.visible);
    for (const e of own) e.group.visible = false;
    renderer.setScissorTest(true);
    renderer.setScissor(r.left, h - r.top - r.height, r.width, r.height);
    renderer.setViewport(r.left, h - r.top - r.height, r.width, r.height);
    renderer.render(scene3, cam);
    renderer.setScissorTest(false);
    placeLabels(cam, r, "inset", true);
    for (const e of own) e.group.visible = true;
    Object.assign(frameBox.style, { left: `${r.left}px`, top: `${r.top}px`, width: `${r.width}px`, height: `${r.height}px` });
    const [fh, fv] = agentField(as);
    const [ph, pv] = pictureField(as);
    $("inset-title").textContent =
      ph === fh && pv === fv ? `as ${as} sees (${fh}° x ${fv}°)` : `as ${as} sees (the central ${ph}° x ${pv}° of ${fh}° x ${fv}°)`;
    frameBox.hidden = false;
  } else {
    state.inset = null;
    frameBox.hidden = true;
    for (const l of labels) l.inset.hidden = true;
  }
  requestAnimationFrame(render);
}

// Each label at its anchor's place in @p cam's picture (the rectangle @p rect of the canvas),
// nearest first; one that would overlap a label already placed moves up, or is left out; with
// @p occlusion, one whose anchor something else hides from the camera is left out.
const raycaster = new THREE.Raycaster();
let lastOcclusion = 0;
const occluded = new Map(); // label -> hidden, recomputed a few times a second
function placeLabels(cam, rect, which, occlusion) {
  const now = performance.now();
  const recheck = occlusion && now - lastOcclusion > 150;
  if (recheck) lastOcclusion = now;
  const eye = new THREE.Vector3().setFromMatrixPosition(cam.matrixWorld);
  const items = [];
  for (const l of labels) {
    const el = l[which];
    const world = l.local.clone().applyMatrix4(l.group.matrix);
    const ndc = world.clone().project(cam);
    if (!l.group.visible || ndc.z > 1 || Math.abs(ndc.x) > 1 || Math.abs(ndc.y) > 1) {
      el.hidden = true;
      continue;
    }
    items.push({ l, el, world, distance: eye.distanceTo(world), x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height });
  }
  items.sort((a, b) => a.distance - b.distance);
  const placed = [];
  const solids = recheck ? [...entities.values()].filter((e) => e.group.visible).flatMap((e) => e.meshes) : null;
  for (const it of items) {
    if (recheck) {
      // The anchor sits above the thing: aim at the thing's own centre, below the label.
      const target = it.world.clone().sub(new THREE.Vector3(0, 0, 0.08));
      const dir = target.clone().sub(eye);
      const length = dir.length();
      raycaster.set(eye, dir.normalize());
      raycaster.far = length;
      const hit = raycaster.intersectObjects(solids, false).find((h) => h.object.userData.entity !== it.l.entity);
      occluded.set(it.l, !!hit && hit.distance < length - 0.05);
    }
    if (occlusion && occluded.get(it.l)) {
      it.el.hidden = true;
      continue;
    }
    it.el.hidden = false;
    const w = it.el.offsetWidth,
      h = it.el.offsetHeight;
    let spot = null;
    for (let k = 0; k < 4 && !spot; ++k) {
      const box = { left: it.x - w / 2, right: it.x + w / 2, top: it.y - h - k * (h + 2), bottom: it.y - k * (h + 2) };
      const clear = placed.every((p) => box.right < p.left || box.left > p.right || box.bottom < p.top || box.top > p.bottom);
      const inside = box.left >= rect.left && box.right <= rect.left + rect.width && box.top >= rect.top && box.bottom <= rect.top + rect.height;
      if (clear && inside) spot = box;
    }
    if (!spot) {
      it.el.hidden = true;
      continue;
    }
    placed.push(spot);
    it.el.style.left = `${spot.left + w / 2}px`;
    it.el.style.top = `${spot.bottom}px`;
  }
}
requestAnimationFrame(render);

// Where a world point is on the page (for tests and tools), in the free camera's picture, or
// with `inset` in the agent's view.
state.project = ([x, y, z], inset = false) => {
  const cam = inset ? viewingAs() : camera;
  const r = canvas.getBoundingClientRect();
  const box = inset ? state.inset : { left: 0, top: 0, width: r.width, height: r.height };
  const v = new THREE.Vector3(x, y, z).project(cam);
  return [r.left + box.left + ((v.x + 1) / 2) * box.width, r.top + box.top + ((1 - v.y) / 2) * box.height];
};
// What the page draws, for tests: arrows' origins and tips, objects' colours and places.
state.arrows = () =>
  [...entities.values()].flatMap((e) =>
    e.group.visible
      ? e.arrows.map((a) => {
          a.holder.updateWorldMatrix(true, false);
          const from = new THREE.Vector3().applyMatrix4(a.holder.matrixWorld);
          const tip = new THREE.Vector3(a.length, 0, 0).applyMatrix4(a.holder.matrixWorld);
          return { agent: e.meta.agent, kind: e.meta.kind, from: from.toArray(), tip: tip.toArray() };
        })
      : [],
  );
state.colorOf = (id) => entities.get(id)?.meshes[0]?.material.color.getHexString() ?? null;
state.positionOf = (id) => {
  const e = entities.get(id);
  return e && e.group.visible ? new THREE.Vector3().setFromMatrixPosition(e.group.matrix).toArray() : null;
};

// Click an object, in either picture: its facts in every model, and what hides it from whom.
canvas.addEventListener("click", (ev) => {
  const c = canvas.getBoundingClientRect();
  const x = ev.clientX - c.left,
    y = ev.clientY - c.top;
  const i = state.inset;
  const inInset = i && x >= i.left && x <= i.left + i.width && y >= i.top && y <= i.top + i.height;
  const r = inInset ? i : { left: 0, top: 0, width: c.width, height: c.height };
  const ndc = new THREE.Vector2(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1);
  raycaster.far = Infinity;
  raycaster.setFromCamera(ndc, inInset ? viewingAs() : camera);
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
  placeEntities();
  updateClock();
  renderTables();
  applyTint();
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
  placeEntities();
  updateClock();
  renderTables();
  applyTint();
}
$("live").addEventListener("click", goLive);

function renderTables() {
  renderFactTables(renderPicked);
}
$("filter").addEventListener("input", renderTables);

setHooks({
  factsChanged: () => {
    renderTables();
    applyTint();
  },
  sceneUpdate: applySceneUpdate,
  transforms: applyTransforms,
});
connectVantage();
connectFoxglove();
