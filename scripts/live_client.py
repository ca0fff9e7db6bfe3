"""A Foxglove WebSocket client for the live-view test (crates/cdpr-cli/tests/live.rs).

    python scripts/live_client.py ws://127.0.0.1:8765 SECONDS TOPIC...

Connects with the `foxglove.sdk.v1` subprotocol, reads the server's channel advertisements,
subscribes to the given topics, collects the message data for SECONDS (with --stall: reads nothing
after subscribing), then closes (or, with --vanish, drops the TCP connection without a close
handshake) and prints one JSON object:
the advertised channels, and per subscribed topic the number of messages, their decoded JSON
(the first 5 and the last) and the scene entities' ids seen.
"""

import asyncio
import json
import struct
import sys

import websockets


async def main(url: str, seconds: float, topics: list, vanish: bool, stall: bool) -> dict:
    advertised, subs, got = {}, {}, {}
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        while loop.time() < end:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - loop.time()))
            except asyncio.TimeoutError:
                break
            if isinstance(msg, str):
                m = json.loads(msg)
                if m.get("op") == "advertise":
                    new = []
                    for c in m["channels"]:
                        advertised[c["topic"]] = {"id": c["id"], "encoding": c["encoding"], "schemaName": c["schemaName"]}
                        if c["topic"] in topics and c["topic"] not in subs.values():
                            sid = len(subs) + 1
                            subs[sid] = c["topic"]
                            new.append({"id": sid, "channelId": c["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                        if stall:
                            # A viewer that stops reading: the server's queue for it fills and drops.
                            await asyncio.sleep(max(0.0, end - loop.time()))
                            break
            elif msg[0] == 0x01:  # MessageData: opcode, u32 subscription id, u64 log time, payload
                sid, ns = struct.unpack_from("<IQ", msg, 1)
                topic = subs.get(sid, "?")
                entry = got.setdefault(topic, {"count": 0, "first": [], "last": None, "stamps": [], "entities": []})
                body = json.loads(msg[13:])
                entry["count"] += 1
                for e in body.get("entities", []) if isinstance(body, dict) else []:
                    if e.get("id") not in entry["entities"]:
                        entry["entities"].append(e.get("id"))
                if len(entry["first"]) < 5:
                    entry["first"].append(body)
                entry["last"] = body
                entry["stamps"].append(ns)
        if vanish:
            ws.transport.abort()  # gone without a close handshake, as a killed viewer
    for e in got.values():
        s = e.pop("stamps")
        e["stamps_increase"] = all(b >= a for a, b in zip(s, s[1:]))
    return {"advertised": advertised, "topics": got}


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a not in ("--vanish", "--stall")]
    out = asyncio.run(main(args[0], float(args[1]), args[2:], "--vanish" in sys.argv, "--stall" in sys.argv))
    print(json.dumps(out))
