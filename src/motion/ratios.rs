//! Limit ratios of a sequence of joint positions sampled every `dt`: the velocity, acceleration
//! and jerk of each joint by finite differences, divided by that joint's limit, with where the
//! largest of each was. A [`RatioMeter`] takes the positions one at a time (allocation-free, for
//! streams of servo-rate samples); [`limit_ratios`] measures a slice.
//!
//! Differences are backward and say where they end: the velocity at sample i is
//! `(q[i] - q[i-1]) / dt`, the acceleration `(q[i] - 2 q[i-1] + q[i-2]) / dt^2` and the jerk
//! `(q[i] - 3 q[i-1] + 3 q[i-2] - q[i-3]) / dt^3`, each reported at sample i (the later end, as
//! the speed check has always done). Only differences inside the sequence are taken: what the arm
//! did before the first sample or does after the last is not assumed.

use crate::kinematics::{Joints, RobotModel, JOINTS};

/// The velocity, acceleration and jerk limits of each joint (rad/s, rad/s^2, rad/s^3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Largest speed per joint, rad/s.
    pub speed: Joints,
    /// Largest acceleration per joint, rad/s^2.
    pub accel: Joints,
    /// Largest jerk per joint, rad/s^3.
    pub jerk: Joints,
}

impl JointLimits {
    /// The model's limits.
    pub fn of(model: &RobotModel) -> JointLimits {
        JointLimits {
            speed: model.max_speeds(),
            accel: model.max_accels(),
            jerk: model.max_jerks(),
        }
    }
}

/// The largest ratio of one derivative over all joints and samples, and where it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Measured / limit (0 when nothing was measured).
    pub ratio: f64,
    /// The joint, 0-based.
    pub joint: usize,
    /// The sample the difference ends at, 0-based.
    pub sample: usize,
}

impl Peak {
    const NONE: Peak = Peak {
        ratio: 0.0,
        joint: 0,
        sample: 0,
    };

    fn note(&mut self, ratio: f64, joint: usize, sample: usize) {
        // A NaN ratio becomes the peak (and stays it), so it is never hidden.
        if ratio > self.ratio || (ratio.is_nan() && !self.ratio.is_nan()) {
            *self = Peak {
                ratio,
                joint,
                sample,
            };
        }
    }
}

/// What a sequence of joint positions asks of each joint, against its limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitRatios {
    /// Time between samples, seconds.
    pub dt: f64,
    /// Samples measured.
    pub samples: usize,
    /// Largest |velocity| per joint, rad/s.
    pub max_speed: Joints,
    /// Largest |acceleration| per joint, rad/s^2.
    pub max_accel: Joints,
    /// Largest |jerk| per joint, rad/s^3.
    pub max_jerk: Joints,
    /// Largest velocity / limit, and where.
    pub speed: Peak,
    /// Largest acceleration / limit, and where.
    pub accel: Peak,
    /// Largest jerk / limit, and where.
    pub jerk: Peak,
}

impl LimitRatios {
    /// Whether every ratio is at most 1 (and none is NaN).
    pub fn within_limits(&self) -> bool {
        self.speed.ratio <= 1.0 && self.accel.ratio <= 1.0 && self.jerk.ratio <= 1.0
    }

    /// The largest of the three ratios.
    pub fn worst(&self) -> f64 {
        self.speed.ratio.max(self.accel.ratio).max(self.jerk.ratio)
    }
}

/// One sample's ratios: per derivative, the largest ratio over the joints and that joint
/// (0-based); `(0.0, 0)` where the sample ends no such difference yet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleRatios {
    /// Velocity (ratio, joint).
    pub speed: (f64, usize),
    /// Acceleration (ratio, joint).
    pub accel: (f64, usize),
    /// Jerk (ratio, joint).
    pub jerk: (f64, usize),
}

/// Measures [`LimitRatios`] one sample at a time, keeping only the last three: no allocation.
#[derive(Clone, Copy, Debug)]
pub struct RatioMeter {
    limits: JointLimits,
    inv_dt: [f64; 3],
    history: [Joints; 3],
    /// How many of `history` are samples (or the rest a motion starts from).
    known: usize,
    result: LimitRatios,
}

impl RatioMeter {
    /// A meter for samples `dt` seconds apart (dt > 0).
    pub fn new(limits: JointLimits, dt: f64) -> RatioMeter {
        RatioMeter {
            limits,
            inv_dt: [1.0 / dt, 1.0 / (dt * dt), 1.0 / (dt * dt * dt)],
            history: [Joints::zeros(); 3],
            known: 0,
            result: LimitRatios {
                dt,
                samples: 0,
                max_speed: Joints::zeros(),
                max_accel: Joints::zeros(),
                max_jerk: Joints::zeros(),
                speed: Peak::NONE,
                accel: Peak::NONE,
                jerk: Peak::NONE,
            },
        }
    }

    /// A meter of a motion that starts at rest at `q`: its first sample's velocity,
    /// acceleration and jerk are differences from standing still there (what a robot measures
    /// of a command stream that starts from the arm at rest).
    pub fn from_rest(limits: JointLimits, dt: f64, q: &Joints) -> RatioMeter {
        RatioMeter {
            history: [*q; 3],
            known: 3,
            ..RatioMeter::new(limits, dt)
        }
    }

    /// Takes the next sample; returns its own ratios.
    pub fn push(&mut self, q: &Joints) -> SampleRatios {
        let i = self.result.samples;
        let known = self.known;
        let [h1, h2, h3] = self.history;
        let r = &mut self.result;
        let l = &self.limits;
        let mut out = SampleRatios {
            speed: (0.0, 0),
            accel: (0.0, 0),
            jerk: (0.0, 0),
        };
        // As `Peak::note`: a NaN ratio wins, so that it is reported.
        let keep = |slot: &mut (f64, usize), ratio: f64, joint: usize| {
            if ratio > slot.0 || ratio.is_nan() && !slot.0.is_nan() {
                *slot = (ratio, joint);
            }
        };
        for j in 0..JOINTS {
            if known >= 1 {
                let v = ((q[j] - h1[j]) * self.inv_dt[0]).abs();
                r.max_speed[j] = r.max_speed[j].max(v);
                r.speed.note(v / l.speed[j], j, i);
                keep(&mut out.speed, v / l.speed[j], j);
            }
            if known >= 2 {
                let a = ((q[j] - 2.0 * h1[j] + h2[j]) * self.inv_dt[1]).abs();
                r.max_accel[j] = r.max_accel[j].max(a);
                r.accel.note(a / l.accel[j], j, i);
                keep(&mut out.accel, a / l.accel[j], j);
            }
            if known >= 3 {
                let k = ((q[j] - 3.0 * h1[j] + 3.0 * h2[j] - h3[j]) * self.inv_dt[2]).abs();
                r.max_jerk[j] = r.max_jerk[j].max(k);
                r.jerk.note(k / l.jerk[j], j, i);
                keep(&mut out.jerk, k / l.jerk[j], j);
            }
        }
        self.history = [*q, h1, h2];
        self.known = (known + 1).min(3);
        r.samples += 1;
        out
    }

    /// The last sample taken (or the rest a motion starts from).
    pub fn last(&self) -> Joints {
        self.history[0]
    }

    /// Whether the last three positions are equal: velocity and acceleration zero.
    pub fn at_rest(&self) -> bool {
        self.known >= 3 && self.history[0] == self.history[1] && self.history[1] == self.history[2]
    }

    /// The ratios of the samples taken so far.
    pub fn ratios(&self) -> LimitRatios {
        self.result
    }
}

/// The limit ratios of `rows` sampled every `dt` seconds.
pub fn limit_ratios(rows: &[Joints], dt: f64, limits: &JointLimits) -> LimitRatios {
    let mut meter = RatioMeter::new(*limits, dt);
    for q in rows {
        meter.push(q);
    }
    meter.ratios()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> JointLimits {
        JointLimits {
            speed: Joints::repeat(2.0),
            accel: Joints::repeat(4.0),
            jerk: Joints::repeat(8.0),
        }
    }

    /// A cubic q(t) = c t^3 has velocity 3 c t^2, acceleration 6 c t and jerk 6 c: third
    /// differences are exact for it, second and first differences lag by dt and dt / 2.
    #[test]
    fn differences_of_a_cubic_are_what_calculus_says() {
        let (dt, c) = (0.01, 0.25);
        let rows: Vec<Joints> = (0..101)
            .map(|i| {
                let t = i as f64 * dt;
                let mut q = Joints::zeros();
                q[2] = c * t * t * t;
                q[4] = -2.0 * c * t * t * t;
                q
            })
            .collect();
        let r = limit_ratios(&rows, dt, &limits());
        assert_eq!(r.samples, 101);
        // Jerk: exactly 6c (joint 3), 12c (joint 5), at every sample from 3 on.
        assert!((r.max_jerk[2] - 6.0 * c).abs() < 1e-6, "{}", r.max_jerk[2]);
        assert!((r.max_jerk[4] - 12.0 * c).abs() < 1e-6);
        assert_eq!(r.max_jerk[0], 0.0);
        // Acceleration at the last sample: 6 c (t - dt), t = 1.
        assert!((r.max_accel[4] - 12.0 * c * (1.0 - dt)).abs() < 1e-6);
        // Velocity of the last step: c (t^3 - (t - dt)^3) / dt.
        let v = 2.0 * c * (1.0 - (1.0f64 - dt).powi(3)) / dt;
        assert!((r.max_speed[4] - v).abs() < 1e-9);
        assert_eq!((r.speed.joint, r.speed.sample), (4, 100));
        assert_eq!((r.accel.joint, r.accel.sample), (4, 100));
        assert!((r.jerk.ratio - 12.0 * c / 8.0).abs() < 1e-6);
        assert_eq!(r.jerk.joint, 4);
        assert!(r.within_limits());
    }

    #[test]
    fn a_step_is_a_velocity_an_acceleration_and_a_jerk_at_its_row() {
        let dt = 0.1;
        let mut rows = vec![Joints::zeros(); 6];
        for q in &mut rows[3..] {
            q[1] = 0.01;
        }
        let r = limit_ratios(&rows, dt, &limits());
        assert_eq!((r.speed.joint, r.speed.sample), (1, 3));
        assert!((r.max_speed[1] - 0.1).abs() < 1e-12);
        assert!((r.max_accel[1] - 1.0).abs() < 1e-12);
        assert!((r.max_jerk[1] - 20.0).abs() < 1e-9, "{}", r.max_jerk[1]);
        assert!((r.jerk.ratio - 2.5).abs() < 1e-9);
        assert!(!r.within_limits());
        assert!((r.worst() - 2.5).abs() < 1e-9);
    }

    #[test]
    fn short_sequences_measure_what_they_can() {
        let r = limit_ratios(&[Joints::repeat(1.0)], 0.04, &limits());
        assert_eq!((r.samples, r.worst()), (1, 0.0));
        let r = limit_ratios(&[Joints::zeros(), Joints::repeat(0.04)], 0.04, &limits());
        assert!((r.speed.ratio - 0.5).abs() < 1e-12);
        assert_eq!((r.accel.ratio, r.jerk.ratio), (0.0, 0.0));
        assert!(limit_ratios(&[], 0.04, &limits()).within_limits());
    }

    #[test]
    fn a_nan_is_never_within_the_limits() {
        let mut rows = vec![Joints::zeros(); 5];
        rows[2][3] = f64::NAN;
        let r = limit_ratios(&rows, 0.04, &limits());
        assert!(r.speed.ratio.is_nan());
        assert!(!r.within_limits());
    }
}
