//! A jerk-limited joint move from rest to rest, all joints together: the approach that brings
//! the arm from where the robot says it is to the job's first position.
//!
//! Each joint follows `from + (to - from) s(t / T)` with the septic
//! `s(x) = 35 x^4 - 84 x^5 + 70 x^6 - 20 x^7`, whose velocity, acceleration and jerk start and
//! end at zero. Its largest speed, acceleration and jerk are 2.1875 D/T, 7.5132 D/T^2 and
//! 52.5 D/T^3 for a distance D, so the duration T is the smallest whole number of cycles that
//! keeps every joint within the given limits. Sampled at the cycle, the finite differences the
//! robot checks stay within those maxima (a backward difference is a weighted mean of the
//! derivative over its stencil). Allocation-free.

use super::limits::AxisLimits;
use crate::kinematics::JOINTS;

/// Largest |s'| of the septic on [0, 1].
const MAX_VELOCITY: f64 = 2.1875;
/// Largest |s''|.
const MAX_ACCELERATION: f64 = 7.513_188_403_8;
/// Largest |s'''|.
const MAX_JERK: f64 = 52.5;

/// A rest-to-rest joint move sampled at a robot cycle, in the controller's joint degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMove {
    from: [f64; JOINTS],
    to: [f64; JOINTS],
    cycles: u64,
}

impl JointMove {
    /// The shortest move from `from` to `to` (degrees) within `limits` at cycle `dt` seconds.
    /// A move of zero length takes zero cycles.
    pub fn plan(from: [f64; JOINTS], to: [f64; JOINTS], limits: &AxisLimits, dt: f64) -> JointMove {
        let mut duration: f64 = 0.0;
        for i in 0..JOINTS {
            let d = (to[i] - from[i]).abs();
            if d == 0.0 {
                continue;
            }
            duration = duration
                .max(MAX_VELOCITY * d / limits.velocity[i])
                .max((MAX_ACCELERATION * d / limits.acceleration[i]).sqrt())
                .max((MAX_JERK * d / limits.jerk[i]).cbrt());
        }
        let cycles = if duration > 0.0 {
            // At least three cycles, so that the jerk of the first steps is sampled at all.
            ((duration / dt).ceil() as u64).max(3)
        } else {
            0
        };
        JointMove { from, to, cycles }
    }

    /// Cycles the move takes (the position after the last one is `to`).
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// The position `n` cycles after the start (0 = `from`; `cycles()` and after = `to`).
    pub fn at(&self, n: u64) -> [f64; JOINTS] {
        if n >= self.cycles {
            return self.to;
        }
        let x = n as f64 / self.cycles as f64;
        let s = x * x * x * x * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)));
        std::array::from_fn(|i| self.from[i] + (self.to[i] - self.from[i]) * s)
    }

    /// The largest distance of a joint, in degrees, and the joint (0-based).
    pub fn largest_distance(&self) -> (f64, usize) {
        (0..JOINTS)
            .map(|i| ((self.to[i] - self.from[i]).abs(), i))
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::limits::MotionCheck;

    fn limits() -> AxisLimits {
        AxisLimits {
            velocity: [165.0, 165.0, 175.0, 350.0, 340.0, 520.0],
            acceleration: [330.0, 330.0, 350.0, 700.0, 680.0, 1040.0],
            jerk: [1650.0, 1650.0, 1750.0, 3500.0, 3400.0, 5200.0],
        }
    }

    #[test]
    fn the_move_stays_within_the_limits_and_uses_them() {
        for (scale, dt) in [(0.1, 0.008), (1.0, 0.004), (0.5, 0.002)] {
            let lim = limits().scaled(scale);
            let from = [10.0, -20.0, 30.0, 0.0, 40.0, 0.0];
            let to = [40.0, -25.0, 31.0, -60.0, 40.0, 200.0];
            let m = JointMove::plan(from, to, &lim, dt);
            let mut check = MotionCheck::new(lim, dt, from);
            for n in 1..=m.cycles() + 4 {
                check.push(m.at(n));
            }
            let r = check.max();
            assert!(
                r.velocity <= 1.0 && r.acceleration <= 1.0 && r.jerk <= 1.0,
                "{r:?}"
            );
            // The binding limit is nearly reached (the duration is rounded up to whole cycles).
            let top = r.velocity.max(r.acceleration).max(r.jerk);
            assert!(top > 0.9, "{scale} {dt}: {r:?} over {} cycles", m.cycles());
            assert_eq!(m.at(0), from);
            assert_eq!(m.at(m.cycles()), to);
            assert_eq!(m.largest_distance(), (200.0, 5));
        }
    }

    #[test]
    fn a_move_of_nothing_takes_no_cycle() {
        let p = [1.0; JOINTS];
        let m = JointMove::plan(p, p, &limits(), 0.008);
        assert_eq!(m.cycles(), 0);
        assert_eq!(m.at(0), p);
    }
}
