//! The real-time path allocates nothing: the library's counting global allocator (the system
//! allocator plus a per-thread counter, `deburr::alloc_count`) shows that `reach` and the exact
//! planner's `next()` make no heap allocation once constructed and warmed up. A control check
//! allocates inside the same window, so the counter is seen to count.

use crate::common;

use common::alloc::allocations_in;
use deburr::job::{BlockPath, JobSpec, Planner, Profile};
use deburr::kinematics::{reach, Joints, ReachConfig, ReachStatus, RobotModel, TaskMode};
use std::hint::black_box;

#[test]
fn the_counter_counts() {
    let n = allocations_in(|| {
        let v: Vec<u64> = black_box(Vec::with_capacity(1000));
        black_box(&v);
        let mut s = String::new();
        for i in 0..100 {
            s.push_str(&i.to_string());
        }
        black_box(&s);
    });
    assert!(n >= 2, "the counting allocator saw {n} allocations");
}

/// 1000 reaches along the path (1000 points per edge), each warm-started from the previous
/// one, in the full and free-spin task modes: no allocation.
#[test]
fn reach_does_not_allocate() {
    let model = RobotModel::m16ib();
    let path = BlockPath {
        points_per_edge: 1000,
        ..BlockPath::default()
    };
    let targets: Vec<_> = (0..1001).map(|row| path.target(row)).collect();
    for task in [TaskMode::Full, TaskMode::FreeSpin] {
        let config = ReachConfig {
            task,
            ..ReachConfig::default()
        };
        // Warm up: the first row from the seed guess.
        let first = reach(
            &model,
            &config,
            &targets[0],
            &Joints::from(deburr::job::SEED_GUESS),
        );
        let mut q = first.joints;
        let mut converged = 0usize;
        let mut iterations = 0u64;
        let n = allocations_in(|| {
            for target in &targets[1..] {
                let out = reach(&model, &config, black_box(target), &q);
                converged += (out.status == ReachStatus::Converged) as usize;
                iterations += out.iterations as u64;
                q = out.joints;
            }
        });
        assert_eq!(n, 0, "{task:?}: {n} allocations in 1000 reaches");
        assert!(iterations >= 1000, "{task:?}: the reaches did work");
        if task == TaskMode::Full {
            assert_eq!(converged, 1000, "the full-task reaches all converge");
        }
    }
}

/// The exact planner's `next()` on the default job (the feed timing): 1000 rows after
/// construction and a warm-up row, no allocation.
#[test]
fn planner_next_does_not_allocate() {
    let model = RobotModel::m16ib();
    let job = JobSpec::default();
    assert_eq!(job.profile, Profile::Exact);
    job.validate().unwrap();
    let mut planner = Planner::new(&model, job);
    let first = planner.next().expect("row 0");
    assert!(first.is_good(), "{first:?}");
    let mut good = 0usize;
    let mut last_row = 0u64;
    let n = allocations_in(|| {
        for _ in 0..1000 {
            let row = planner.next().expect("the job has over 1600 rows");
            good += row.is_good() as usize;
            last_row = row.row;
            black_box(&row);
        }
    });
    assert_eq!(n, 0, "{n} allocations in 1000 planner rows");
    assert_eq!((good, last_row), (1000, 1000));
}

/// The streaming planner's warm-up before a burst (`Planner::warm_up`: the next row's work on a
/// copy) allocates nothing and leaves the rows bit-identical to a planner never warmed up, for
/// the full task and the free spin (whose closed turn the copy carries).
#[test]
fn a_warm_up_allocates_nothing_and_changes_no_row() {
    let model = RobotModel::m16ib();
    for task in [TaskMode::Full, TaskMode::FreeSpin] {
        let mut job = JobSpec::default();
        job.path.turns = 1;
        job.reach.task = task;
        let mut warmed = Planner::new(&model, job);
        let plain: Vec<_> = Planner::new(&model, job).collect();
        let mut warm_ups = 0u64;
        let mut rows = Vec::with_capacity(plain.len());
        let n = allocations_in(|| {
            for k in 0..plain.len() {
                if k % 33 == 0 {
                    warm_ups += (warmed.warm_up() > 0) as u64;
                }
                rows.push(warmed.next().expect("a row"));
            }
        });
        assert_eq!(n, 0, "{task:?}: {n} allocations");
        assert_eq!(warm_ups, plain.len().div_ceil(33) as u64);
        for (a, b) in rows.iter().zip(&plain) {
            assert_eq!(a.outcome.joints, b.outcome.joints, "{task:?} row {}", a.row);
            assert_eq!(a.outcome.iterations, b.outcome.iterations);
        }
    }
}
