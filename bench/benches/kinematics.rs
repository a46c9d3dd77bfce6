//! Criterion benchmarks of the kinematic core: forward kinematics, the Jacobian, one reach along
//! the path warm-started from the previous row's joints (100 and 1000 points per edge) beside the
//! seed profile's reach and (feature `peers`) the peer solvers on the same poses, the planner's
//! own warm-started reach (the predicted start), each piece of a reach on its own (`pieces_100`:
//! pose and joint axes, Jacobian, task errors, the 6x6 and the wrist-split solves, the
//! predictor), the whole 16000-row plan, and the free spin beside the full task: its reach along
//! its closed turn, its plan, and what its planner's start (the closed-turn search) and a resume
//! cost. Run with
//! `cargo bench -p deburr-bench --features peers --bench kinematics` (without `--features
//! peers`: deburr's lines only, no cmake needed).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use deburr::job::Planner;
use deburr::kinematics::seed_reach;
use deburr::kinematics::{
    forward, joint_axes, pose_and_jacobian, reach, task_errors, Prediction, RobotModel, TaskMode,
    WarmStart,
};
use deburr::kinematics::{solve6, wrist_split_step};
#[cfg(feature = "peers")]
use deburr_bench::peers::{IkGeoPeer, KPeer};
use deburr_bench::{job, PathCase};
use nalgebra::Vector6;
use std::hint::black_box;
use std::time::Duration;

/// A cycling row index: 0, 1, .., n-1, 0, ..
struct Cycle {
    next: usize,
    len: usize,
}

impl Cycle {
    fn new(len: usize) -> Cycle {
        Cycle { next: 0, len }
    }

    #[inline(always)]
    fn step(&mut self) -> usize {
        let i = self.next;
        self.next += 1;
        if self.next == self.len {
            self.next = 0;
        }
        i
    }
}

fn case(points_per_edge: u32) -> PathCase {
    PathCase::new(points_per_edge)
        .unwrap_or_else(|e| panic!("the path at {points_per_edge} points per edge: {e}"))
}

fn kinematics(c: &mut Criterion) {
    let case = case(100);
    let model = &case.model;
    let mut group = c.benchmark_group("kinematics");
    let mut cycle = Cycle::new(case.len());
    group.bench_function("forward", |b| {
        b.iter(|| forward(model, black_box(&case.joints[cycle.step()])))
    });
    group.bench_function("pose_and_jacobian", |b| {
        b.iter(|| pose_and_jacobian(model, black_box(&case.joints[cycle.step()])))
    });
    group.finish();
}

fn reach_along_path(c: &mut Criterion, points_per_edge: u32) {
    let case = case(points_per_edge);
    let (model, config) = (&case.model, &case.config);
    let mut group = c.benchmark_group(format!("reach_{points_per_edge}"));
    let mut cycle = Cycle::new(case.len());
    group.bench_function("deburr", |b| {
        b.iter(|| {
            let i = cycle.step();
            reach(
                model,
                config,
                black_box(&case.targets[i]),
                black_box(case.start(i)),
            )
        })
    });
    group.bench_function("seed_profile", |b| {
        b.iter(|| {
            let i = cycle.step();
            seed_reach(
                model,
                black_box(&case.targets[i]),
                black_box(case.start(i)),
                config.gain,
            )
        })
    });
    // The planner's reach (`newton`): the warm start predicted from the rows before (it carries
    // them from call to call; the path is closed, so row 0 follows the last row), with the
    // polish the planner gives each row of the (smooth) default job; beside it the simpler
    // predictions.
    for (name, prediction) in [
        ("deburr_warm_start_newton", Prediction::Newton),
        ("deburr_warm_start_second_order", Prediction::SecondOrder),
        ("deburr_warm_start_first_order", Prediction::FirstOrder),
        ("deburr_warm_start_previous", Prediction::Previous),
    ] {
        let mut warm = WarmStart::new(prediction, *case.start(0));
        for row in 0..case.len() {
            warm.reach(model, config, case.polish.as_ref(), &case.targets[row]);
        }
        group.bench_function(name, |b| {
            b.iter(|| {
                let i = cycle.step();
                warm.reach(
                    model,
                    config,
                    case.polish.as_ref(),
                    black_box(&case.targets[i]),
                )
            })
        });
    }
    #[cfg(feature = "peers")]
    peers(&mut group, &case, &mut cycle);
    group.finish();
}

/// Each piece of a reach on its own, at the planned joints of the 100-points-per-edge path: what
/// one iteration is made of (evaluation, errors, step) and what the predicted start adds.
fn pieces(c: &mut Criterion) {
    let case = case(100);
    let (model, config) = (&case.model, &case.config);
    let axes: Vec<_> = case.joints.iter().map(|q| joint_axes(model, q)).collect();
    // Each row's first step: the error twist at the previous row's joints, as the reach forms it.
    let steps: Vec<Vector6<f64>> = (0..case.len())
        .map(|i| {
            let a = &axes[(i + case.len() - 1) % case.len()];
            let dp = (case.targets[i].position - a.tool.position) * config.gain;
            let q = a.tool.rotation;
            let qf = case.targets[i].rotation;
            let dq = deburr::kinematics::orientation_error_vector(&q, &qf) * config.gain;
            Vector6::new(dq.x, dq.y, dq.z, dp.x, dp.y, dp.z)
        })
        .collect();
    let mut group = c.benchmark_group("pieces_100");
    let mut cycle = Cycle::new(case.len());
    group.bench_function("joint_axes", |b| {
        b.iter(|| joint_axes(model, black_box(&case.joints[cycle.step()])))
    });
    group.bench_function("jacobian_from_axes", |b| {
        b.iter(|| black_box(&axes[cycle.step()]).jacobian())
    });
    group.bench_function("task_errors", |b| {
        b.iter(|| {
            let i = cycle.step();
            task_errors(
                black_box(&axes[i].tool),
                black_box(&case.targets[i]),
                TaskMode::Full,
            )
        })
    });
    group.bench_function("solve6", |b| {
        b.iter(|| {
            let i = cycle.step();
            solve6(black_box(axes[i].jacobian()), black_box(steps[i]))
        })
    });
    group.bench_function("wrist_split_step", |b| {
        b.iter(|| {
            let i = cycle.step();
            wrist_split_step(black_box(&axes[i]), black_box(&steps[i]))
        })
    });
    for (name, prediction) in [
        ("predict_second_order", Prediction::SecondOrder),
        ("predict_first_order", Prediction::FirstOrder),
    ] {
        // For each row, a warm start that has reached the three rows before it, made beforehand.
        let histories: Vec<WarmStart> = (0..case.len())
            .map(|i| {
                let n = case.len();
                let mut w = WarmStart::new(prediction, case.joints[(i + n - 4) % n]);
                for back in (1..=3).rev() {
                    w.reach(
                        model,
                        config,
                        case.polish.as_ref(),
                        &case.targets[(i + n - back) % n],
                    );
                }
                w
            })
            .collect();
        group.bench_function(name, |b| {
            b.iter(|| {
                let i = cycle.step();
                black_box(&histories[i]).predict(black_box(&case.targets[i].position))
            })
        });
    }
    group.finish();
}

/// The peer solvers' lines of a reach group, on the same poses.
#[cfg(feature = "peers")]
fn peers(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    case: &PathCase,
    cycle: &mut Cycle,
) {
    let (model, config) = (&case.model, &case.config);
    let k = KPeer::new(model, config);
    let geo = IkGeoPeer::new(model).unwrap_or_else(|e| panic!("ik-geo cannot model the arm: {e}"));
    let k_targets: Vec<_> = case.targets.iter().map(|t| k.target(t)).collect();
    let geo_targets: Vec<_> = case.targets.iter().map(|t| geo.target(t)).collect();
    // Includes putting the arm at the start joints, which k's API needs before each solve.
    group.bench_function("k_jacobian_ik", |b| {
        b.iter(|| {
            let i = cycle.step();
            k.set_start(case.start(i))
                .expect("start joints are inside the limits");
            k.solve(black_box(&k_targets[i]))
        })
    });
    group.bench_function("ik_geo_spherical_two_parallel", |b| {
        b.iter(|| {
            let i = cycle.step();
            geo.solve(black_box(&geo_targets[i]), black_box(case.start(i)))
        })
    });
}

fn reach_100(c: &mut Criterion) {
    reach_along_path(c, 100);
}

fn reach_1000(c: &mut Criterion) {
    reach_along_path(c, 1000);
}

fn plan(c: &mut Criterion) {
    let model = RobotModel::m16ib();
    let mut group = c.benchmark_group("plan");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(10));
    for (points_per_edge, turns) in [(100, 4), (1000, 4)] {
        let job = job(points_per_edge, turns);
        let rows = job.path.rows();
        group.throughput(Throughput::Elements(rows));
        group.bench_function(format!("{rows}_rows"), |b| {
            b.iter(|| {
                let good = Planner::new(&model, black_box(job))
                    .filter(|r| r.is_good())
                    .count();
                assert_eq!(good as u64, rows);
            })
        });
    }
    group.finish();
}

/// The free spin's reach along its own planned turn beside the full task's along its own, in
/// one group so that the ratio is measured side by side (issue 14: the same speed class).
fn free_spin_reach(c: &mut Criterion) {
    for points_per_edge in [100, 1000] {
        let full = case(points_per_edge);
        let free = PathCase::with_task(points_per_edge, TaskMode::FreeSpin)
            .unwrap_or_else(|e| panic!("the free-spin path at {points_per_edge}: {e}"));
        let mut group = c.benchmark_group(format!("free_spin_{points_per_edge}"));
        for (name, case) in [("full_task_reach", &full), ("free_spin_reach", &free)] {
            let mut cycle = Cycle::new(case.len());
            group.bench_function(name, |b| {
                b.iter(|| {
                    let i = cycle.step();
                    reach(
                        &case.model,
                        &case.config,
                        black_box(&case.targets[i]),
                        black_box(case.start(i)),
                    )
                })
            });
        }
        group.finish();
    }
}

/// The free-spin plan (4 turns) beside the full task's, the free-spin planner's start (it
/// searches the closed turn), and a resume at the last row of 40 turns (the rows of one turn
/// after the start's search).
fn free_spin_plan(c: &mut Criterion) {
    let model = RobotModel::m16ib();
    let mut group = c.benchmark_group("free_spin_plan");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    for points_per_edge in [100, 1000] {
        for task in [TaskMode::Full, TaskMode::FreeSpin] {
            let mut job = job(points_per_edge, 4);
            job.reach.task = task;
            let rows = job.path.rows();
            group.bench_function(format!("{task:?}_{rows}_rows"), |b| {
                b.iter(|| {
                    let good = Planner::new(&model, black_box(job))
                        .filter(|r| r.is_good())
                        .count();
                    assert_eq!(good as u64, rows);
                })
            });
        }
        let mut job = job(points_per_edge, 40);
        job.reach.task = TaskMode::FreeSpin;
        group.bench_function(format!("planner_start_{points_per_edge}"), |b| {
            b.iter(|| Planner::new(&model, black_box(job)).closed_turn().copied())
        });
        let last = job.path.rows() - 1;
        group.bench_function(
            format!("resume_last_row_of_40_turns_{points_per_edge}"),
            |b| b.iter(|| Planner::resumed_at(&model, black_box(job), last).next_row()),
        );
    }
    group.finish();
}

criterion_group!(
    benches,
    kinematics,
    pieces,
    reach_100,
    reach_1000,
    plan,
    free_spin_reach,
    free_spin_plan
);
criterion_main!(benches);
