//! `deburr-bench`: shared set-up for the benchmarks: the path's target poses with the joints
//! deburr plans for them, a per-call timer with percentiles, and (feature `peers`) the peer
//! comparison table that runs deburr's reach, the seed profile's reach, `k` and `ik-geo` on the
//! same poses.

#![warn(missing_docs)]

/// The comparison of deburr's reach with the peer solvers (feature `peers`).
#[cfg(feature = "peers")]
mod compare;
/// The peer solvers `k` and `ik-geo` on deburr's model (feature `peers`: ik-geo needs cmake).
#[cfg(feature = "peers")]
pub mod peers;

#[cfg(feature = "peers")]
pub use compare::{answers, compare, format_table, Answers, SolverLine};

use deburr::job::{BlockPath, JobSpec, Planner};
use deburr::kinematics::{forward, task_errors, Joints, ReachConfig, RobotModel, Target, TaskMode};
use std::hint::black_box;
use std::time::Instant;

/// The default job (SPEC section 5) with the smooth timing at `points_per_edge` and `turns`
/// (the benches' figures are per rows per edge).
pub fn job(points_per_edge: u32, turns: u32) -> JobSpec {
    JobSpec {
        path: BlockPath {
            points_per_edge,
            turns,
            ..BlockPath::default()
        },
        timing: deburr::job::Timing::Smooth,
        ..JobSpec::default()
    }
}

/// One turn of the default path: each row's target and the joints deburr plans for it. Row `i`
/// is reached from row `i - 1`'s joints (row 0 from the last row's: the path is closed), which
/// is what a warm-started planner does along the path.
pub struct PathCase {
    /// The built-in M-16iB.
    pub model: RobotModel,
    /// The reach parameters (SPEC section 4 defaults).
    pub config: ReachConfig,
    /// The polish the planner gives each row of this job (the smooth timing's), if any.
    pub polish: Option<ReachConfig>,
    /// Points per edge of the path.
    pub points_per_edge: u32,
    /// Target pose of each row of one turn.
    pub targets: Vec<Target>,
    /// deburr's planned joints of each row.
    pub joints: Vec<Joints>,
}

impl PathCase {
    /// Plans one turn at `points_per_edge`; fails if any row does not converge.
    pub fn new(points_per_edge: u32) -> Result<PathCase, String> {
        PathCase::with_task(points_per_edge, TaskMode::Full)
    }

    /// [`PathCase::new`] with another task mode (for the free spin, its closed turn: the turn
    /// every turn of the job repeats).
    pub fn with_task(points_per_edge: u32, task: TaskMode) -> Result<PathCase, String> {
        let model = RobotModel::m16ib();
        let mut job = job(points_per_edge, 1);
        job.reach.task = task;
        job.validate().map_err(|e| e.to_string())?;
        let mut targets = Vec::new();
        let mut joints = Vec::new();
        for row in Planner::new(&model, job) {
            if !row.is_good() {
                return Err(format!(
                    "row {} did not converge: {}",
                    row.row,
                    row.outcome.status.as_str()
                ));
            }
            targets.push(row.target);
            joints.push(row.outcome.joints);
        }
        let polish = JobSpec {
            path: job.path_for(&model),
            ..job
        }
        .polish();
        Ok(PathCase {
            model,
            config: job.reach,
            polish,
            points_per_edge,
            targets,
            joints,
        })
    }

    /// Rows in the case (one turn).
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether the case has no rows (never, for a valid path).
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// The joints row `row` is reached from: the previous row's, cyclically.
    pub fn start(&self, row: usize) -> &Joints {
        &self.joints[(row + self.len() - 1) % self.len()]
    }

    /// Position (m) and orientation (rad) error of joints `q` against row `row`'s target, by
    /// deburr's forward kinematics.
    pub fn pose_error(&self, row: usize, q: &Joints) -> (f64, f64) {
        task_errors(&forward(&self.model, q), &self.targets[row], TaskMode::Full)
    }
}

/// Per-call wall times in nanoseconds, sorted.
#[derive(Clone, Debug)]
pub struct Timings(Vec<u64>);

impl Timings {
    /// Wall times in nanoseconds, in any order.
    pub fn from_unsorted(mut ns: Vec<u64>) -> Timings {
        ns.sort_unstable();
        Timings(ns)
    }

    /// The `q` quantile (0..=1), nearest rank.
    pub fn quantile(&self, q: f64) -> u64 {
        let n = self.0.len();
        if n == 0 {
            return 0;
        }
        let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
        self.0[rank - 1]
    }

    /// Number of calls timed.
    pub fn count(&self) -> usize {
        self.0.len()
    }
}

/// Times `call(row)` for every row, `passes` times over, each call on its own with
/// `Instant::now()` either side (as the planner times its reach), after one untimed warm-up pass.
/// `prepare(row)` runs before each call, outside the timed part.
pub fn time_per_call(
    rows: usize,
    passes: usize,
    mut prepare: impl FnMut(usize),
    mut call: impl FnMut(usize),
) -> Timings {
    for row in 0..rows {
        prepare(row);
        call(row);
    }
    let mut ns = Vec::with_capacity(rows * passes);
    for _ in 0..passes {
        for row in 0..rows {
            prepare(row);
            let t0 = Instant::now();
            call(black_box(row));
            ns.push(t0.elapsed().as_nanos() as u64);
        }
    }
    ns.sort_unstable();
    Timings(ns)
}

/// Median cost of the timer itself: an empty call timed the way [`time_per_call`] times one.
pub fn timer_overhead_ns() -> u64 {
    time_per_call(
        1000,
        100,
        |_| {},
        |i| {
            black_box(i);
        },
    )
    .quantile(0.5)
}
