//! The motion check of a trajectory as reports show it: the largest velocity, acceleration and
//! jerk ratio (measured / limit) per joint, with the row, at the file's dt and after C2
//! interpolation at the servo cycles (8 and 4 ms), and whether all are at most 1.

use super::ratios::{limit_ratios, JointLimits, LimitRatios, Peak};
use super::{servo_ratios, servo_row, SERVO_CYCLES_S};
use crate::kinematics::{Joints, RobotModel, JOINTS};
use serde::{Deserialize, Serialize};

/// The largest ratio of one derivative: where it is, and each joint's own largest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RatioPeak {
    /// Measured / limit.
    pub ratio: f64,
    /// The joint, 1-based.
    pub joint: usize,
    /// The row (0-based; line `row + 2` of a .trj file) where the difference ends, or for a
    /// servo cycle the row whose segment holds the sample.
    pub row: usize,
    /// Each joint's largest ratio, joint 1 first.
    pub per_joint: [f64; JOINTS],
}

/// The ratios at one sampling: the file's dt, or a servo cycle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RatioSet {
    /// The sampling period, milliseconds.
    pub cycle_ms: f64,
    /// Largest velocity / limit over all joints.
    pub max_speed_ratio: f64,
    /// Largest acceleration / limit.
    pub max_accel_ratio: f64,
    /// Largest jerk / limit.
    pub max_jerk_ratio: f64,
    /// Where the velocity peak is.
    pub speed: RatioPeak,
    /// Where the acceleration peak is.
    pub accel: RatioPeak,
    /// Where the jerk peak is.
    pub jerk: RatioPeak,
}

/// The motion check of a trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionCheck {
    /// At the file's dt, by finite differences of the rows.
    pub at_dt: RatioSet,
    /// After interpolation at each servo cycle.
    pub servo: Vec<RatioSet>,
    /// Every ratio at most 1.
    pub within_limits: bool,
}

impl RatioSet {
    /// The ratios `r` measured against `limits`, with `row_of` turning a sample into its row.
    pub fn new(r: &LimitRatios, limits: &JointLimits, row_of: impl Fn(usize) -> usize) -> RatioSet {
        let peak = |p: &Peak, max: &Joints, limit: &Joints| RatioPeak {
            ratio: p.ratio,
            joint: p.joint + 1,
            row: row_of(p.sample),
            per_joint: std::array::from_fn(|j| max[j] / limit[j]),
        };
        RatioSet {
            cycle_ms: r.dt * 1e3,
            max_speed_ratio: r.speed.ratio,
            max_accel_ratio: r.accel.ratio,
            max_jerk_ratio: r.jerk.ratio,
            speed: peak(&r.speed, &r.max_speed, &limits.speed),
            accel: peak(&r.accel, &r.max_accel, &limits.accel),
            jerk: peak(&r.jerk, &r.max_jerk, &limits.jerk),
        }
    }

    /// Whether every ratio is at most 1 (a NaN is not).
    pub fn within_limits(&self) -> bool {
        self.max_speed_ratio <= 1.0 && self.max_accel_ratio <= 1.0 && self.max_jerk_ratio <= 1.0
    }

    /// The ratios above 1, in words: `acceleration 2.811 x its limit (joint 4, line 203) at
    /// 40 ms`.
    pub fn violations(&self) -> Vec<String> {
        [
            ("velocity", &self.speed),
            ("acceleration", &self.accel),
            ("jerk", &self.jerk),
        ]
        .into_iter()
        // A NaN ratio is a violation too.
        .filter(|(_, p)| p.ratio.is_nan() || p.ratio > 1.0)
        .map(|(what, p)| {
            format!(
                "{what} {:.3} x its limit (joint {}, line {}) at {} ms",
                p.ratio,
                p.joint,
                p.row + 2,
                self.cycle_ms
            )
        })
        .collect()
    }

    /// One line: `speed 0.184 (J4, line 196)  accel ...  jerk ...`.
    pub fn line(&self) -> String {
        let one = |name: &str, p: &RatioPeak| {
            format!("{name} {:.3} (J{}, line {})", p.ratio, p.joint, p.row + 2)
        };
        format!(
            "{}  {}  {}",
            one("speed", &self.speed),
            one("accel", &self.accel),
            one("jerk", &self.jerk)
        )
    }
}

/// Measures `rows` (setpoints `dt` apart) against the model's limits at dt and at the servo
/// cycles of [`SERVO_CYCLES_S`].
pub fn motion_check(model: &RobotModel, rows: &[Joints], dt: f64) -> MotionCheck {
    let limits = JointLimits::of(model);
    let at_dt = RatioSet::new(&limit_ratios(rows, dt, &limits), &limits, |s| s);
    let servo: Vec<RatioSet> = SERVO_CYCLES_S
        .iter()
        .map(|&cycle| {
            RatioSet::new(&servo_ratios(rows, dt, cycle, &limits), &limits, |s| {
                servo_row(s, dt, cycle).min(rows.len().saturating_sub(1))
            })
        })
        .collect();
    let within_limits = at_dt.within_limits() && servo.iter().all(RatioSet::within_limits);
    MotionCheck {
        at_dt,
        servo,
        within_limits,
    }
}

impl MotionCheck {
    /// Every ratio above 1, in words, with the sampling it was found at.
    pub fn violations(&self) -> Vec<String> {
        violations(&self.at_dt, &self.servo)
    }
}

/// Every ratio above 1 of a check at dt and at the servo cycles, in words.
pub fn violations(at_dt: &RatioSet, servo: &[RatioSet]) -> Vec<String> {
    std::iter::once(at_dt)
        .chain(servo)
        .flat_map(RatioSet::violations)
        .collect()
}

/// The worst velocity, acceleration and jerk above 1 over the check at dt and at the servo
/// cycles, in words, one each at most: `jerk 4.006 x (joint 4, line 352, 4 ms)`; the short form
/// an error message gives, and the line of the first.
pub fn summary(at_dt: &RatioSet, servo: &[RatioSet]) -> (Vec<String>, usize) {
    let sets: Vec<&RatioSet> = std::iter::once(at_dt).chain(servo).collect();
    let mut words = Vec::new();
    let mut first_line = None;
    for (what, pick) in [
        (
            "velocity",
            (|s: &RatioSet| &s.speed) as fn(&RatioSet) -> &RatioPeak,
        ),
        ("acceleration", |s: &RatioSet| &s.accel),
        ("jerk", |s: &RatioSet| &s.jerk),
    ] {
        // The largest over the samplings (a NaN first, so it is never hidden).
        let worst = sets
            .iter()
            .map(|s| (s.cycle_ms, pick(s)))
            .filter(|(_, p)| p.ratio.is_nan() || p.ratio > 1.0)
            .max_by(|a, b| {
                let key = |p: &RatioPeak| {
                    if p.ratio.is_nan() {
                        f64::INFINITY
                    } else {
                        p.ratio
                    }
                };
                key(a.1).total_cmp(&key(b.1))
            });
        if let Some((cycle_ms, p)) = worst {
            words.push(format!(
                "{what} {:.3} x (joint {}, line {}, {cycle_ms} ms)",
                p.ratio,
                p.joint,
                p.row + 2
            ));
            first_line.get_or_insert(p.row + 2);
        }
    }
    (words, first_line.unwrap_or(1))
}

impl MotionCheck {
    /// The summary lines of this check and how many of them are violations.
    pub fn summary(&self) -> (Vec<String>, usize) {
        summary(&self.at_dt, &self.servo)
    }
}
