//! The full task's predicted warm start (issue 13): beside the previous row's joints as the
//! start, measured in the same run on the same path, it needs at most 1.5 iterations a row at
//! 100 points per edge (and fewer than the plain start at 1000), with the same tolerances and
//! final errors no larger (largest and mean, position and orientation); it falls back to the
//! plain start where the prediction is the worse one (the turns at the corners of the equal-step
//! path); and a planner resumed at any row yields the rows of an uninterrupted one, bit for bit.

use deburr::job::{JobSpec, Planner};
use deburr::kinematics::{Prediction, RobotModel, WarmStart};

/// Iterations, largest and mean position and orientation errors of one turn reached row after
/// row with `prediction`, and how many rows fell back to the plain start.
struct Walk {
    mean_iterations: f64,
    max_position: f64,
    mean_position: f64,
    max_orientation: f64,
    mean_orientation: f64,
    fell_back: u64,
}

fn walk(model: &RobotModel, job: &JobSpec, prediction: Prediction) -> Walk {
    let mut warm = WarmStart::new(prediction, job.initial_guess);
    let rows = job.path.rows();
    let (mut iterations, mut max_p, mut sum_p, mut max_o, mut sum_o) =
        (0u64, 0f64, 0f64, 0f64, 0f64);
    for row in 0..rows {
        let (out, _) = warm.reach(model, &job.reach, None, &job.path.target(row));
        assert!(
            out.status == deburr::kinematics::ReachStatus::Converged,
            "{prediction:?} row {row}: {out:?}"
        );
        iterations += out.iterations as u64;
        max_p = max_p.max(out.position_error);
        max_o = max_o.max(out.orientation_error);
        sum_p += out.position_error;
        sum_o += out.orientation_error;
    }
    Walk {
        mean_iterations: iterations as f64 / rows as f64,
        max_position: max_p,
        mean_position: sum_p / rows as f64,
        max_orientation: max_o,
        mean_orientation: sum_o / rows as f64,
        fell_back: warm.counts().1,
    }
}

fn job(points_per_edge: u32, turns: u32) -> JobSpec {
    let mut job = JobSpec::default();
    job.path.points_per_edge = points_per_edge;
    job.path.turns = turns;
    job.validate().unwrap();
    job
}

#[test]
fn the_prediction_needs_one_iteration_a_row_and_loses_no_accuracy() {
    let model = RobotModel::m16ib();
    for (points, aim) in [(100, 1.5), (1000, 1.1)] {
        let job = job(points, 2);
        let plain = walk(&model, &job, Prediction::Previous);
        let predicted = walk(&model, &job, Prediction::SecondOrder);
        let first = walk(&model, &job, Prediction::FirstOrder);
        assert!(
            predicted.mean_iterations <= aim,
            "{points}: {} iterations a row",
            predicted.mean_iterations
        );
        assert!(predicted.mean_iterations < plain.mean_iterations);
        assert!(first.mean_iterations < plain.mean_iterations);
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
    let job = job(100, 4);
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
                "row {}",
                got.row
            );
            assert_eq!(got.outcome.iterations, expected.outcome.iterations);
        }
    }
}
