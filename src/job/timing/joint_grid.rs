//! The joint path of the first turn's four edges, solved precisely on a grid of the arc: what
//! the smooth law's ramp choice (`ramp`) and the feed-timed law (`feed`) both predict their
//! ratios from. The reach runs to 1e-10 in the full task whatever the job's task: a free task's
//! null-space motion depends on how the rows are stepped, not on the path alone, so a precise
//! solve would not follow the planner's; and the full task's wrist moves most (the free spin
//! spares it), so its predictions are the conservative ones.

use crate::job::path::{BlockPath, Spacing};
use crate::job::planner::JobSpec;
use crate::kinematics::{reach, Joints, ReachConfig, ReachStatus, RobotModel, TaskMode};

/// The joint path of one edge on a grid of `grid` steps: q at u = i / grid (two points beyond
/// each end, for central differences) and its first three derivatives with respect to u.
pub(super) struct JointGrid {
    grid: usize,
    /// `q[i + 2]` is the joint path at u = i / grid, i = -2 ..= grid + 2.
    pub(super) q: Vec<Joints>,
    pub(super) d1: Vec<Joints>,
    pub(super) d2: Vec<Joints>,
    pub(super) d3: Vec<Joints>,
}

impl JointGrid {
    /// Linear interpolation of the derivatives at u in [0, 1].
    pub(super) fn derivatives_at(&self, u: f64) -> (Joints, Joints, Joints) {
        let g = self.grid as f64;
        let x = (u.clamp(0.0, 1.0) * g).min(g - 1e-9);
        let i = x.floor() as usize;
        let f = x - i as f64;
        let lerp = |d: &Vec<Joints>| d[i] * (1.0 - f) + d[i + 1] * f;
        (lerp(&self.d1), lerp(&self.d2), lerp(&self.d3))
    }

    /// The joint path at u in [0, 1], by Taylor expansion from the nearest grid point (error
    /// about `Q'''' (1 / 2 grid)^4 / 24`, far below the reach's tolerance).
    pub(super) fn position_at(&self, u: f64) -> Joints {
        let g = self.grid as f64;
        let i = (u.clamp(0.0, 1.0) * g).round() as usize;
        let d = u - i as f64 / g;
        self.q[i + 2] + self.d1[i] * d + self.d2[i] * (d * d / 2.0) + self.d3[i] * (d * d * d / 6.0)
    }
}

/// The first turn's four edges solved at `grid` + 1 points each (and two beyond each end), from
/// the job's first start; `None` if a reach fails.
pub(super) fn edge_grids(model: &RobotModel, job: &JobSpec, grid: usize) -> Option<Vec<JointGrid>> {
    let path = BlockPath {
        spacing: Spacing::Uniform,
        ..job.path
    };
    let precise = ReachConfig {
        gain: 1.0,
        position_tolerance: 1e-10,
        orientation_tolerance: 1e-10,
        max_iterations: 100,
        task: TaskMode::Full,
        ..job.reach
    };
    // The joint path's shape is what counts here: a point beyond a joint limit is the plan's
    // to refuse, with the row, so the analysis takes it as it comes.
    let solve = |e: u32, u: f64, start: &Joints| {
        let outcome = reach(model, &precise, &path.target_on_edge(e, u), start);
        matches!(
            outcome.status,
            ReachStatus::Converged | ReachStatus::OutsideJointLimits
        )
        .then_some(outcome.joints)
    };
    let h = 1.0 / grid as f64;
    let mut joints = job.first_guess();
    let mut edges = Vec::with_capacity(4);
    for e in 0..4u32 {
        let mut q = vec![Joints::zeros(); grid + 5];
        q[2] = solve(e, 0.0, &joints)?;
        for i in 1..=grid + 2 {
            q[i + 2] = solve(e, i as f64 * h, &q[i + 1])?;
        }
        for i in [1usize, 0] {
            q[i] = solve(e, (i as f64 - 2.0) * h, &q[i + 1])?;
        }
        joints = q[grid + 2];
        let (mut d1, mut d2, mut d3) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..=grid {
            let (m2, m1, c, p1, p2) = (q[i], q[i + 1], q[i + 2], q[i + 3], q[i + 4]);
            d1.push((p1 - m1) / (2.0 * h));
            d2.push((p1 - c * 2.0 + m1) / (h * h));
            d3.push((p2 - p1 * 2.0 + m1 * 2.0 - m2) / (2.0 * h * h * h));
        }
        edges.push(JointGrid {
            grid,
            q,
            d1,
            d2,
            d3,
        });
    }
    Some(edges)
}
