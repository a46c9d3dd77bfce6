//! Replay of a pre-recorded trajectory (the original write-up's advice for production: stream
//! paths that were planned and tested beforehand). Owns the checks a `.trj` file must pass before
//! its first setpoint may leave (the strict reader with the model's limits, every step within the
//! joint speeds over the file's time step, where the rows follow the path layout every pose
//! within tolerance of its target, and every joint's acceleration and jerk within its limits at
//! that time step and after servo-rate interpolation) and the [`SetpointSource`] that then
//! yields its rows.

use super::source::SetpointSource;
use crate::job::check::{trajectory_stats, whole_turns, PathCheck, Tolerances, TrajectoryStats};
use crate::job::fingerprint::Fnv1a;
use crate::job::{timed_layout, BlockPath, PlannedRow, RowPlace, Timing};
use crate::kinematics::{forward, Joints, RobotModel, Target, TaskMode, JOINTS};
use crate::motion::motion_check;
use crate::trj::{self, TrjError};
use std::path::Path;

/// How a replayed file is checked against the job's path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayCheck {
    /// The path geometry and rows per edge; `turns` is ignored (it follows from the row count)
    /// and so is `spacing` (it follows from `timing`, the model and the file's time step).
    pub path: BlockPath,
    /// The timing the file was planned with: where along each edge its rows lie.
    pub timing: Timing,
    /// Task mode the pose errors are measured in.
    pub task: TaskMode,
    /// Largest pose errors a row may have against its target.
    pub tolerances: Tolerances,
}

/// Why a trajectory may not be replayed; every message names the file and, where there is one,
/// the line (line 1 is the header, row r is line r + 2).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The strict reader refused the file (format, count, non-finite or out-of-limit angles).
    #[error(transparent)]
    Read(#[from] TrjError),
    /// The header says 0 points.
    #[error("{origin}: line 1: the file holds no rows; a replay needs at least one setpoint")]
    Empty {
        /// The file.
        origin: String,
    },
    /// A step between two rows is faster than a joint's speed limit over the file's time step.
    #[error("{origin}: line {line}: joint {joint} moves {step:.6} rad from the line before, more than its max speed {max_speed:.4} rad/s allows in the file's time step of {dt} s ({limit:.6} rad); {count} step(s) in the file are too fast, so it cannot be replayed")]
    TooFast {
        /// The file.
        origin: String,
        /// Line of the later row of the step.
        line: usize,
        /// 1-based joint.
        joint: usize,
        /// The step, radians.
        step: f64,
        /// The joint's max speed, rad/s.
        max_speed: f64,
        /// The header's time step, seconds.
        dt: f64,
        /// The largest allowed step, radians.
        limit: f64,
        /// Steps in the file that are too fast.
        count: usize,
    },
    /// The rows ask a joint for more acceleration or jerk than its limit, at the file's time
    /// step or after interpolation at a servo cycle.
    #[error("{origin}: line {line}: {detail}; a robot controller would fault or leave the path, so it cannot be replayed (plan it with deburr plan's feed timing, the default)")]
    OverLimits {
        /// The file.
        origin: String,
        /// Line of the first violation named.
        line: usize,
        /// The worst velocity, acceleration and jerk ratio above 1, in words.
        detail: String,
    },
    /// A row's pose is beyond the tolerances of its target on the path layout.
    #[error("{origin}: line {line}: the tool is {position_error:.3e} m and {orientation_error:.3e} rad ({task} task) from the target of row {row} of the path with {points_per_edge} points per edge, beyond the tolerances {tol_position:e} m / {tol_orientation:e} rad; {count} row(s) are out of tolerance. Replay only a checked plan, with the --points-per-edge, --task and --config it was planned with")]
    OffPath {
        /// The file.
        origin: String,
        /// Line of the first row out of tolerance.
        line: usize,
        /// Its row (0-based).
        row: usize,
        /// Position error, metres.
        position_error: f64,
        /// Orientation error, radians.
        orientation_error: f64,
        /// Task mode of the errors.
        task: TaskMode,
        /// Rows per edge of the layout.
        points_per_edge: u32,
        /// Position tolerance, metres.
        tol_position: f64,
        /// Orientation tolerance, radians.
        tol_orientation: f64,
        /// Rows out of tolerance.
        count: usize,
    },
}

/// A checked, pre-recorded trajectory as a setpoint source.
pub struct ReplaySource<'m> {
    model: &'m RobotModel,
    rows: Vec<Joints>,
    dt: f64,
    layout: Option<PathCheck<'m>>,
    fingerprint: u64,
    stats: TrajectoryStats,
    next: u64,
}

impl<'m> ReplaySource<'m> {
    /// Reads `path` and checks it (see [`ReplaySource::from_bytes`]).
    pub fn from_file(
        path: &Path,
        model: &'m RobotModel,
        check: &ReplayCheck,
    ) -> Result<Self, ReplayError> {
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| TrjError::Io {
            origin: origin.clone(),
            source,
        })?;
        Self::from_bytes(&bytes, &origin, model, check)
    }

    /// Checks the bytes of a trajectory file and makes a source of them. Refused: anything the
    /// strict reader refuses (with the model's limits), an empty file, a step faster than a joint's
    /// max speed over the header's time step, when the row count is a whole number of turns of
    /// `check.path.points_per_edge` x 4 rows a pose beyond the tolerances of its target (the
    /// targets of `check.timing` at the file's time step), and an acceleration or jerk above a
    /// joint's limit at the file's time step or after servo-rate interpolation (8 and 4 ms).
    pub fn from_bytes(
        bytes: &[u8],
        origin: &str,
        model: &'m RobotModel,
        check: &ReplayCheck,
    ) -> Result<Self, ReplayError> {
        let text = std::str::from_utf8(bytes).map_err(|e| TrjError::Format {
            origin: origin.to_string(),
            line: bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1,
            message: "is not UTF-8 text; a .trj file holds only ASCII numbers".into(),
        })?;
        let t = trj::parse(text, origin, Some(model))?;
        if t.rows.is_empty() {
            return Err(ReplayError::Empty {
                origin: origin.to_string(),
            });
        }
        let layout = whole_turns(&check.path, t.rows.len()).map(|path| {
            // The targets of the file as planned with `timing`, at the file's time step.
            let path = timed_layout(model, &path, t.dt, check.task, check.timing);
            PathCheck::new(model, path, check.task, check.tolerances)
        });
        let stats = trajectory_stats(model, &t.rows, t.dt, layout.as_ref());
        if stats.speed_violations > 0 {
            let (row, joint, step, limit) = first_too_fast(model, &t.rows, t.dt)
                .expect("trajectory_stats counted a step that is too fast");
            return Err(ReplayError::TooFast {
                origin: origin.to_string(),
                line: row + 2,
                joint: joint + 1,
                step,
                max_speed: model.joints[joint].max_speed,
                dt: t.dt,
                limit,
                count: stats.speed_violations,
            });
        }
        if let Some(path_check) = &layout {
            if let Some((row, e)) = path_check.first_failure(&t.rows) {
                return Err(ReplayError::OffPath {
                    origin: origin.to_string(),
                    line: row + 2,
                    row,
                    position_error: e.position_m,
                    orientation_error: e.orientation_rad,
                    task: check.task,
                    points_per_edge: check.path.points_per_edge,
                    tol_position: check.tolerances.position_m,
                    tol_orientation: check.tolerances.orientation_rad,
                    count: stats.rows_out_of_tolerance,
                });
            }
        }
        let motion = motion_check(model, &t.rows, t.dt);
        if !motion.within_limits {
            let (worst, line) = motion.summary();
            return Err(ReplayError::OverLimits {
                origin: origin.to_string(),
                line,
                detail: format!("beyond the joints' limits: {}", worst.join(", ")),
            });
        }
        Ok(ReplaySource {
            model,
            rows: t.rows,
            dt: t.dt,
            layout,
            fingerprint: replay_fingerprint(bytes),
            stats,
            next: 0,
        })
    }

    /// The header's time step, seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The path the rows were compared with, if the row count matched its layout.
    pub fn layout(&self) -> Option<&BlockPath> {
        self.layout.as_ref().map(|c| c.layout())
    }

    /// The statistics of the checked file (speeds, margins, pose errors where compared).
    pub fn stats(&self) -> &TrajectoryStats {
        &self.stats
    }
}

impl SetpointSource for ReplaySource<'_> {
    fn total_rows(&self) -> u64 {
        self.rows.len() as u64
    }

    fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    fn seek(&mut self, row: u64) {
        self.next = row;
    }

    /// The file's row: its target is the layout's target where the rows follow the layout, else
    /// the pose the row puts the tool in; the outcome is Converged with the errors measured
    /// against that target, 0 iterations and 0 ns of solving.
    fn next_row(&mut self) -> Option<PlannedRow> {
        let row = self.next;
        let q = *self.rows.get(usize::try_from(row).ok()?)?;
        self.next += 1;
        let (place, target, errors) = match &self.layout {
            Some(check) => {
                let (target, e) = check.compare(row, &q);
                (
                    check.layout().place(row),
                    target,
                    (e.position_m, e.orientation_rad),
                )
            }
            None => {
                let pose = forward(self.model, &q);
                (
                    RowPlace {
                        turn: 0,
                        edge: 0,
                        index_in_edge: 0,
                    },
                    Target {
                        position: pose.position,
                        rotation: pose.rotation,
                    },
                    (0.0, 0.0),
                )
            }
        };
        Some(PlannedRow::given(row, place, target, q, errors))
    }
}

/// The first step faster than a joint's max speed over `dt`: (later row, joint, step, limit).
fn first_too_fast(
    model: &RobotModel,
    rows: &[Joints],
    dt: f64,
) -> Option<(usize, usize, f64, f64)> {
    let speeds = model.max_speeds();
    rows.windows(2).enumerate().find_map(|(i, w)| {
        (0..JOINTS).find_map(|j| {
            let step = (w[1][j] - w[0][j]).abs();
            let limit = speeds[j] * dt;
            // The same test as trajectory_stats (step / limit > 1), so the two always agree.
            (step / limit > 1.0).then_some((i + 1, j, step, limit))
        })
    })
}

/// FNV-1a over a domain tag and the file's bytes: the same file always gives the same
/// fingerprint (so a restarted replay resumes where the controller is), and it never equals a
/// planned job's fingerprint, which hashes the job's values instead. Never 0 (0 means no job).
pub fn replay_fingerprint(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(b"deburr replay of a .trj file\0");
    h.bytes(bytes);
    h.finish().max(1)
}
