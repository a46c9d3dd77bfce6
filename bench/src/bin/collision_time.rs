//! `collision_time`: the collision check's cost (issue 24) on the default job of both models:
//! one state's poses, one state with every checked pair measured exactly (no pruning), one
//! state of the tracker as the check runs it (bounding-box broad phase, exact distances only
//! where a pair could come under the margin or under its smallest so far), and the whole
//! default job at a 4 ms cycle (every row and the C2 interpolant every 4 ms). Each timing is
//! the quietest of `--runs`.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin collision_time -- [--runs 20]
//! ```

use clap::Parser;
use deburr::geometry::{CellConfig, ClearanceTracker, Place};
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use deburr::offline;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// The command line.
#[derive(Parser)]
#[command(about = "Time the collision check of the default job on both models")]
struct Args {
    /// Runs of each timing (the quietest is shown).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    runs: u32,
}

fn quietest(runs: u32, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let args = Args::parse();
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
    println!("| model | pairs | poses a state | one state, all pairs exact | one state, broad phase, former | one state, all pairs, broad phase | tracker a state (job at 4 ms) | exact distances a state | states | whole job at 4 ms |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (model, file) in &models {
        let mut job = JobSpec::default();
        if let Some(g) = model.start_guess {
            job.initial_guess = g;
        }
        job.path = job.path_for(model);
        let path = job.path;
        let plan = offline::plan(model, job, |_| {}).unwrap();
        let cell = CellConfig::default();
        let scene = offline::scene_for(model, *file, &path, &cell).unwrap();
        let rows = &plan.rows;
        let mut poses = scene.poses();
        let n = rows.len() as f64;
        let pose_s = quietest(args.runs, || {
            for q in rows {
                scene.pose(black_box(q), &mut poses);
            }
            black_box(&poses);
        }) / n;
        let exact_s = quietest(args.runs, || {
            let mut sum = 0.0;
            for q in rows {
                scene.pose(q, &mut poses);
                for &pair in &scene.pairs {
                    sum += scene.distance(pair, &poses);
                }
            }
            black_box(sum);
        }) / n;
        if std::env::var_os("PER_PAIR_TRACKED").is_some() {
            let mut tracker = ClearanceTracker::new(&scene, 0.005);
            let mut last = vec![0u64; 1];
            let _ = &mut last;
            deburr::motion::for_each_servo_sample(rows, plan.dt, 0.004, |t, s| {
                scene.pose(&s.position, &mut poses);
                tracker.observe(&scene, &poses, Place { row: 0, time_s: t });
            });
            println!("{:?}", tracker.exact_per_pair(&scene));
        }
        if std::env::var_os("PER_PAIR").is_some() {
            for &pair in &scene.pairs {
                let t = quietest(3, || {
                    let mut sum = 0.0;
                    for q in rows.iter().step_by(10) {
                        scene.pose(q, &mut poses);
                        sum += scene.distance(pair, &poses);
                    }
                    black_box(sum);
                }) / (n / 10.0);
                println!("{:?} {:.2} us", scene.pair_names(pair), t * 1e6);
            }
        }
        let broad_s = quietest(args.runs, || {
            let mut count = 0usize;
            for q in rows {
                scene.pose(q, &mut poses);
                scene.pairs_within(&mut poses, 0.005, |_, _| count += 1);
            }
            black_box(count);
        }) / n;
        // The broad phase as it was before (each pair's boxes transformed per pair, GJK from
        // scratch), for the before/after figure on the same host at the same moment.
        let former_s = quietest(args.runs, || {
            let mut count = 0usize;
            for q in rows {
                scene.pose(q, &mut poses);
                for &pair in &scene.pairs {
                    if scene.lower_bound(pair, &poses) >= 0.005
                        || !scene.within(pair, &poses, 0.005)
                    {
                        continue;
                    }
                    if scene.distance(pair, &poses) < 0.005 {
                        count += 1;
                    }
                }
            }
            black_box(count);
        }) / n;
        let mut states = 0;
        let whole_s = quietest(args.runs, || {
            let r = offline::check_collisions(&scene, rows, plan.dt, 0.004, 0.005);
            states = r.states;
            black_box(r);
        });
        let mut exact = 0.0;
        let tracker_s = quietest(args.runs, || {
            let mut tracker = ClearanceTracker::new(&scene, 0.005);
            deburr::motion::for_each_servo_sample(rows, plan.dt, 0.004, |t, s| {
                scene.pose(&s.position, &mut poses);
                tracker.observe(&scene, &poses, Place { row: 0, time_s: t });
            });
            exact = tracker.exact as f64 / tracker.states as f64;
            black_box(tracker.states);
        }) / (states as f64 - n);
        println!(
            "| {} | {} | {:.2} us | {:.2} us | {:.2} us | {:.2} us | {:.2} us | {exact:.2} | {states} | {:.1} ms |",
            model.name,
            scene.pairs.len(),
            pose_s * 1e6,
            exact_s * 1e6,
            former_s * 1e6,
            broad_s * 1e6,
            tracker_s * 1e6,
            whole_s * 1e3
        );
    }
}
