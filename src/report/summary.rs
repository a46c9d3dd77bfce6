//! Statistics of a trajectory as written: errors against the path's targets by forward
//! kinematics, joint speeds against their limits, and margins to the joint limits.

use crate::job::BlockPath;
use crate::kinematics::{forward, task_errors, Joints, RobotModel, TaskMode, JOINTS};
use serde::Serialize;

/// Tolerances a row must meet against its target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerances {
    /// Metres.
    pub position_m: f64,
    /// Radians.
    pub orientation_rad: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            position_m: 1e-4,
            orientation_rad: 1e-3,
        }
    }
}

/// What a trajectory does, row by row, summarised.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrajectoryStats {
    /// Rows examined.
    pub rows: usize,
    /// Whether the rows were compared with the path's targets.
    pub compared_with_targets: bool,
    /// Largest position error by forward kinematics, metres.
    pub max_position_error_m: f64,
    /// Mean position error, metres.
    pub mean_position_error_m: f64,
    /// Row of the largest position error.
    pub worst_position_row: usize,
    /// Largest orientation error, radians.
    pub max_orientation_error_rad: f64,
    /// Mean orientation error, radians.
    pub mean_orientation_error_rad: f64,
    /// Row of the largest orientation error.
    pub worst_orientation_row: usize,
    /// Rows outside either tolerance.
    pub rows_out_of_tolerance: usize,
    /// Largest joint step per tick as a fraction of that joint's max speed x dt.
    pub max_speed_ratio: f64,
    /// The (row, joint) of the largest speed ratio, both 0-based (row = the step's later row).
    pub max_speed_at: (usize, usize),
    /// Steps faster than a joint's limit.
    pub speed_violations: usize,
    /// Smallest distance to either limit per joint, radians (negative = outside).
    pub joint_limit_margin_rad: [f64; JOINTS],
    /// Rows with a joint outside its limits.
    pub limit_violations: usize,
    /// First row with a joint outside its limits.
    pub first_limit_violation: Option<usize>,
}

/// Computes [`TrajectoryStats`]; with `targets`, row i is compared with the path's row i.
pub fn trajectory_stats(
    model: &RobotModel,
    rows: &[Joints],
    dt: f64,
    targets: Option<(&BlockPath, TaskMode)>,
    tolerances: Tolerances,
) -> TrajectoryStats {
    let mut s = TrajectoryStats {
        rows: rows.len(),
        compared_with_targets: targets.is_some(),
        max_position_error_m: 0.0,
        mean_position_error_m: 0.0,
        worst_position_row: 0,
        max_orientation_error_rad: 0.0,
        mean_orientation_error_rad: 0.0,
        worst_orientation_row: 0,
        rows_out_of_tolerance: 0,
        max_speed_ratio: 0.0,
        max_speed_at: (0, 0),
        speed_violations: 0,
        joint_limit_margin_rad: [f64::INFINITY; JOINTS],
        limit_violations: 0,
        first_limit_violation: None,
    };
    let speeds = model.max_speeds();
    for (i, q) in rows.iter().enumerate() {
        if let Some((path, task)) = targets {
            let (pe, oe) = task_errors(&forward(model, q), &path.target(i as u64), task);
            s.mean_position_error_m += pe;
            s.mean_orientation_error_rad += oe;
            if pe > s.max_position_error_m {
                s.max_position_error_m = pe;
                s.worst_position_row = i;
            }
            if oe > s.max_orientation_error_rad {
                s.max_orientation_error_rad = oe;
                s.worst_orientation_row = i;
            }
            if !(pe <= tolerances.position_m && oe <= tolerances.orientation_rad) {
                s.rows_out_of_tolerance += 1;
            }
        }
        let mut outside = false;
        for (j, joint) in model.joints.iter().enumerate() {
            let margin = (q[j] - joint.min).min(joint.max - q[j]);
            s.joint_limit_margin_rad[j] = s.joint_limit_margin_rad[j].min(margin);
            outside |= margin < 0.0;
        }
        if outside {
            s.limit_violations += 1;
            s.first_limit_violation.get_or_insert(i);
        }
        if i > 0 {
            let mut too_fast = false;
            for j in 0..JOINTS {
                let ratio = (q[j] - rows[i - 1][j]).abs() / (speeds[j] * dt);
                if ratio > s.max_speed_ratio {
                    s.max_speed_ratio = ratio;
                    s.max_speed_at = (i, j);
                }
                too_fast |= ratio > 1.0;
            }
            s.speed_violations += too_fast as usize;
        }
    }
    if !rows.is_empty() && targets.is_some() {
        s.mean_position_error_m /= rows.len() as f64;
        s.mean_orientation_error_rad /= rows.len() as f64;
    }
    s
}
