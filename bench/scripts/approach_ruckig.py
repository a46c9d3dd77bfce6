#!/usr/bin/env python3
"""The link's approach move against Ruckig's time-optimal synchronized state-to-state motion.

For each move `approach_profile` prints (the rest-to-rest profile `JointMove` plans, smoothstep
ramps and a cruise, in the controller's degrees, sampled at the robot cycle; and the duration of
the septic profile the link used before), the `ruckig` package (Berscheid and
Kroeger 2021, the C++ library's own Python binding) computes the time-optimal jerk-limited
motion from rest at the start to rest at the goal under the same per-joint velocity,
acceleration and jerk limits, with every joint synchronized to arrive together (Ruckig's
`Synchronization.Time`, its default). The table gives the three durations, the ratios to
Ruckig's, and the largest limit ratios of the link's move (its samples' finite differences,
deburr's meter) and of Ruckig's (its trajectory sampled at the same cycle, differences too).

    cargo run --release -p deburr-bench --bin approach_profile > /tmp/approach.json
    python3 bench/scripts/approach_ruckig.py /tmp/approach.json
"""

import json
import sys

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory


def ruckig_move(case):
    """Ruckig's synchronized time-optimal trajectory of one case."""
    dofs = len(case["from_deg"])
    otg = Ruckig(dofs)
    inp = InputParameter(dofs)
    inp.current_position = case["from_deg"]
    inp.current_velocity = [0.0] * dofs
    inp.current_acceleration = [0.0] * dofs
    inp.target_position = case["to_deg"]
    inp.target_velocity = [0.0] * dofs
    inp.target_acceleration = [0.0] * dofs
    inp.max_velocity = case["velocity_deg_s"]
    inp.max_acceleration = case["acceleration_deg_s2"]
    inp.max_jerk = case["jerk_deg_s3"]
    trajectory = Trajectory(dofs)
    result = otg.calculate(inp, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise SystemExit(f"ruckig failed on {case['robot']} {case['start']}: {result}")
    return trajectory


def sampled_ratios(trajectory, case):
    """The largest finite-difference ratios of the trajectory sampled at the cycle."""
    dt = case["cycle_s"]
    n = int(np.ceil(trajectory.duration / dt))
    q = [case["from_deg"]] * 3
    q += [trajectory.at_time(min(k * dt, trajectory.duration))[0] for k in range(1, n + 1)]
    q += [case["to_deg"]] * 3
    q = np.asarray(q)
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    j = np.diff(a, axis=0) / dt
    lim = [case["velocity_deg_s"], case["acceleration_deg_s2"], case["jerk_deg_s3"]]
    return [np.max(np.abs(d) / np.asarray(l)) for d, l in zip((v, a, j), lim)]


def main():
    data = json.load(open(sys.argv[1]))
    print(
        "| robot | start | limits | septic (before) s | move s | Ruckig s "
        "| septic / Ruckig | move / Ruckig | move's ratios v / a / j | Ruckig's ratios v / a / j |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case in data["cases"]:
        trajectory = ruckig_move(case)
        r = sampled_ratios(trajectory, case)
        s = case["move_ratios"]
        t = trajectory.duration
        robot = case["robot"].split(" (")[0]
        print(
            f"| {robot} | {case['start']} | {case['limits_pct']:.0f} % "
            f"| {case['septic_s']:.3f} | {case['move_s']:.3f} | {t:.3f} "
            f"| {case['septic_s'] / t:.2f}x | {case['move_s'] / t:.2f}x "
            f"| {s[0]:.2f} / {s[1]:.2f} / {s[2]:.2f} | {r[0]:.2f} / {r[1]:.2f} / {r[2]:.2f} |"
        )


if __name__ == "__main__":
    main()
