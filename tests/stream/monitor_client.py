"""Viewers of `deburr monitor`'s live view, speaking Foxglove's WebSocket protocol (subprotocol
foxglove.sdk.v1) with the `websockets` package, as tests/stream/monitor.rs and the bench
(bench/src/bin/monitor_load.rs) run them.

  monitor_client.py URL scenario   a first viewer subscribes to every channel (prints SUBSCRIBED),
                                   a second joins after 100 ticks; the first publishes a feed
                                   override of 50 % on /deburr/feed_override and sends three bad
                                   messages; the second reads the parameter /deburr/feed_override,
                                   subscribes to it, sets it to 80 and then to 150 (refused);
                                   prints RESULT {json} and exits 0 (1 on a timeout).
  monitor_client.py URL read       subscribes to every channel and reads until killed
  monitor_client.py URL stall      subscribes to every channel and never reads again

Every wait is on something observed (a message, a status), bounded by a timeout.
"""

import asyncio
import json
import struct
import sys
import time

import websockets

SUBPROTOCOL = "foxglove.sdk.v1"
TOPICS = ["/joint_states", "/tf", "/scene", "/deburr/tick", "/deburr/setpoint", "/deburr/feedback"]
FEED_TOPIC = "/deburr/feed_override"
FEED_PARAMETER = "/deburr/feed_override"
TIMEOUT_S = 120


class Viewer:
    """One connection: its channels, its subscriptions and what it received."""

    def __init__(self, url, max_queue=None):
        self.url = url
        self.max_queue = max_queue
        self.channels = {}
        self.subs = {}
        self.counts = {t: 0 for t in TOPICS}
        self.ticks = []
        self.feeds = []
        self.statuses = []
        self.parameter_values = []
        self.bad_json = 0

    async def open(self):
        kwargs = {"subprotocols": [SUBPROTOCOL], "max_size": None}
        if self.max_queue is not None:
            kwargs["max_queue"] = self.max_queue
        self.ws = await websockets.connect(self.url, **kwargs)
        while not all(t in self.channels for t in TOPICS):
            self.take(await asyncio.wait_for(self.ws.recv(), TIMEOUT_S))
        subscriptions = []
        for i, topic in enumerate(TOPICS):
            self.subs[i + 1] = topic
            subscriptions.append({"id": i + 1, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def take(self, frame):
        if isinstance(frame, bytes):
            if frame[0] != 1:
                return
            sub, _log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self.subs.get(sub)
            if topic is None:
                return
            try:
                message = json.loads(frame[13:])
            except ValueError:
                self.bad_json += 1
                return
            self.counts[topic] += 1
            if topic == "/deburr/tick":
                self.ticks.append(message["tick"])
                self.feeds.append(message["feed_percent"])
            return
        message = json.loads(frame)
        if message.get("op") == "advertise":
            for c in message["channels"]:
                self.channels[c["topic"]] = c
        elif message.get("op") == "status":
            self.statuses.append(message)
        elif message.get("op") == "parameterValues":
            self.parameter_values.append(message)

    async def read_forever(self):
        async for frame in self.ws:
            self.take(frame)

    async def advertise(self, channel_id, topic):
        await self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": channel_id, "topic": topic, "encoding": "json", "schemaName": "deburr.FeedOverride"}]}))

    async def send(self, message):
        await self.ws.send(json.dumps(message))

    def errors(self):
        return [s["message"] for s in self.statuses if s.get("level") == 2]

    def infos(self):
        return [s["message"] for s in self.statuses if s.get("level") == 0]

    def parameter(self, request_id):
        """The feed parameter's values in the answers with this id (None: the updates)."""
        return [p.get("value") for m in self.parameter_values if m.get("id") == request_id
                for p in m["parameters"] if p["name"] == FEED_PARAMETER]

    async def publish(self, channel_id, payload):
        await self.ws.send(bytes([1]) + struct.pack("<I", channel_id) + payload)

    def summary(self):
        span = (self.ticks[-1] - self.ticks[0] + 1) if self.ticks else 0
        return {"counts": self.counts, "tick_messages": len(self.ticks),
                "first_tick": self.ticks[0] if self.ticks else None,
                "last_tick": self.ticks[-1] if self.ticks else None,
                "tick_span": span, "increasing": all(a < b for a, b in zip(self.ticks, self.ticks[1:])),
                "bad_json": self.bad_json}


async def until(what, probe):
    since = time.monotonic()
    while not probe():
        if time.monotonic() - since > TIMEOUT_S:
            print(f"TIMEOUT waiting for {what}", flush=True)
            sys.exit(1)
        await asyncio.sleep(0.005)


async def scenario(url):
    first = Viewer(url)
    await first.open()
    print("SUBSCRIBED", flush=True)
    asyncio.get_running_loop().create_task(first.read_forever())
    await until("100 ticks on the first viewer", lambda: len(first.ticks) >= 100)
    late = Viewer(url)
    await late.open()
    asyncio.get_running_loop().create_task(late.read_forever())
    await until("every channel on the late viewer", lambda: all(late.counts[t] > 0 for t in TOPICS)
                and len(late.ticks) >= 20)
    # The operator's feed override from the view: 50 %.
    await first.advertise(1, FEED_TOPIC)
    await first.publish(1, json.dumps({"percent": 50}).encode())
    await until("the controller at 50 %", lambda: 50 in first.feeds)
    # Bad messages: out of range, not JSON, another topic. Each is refused with an error status.
    await first.publish(1, json.dumps({"percent": 0}).encode())
    await first.publish(1, b"\xffnot json")
    await first.advertise(2, "/deburr/other")
    await first.publish(2, json.dumps({"percent": 40}).encode())
    await until("three refusals", lambda: len(first.errors()) >= 3)
    ticks_at_refusal = len(first.ticks)
    await until("the stream going on after the refusals", lambda: len(first.ticks) >= ticks_at_refusal + 20)
    # The same override as a parameter, from the second viewer: read it, watch it, set it.
    await late.send({"op": "subscribeParameterUpdates", "parameterNames": [FEED_PARAMETER]})
    await late.send({"op": "getParameters", "parameterNames": [FEED_PARAMETER], "id": "get-1"})
    await until("the parameter read back", lambda: late.parameter("get-1"))
    await late.send({"op": "setParameters", "id": "set-1",
                     "parameters": [{"name": FEED_PARAMETER, "value": 80}]})
    await until("the controller at 80 %", lambda: 80 in first.feeds)
    await until("the parameter's update to 80", lambda: 80 in late.parameter(None))
    await late.send({"op": "setParameters", "id": "set-2",
                     "parameters": [{"name": FEED_PARAMETER, "value": 150}]})
    await until("the parameter's refusal", lambda: late.errors() and late.parameter("set-2"))
    ticks_at_parameter_refusal = len(first.ticks)
    await until("the stream going on after it", lambda: len(first.ticks) >= ticks_at_parameter_refusal + 20)
    result = {"first": first.summary(), "late": late.summary(),
              "feeds_seen": sorted(set(first.feeds)),
              "errors": first.errors(),
              "infos": first.infos(),
              "ticks_after_refusals": len(first.ticks) - ticks_at_refusal,
              "parameter": {"read": late.parameter("get-1"), "updates": late.parameter(None),
                            "after_set": late.parameter("set-1"), "after_refusal": late.parameter("set-2"),
                            "errors": late.errors(), "infos": late.infos(),
                            "ticks_after_refusal": len(first.ticks) - ticks_at_parameter_refusal}}
    print("RESULT " + json.dumps(result), flush=True)
    await first.ws.close()
    await late.ws.close()


async def read(url):
    viewer = Viewer(url)
    await viewer.open()
    print("SUBSCRIBED", flush=True)
    await viewer.read_forever()


async def stall(url):
    # A receive queue of one frame: once it holds one, websockets stops reading the socket, the
    # kernel's buffers fill, and the server's sends to this viewer stall.
    viewer = Viewer(url, max_queue=1)
    await viewer.open()
    print("SUBSCRIBED", flush=True)
    await asyncio.Event().wait()


if __name__ == "__main__":
    url, mode = sys.argv[1], sys.argv[2]
    asyncio.run({"scenario": scenario, "read": read, "stall": stall}[mode](url))
