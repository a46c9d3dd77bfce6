//! The free spin's cyclic turn: the search, when a free-spin planner starts, for a turn that
//! ends where it began, so that every turn of the job starts from one configuration.

use super::planner::{reach_row, warm_start_for, JobSpec};
use crate::kinematics::reach::reach;
use crate::kinematics::{
    Joints, ReachConfig, ReachOutcome, ReachStatus, RobotModel, Target, TaskMode, WarmStart,
};
use nalgebra::{Rotation3, Vector3};

/// The free spin's cyclic turn: a turn that ends where it began, found when the planner starts
/// by planning turns, each from where the previous one ended, until the turn-start configuration
/// repeats (the free-spin objective makes a turn's end depend only weakly on its start, so this
/// converges to one periodic orbit whatever the start). Every turn of the job then starts from
/// this configuration, so 4 and 40 turns are alike and a resumed planner needs only the rows of
/// its own turn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedTurn {
    /// The joints each turn's first row is reached from: the last row of the turn before it in
    /// the search, so that reaching corner 0 from them gives `start` exactly.
    pub approach: Joints,
    /// The configuration every turn starts with (row `k * 4N`).
    pub start: Joints,
    /// Largest joint difference, rad, between `start` and the next turn start a turn from
    /// `start` would reach (the jump between a turn's last row and the next turn's first row
    /// differs from an ordinary warm-started step by at most this).
    pub closure_rad: f64,
    /// Turns the search planned, coarse and fine.
    pub search_turns: u32,
}

/// Largest closure (joint change, rad) a found turn may have: the planner starts every turn from
/// the same configuration, so this is the largest jump it may put between a turn's last row and
/// the next turn's first, against steps of about 1e-2 rad.
const CLOSURE_TOLERANCE: f64 = 1e-6;
/// Closure at which the search stops: one more turn would change the start by less than that.
const CLOSURE_GOAL: f64 = 1e-10;
/// Most turns one search plans (a turn's end depends on its start by a factor of about 0.1 to
/// 0.4 with the free-spin objective: 25 turns take a start 3 rad off to the goal).
const MAX_SEARCH_TURNS: u32 = 60;
/// Rows per edge of the coarse search: the closed turn is first found on a path sampled this
/// finely (or as finely as the job, if less), then refined at the job's own sampling, where it
/// is close to the coarse one because the objective acts per metre of path, not per row.
const COARSE_POINTS_PER_EDGE: u32 = 100;
/// Spins about the tool axis, from the refined initial guess, at which the search starts, in
/// the order tried: a start whose first turns cross the wrist singularity fails, the next is
/// tried.
const START_SPINS_DEG: [f64; 8] = [0.0, 90.0, -90.0, 180.0, 45.0, -45.0, 135.0, -135.0];
/// Spin per full-task reach when turning a start configuration about the tool axis.
const SPIN_STEP_DEG: f64 = 5.0;

/// Plans one turn of `job` from `start` (a converged configuration at corner 0): rows 1..4N of
/// the turn, then corner 0 again. Returns the turn's last row and the reach of the next turn's
/// start from it, or `None` if any row fails. The warm start is the planner's: restarted at
/// each turn's first row (reached from the turn before's last row's joints), so that the rows
/// the planner yields are the ones found here.
fn plan_turn(model: &RobotModel, job: &JobSpec, start: &Joints) -> Option<(Joints, ReachOutcome)> {
    // Polished as the planner's rows are (smooth timing), so the turn found is the planner's.
    let polish = job.polish();
    let mut warm = WarmStart::new(warm_start_for(job.reach.task), *start);
    warm.restart_after(*start, job.path.target(0).position);
    for row in 1..job.path.rows_per_turn() {
        let (out, _) = warm.reach(model, &job.reach, polish.as_ref(), &job.path.target(row));
        if out.status != ReachStatus::Converged {
            return None;
        }
    }
    let q = *warm.joints();
    warm.restart(q);
    let (out, _) = warm.reach(model, &job.reach, polish.as_ref(), &job.path.target(0));
    (out.status == ReachStatus::Converged).then_some((q, out))
}

/// `from` (converged at corner 0) turned by `spin` radians about the tool axis, by full-task
/// reaches in steps of [`SPIN_STEP_DEG`], then settled by the job's own reach.
fn spun_start(model: &RobotModel, job: &JobSpec, from: &Joints, spin: f64) -> Option<Joints> {
    let full = ReachConfig {
        task: TaskMode::Full,
        ..job.reach
    };
    let target = job.path.target(0);
    let steps = (spin.abs() / SPIN_STEP_DEG.to_radians()).ceil() as u32;
    let mut q = *from;
    for k in 1..=steps {
        let angle = spin * k as f64 / steps as f64;
        let turned = Target {
            rotation: target.rotation * Rotation3::from_axis_angle(&Vector3::z_axis(), angle),
            ..target
        };
        let out = reach(model, &full, &turned, &q);
        if out.status != ReachStatus::Converged {
            return None;
        }
        q = out.joints;
    }
    let polish = job.polish();
    let (out, _) = reach_row(model, &job.reach, polish.as_ref(), &target, &q, &mut None);
    (out.status == ReachStatus::Converged).then_some(out.joints)
}

/// Plans turns of `job` from `start` (reached from `approach`), each from where the last ended,
/// until the start repeats within [`CLOSURE_GOAL`] or [`MAX_SEARCH_TURNS`] are planned; the
/// turn is closed if the last change is within [`CLOSURE_TOLERANCE`].
fn repeat_turns(
    model: &RobotModel,
    job: &JobSpec,
    mut start: Joints,
    mut approach: Joints,
) -> Option<ClosedTurn> {
    for turns in 1..=MAX_SEARCH_TURNS {
        let (last, next) = plan_turn(model, job, &start)?;
        let closure = (next.joints - start).amax();
        if closure <= CLOSURE_GOAL || turns == MAX_SEARCH_TURNS {
            return (closure <= CLOSURE_TOLERANCE).then_some(ClosedTurn {
                approach,
                start,
                closure_rad: closure,
                search_turns: turns,
            });
        }
        approach = last;
        start = next.joints;
    }
    None
}

/// The closed turn of a free-spin job: from each start spin in turn, the turns repeated on the
/// coarse path, then at the job's sampling from the coarse turn's start. `None` if no start
/// closes (the planner then plans every row from the previous one, as for the full task).
pub(super) fn find_closed_turn(model: &RobotModel, job: &JobSpec) -> Option<ClosedTurn> {
    let first = reach(model, &job.reach, &job.path.target(0), &job.initial_guess);
    if first.status != ReachStatus::Converged {
        return None;
    }
    let mut coarse = *job;
    coarse.path.points_per_edge = job.path.points_per_edge.min(COARSE_POINTS_PER_EDGE);
    let mut searched = 0;
    for spin in START_SPINS_DEG {
        let Some(start) = spun_start(model, job, &first.joints, spin.to_radians()) else {
            continue;
        };
        let Some(found) = repeat_turns(model, &coarse, start, job.initial_guess) else {
            continue;
        };
        searched += found.search_turns;
        if coarse.path.points_per_edge == job.path.points_per_edge {
            return Some(ClosedTurn {
                search_turns: searched,
                ..found
            });
        }
        if let Some(fine) = repeat_turns(model, job, found.start, found.approach) {
            return Some(ClosedTurn {
                search_turns: searched + fine.search_turns,
                ..fine
            });
        }
    }
    None
}
