// Starts `vantage serve` on an ephemeral loopback port and talks vantage.v1 to it, every wait
// bounded in time.
import { spawn } from "node:child_process";
import { once } from "node:events";
import { readFileSync, readdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import WebSocket from "ws";
import Ajv2020 from "ajv/dist/2020.js";

export const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");

export function withTimeout(promise, ms, what) {
  let timer;
  return Promise.race([
    promise,
    new Promise((_, reject) => {
      timer = setTimeout(() => reject(new Error(`timed out after ${ms} ms: ${what}`)), ms);
    }),
  ]).finally(() => clearTimeout(timer));
}

/** Starts the server with these arguments; resolves to {port, url, stop(), stderr()}. */
export async function startServer(binary, args) {
  const child = spawn(binary, ["serve", "--port", "0", ...args], { cwd: root, stdio: ["ignore", "pipe", "pipe"] });
  let stderr = "";
  child.stderr.on("data", (d) => (stderr += d));
  const port = await withTimeout(
    new Promise((resolve, reject) => {
      let out = "";
      child.stdout.on("data", (d) => {
        out += d;
        const m = out.match(/listening on ws:\/\/127\.0\.0\.1:(\d+)\//);
        if (m) resolve(Number(m[1]));
      });
      child.on("exit", (code) => reject(new Error(`vantage serve exited with ${code}: ${stderr}`)));
    }),
    30000,
    "vantage serve to listen",
  );
  return {
    port,
    url: `ws://127.0.0.1:${port}/`,
    stderr: () => stderr,
    async stop() {
      if (child.exitCode !== null) return child.exitCode;
      child.kill("SIGTERM");
      const [code] = await withTimeout(once(child, "exit"), 10000, "vantage serve to stop on SIGTERM");
      return code;
    },
  };
}

/** The repository's vantage.v1 schemas, compiled: validate(message) throws naming the error. */
export function vantageSchemas() {
  const dir = join(root, "hosts", "serve", "schemas", "vantage.v1");
  const ajv = new Ajv2020({ allErrors: true, strict: false });
  const byName = {};
  for (const file of readdirSync(dir).filter((f) => f.endsWith(".json"))) {
    const schema = JSON.parse(readFileSync(join(dir, file), "utf8"));
    byName[file.replace(/\.json$/, "")] = ajv.compile(schema);
  }
  // Replies that share an op with a request have their own schema.
  const replyName = { history: "history-reply", divergences: "divergences-reply" };
  return {
    names: Object.keys(byName),
    validate(message, { reply = true } = {}) {
      const name = (reply && replyName[message.op]) || message.op;
      const check = byName[name];
      if (!check) throw new Error(`no schema for op '${message.op}'`);
      if (!check(message)) throw new Error(`${name}: ${JSON.stringify(check.errors)} in ${JSON.stringify(message).slice(0, 300)}`);
    },
  };
}

/** A vantage.v1 client: request() resolves with the reply naming its id. */
export async function vantageClient(url) {
  const ws = new WebSocket(url, ["vantage.v1"]);
  const received = [];
  const waiters = [];
  ws.on("message", (data) => {
    const message = JSON.parse(data.toString());
    received.push(message);
    for (const w of [...waiters]) if (w.match(message)) {
      waiters.splice(waiters.indexOf(w), 1);
      w.resolve(message);
    }
  });
  await withTimeout(once(ws, "open"), 10000, "vantage.v1 connection");
  let next = 1;
  const client = {
    ws,
    received,
    waitFor(match, what, ms = 15000) {
      const found = received.find(match);
      if (found) return Promise.resolve(found);
      return withTimeout(new Promise((resolve) => waiters.push({ match, resolve })), ms, what);
    },
    request(message) {
      const id = `n${next++}`;
      ws.send(JSON.stringify({ ...message, id }));
      return client.waitFor((m) => m.id === id, `a reply to ${message.op}`);
    },
    close() {
      ws.close();
    },
  };
  await client.waitFor((m) => m.op === "welcome", "welcome");
  return client;
}
