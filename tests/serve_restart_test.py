#!/usr/bin/env python3
"""A live session through `vantage serve --journal`: a perception client streams the Sally-Anne
story, the server is killed (SIGKILL) in the middle, restarted on its journal, and the story
goes on. Then the journal is exported as a scenario and `vantage run` replays it.

What it shows: after the restart the scene is back (/health and welcome say so, the next move
of a known entity is accepted), Sally's false belief survived, and the facts of every update
are those an uninterrupted session has: the replay of the export gives, update by update, the
facts the live clients were sent (each update evaluated whole: `frame_budget: 0`).

    serve_restart_test.py VANTAGE_BINARY REPOSITORY_ROOT
"""
import asyncio
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

import websockets

VANTAGE, ROOT = sys.argv[1], sys.argv[2]

DEPLOYMENT = """format: vantage-deployment/1
beliefs:
  mode: per_agent
  perception: sees
  seen_ratio: 0.5
  gone_after: 3
  absence_seen_in: attention
scheduling:
  frame_budget: 0
"""


def pose(x, y, z, yaw_deg=0.0):
    half = math.radians(yaw_deg) / 2
    return {"translation": {"x": x, "y": y, "z": z},
            "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}}


def move(entity, x, y, z, yaw=0.0):
    return {"child_frame_id": entity, "transform": pose(x, y, z, yaw)}


# The story of examples/sally_anne.yaml, as a perception client reports it: (time, update).
SCENE = [
    {"id": "SALLY", "kind": "human", "transform": pose(-0.5, -1.0, 0.0, 90), "gaze": {"target": "BASKET"}},
    {"id": "ANNE", "kind": "human", "transform": pose(0.6, -0.6, 0.0, 90), "gaze": {"target": "BASKET"}},
    {"id": "JIDO", "kind": "robot", "transform": pose(0.0, 1.3, 0.0, -90),
     "camera": {"transform": {"translation": {"x": 0, "y": 0, "z": 1.5},
                              "rotation": {"x": 0, "y": math.sin(math.radians(15)), "z": 0, "w": math.cos(math.radians(15))}},
                "fov": [90, 60]}},
    {"id": "TABLE", "shape": {"box": [2.0, 0.8, 0.05]}, "transform": pose(0, 0, 0.725), "movable": False},
    {"id": "WALL", "shape": {"box": [0.1, 3.0, 2.2]}, "transform": pose(-2.0, -0.5, 1.1), "movable": False},
    {"id": "BASKET", "shape": {"mesh": "meshes/bowl.obj", "scale": 1.5}, "transform": pose(-0.5, 0, 0.8025)},
    {"id": "BOX", "shape": {"mesh": "meshes/open_box.obj"}, "transform": pose(0.6, 0, 0.85)},
    {"id": "MARBLE", "shape": {"sphere": 0.025}, "transform": pose(-0.5, 0, 0.777)},
]
BEFORE_KILL = [
    (0.0, {"add": SCENE}),
    (1.0, {"transforms": [move("SALLY", -3.0, -1.0, 0.0, 180)], "agents": {"SALLY": {"gaze": None}}}),
    (2.0, {"transforms": [move("MARBLE", 0.1, -0.3, 1.1)], "agents": {"ANNE": {"gaze": {"target": "MARBLE"}}}}),
    (3.0, {"transforms": [move("MARBLE", 0.6, 0.0, 0.777)]}),
]
AFTER_RESTART = [
    (4.0, {"transforms": [move("SALLY", -0.5, -1.0, 0.0, 90)], "agents": {"SALLY": {"gaze": {"target": "ANNE"}}}}),
    (5.0, {"agents": {"SALLY": {"gaze": {"target": "BASKET"}}}}),
    (6.0, {}),
    (7.0, {}),
    ("inform", {"agent": "SALLY", "objects": ["MARBLE"]}),
    (8.0, {}),
]


def check(condition, what):
    if not condition:
        raise SystemExit("FAILED: " + what)
    print("ok:", what)


class Server:
    def __init__(self, work, journal):
        self.out = open(os.path.join(work, "server.out"), "a")
        self.err = os.path.join(work, "server.err")
        self.proc = subprocess.Popen(
            [VANTAGE, "serve", "--port", "0", "--deployment", os.path.join(work, "deploy.yaml"), "--journal", journal,
             "--base-dir", os.path.join(ROOT, "examples")],
            stdout=subprocess.PIPE, stderr=open(self.err, "a"), text=True)
        line = ""
        deadline = time.monotonic() + 60
        while "listening on" not in line and time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line and self.proc.poll() is not None:
                break
        check("listening on ws://127.0.0.1:" in line, "the server listens on loopback: " + line.strip())
        self.port = int(line.split("ws://127.0.0.1:")[1].split("/")[0])

    def health(self):
        with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/health", timeout=10) as r:
            return json.loads(r.read())

    def kill(self, sig):
        self.proc.send_signal(sig)
        self.proc.wait(timeout=60)


class Client:
    """A vantage.v1 client that keeps every facts delta it is sent, by update number (seq)."""

    def __init__(self, ws, deltas):
        self.ws, self.deltas, self.n = ws, deltas, 0

    async def request(self, message):
        self.n += 1
        message = dict(message, id=self.n)
        await self.ws.send(json.dumps(message))
        while True:
            reply = json.loads(await asyncio.wait_for(self.ws.recv(), 30))
            if reply.get("op") == "facts":
                self.deltas.setdefault(reply["seq"], []).extend(
                    (c["op"], c["model"], c["subject"], c["predicate"], c["object"]) for c in reply["changes"])
            elif reply.get("id") == self.n:
                return reply

    async def play(self, story):
        for when, body in story:
            if when == "inform":
                reply = await self.request(dict(body, op="inform"))
                check(reply["op"] == "informed", "inform accepted")
                continue
            reply = await self.request(dict(body, op="update", time=when))
            check(reply["op"] == "updated", f"the update at t={when} is accepted ({reply.get('message', '')})")

    async def located(self, model):
        reply = await self.request({"op": "query", "query": "MARBLE isIn ?c", "model": model, "on_demand": False})
        return sorted(a["bindings"]["c"] for a in reply["answers"])


async def session(server, deltas, story, restored):
    async with websockets.connect(f"ws://127.0.0.1:{server.port}/", subprotocols=["vantage.v1"], open_timeout=10) as ws:
        welcome = json.loads(await asyncio.wait_for(ws.recv(), 10))
        client = Client(ws, deltas)
        if restored:
            r = welcome.get("scene_restored")
            check(r is not None and r["entities"] == 8 and r["through_update"] == 4,
                  f"welcome says the scene was restored, through update 4: {r}")
            check(await client.located("SALLY") == ["BASKET"], "after the restart Sally still believes the marble in the basket")
            check(await client.located("JIDO") == ["BOX"], "and the robot knows it is in the box")
        else:
            check(welcome.get("scene_restored") is None, "a new journal restores nothing")
        await client.play(story)
        if restored:
            check(await client.located("SALLY") == ["BOX"], "told by Anne, Sally knows it is in the box")
        else:
            check(await client.located("SALLY") == ["BASKET"], "before the restart Sally believes it in the basket")


def main():
    work = tempfile.mkdtemp(prefix="vantage-restart-")
    with open(os.path.join(work, "deploy.yaml"), "w") as f:
        f.write(DEPLOYMENT)
    journal = os.path.join(work, "session.db")
    live = {}

    first = Server(work, journal)
    asyncio.run(session(first, live, BEFORE_KILL, restored=False))
    first.kill(signal.SIGKILL)  # mid-stream: the client had more to say
    check(first.proc.returncode == -signal.SIGKILL, "the first server was killed (SIGKILL)")

    second = Server(work, journal)
    health = second.health()
    check(health["entities"] == 8, f"/health counts the restored entities: {health['entities']}")
    check(health["scene_restored"] and health["scene_restored"]["steps"] == 4,
          f"/health says the scene was restored from 4 perception steps: {health['scene_restored']}")
    asyncio.run(session(second, live, AFTER_RESTART, restored=True))
    second.kill(signal.SIGTERM)
    check(second.proc.returncode == 0, "the second server stopped cleanly on SIGTERM")

    # The session, exported and replayed: the same facts at the same updates.
    exported = os.path.join(work, "session.yaml")
    with open(exported, "w") as f:
        subprocess.run([VANTAGE, "journal", "export-scenario", journal], stdout=f, check=True, timeout=60)
    run = subprocess.run([VANTAGE, "run", exported, "--format", "jsonl"], capture_output=True, text=True, timeout=300)
    check(run.returncode == 0, "vantage run replays the exported session: " + run.stderr.strip()[-300:])
    replayed, steps = {}, set()
    for line in run.stdout.splitlines():
        c = json.loads(line)
        update = int(c["step"].split()[0])
        steps.add(update)
        replayed.setdefault(update, []).append((c["op"], c["model"], c["subject"], c["predicate"], c["object"]))
    check(len(live) >= 6, f"the live clients were sent the changes of {len(live)} updates")
    for update in sorted(set(live) | set(replayed)):
        got, want = sorted(replayed.get(update, [])), sorted(live.get(update, []))
        if got != want:
            print("update", update, "live only:", sorted(set(want) - set(got)), "replay only:", sorted(set(got) - set(want)))
        check(got == want, f"update {update}: the replay states what the live session sent ({len(want)} changes)")
    subprocess.run(["rm", "-rf", work])


if __name__ == "__main__":
    main()
