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

  // View as ACHILE: the picture changes.
  const free = await canvasPixels(page);
  await page.selectOption("#view-as", "ACHILE");
  await until(async () => difference(free, await canvasPixels(page)) > 1, "the view through ACHILE's eyes");
  await page.screenshot({ path: join(artifacts, "viewer-as-achile.png") });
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

  // The timeline: at t = 2.5 (after step 5.2) the tables show the models as they were.
  const past = await api.request({ op: "history", model: "JIDO", pattern: "?s ?p ?o", at: 2.5 });
  await page.$eval("#timeline", (el) => {
    el.value = "2.5";
    el.dispatchEvent(new Event("input", { bubbles: true }));
  });
  await until(async () => JSON.stringify(await tableFacts(page, "JIDO")) === JSON.stringify(factsOf(past.facts)), "the tables at t = 2.5");
  assert.notDeepEqual(await tableFacts(page, "JIDO"), factsOf(after.models.JIDO));
  await page.screenshot({ path: join(artifacts, "viewer-past.png") });
  // Keyboard: the Live button is reachable and brings the present back.
  await page.focus("#live");
  await page.keyboard.press("Enter");
  await until(async () => JSON.stringify(await tableFacts(page, "JIDO")) === JSON.stringify(factsOf(after.models.JIDO)), "live again");

  assert.deepEqual(problems, []);
});
