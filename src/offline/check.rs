//! `deburr check` as a library call: any trajectory's joint limits, speeds, accelerations and
//! jerks against the robot (at its dt and after servo-rate interpolation), and, where its rows
//! are whole turns of the path layout, every pose against its target (the one path check), with
//! the verdict.

use crate::job::check::{
    trajectory_stats, whole_turns, PathCheck, Tolerances, TrajectoryStats, SINGULAR_CONDITION,
};
use crate::job::{feed_report, timed_layout, BlockPath, FeedReport, Spacing, Timing};
use crate::kinematics::{RobotModel, TaskMode};
use crate::motion::{motion_check, MotionCheck};
use crate::trj::Trajectory;
use std::path::Path;

/// What the check of one trajectory found.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckReport {
    /// The file checked.
    pub file: String,
    /// The header's time step, seconds.
    pub dt: f64,
    /// The robot model's name.
    pub robot: String,
    /// Rows per edge of the layout the rows were compared with (or would have been).
    pub points_per_edge: u32,
    /// With a feed, the feed-timed layout's rows per turn (whether or not the rows fit it).
    pub feed_turn_rows: Option<u64>,
    /// The layout the rows were compared with, if they are whole turns of it.
    pub layout: Option<BlockPath>,
    /// The tolerances a pose must meet.
    pub tolerances: Tolerances,
    /// Limits, speeds and (with a layout) pose errors.
    pub stats: TrajectoryStats,
    /// Velocity, acceleration and jerk against the limits, at dt and at the servo cycles.
    pub motion: MotionCheck,
    /// With a feed-timed layout: the tool's feed by FK of the rows, and where it is below.
    pub feed: Option<FeedReport>,
}

/// Checks `trajectory` (read from `file`) on `model`: against `path` (the block and its rows
/// per edge) where its rows are whole turns of it (the targets of `timing` at the file's dt),
/// errors measured in `task`, judged by the reach's default tolerances; and its motion against
/// the joints' speed, acceleration and jerk limits.
pub fn check_trajectory(
    file: &Path,
    trajectory: &Trajectory,
    model: &RobotModel,
    path: &BlockPath,
    task: TaskMode,
    timing: Timing,
) -> CheckReport {
    let points_per_edge = path.points_per_edge;
    let tolerances = Tolerances::default();
    let timed = timed_layout(model, path, trajectory.dt, task, timing);
    let layout = whole_turns(&timed, trajectory.rows.len());
    let feed_turn_rows = matches!(timed.spacing, Spacing::Feed(_)).then(|| timed.rows_per_turn());
    let check = layout.map(|l| PathCheck::new(model, l, task, tolerances));
    CheckReport {
        file: file.display().to_string(),
        dt: trajectory.dt,
        robot: model.name.clone(),
        points_per_edge,
        feed_turn_rows,
        layout,
        tolerances,
        stats: trajectory_stats(model, &trajectory.rows, trajectory.dt, check.as_ref()),
        motion: motion_check(model, &trajectory.rows, trajectory.dt),
        feed: layout.and_then(|l| feed_report(model, &trajectory.rows, trajectory.dt, &l)),
    }
}

/// The singularity measures of `s` in one line (lines are file lines: row r is line r + 2).
pub fn singularity_line(s: &TrajectoryStats) -> String {
    let wrist = match s.min_wrist_clearance_deg {
        Some(w) => format!(
            "J5 at least {w:.1} deg from the wrist singularity (line {})  ",
            s.min_wrist_clearance_row + 2
        ),
        None => String::new(),
    };
    format!(
        "singularity             {wrist}Jacobian condition at most {:.1} (line {}; refused above {SINGULAR_CONDITION})",
        s.max_condition_number,
        s.max_condition_row + 2
    )
}

impl CheckReport {
    /// The report as `deburr check` prints it (lines are file lines: row r is line r + 2).
    pub fn text(&self) -> String {
        let s = &self.stats;
        let tol = &self.tolerances;
        let mut out = format!(
            "{}: {} rows, dt {} s, robot {}\n",
            self.file, s.rows, self.dt, self.robot
        );
        let mut line = |text: String| {
            out.push_str("  ");
            out.push_str(&text);
            out.push('\n');
        };
        let margins: Vec<String> = s
            .joint_limit_margin_rad
            .iter()
            .map(|m| format!("{m:.3}"))
            .collect();
        line(format!("joint limit margin rad  {}", margins.join("  ")));
        match s.first_limit_violation {
            Some(row) => line(format!(
                "LIMIT VIOLATION         {} rows outside the joint limits, first at line {}",
                s.limit_violations,
                row + 2
            )),
            None => line("joint limits            ok".to_string()),
        }
        let speeds: Vec<String> = s
            .peak_joint_speed_deg_s
            .iter()
            .map(|v| format!("{v:.1}"))
            .collect();
        line(format!("peak joint speed deg/s  {}", speeds.join("  ")));
        let (row, joint) = s.max_speed_at;
        line(format!(
            "largest joint step      {:.3} of max speed x dt (joint {}, line {})",
            s.max_speed_ratio,
            joint + 1,
            row + 2
        ));
        if s.speed_violations > 0 {
            line(format!(
                "SPEED VIOLATION         {} steps faster than a joint's max speed",
                s.speed_violations
            ));
        }
        line(singularity_line(s));
        let m = &self.motion;
        line(format!(
            "motion at dt {:<4} ms    {}",
            m.at_dt.cycle_ms,
            m.at_dt.line()
        ));
        for servo in &m.servo {
            line(format!(
                "motion at {:<4} ms       {}",
                servo.cycle_ms,
                servo.line()
            ));
        }
        if !m.within_limits {
            line(format!(
                "MOTION VIOLATION        {}",
                m.violations().join("; ")
            ));
        }
        if let Some(path) = &self.layout {
            let timing = match path.spacing {
                Spacing::Smooth { ramp_fraction } => format!(
                    "smooth timing over --points-per-edge, ramps of {:.3} s",
                    ramp_fraction * path.points_per_edge as f64 * self.dt
                ),
                Spacing::Uniform => "uniform timing".to_string(),
                Spacing::Feed(law) => format!(
                    "feed timing at {:.1} mm/s (--feed-mm-s), edges of {:.3} {:.3} {:.3} {:.3} s",
                    law.feed_m_s * 1000.0,
                    law.edges[0].duration_s(),
                    law.edges[1].duration_s(),
                    law.edges[2].duration_s(),
                    law.edges[3].duration_s()
                ),
            };
            let rows = path.turn_rows_words();
            line(format!(
                "targets                 {} turns of {rows} rows, {timing} (--timing)",
                path.turns
            ));
            line(format!(
                "position error          max {:.3e} m (line {})  mean {:.3e} m",
                s.max_position_error_m,
                s.worst_position_row + 2,
                s.mean_position_error_m
            ));
            line(format!(
                "orientation error       max {:.3e} rad (line {})  mean {:.3e} rad",
                s.max_orientation_error_rad,
                s.worst_orientation_row + 2,
                s.mean_orientation_error_rad
            ));
            if let Some(spin) = &s.spin {
                line(format!(
                    "spin used               {:.1} .. {:.1} deg about the tool axis from the path's spin reference (free: only the tool point and the tool axis are compared), at most {:.1} deg/s",
                    spin.min_deg, spin.max_deg, spin.peak_rate_deg_s
                ));
            }
            for feed_line in self.feed.iter().flat_map(FeedReport::lines) {
                line(feed_line);
            }
            if s.rows_out_of_tolerance > 0 {
                line(format!(
                    "TOLERANCE VIOLATION     {} rows beyond {:e} m or {:e} rad of their targets",
                    s.rows_out_of_tolerance, tol.position_m, tol.orientation_rad
                ));
            }
        } else if let Some(turn) = self.feed_turn_rows {
            line(format!(
                "path errors             not compared: {} rows is not a whole number of turns of the feed-timed layout's {turn} rows (--feed-mm-s, --robot and the file's dt as planned? --timing smooth or uniform and --points-per-edge for a plan of rows per edge)",
                s.rows
            ));
        } else {
            line(format!(
                "path errors             not compared: {} rows is not a whole number of turns of 4 x {} rows",
                s.rows, self.points_per_edge
            ));
        }
        if self.violations().is_none() {
            line("verdict                 ok".to_string());
        }
        out
    }

    /// Every kind of violation found, in one sentence, or `None` when the file is good.
    pub fn violations(&self) -> Option<String> {
        let s = &self.stats;
        let tol = &self.tolerances;
        let mut kinds = Vec::new();
        if let Some(row) = s.first_limit_violation {
            kinds.push(format!(
                "{} rows outside the joint limits (LIMIT VIOLATION, first at line {})",
                s.limit_violations,
                row + 2
            ));
        }
        if let Some(row) = s.first_singular_row {
            kinds.push(format!(
                "{} rows near a singularity, the Jacobian's condition number above {SINGULAR_CONDITION} (SINGULARITY, first at line {}, largest {:.1} at line {})",
                s.singular_rows,
                row + 2,
                s.max_condition_number,
                s.max_condition_row + 2
            ));
        }
        if s.speed_violations > 0 {
            kinds.push(format!(
                "{} steps faster than a joint's max speed (SPEED VIOLATION, largest {:.3} x at line {})",
                s.speed_violations,
                s.max_speed_ratio,
                s.max_speed_at.0 + 2
            ));
        }
        if s.rows_out_of_tolerance > 0 {
            kinds.push(format!(
                "{} rows beyond {:e} m or {:e} rad of their targets (TOLERANCE VIOLATION, worst at line {})",
                s.rows_out_of_tolerance,
                tol.position_m,
                tol.orientation_rad,
                s.worst_position_row + 2
            ));
        }
        if !self.motion.within_limits {
            kinds.push(format!(
                "beyond the joints' limits (MOTION VIOLATION, worst: {})",
                self.motion.summary().0.join(", ")
            ));
        }
        (!kinds.is_empty()).then(|| format!("{}: {}", self.file, kinds.join("; ")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::{JobSpec, Planner};
    use crate::kinematics::Joints;

    /// One turn of the smooth timing at `points_per_edge` rows an edge, on the seed's table.
    fn trajectory(points_per_edge: u32) -> Trajectory {
        let job = JobSpec {
            path: BlockPath {
                points_per_edge,
                turns: 1,
                ..BlockPath::default()
            },
            timing: Timing::Smooth,
            ..JobSpec::default()
        };
        let rows: Vec<Joints> = Planner::new(&RobotModel::m16ib(), job)
            .map(|r| r.outcome.joints)
            .collect();
        Trajectory { dt: 0.04, rows }
    }

    /// `t` checked as `p.trj` against the default path at `points_per_edge`, full task, smooth.
    fn check_default(t: &Trajectory, model: &RobotModel, points_per_edge: u32) -> CheckReport {
        let path = BlockPath {
            points_per_edge,
            ..BlockPath::default()
        };
        check_trajectory(
            Path::new("p.trj"),
            t,
            model,
            &path,
            TaskMode::Full,
            Timing::Smooth,
        )
    }

    #[test]
    fn a_plan_passes_and_a_moved_row_is_a_tolerance_violation_at_its_line() {
        let model = RobotModel::m16ib();
        // The smooth timing's speeds (4 s per edge): twice as fast, no ramp keeps J4's jerk
        // within its limit, and the motion check would refuse it.
        let mut t = trajectory(100);
        let r = check_default(&t, &model, 100);
        assert_eq!(r.violations(), None);
        assert!(
            r.text().ends_with("verdict                 ok\n"),
            "{}",
            r.text()
        );
        t.rows[5][1] += 2e-3;
        let r = check_default(&t, &model, 100);
        let v = r.violations().unwrap();
        assert!(
            v.contains("rows beyond 1e-4 m or 1e-3 rad") && v.contains("worst at line 7"),
            "{v}"
        );
        // Not whole turns of 4 x 7 rows: poses are not compared, so nothing to refuse.
        let r = check_default(&t, &model, 7);
        assert_eq!(r.layout, None);
        assert!(r
            .text()
            .contains("not a whole number of turns of 4 x 7 rows"));
    }
}
