// A real Foxglove client (@foxglove/ws-protocol's FoxgloveClient over `ws`) against
// `vantage serve --scenario examples/paper_fig5.yaml`: the channels carry Foxglove's schemas,
// /scene and /tf show the engine's scene, /facts/JIDO is JIDO's model, and they follow an
// update. Every vantage.v1 message seen is checked against the repository's schemas.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { createRequire } from "node:module";
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
import Ajv from "ajv";
import Ajv2020 from "ajv/dist/2020.js";
import { root, startServer, vantageClient, vantageSchemas, withTimeout } from "./support.mjs";

const require = createRequire(import.meta.url);
const { FoxgloveClient } = wsProtocol;
const foxgloveSchemas = require("@foxglove/schemas/jsonschema");
const binary = process.env.VANTAGE_BIN ?? join(root, "build", "bin", "vantage");

test("the committed Foxglove schemas are the pinned package's", () => {
  for (const name of ["SceneUpdate", "FrameTransforms"]) {
    const committed = JSON.parse(readFileSync(join(root, "hosts", "serve", "schemas", "foxglove", `${name}.json`), "utf8"));
    assert.deepEqual(committed, foxgloveSchemas[name], `${name}: run node hosts/serve/schemas/export-foxglove.mjs`);
  }
});

async function health(port) {
  const res = await fetch(`http://127.0.0.1:${port}/health`);
  assert.equal(res.status, 200);
  return res.json();
}

test("a Foxglove client sees the scene, the frames and JIDO's model of paper_fig5", async (t) => {
  const server = await startServer(binary, ["--scenario", "examples/paper_fig5.yaml", "--replay", "--rate", "100"]);
  t.after(() => server.stop());
  // The replay is over once /health says so.
  await withTimeout(
    (async () => {
      for (;;) {
        const h = await health(server.port);
        if (h.replay.step === h.replay.steps) return;
        await new Promise((r) => setTimeout(r, 50));
      }
    })(),
    20000,
    "the replay to finish",
  );
  const schemas = vantageSchemas();
  const vantage = await vantageClient(server.url);
  t.after(() => vantage.close());
  const scene = await vantage.request({ op: "scene" });
  const snapshot = await vantage.request({ op: "snapshot", model: "JIDO" });

  const ws = new WebSocket(server.url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  t.after(() => client.close());
  const channels = new Map();
  const bySubscription = new Map();
  const messages = { "/scene": [], "/tf": [], "/facts/JIDO": [] };
  let notify = () => {};
  const serverInfo = withTimeout(new Promise((r) => client.on("serverInfo", r)), 10000, "serverInfo");
  client.on("advertise", (list) => {
    for (const ch of list) {
      channels.set(ch.topic, ch);
      if (ch.topic in messages) bySubscription.set(client.subscribe(ch.id), ch);
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const ch = bySubscription.get(subscriptionId);
    const payload = JSON.parse(new TextDecoder().decode(data));
    messages[ch.topic].push({ timestamp, payload });
    notify();
  });
  const until = (condition, what) =>
    withTimeout(
      new Promise((resolve) => {
        const check = () => condition() && resolve();
        notify = check;
        check();
      }),
      15000,
      what,
    );
  const info = await serverInfo;
  assert.deepEqual(info.supportedEncodings, ["json"]);
  await until(() => Object.values(messages).every((m) => m.length > 0), "a first message on /scene, /tf and /facts/JIDO");

  // Channels: JSON with jsonschema; the scene's schemas are Foxglove's own.
  const ajv = new Ajv({ strict: false, allErrors: true });
  for (const [topic, name] of [["/scene", "SceneUpdate"], ["/tf", "FrameTransforms"]]) {
    const ch = channels.get(topic);
    assert.equal(ch.encoding, "json");
    assert.equal(ch.schemaEncoding, "jsonschema");
    assert.equal(ch.schemaName, `foxglove.${name}`);
    assert.deepEqual(JSON.parse(ch.schema), foxgloveSchemas[name]);
    const validate = ajv.compile(foxgloveSchemas[name]);
    for (const m of messages[topic]) assert.ok(validate(m.payload), `${topic}: ${JSON.stringify(validate.errors)}`);
  }
  const factsSchema = new Ajv2020({ strict: false }).compile(JSON.parse(channels.get("/facts/JIDO").schema));
  assert.ok(factsSchema(messages["/facts/JIDO"][0].payload), JSON.stringify(factsSchema.errors));
  assert.deepEqual(
    [...channels.keys()].filter((k) => k.startsWith("/facts/")).sort(),
    ["/facts/ACHILE", "/facts/JIDO"],
  );

  // /scene holds every entity of the engine's scene, each object with its shape.
  const sceneUpdate = messages["/scene"][0].payload;
  const entities = new Map(sceneUpdate.entities.map((e) => [e.id, e]));
  for (const e of scene.entities) {
    if (e.kind === "object") {
      const drawn = entities.get(e.id);
      assert.ok(drawn, `${e.id} is not in /scene`);
      assert.equal(drawn.frame_id, e.id);
      if (e.shape.box) assert.deepEqual([drawn.cubes[0].size.x, drawn.cubes[0].size.y, drawn.cubes[0].size.z], e.shape.box);
      if (e.shape.cylinder) assert.equal(drawn.cylinders[0].size.z, e.shape.cylinder[1]);
      if (e.shape.mesh) assert.equal(drawn.triangles[0].indices.length, 3 * e.shape.mesh.triangles);
    } else {
      for (const part of e.parts) assert.ok(entities.has(`${e.id}/${part}`), `${e.id}/${part} is not in /scene`);
      assert.ok(entities.get(`${e.id}/eyes`).lines.length > 0, `${e.id} has no field of view`);
      assert.ok(entities.get(`${e.id}/attention`).lines.length > 0, `${e.id} has no field of attention`);
    }
  }
  // /tf puts each entity where the engine has it.
  const frames = new Map(messages["/tf"][0].payload.transforms.map((f) => [f.child_frame_id, f]));
  for (const e of scene.entities) {
    const f = frames.get(e.id);
    assert.ok(f, `no frame ${e.id}`);
    assert.equal(f.parent_frame_id, "world");
    for (const k of ["x", "y", "z"]) assert.ok(Math.abs(f.translation[k] - e.transform.translation[k]) < 1e-9, `${e.id}.${k}`);
  }
  // /facts/JIDO is JIDO's model.
  assert.deepEqual(messages["/facts/JIDO"].at(-1).payload.facts, snapshot.models.JIDO);
  assert.ok(snapshot.models.JIDO.some((f) => f.subject === "GREY_BOX" && f.predicate === "isIn" && f.object === "PINK_BOX"));

  // An update: the pink box is lifted off the others. /tf moves it, /facts/JIDO follows.
  const tfBefore = messages["/tf"].length;
  const factsBefore = messages["/facts/JIDO"].length;
  const lifted = await vantage.request({
    op: "update",
    transforms: [
      {
        header: { stamp: { sec: 100, nanosec: 0 }, frame_id: "world" },
        child_frame_id: "PINK_BOX",
        transform: { translation: { x: 0.0, y: 0.6, z: 1.4 }, rotation: { x: 0, y: 0, z: 0, w: 1 } },
      },
    ],
  });
  assert.equal(lifted.op, "updated");
  assert.equal(lifted.time, 100);
  await until(
    () => messages["/tf"].length > tfBefore && messages["/facts/JIDO"].length > factsBefore,
    "/tf and /facts/JIDO after the update",
  );
  const moved = messages["/tf"].at(-1).payload.transforms.find((f) => f.child_frame_id === "PINK_BOX");
  assert.deepEqual(moved.translation, { x: 0.0, y: 0.6, z: 1.4 });
  assert.equal(messages["/tf"].at(-1).timestamp, 100000000000n);
  const after = await vantage.request({ op: "snapshot", model: "JIDO" });
  assert.deepEqual(messages["/facts/JIDO"].at(-1).payload.facts, after.models.JIDO);
  assert.ok(!after.models.JIDO.some((f) => f.subject === "GREY_BOX" && f.predicate === "isIn"));

  for (const m of vantage.received) schemas.validate(m);
});

test("the examples of docs/protocol.md follow the schemas", () => {
  const schemas = vantageSchemas();
  const doc = readFileSync(join(root, "docs", "protocol.md"), "utf8");
  const blocks = [...doc.matchAll(/```json\n([\s\S]*?)```/g)].map((m) => m[1]);
  let checked = 0;
  // Lines written `-> {...}` go from client to server, `<- {...}` back.
  for (const block of blocks) {
    for (const line of block.split("\n")) {
      const m = line.match(/^(->|<-) (\{.*\})\s*$/);
      if (!m) continue;
      schemas.validate(JSON.parse(m[2]), { reply: m[1] === "<-" });
      checked++;
    }
  }
  assert.ok(checked >= 15, `only ${checked} examples found`);
});

test("SIGTERM stops the server cleanly, closing clients with going away", async () => {
  const server = await startServer(binary, ["--scenario", "examples/tabletop.yaml"]);
  const client = await vantageClient(server.url);
  const closed = new Promise((r) => client.ws.on("close", (code, reason) => r({ code, reason: reason.toString() })));
  assert.equal(await server.stop(), 0);
  const { code, reason } = await withTimeout(closed, 5000, "the close frame");
  assert.equal(code, 1001);
  assert.match(reason, /stopping/);
});
