//! The reach step (SPEC section 4): resolved-motion-rate inverse kinematics with twist
//! decomposition, warm-started from the previous joints. Allocation-free: every matrix is 6x6
//! or smaller and lives on the stack.

use super::forward::{
    asin_clamped, joint_axes, joint_axes_into, orientation_error_vector, JointAxes, Pose,
};
use super::model::{Joints, RobotModel};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use std::f64::consts::TAU;

/// The twist projector T: which parts of the error twist the reach must cancel. Its names (job
/// config, command line, reports) and codes (the job fingerprint) are in `names`
/// ([`TaskMode::name`], [`TaskMode::code`], parsed back by `str::parse`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TaskMode {
    /// Full 6-D task, T = I (the seed's choice).
    Full,
    /// Free spin about the tool axis: orientation block I - e e^T, position block I, and in the
    /// freed direction an objective that keeps the joints off their limits and the wrist off
    /// its singularity and damps J4 and J6 (see `free_spin_step`).
    FreeSpin,
    /// The seed's option 3: full orientation, position free along the tool axis.
    FreePlunge,
    /// The seed's option 4: spin and position along the tool axis both free.
    FreeSpinAndPlunge,
}

impl TaskMode {
    /// Whether the spin about the tool axis is free (no task): free spin, with or without plunge.
    pub fn frees_spin(self) -> bool {
        matches!(self, TaskMode::FreeSpin | TaskMode::FreeSpinAndPlunge)
    }

    fn frees_plunge(self) -> bool {
        matches!(self, TaskMode::FreePlunge | TaskMode::FreeSpinAndPlunge)
    }
}

/// Parameters of the reach iteration; [`ReachConfig::default`] is SPEC section 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachConfig {
    /// Gain a applied to the error twist each iteration.
    pub gain: f64,
    /// Iteration budget; running out is a reach error.
    pub max_iterations: u32,
    /// Position tolerance in metres.
    pub position_tolerance: f64,
    /// Orientation tolerance in radians.
    pub orientation_tolerance: f64,
    /// Which twist components are tasks.
    pub task: TaskMode,
    /// Step size of the null-space objective in the freed directions: for the free spin, the
    /// descent of its joint-limit and wrist-singularity cost (0 turns the objective off, wrist
    /// damping included: the spin then only moves as the task needs); for the other freed
    /// tasks, the seed's joint-limit gradient, whose unscaled `h = -W (t - t_mean)` would turn
    /// the tool by tens of radians per iteration.
    pub limit_gradient_gain: f64,
}

impl Default for ReachConfig {
    fn default() -> Self {
        ReachConfig {
            gain: 0.75,
            max_iterations: 25,
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            task: TaskMode::Full,
            limit_gradient_gain: 1.0,
        }
    }
}

/// A tool pose to reach: position and orientation (columns = tool axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Tool point position in metres.
    pub position: Vector3<f64>,
    /// Tool orientation.
    pub rotation: Matrix3<f64>,
}

/// How a reach ended. Its names are in `names` ([`ReachStatus::as_str`], for messages and
/// reports); its wire codes are mapped to `deburr_ipc::ReachStatusCode` in one place,
/// `stream::codes`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ReachStatus {
    /// Both errors within tolerance and the joints inside their limits.
    Converged,
    /// The iteration budget ran out before both errors were within tolerance.
    BudgetExhausted,
    /// The budget ran out with the Jacobian near a singularity.
    Singular,
    /// Converged, but a joint ended outside its limits.
    OutsideJointLimits,
}

/// The result of one reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachOutcome {
    /// Final joints, each kept in [-2 pi, 2 pi].
    pub joints: Joints,
    /// Number of joint updates applied.
    pub iterations: u32,
    /// Task position error at the final joints, in metres.
    pub position_error: f64,
    /// Task orientation error at the final joints, in radians.
    pub orientation_error: f64,
    /// How the reach ended.
    pub status: ReachStatus,
}

/// Task position and orientation errors of `pose` against `target` under `task`: the norm of
/// the projected position error, and the orientation error as asin of the error twist's norm
/// (full orientation) or, where the spin is free, the angle between the two tool axes.
#[inline]
pub fn task_errors(pose: &Pose, target: &Target, task: TaskMode) -> (f64, f64) {
    let e = pose.rotation.column(2).into_owned();
    let mut dp = target.position - pose.position;
    if task.frees_plunge() {
        dp -= e * e.dot(&dp);
    }
    let orientation = if task.frees_spin() {
        // The projected twist `(I - e e^T) Q vect(Q^T Qf)` shrinks the tilt by cos(spin / 2) when
        // the spin differs from the target's, so measure the tool axes' angle itself.
        let ef = target.rotation.column(2);
        e.cross(&ef).norm().atan2(e.dot(&ef))
    } else {
        asin_clamped(orientation_error_vector(&pose.rotation, &target.rotation).norm())
    };
    (dp.norm(), orientation)
}

/// Relative pivot size below which the LU solve is distrusted and damped least squares used.
const SINGULAR_PIVOT_RATIO: f64 = 1e-7;
/// Damping factor of the damped least-squares step near a singularity.
const DAMPING: f64 = 1e-2;
/// Largest change of any joint in one iteration, in radians.
const MAX_JOINT_STEP: f64 = 0.5;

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
fn joint_step(jac: &Matrix6<f64>, rhs: Vector6<f64>) -> (Vector6<f64>, bool) {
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

/// Keeps an angle within [-2 pi, 2 pi] by adding or removing whole turns, as the seed does.
#[inline(always)]
pub fn wrap_two_turns(mut angle: f64) -> f64 {
    while angle > TAU {
        angle -= TAU;
    }
    while angle < -TAU {
        angle += TAU;
    }
    angle
}

/// Moves the joints from `start` until the tool reaches `target` (SPEC section 4), or the budget
/// runs out. Never allocates.
pub fn reach(
    model: &RobotModel,
    config: &ReachConfig,
    target: &Target,
    start: &Joints,
) -> ReachOutcome {
    reach_warm(model, config, target, start, &mut None)
}

/// The forward kinematics a reach ended with: the next reach of a path starts from those very
/// joints, so it need not evaluate them again.
pub type LastEvaluation = Option<(Joints, JointAxes)>;

/// [`reach`] that takes the evaluation of `start` from `last` when it is for those joints, and
/// leaves its own final evaluation there for the next row. Same results, one evaluation fewer.
pub fn reach_warm(
    model: &RobotModel,
    config: &ReachConfig,
    target: &Target,
    start: &Joints,
    last: &mut LastEvaluation,
) -> ReachOutcome {
    let mut axes = match last.take() {
        Some((at, axes)) if at == *start => axes,
        _ => joint_axes(model, start),
    };
    let (outcome, evaluated, _) = reach_in_place(model, config, target, *start, &mut axes, 0);
    if evaluated {
        *last = Some((outcome.joints, axes));
    }
    outcome
}

/// The orientation tolerance as the bound of what [`task_measure`] compares with it: the sine
/// of the angle for the full orientation (one `asin` per reach instead of one per evaluation),
/// the angle itself where the spin is free.
#[inline(always)]
pub(crate) fn orientation_threshold(config: &ReachConfig) -> f64 {
    let tolerance = config.orientation_tolerance;
    if config.task.frees_spin() {
        tolerance
    } else if tolerance < std::f64::consts::FRAC_PI_2 {
        super::trig::sin_cos(tolerance).0
    } else {
        f64::INFINITY
    }
}

/// What one evaluation's error is, as the reach's tolerance test and step need it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TaskMeasure {
    /// The position error's norm (without its part along the tool axis where the plunge is
    /// free).
    pub position: f64,
    /// The orientation measure compared with [`orientation_threshold`]: `|vect(Q^T Qf)|`, the
    /// sine of the error angle, for the full orientation; the angle between the tool axes where
    /// the spin is free.
    pub orientation: f64,
    /// The position error `pf - p`, not projected.
    pub dp: Vector3<f64>,
    /// The orientation error vector in base coordinates: `Q vect(Q^T Qf)` (full orientation),
    /// `e x e_f` (free spin).
    pub dq: Vector3<f64>,
}

/// Below this sine, [`asin_of_small`] sums the series instead of calling libm.
const SMALL_SINE: f64 = 1e-2;

/// `asin(x)` for the small errors of a converged reach: the series `x + x^3/6 + 3x^5/40 +
/// 5x^7/112` below [`SMALL_SINE`] (the next term is under 1e-17 of x there, below one unit in
/// the last place), libm's `asin` (clamped) above.
#[inline(always)]
fn asin_of_small(x: f64) -> f64 {
    if x < SMALL_SINE {
        let x2 = x * x;
        x + x * x2 * (1.0 / 6.0 + x2 * (3.0 / 40.0 + x2 * (5.0 / 112.0)))
    } else {
        asin_clamped(x)
    }
}

impl TaskMeasure {
    /// The orientation error in radians, as reported ([`task_errors`]'s).
    #[inline(always)]
    pub fn orientation_rad(&self, task: TaskMode) -> f64 {
        if task.frees_spin() {
            self.orientation
        } else {
            asin_of_small(self.orientation)
        }
    }

    /// The larger of the two errors relative to the tolerances (compares two starts).
    #[inline(always)]
    pub fn relative(&self, config: &ReachConfig, threshold: f64) -> f64 {
        (self.position / config.position_tolerance).max(self.orientation / threshold)
    }
}

/// [`task_errors`] and the error twist, for the reach loop: `vect(Q^T Qf)` from the six dot
/// products it needs, its norm without the rotation by Q (which keeps it).
#[inline(always)]
pub(crate) fn task_measure(pose: &Pose, target: &Target, task: TaskMode) -> TaskMeasure {
    let r = &pose.rotation;
    let e = r.column(2).into_owned();
    let dp = target.position - pose.position;
    let position = if task.frees_plunge() {
        (dp - e * e.dot(&dp)).norm()
    } else {
        dp.norm()
    };
    let (orientation, dq) = if task.frees_spin() {
        let ef = target.rotation.column(2);
        let cross = e.cross(&ef);
        (cross.norm().atan2(e.dot(&ef)), cross)
    } else {
        let (q0, q1) = (r.column(0), r.column(1));
        let f = &target.rotation;
        let (f0, f1, f2) = (f.column(0), f.column(1), f.column(2));
        // vect(A), A = Q^T Qf: A_ij = Q_i . Qf_j.
        let v = Vector3::new(
            0.5 * (e.dot(&f1) - q1.dot(&f2)),
            0.5 * (q0.dot(&f2) - e.dot(&f0)),
            0.5 * (q1.dot(&f0) - q0.dot(&f1)),
        );
        (v.norm(), q0 * v.x + q1 * v.y + e * v.z)
    };
    TaskMeasure {
        position,
        orientation,
        dp,
        dq,
    }
}

/// [`reach`] from `start`, whose evaluation `axes` holds, applying at least `min_iterations`
/// updates (within the budget) even where `start` is within tolerance. `axes` is the reach's
/// working evaluation: on return it holds the last one made, and the flag says whether that is
/// the evaluation of the returned joints (it is not when wrapping changed them); with it comes
/// that evaluation's [`TaskMeasure`]. No copy of an evaluation is made.
pub(crate) fn reach_in_place(
    model: &RobotModel,
    config: &ReachConfig,
    target: &Target,
    start: Joints,
    axes: &mut JointAxes,
    min_iterations: u32,
) -> (ReachOutcome, bool, TaskMeasure) {
    let first = task_measure(&axes.tool, target, config.task);
    let threshold = orientation_threshold(config);
    reach_measured(
        model,
        config,
        threshold,
        target,
        start,
        axes,
        first,
        min_iterations,
    )
}

/// [`reach_in_place`] given the start's [`TaskMeasure`] (a caller that compared starts has it)
/// and the config's [`orientation_threshold`]. A start within the tolerances that needs no
/// update returns at once: the iteration's set-up (the model's loop-invariant work, hoisted by
/// the compiler) is only paid by a reach that iterates.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn reach_measured(
    model: &RobotModel,
    config: &ReachConfig,
    threshold: f64,
    target: &Target,
    start: Joints,
    axes: &mut JointAxes,
    first: TaskMeasure,
    min_iterations: u32,
) -> (ReachOutcome, bool, TaskMeasure) {
    if min_iterations == 0 && within(config, threshold, &first) {
        let (outcome, evaluated) = finish(model, config, start, &first, 0, true, false);
        return (outcome, evaluated, first);
    }
    iterate(
        model,
        config,
        threshold,
        target,
        start,
        axes,
        first,
        min_iterations,
    )
}

/// Whether a measured error is within the config's tolerances.
#[inline(always)]
pub(crate) fn within(config: &ReachConfig, threshold: f64, measure: &TaskMeasure) -> bool {
    measure.position <= config.position_tolerance && measure.orientation <= threshold
}

/// The outcome of a reach that ended at `q` (wrapped into [-2 pi, 2 pi] here) with `measure`
/// after `iterations` updates, and whether wrapping left the joints as evaluated.
#[inline(always)]
fn finish(
    model: &RobotModel,
    config: &ReachConfig,
    mut q: Joints,
    measure: &TaskMeasure,
    iterations: u32,
    converged: bool,
    damped: bool,
) -> (ReachOutcome, bool) {
    let evaluated_at = q;
    for v in q.iter_mut() {
        *v = wrap_two_turns(*v);
    }
    let status = if converged {
        if model.first_joint_outside_limits(&q).is_some() {
            ReachStatus::OutsideJointLimits
        } else {
            ReachStatus::Converged
        }
    } else if damped {
        ReachStatus::Singular
    } else {
        ReachStatus::BudgetExhausted
    };
    let outcome = ReachOutcome {
        joints: q,
        iterations,
        position_error: measure.position,
        orientation_error: measure.orientation_rad(config.task),
        status,
    };
    (outcome, q == evaluated_at)
}

/// The reach's iteration ([`reach_measured`] past its early return).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn iterate(
    model: &RobotModel,
    config: &ReachConfig,
    threshold: f64,
    target: &Target,
    start: Joints,
    axes: &mut JointAxes,
    first: TaskMeasure,
    min_iterations: u32,
) -> (ReachOutcome, bool, TaskMeasure) {
    let mut q = start;
    let mut iterations = 0u32;
    let mut damped = false;
    let split = model.has_spherical_wrist();
    let mut measure = first;
    loop {
        if iterations > 0 {
            joint_axes_into(model, &q, axes);
            measure = task_measure(&axes.tool, target, config.task);
        }
        let converged = within(config, threshold, &measure);
        if (converged && iterations >= min_iterations) || iterations >= config.max_iterations {
            let (outcome, evaluated) =
                finish(model, config, q, &measure, iterations, converged, damped);
            return (outcome, evaluated, measure);
        }
        // Only the tool axis is a task where the spin is free: `dq` turns it straight onto the
        // target's axis (the full error twist, projected, would vanish as the free spin drifts
        // half a turn away).
        let dp = measure.dp * config.gain;
        let dq = measure.dq * config.gain;
        let dx = Vector6::new(dq.x, dq.y, dq.z, dp.x, dp.y, dp.z);
        let free_spin = (config.task == TaskMode::FreeSpin && split)
            .then(|| free_spin_step(model, config, axes, &q, &dx, iterations == 0))
            .flatten();
        let mut step = if let Some(step) = free_spin {
            damped = false;
            step
        } else if config.task == TaskMode::Full {
            match split.then(|| wrist_split_step(axes, &dx)).flatten() {
                Some(step) => {
                    damped = false;
                    step
                }
                None => {
                    let (step, was_damped) = joint_step(&axes.jacobian(), dx);
                    damped = was_damped;
                    step
                }
            }
        } else {
            projected_task_step(
                model,
                config,
                &axes.tool,
                &axes.jacobian(),
                &q,
                dx,
                iterations == 0,
            )
        };
        // A step this large only happens far from any solution (an unreachable target): keep
        // the joints finite and the iteration bounded.
        let largest = step.amax();
        if largest > MAX_JOINT_STEP {
            step *= MAX_JOINT_STEP / largest;
        }
        q += step;
        iterations += 1;
    }
}

mod freed;
use freed::{free_spin_step, projected_task_step};
#[cfg(test)]
mod tests;
