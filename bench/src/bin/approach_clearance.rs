//! `approach_clearance`: what the collision check sees of the robot link's approach (issue 24):
//! first the direct jerk-limited joint move from the robot's home (all controller joints at 0, `deburr robot-sim`'s power-on position) to the
//! default job's first row at 10 % of the model's limits, sampled at 4 ms, on both models. It
//! prints the closest pairs over the move and the burr tip's distance to the block (a pair the
//! job's check leaves out, as the tip cuts the edge) when the tool point is still 50 and 20 mm
//! from its goal; then the approach `deburr controller --robot-link` takes from there
//! (`app::route_approach`: through the via position 50 mm above the first row when that is
//! clear), its route, length and smallest clearance, and the time its check takes.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin approach_clearance
//! ```

use deburr::app::{route_approach, ApproachCheck, DEFAULT_APPROACH_LIFT_MM};
use deburr::geometry::{CellConfig, ClearanceTracker, Place, BLOCK};
use deburr::job::JobSpec;
use deburr::kinematics::{forward, RobotModel};
use deburr::link::{ApproachRequest, AxisLimits, JointMove};
use deburr::offline;
use std::path::Path;
use std::time::{Duration, Instant};

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let m16ib20 = root.join("deploy/robots/m16ib20.toml");
    let models = [
        (RobotModel::m16ib(), None),
        (
            RobotModel::from_toml_str(&std::fs::read_to_string(&m16ib20).unwrap(), "m16ib20.toml")
                .unwrap(),
            Some(m16ib20.as_path()),
        ),
    ];
    for (model, file) in &models {
        let mut job = JobSpec::default();
        if let Some(g) = model.start_guess {
            job.initial_guess = g;
        }
        job.path = job.path_for(model);
        let path = job.path;
        let plan = offline::plan(model, job, |_| {}).unwrap();
        let scene = offline::scene_for(model, *file, &path, &CellConfig::default()).unwrap();
        let to = model.convention.to_controller_deg(&plan.rows[0]);
        let cycle = 0.004;
        let mv = JointMove::plan(
            [0.0; 6],
            to,
            &AxisLimits::of_model(model).scaled(0.10),
            cycle,
        );
        let goal = forward(model, &plan.rows[0]).position;
        let tip = scene
            .bodies
            .iter()
            .position(|b| b.name == "burr tip")
            .unwrap();
        let block = scene.bodies.iter().position(|b| b.name == BLOCK).unwrap();
        let mut tracker = ClearanceTracker::new(&scene, 0.005);
        let mut poses = scene.poses();
        let mut tip_at = [f64::INFINITY; 2];
        for n in 0..=mv.cycles() {
            let q = model.convention.from_controller_deg(&mv.at(n));
            scene.pose(&q, &mut poses);
            tracker.observe(
                &scene,
                &poses,
                Place {
                    row: 0,
                    time_s: n as f64 * cycle,
                },
            );
            let away = (forward(model, &q).position - goal).norm();
            for (k, limit) in [0.050, 0.020].iter().enumerate() {
                if away >= *limit {
                    let d = scene.distance((tip.min(block), tip.max(block)), &poses);
                    tip_at[k] = tip_at[k].min(d);
                }
            }
        }
        println!(
            "{}: approach of {:.2} s from home; burr tip to block while the tool point is >= 50 mm from its goal: {:.1} mm, >= 20 mm: {:.1} mm",
            model.name,
            mv.cycles() as f64 * cycle,
            tip_at[0] * 1e3,
            tip_at[1] * 1e3
        );
        let mut pairs = tracker.pairs(&scene);
        pairs.sort_by(|a, b| a.min_clearance_m.total_cmp(&b.min_clearance_m));
        for p in pairs.iter().take(5) {
            println!(
                "  {:>8.1} mm  {} / {} at t = {:.2} s",
                p.min_clearance_m * 1e3,
                p.a,
                p.b,
                p.at.time_s
            );
        }
        for c in tracker.collisions(&scene) {
            println!("  COLLISION {c}");
        }
        let check = ApproachCheck {
            scene: scene.clone(),
            clearance_m: 0.005,
            lift_m: DEFAULT_APPROACH_LIFT_MM * 1e-3,
            block_centre: path.centre,
        };
        let request = ApproachRequest {
            from_deg: [0.0; 6],
            to_deg: to,
            limits: AxisLimits::of_model(model).scaled(0.10),
            cycle: Duration::from_secs_f64(cycle),
        };
        let started = Instant::now();
        let routed = route_approach(model, &check, &request);
        let took = started.elapsed();
        match routed {
            Ok(r) => {
                let s = &r.summary;
                println!(
                    "  routed: {} ({:.2} s, {} states checked in {:.1} ms): smallest clearance {:.1} mm, {} at t = {:.2} s; via {:?}",
                    s.route,
                    r.approach.cycles() as f64 * cycle,
                    s.checked_states,
                    took.as_secs_f64() * 1e3,
                    s.min_clearance_mm.unwrap_or(f64::NAN),
                    s.closest_pair.as_deref().unwrap_or("-"),
                    s.closest_at_s.unwrap_or(f64::NAN),
                    s.via_deg.iter().map(|v| v.map(|x| (x * 10.0).round() / 10.0)).collect::<Vec<_>>()
                );
            }
            Err(e) => println!(
                "  routed: REFUSED in {:.1} ms: {e}",
                took.as_secs_f64() * 1e3
            ),
        }
    }
}
