#!/usr/bin/env python3
"""The feed-timed plans' durations against the time-optimal ones computed independently.

For each edge of the job's first turn, the joint path (from `feed_path`, solved by deburr's
reach on a fine grid of arc length) is time-parameterised by the `toppra` package (Pham and
Pham 2018) under the same bounds deburr's feed-timed law keeps: each joint's speed within
`speed_target` of its limit and its acceleration within `accel_target`, and the tool speed
(the derivative of arc length, added to the path as a seventh coordinate) within the feed;
at rest at both corners. No jerk bound: toppra has none. The table compares the sum over the
four edges with deburr's turn (rows x dt) at the same feed.

    cargo run --release -p deburr-bench --bin feed_path -- --robot deploy/robots/m16ib20.toml \
        --feed 66.6,150,300 > /tmp/path.json
    python3 bench/scripts/feed_toppra.py /tmp/path.json
"""

import json
import sys

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

ta.setup_logging("WARNING")


def optimal_edge(q, length, vmax, amax, feed):
    """toppra's time-optimal duration of one edge, rest to rest, s."""
    q = np.asarray(q)
    ss = np.linspace(0.0, length, len(q))
    waypoints = np.hstack([q, ss[:, None]])
    path = ta.SplineInterpolator(ss, waypoints)
    vlim = np.hstack([vmax, [feed]])
    alim = np.hstack([amax, [1e6]])
    instance = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(np.vstack([-vlim, vlim]).T),
            constraint.JointAccelerationConstraint(np.vstack([-alim, alim]).T),
        ],
        path,
        gridpoints=np.linspace(0.0, length, 2001),
        parametrizer="ParametrizeConstAccel",
    )
    trajectory = instance.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise SystemExit("toppra found no parameterisation")
    return trajectory.duration


def main():
    data = json.load(open(sys.argv[1]))
    vmax = np.asarray(data["speed_rad_s"]) * data["speed_target"]
    amax = np.asarray(data["accel_rad_s2"]) * data["accel_target"]
    print(f"robot: {data['robot']}, dt {data['dt']} s")
    print("| feed mm/s | toppra turn s (v, a) | deburr turn s (v, a, jerk) | ratio | jerk adds s | edges at feed only s |")
    print("|---:|---:|---:|---:|---:|---:|")
    for plan in data["plans"]:
        feed = plan["feed_mm_s"] / 1000.0
        optimal = [
            optimal_edge(e["q"], e["length_m"], vmax, amax, feed) for e in data["edges"]
        ]
        at_feed = sum(e["length_m"] for e in data["edges"]) / feed
        best = sum(optimal)
        ours = plan["turn_s"]
        print(
            f"| {plan['feed_mm_s']:.1f} | {best:.3f} | {ours:.3f} | {ours / best:.3f} "
            f"| {ours - best:.3f} | {at_feed:.3f} |"
        )


if __name__ == "__main__":
    main()
