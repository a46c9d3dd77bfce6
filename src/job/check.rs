//! The one check of joint rows against the path and the robot: forward kinematics of each row
//! against its target on the path layout, the whole-turns layout test (rows a whole number of
//! turns of 4 x N), the tolerances (the reach's own, [`Tolerances::from`]), the first row beyond
//! them, and the statistics of a whole trajectory (pose errors, speeds against the limits,
//! margins to the joint limits, peak joint speeds, and where the spin is free the spin about the
//! tool axis the rows use). `deburr check`, the plan summary, replay, soak and the error
//! pictures all call this; nothing else compares a row with its target.

use super::path::BlockPath;
use crate::kinematics::{
    forward, jacobian_condition, task_errors, wrist_clearance_rad, Joints, Pose, ReachConfig,
    RobotModel, Target, TaskMode, JOINTS,
};
use serde::Serialize;
use std::f64::consts::{PI, TAU};

/// Tolerances a row must meet against its target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerances {
    /// Metres.
    pub position_m: f64,
    /// Radians.
    pub orientation_rad: f64,
}

impl Default for Tolerances {
    /// The reach's default tolerances (SPEC section 4: 1e-4 m, 1e-3 rad).
    fn default() -> Self {
        Tolerances::from(&ReachConfig::default())
    }
}

impl From<&ReachConfig> for Tolerances {
    /// The tolerances the reach converged to: a row is on target when the reach would accept it.
    fn from(reach: &ReachConfig) -> Self {
        Tolerances {
            position_m: reach.position_tolerance,
            orientation_rad: reach.orientation_tolerance,
        }
    }
}

impl Tolerances {
    /// Whether `e` is within both tolerances (a NaN error never is).
    pub fn admit(&self, e: &PoseError) -> bool {
        e.position_m <= self.position_m && e.orientation_rad <= self.orientation_rad
    }
}

/// How far a row puts the tool from its target (by forward kinematics, in the task's measure).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PoseError {
    /// Position error, metres.
    pub position_m: f64,
    /// Orientation error, radians.
    pub orientation_rad: f64,
}

/// `path` with as many turns as `rows` holds, if `rows` is a whole (non-zero) number of turns of
/// `4 x path.points_per_edge` rows: then row i can be compared with the path's row i.
pub fn whole_turns(path: &BlockPath, rows: usize) -> Option<BlockPath> {
    let per_turn = usize::try_from(path.rows_per_turn()).ok()?;
    (per_turn > 0 && rows > 0 && rows.is_multiple_of(per_turn)).then(|| BlockPath {
        turns: u32::try_from(rows / per_turn).unwrap_or(u32::MAX),
        ..*path
    })
}

/// Rows checked against a path layout: row i against the layout's target of row i.
#[derive(Clone, Copy, Debug)]
pub struct PathCheck<'m> {
    model: &'m RobotModel,
    layout: BlockPath,
    task: TaskMode,
    tolerances: Tolerances,
}

impl<'m> PathCheck<'m> {
    /// Rows of `model` against `layout`, errors measured in `task`, judged by `tolerances`.
    pub fn new(
        model: &'m RobotModel,
        layout: BlockPath,
        task: TaskMode,
        tolerances: Tolerances,
    ) -> Self {
        PathCheck {
            model,
            layout,
            task,
            tolerances,
        }
    }

    /// The path layout the rows are compared with.
    pub fn layout(&self) -> &BlockPath {
        &self.layout
    }

    /// The task mode the errors are measured in.
    pub fn task(&self) -> TaskMode {
        self.task
    }

    /// The tolerances a row must meet.
    pub fn tolerances(&self) -> Tolerances {
        self.tolerances
    }

    /// Row `row`'s target and how far joints `q` put the tool from it. No allocation.
    pub fn compare(&self, row: u64, q: &Joints) -> (Target, PoseError) {
        let target = self.layout.target(row);
        let (position_m, orientation_rad) =
            task_errors(&forward(self.model, q), &target, self.task);
        (
            target,
            PoseError {
                position_m,
                orientation_rad,
            },
        )
    }

    /// How far joints `q` put the tool from row `row`'s target.
    pub fn error(&self, row: u64, q: &Joints) -> PoseError {
        self.compare(row, q).1
    }

    /// Whether joints `q` are within the tolerances of row `row`'s target.
    pub fn on_target(&self, row: u64, q: &Joints) -> bool {
        self.tolerances.admit(&self.error(row, q))
    }

    /// The error of every row, row i against target i.
    pub fn errors<'r>(&'r self, rows: &'r [Joints]) -> impl Iterator<Item = PoseError> + 'r {
        rows.iter().zip(0u64..).map(|(q, row)| self.error(row, q))
    }

    /// With a free spin, the spin of joints `q` about row `row`'s tool axis (see
    /// [`spin_about_tool_axis`]), radians; `None` when the task holds the spin.
    pub fn spin(&self, row: u64, q: &Joints) -> Option<f64> {
        self.task.frees_spin().then(|| {
            // From the spin the reference fixes, whatever spin track the targets carry.
            let reference = BlockPath {
                spin: Default::default(),
                ..self.layout
            };
            spin_about_tool_axis(&forward(self.model, q), &reference.target(row))
        })
    }

    /// The first row beyond the tolerances, with its error.
    pub fn first_failure(&self, rows: &[Joints]) -> Option<(usize, PoseError)> {
        self.errors(rows)
            .enumerate()
            .find(|(_, e)| !self.tolerances.admit(e))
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
    /// Largest speed of each joint over one step, degrees per second.
    pub peak_joint_speed_deg_s: [f64; JOINTS],
    /// With a free spin compared with the path: the spin about the tool axis the rows use.
    pub spin: Option<SpinUsed>,
    /// Joint 5's smallest distance from the wrist singularity (0 or 180 deg), degrees, on an
    /// arm with a spherical wrist (`None` otherwise, or without rows).
    pub min_wrist_clearance_deg: Option<f64>,
    /// Row of that smallest wrist clearance (0-based).
    pub min_wrist_clearance_row: usize,
    /// Largest condition number of the tool-point Jacobian over the rows.
    pub max_condition_number: f64,
    /// Row of that largest condition number (0-based).
    pub max_condition_row: usize,
    /// Rows whose condition number is above [`SINGULAR_CONDITION`].
    pub singular_rows: usize,
    /// The first such row (0-based).
    pub first_singular_row: Option<usize>,
}

/// The Jacobian condition number above which a row counts as singular and `deburr check`
/// refuses the plan (MoveIt Servo stops there; it slows from 17).
pub const SINGULAR_CONDITION: f64 = 30.0;

/// The spin about the tool axis a trajectory uses where the spin is free: the angle, about the
/// target's tool axis, from the target's tool x axis (fixed by the path's spin reference, as the
/// full task holds it) to the row's, followed continuously from row to row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpinUsed {
    /// Smallest spin, degrees (the first row's spin lies in (-180, 180]).
    pub min_deg: f64,
    /// Largest spin, degrees.
    pub max_deg: f64,
    /// Largest change of the spin over one step, degrees per second.
    pub peak_rate_deg_s: f64,
}

/// The spin of `pose` about `target`'s tool axis: the angle from the target's tool x axis to
/// the pose's (projected onto the plane normal to the target's axis), radians in (-pi, pi].
pub fn spin_about_tool_axis(pose: &Pose, target: &Target) -> f64 {
    let axis = target.rotation.column(2);
    let reference = target.rotation.column(0);
    let x = pose.rotation.column(0);
    reference.cross(&x).dot(&axis).atan2(reference.dot(&x))
}

/// Follows the spin from row to row (each new angle, in (-pi, pi], taken the nearest way from
/// the last) and keeps its range and its fastest step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpinTrack {
    last: Option<f64>,
    used: Option<SpinUsed>,
}

impl SpinTrack {
    /// Records the next row's spin (radians), `dt` seconds after the last.
    pub fn record(&mut self, spin: f64, dt: f64) {
        let now = match self.last {
            None => spin,
            Some(last) => {
                let mut step = (spin - last) % TAU;
                if step > PI {
                    step -= TAU;
                } else if step <= -PI {
                    step += TAU;
                }
                last + step
            }
        };
        let deg = now.to_degrees();
        let rate = self
            .last
            .map_or(0.0, |last| (now - last).abs().to_degrees() / dt);
        self.used = Some(match self.used {
            None => SpinUsed {
                min_deg: deg,
                max_deg: deg,
                peak_rate_deg_s: 0.0,
            },
            Some(u) => SpinUsed {
                min_deg: u.min_deg.min(deg),
                max_deg: u.max_deg.max(deg),
                peak_rate_deg_s: u.peak_rate_deg_s.max(rate),
            },
        });
        self.last = Some(now);
    }

    /// The spin used so far, `None` before the first row.
    pub fn used(&self) -> Option<SpinUsed> {
        self.used
    }
}

/// Computes [`TrajectoryStats`] of `rows` of `model` at time step `dt`; with `targets`, row i is
/// also compared with the layout's row i.
pub fn trajectory_stats(
    model: &RobotModel,
    rows: &[Joints],
    dt: f64,
    targets: Option<&PathCheck<'_>>,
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
        peak_joint_speed_deg_s: [0.0; JOINTS],
        spin: None,
        min_wrist_clearance_deg: None,
        min_wrist_clearance_row: 0,
        max_condition_number: 0.0,
        max_condition_row: 0,
        singular_rows: 0,
        first_singular_row: None,
    };
    let spherical = model.has_spherical_wrist();
    for (i, q) in rows.iter().enumerate() {
        if spherical {
            let wrist = wrist_clearance_rad(q).to_degrees();
            if s.min_wrist_clearance_deg.is_none_or(|w| wrist < w) {
                s.min_wrist_clearance_deg = Some(wrist);
                s.min_wrist_clearance_row = i;
            }
        }
        let condition = jacobian_condition(model, q);
        if condition > s.max_condition_number {
            s.max_condition_number = condition;
            s.max_condition_row = i;
        }
        if condition > SINGULAR_CONDITION {
            s.singular_rows += 1;
            s.first_singular_row.get_or_insert(i);
        }
    }
    if let Some(check) = targets {
        if check.task.frees_spin() {
            let mut track = SpinTrack::default();
            for (q, row) in rows.iter().zip(0u64..) {
                if let Some(spin) = check.spin(row, q) {
                    track.record(spin, dt);
                }
            }
            s.spin = track.used();
        }
        for (i, e) in check.errors(rows).enumerate() {
            s.mean_position_error_m += e.position_m;
            s.mean_orientation_error_rad += e.orientation_rad;
            if e.position_m > s.max_position_error_m {
                s.max_position_error_m = e.position_m;
                s.worst_position_row = i;
            }
            if e.orientation_rad > s.max_orientation_error_rad {
                s.max_orientation_error_rad = e.orientation_rad;
                s.worst_orientation_row = i;
            }
            if !check.tolerances.admit(&e) {
                s.rows_out_of_tolerance += 1;
            }
        }
        if !rows.is_empty() {
            s.mean_position_error_m /= rows.len() as f64;
            s.mean_orientation_error_rad /= rows.len() as f64;
        }
    }
    let speeds = model.max_speeds();
    for (i, q) in rows.iter().enumerate() {
        let mut outside = false;
        for (j, joint) in model.joints.iter().enumerate() {
            let margin = (q[j] - joint.min).min(joint.max - q[j]);
            s.joint_limit_margin_rad[j] = s.joint_limit_margin_rad[j].min(margin);
            outside |= margin < 0.0;
        }
        // The controller's own stroke limits too (a FANUC J3 is measured from the ground, so
        // its stroke is no box in DH angles).
        outside |= model.convention.first_outside_limits(q).is_some();
        if outside {
            s.limit_violations += 1;
            s.first_limit_violation.get_or_insert(i);
        }
        if i > 0 {
            let mut too_fast = false;
            for j in 0..JOINTS {
                let step = (q[j] - rows[i - 1][j]).abs();
                let speed = step.to_degrees() / dt;
                if speed > s.peak_joint_speed_deg_s[j] {
                    s.peak_joint_speed_deg_s[j] = speed;
                }
                let ratio = step / (speeds[j] * dt);
                if ratio > s.max_speed_ratio {
                    s.max_speed_ratio = ratio;
                    s.max_speed_at = (i, j);
                }
                too_fast |= ratio > 1.0;
            }
            s.speed_violations += too_fast as usize;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::{JobSpec, Planner};

    #[test]
    fn spin_is_measured_about_the_target_axis_and_followed_across_pi() {
        use nalgebra::{Matrix3, Rotation3, Vector3};
        let target = Target {
            position: Vector3::zeros(),
            rotation: Matrix3::identity(),
        };
        for deg in [-170.0f64, -30.0, 0.0, 45.0, 179.0] {
            let pose = Pose {
                rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), deg.to_radians())
                    .into_inner(),
                position: Vector3::zeros(),
            };
            let got = spin_about_tool_axis(&pose, &target).to_degrees();
            assert!((got - deg).abs() < 1e-9, "{got} for {deg}");
        }
        let mut track = SpinTrack::default();
        assert_eq!(track.used(), None);
        for deg in [170.0f64, -175.0, -160.0, 179.0] {
            track.record(deg.to_radians(), 0.5);
        }
        let used = track.used().unwrap();
        assert!((used.min_deg - 170.0).abs() < 1e-9, "{used:?}");
        assert!((used.max_deg - 200.0).abs() < 1e-9, "{used:?}");
        // -160 -> 179 is -21 deg the short way: 42 deg/s at 0.5 s.
        assert!((used.peak_rate_deg_s - 42.0).abs() < 1e-9, "{used:?}");
    }

    #[test]
    fn whole_turns_needs_a_whole_non_zero_number_of_turns() {
        let path = BlockPath {
            points_per_edge: 10,
            ..BlockPath::default()
        };
        assert_eq!(whole_turns(&path, 80).map(|p| p.turns), Some(2));
        assert_eq!(whole_turns(&path, 40).map(|p| p.turns), Some(1));
        assert_eq!(whole_turns(&path, 41), None);
        assert_eq!(whole_turns(&path, 0), None);
    }

    #[test]
    fn planned_rows_are_on_target_and_a_moved_row_is_the_first_failure() {
        let model = RobotModel::m16ib();
        let job = JobSpec {
            path: BlockPath {
                points_per_edge: 5,
                turns: 1,
                ..BlockPath::default()
            },
            ..JobSpec::default()
        };
        let mut rows: Vec<Joints> = Planner::new(&model, job)
            .map(|r| r.outcome.joints)
            .collect();
        let check = PathCheck::new(
            &model,
            job.path_for(&model),
            TaskMode::Full,
            Tolerances::from(&job.reach),
        );
        assert_eq!(check.first_failure(&rows), None);
        assert!(check.on_target(7, &rows[7]));
        rows[7][0] += 1e-3;
        rows[12][0] = f64::NAN;
        let (row, e) = check.first_failure(&rows).unwrap();
        assert_eq!(row, 7);
        assert!(e.position_m > 1e-4, "{e:?}");
        let s = trajectory_stats(&model, &rows, job.dt, Some(&check));
        assert_eq!(
            s.rows_out_of_tolerance, 2,
            "a NaN row is out of tolerance too"
        );
        assert!(!check.on_target(12, &rows[12]));
    }
}
