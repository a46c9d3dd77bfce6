//! The reach's joint steps: the 6x6 elimination with its damped fallback near a singularity,
//! and the wrist-split solve of an arm with a spherical wrist (two 3x3 blocks by Cramer's rule).

use crate::kinematics::forward::JointAxes;
use nalgebra::{Matrix6, Vector3, Vector6};

/// Relative pivot size below which the LU solve is distrusted and damped least squares used.
const SINGULAR_PIVOT_RATIO: f64 = 1e-7;
/// Damping factor of the damped least-squares step near a singularity.
const DAMPING: f64 = 1e-2;

/// Solves `a x = b` by Gaussian elimination with partial pivoting; also returns the ratio of the
/// smallest to the largest pivot, a cheap sign of near-singularity (0 when singular). The
/// reach's 6x6 step (public for the benchmarks of its pieces).
#[inline(always)]
pub fn solve6(mut a: Matrix6<f64>, mut b: Vector6<f64>) -> (Vector6<f64>, f64) {
    let mut min_pivot = f64::INFINITY;
    let mut max_pivot = 0.0f64;
    for k in 0..6 {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for r in k + 1..6 {
            let v = a[(r, k)].abs();
            if v > best {
                best = v;
                p = r;
            }
        }
        min_pivot = min_pivot.min(best);
        max_pivot = max_pivot.max(best);
        if best == 0.0 {
            return (Vector6::zeros(), 0.0);
        }
        if p != k {
            a.swap_rows(k, p);
            b.swap_rows(k, p);
        }
        let inv = 1.0 / a[(k, k)];
        for r in k + 1..6 {
            let f = a[(r, k)] * inv;
            if f != 0.0 {
                for c in k + 1..6 {
                    a[(r, c)] -= f * a[(k, c)];
                }
                b[r] -= f * b[k];
            }
        }
    }
    let mut x = Vector6::zeros();
    for k in (0..6).rev() {
        let mut s = b[k];
        for c in k + 1..6 {
            s -= a[(k, c)] * x[c];
        }
        x[k] = s / a[(k, k)];
    }
    (x, min_pivot / max_pivot)
}

/// One joint step `dtheta` with `J dtheta = rhs`: an LU solve where J is well conditioned, a
/// damped least-squares step `J^T (J J^T + l^2 I)^-1 rhs` near a singularity. Returns whether
/// the damped step was needed.
#[inline(always)]
pub(super) fn joint_step(jac: &Matrix6<f64>, rhs: Vector6<f64>) -> (Vector6<f64>, bool) {
    let (x, ratio) = solve6(*jac, rhs);
    if ratio > SINGULAR_PIVOT_RATIO && x.iter().all(|v| v.is_finite()) {
        return (x, false);
    }
    let jjt = jac * jac.transpose() + Matrix6::identity() * (DAMPING * DAMPING);
    let (y, _) = solve6(jjt, rhs);
    (jac.transpose() * y, true)
}

/// Smallest |det| of a 3x3 block, relative to the product of its column norms, that the
/// wrist-split solve trusts; below it the arm or the wrist is near a singularity and the 6x6
/// path (with its damped fallback) takes over.
const SPLIT_MIN_RELATIVE_DET: f64 = 1e-6;

/// A 3x3 block `[a b c]` prepared for Cramer's rule: the rows of its adjugate and its
/// determinant, so that each right-hand side costs three dot products.
#[derive(Clone, Copy, Debug)]
struct Cramer3 {
    bc: Vector3<f64>,
    ca: Vector3<f64>,
    ab: Vector3<f64>,
    det: f64,
    inverse_det: f64,
}

impl Cramer3 {
    /// The block `[a b c]`, or `None` when it is near singular.
    #[inline(always)]
    fn new(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> Option<Cramer3> {
        let bc = b.cross(c);
        let det = a.dot(&bc);
        if det.is_nan() || det.abs() <= SPLIT_MIN_RELATIVE_DET * a.norm() * b.norm() * c.norm() {
            return None;
        }
        Some(Cramer3 {
            bc,
            ca: c.cross(a),
            ab: a.cross(b),
            det,
            inverse_det: 1.0 / det,
        })
    }

    /// x with `[a b c] x = r`.
    #[inline(always)]
    fn solve(&self, r: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.bc.dot(r), self.ca.dot(r), self.ab.dot(r)) / self.det
    }

    /// [`Cramer3::solve`] by the determinant's reciprocal: one multiplication for a division,
    /// an ulp or two apart (for predictions, which are checked by an evaluation).
    #[inline(always)]
    fn solve_by_reciprocal(&self, r: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.bc.dot(r), self.ca.dot(r), self.ab.dot(r)) * self.inverse_det
    }
}

/// The joint steps `J dtheta = [dq; dp]` of an arm with a spherical wrist at one evaluation, as
/// two 3x3 solves: the wrist joints do not move the wrist centre w, so joints 1-3 alone must
/// give it the velocity `dp - dq x (p_tool - w)`, and joints 4-6 then supply the angular
/// velocity left. Prepared once, it solves each right-hand side in a few dot products.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WristSplit {
    arm: Cramer3,
    wrist: Cramer3,
    arm_axes: [Vector3<f64>; 3],
    /// `p_tool - w`.
    lever: Vector3<f64>,
}

impl WristSplit {
    /// The split at the evaluation `j`; `None` near an arm or wrist singularity.
    #[inline(always)]
    pub(crate) fn new(j: &JointAxes) -> Option<WristSplit> {
        let w = j.origins[4];
        let column = |i: usize| j.axes[i].cross(&(w - j.origins[i]));
        let arm = Cramer3::new(&column(0), &column(1), &column(2))?;
        let wrist = Cramer3::new(&j.axes[3], &j.axes[4], &j.axes[5])?;
        Some(WristSplit {
            arm,
            wrist,
            arm_axes: [j.axes[0], j.axes[1], j.axes[2]],
            lever: j.tool.position - w,
        })
    }

    /// The joint step for the twist `dx = [dq; dp]`.
    #[inline(always)]
    pub(crate) fn step(&self, dx: &Vector6<f64>) -> Vector6<f64> {
        self.step_with(dx, Cramer3::solve)
    }

    /// [`WristSplit::step`] with the blocks' determinants' reciprocals (an ulp or two apart,
    /// fewer divisions): for a prediction, which an evaluation then checks.
    #[inline(always)]
    pub(crate) fn predicted_step(&self, dx: &Vector6<f64>) -> Vector6<f64> {
        self.step_with(dx, Cramer3::solve_by_reciprocal)
    }

    #[inline(always)]
    fn step_with(
        &self,
        dx: &Vector6<f64>,
        solve: impl Fn(&Cramer3, &Vector3<f64>) -> Vector3<f64>,
    ) -> Vector6<f64> {
        let dq = Vector3::new(dx[0], dx[1], dx[2]);
        let dp = Vector3::new(dx[3], dx[4], dx[5]);
        let v_wrist = dp - dq.cross(&self.lever);
        let arm = solve(&self.arm, &v_wrist);
        let [a0, a1, a2] = &self.arm_axes;
        let left = dq - (a0 * arm.x + a1 * arm.y + a2 * arm.z);
        let wrist = solve(&self.wrist, &left);
        Vector6::new(arm.x, arm.y, arm.z, wrist.x, wrist.y, wrist.z)
    }
}

/// The joint step `J dtheta = [dq; dp]` of an arm with a spherical wrist ([`WristSplit`]);
/// `None` near an arm or wrist singularity. (Public for the benchmarks of the reach's pieces.)
#[inline(always)]
pub fn wrist_split_step(j: &JointAxes, dx: &Vector6<f64>) -> Option<Vector6<f64>> {
    Some(WristSplit::new(j)?.step(dx))
}
