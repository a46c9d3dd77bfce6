//! Per-axis motion limits in the controller's joint space (degrees), and a streaming check of a
//! sequence of positions one robot cycle apart: velocity, acceleration and jerk by finite
//! differences against those limits, measured by `motion`'s one limit meter. Both the emulator (what the robot enforces) and the link
//! client (whether a job fits before it starts) use it. Allocation-free.

use crate::kinematics::{JointConvention, Joints, RobotModel, JOINTS};
use crate::motion::{JointLimits, RatioMeter};
use fanuc_ucl::stmo::JointMovementLimits;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Velocity, acceleration and jerk limits per controller axis, in deg/s, deg/s^2, deg/s^3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits {
    /// deg/s per axis.
    pub velocity: [f64; JOINTS],
    /// deg/s^2 per axis.
    pub acceleration: [f64; JOINTS],
    /// deg/s^3 per axis.
    pub jerk: [f64; JOINTS],
}

impl AxisLimits {
    /// The model's per-joint limits taken as the controller's axis limits (joint i of the model
    /// is axis i of the controller; a sign or offset does not change a magnitude).
    pub fn of_model(model: &RobotModel) -> AxisLimits {
        AxisLimits {
            velocity: std::array::from_fn(|i| model.joints[i].max_speed.to_degrees()),
            acceleration: std::array::from_fn(|i| model.joints[i].max_accel.to_degrees()),
            jerk: std::array::from_fn(|i| model.joints[i].max_jerk.to_degrees()),
        }
    }

    /// The tighter of two sets of limits, axis by axis.
    pub fn tighter(&self, other: &AxisLimits) -> AxisLimits {
        let min = |a: &[f64; JOINTS], b: &[f64; JOINTS]| std::array::from_fn(|i| a[i].min(b[i]));
        AxisLimits {
            velocity: min(&self.velocity, &other.velocity),
            acceleration: min(&self.acceleration, &other.acceleration),
            jerk: min(&self.jerk, &other.jerk),
        }
    }

    /// These limits scaled by `factor` (e.g. an approach at 10 % of the limits).
    pub fn scaled(&self, factor: f64) -> AxisLimits {
        AxisLimits {
            velocity: self.velocity.map(|v| v * factor),
            acceleration: self.acceleration.map(|v| v * factor),
            jerk: self.jerk.map(|v| v * factor),
        }
    }
}

/// The largest measured / limit ratio of each derivative, with where it happened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MaxRatios {
    /// Largest |velocity| / limit over all axes and cycles.
    pub velocity: f64,
    /// Largest |acceleration| / limit.
    pub acceleration: f64,
    /// Largest |jerk| / limit.
    pub jerk: f64,
}

/// One cycle's ratios: per derivative, the largest over the axes and the axis (0-based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleRatios {
    /// (ratio, axis) of the velocity.
    pub velocity: (f64, usize),
    /// (ratio, axis) of the acceleration.
    pub acceleration: (f64, usize),
    /// (ratio, axis) of the jerk.
    pub jerk: (f64, usize),
    /// The largest step of the cycle as a multiple of velocity limit x cycle, and its axis.
    pub step: (f64, usize),
}

/// Finite differences of positions one cycle apart, starting at rest: after `new(.., p)`, each
/// `push(p)` gives that cycle's velocity, acceleration and jerk ratios against the limits. The
/// one limit meter of the project ([`RatioMeter`], `motion`'s) in the controller's degrees.
#[derive(Clone, Copy, Debug)]
pub struct MotionCheck {
    limits: AxisLimits,
    meter: RatioMeter,
}

impl MotionCheck {
    /// A check at cycle `dt` seconds, at rest at `position` (controller degrees).
    pub fn new(limits: AxisLimits, dt: f64, position: [f64; JOINTS]) -> MotionCheck {
        // The meter's ratios are unit-free: degrees against limits in degrees.
        let in_degrees = JointLimits {
            speed: Joints::from(limits.velocity),
            accel: Joints::from(limits.acceleration),
            jerk: Joints::from(limits.jerk),
        };
        MotionCheck {
            limits,
            meter: RatioMeter::from_rest(in_degrees, dt, &Joints::from(position)),
        }
    }

    /// The limits checked against.
    pub fn limits(&self) -> &AxisLimits {
        &self.limits
    }

    /// The next cycle's position; returns its ratios.
    pub fn push(&mut self, position: [f64; JOINTS]) -> CycleRatios {
        let r = self.meter.push(&Joints::from(position));
        CycleRatios {
            velocity: r.speed,
            acceleration: r.accel,
            jerk: r.jerk,
            step: r.speed,
        }
    }

    /// The largest ratios so far.
    pub fn max(&self) -> MaxRatios {
        let r = self.meter.ratios();
        MaxRatios {
            velocity: r.speed.ratio,
            acceleration: r.accel.ratio,
            jerk: r.jerk.ratio,
        }
    }

    /// The last position pushed.
    pub fn position(&self) -> [f64; JOINTS] {
        self.meter.last().into()
    }

    /// Whether the last three cycles were at rest (velocity and acceleration zero).
    pub fn at_rest(&self) -> bool {
        self.meter.at_rest()
    }
}

/// The worst of each derivative over a job at the robot's cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// Largest ratios against the tighter limits.
    pub max_ratio: MaxRatios,
    /// (axis 0-based, job cycle) of the largest velocity, acceleration, jerk ratio.
    pub worst_at: [(usize, u64); 3],
    /// Job cycles checked.
    pub cycles: u64,
}

/// A motion's fit against `limits`: its positions one robot cycle apart (the model's DH radians,
/// converted with `convention`), starting at rest, and the hold after its last position. Ok, or
/// the report and which derivative (0 velocity, 1 acceleration, 2 jerk) is over.
pub fn check_motion(
    convention: &JointConvention,
    limits: &AxisLimits,
    cycle: Duration,
    motion: impl IntoIterator<Item = Joints>,
) -> Result<FitReport, (FitReport, usize)> {
    let mut motion = motion.into_iter();
    let Some(first) = motion.next() else {
        return Ok(FitReport {
            max_ratio: MaxRatios::default(),
            worst_at: [(0, 0); 3],
            cycles: 0,
        });
    };
    let start = convention.to_controller_deg(&first);
    let mut check = MotionCheck::new(*limits, cycle.as_secs_f64(), start);
    let mut worst = [(0.0f64, 0usize, 0u64); 3];
    let mut k = 0u64;
    let mut last = start;
    let note = |k: u64, r: CycleRatios, worst: &mut [(f64, usize, u64); 3]| {
        for (w, (ratio, axis)) in worst.iter_mut().zip([r.velocity, r.acceleration, r.jerk]) {
            if ratio > w.0 || ratio.is_nan() {
                *w = (ratio, axis, k);
            }
        }
    };
    for q in motion {
        k += 1;
        last = convention.to_controller_deg(&q);
        let r = check.push(last);
        note(k, r, &mut worst);
    }
    // The robot holds the last position afterwards: the stop must be within the limits too.
    for extra in 1..=3 {
        let r = check.push(last);
        note(k + extra, r, &mut worst);
    }
    let report = FitReport {
        max_ratio: MaxRatios {
            velocity: worst[0].0,
            acceleration: worst[1].0,
            jerk: worst[2].0,
        },
        worst_at: [
            (worst[0].1, worst[0].2),
            (worst[1].1, worst[1].2),
            (worst[2].1, worst[2].2),
        ],
        cycles: k + 1,
    };
    match worst.iter().position(|w| w.0.is_nan() || w.0 > 1.0 + 1e-9) {
        None => Ok(report),
        Some(what) => Err((report, what)),
    }
}

impl AxisLimits {
    /// The robot's tables as axis limits: the smallest entry of each (every Cartesian speed, with
    /// and without payload), the strictest the robot applies anywhere.
    pub fn of_tables(tables: &JointMovementLimits) -> AxisLimits {
        let pick = |i: usize, f: &dyn Fn(&fanuc_ucl::stmo::JointMovementLimit) -> f64| {
            tables.joints[i].as_ref().map_or(f64::INFINITY, f)
        };
        let strictest = |t: &fanuc_ucl::stmo::AxisMotionConstraint| {
            t.no_payload
                .iter()
                .chain(t.max_payload.iter())
                .map(|v| *v as f64)
                .filter(|v| *v > 0.0)
                .fold(f64::INFINITY, f64::min)
        };
        AxisLimits {
            velocity: std::array::from_fn(|i| pick(i, &|j| strictest(&j.velocity))),
            acceleration: std::array::from_fn(|i| pick(i, &|j| strictest(&j.acceleration))),
            jerk: std::array::from_fn(|i| pick(i, &|j| strictest(&j.jerk))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> AxisLimits {
        AxisLimits {
            velocity: [100.0; JOINTS],
            acceleration: [1000.0; JOINTS],
            jerk: [10000.0; JOINTS],
        }
    }

    #[test]
    fn a_constant_jerk_start_is_measured_exactly() {
        // p = j t^3 / 6 on axis 2 sampled at dt: the third difference is j exactly.
        let dt = 0.008;
        let jerk = 5000.0;
        let mut c = MotionCheck::new(limits(), dt, [0.0; JOINTS]);
        let mut last = None;
        for k in 1..=5 {
            let t = k as f64 * dt;
            let mut p = [0.0; JOINTS];
            p[2] = jerk * t * t * t / 6.0;
            last = Some(c.push(p));
        }
        let r = last.unwrap();
        assert_eq!(r.jerk.1, 2);
        assert!((r.jerk.0 - 0.5).abs() < 1e-6, "{r:?}");
        assert!(c.max().jerk >= 0.5 - 1e-6);
        assert!(!c.at_rest());
    }

    #[test]
    fn a_jump_shows_as_a_large_step() {
        let mut c = MotionCheck::new(limits(), 0.01, [0.0; JOINTS]);
        let mut p = [0.0; JOINTS];
        p[4] = 3.0; // 300 deg/s for one cycle against 100
        let r = c.push(p);
        assert_eq!(r.step.1, 4);
        assert!((r.step.0 - 3.0).abs() < 1e-12);
        assert!(r.velocity.0 > 1.0 && r.acceleration.0 > 1.0 && r.jerk.0 > 1.0);
    }

    #[test]
    fn tighter_and_scaled_take_the_smaller_axis_by_axis() {
        let a = limits();
        let mut b = limits().scaled(2.0);
        b.jerk[3] = 1.0;
        let t = a.tighter(&b);
        assert_eq!(t.velocity, [100.0; JOINTS]);
        assert_eq!(t.jerk[3], 1.0);
        assert_eq!(t.jerk[0], 10000.0);
    }

    #[test]
    fn a_job_over_a_limit_names_the_derivative_joint_and_cycle() {
        let limits = AxisLimits::of_model(&RobotModel::m16ib());
        let dt = Duration::from_millis(8);
        // J5 at 400 deg/s for 20 cycles after a gentle start: over its 340 deg/s.
        let mut q = Joints::zeros();
        let mut rows = vec![q];
        for k in 1..200u32 {
            let v = 400f64.to_radians() * (k.min(100) as f64 / 100.0);
            q[4] += v * 0.008;
            rows.push(q);
        }
        let (report, what) =
            check_motion(&JointConvention::IDENTITY, &limits, dt, rows).unwrap_err();
        assert_eq!(what, 0);
        assert_eq!(report.worst_at[0].0, 4);
        assert!(report.max_ratio.velocity > 1.1, "{report:?}");
        // A slow ramp fits, its stop included.
        let rows: Vec<Joints> = (0..500)
            .map(|k| {
                let x = k as f64 / 499.0;
                Joints::from([
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.2 * (0.5 - 0.5 * (std::f64::consts::PI * x).cos()),
                    0.0,
                ])
            })
            .collect();
        let ok = check_motion(&JointConvention::IDENTITY, &limits, dt, rows).unwrap();
        assert!(ok.max_ratio.jerk < 1.0 && ok.cycles == 500, "{ok:?}");
    }
}
