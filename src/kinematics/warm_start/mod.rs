//! The warm start of a path's reaches: each row's reach starts from the previous row's joints
//! plus the joint motion the path has been making (extrapolated to first or second order in the
//! distance along the path, so a timing law that speeds up or slows down scales it, or, for a
//! polished path, the Newton step from the previous row's evaluation and the bend the last rows'
//! steps showed beyond theirs), and falls back to the previous row's joints where that start is
//! the better one, judged by the first evaluation's error. Deterministic (a function of the rows
//! it was fed since its last restart) and allocation-free.

use super::forward::{joint_axes_into, JointAxes};
use super::model::{Joints, RobotModel};
use super::reach::{orientation_threshold, reach_in_place, reach_measured, task_measure};
use super::reach::{within, TaskMeasure, TaskMode, WristSplit};
use super::reach::{ReachConfig, ReachOutcome, ReachStatus, Target};
use nalgebra::{Vector3, Vector6};
use std::f64::consts::{PI, TAU};

/// How a row's reach is started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prediction {
    /// From the previous row's joints (the first version's warm start).
    Previous,
    /// The previous row's joints plus the last step's joint motion, scaled by the ratio of this
    /// row's step along the path to the last one.
    FirstOrder,
    /// The quadratic through the last three rows' joints, in the distance along the path.
    SecondOrder,
    /// For a polished full task on an arm with a spherical wrist (elsewhere `SecondOrder`): the
    /// previous row's joints plus the Newton step from their evaluation (which the last row
    /// left) to this row's target, plus the bend, what each of the last four rows' exact
    /// solutions lay beyond their own Newton steps, per squared step along the path,
    /// extrapolated in the distance (a cubic where the steps change slowly, a lower degree
    /// where they change fast). The Newton step's error is second order in the step, the
    /// extrapolated bend's far smaller: at 1000 points per edge the start lands within the polish's
    /// tolerances on nearly every row, which then needs one evaluation of the forward kinematics
    /// instead of two (one at the start, one after the polish's step).
    Newton,
}

/// How many earlier rows the warm start remembers.
const HISTORY: usize = 3;

/// How many earlier rows' bends the Newton prediction extrapolates from.
const BENDS: usize = 4;

/// A path's warm start: the last rows' joints, their targets' points and the steps between
/// them, and two evaluations of the forward kinematics (the last row's final one, and room for
/// the prediction's), whose roles swap instead of being copied.
#[derive(Clone, Copy, Debug)]
pub struct WarmStart {
    prediction: Prediction,
    /// The joints to start from when there is no history (a restart's).
    start: Joints,
    /// The last rows' final joints, newest first (`len` of them valid).
    joints: [Joints; HISTORY],
    /// Their targets' positions.
    points: [Vector3<f64>; HISTORY],
    /// `steps[k]`: the distance from `points[k + 1]` to `points[k]`.
    steps: [f64; HISTORY - 1],
    len: usize,
    /// The evaluations; `evals[current]` is of `evaluated_at`, if that is `Some`.
    evals: [JointAxes; 2],
    current: usize,
    evaluated_at: Option<Joints>,
    /// For [`Prediction::Newton`]: the last row's Newton step (from the evaluation of the row
    /// before it), the bends of the last rows per squared step, newest first (`bends_len` of
    /// them valid), and the error twist `[dq; dp]` the last row ended with, if its evaluation
    /// is the one kept.
    newton: Option<Joints>,
    bends: [Joints; BENDS],
    /// `bend_steps[i]`: the step along the path of `bends[i]`'s row from the row before it.
    bend_steps: [f64; BENDS],
    bends_len: usize,
    residual: Option<Vector6<f64>>,
    thresholds: Thresholds,
    predicted: u64,
    fell_back: u64,
    evaluations: u64,
}

/// The [`orientation_threshold`]s of the last two configs asked (the reach's and the polish's),
/// so that a row does not take a sine of each tolerance again.
#[derive(Clone, Copy, Debug)]
struct Thresholds {
    /// `(orientation tolerance, spin free, threshold)`, newest first.
    known: [(f64, bool, f64); 2],
}

impl Thresholds {
    const NONE: Thresholds = Thresholds {
        known: [(f64::NAN, false, f64::NAN); 2],
    };

    #[inline(always)]
    fn of(&mut self, config: &ReachConfig) -> f64 {
        let key = (config.orientation_tolerance, config.task.frees_spin());
        for &(tolerance, spin, threshold) in &self.known {
            if (tolerance, spin) == key {
                return threshold;
            }
        }
        let threshold = orientation_threshold(config);
        self.known = [(key.0, key.1, threshold), self.known[0]];
        threshold
    }
}

impl WarmStart {
    /// A warm start that starts the first reach from `start`.
    pub fn new(prediction: Prediction, start: Joints) -> Self {
        let blank = JointAxes::blank();
        WarmStart {
            prediction,
            start,
            joints: [start; HISTORY],
            points: [Vector3::zeros(); HISTORY],
            steps: [0.0; HISTORY - 1],
            len: 0,
            evals: [blank; 2],
            current: 0,
            evaluated_at: None,
            newton: None,
            bends: [Joints::zeros(); BENDS],
            bend_steps: [0.0; BENDS],
            bends_len: 0,
            residual: None,
            thresholds: Thresholds::NONE,
            predicted: 0,
            fell_back: 0,
            evaluations: 0,
        }
    }

    /// Forgets the rows so far: the next reach starts from `start` (no prediction for two
    /// rows). The counts of predicted and fallen-back rows are kept.
    pub fn restart(&mut self, start: Joints) {
        self.start = start;
        self.len = 0;
        self.evaluated_at = None;
        self.newton = None;
        self.bends_len = 0;
        self.residual = None;
    }

    /// As if the last row had ended at `joints` on a target at `point`: the state
    /// [`WarmStart::restart`] and one reach leave.
    pub fn restart_after(&mut self, joints: Joints, point: Vector3<f64>) {
        self.restart(joints);
        self.push(joints, point, 0.0);
    }

    /// The joints the last reach ended with (a restart's start before any).
    pub fn joints(&self) -> &Joints {
        if self.len == 0 {
            &self.start
        } else {
            &self.joints[0]
        }
    }

    /// Reaches since the first that started from the prediction, and those that fell back to
    /// the previous row's joints because the prediction was further off.
    pub fn counts(&self) -> (u64, u64) {
        (self.predicted, self.fell_back)
    }

    /// Evaluations of the forward kinematics made by the reaches since this warm start was made
    /// (kept across restarts): the cost of a row, beside its iterations.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Remembers a row that ended at `joints`, its target at `point`, `step` from the last.
    fn push(&mut self, joints: Joints, point: Vector3<f64>, step: f64) {
        self.joints.copy_within(0..HISTORY - 1, 1);
        self.points.copy_within(0..HISTORY - 1, 1);
        self.steps.copy_within(0..HISTORY - 2, 1);
        self.joints[0] = joints;
        self.points[0] = point;
        self.steps[0] = step;
        self.len = (self.len + 1).min(HISTORY);
    }

    /// Reaches `target` from the warm start, then, with `polish`, polishes the converged joints
    /// (full Newton steps to the polish's tolerances, as the smooth timing asks), and remembers
    /// the row. Returns the outcome (its `iterations` the reach's own) and the polish's
    /// iterations. A polish that does not converge leaves the reach's result.
    pub fn reach(
        &mut self,
        model: &RobotModel,
        config: &ReachConfig,
        polish: Option<&ReachConfig>,
        target: &Target,
    ) -> (ReachOutcome, u32) {
        let previous = *self.joints();
        let step = if self.len > 0 {
            (target.position - self.points[0]).norm()
        } else {
            0.0
        };
        if self.evaluated_at != Some(previous) {
            joint_axes_into(model, &previous, &mut self.evals[self.current]);
            self.evaluations += 1;
        }
        let newton = self.len > 0
            && self.prediction == Prediction::Newton
            && polish.is_some()
            && config.task == TaskMode::Full
            && model.has_spherical_wrist();
        let started = match newton.then(|| self.newton_start(target, &previous, step)) {
            Some(Some((predicted, at_plain))) => Some((predicted, Some(at_plain))),
            _ => self
                .predict_with_step(step)
                .map(|predicted| (predicted, None)),
        };
        let (chosen, outcome, evaluated, measure) = match started {
            Some((predicted, at_plain)) => {
                self.evaluations += 1;
                self.reach_predicted(
                    model,
                    config,
                    polish.is_some(),
                    target,
                    (&previous, at_plain),
                    &predicted,
                )
            }
            None => {
                let (out, evaluated, measure) = reach_in_place(
                    model,
                    config,
                    target,
                    previous,
                    &mut self.evals[self.current],
                    0,
                );
                (self.current, out, evaluated, measure)
            }
        };
        self.current = chosen;
        self.evaluated_at = evaluated.then_some(outcome.joints);
        self.evaluations += outcome.iterations as u64;
        let (outcome, polish_iterations, last) = match polish {
            Some(polish) if outcome.status == ReachStatus::Converged => {
                self.polish(model, polish, target, outcome, measure)
            }
            _ => (outcome, 0, measure),
        };
        self.evaluations += polish_iterations as u64;
        self.residual = (self.evaluated_at == Some(outcome.joints)).then(|| last.twist());
        self.push(outcome.joints, target.position, step);
        (outcome, polish_iterations)
    }

    /// The [`Prediction::Newton`] start for `target`, `c` along the path from the last row, and
    /// the previous row's error against it (from its evaluation, `evals[current]`); `None` near
    /// an arm or wrist singularity, where the split solve is not trusted (the bends are then
    /// forgotten). Records this row's Newton step and the last row's bend.
    fn newton_start(
        &mut self,
        target: &Target,
        previous: &Joints,
        c: f64,
    ) -> Option<(Joints, TaskMeasure)> {
        let evaluation = &self.evals[self.current];
        let at_plain = task_measure(&evaluation.tool, target, TaskMode::Full);
        let Some(split) = WristSplit::new(evaluation) else {
            self.newton = None;
            self.bends_len = 0;
            return None;
        };
        let newton = split.predicted_step(&at_plain.twist());
        // The last row's exact solution is its joints plus the Newton correction of the error
        // it ended with (second order in that error, 1e-9 m: nothing); how far that lies beyond
        // the Newton step it was predicted with is its bend, about half the second derivative
        // of the forward kinematics along the step, so it scales with the square of the step.
        let a = self.steps[0];
        match (self.newton, self.residual) {
            (Some(last_newton), Some(residual)) if self.len >= 2 && a > 0.0 => {
                let bend = turn_difference(&self.joints[0], &self.joints[1])
                    + split.predicted_step(&residual)
                    - last_newton;
                self.bends.copy_within(0..BENDS - 1, 1);
                self.bend_steps.copy_within(0..BENDS - 1, 1);
                self.bends[0] = bend * (1.0 / (a * a));
                self.bend_steps[0] = a;
                self.bends_len = (self.bends_len + 1).min(BENDS);
            }
            _ => self.bends_len = 0,
        }
        self.newton = Some(newton);
        let bend = self.extrapolated_bend(c) * (c * c);
        Some((previous + newton + bend, at_plain))
    }

    /// The bend per squared step at `c` along the path from the last row, extrapolated from the
    /// last rows' by the polynomial through as many of them as the steps allow: a cubic through
    /// four where each step is within a factor of two of the one before, fewer where the steps
    /// change fast (the ends of the ramps, where a higher degree overshoots).
    #[inline(always)]
    fn extrapolated_bend(&self, c: f64) -> Joints {
        let even = |x: f64, y: f64| y > 0.0 && (0.5..2.0).contains(&(x / y));
        let s = &self.bend_steps;
        let mut nodes = self.bends_len.min(2);
        if self.bends_len >= 3 && even(c, s[0]) && even(s[0], s[1]) {
            nodes = 3;
            if self.bends_len >= 4 && even(s[1], s[2]) {
                nodes = 4;
            }
        }
        // Nodes at 0, -s0, -(s0 + s1), .. along the path.
        let b = &self.bends;
        match nodes {
            0 => Joints::zeros(),
            1 => b[0],
            2 => b[0] + (b[0] - b[1]) * (c / s[0]),
            3 => lagrange(c, [0.0, -s[0], -s[0] - s[1]], [&b[0], &b[1], &b[2]]),
            _ => lagrange(
                c,
                [0.0, -s[0], -s[0] - s[1], -s[0] - s[1] - s[2]],
                [&b[0], &b[1], &b[2], &b[3]],
            ),
        }
    }

    /// The polish of a converged `outcome`, from its evaluation and `measure` (made again only
    /// if wrapping moved its joints), and the measure of the polished joints' evaluation.
    fn polish(
        &mut self,
        model: &RobotModel,
        polish: &ReachConfig,
        target: &Target,
        outcome: ReachOutcome,
        measure: TaskMeasure,
    ) -> (ReachOutcome, u32, TaskMeasure) {
        let axes = &mut self.evals[self.current];
        let (polished, evaluated, last) = if self.evaluated_at == Some(outcome.joints) {
            let threshold = self.thresholds.of(polish);
            if within(polish, threshold, &measure) {
                // Already polished (the prediction landed within the polish's tolerances): the
                // polish would end where it starts, with the same outcome.
                return (outcome, 0, measure);
            }
            reach_measured(
                model,
                polish,
                threshold,
                target,
                outcome.joints,
                axes,
                measure,
                0,
            )
        } else {
            joint_axes_into(model, &outcome.joints, axes);
            self.evaluations += 1;
            reach_in_place(model, polish, target, outcome.joints, axes, 0)
        };
        if polished.status != ReachStatus::Converged {
            self.evaluated_at = None;
            return (outcome, polished.iterations, last);
        }
        self.evaluated_at = evaluated.then_some(polished.joints);
        let iterations = outcome.iterations;
        (
            ReachOutcome {
                iterations,
                ..polished
            },
            polished.iterations,
            last,
        )
    }

    /// The predicted start for a row whose target is at `point`, if the history allows one
    /// (the extrapolation alone, before it is compared with the previous row's joints).
    pub fn predict(&self, point: &Vector3<f64>) -> Option<Joints> {
        if self.len == 0 {
            return None;
        }
        self.predict_with_step(((point - self.points[0]).norm()).max(0.0))
    }

    /// [`WarmStart::predict`] for a row `c` along the path from the last.
    #[inline(always)]
    fn predict_with_step(&self, c: f64) -> Option<Joints> {
        let second = match self.prediction {
            Prediction::Previous => return None,
            Prediction::FirstOrder => false,
            Prediction::SecondOrder | Prediction::Newton => true,
        };
        // Steps along the path (chords between the targets): c this row's, a the last one's, b
        // the one before.
        let a = self.steps[0];
        if self.len < 2 || a <= 0.0 || !c.is_finite() {
            return None;
        }
        let d1 = turn_difference(&self.joints[0], &self.joints[1]);
        let b = self.steps[1];
        if !second || self.len < 3 || b <= 0.0 {
            return Some(self.joints[0] + d1 * (c / a));
        }
        // The quadratic through (0, q0), (-a, q1), (-a-b, q2) at c, written with the
        // differences d1 = q0 - q1 and d2 = q1 - q2 (Lagrange weights l1 of q1, l2 of q2).
        let d2 = turn_difference(&self.joints[1], &self.joints[2]);
        let l1 = -c * (c + a + b) / (a * b);
        let l2 = c * (c + a) / ((a + b) * b);
        Some(self.joints[0] - d1 * (l1 + l2) - d2 * l2)
    }

    /// The reach from the better of two starts: the prediction, or the previous row's joints
    /// (whose evaluation the last reach left; with their error against `target`, if it was
    /// measured already), judged by their task errors against `target` relative to the
    /// tolerances. Returns which evaluation the reach worked in.
    fn reach_predicted(
        &mut self,
        model: &RobotModel,
        config: &ReachConfig,
        polished: bool,
        target: &Target,
        (previous, at_previous): (&Joints, Option<TaskMeasure>),
        predicted: &Joints,
    ) -> (usize, ReachOutcome, bool, TaskMeasure) {
        let (plain, guess) = (self.current, 1 - self.current);
        joint_axes_into(model, predicted, &mut self.evals[guess]);
        let threshold = self.thresholds.of(config);
        let at_guess = task_measure(&self.evals[guess].tool, target, config.task);
        let guess_off = at_guess.relative(config, threshold);
        // Without a polish, at least one update from either start: a row left at a prediction
        // that happens to be within tolerance would carry its error into the next prediction,
        // and the errors would drift up to the tolerance; one update leaves a quarter of the
        // prediction's (gain 0.75). A polish makes that update itself, with gain 1, and then a
        // prediction within the tolerances needs no comparison: no start needs fewer updates,
        // and the polish ends either at its own tolerance.
        let min_iterations = if polished { 0 } else { 1 };
        let at_plain = (!(polished && guess_off <= 1.0))
            .then(|| {
                at_previous
                    .unwrap_or_else(|| task_measure(&self.evals[plain].tool, target, config.task))
            })
            .filter(|at_plain| at_plain.relative(config, threshold) < guess_off);
        let (chosen, start, measure) = if let Some(at_plain) = at_plain {
            self.fell_back += 1;
            (plain, *previous, at_plain)
        } else {
            self.predicted += 1;
            (guess, *predicted, at_guess)
        };
        let (outcome, evaluated, last) = reach_measured(
            model,
            config,
            threshold,
            target,
            start,
            &mut self.evals[chosen],
            measure,
            min_iterations,
        );
        (chosen, outcome, evaluated, last)
    }
}

/// The polynomial through `values` at the path distances `at`, evaluated at `x` (Lagrange's
/// form; one division a node).
#[inline(always)]
fn lagrange<const N: usize>(x: f64, at: [f64; N], values: [&Joints; N]) -> Joints {
    let mut sum = Joints::zeros();
    for i in 0..N {
        let (mut above, mut below) = (1.0, 1.0);
        for j in 0..N {
            if j != i {
                above *= x - at[j];
                below *= at[i] - at[j];
            }
        }
        sum += values[i] * (above / below);
    }
    sum
}

/// `a - b` per joint, taken the short way round where a joint was wrapped by a whole turn
/// between the two rows (joints are kept within [-2 pi, 2 pi]).
#[inline(always)]
fn turn_difference(a: &Joints, b: &Joints) -> Joints {
    Joints::from_fn(|i, _| {
        let d = a[i] - b[i];
        if d.abs() > PI {
            d - TAU * (d / TAU).round()
        } else {
            d
        }
    })
}

#[cfg(test)]
mod tests;
