//! `approach_profile`: the input of the Ruckig comparison (`bench/scripts/approach_ruckig.py`):
//! the robot link's approach moves as `JointMove` plans them (rest to rest, all joints on one
//! profile: smoothstep ramps and a cruise, in the controller's degrees, sampled at the robot
//! cycle) and the septic profile's duration the link used before, on both models, from the robot's
//! home (all joints at 0, `deburr robot-sim`'s power-on position) and from three other starts
//! to the default job's first row, at 10 % (the link's default `--approach-pct`) and 100 % of
//! the model's limits: each move's start, goal, limits, duration and the largest finite
//! differences its samples show against the limits. Written as JSON to stdout.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin approach_profile > /tmp/approach.json
//! python3 bench/scripts/approach_ruckig.py /tmp/approach.json
//! ```

use deburr::job::JobSpec;
use deburr::kinematics::{Joints, RobotModel, JOINTS};
use deburr::link::{AxisLimits, JointMove};
use deburr::motion::{JointLimits, RatioMeter};
use deburr::offline;
use serde_json::json;
use std::path::Path;

/// The robot cycle the moves are sampled at, s.
const CYCLE_S: f64 = 0.004;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let m16ib20 = root.join("deploy/robots/m16ib20.toml");
    let models = [
        RobotModel::m16ib(),
        RobotModel::from_toml_str(
            &std::fs::read_to_string(&m16ib20).expect("deploy/robots/m16ib20.toml"),
            "m16ib20.toml",
        )
        .expect("the shipped model parses"),
    ];
    let mut cases = Vec::new();
    for model in &models {
        let mut job = JobSpec::default();
        if let Some(g) = model.start_guess {
            job.initial_guess = g;
        }
        job.path = job.path_for(model);
        let plan = offline::plan(model, job, |_| {}).expect("the default job plans");
        let to = model.convention.to_controller_deg(&plan.rows[0]);
        // Home, and three starts off the goal: one joint far, all joints a little, the wrist.
        let starts: [(&str, [f64; JOINTS]); 4] = [
            ("home", [0.0; JOINTS]),
            ("J1 -60 deg", offset(&to, [-60.0, 0.0, 0.0, 0.0, 0.0, 0.0])),
            (
                "all 15 deg",
                offset(&to, [15.0, -15.0, 15.0, -15.0, 15.0, -15.0]),
            ),
            (
                "wrist 90 deg",
                offset(&to, [0.0, 0.0, 0.0, 90.0, -45.0, 90.0]),
            ),
        ];
        for pct in [10.0, 100.0] {
            let limits = AxisLimits::of_model(model).scaled(pct / 100.0);
            for (name, from) in &starts {
                let mv = JointMove::plan(*from, to, &limits, CYCLE_S);
                let meter_limits = JointLimits {
                    speed: Joints::from(limits.velocity),
                    accel: Joints::from(limits.acceleration),
                    jerk: Joints::from(limits.jerk),
                };
                let mut meter = RatioMeter::from_rest(meter_limits, CYCLE_S, &Joints::from(*from));
                for n in 1..=mv.cycles() + 3 {
                    meter.push(&Joints::from(mv.at(n)));
                }
                let r = meter.ratios();
                cases.push(json!({
                    "robot": model.name,
                    "start": name,
                    "limits_pct": pct,
                    "from_deg": from,
                    "to_deg": to,
                    "velocity_deg_s": limits.velocity,
                    "acceleration_deg_s2": limits.acceleration,
                    "jerk_deg_s3": limits.jerk,
                    "cycle_s": CYCLE_S,
                    "move_s": mv.cycles() as f64 * CYCLE_S,
                    "move_ratios": [r.speed.ratio, r.accel.ratio, r.jerk.ratio],
                    "septic_s": septic_s(from, &to, &limits),
                }));
            }
        }
    }
    println!("{}", json!({ "cases": cases }));
}

/// The duration of the septic `35 x^4 - 84 x^5 + 70 x^6 - 20 x^7` the link's approach used
/// before (peaks 2.1875 D/T, 7.5132 D/T^2, 52.5 D/T^3), in whole cycles.
fn septic_s(from: &[f64; JOINTS], to: &[f64; JOINTS], limits: &AxisLimits) -> f64 {
    let mut t: f64 = 0.0;
    for i in 0..JOINTS {
        let d = (to[i] - from[i]).abs();
        t = t
            .max(2.1875 * d / limits.velocity[i])
            .max((7.513_188_403_8 * d / limits.acceleration[i]).sqrt())
            .max((52.5 * d / limits.jerk[i]).cbrt());
    }
    ((t / CYCLE_S).ceil().max(3.0)) * CYCLE_S
}

/// `q` moved by `by` degrees, joint by joint.
fn offset(q: &[f64; JOINTS], by: [f64; JOINTS]) -> [f64; JOINTS] {
    std::array::from_fn(|i| q[i] + by[i])
}
