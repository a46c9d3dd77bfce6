//! The planner: walks the path row by row with the reach step, warm-started from the previous
//! joints, and yields one solved setpoint at a time. Both `deburr plan` and the streaming
//! planner call this code, so a stream and a file hold the same values.

use super::fingerprint::Fnv1a;
use super::path::{BlockPath, PathKey, RowPlace};
use super::setting::InvalidValue;
use crate::kinematics::reach::{reach_warm, LastEvaluation};
use crate::kinematics::seed::seed_reach;
use crate::kinematics::{
    forward, task_errors, Joints, ReachConfig, ReachOutcome, ReachStatus, RobotModel, Target,
    TaskMode, UnknownName,
};
use nalgebra::Vector3;
use std::time::Instant;

/// The seed's starting guess near corner 1 (SPEC section 5); refined by reach before it is used.
pub const SEED_GUESS: [f64; 6] = [1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493];

/// Which program the planner reproduces. Its names (job config, command line, reports) and
/// codes (the job fingerprint) are [`Profile::name`] and [`Profile::code`], parsed back by
/// `str::parse`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Profile {
    /// The corrected algorithm: tool-point Jacobian, both tolerances, one continuous stream.
    Exact,
    /// The 2006 MATLAB program, quirks included (SPEC section 5).
    Seed,
}

impl Profile {
    /// Every profile, in the order of their codes.
    pub const ALL: [Profile; 2] = [Profile::Exact, Profile::Seed];

    /// The name in the job config, on the command line and in reports.
    pub const fn name(self) -> &'static str {
        match self {
            Profile::Exact => "exact",
            Profile::Seed => "seed",
        }
    }

    /// What the profile is, in a few words (`--help`, the commented job config).
    pub const fn summary(self) -> &'static str {
        match self {
            Profile::Exact => "the corrected algorithm",
            Profile::Seed => "the 2006 MATLAB program, quirks included",
        }
    }

    /// The code hashed into a job's fingerprint; stable across versions (never renumber).
    pub const fn code(self) -> u64 {
        match self {
            Profile::Exact => 0,
            Profile::Seed => 1,
        }
    }
}

impl std::fmt::Display for Profile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Profile {
    type Err = UnknownName;

    fn from_str(name: &str) -> Result<Profile, UnknownName> {
        UnknownName::find("profile", name, &Profile::ALL, |p| p.name())
    }
}

/// Everything that determines a plan's rows (besides the robot model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JobSpec {
    /// The path and its sampling.
    pub path: BlockPath,
    /// Time between setpoints in seconds (the `.trj` header).
    pub dt: f64,
    /// Reach parameters.
    pub reach: ReachConfig,
    /// Exact or seed.
    pub profile: Profile,
    /// Joints the first reach starts from.
    pub initial_guess: Joints,
}

impl Default for JobSpec {
    fn default() -> Self {
        JobSpec {
            path: BlockPath::default(),
            dt: 0.04,
            reach: ReachConfig::default(),
            profile: Profile::Exact,
            initial_guess: Joints::from(SEED_GUESS),
        }
    }
}

impl JobSpec {
    /// Checks every value; the error names the setting and what would be accepted.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.path.validate()?;
        let bad = |key: &'static str, value: String, accepted: &str| {
            Err(InvalidValue::new(key, value, accepted))
        };
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad(
                "dt",
                self.dt.to_string(),
                "must be a finite number of seconds above 0",
            );
        }
        if self.rows_overflow() {
            return bad(
                PathKey::PointsPerEdge.dotted(),
                self.path.points_per_edge.to_string(),
                "times 4 times turns must be at most 2^40 rows",
            );
        }
        let r = &self.reach;
        if !(r.gain.is_finite() && r.gain > 0.0 && r.gain <= 1.0) {
            return bad("reach.gain", r.gain.to_string(), "must be in (0, 1]");
        }
        if r.max_iterations == 0 {
            return bad("reach.max_iterations", "0".into(), "must be at least 1");
        }
        if !(r.position_tolerance.is_finite() && r.position_tolerance > 0.0) {
            return bad(
                "reach.position_tolerance",
                r.position_tolerance.to_string(),
                "must be a finite number of metres above 0",
            );
        }
        if !(r.orientation_tolerance.is_finite() && r.orientation_tolerance > 0.0) {
            return bad(
                "reach.orientation_tolerance",
                r.orientation_tolerance.to_string(),
                "must be a finite number of radians above 0",
            );
        }
        if self.initial_guess.iter().any(|v| !v.is_finite()) {
            return bad(
                "initial_guess",
                format!("{:?}", self.initial_guess.as_slice()),
                "must be six finite angles in radians",
            );
        }
        if self.profile == Profile::Seed && r.task != TaskMode::Full {
            return bad(
                "task",
                r.task.to_string(),
                "the seed profile reproduces the 2006 program, which used the full 6-D task only; use --task full",
            );
        }
        Ok(())
    }

    fn rows_overflow(&self) -> bool {
        (self.path.points_per_edge as u64) * 4 * (self.path.turns as u64) > 1 << 40
    }

    /// A stable 64-bit fingerprint of the job and the model, so two processes can tell whether
    /// they plan the same job.
    pub fn fingerprint(&self, model: &RobotModel) -> u64 {
        let mut h = Fnv1a::new();
        let p = &self.path;
        h.floats(&p.centre);
        h.floats(&[p.radius, p.half_width]);
        h.floats(&p.spin_reference);
        h.ints(&[p.points_per_edge as u64, p.turns as u64]);
        h.floats(&[self.dt, self.reach.gain, self.reach.position_tolerance]);
        h.floats(&[
            self.reach.orientation_tolerance,
            self.reach.limit_gradient_gain,
        ]);
        h.ints(&[
            self.reach.max_iterations as u64,
            self.reach.task.code(),
            self.profile.code(),
        ]);
        h.floats(self.initial_guess.as_slice());
        for j in &model.joints {
            h.floats(&[j.a, j.d, j.alpha, j.min, j.max, j.max_speed]);
        }
        h.floats(model.tool_rotation.as_slice());
        h.floats(model.tool_translation.as_slice());
        h.finish()
    }
}

/// One solved row of the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedRow {
    /// Row number from 0, which is also the stream's sequence number.
    pub row: u64,
    /// Where the row sits on the path.
    pub place: RowPlace,
    /// The pose the row aims at.
    pub target: Target,
    /// The reach result (for the seed's unsolved rows: the carried-over joints, 0 iterations).
    pub outcome: ReachOutcome,
    /// Wall time of the reach call in nanoseconds (0 for rows the seed does not solve).
    pub solve_ns: u64,
}

impl PlannedRow {
    /// Whether the row may be used (its reach converged inside the limits).
    pub fn is_good(&self) -> bool {
        self.outcome.status == ReachStatus::Converged
    }
}

/// Yields the plan one row at a time; each row's reach starts from the previous row's joints.
pub struct Planner<'m> {
    model: &'m RobotModel,
    job: JobSpec,
    next_row: u64,
    joints: Joints,
    last_evaluation: LastEvaluation,
    seed_point: Vector3<f64>,
}

impl<'m> Planner<'m> {
    /// A planner at row 0. The job must have passed [`JobSpec::validate`].
    pub fn new(model: &'m RobotModel, job: JobSpec) -> Self {
        Planner {
            model,
            job,
            next_row: 0,
            joints: job.initial_guess,
            last_evaluation: None,
            seed_point: Vector3::zeros(),
        }
    }

    /// A planner positioned at `row`, reached by recomputing rows `0..row` the same way, so the
    /// rows it yields are bit-identical to an uninterrupted run. Stops early at a failing row.
    pub fn resumed_at(model: &'m RobotModel, job: JobSpec, row: u64) -> Self {
        let mut planner = Planner::new(model, job);
        while planner.next_row < row.min(job.path.rows()) {
            match planner.next() {
                Some(r) if r.is_good() || job.profile == Profile::Seed => {}
                _ => break,
            }
        }
        planner
    }

    /// The job being planned.
    pub fn job(&self) -> &JobSpec {
        &self.job
    }

    /// The row the next call to `next` yields.
    pub fn next_row(&self) -> u64 {
        self.next_row
    }

    /// Rows in the whole job.
    pub fn total_rows(&self) -> u64 {
        self.job.path.rows()
    }

    fn exact_row(&mut self, row: u64) -> PlannedRow {
        let target = self.job.path.target(row);
        let started = Instant::now();
        let outcome = reach_warm(
            self.model,
            &self.job.reach,
            &target,
            &self.joints,
            &mut self.last_evaluation,
        );
        let solve_ns = started.elapsed().as_nanos() as u64;
        PlannedRow {
            row,
            place: self.job.path.place(row),
            target,
            outcome,
            solve_ns,
        }
    }

    /// The seed's `path.m`: the first row of each edge is the corner, not solved (the joints
    /// carry over, t0 at the start of every turn); later rows accumulate `step * direction`.
    fn seed_row(&mut self, row: u64) -> PlannedRow {
        let path = self.job.path;
        let place = path.place(row);
        let e = place.edge;
        let [ax, ay] = path.corner_xy(e);
        let [bx, by] = path.corner_xy(e + 1);
        if place.index_in_edge == 0 {
            if e == 0 {
                self.joints = self.job.initial_guess;
            }
            self.seed_point = path.lift(ax, ay);
            if e > 0 {
                // The seed keeps the first corner's z for the others (equal by symmetry).
                self.seed_point.z = path.lift(path.corner_xy(0)[0], path.corner_xy(0)[1]).z;
            }
        } else {
            let (step, direction) = if ax == bx {
                (
                    (ay - by).abs() / path.points_per_edge as f64,
                    Vector3::new(0.0, (by - ay).signum(), 0.0),
                )
            } else {
                (
                    (bx - ax).abs() / path.points_per_edge as f64,
                    Vector3::new((bx - ax).signum(), 0.0, 0.0),
                )
            };
            let ground = self.seed_point + direction * step;
            self.seed_point = path.lift(ground.x, ground.y);
        }
        let target = Target {
            position: self.seed_point,
            rotation: path.orientation_at(&self.seed_point),
        };
        if place.index_in_edge == 0 {
            let pose = forward(self.model, &self.joints);
            let (position_error, orientation_error) = task_errors(&pose, &target, TaskMode::Full);
            let mut joints = self.joints;
            for v in joints.iter_mut() {
                *v = crate::kinematics::reach::wrap_two_turns(*v);
            }
            return PlannedRow {
                row,
                place,
                target,
                outcome: ReachOutcome {
                    joints,
                    iterations: 0,
                    position_error,
                    orientation_error,
                    status: ReachStatus::Converged,
                },
                solve_ns: 0,
            };
        }
        let started = Instant::now();
        let outcome = seed_reach(self.model, &target, &self.joints, self.job.reach.gain);
        let solve_ns = started.elapsed().as_nanos() as u64;
        PlannedRow {
            row,
            place,
            target,
            outcome,
            solve_ns,
        }
    }
}

impl Iterator for Planner<'_> {
    type Item = PlannedRow;

    /// Solves and yields the next row; `None` once the job is done. A failing row is yielded
    /// (its status says why) and the caller decides; the joints still carry over.
    fn next(&mut self) -> Option<PlannedRow> {
        if self.next_row >= self.job.path.rows() {
            return None;
        }
        let row = self.next_row;
        let planned = match self.job.profile {
            Profile::Exact => self.exact_row(row),
            Profile::Seed => self.seed_row(row),
        };
        self.joints = planned.outcome.joints;
        self.next_row += 1;
        Some(planned)
    }
}
