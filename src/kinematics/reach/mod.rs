//! The reach step (SPEC section 4): resolved-motion-rate inverse kinematics with twist
//! decomposition, warm-started from the previous joints. Allocation-free: every matrix is 6x6
//! or smaller and lives on the stack.

use super::forward::{
    asin_clamped, joint_axes, joint_axes_into, orientation_error_vector, JointAxes, Pose,
};
use super::model::{Joints, RobotModel};
use nalgebra::{Matrix3, Vector3, Vector6};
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

/// Largest change of any joint in one iteration, in radians.
const MAX_JOINT_STEP: f64 = 0.5;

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

    /// The error twist `[dq; dp]`, as the joint steps take it.
    #[inline(always)]
    pub fn twist(&self) -> Vector6<f64> {
        let (dq, dp) = (&self.dq, &self.dp);
        Vector6::new(dq.x, dq.y, dq.z, dp.x, dp.y, dp.z)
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
        let dx = measure.twist() * config.gain;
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
mod solve;
use freed::{free_spin_step, projected_task_step};
use solve::joint_step;
pub(crate) use solve::WristSplit;
pub use solve::{solve6, wrist_split_step};
#[cfg(test)]
mod tests;
