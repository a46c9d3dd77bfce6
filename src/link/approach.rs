//! A jerk-limited joint move from rest to rest, all joints together, and the approach that
//! brings the arm from where the robot says it is to the job's first position: one such move,
//! or a few one after another through via positions ([`Approach`]).
//!
//! Each joint follows `from + (to - from) s(t)`, all joints on one normalised profile `s` (a
//! straight line in joint space, every joint arriving together): a ramp up to a cruise speed
//! `w`, the cruise, and the mirrored ramp down, each ramp `Tr` long with the speed
//! `w g(t / Tr)`, `g(x) = 10 x^3 - 15 x^4 + 6 x^5` (the quintic smoothstep: its first two
//! derivatives vanish at both ends, so acceleration and jerk start and end at zero and the jerk
//! is continuous). With `w = 1 / (T - Tr)` the move covers the distance in `T`; a joint going D
//! peaks at `D w` in speed, `1.875 D w / Tr` in acceleration and `5.7735 D w / Tr^2` in jerk.
//! The duration is the smallest `T >= 2 Tr` those leave within every joint's limits, over `Tr`
//! (convex in `Tr`: a ternary search), then rounded up to whole cycles (a longer `T` only lowers
//! the peaks). With no cruise (`T = 2 Tr`) it is a speed bump about as quick as the septic
//! `35 x^4 - 84 x^5 + 70 x^6 - 20 x^7` the link used before (46.2 against 52.5 D/T^3 in jerk);
//! a long move cruises at the speed limit, where the septic peaked at 2.19 times its mean
//! speed. `bench/README.md` compares both with Ruckig's time-optimal synchronized motion.
//!
//! Sampled at the cycle, the finite differences the robot checks stay within those maxima (a
//! backward difference is a weighted mean of the derivative over its stencil). Allocation-free.

use super::limits::AxisLimits;
use crate::kinematics::JOINTS;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Largest |g'| of the quintic smoothstep on [0, 1] (at x = 1/2).
const RAMP_ACCELERATION: f64 = 1.875;
/// Largest |g''| (at x = (3 -+ sqrt 3) / 6).
const RAMP_JERK: f64 = 5.773_502_691_9;
/// Steps of the ternary search for the ramp time.
const SEARCH_STEPS: usize = 100;

/// A rest-to-rest joint move sampled at a robot cycle, in the controller's joint degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMove {
    from: [f64; JOINTS],
    to: [f64; JOINTS],
    cycles: u64,
    /// Each ramp's length, in cycles (at most half of `cycles`).
    ramp: f64,
}

/// The shortest duration (s) of the profile with ramps `ramp` s long that keeps every joint of
/// `distance` within `limits`.
fn duration_with_ramp(distance: &[f64; JOINTS], limits: &AxisLimits, ramp: f64) -> f64 {
    let mut cruise_and_ramp: f64 = 0.0;
    for (i, &d) in distance.iter().enumerate() {
        if d == 0.0 {
            continue;
        }
        // T - Tr = D / (peak speed), the peak speed held within each limit.
        cruise_and_ramp = cruise_and_ramp
            .max(d / limits.velocity[i])
            .max(RAMP_ACCELERATION * d / (limits.acceleration[i] * ramp))
            .max(RAMP_JERK * d / (limits.jerk[i] * ramp * ramp));
    }
    (ramp + cruise_and_ramp).max(2.0 * ramp)
}

impl JointMove {
    /// The shortest move from `from` to `to` (degrees) within `limits` at cycle `dt` seconds.
    /// A move of zero length takes zero cycles.
    pub fn plan(from: [f64; JOINTS], to: [f64; JOINTS], limits: &AxisLimits, dt: f64) -> JointMove {
        let distance: [f64; JOINTS] = std::array::from_fn(|i| (to[i] - from[i]).abs());
        if distance.iter().all(|d| *d == 0.0) {
            return JointMove {
                from,
                to,
                cycles: 0,
                ramp: 0.0,
            };
        }
        // A bump (T = 2 Tr) within the limits bounds the optimum's ramp from above.
        let mut bump: f64 = 0.0;
        for (i, &d) in distance.iter().enumerate() {
            bump = bump
                .max(2.0 * d / limits.velocity[i])
                .max((4.0 * RAMP_ACCELERATION * d / limits.acceleration[i]).sqrt())
                .max((8.0 * RAMP_JERK * d / limits.jerk[i]).cbrt());
        }
        let (mut lo, mut hi) = (0.0, 0.5 * bump);
        for _ in 0..SEARCH_STEPS {
            let (a, b) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if duration_with_ramp(&distance, limits, a) <= duration_with_ramp(&distance, limits, b)
            {
                hi = b;
            } else {
                lo = a;
            }
        }
        let ramp = hi;
        let duration = duration_with_ramp(&distance, limits, ramp);
        // At least three cycles, so that the jerk of the first steps is sampled at all.
        let cycles = ((duration / dt * (1.0 - 1e-12)).ceil() as u64).max(3);
        JointMove {
            from,
            to,
            cycles,
            ramp: (ramp / dt).min(0.5 * cycles as f64),
        }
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
        let s = self.progress(n as f64);
        std::array::from_fn(|i| self.from[i] + (self.to[i] - self.from[i]) * s)
    }

    /// The normalised profile at `t` cycles: 0 at the start, 1 at the end.
    fn progress(&self, t: f64) -> f64 {
        let (total, ramp) = (self.cycles as f64, self.ramp);
        let speed = 1.0 / (total - ramp);
        // The distance a ramp covers in its first x (of 1): Tr w G(x), G the integral of g.
        let ramped = |x: f64| ramp * speed * x * x * x * x * (2.5 + x * (-3.0 + x));
        if t <= ramp {
            ramped(t / ramp)
        } else if t < total - ramp {
            0.5 * ramp * speed + (t - ramp) * speed
        } else {
            1.0 - ramped((total - t) / ramp)
        }
    }

    /// Where the move starts (degrees).
    pub fn from(&self) -> [f64; JOINTS] {
        self.from
    }

    /// Where the move ends (degrees).
    pub fn to(&self) -> [f64; JOINTS] {
        self.to
    }

    /// The largest distance of a joint, in degrees, and the joint (0-based).
    pub fn largest_distance(&self) -> (f64, usize) {
        (0..JOINTS)
            .map(|i| ((self.to[i] - self.from[i]).abs(), i))
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
    }
}

/// The most joint moves an approach strings together (the start, up to two via positions, the
/// goal).
pub const MAX_APPROACH_MOVES: usize = 3;

/// The approach: rest-to-rest joint moves one after another, from where the robot is through
/// via positions to the job's first position. Each move starts and ends at rest (speed,
/// acceleration and jerk zero), so where two meet the motion's derivatives up to the jerk are
/// continuous and zero, and the whole stays within the limits each move keeps. Copy and
/// allocation-free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    moves: [JointMove; MAX_APPROACH_MOVES],
    count: usize,
}

impl Approach {
    /// One move from `from` to `to` (degrees) within `limits` at cycle `dt` seconds.
    pub fn direct(
        from: [f64; JOINTS],
        to: [f64; JOINTS],
        limits: &AxisLimits,
        dt: f64,
    ) -> Approach {
        Approach::through(from, &[], to, limits, dt)
    }

    /// Moves from `from` through each of `vias` in turn to `to` (degrees), each the shortest
    /// within `limits` at cycle `dt`. Vias past `MAX_APPROACH_MOVES - 1` are not used.
    pub fn through(
        from: [f64; JOINTS],
        vias: &[[f64; JOINTS]],
        to: [f64; JOINTS],
        limits: &AxisLimits,
        dt: f64,
    ) -> Approach {
        let vias = &vias[..vias.len().min(MAX_APPROACH_MOVES - 1)];
        let none = JointMove {
            from: to,
            to,
            cycles: 0,
            ramp: 0.0,
        };
        let mut moves = [none; MAX_APPROACH_MOVES];
        let mut at = from;
        for (slot, &next) in moves.iter_mut().zip(vias.iter().chain([&to])) {
            *slot = JointMove::plan(at, next, limits, dt);
            at = next;
        }
        Approach {
            moves,
            count: vias.len() + 1,
        }
    }

    /// Its moves, in order.
    pub fn moves(&self) -> &[JointMove] {
        &self.moves[..self.count]
    }

    /// Cycles the whole approach takes (the position after the last one is the goal).
    pub fn cycles(&self) -> u64 {
        self.moves().iter().map(JointMove::cycles).sum()
    }

    /// The position `n` cycles after the start (0 = the start; `cycles()` and after = the
    /// goal).
    pub fn at(&self, n: u64) -> [f64; JOINTS] {
        let mut n = n;
        for m in self.moves() {
            if n < m.cycles() {
                return m.at(n);
            }
            n -= m.cycles();
        }
        self.moves[self.count - 1].to
    }

    /// Where it starts (degrees).
    pub fn start(&self) -> [f64; JOINTS] {
        self.moves[0].from
    }

    /// Where it ends: the job's first position (degrees).
    pub fn goal(&self) -> [f64; JOINTS] {
        self.moves[self.count - 1].to
    }
}

/// What an approach router is asked before anything moves: where the robot's status says the
/// arm is and the job's first position (controller degrees), the approach's limits and the
/// robot's cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachRequest {
    /// Where the arm is.
    pub from_deg: [f64; JOINTS],
    /// The job's first position.
    pub to_deg: [f64; JOINTS],
    /// The approach's speed, acceleration and jerk limits.
    pub limits: AxisLimits,
    /// The robot's cycle.
    pub cycle: Duration,
}

/// A router's answer: the approach to run and what it says of it (for the link's report).
#[derive(Clone, Debug, PartialEq)]
pub struct RoutedApproach {
    /// The approach; it must start at `from_deg` and end at `to_deg`.
    pub approach: Approach,
    /// What the router found of it.
    pub summary: ApproachSummary,
}

/// What the router said of the approach it chose (the robot link's report, `link.approach`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ApproachSummary {
    /// The route, in words (e.g. through a via position above the block, or direct).
    pub route: String,
    /// The via positions, controller degrees.
    pub via_deg: Vec<[f64; JOINTS]>,
    /// States of the approach checked (every robot cycle of it).
    pub checked_states: u64,
    /// The clearance margin it was checked against, millimetres.
    pub margin_mm: f64,
    /// The smallest clearance of any checked pair of bodies over the approach, millimetres.
    pub min_clearance_mm: Option<f64>,
    /// The pair of bodies at that clearance, e.g. `burr / block`.
    pub closest_pair: Option<String>,
    /// When along the approach, seconds from its start.
    pub closest_at_s: Option<f64>,
}

/// Decides the approach before anything moves (e.g. checks it for collisions and routes it
/// through a via position), or refuses it saying why. Called once, by the link's tick thread's
/// caller before the first command; it may allocate.
pub type ApproachRouter = Box<dyn FnMut(&ApproachRequest) -> Result<RoutedApproach, String> + Send>;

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
    fn an_approach_through_vias_stays_within_the_limits_and_passes_each_via_at_rest() {
        let lim = limits().scaled(0.1);
        let dt = 0.004;
        let from = [0.0; JOINTS];
        let via = [80.0, 10.0, -20.0, 5.0, -60.0, 30.0];
        let to = [85.0, 12.0, -25.0, 0.0, -55.0, 40.0];
        let a = Approach::through(from, &[via], to, &lim, dt);
        assert_eq!(a.moves().len(), 2);
        let first = a.moves()[0].cycles();
        assert_eq!(a.cycles(), first + a.moves()[1].cycles());
        assert_eq!(a.at(0), from);
        assert_eq!(a.at(first), via);
        assert_eq!(a.at(a.cycles()), to);
        assert_eq!((a.start(), a.goal()), (from, to));
        let mut check = MotionCheck::new(lim, dt, from);
        for n in 1..=a.cycles() + 4 {
            check.push(a.at(n));
        }
        let r = check.max();
        assert!(
            r.velocity <= 1.0 && r.acceleration <= 1.0 && r.jerk <= 1.0,
            "{r:?}"
        );
        // Direct: the one move of JointMove::plan.
        let d = Approach::direct(from, to, &lim, dt);
        assert_eq!(d.moves(), &[JointMove::plan(from, to, &lim, dt)]);
    }

    #[test]
    fn a_move_of_nothing_takes_no_cycle() {
        let p = [1.0; JOINTS];
        let m = JointMove::plan(p, p, &limits(), 0.008);
        assert_eq!(m.cycles(), 0);
        assert_eq!(m.at(0), p);
    }
}
