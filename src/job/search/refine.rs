//! The search's refinement: a walk's spins smoothed into a spin track, and the fine check of a
//! branch along the path with that track (margins, wrist, speed, the turn's closure).

use super::solver::RowSolver;
use super::walk::{judge, margin_of, step_cost, StepBounds};
use super::{row_near, Failure, Refusal, CHECK_POINTS_PER_EDGE, LAYERS_PER_EDGE};
use crate::job::path::{BlockPath, SpinProfile, SPIN_KNOTS_PER_EDGE};
use crate::job::planner::JobSpec;
use crate::kinematics::{wrap_pi, wrist_clearance_rad, Branch, Joints, RobotModel, JOINTS};
use std::f64::consts::PI;

/// The spins of a closed walk (radians, one a layer, each within a few samples of the one
/// before) as tracks, smoothed by `passes` of a periodic [1 2 1] / 4 filter of their periodic
/// part: the whole turns they wind, and the knots.
pub(super) fn smoothed_track(spins_rad: &[f64], passes: usize) -> SpinProfile {
    let n = spins_rad.len();
    let mut unwrapped = Vec::with_capacity(n);
    unwrapped.push(spins_rad[0]);
    for l in 1..n {
        let prev = unwrapped[l - 1];
        unwrapped.push(prev + wrap_pi(spins_rad[l] - prev));
    }
    let end = unwrapped[n - 1] + wrap_pi(spins_rad[0] - unwrapped[n - 1]);
    let winding = ((end - unwrapped[0]) / (2.0 * PI)).round() as i32;
    let ramp = winding as f64 * 2.0 * PI / n as f64;
    let mut s: Vec<f64> = unwrapped
        .iter()
        .enumerate()
        .map(|(l, v)| v - ramp * l as f64)
        .collect();
    for _ in 0..passes {
        let prev = s.clone();
        for i in 0..n {
            s[i] = 0.25 * prev[(i + n - 1) % n] + 0.5 * prev[i] + 0.25 * prev[(i + 1) % n];
        }
    }
    let mut knots = [0.0; 4 * SPIN_KNOTS_PER_EDGE];
    knots.copy_from_slice(&s);
    SpinProfile::from_knots(knots, winding)
}

/// Filter passes tried on a walk's spins, smoothest first: the smoothest track that still
/// passes the fine check is kept (a smoother spin asks less acceleration and jerk of the wrist).
pub(super) const SMOOTHING_PASSES: [usize; 4] = [64, 16, 4, 0];

/// What the fine check of a branch's track found: its start, margin and wrist clearance.
pub(super) struct Checked {
    pub(super) start: Joints,
    pub(super) min_margin: f64,
    pub(super) min_wrist_deg: f64,
}

/// Walks the branch along `path` (its spin track applied) at [`CHECK_POINTS_PER_EDGE`] points
/// per edge from `start` (the walk's first joints), following each joint continuously, and
/// checks the margins, the wrist, the speed bound and that the turn closes.
pub(super) fn check_branch(
    model: &RobotModel,
    ik: &RowSolver,
    job: &JobSpec,
    path: &BlockPath,
    branch: Branch,
    start: &Joints,
    bound: &StepBounds,
) -> Result<Checked, Failure> {
    let per_edge = CHECK_POINTS_PER_EDGE;
    let total = 4 * per_edge;
    let at = |i: usize| {
        (
            (i % total / per_edge) as u32,
            (i % per_edge) as f64 / per_edge as f64,
        )
    };
    let fail = |i: usize, refusal: Refusal| {
        let (e, u) = at(i);
        Failure {
            edge: e,
            fraction: u,
            row: row_near(job, e, u),
            refusal,
        }
    };
    let fine_bound = bound.scaled(LAYERS_PER_EDGE as f64 / per_edge as f64);
    let mut prev: Option<Joints> = None;
    let mut min_wrist = f64::INFINITY;
    let mut min_margin = f64::INFINITY;
    for i in 0..=total {
        let (e, u) = at(i);
        let t = path.target_on_edge(e, u);
        let Some(q) = ik.solve(
            &t.rotation,
            &t.position,
            branch,
            Some(prev.as_ref().unwrap_or(start)),
        ) else {
            return Err(fail(i, Refusal::OutOfReach));
        };
        let q = match prev {
            Some(p) => {
                let q = p + Joints::from_fn(|j, _| wrap_pi(q[j] - p[j]));
                if let Err(r) = step_cost(&p, &q, &fine_bound) {
                    return Err(fail(i, r));
                }
                q
            }
            None => *start + Joints::from_fn(|j, _| wrap_pi(q[j] - start[j])),
        };
        if let Err(r) = judge(model, &q) {
            return Err(fail(i, r));
        }
        min_wrist = min_wrist.min(wrist_clearance_rad(&q).to_degrees());
        min_margin = min_margin.min(margin_of(model, &q).0);
        if i == total {
            // A closed turn ends where it began (no joint winds a whole turn).
            let first = *start + Joints::from_fn(|j, _| wrap_pi(q[j] - start[j]));
            if let Some(j) = (0..JOINTS).find(|&j| (q[j] - first[j]).abs() > 1e-6) {
                return Err(fail(
                    0,
                    Refusal::SweepsTooFar {
                        joint: j,
                        sweep_rad: (q[j] - first[j]).abs(),
                    },
                ));
            }
        }
        prev = Some(q);
    }
    // The start itself, as the closed form gives it at the spun first target.
    let t = path.target_on_edge(0, 0.0);
    let q0 = ik
        .solve(&t.rotation, &t.position, branch, Some(start))
        .ok_or_else(|| fail(0, Refusal::OutOfReach))?;
    Ok(Checked {
        start: *start + Joints::from_fn(|j, _| wrap_pi(q0[j] - start[j])),
        min_margin,
        min_wrist_deg: min_wrist,
    })
}
