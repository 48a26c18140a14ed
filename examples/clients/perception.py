#!/usr/bin/env python3
"""A perception client for `vantage serve`, with Debian's python3-websockets.

It subscribes to what lies on the table in Achile's model, then reports a cup moving across
the table (one update per tick, poses as geometry_msgs/TransformStamped) and prints the facts
deltas and the subscription's answers as they come. Start the server first:

    vantage serve --scenario examples/tabletop.yaml
    python3 examples/clients/perception.py --url ws://127.0.0.1:8765/ --ticks 5
"""
import argparse
import asyncio
import json

import websockets


def transform(entity, x, y, z, stamp):
    sec = int(stamp)
    return {
        "header": {"stamp": {"sec": sec, "nanosec": int((stamp - sec) * 1e9)}, "frame_id": "world"},
        "child_frame_id": entity,
        "transform": {"translation": {"x": x, "y": y, "z": z}, "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}},
    }


async def main(url, ticks, rate):
    async with websockets.connect(url, subprotocols=["vantage.v1"], open_timeout=10) as ws:
        welcome = json.loads(await asyncio.wait_for(ws.recv(), 10))
        print(f"connected to {welcome['server']} {welcome['version']}, models {welcome['models']}, seq {welcome['seq']}")
        start = welcome["time"]

        async def request(message):
            await ws.send(json.dumps(message))
            while True:
                reply = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if reply.get("id") == message["id"]:
                    return reply
                show(reply)

        def show(message):
            if message["op"] == "facts":
                for c in message["changes"]:
                    sign = "+" if c["op"] == "add" else "-"
                    print(f"  seq {message['seq']} {sign} [{c['model']}] {c['subject']} {c['predicate']} {c['object']}")
            elif message["op"] == "answer":
                print(f"  subscription {message['subscription']}: {message['change']} {message['answer']['bindings']}")
            elif message["op"] == "error":
                print(f"  error: {message.get('field', '')}: {message['message']}")

        sub = await request({"op": "subscribe", "id": "on-table", "query": "?x isOn TABLE", "model": "ACHILE"})
        print("on the table for ACHILE:", sorted(a["bindings"]["x"] for a in sub["answers"]))
        for tick in range(ticks):
            t = start + (tick + 1) / rate
            # The cup slides along y, then is lifted off the table on the last tick.
            z = 0.8 if tick < ticks - 1 else 1.3
            reply = await request({"op": "update", "id": tick, "transforms": [transform("CUP", 0.3, 0.25 - 0.1 * tick, z, t)]})
            print(f"update {tick}: seq {reply.get('seq')}, {reply.get('changes', 0)} change(s)" if reply["op"] == "updated"
                  else f"update {tick} refused: {reply['message']}")
        answers = await request({"op": "query", "id": "q", "query": "CUP isOn ?y", "model": "ACHILE"})
        print("CUP isOn:", [a["bindings"]["y"] for a in answers["answers"]] or "nothing")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="ws://127.0.0.1:8765/")
    parser.add_argument("--ticks", type=int, default=5)
    parser.add_argument("--rate", type=float, default=10.0, help="updates per second of scene time")
    args = parser.parse_args()
    asyncio.run(main(args.url, args.ticks, args.rate))
