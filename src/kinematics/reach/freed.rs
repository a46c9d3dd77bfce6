//! The joint steps of the tasks with freed directions (free spin, free plunge): the projected
//! least-squares step with a null-space objective, and the free spin's wrist-split step with its
//! wrist damping and spin-cost descent. Allocation-free, like the rest of the reach.

use super::{solve6, wrist_split_step, ReachConfig, TaskMode};
use crate::kinematics::forward::{JointAxes, Pose};
use crate::kinematics::model::{Joints, RobotModel, JOINTS};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Damping of the projected-task solve: far below the task Jacobian's smallest singular value
/// on this arm's workspace, it only keeps the rank-deficient normal matrix invertible.
pub(super) const TASK_DAMPING_SQ: f64 = 1e-8;
/// Largest joint motion, in radians, the joint-limit gradient may add to one reach.
pub(super) const MAX_LIMIT_STEP: f64 = 0.05;
/// Fraction of the half range from mid-range where the joint-limit penalty starts.
pub(super) const LIMIT_PENALTY_START: f64 = 0.5;

/// The joint step of a task with freed directions: the least-squares solution of the projected
/// task `T J dtheta = T dx` (T drops the spin and/or the plunge along the tool axis), plus, on
/// the reach's first iteration only, an objective's gradient `h` (the free spin's cost, or for
/// the other tasks a joint-limit gradient) projected onto the task's null space
/// `(I - (TJ)^+ TJ) h`, so it moves the arm without moving the task. The free spin uses this
/// step only where its wrist-split step cannot run (near a singularity of the full Jacobian,
/// or an arm without a spherical wrist).
/// Solving the projected task rather than the full 6x6 system keeps the step well conditioned
/// where the full Jacobian is singular but the 5-D task is not.
#[inline(always)]
pub(super) fn projected_task_step(
    model: &RobotModel,
    config: &ReachConfig,
    pose: &Pose,
    jac: &Matrix6<f64>,
    q: &Joints,
    dx: Vector6<f64>,
    first_iteration: bool,
) -> Vector6<f64> {
    let e = pose.rotation.column(2).into_owned();
    let plane = Matrix3::identity() - e * e.transpose();
    let mut t = Matrix6::identity();
    if config.task.frees_spin() {
        t.fixed_view_mut::<3, 3>(0, 0).copy_from(&plane);
    }
    if config.task.frees_plunge() {
        t.fixed_view_mut::<3, 3>(3, 3).copy_from(&plane);
    }
    let a = t * jac;
    let normal = a * a.transpose() + Matrix6::identity() * TASK_DAMPING_SQ;
    let (y, _) = solve6(normal, t * dx);
    let mut step = a.transpose() * y;
    if first_iteration && config.limit_gradient_gain > 0.0 {
        let h = if config.task == TaskMode::FreeSpin {
            // The free-spin cost's descent, as in `free_spin_step` (without its wrist damping):
            // projected onto the 1-D null space it is the same spin.
            let travel = Vector3::new(dx[3], dx[4], dx[5]).norm() / config.gain;
            -spin_cost_gradient(model, q)
                * (config.limit_gradient_gain * SPIN_DESCENT_PER_M * travel)
        } else {
            flat_middle_limit_gradient(model, config, q)
        };
        let (z, _) = solve6(normal, a * h);
        let null = h - a.transpose() * z;
        let largest = null.amax();
        step += if largest > MAX_LIMIT_STEP {
            null * (MAX_LIMIT_STEP / largest)
        } else {
            null
        };
    }
    step
}

/// The joint-limit gradient of the freed tasks other than the free spin (the first version's,
/// after the seed's `h = -W (t - t_mean)`), times the gain: the slope of a penalty that is flat
/// over the middle half of each range and grows quadratically towards each limit. It leaves a
/// joint alone until it nears a limit (a pull to mid-range would drive J5 into the wrist
/// singularity at 0).
#[inline(always)]
pub(super) fn flat_middle_limit_gradient(
    model: &RobotModel,
    config: &ReachConfig,
    q: &Joints,
) -> Vector6<f64> {
    let mut h = Vector6::zeros();
    for i in 0..JOINTS {
        let j = &model.joints[i];
        let half_range = 0.5 * (j.max - j.min);
        let offset = (q[i] - 0.5 * (j.max + j.min)) / half_range;
        let beyond = offset.abs() - LIMIT_PENALTY_START;
        if beyond > 0.0 {
            h[i] = -config.limit_gradient_gain * beyond * offset.signum() / half_range;
        }
    }
    h
}

/// Spin, in radians per metre of tool travel, that a unit slope of the free-spin cost along the
/// spin (in the joint metric) asks for: the descent acts per metre of path, not per row, so 100
/// and 1000 points per edge, or a timing law that crowds rows near the corners, spin alike.
/// Strong enough that a turn's end configuration depends on its start by a factor of about 0.1
/// (the closed turn is found in a few turns), weak enough to leave the wrist damping in charge.
pub(super) const SPIN_DESCENT_PER_M: f64 = 4.0;
/// Weight of the joint-limit term of joints 1-3 in the free-spin cost.
pub(super) const ARM_LIMIT_WEIGHT: f64 = 1.0;
/// Weight of the joint-limit term of joints 4-6: their ranges are wide (J6 +/- 450 deg), so a
/// light pull to mid-range, leaving the spin to the wrist damping until a limit is near.
pub(super) const WRIST_LIMIT_WEIGHT: f64 = 0.1;
/// Weight of the wrist-singularity term (J4 and J6 axes aligned, J5 = 0 on the M-16iB).
pub(super) const WRIST_SINGULARITY_WEIGHT: f64 = 1.0;
/// The joint metric the wrist damping minimises a step's motion in: J4 and J6 motion cost 4 and
/// 8 times as much as the other joints', so the spin takes over the wrist's work where it can.
pub(super) const WRIST_DAMPING: [f64; JOINTS] = [1.0, 1.0, 1.0, 4.0, 1.0, 8.0];
/// Largest |u| = |joint - mid-range| / half range the barrier is evaluated at (a joint at or
/// beyond its limit gets the gradient of one just inside it).
pub(super) const BARRIER_EDGE: f64 = 0.999;

/// Gradient in joint space of the free-spin cost
/// `c(t) = sum_i w_i (-ln(1 - u_i^2)) - w_s ln(1 - cos^2 a)`:
/// a joint-limit barrier over the whole range of each joint (`u_i` = offset from mid-range in
/// half ranges: its slope grows from the middle, not only near the ends), and a barrier against
/// the wrist singularity, `a` being the angle between the J4 and J6 axes (`cos a = ca4 ca5 -
/// sa4 sa5 cos t5` for a spherical wrist; `a = t5` on the M-16iB, so the term is `-2 ln|sin t5|`).
#[inline(always)]
pub(super) fn spin_cost_gradient(model: &RobotModel, q: &Joints) -> Vector6<f64> {
    let mut g = Vector6::zeros();
    for i in 0..JOINTS {
        let j = &model.joints[i];
        let weight = if i < 3 {
            ARM_LIMIT_WEIGHT
        } else {
            WRIST_LIMIT_WEIGHT
        };
        let half_range = 0.5 * (j.max - j.min);
        let u = ((q[i] - 0.5 * (j.max + j.min)) / half_range).clamp(-BARRIER_EDGE, BARRIER_EDGE);
        g[i] = weight * 2.0 * u / ((1.0 - u * u) * half_range);
    }
    let (j4, j5) = (&model.joints[3], &model.joints[4]);
    let (sin5, cos5) = q[4].sin_cos();
    let cos_a = j4.cos_alpha * j5.cos_alpha - j4.sin_alpha * j5.sin_alpha * cos5;
    let dcos_a = j4.sin_alpha * j5.sin_alpha * sin5;
    let sin2_a = (1.0 - cos_a * cos_a).max(1.0 - BARRIER_EDGE * BARRIER_EDGE);
    g[4] += WRIST_SINGULARITY_WEIGHT * 2.0 * cos_a * dcos_a / sin2_a;
    g
}

/// The free-spin joint step of an arm with a spherical wrist, from two wrist-split solves: the
/// task step `J^-1 [e x e_f; dp]`, which turns the tool axis onto the target's and spins the tool
/// not at all, and the spin about the tool axis through the tool point, `J^-1 [e; 0]` per
/// radian: the null space of the 5-D task, moving neither the tool point nor the tool axis (to
/// first order; later iterations take out the rest). The step is the task step plus
///
/// - the wrist damping: the spin that makes the step's motion least in the [`WRIST_DAMPING`]
///   metric, so the step is the weighted least-norm solution of the 5-D task (it spares J4 and
///   J6, and near an arm singularity lets the spin keep the step small, as the plain least-norm
///   step of `projected_task_step` does);
/// - on the reach's first iteration, the descent of the cost of [`spin_cost_gradient`] along
///   the spin, per metre of travel, in the joint metric, times `limit_gradient_gain`, bounded so
///   that no joint moves more than [`MAX_LIMIT_STEP`] for it.
///
/// `None` with a gain of 0 (no objective: the caller's plain least-norm step), and near an arm
/// or wrist singularity where the split cannot solve (the caller's projected step then).
#[inline(always)]
pub(super) fn free_spin_step(
    model: &RobotModel,
    config: &ReachConfig,
    axes: &JointAxes,
    q: &Joints,
    dx: &Vector6<f64>,
    first_iteration: bool,
) -> Option<Vector6<f64>> {
    if config.limit_gradient_gain <= 0.0 {
        return None;
    }
    let task = wrist_split_step(axes, dx)?;
    let e = axes.tool.rotation.column(2);
    let spin = wrist_split_step(axes, &Vector6::new(e.x, e.y, e.z, 0.0, 0.0, 0.0))?;
    let weighted = Vector6::from(WRIST_DAMPING).component_mul(&spin);
    let damping = -weighted.dot(&task) / weighted.dot(&spin);
    if !damping.is_finite() {
        return None;
    }
    let mut step = task + spin * damping;
    if first_iteration {
        let travel = Vector3::new(dx[3], dx[4], dx[5]).norm() / config.gain;
        let slope = spin_cost_gradient(model, q).dot(&spin);
        let descent =
            -config.limit_gradient_gain * SPIN_DESCENT_PER_M * travel * slope / spin.norm_squared();
        let mut null = spin * descent;
        let largest = null.amax();
        if largest > MAX_LIMIT_STEP {
            null *= MAX_LIMIT_STEP / largest;
        }
        if largest.is_finite() {
            step += null;
        }
    }
    Some(step)
}
