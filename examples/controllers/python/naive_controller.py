#!/usr/bin/env python3
"""A deliberately naive controller: takes setpoints and leaves without ever publishing feedback.

    DEBURR_IOX_PREFIX=cell3_ python3 examples/controllers/python/naive_controller.py --take 100

It breaks docs/controller-contract.md on purpose, to show what the planner does about it: it
never opens ``<ns>/feedback``, takes ``--take`` setpoints (one per tick, from the first flagged
``stream_start``) and exits. Those setpoints were consumed but nobody said so: the planner must
not hand them to a successor again without the operator's ``deburr planner --resume-from SEQ``.
``--record FILE`` writes the seq of every taken setpoint, one a line. Exit status 0 once it took
``--take`` setpoints, 1 if it gave up waiting.
"""

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "ipc", "python"))

import deburr_iox  # noqa: E402
import deburr_wire as wire  # noqa: E402


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--service", default=wire.DEFAULT_NAMESPACE)
    p.add_argument("--lookahead", type=int, default=wire.DEFAULT_LOOKAHEAD)
    p.add_argument("--period-ms", type=float, default=4.0)
    p.add_argument("--take", type=int, default=100)
    p.add_argument("--timeout-s", type=float, default=30.0)
    p.add_argument("--record")
    args = p.parse_args(argv)
    node = deburr_iox.create_node(deburr_iox.build_config(), "python-naive-controller")
    setpoints = deburr_iox.open_setpoint_service(node, args.service, args.lookahead)
    subscriber = deburr_iox.setpoint_subscriber(setpoints, args.lookahead)
    taken = []
    started = False
    give_up = time.monotonic() + args.timeout_s
    while len(taken) < args.take and time.monotonic() < give_up:
        time.sleep(args.period_ms / 1000)
        sp = deburr_iox.take(subscriber)
        while sp is not None and not started and sp.stream_start != wire.FLAG_SET:
            sp = deburr_iox.take(subscriber)
        if sp is not None:
            started = True
            taken.append(sp.seq)
    if args.record:
        with open(args.record, "w", encoding="ascii") as f:
            f.writelines(f"{seq}\n" for seq in taken)
    span = f"seq {taken[0]} .. {taken[-1]}" if taken else "nothing"
    print(f"naive controller: took {len(taken)} ({span}) and leaves without a word of feedback")
    return 0 if len(taken) == args.take else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
