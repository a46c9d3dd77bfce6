//! The planner: walks the path row by row with the reach step, warm-started from the previous
//! joints, and yields one solved setpoint at a time. Both `deburr plan` and the streaming
//! planner call this code, so a stream and a file hold the same values.

use super::closed_turn::{find_closed_turn, ClosedTurn};
use super::fingerprint::Fnv1a;
use super::path::{BlockPath, PathKey, RowPlace, Spacing};
use super::setting::InvalidValue;
use super::timing::Timing;
use super::turn_table::TurnTargets;
use crate::kinematics::reach::{reach, reach_warm, LastEvaluation};
use crate::kinematics::seed::seed_reach;
use crate::kinematics::{
    forward, task_errors, Joints, Prediction, ReachConfig, ReachOutcome, ReachStatus, RobotModel,
    Target, TaskMode, UnknownName, WarmStart,
};
use nalgebra::Vector3;
use std::time::Instant;

/// The seed's starting guess near corner 1 (SPEC section 5); refined by reach before it is used.
pub const SEED_GUESS: [f64; 6] = [1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493];

/// How the exact profile starts each row's reach for `task`. The full task: from the quadratic
/// extrapolation of the last three rows' joints along the path (see [`WarmStart`]). The tasks
/// with a freed direction keep the previous row's joints: their null-space objective (the free
/// spin's descent, the joint-limit gradient) acts once per row on the first iteration, in
/// proportion to the first iteration's error for the free spin, so an extrapolated start would
/// both carry the last row's null-space motion into the next and all but switch the objective
/// off.
pub fn warm_start_for(task: TaskMode) -> Prediction {
    match task {
        TaskMode::Full => Prediction::Newton,
        TaskMode::FreeSpin | TaskMode::FreePlunge | TaskMode::FreeSpinAndPlunge => {
            Prediction::Previous
        }
    }
}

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
    /// How the rows are timed along each edge: the feed law by default (seed: its own rows).
    pub timing: Timing,
    /// Joints the first reach starts from, unless the search chose a start (`searched_start`);
    /// with a search, it breaks ties between equally good branches and lifts.
    pub initial_guess: Joints,
    /// The first row's joints as the branch search chose them ([`JobSpec::configured`]), which
    /// then also set the path's spin track; `None` before the search or without one (the seed
    /// profile, a model with no closed form). Derived from the rest: not in the fingerprint.
    pub searched_start: Option<Joints>,
}

impl Default for JobSpec {
    fn default() -> Self {
        JobSpec {
            path: BlockPath::default(),
            dt: 0.04,
            reach: ReachConfig::default(),
            profile: Profile::Exact,
            timing: Timing::Feed,
            initial_guess: Joints::from(SEED_GUESS),
            searched_start: None,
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
        self.validate_feed()?;
        if self.profile == Profile::Seed && r.task != TaskMode::Full {
            return bad(
                "task",
                r.task.to_string(),
                "the seed profile reproduces the 2006 program, which used the full 6-D task only; use --task full",
            );
        }
        Ok(())
    }

    /// The smooth timing's polish of each row ([`POLISH`] in the rows' task mode): `None`
    /// unless the job's path has the smooth spacing.
    pub fn polish(&self) -> Option<ReachConfig> {
        matches!(self.path.spacing, Spacing::Smooth { .. } | Spacing::Feed(_)).then_some(
            ReachConfig {
                task: self.row_reach().task,
                limit_gradient_gain: self.reach.limit_gradient_gain,
                ..POLISH
            },
        )
    }

    fn rows_overflow(&self) -> bool {
        (self.path.points_per_edge as u64) * 4 * (self.path.turns as u64) > 1 << 40
    }

    /// A stable 64-bit fingerprint of the job and the model, so two processes can tell whether
    /// they plan the same job. It covers the timing: the law and the spacing it gives the rows.
    pub fn fingerprint(&self, model: &RobotModel) -> u64 {
        let mut h = Fnv1a::new();
        self.hash_timing(model, &mut h);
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
            h.floats(&[j.max_accel, j.max_jerk]);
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
    /// Wall time of the reach call in nanoseconds (0 for rows the seed does not solve), the
    /// polish included: two reads of the TSC around it, scaled by quanta's calibration (the
    /// monotonic clock where the CPU has no invariant TSC).
    pub solve_ns: u64,
    /// Newton iterations that polished the converged reach (smooth timing only; see
    /// [`POLISH`]), beyond `outcome.iterations`.
    pub polish_iterations: u32,
    /// Evaluations of the forward kinematics the reach made, its start's included (0 for rows
    /// whose reach does not count them: the seed's).
    pub evaluations: u32,
}

/// The smooth timing's polish: after the reach has converged within the job's tolerances,
/// full Newton steps (gain 1) from its joints to 1e-9 m and 1e-8 rad. The reach stops as soon
/// as its errors are within tolerance, so its residual (up to the tolerance, 1e-4 m) jumps
/// whenever the number of iterations changes from one row to the next, as it does along the
/// smooth law's ramps; a C2 interpolator turns such jumps into jerks of several times the limit
/// at a 4 ms servo cycle. Polished, the residual is far below anything a servo cycle sees;
/// Newton converges quadratically from within the tolerance, so it costs one or two iterations.
pub const POLISH: ReachConfig = ReachConfig {
    gain: 1.0,
    max_iterations: 8,
    position_tolerance: 1e-9,
    orientation_tolerance: 1e-8,
    task: TaskMode::Full,
    limit_gradient_gain: 1.0,
};

/// The reach of one row from `start`, then, with `polish`, polished from where it converged:
/// the outcome (its `iterations` the reach's own) and the polish's iterations. A polish that
/// does not converge (never seen on the path) leaves the reach's result, which meets the job's
/// tolerances. No allocation.
pub(super) fn reach_row(
    model: &RobotModel,
    reach: &ReachConfig,
    polish: Option<&ReachConfig>,
    target: &Target,
    start: &Joints,
    last: &mut LastEvaluation,
) -> (ReachOutcome, u32) {
    let outcome = reach_warm(model, reach, target, start, last);
    let Some(polish) = polish.filter(|_| outcome.status == ReachStatus::Converged) else {
        return (outcome, 0);
    };
    let polished = reach_warm(model, polish, target, &outcome.joints, last);
    if polished.status != ReachStatus::Converged {
        *last = None;
        return (outcome, polished.iterations);
    }
    (
        ReachOutcome {
            iterations: outcome.iterations,
            ..polished
        },
        polished.iterations,
    )
}

impl PlannedRow {
    /// A row whose joints are given rather than solved (the seed's rows it does not solve, a
    /// replayed file's rows): Converged with `errors` (position, orientation) against `target`,
    /// 0 iterations and 0 ns of solving.
    pub(crate) fn given(
        row: u64,
        place: RowPlace,
        target: Target,
        joints: Joints,
        (position_error, orientation_error): (f64, f64),
    ) -> PlannedRow {
        PlannedRow {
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
            polish_iterations: 0,
            evaluations: 0,
        }
    }

    /// Whether the row may be used (its reach converged inside the limits).
    pub fn is_good(&self) -> bool {
        self.outcome.status == ReachStatus::Converged
    }
}

/// Yields the plan one row at a time; each row's reach starts from the previous row's joints.
#[derive(Clone)]
pub struct Planner<'m> {
    model: &'m RobotModel,
    job: JobSpec,
    /// The reach of each row ([`JobSpec::row_reach`]).
    rows_reach: ReachConfig,
    next_row: u64,
    joints: Joints,
    warm: WarmStart,
    seed_point: Vector3<f64>,
    closed_turn: Option<ClosedTurn>,
    /// The polish of the smooth timing ([`JobSpec::polish`]); `None` otherwise.
    polish: Option<ReachConfig>,
    /// The exact profile's targets of one turn, which every turn repeats (shared by copies).
    targets: TurnTargets,
    /// Times each row's reach (see [`PlannedRow::solve_ns`]).
    clock: quanta::Clock,
}

impl<'m> Planner<'m> {
    /// A planner at row 0. The job must have passed [`JobSpec::validate`]. Its path gets the
    /// spacing of the job's timing for this robot ([`JobSpec::path_for`]), whatever spacing it
    /// came with.
    pub fn new(model: &'m RobotModel, job: JobSpec) -> Self {
        let mut job = job.configured(model);
        job.path = job.path_for(model);
        Planner {
            model,
            job,
            rows_reach: job.row_reach(),
            next_row: 0,
            joints: job.first_guess(),
            warm: WarmStart::new(warm_start_for(job.row_reach().task), job.first_guess()),
            seed_point: Vector3::zeros(),
            closed_turn: None,
            polish: job.polish(),
            // The seed profile walks its own targets (`seed_row`).
            targets: TurnTargets::new(&job.path, job.profile == Profile::Exact),
            // Calibrated against the monotonic clock once per process, at the first planner.
            clock: quanta::Clock::new(),
        }
        .with_closed_turn()
    }

    /// For the free spin, the closed turn every turn repeats: the searched spin's closes by
    /// construction (periodic track, same start), else the objective's orbit is searched for.
    fn with_closed_turn(mut self) -> Self {
        if self.job.profile != Profile::Exact || self.job.reach.task != TaskMode::FreeSpin {
            return self;
        }
        if self.rows_reach.task == TaskMode::FreeSpin {
            self.closed_turn = find_closed_turn(self.model, &self.job);
            return self;
        }
        // One turn from the search's start; the closure: the next start reached from its end.
        let approach = self.job.first_guess();
        let mut turn = self.clone();
        let rows = self.job.path.rows_per_turn();
        let mut last = None;
        let mut first = None;
        for _ in 0..rows {
            match turn.next() {
                Some(r) if r.is_good() => {
                    first.get_or_insert(r.outcome.joints);
                    last = Some(r.outcome.joints);
                }
                _ => return self,
            }
        }
        let (Some(first), Some(last)) = (first, last) else {
            return self;
        };
        let target = self.targets.target(&self.job.path, 0);
        let warm_reach = reach(self.model, &self.rows_reach, &target, &last);
        let again = match self.polish.as_ref() {
            Some(polish) => reach(self.model, polish, &target, &warm_reach.joints),
            None => warm_reach,
        };
        if again.status == ReachStatus::Converged {
            self.closed_turn = Some(ClosedTurn {
                approach,
                start: first,
                closure_rad: (again.joints - first).amax(),
                search_turns: 1,
            });
        }
        self
    }

    /// The closed turn every turn repeats (free spin only; `None` for other tasks or when no
    /// start closed).
    pub fn closed_turn(&self) -> Option<&ClosedTurn> {
        self.closed_turn.as_ref()
    }

    /// A planner positioned at `row`, reached by recomputing rows `0..row` the same way (with a
    /// closed turn, only the rows of `row`'s own turn: every turn starts alike), so the rows it
    /// yields are bit-identical to an uninterrupted run. Stops early at a failing row.
    pub fn resumed_at(model: &'m RobotModel, job: JobSpec, row: u64) -> Self {
        let mut planner = Planner::new(model, job);
        planner.seek(row);
        planner
    }

    /// Positions this planner at `row` exactly as [`Planner::resumed_at`] would, keeping the
    /// closed turn it has found (no new search: at most one turn of rows is recomputed for the
    /// free spin). Stops early at a failing row. No allocation.
    pub fn seek(&mut self, row: u64) {
        let job = self.job;
        self.next_row = 0;
        self.joints = job.first_guess();
        self.warm = WarmStart::new(warm_start_for(self.rows_reach.task), job.first_guess());
        self.seed_point = Vector3::zeros();
        let row = row.min(job.path.rows());
        if self.closed_turn.is_some() {
            self.next_row = row - row % job.path.rows_per_turn();
        }
        while self.next_row < row {
            match self.next() {
                Some(r) if r.is_good() || job.profile == Profile::Seed => {}
                _ => break,
            }
        }
    }

    /// Solves the next row on a copy of this planner and throws it away: the same work as the
    /// next `next()`, which it leaves unchanged (the reach is a pure function of the planner's
    /// state). Brings code and data into the caches before a burst of rows; returns the time
    /// it took, ns. No allocation.
    pub fn warm_up(&self) -> u64 {
        let started = Instant::now();
        let mut shadow = self.clone();
        std::hint::black_box(shadow.next());
        started.elapsed().as_nanos() as u64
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
        let target = self.targets.target(&self.job.path, row);
        let evaluated_before = self.warm.evaluations();
        let started = self.clock.raw();
        let (outcome, polish_iterations) =
            self.warm
                .reach(self.model, &self.rows_reach, self.polish.as_ref(), &target);
        let solve_ns = self.clock.delta_as_nanos(started, self.clock.raw());
        PlannedRow {
            row,
            place: self.job.path.place(row),
            target,
            outcome,
            solve_ns,
            polish_iterations,
            evaluations: (self.warm.evaluations() - evaluated_before) as u32,
        }
    }

    /// At the first row of a turn of a closed-turn plan, reach it from the closed turn's
    /// approach, so that every turn starts with the same joints.
    fn start_closed_turn(&mut self, row: u64) {
        if let Some(c) = &self.closed_turn {
            if row.is_multiple_of(self.job.path.rows_per_turn()) {
                self.joints = c.approach;
                self.warm.restart(c.approach);
            }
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
            let errors = task_errors(&pose, &target, TaskMode::Full);
            let mut joints = self.joints;
            for v in joints.iter_mut() {
                *v = crate::kinematics::reach::wrap_two_turns(*v);
            }
            return PlannedRow::given(row, place, target, joints, errors);
        }
        let started = self.clock.raw();
        let outcome = seed_reach(self.model, &target, &self.joints, self.job.reach.gain);
        let solve_ns = self.clock.delta_as_nanos(started, self.clock.raw());
        PlannedRow {
            row,
            place,
            target,
            outcome,
            solve_ns,
            polish_iterations: 0,
            evaluations: 0,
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
        self.start_closed_turn(row);
        let planned = match self.job.profile {
            Profile::Exact => self.exact_row(row),
            Profile::Seed => self.seed_row(row),
        };
        self.joints = planned.outcome.joints;
        self.next_row += 1;
        Some(planned)
    }
}
