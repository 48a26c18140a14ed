// The viewer in a real browser: playwright-core drives Debian's chromium (headless, WebGL
// through SwiftShader) against `vantage serve --scenario examples/paper_fig5.yaml` on an
// ephemeral loopback port. Screenshots of each state go to VANTAGE_ARTIFACTS (default
// build/test-artifacts).
import { test } from "node:test";
import assert from "node:assert/strict";
import { existsSync, mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";
import { root, startServer, vantageClient, withTimeout } from "./support.mjs";

const binary = process.env.VANTAGE_BIN ?? join(root, "build", "bin", "vantage");
const browserPath = process.env.VANTAGE_CHROMIUM ?? "/usr/bin/chromium";
const artifacts = process.env.VANTAGE_ARTIFACTS ?? join(root, "build", "test-artifacts");

// Mean and variance of the canvas's pixels, and the pixels themselves (downsampled), read in
// the page: the WebGL canvas keeps its drawing buffer.
async function canvasPixels(page) {
  return page.evaluate(() => {
    const source = document.getElementById("scene");
    const c = document.createElement("canvas");
    c.width = 160;
    c.height = 90;
    const g = c.getContext("2d");
    g.drawImage(source, 0, 0, c.width, c.height);
    const data = Array.from(g.getImageData(0, 0, c.width, c.height).data);
    const grey = [];
    for (let i = 0; i < data.length; i += 4) grey.push((data[i] + data[i + 1] + data[i + 2]) / 3);
    const mean = grey.reduce((a, b) => a + b, 0) / grey.length;
    const variance = grey.reduce((a, b) => a + (b - mean) ** 2, 0) / grey.length;
    return { grey, variance };
  });
}
const difference = (a, b) => a.grey.reduce((s, v, i) => s + Math.abs(v - b.grey[i]), 0) / a.grey.length;

// The facts a table shows, as "subject predicate object" strings.
async function tableFacts(page, model) {
  return page.$$eval(`table[data-model="${model}"] tbody tr`, (rows) => rows.map((r) => r.dataset.fact).sort());
}
const factsOf = (list) => list.map((f) => `${f.subject} ${f.predicate} ${f.object}`).sort();

// The colour of the canvas's pixel at a page point, averaged over 3 x 3 pixels.
async function pixelAt(page, [x, y]) {
  return page.evaluate(([px, py]) => {
    const source = document.getElementById("scene");
    const r = source.getBoundingClientRect();
    const scale = source.width / r.width;
    const c = document.createElement("canvas");
    c.width = 3;
    c.height = 3;
    c.getContext("2d").drawImage(source, (px - r.left) * scale - 1, (py - r.top) * scale - 1, 3, 3, 0, 0, 3, 3);
    const d = c.getContext("2d").getImageData(0, 0, 3, 3).data;
    const sum = [0, 0, 0];
    for (let i = 0; i < d.length; i += 4) for (let k = 0; k < 3; ++k) sum[k] += d[i + k] / 9;
    return sum;
  }, [x, y]);
}
// The page rectangles of the labels shown, in the free camera's picture or the agent's view.
async function labelBoxes(page, inset) {
  return page.$$eval(`#labels .label${inset ? ".inset" : ":not(.inset)"}`, (els) =>
    els.filter((e) => !e.hidden).map((e) => {
      const r = e.getBoundingClientRect();
      return { entity: e.dataset.entity, left: r.left, right: r.right, top: r.top, bottom: r.bottom, font: parseFloat(getComputedStyle(e).fontSize) };
    }),
  );
}
const overlap = (a, b) => !(a.right <= b.left || b.right <= a.left || a.bottom <= b.top || b.bottom <= a.top);
const distance2 = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);

// Bounded, and generous: SwiftShader draws on the CPU, which the other tests share.
async function until(condition, what, ms = 30000) {
  return withTimeout(
    (async () => {
      for (;;) {
        if (await condition()) return;
        await new Promise((r) => setTimeout(r, 50));
      }
    })(),
    ms,
    what,
  );
}

test("the viewer shows the scene, every model, updates, an agent's view and the past", { skip: !existsSync(browserPath) && `no browser at ${browserPath}` }, async (t) => {
  mkdirSync(artifacts, { recursive: true });
  const server = await startServer(binary, ["--scenario", "examples/paper_fig5.yaml", "--replay", "--rate", "100"]);
  t.after(() => server.stop());
  const api = await vantageClient(server.url);
  t.after(() => api.close());
  await until(async () => (await (await fetch(`http://127.0.0.1:${server.port}/health`)).json()).replay.step === 4, "the replay to finish");

  const profile = mkdtempSync(join(tmpdir(), "vantage-chromium-"));
  t.after(() => rmSync(profile, { recursive: true, force: true }));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: browserPath,
    headless: true,
    viewport: { width: 1280, height: 720 },
    args: ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox", "--disable-gpu-sandbox"],
  });
  t.after(() => context.close());
  const page = context.pages()[0] ?? (await context.newPage());
  const problems = [];
  page.on("console", (m) => m.type() === "error" && problems.push(`console: ${m.text()}`));
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  page.on("requestfailed", (r) => problems.push(`request failed: ${r.url()}`));
  await page.goto(`http://127.0.0.1:${server.port}/`);

  // Live, with every model's table and the scene drawn.
  await page.waitForSelector('#status[data-state="live"]', { timeout: 15000 });
  await until(async () => (await page.evaluate(() => window.vantageViewer.models.size)) === 2, "both models");
  await until(async () => (await canvasPixels(page)).variance > 50, "a picture with something in it");
  const first = await canvasPixels(page);
  assert.ok(first.variance > 50, `the canvas is nearly uniform (variance ${first.variance})`);
  await page.screenshot({ path: join(artifacts, "viewer-live.png") });

  // Every agent's table equals the server's snapshot.
  const snapshot = await api.request({ op: "snapshot" });
  for (const model of Object.keys(snapshot.models)) assert.deepEqual(await tableFacts(page, model), factsOf(snapshot.models[model]), model);

  // The gaze arrow goes from Achile's eyes to where he looks (the table's centre, 0.8 m up):
  // its tip is drawn there.
  const arrows = await page.evaluate(() => window.vantageViewer.arrows());
  const gaze = arrows.find((a) => a.agent === "ACHILE" && a.kind === "gaze");
  assert.ok(gaze, `no gaze arrow for ACHILE among ${JSON.stringify(arrows)}`);
  assert.ok(Math.hypot(gaze.tip[0], gaze.tip[1], gaze.tip[2] - 0.8) < 0.03, `the gaze arrow ends at ${gaze.tip}, not at the target`);
  const tipOnPage = await page.evaluate((p) => window.vantageViewer.project(p), gaze.tip);
  const targetOnPage = await page.evaluate(() => window.vantageViewer.project([0, 0, 0.8]));
  assert.ok(distance2(tipOnPage, targetOnPage) < 10, `the arrow's tip is drawn ${distance2(tipOnPage, targetOnPage)} px from the gaze target`);

  // Colours that carry meaning: each object its own.
  const objects = Object.values(snapshot.models).flat().map((f) => f.subject).filter((id, i, all) => all.indexOf(id) === i && !["ACHILE", "JIDO"].includes(id));
  const colours = await page.evaluate((ids) => ids.map((id) => window.vantageViewer.colorOf(id)), objects);
  assert.equal(new Set(colours.filter(Boolean)).size, colours.filter(Boolean).length, `objects share colours: ${objects} ${colours}`);
  assert.ok(colours.filter(Boolean).length >= 4);

  // Labels legible at 1280x720, none over another.
  const boxes = await labelBoxes(page, false);
  assert.ok(boxes.length >= 4, `only ${boxes.length} labels shown`);
  for (const b of boxes) assert.ok(b.font >= 12, `label ${b.entity} is ${b.font}px`);
  for (let i = 0; i < boxes.length; ++i)
    for (let j = i + 1; j < boxes.length; ++j) assert.ok(!overlap(boxes[i], boxes[j]), `labels ${boxes[i].entity} and ${boxes[j].entity} overlap`);

  // "Seen by": objects tinted by what Achile's model says he sees.
  const achile = snapshot.models.ACHILE.filter((f) => f.predicate === "isVisible");
  const seen = achile.filter((f) => f.object === "true").map((f) => f.subject);
  const hidden = achile.filter((f) => f.object === "false" && f.measurement.reason === "occluded").map((f) => f.subject);
  assert.ok(seen.length > 0 && hidden.length > 0, `Achile sees ${seen} and has hidden from him ${hidden}`);
  await page.selectOption("#tint", "ACHILE");
  await until(async () => (await page.evaluate((id) => window.vantageViewer.colorOf(id), seen[0])) === "4caf50", "seen objects green");
  for (const id of hidden) assert.equal(await page.evaluate((i) => window.vantageViewer.colorOf(i), id), "ff9800", `${id} is occluded for Achile`);
  assert.ok(!(await page.$eval("#legend", (e) => e.hidden)), "the legend says what the colours mean");
  // On the screen too: the seen object's pixels are green where it is drawn.
  const seenCentre = snapshot.models.ACHILE.find((f) => f.subject === seen[0]);
  const scene = await api.request({ op: "scene" });
  const seenState = scene.entities.find((e) => e.id === seen[0]);
  const c = seenState.box ? [(seenState.box.min[0] + seenState.box.max[0]) / 2, (seenState.box.min[1] + seenState.box.max[1]) / 2, seenState.box.max[2] - 0.005] : null;
  assert.ok(seenCentre && c);
  await until(async () => {
    const [r, g, b] = await pixelAt(page, await page.evaluate((p) => window.vantageViewer.project(p), c));
    return g > r + 20 && g > b + 20;
  }, `${seen[0]} drawn green on the screen`);
  await page.screenshot({ path: join(artifacts, "viewer-seen-by.png") });
  await page.selectOption("#tint", "");

  // The test slides the pink box off the others, to behind the grey box as Achile sees it: the
  // tables follow and the picture changes (bounded waits, not timing claims: the browser
  // renders in software on a loaded machine).
  const before = await canvasPixels(page);
  const moved = await api.request({
    op: "update",
    transforms: [{ child_frame_id: "PINK_BOX", transform: { translation: { x: -0.35, y: 0.15, z: 0.85 }, rotation: { x: 0, y: 0, z: 0, w: 1 } } }],
  });
  assert.equal(moved.op, "updated");
  const after = await api.request({ op: "snapshot" });
  await until(
    async () => JSON.stringify(await tableFacts(page, "JIDO")) === JSON.stringify(factsOf(after.models.JIDO)),
    "JIDO's table to show the update",
  );
  const changed = await page.$$eval('table[data-model="JIDO"] tr.changed', (rows) => rows.length);
  assert.ok(changed > 0, "the last update's changes are highlighted");
  await until(async () => difference(before, await canvasPixels(page)) > 0.05, "the picture to change after the update");
  await page.screenshot({ path: join(artifacts, "viewer-update.png") });

  // View as ACHILE: his view in an inset of his own aspect, beside the free camera's.
  const free = await canvasPixels(page);
  await page.selectOption("#view-as", "ACHILE");
  await until(async () => difference(free, await canvasPixels(page)) > 1, "the view through ACHILE's eyes");
  const inset = await page.evaluate(() => window.vantageViewer.inset);
  const eyes = (await api.request({ op: "scene" })).entities.find((e) => e.id === "ACHILE").eyes;
  // The agent's own field (a flat picture shows at most its central 120 degrees either way).
  const [fh, fv] = [Math.min(eyes.fov[0], 120), Math.min(eyes.fov[1] ?? eyes.fov[0], 120)];
  assert.deepEqual(inset.field, [fh, fv]);
  const aspect = Math.tan((fh * Math.PI) / 360) / Math.tan((fv * Math.PI) / 360);
  assert.ok(Math.abs(inset.width / inset.height - aspect) < 0.02 * aspect, `inset ${inset.width}x${inset.height} for a field of ${fh}x${fv}`);
  const canvasBox = await page.$eval("#scene", (e) => e.getBoundingClientRect().toJSON());
  assert.ok(inset.width < 0.5 * canvasBox.width, "the free camera's picture stays beside the inset");
  // In his view, a label of what is hidden from him is not shown; one of what he sees is.
  const nowAchile = (await api.request({ op: "snapshot" })).models.ACHILE.filter((f) => f.predicate === "isVisible");
  const hiddenNow = nowAchile.filter((f) => f.object === "false" && f.measurement.reason === "occluded").map((f) => f.subject);
  await until(async () => (await labelBoxes(page, true)).length > 0, "labels in Achile's view");
  const insetLabels = await labelBoxes(page, true);
  for (const id of hiddenNow) assert.ok(!insetLabels.some((b) => b.entity === id), `the label of ${id}, hidden from Achile, shows in his view`);
  for (const b of insetLabels) assert.ok(b.left >= canvasBox.left + inset.left - 1 && b.right <= canvasBox.left + inset.left + inset.width + 1, `label ${b.entity} leaves the inset`);
  await page.screenshot({ path: join(artifacts, "viewer-as-achile.png") });
  // Jido's camera is 60 x 45 degrees: a picture wider than high, by as much.
  await page.selectOption("#view-as", "JIDO");
  await until(async () => (await page.evaluate(() => window.vantageViewer.inset?.field?.[0])) === 60, "Jido's view");
  const jido = await page.evaluate(() => window.vantageViewer.inset);
  const jidoAspect = Math.tan(Math.PI / 6) / Math.tan((22.5 * Math.PI) / 180);
  assert.ok(Math.abs(jido.width / jido.height - jidoAspect) < 0.02 * jidoAspect, `Jido's inset ${jido.width}x${jido.height}`);
  await page.selectOption("#view-as", "");

  // Clicking an object shows its facts in every model; the filter narrows the tables.
  await page.fill("#filter", "ORANGE_BOX");
  const filtered = await tableFacts(page, "JIDO");
  assert.ok(filtered.length > 0 && filtered.every((f) => f.includes("ORANGE_BOX")));
  await page.fill("#filter", "");
  // A click on the table (a point of its top, projected by the page's own camera).
  const spot = await page.evaluate(() => window.vantageViewer.project([0.3, -0.3, 0.76]));
  await page.mouse.click(spot[0], spot[1]);
  await page.waitForSelector("#picked:not([hidden])", { timeout: 3000 });
  const picked = await page.$eval("#picked", (el) => el.textContent);
  assert.match(picked, /TABLE/);
  assert.match(picked, /\[ACHILE\]/);
  assert.match(picked, /\[JIDO\]/);

  // A robot without an arm model is drawn as a body, a column and a head.
  const r2 = await api.request({
    op: "update",
    add: [{ id: "R2", kind: "robot", transform: { translation: { x: 1.4, y: 1.0, z: 0 } }, camera: { transform: { translation: { x: 0, y: 0, z: 1.2 } } } }],
  });
  assert.equal(r2.op, "updated");
  await until(async () => (await page.evaluate(() => window.vantageViewer.positionOf("R2/body"))) !== null, "R2's body drawn");
  await page.screenshot({ path: join(artifacts, "viewer-robot-body.png") });
  const r2Pixel = await pixelAt(page, await page.evaluate(() => window.vantageViewer.project([1.4, 1.0, 1.2])));
  const background = [0x30, 0x34, 0x3b];
  assert.ok(r2Pixel.some((v, k) => Math.abs(v - background[k]) > 25), `nothing drawn where R2 stands: ${r2Pixel}`);
  await api.request({ op: "update", remove: ["R2"] });

  // Two moves the page sees, at t = 7 and t = 8: the timeline puts the 3D scene back too.
  const clockNow = (await api.request({ op: "snapshot" })).time;
  const t1 = Math.ceil(clockNow) + 1,
    t2 = t1 + 1;
  const move = (x, y, t) =>
    api.request({ op: "update", time: t, transforms: [{ child_frame_id: "ORANGE_BOX", transform: { translation: { x, y, z: 0.78 } } }] });
  assert.equal((await move(0.1, -0.2, t1)).op, "updated");
  await until(async () => Math.abs((await page.evaluate(() => window.vantageViewer.positionOf("ORANGE_BOX")))[1] + 0.2) < 1e-6, "the first move drawn");
  assert.equal((await move(0.25, 0.1, t2)).op, "updated");
  await until(async () => Math.abs((await page.evaluate(() => window.vantageViewer.positionOf("ORANGE_BOX")))[1] - 0.1) < 1e-6, "the second move drawn");
  await page.$eval("#timeline", (el, t) => {
    el.value = String(t);
    el.dispatchEvent(new Event("input", { bubbles: true }));
  }, t1 + 0.5);
  await until(async () => /\(history/.test(await page.$eval("#clock", (e) => e.textContent)), "the header to say history");
  await until(async () => {
    const p = await page.evaluate(() => window.vantageViewer.positionOf("ORANGE_BOX"));
    return p && Math.abs(p[0] - 0.1) < 1e-6 && Math.abs(p[1] + 0.2) < 1e-6;
  }, "the orange box drawn where it was at t1 + 0.5");
  assert.match(await page.$eval("#clock", (e) => e.textContent), new RegExp(`t = ${(t1 + 0.5).toFixed(2)} \\(history`));
  await page.focus("#live");
  await page.keyboard.press("Enter");
  await until(async () => Math.abs((await page.evaluate(() => window.vantageViewer.positionOf("ORANGE_BOX")))[1] - 0.1) < 1e-6, "live: where it is now");
  assert.doesNotMatch(await page.$eval("#clock", (e) => e.textContent), /history/);
  const after2 = await api.request({ op: "snapshot" });

  // The timeline: at t = 2.5 (after step 5.2) the tables show the models as they were.
  const past = await api.request({ op: "history", model: "JIDO", pattern: "?s ?p ?o", at: 2.5 });
  await page.$eval("#timeline", (el) => {
    el.value = "2.5";
    el.dispatchEvent(new Event("input", { bubbles: true }));
  });
  await until(async () => JSON.stringify(await tableFacts(page, "JIDO")) === JSON.stringify(factsOf(past.facts)), "the tables at t = 2.5");
  assert.notDeepEqual(await tableFacts(page, "JIDO"), factsOf(after2.models.JIDO));
  assert.match(await page.$eval("#clock", (e) => e.textContent), /t = 2\.50 \(history/);
  await page.screenshot({ path: join(artifacts, "viewer-past.png") });
  // Keyboard: the Live button is reachable and brings the present back.
  await page.focus("#live");
  await page.keyboard.press("Enter");
  await until(async () => JSON.stringify(await tableFacts(page, "JIDO")) === JSON.stringify(factsOf(after2.models.JIDO)), "live again");

  assert.deepEqual(problems, []);
});
