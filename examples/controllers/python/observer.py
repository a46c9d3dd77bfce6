#!/usr/bin/env python3
"""An observer of a running deburr controller in Python: it reads what each tick did from
``<ns>/telemetry`` and sets the operator's feed override on ``<ns>/feed``, as ``deburr monitor``
and ``deburr feed`` do, with only the iceoryx2 Python bindings and ipc/python/deburr_iox.py.

    pip install iceoryx2==0.10.0
    DEBURR_IOX_PREFIX=cell3_ deburr demo --turns 2           # a controller and its planner
    DEBURR_IOX_PREFIX=cell3_ python3 examples/controllers/python/observer.py --feed 50

It waits for ``--ticks`` ticks (printing ``TICKING`` once the first is read), sends ``--feed``
(if given), then waits until the ticks say the controller runs at that feed and for ``--ticks``
more, and prints one line ``RESULT {json}``: the ticks read, the feeds they showed, the largest
lateness and whether every tick number it read was larger than the one before (ticks lost to a
full buffer leave gaps, never disorder). Exit status 0, or 1 on a timeout or a refused value.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "ipc", "python"))

import deburr_iox  # noqa: E402
import deburr_wire as wire  # noqa: E402

POLL_S = 0.005
"""How often the telemetry is read: its buffer holds 64 ticks, 64 ms at 1 ms."""


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--service", default=wire.DEFAULT_NAMESPACE, help="the service namespace")
    parser.add_argument("--feed", type=int, help="the feed override to send, 1-100 %%")
    parser.add_argument("--ticks", type=int, default=50, help="ticks to read before and after")
    parser.add_argument("--timeout-s", type=float, default=120.0, help="give up after this long")
    args = parser.parse_args()

    node = deburr_iox.create_node(deburr_iox.build_config(), "python-observer")
    telemetry = deburr_iox.telemetry_subscriber(deburr_iox.open_telemetry_service(node, args.service))
    feed = deburr_iox.feed_publisher(deburr_iox.open_feed_service(node, args.service))
    ticks, feeds, worst_lateness_ns = [], [], 0
    deadline = time.monotonic() + args.timeout_s

    def read_until(what, done):
        nonlocal worst_lateness_ns
        while not done():
            t = deburr_iox.take_telemetry(telemetry)
            if t is None:
                if time.monotonic() > deadline:
                    print(f"observer: timeout waiting for {what}", file=sys.stderr)
                    sys.exit(1)
                time.sleep(POLL_S)
                continue
            if not ticks:
                print("TICKING", flush=True)
            ticks.append(t.tick)
            feeds.append(t.feed_percent)
            worst_lateness_ns = max(worst_lateness_ns, t.lateness_ns)

    read_until(f"{args.ticks} ticks", lambda: len(ticks) >= args.ticks)
    if args.feed is not None:
        try:
            deburr_iox.send_feed(feed, args.feed)
        except deburr_iox.ContractError as e:
            print(f"observer: {e}", file=sys.stderr)
            sys.exit(1)
        read_until(f"the controller at {args.feed} %", lambda: feeds[-1] == args.feed)
        at_feed = len(ticks)
        read_until(f"{args.ticks} ticks more", lambda: len(ticks) >= at_feed + args.ticks)
    result = {
        "ticks": len(ticks),
        "feeds": sorted(set(feeds)),
        "last_feed": feeds[-1],
        "worst_lateness_ns": worst_lateness_ns,
        "increasing": all(a < b for a, b in zip(ticks, ticks[1:])),
    }
    print("RESULT " + json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
