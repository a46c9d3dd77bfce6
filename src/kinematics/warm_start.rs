//! The warm start of a path's reaches: each row's reach starts from the previous row's joints
//! plus the joint motion the path has been making (extrapolated to first or second order in the
//! distance along the path, so a timing law that speeds up or slows down scales it), and falls
//! back to the previous row's joints where that start is the better one, judged by the first
//! evaluation's error. Deterministic (a function of the rows it was fed since its last restart)
//! and allocation-free.

use super::forward::{joint_axes, JointAxes};
use super::model::{Joints, RobotModel};
use super::reach::{reach_from, reach_warm, task_errors, LastEvaluation, ReachConfig};
use super::reach::{ReachOutcome, ReachStatus, Target};
use nalgebra::Vector3;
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
}

/// How many earlier rows the warm start remembers.
const HISTORY: usize = 3;

/// A path's warm start: the last rows' joints and target points, and the forward kinematics of
/// the last row's final joints (reused when the reach starts there).
#[derive(Clone, Copy, Debug)]
pub struct WarmStart {
    prediction: Prediction,
    /// The joints to start from when there is no history (a restart's).
    start: Joints,
    /// The last rows' final joints, newest first (`len` of them valid).
    joints: [Joints; HISTORY],
    /// Their targets' positions.
    points: [Vector3<f64>; HISTORY],
    len: usize,
    last: LastEvaluation,
    predicted: u64,
    fell_back: u64,
}

impl WarmStart {
    /// A warm start that starts the first reach from `start`.
    pub fn new(prediction: Prediction, start: Joints) -> Self {
        WarmStart {
            prediction,
            start,
            joints: [start; HISTORY],
            points: [Vector3::zeros(); HISTORY],
            len: 0,
            last: None,
            predicted: 0,
            fell_back: 0,
        }
    }

    /// Forgets the rows so far: the next reach starts from `start` (no prediction for two
    /// rows). The counts of predicted and fallen-back rows are kept.
    pub fn restart(&mut self, start: Joints) {
        *self = WarmStart {
            predicted: self.predicted,
            fell_back: self.fell_back,
            ..WarmStart::new(self.prediction, start)
        };
    }

    /// As if the last row had ended at `joints` on a target at `point`: the state
    /// [`WarmStart::restart`] and one reach leave.
    pub fn restart_after(&mut self, joints: Joints, point: Vector3<f64>) {
        self.restart(joints);
        self.push(joints, point);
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

    fn push(&mut self, joints: Joints, point: Vector3<f64>) {
        self.joints.copy_within(0..HISTORY - 1, 1);
        self.points.copy_within(0..HISTORY - 1, 1);
        self.joints[0] = joints;
        self.points[0] = point;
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
        let outcome = match self.predict(&target.position) {
            Some(predicted) => {
                self.reach_predicted(model, config, polish.is_some(), target, &previous, &predicted)
            }
            None => reach_warm(model, config, target, &previous, &mut self.last),
        };
        let (outcome, polish_iterations) =
            match polish.filter(|_| outcome.status == ReachStatus::Converged) {
                None => (outcome, 0),
                Some(polish) => {
                    let polished = reach_warm(model, polish, target, &outcome.joints, &mut self.last);
                    if polished.status == ReachStatus::Converged {
                        let iterations = outcome.iterations;
                        (
                            ReachOutcome {
                                iterations,
                                ..polished
                            },
                            polished.iterations,
                        )
                    } else {
                        self.last = None;
                        (outcome, polished.iterations)
                    }
                }
            };
        self.push(outcome.joints, target.position);
        (outcome, polish_iterations)
    }

    /// The predicted start for a row whose target is at `point`, if the history allows one.
    fn predict(&self, point: &Vector3<f64>) -> Option<Joints> {
        let order = match self.prediction {
            Prediction::Previous => return None,
            Prediction::FirstOrder => 1,
            Prediction::SecondOrder => 2,
        };
        if self.len < 2 {
            return None;
        }
        // Steps along the path (chords between the targets), newest first: c this row's, a the
        // last one's, b the one before.
        let c = (point - self.points[0]).norm();
        let a = (self.points[0] - self.points[1]).norm();
        if a <= 0.0 || !c.is_finite() {
            return None;
        }
        let d1 = turn_difference(&self.joints[0], &self.joints[1]);
        if order == 1 || self.len < 3 {
            return Some(self.joints[0] + d1 * (c / a));
        }
        let b = (self.points[1] - self.points[2]).norm();
        if b <= 0.0 {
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
    /// (whose evaluation the last reach left), judged by their task errors against `target`
    /// relative to the tolerances.
    fn reach_predicted(
        &mut self,
        model: &RobotModel,
        config: &ReachConfig,
        polished: bool,
        target: &Target,
        previous: &Joints,
        predicted: &Joints,
    ) -> ReachOutcome {
        let plain = self
            .last
            .take()
            .filter(|(at, _)| at == previous)
            .map(|(_, axes)| axes)
            .unwrap_or_else(|| joint_axes(model, previous));
        let guess = joint_axes(model, predicted);
        let score = |axes: &JointAxes| {
            let (p, o) = task_errors(&axes.tool, target, config.task);
            (p / config.position_tolerance).max(o / config.orientation_tolerance)
        };
        // Without a polish, at least one update from either start: a row left at a prediction
        // that happens to be within tolerance would carry its error into the next prediction,
        // and the errors would drift up to the tolerance; one update leaves a quarter of the
        // prediction's (gain 0.75). A polish makes that update itself, with gain 1.
        let min_iterations = if polished { 0 } else { 1 };
        if score(&guess) <= score(&plain) {
            self.predicted += 1;
            reach_from(model, config, target, *predicted, guess, min_iterations, &mut self.last)
        } else {
            self.fell_back += 1;
            reach_from(model, config, target, *previous, plain, min_iterations, &mut self.last)
        }
    }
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
mod tests {
    use super::*;

    /// A warm start whose history is the rows at path distances `s` (newest last) with
    /// joints `q(s)`.
    fn fed(prediction: Prediction, s: &[f64], q: impl Fn(f64) -> Joints) -> WarmStart {
        let mut w = WarmStart::new(prediction, q(s[0]));
        for &si in s {
            w.push(q(si), Vector3::new(si, 0.0, 0.0));
        }
        w
    }

    fn quadratic(s: f64) -> Joints {
        Joints::from_fn(|i, _| 0.3 * i as f64 - 1.0 + (0.2 + 0.1 * i as f64) * s - 0.7 * s * s)
    }

    fn linear(s: f64) -> Joints {
        Joints::from_fn(|i, _| 0.5 - 0.2 * i as f64 + (0.3 - 0.1 * i as f64) * s)
    }

    #[test]
    fn the_second_order_prediction_is_exact_on_a_quadratic_with_uneven_steps() {
        // Steps shrinking and growing, as a timing law's ramps make them.
        let s = [0.0, 0.01, 0.013, 0.0135];
        let w = fed(Prediction::SecondOrder, &s[..3], quadratic);
        let p = w.predict(&Vector3::new(s[3], 0.0, 0.0)).unwrap();
        assert!(
            (p - quadratic(s[3])).amax() < 1e-14,
            "{p} vs {}",
            quadratic(s[3])
        );
        let p = w.predict(&Vector3::new(0.02, 0.0, 0.0)).unwrap();
        assert!((p - quadratic(0.02)).amax() < 1e-13);
    }

    #[test]
    fn the_first_order_prediction_scales_the_last_step_by_the_ratio_of_steps() {
        let w = fed(Prediction::FirstOrder, &[0.0, 0.01], linear);
        for next in [0.011, 0.02, 0.05] {
            let p = w.predict(&Vector3::new(next, 0.0, 0.0)).unwrap();
            assert!((p - linear(next)).amax() < 1e-14);
        }
        // With two rows only, the second order falls back to the first.
        let w = fed(Prediction::SecondOrder, &[0.0, 0.01], linear);
        let p = w.predict(&Vector3::new(0.03, 0.0, 0.0)).unwrap();
        assert!((p - linear(0.03)).amax() < 1e-14);
    }

    #[test]
    fn no_prediction_without_two_rows_or_a_step() {
        assert!(fed(Prediction::SecondOrder, &[0.0], linear)
            .predict(&Vector3::new(0.01, 0.0, 0.0))
            .is_none());
        // Two rows at the same point: no step to scale by.
        assert!(fed(Prediction::SecondOrder, &[0.2, 0.2], linear)
            .predict(&Vector3::new(0.3, 0.0, 0.0))
            .is_none());
        assert!(fed(Prediction::Previous, &[0.0, 0.01, 0.02], linear)
            .predict(&Vector3::new(0.03, 0.0, 0.0))
            .is_none());
    }

    #[test]
    fn a_joint_wrapped_by_a_whole_turn_between_rows_is_extrapolated_the_short_way() {
        // J6 runs up to just past 2 pi, where it is wrapped by a whole turn.
        let q = |v: f64| Joints::new(0.0, 0.0, 0.0, 0.0, 0.0, v);
        let at = |k: f64| TAU - 0.015 + 0.01 * k;
        let mut w = WarmStart::new(Prediction::SecondOrder, q(at(0.0)));
        w.push(q(at(0.0)), Vector3::new(0.0, 0.0, 0.0));
        w.push(q(at(1.0)), Vector3::new(0.01, 0.0, 0.0));
        w.push(q(at(2.0) - TAU), Vector3::new(0.02, 0.0, 0.0));
        let p = w.predict(&Vector3::new(0.03, 0.0, 0.0)).unwrap();
        assert!((p[5] - (at(3.0) - TAU)).abs() < 1e-12, "{}", p[5]);
    }

    #[test]
    fn a_restart_forgets_the_rows_but_not_the_counts() {
        let mut w = fed(Prediction::SecondOrder, &[0.0, 0.01, 0.02], linear);
        w.predicted = 5;
        w.restart(linear(1.0));
        assert_eq!(w.joints(), &linear(1.0));
        assert!(w.predict(&Vector3::new(1.0, 0.0, 0.0)).is_none());
        assert_eq!(w.counts(), (5, 0));
        w.restart_after(linear(2.0), Vector3::new(2.0, 0.0, 0.0));
        assert_eq!((w.len, w.joints()), (1, &linear(2.0)));
    }
}
