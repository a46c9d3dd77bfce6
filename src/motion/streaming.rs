//! The motion check of a stream of positions, measured as they come: what
//! [`super::motion_check`] measures on a whole file (finite differences at the stream's dt, and
//! after C2 interpolation at each servo cycle of [`super::SERVO_CYCLES_S`]), without keeping the
//! positions. The controller's reporter measures the commanded motion with it.

use super::check::{MotionCheck, RatioSet};
use super::{servo_row, JointLimits, RatioMeter, ServoInterpolator, SERVO_CYCLES_S};
use crate::kinematics::{Joints, RobotModel};

/// The motion check of a stream of positions `dt` apart, measured as they come: finite
/// differences at `dt`, and after C2 interpolation at each servo cycle, exactly as
/// [`crate::motion::motion_check`] measures a whole file, without keeping the rows.
#[derive(Clone, Debug)]
pub struct StreamingCheck {
    limits: JointLimits,
    dt: f64,
    rows: usize,
    at_dt: RatioMeter,
    servo: Vec<ServoMeter>,
}

#[derive(Clone, Debug)]
struct ServoMeter {
    cycle: f64,
    interpolator: Option<ServoInterpolator>,
    meter: RatioMeter,
    next: u64,
}

impl ServoMeter {
    /// Samples every cycle up to `until` s (the latest the window can give).
    fn sample_to(&mut self, until: f64) {
        let Some(interpolator) = &self.interpolator else {
            return;
        };
        loop {
            let t = self.next as f64 * self.cycle;
            if t > until + 1e-12 {
                return;
            }
            let Ok(sample) = interpolator.sample(t.min(until)) else {
                return;
            };
            self.meter.push(&sample.position);
            self.next += 1;
        }
    }
}

impl StreamingCheck {
    /// A check of positions `dt` apart against `model`'s limits.
    pub fn new(model: &RobotModel, dt: f64) -> StreamingCheck {
        let limits = JointLimits::of(model);
        StreamingCheck {
            limits,
            dt,
            rows: 0,
            at_dt: RatioMeter::new(limits, dt),
            servo: SERVO_CYCLES_S
                .iter()
                .map(|&cycle| ServoMeter {
                    cycle,
                    interpolator: None,
                    meter: RatioMeter::new(limits, cycle),
                    next: 0,
                })
                .collect(),
        }
    }

    /// Takes the next position.
    pub fn push(&mut self, q: &Joints) {
        self.rows += 1;
        self.at_dt.push(q);
        for s in &mut self.servo {
            match &mut s.interpolator {
                None => s.interpolator = Some(ServoInterpolator::new(self.dt, *q)),
                Some(i) => i.push(*q),
            }
            let latest = s.interpolator.as_ref().map_or(0.0, |i| i.latest_time());
            s.sample_to(latest);
        }
    }

    /// The check of everything pushed (`None` with fewer than two positions): the last
    /// position held, sampled to it.
    pub fn finish(&self) -> Option<MotionCheck> {
        if self.rows < 2 {
            return None;
        }
        let end = (self.rows - 1) as f64 * self.dt;
        let last_row = self.rows - 1;
        let servo: Vec<RatioSet> = self
            .servo
            .iter()
            .map(|s| {
                let mut s = s.clone();
                if let Some(i) = &mut s.interpolator {
                    while i.latest_time() < end {
                        i.hold();
                    }
                }
                s.sample_to(end);
                let (cycle, dt) = (s.cycle, self.dt);
                RatioSet::new(&s.meter.ratios(), &self.limits, |k| {
                    servo_row(k, dt, cycle).min(last_row)
                })
            })
            .collect();
        let at_dt = RatioSet::new(&self.at_dt.ratios(), &self.limits, |k| k);
        let within_limits = at_dt.within_limits() && servo.iter().all(RatioSet::within_limits);
        Some(MotionCheck {
            at_dt,
            servo,
            within_limits,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The streaming check measures what `motion_check` measures on the whole record.
    #[test]
    fn the_streaming_check_is_the_motion_check_of_the_record() {
        let model = RobotModel::m16ib();
        let rows: Vec<Joints> = (0..300)
            .map(|k| {
                let t = k as f64 * 0.04;
                Joints::from_fn(|j, _| {
                    0.3 * (0.8 * t + j as f64).sin() + if k > 150 { 1e-3 } else { 0.0 }
                })
            })
            .collect();
        let mut streaming = StreamingCheck::new(&model, 0.04);
        for q in &rows {
            streaming.push(q);
        }
        assert_eq!(
            streaming.finish(),
            Some(super::super::motion_check(&model, &rows, 0.04))
        );
        assert_eq!(StreamingCheck::new(&model, 0.04).finish(), None);
    }
}
