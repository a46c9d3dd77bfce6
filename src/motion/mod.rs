//! What makes motion executable by a real controller: the limit ratios of a sequence of joint
//! positions (velocity, acceleration, jerk against each joint's limits), the C2 servo-rate
//! interpolator that turns the setpoint stream into positions at a robot's cycle, and the
//! jerk-limited time scale that the controlled stop and the feed override run the plan with.
//!
//! It also owns the motion check of a whole trajectory as the reports show it
//! ([`motion_check`]), and the same check of a stream measured as it comes
//! ([`StreamingCheck`]). Its submodules are private; everything is re-exported here.
//!
//! Pure: it imports nothing of the project but the kinematics' joint types and model, does no
//! I/O or logging, and allocates nothing per step (the interpolator's window and the meters are
//! fixed-size arrays).

pub(crate) mod check;
pub(crate) mod interpolate;
pub(crate) mod peaks;
pub(crate) mod ratios;
pub(crate) mod streaming;
pub(crate) mod time_scale;

pub use check::{motion_check, MotionCheck, RatioPeak, RatioSet};
pub use interpolate::{
    for_each_servo_sample, Sample, ServoInterpolator, WindowError, LEAD, WINDOW,
};
pub use peaks::{interpolant_peaks, segment_peaks, Peaks};
pub use ratios::{limit_ratios, JointLimits, LimitRatios, Peak, RatioMeter, SampleRatios};
pub use streaming::StreamingCheck;
pub use time_scale::{BoundsError, PlanMaxima, ScaleBounds, ScaleStep, TimeScale};

use crate::kinematics::Joints;

/// The robot cycles the checks interpolate the setpoints at, in seconds (8 and 4 ms).
pub const SERVO_CYCLES_S: [f64; 2] = [0.008, 0.004];

/// The limit ratios of `rows` (setpoints `period` apart) after C2 interpolation at `cycle`
/// seconds, measured on the interpolated positions by finite differences at the cycle, from the
/// first row to the last. A peak's `sample` counts cycles from the first row: the setpoint row
/// it falls in is `floor(sample * cycle / period)` ([`servo_row`]).
pub fn servo_ratios(rows: &[Joints], period: f64, cycle: f64, limits: &JointLimits) -> LimitRatios {
    let mut meter = RatioMeter::new(*limits, cycle);
    for_each_servo_sample(rows, period, cycle, |_, s| {
        meter.push(&s.position);
    });
    meter.ratios()
}

/// The setpoint row a servo sample falls in.
pub fn servo_row(sample: usize, period: f64, cycle: f64) -> usize {
    ((sample as f64 * cycle / period) + 1e-9).floor() as usize
}

/// The largest |velocity|, |acceleration| and |jerk| per joint over several measurements of
/// the same plan (e.g. at its own dt and after interpolation), for [`ScaleBounds::for_plan`].
pub fn plan_maxima(measured: &[LimitRatios]) -> PlanMaxima {
    let mut m = PlanMaxima {
        speed: Joints::zeros(),
        accel: Joints::zeros(),
        jerk: Joints::zeros(),
    };
    for r in measured {
        m.speed = m.speed.sup(&r.max_speed);
        m.accel = m.accel.sup(&r.max_accel);
        m.jerk = m.jerk.sup(&r.max_jerk);
    }
    m
}
