//! The feed-timed law as a library, on the seed's table read from its file: a joint speed
//! limit lowered until it binds slows the tool only where it does, and the feed report (by FK of
//! the planned rows) names that joint and limit; every other stretch below the feed is a ramp
//! from or to rest at a corner; the rows keep every limit.

use deburr::job::{feed_report, BlockPath, JobSpec, Planner, TARGET_SPEED_RATIO};
use deburr::kinematics::{Joints, ReachConfig, RobotModel, TaskMode};
use deburr::motion::{limit_ratios, JointLimits};

fn seed_table() -> RobotModel {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib.toml");
    RobotModel::from_toml_str(&std::fs::read_to_string(file).unwrap(), file).unwrap()
}

/// The rows of a one-turn job at `feed` mm/s on `model`, full task, 40 ms, and its layout.
fn plan(model: &RobotModel, feed: f64) -> (Vec<Joints>, BlockPath) {
    let job = JobSpec {
        path: BlockPath {
            turns: 1,
            feed_mm_s: Some(feed),
            ..BlockPath::default()
        },
        reach: ReachConfig {
            task: TaskMode::Full,
            ..ReachConfig::default()
        },
        ..JobSpec::default()
    };
    job.validate().unwrap();
    let planner = Planner::new(model, job);
    let layout = planner.job().path;
    let rows: Vec<Joints> = planner
        .map(|r| {
            assert!(r.is_good(), "row {} failed: {:?}", r.row, r.outcome.status);
            r.outcome.joints
        })
        .collect();
    assert_eq!(rows.len() as u64, layout.rows_per_turn());
    (rows, layout)
}

#[test]
fn a_binding_joint_speed_slows_the_feed_only_where_it_binds_and_is_named() {
    let free = seed_table();
    let (rows, layout) = plan(&free, 66.6);
    let report = feed_report(&free, &rows, 0.04, &layout).expect("a feed-timed layout");
    assert!(
        report.stretches.iter().all(|s| s.kind.starts_with("ramp")),
        "{report:#?}"
    );
    // J4 peaks at about 52 deg/s on this job: a limit of 40 deg/s binds where it is fast.
    let j4_peak = rows
        .windows(2)
        .map(|w| ((w[1][3] - w[0][3]) / 0.04).abs())
        .fold(0.0, f64::max);
    let mut slow = free.clone();
    slow.joints[3].max_speed = 40f64.to_radians();
    assert!(
        j4_peak > 40f64.to_radians(),
        "J4 at most {} deg/s",
        j4_peak.to_degrees()
    );
    let (rows, layout) = plan(&slow, 66.6);
    let r = limit_ratios(&rows, 0.04, &JointLimits::of(&slow));
    assert!(r.within_limits(), "{r:?}");
    assert!(r.speed.ratio <= TARGET_SPEED_RATIO * 1.01, "{r:?}");
    let report = feed_report(&slow, &rows, 0.04, &layout).unwrap();
    // Slowed by J4's speed, held near its share of the limit (no slower than it needs), where
    // J4 is fast: every stretch below the feed that is not a ramp says so.
    let bound: Vec<_> = report
        .stretches
        .iter()
        .filter(|s| !s.kind.starts_with("ramp"))
        .collect();
    assert!(!bound.is_empty(), "{report:#?}");
    for s in &bound {
        assert_eq!((s.joint, s.limit), (3, "speed"), "{s:?}");
        assert!(s.ratio >= 0.85 * TARGET_SPEED_RATIO, "{s:?}");
        assert!(s.last_row - s.first_row >= 5, "{s:?}");
    }
    // Elsewhere at the feed: the edges without a slow-down keep it over 90 % of their length.
    let slowed_edges: Vec<u32> = bound.iter().map(|s| s.edge).collect();
    for (e, share) in report.within_share.iter().enumerate() {
        if !slowed_edges.contains(&(e as u32)) {
            assert!(*share >= 0.9, "edge {e}: {share}");
        }
    }
}
