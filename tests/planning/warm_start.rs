//! The full task's predicted warm start (issue 13), beside the previous row's joints as the
//! start, measured in the same run on the same rows:
//!
//! - with the smooth timing (the default; each row polished to 1e-9 m): at most 1.5 iterations a
//!   row at 100 points per edge, reach and polish together (the prediction is mostly within the
//!   tolerances already, and the polish's one Newton step does the rest), fewer than the plain
//!   start at 100 and 1000, every row polished; the Newton start (the planner's) lands within
//!   the polish's tolerances on most rows at 100 points per edge and nearly all at 1000, so it
//!   needs fewer evaluations of the forward kinematics a row than the second-order one (one,
//!   where that needs two), with errors as small;
//! - with the uniform timing (no polish): at most 1.5 iterations a row at 100 points per edge,
//!   the largest errors no larger and the mean errors smaller; it falls back to the plain start
//!   where the prediction is the worse one (the 90-degree turns at the corners);
//!
//! and a planner resumed at any row yields the rows of an uninterrupted one, bit for bit.

use deburr::job::POLISH;
use deburr::job::{JobSpec, Planner, Timing};
use deburr::kinematics::{Prediction, ReachStatus, RobotModel, WarmStart};

/// What walking a job row after row with one warm start gave.
#[derive(Debug)]
struct Walk {
    /// Reach iterations a row.
    reach: f64,
    /// Polish iterations a row.
    polish: f64,
    max_position: f64,
    mean_position: f64,
    max_orientation: f64,
    mean_orientation: f64,
    fell_back: u64,
    /// Evaluations of the forward kinematics a row.
    evaluations: f64,
}

fn walk(model: &RobotModel, job: &JobSpec, prediction: Prediction) -> Walk {
    // As the planner does: the path spaced by the job's timing for this robot, and its polish.
    let path = job.path_for(model);
    let polish = JobSpec { path, ..*job }.polish();
    assert_eq!(polish.is_some(), job.timing == Timing::Smooth);
    let mut warm = WarmStart::new(prediction, job.initial_guess);
    let rows = path.rows();
    let (mut reach, mut polished) = (0u64, 0u64);
    let (mut max_p, mut sum_p, mut max_o, mut sum_o) = (0f64, 0f64, 0f64, 0f64);
    for row in 0..rows {
        let (out, polish_iterations) =
            warm.reach(model, &job.reach, polish.as_ref(), &path.target(row));
        assert!(
            out.status == ReachStatus::Converged,
            "{prediction:?} row {row}: {out:?}"
        );
        reach += out.iterations as u64;
        polished += polish_iterations as u64;
        max_p = max_p.max(out.position_error);
        max_o = max_o.max(out.orientation_error);
        sum_p += out.position_error;
        sum_o += out.orientation_error;
    }
    Walk {
        reach: reach as f64 / rows as f64,
        polish: polished as f64 / rows as f64,
        max_position: max_p,
        mean_position: sum_p / rows as f64,
        max_orientation: max_o,
        mean_orientation: sum_o / rows as f64,
        fell_back: warm.counts().1,
        evaluations: warm.evaluations() as f64 / rows as f64,
    }
}

fn job(points_per_edge: u32, turns: u32, timing: Timing) -> JobSpec {
    let mut job = JobSpec {
        timing,
        ..JobSpec::default()
    };
    job.path.points_per_edge = points_per_edge;
    job.path.turns = turns;
    job.validate().unwrap();
    job
}

#[test]
fn with_the_smooth_timing_a_row_takes_about_one_iteration_and_every_row_is_polished() {
    let model = RobotModel::m16ib();
    for points in [100, 1000] {
        let job = job(points, 2, Timing::Smooth);
        let plain = walk(&model, &job, Prediction::Previous);
        let predicted = walk(&model, &job, Prediction::SecondOrder);
        let newton = walk(&model, &job, Prediction::Newton);
        let total = predicted.reach + predicted.polish;
        assert!(total <= 1.5, "{points}: {predicted:?}");
        assert!(total < plain.reach + plain.polish, "{points}: {plain:?}");
        assert!(newton.reach + newton.polish <= 0.5, "{points}: {newton:?}");
        // Two evaluations a row where the start needs the polish's step, one where it lands.
        let aim = if points == 100 { 1.4 } else { 1.05 };
        assert!(newton.evaluations <= aim, "{points}: {newton:?}");
        assert!(predicted.evaluations > 1.75, "{points}: {predicted:?}");
        // All three polish every row: their errors are the polish's, far below the job's
        // tolerances.
        for w in [&plain, &predicted, &newton] {
            assert!(
                w.max_position <= 1.1 * POLISH.position_tolerance.max(2e-9)
                    && w.max_orientation <= 2.0 * POLISH.orientation_tolerance,
                "{points}: {w:?}"
            );
        }
    }
}

#[test]
fn with_the_uniform_timing_the_prediction_needs_one_iteration_and_loses_no_accuracy() {
    let model = RobotModel::m16ib();
    for (points, aim) in [(100, 1.5), (1000, 1.1)] {
        let job = job(points, 2, Timing::Uniform);
        let plain = walk(&model, &job, Prediction::Previous);
        let predicted = walk(&model, &job, Prediction::SecondOrder);
        let first = walk(&model, &job, Prediction::FirstOrder);
        assert_eq!((plain.polish, predicted.polish), (0.0, 0.0));
        assert!(predicted.reach <= aim, "{points}: {predicted:?}");
        assert!(predicted.reach < plain.reach, "{points}: {plain:?}");
        assert!(first.reach < plain.reach, "{points}: {first:?}");
        assert!(predicted.max_position <= plain.max_position, "{points}");
        assert!(
            predicted.max_orientation <= plain.max_orientation,
            "{points}"
        );
        assert!(predicted.mean_position < plain.mean_position, "{points}");
        assert!(
            predicted.mean_orientation < plain.mean_orientation,
            "{points}"
        );
        // The equal-step path turns 90 degrees at each corner: there the extrapolated start is
        // the worse one and the plain start is taken.
        assert!(
            predicted.fell_back >= 4,
            "{points}: {}",
            predicted.fell_back
        );
        assert!(
            predicted.fell_back <= 2 * 4 * 3,
            "{points}: {}",
            predicted.fell_back
        );
    }
}

#[test]
fn a_resumed_planner_yields_the_uninterrupted_rows_bit_for_bit() {
    let model = RobotModel::m16ib();
    for timing in [Timing::Smooth, Timing::Uniform] {
        let job = job(100, 4, timing);
        let all: Vec<_> = Planner::new(&model, job).collect();
        for row in [
            1u64, 2, 3, 4, 57, 99, 100, 101, 102, 103, 399, 400, 401, 402, 1234, 1599,
        ] {
            let mut resumed = Planner::resumed_at(&model, job, row);
            for expected in &all[row as usize..(row as usize + 3).min(all.len())] {
                let got = resumed.next().expect("a row");
                assert_eq!(got.row, expected.row);
                assert_eq!(
                    got.outcome.joints, expected.outcome.joints,
                    "{timing:?} row {}",
                    got.row
                );
                assert_eq!(got.outcome.iterations, expected.outcome.iterations);
                assert_eq!(got.polish_iterations, expected.polish_iterations);
            }
        }
    }
}
