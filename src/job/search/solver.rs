//! How the search finds a branch's joints at a pose: in closed form where the arm's DH table has
//! the OPW structure (every solution, exact), else numerically, a multi-start: the reach in the
//! full task from one start per branch at the first layer (the job's guess with the shoulder,
//! the elbow and the wrist turned over as a branch's bits say), then continued from the
//! branch's own joints a step before. A numerical "branch" is where its start leads: two may
//! meet, and a start that converges nowhere is a branch out of reach; the walk and the fine
//! check then judge its joints like any others.

use crate::job::planner::JobSpec;
use crate::kinematics::{
    reach, wrap_pi, Branch, ClosedForm, Joints, ReachConfig, ReachStatus, RobotModel, Target,
    TaskMode,
};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// The branch solver of a search.
pub(super) enum RowSolver<'a> {
    /// Every solution in closed form.
    Closed(ClosedForm),
    /// The reach from a start per branch, continued along the path.
    Numeric {
        /// The arm.
        model: &'a RobotModel,
        /// The reach, precise and in the full task.
        reach: ReachConfig,
        /// Each branch's start at the first pose.
        starts: [Joints; 8],
    },
}

impl<'a> RowSolver<'a> {
    /// The closed form of `model` if its table has one, else the numerical multi-start from
    /// `guess` (the job's start reached at its first row).
    pub(super) fn of(model: &'a RobotModel, job: &JobSpec, guess: &Joints) -> RowSolver<'a> {
        match ClosedForm::of(model) {
            Ok(ik) => RowSolver::Closed(ik),
            Err(_) => RowSolver::Numeric {
                model,
                reach: ReachConfig {
                    task: TaskMode::Full,
                    gain: 1.0,
                    position_tolerance: 1e-10,
                    orientation_tolerance: 1e-10,
                    max_iterations: 100,
                    ..job.reach
                },
                starts: Branch::ALL.map(|b| turned_over(guess, b)),
            },
        }
    }

    /// Whether the solutions are the closed form's.
    pub(super) fn is_closed_form(&self) -> bool {
        matches!(self, RowSolver::Closed(_))
    }

    /// `branch`'s joints at the tool pose (`rotation`, `position`), angles in `(-pi, pi]`;
    /// `near` is the branch's joints a step before along the path (the numerical solver starts
    /// there; `None`: at the branch's start), unused by the closed form.
    pub(super) fn solve(
        &self,
        rotation: &Matrix3<f64>,
        position: &Vector3<f64>,
        branch: Branch,
        near: Option<&Joints>,
    ) -> Option<Joints> {
        match self {
            RowSolver::Closed(ik) => ik.solve(rotation, position, branch),
            RowSolver::Numeric {
                model,
                reach: config,
                starts,
            } => {
                let target = Target {
                    position: *position,
                    rotation: *rotation,
                };
                let start = near.unwrap_or(&starts[branch.index()]);
                let out = reach(model, config, &target, start);
                (out.status == ReachStatus::Converged).then(|| out.joints.map(wrap_pi))
            }
        }
    }
}

/// `q` turned over as `branch`'s bits say, a start for the numerical solver: bit 2 the shoulder
/// (joint 1 half a turn, joint 2 mirrored), bit 1 the elbow (joint 3 mirrored), bit 0 the wrist
/// (`q4 + pi, -q5, q6 + pi`).
fn turned_over(q: &Joints, branch: Branch) -> Joints {
    let mut s = *q;
    let bits = branch.index();
    if bits & 4 != 0 {
        s[0] += PI;
        s[1] = -s[1];
    }
    if bits & 2 != 0 {
        s[2] = -s[2];
    }
    if bits & 1 != 0 {
        s[3] += PI;
        s[4] = -s[4];
        s[5] += PI;
    }
    s.map(wrap_pi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward;

    #[test]
    fn a_table_without_a_closed_form_is_solved_numerically_on_the_pose() {
        let mut model = RobotModel::m16ib();
        // An offset wrist (a4 != 0): no OPW structure.
        model.joints[3].a = 0.01;
        assert!(ClosedForm::of(&model).is_err());
        let job = JobSpec::default();
        let q = Joints::from([0.3, -0.2, 0.4, 0.1, 0.8, -0.3]);
        let pose = forward(&model, &q);
        let solver = RowSolver::of(&model, &job, &(q + Joints::repeat(0.05)));
        assert!(!solver.is_closed_form());
        let got = solver
            .solve(&pose.rotation, &pose.position, Branch::from_index(0), None)
            .expect("the unturned start converges");
        let back = forward(&model, &got);
        assert!((back.position - pose.position).norm() < 1e-9);
        assert!((back.rotation - pose.rotation).amax() < 1e-9);
        // Continued from a solution, it stays on it.
        let again = solver
            .solve(
                &pose.rotation,
                &pose.position,
                Branch::from_index(5),
                Some(&got),
            )
            .unwrap();
        assert!((again - got).amax() < 1e-9);
        // The seed's table has one: the closed form.
        assert!(RowSolver::of(&RobotModel::m16ib(), &job, &q).is_closed_form());
    }
}
