//! The jerk-limited time scale: how fast the commanded motion runs through the plan. The plan
//! time `tau` advances at `dtau/dt = s`, with the speed scale `s` in [0, 1] (0 = stopped, 1 = the
//! plan's own speed, a feed override in between); `s` moves toward a target with `|ds/dt|` and
//! `|d2s/dt2|` bounded, on the time-optimal profile for those bounds (at most three pieces of
//! constant `d2s/dt2`), so it arrives at its target exactly and at rest.
//!
//! The commanded motion `q(tau(t))` then has
//!
//! ```text
//!   velocity      q' s
//!   acceleration  q'' s^2 + q' s'
//!   jerk          q''' s^3 + 3 q'' s s' + q' s''
//! ```
//!
//! (q', q'', q''' the plan's derivatives in plan time; s', s'' in real time), so with the plan's
//! largest |q'|, |q''|, |q'''| per joint (V, A, J) and the limits (Vmax, Amax, Jmax), a stop or an
//! override stays within the limits when `A + V |s'| <= Amax` and `J + 3 A |s'| + V |s''| <=
//! Jmax` for every joint: [`ScaleBounds::for_plan`] picks the pair of bounds that satisfy both and
//! stop soonest. [`TimeScale::braking_distance`] is the plan time the motion still covers before
//! it rests at `s = 0`: the reserve of setpoints a controller must hold ahead of the commanded
//! position to be able to stop on the path.
//!
//! Pure arithmetic: no allocation, no I/O.

use super::ratios::JointLimits;
use crate::kinematics::{Joints, JOINTS};

/// Bounds on the speed scale's rate and acceleration, in 1/s and 1/s^2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleBounds {
    /// Largest |ds/dt|, 1/s (from 1 to 0 in `1 / max_rate` s at least).
    pub max_rate: f64,
    /// Largest |d2s/dt2|, 1/s^2.
    pub max_accel: f64,
}

/// Why no bounds keep a scaled plan within the limits.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum BoundsError {
    /// The plan alone already uses all of a joint's acceleration or jerk.
    #[error("joint {joint}: the plan itself uses {used:.3} of its {what} limit (x margin), leaving nothing for a change of speed scale")]
    NoHeadroom {
        /// 1-based joint.
        joint: usize,
        /// `acceleration` or `jerk`.
        what: &'static str,
        /// Plan value / (limit x margin).
        used: f64,
    },
    /// The margin is not in (0, 1] or a figure is not finite.
    #[error("bounds need a margin in (0, 1] and finite plan figures")]
    BadInput,
}

/// The plan's largest |q'|, |q''|, |q'''| per joint (rad/s, rad/s^2, rad/s^3), in plan time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanMaxima {
    /// Largest |velocity| per joint.
    pub speed: Joints,
    /// Largest |acceleration| per joint.
    pub accel: Joints,
    /// Largest |jerk| per joint.
    pub jerk: Joints,
}

/// Candidate rates tried by [`ScaleBounds::for_plan`], as fractions of the largest possible.
const RATE_STEPS: usize = 64;

impl ScaleBounds {
    /// The tighter of two pairs, bound by bound: whatever satisfies both satisfies this one
    /// (the inequalities of the module doc are monotone in the rate and the acceleration).
    pub fn tighter(&self, other: &ScaleBounds) -> ScaleBounds {
        ScaleBounds {
            max_rate: self.max_rate.min(other.max_rate),
            max_accel: self.max_accel.min(other.max_accel),
        }
    }

    /// The bounds under which the commanded motion `q(tau(t))` of a plan with these maxima stays
    /// within `margin` x the limits: of the pairs (rate, accel) satisfying the inequalities of
    /// the module doc for every joint, the one with the shortest braking distance from full
    /// scale. A joint that does not move constrains nothing.
    pub fn for_plan(
        limits: &JointLimits,
        plan: &PlanMaxima,
        margin: f64,
    ) -> Result<ScaleBounds, BoundsError> {
        let finite = |v: &Joints| v.iter().all(|x| x.is_finite() && *x >= 0.0);
        let figures_finite = finite(&plan.speed) && finite(&plan.accel) && finite(&plan.jerk);
        if !((0.0..=1.0).contains(&margin) && margin > 0.0 && figures_finite) {
            return Err(BoundsError::BadInput);
        }
        // The largest rate the acceleration limits allow.
        let mut rate_max = f64::INFINITY;
        for j in 0..JOINTS {
            let (a_lim, j_lim) = (limits.accel[j] * margin, limits.jerk[j] * margin);
            for (used, lim, what) in [
                (plan.accel[j], a_lim, "acceleration"),
                (plan.jerk[j], j_lim, "jerk"),
            ] {
                if used >= lim {
                    return Err(BoundsError::NoHeadroom {
                        joint: j + 1,
                        what,
                        used: used / lim,
                    });
                }
            }
            if plan.speed[j] > 0.0 {
                rate_max = rate_max.min((a_lim - plan.accel[j]) / plan.speed[j]);
            }
            // The jerk inequality alone: 3 A |s'| < Jmax - J.
            if plan.accel[j] > 0.0 {
                rate_max = rate_max.min((j_lim - plan.jerk[j]) / (3.0 * plan.accel[j]));
            }
        }
        if !rate_max.is_finite() {
            // Nothing moves: any bounds do; take a one-second stop.
            return Ok(ScaleBounds {
                max_rate: 2.0,
                max_accel: 4.0,
            });
        }
        let accel_for = |rate: f64| {
            let mut accel = f64::INFINITY;
            for j in 0..JOINTS {
                if plan.speed[j] > 0.0 {
                    let left = limits.jerk[j] * margin - plan.jerk[j] - 3.0 * plan.accel[j] * rate;
                    accel = accel.min(left / plan.speed[j]);
                }
            }
            accel
        };
        let mut best: Option<(f64, ScaleBounds)> = None;
        for k in 1..RATE_STEPS {
            let rate = rate_max * k as f64 / RATE_STEPS as f64;
            let accel = accel_for(rate);
            // NaN (no joint moves) or no jerk headroom left at this rate.
            if accel.is_nan() || accel <= 0.0 {
                continue;
            }
            let bounds = ScaleBounds {
                max_rate: rate,
                max_accel: accel,
            };
            let distance = TimeScale::new(bounds, 1.0).braking_distance();
            if best.is_none_or(|(d, _)| distance < d) {
                best = Some((distance, bounds));
            }
        }
        Ok(best
            .map(|(_, b)| b)
            .expect("k = 1 leaves jerk headroom: rate_max keeps 3 A rate below Jmax - J"))
    }
}

/// One piece of the profile: `duration` seconds at constant `d2s/dt2 = accel`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Piece {
    duration: f64,
    accel: f64,
}

/// The state (s, s') after `t` seconds of constant `accel`, and the integral of s over them.
#[inline]
fn advance(s: f64, rate: f64, accel: f64, t: f64) -> (f64, f64, f64) {
    let s1 = s + rate * t + 0.5 * accel * t * t;
    let rate1 = rate + accel * t;
    let area = s * t + 0.5 * rate * t * t + accel * t * t * t / 6.0;
    (s1, rate1, area)
}

/// What one step of the time scale did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleStep {
    /// Plan time covered during the step (the integral of s), seconds.
    pub plan_advance: f64,
    /// The scale at the end of the step.
    pub scale: f64,
    /// ds/dt at the end of the step, 1/s.
    pub rate: f64,
}

/// The speed scale and its rate, moving toward a target within [`ScaleBounds`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeScale {
    bounds: ScaleBounds,
    scale: f64,
    rate: f64,
    target: f64,
}

/// Halvings of the bracket of [`TimeScale::stop_covering`]: k to 2^-48 of its bracket.
const STOP_BISECTIONS: usize = 48;

/// Below this distance and rate the scale is at its target (the profile's rounding residue).
const SETTLED: f64 = 1e-12;

impl TimeScale {
    /// A time scale at rest at `scale` (clamped to [0, 1]), with that as its target.
    pub fn new(bounds: ScaleBounds, scale: f64) -> TimeScale {
        let scale = scale.clamp(0.0, 1.0);
        TimeScale {
            bounds,
            scale,
            rate: 0.0,
            target: scale,
        }
    }

    /// The bounds it moves within.
    pub fn bounds(&self) -> ScaleBounds {
        self.bounds
    }

    /// Moves within `bounds` from now on (the state stays; the profile is made again from it).
    pub fn set_bounds(&mut self, bounds: ScaleBounds) {
        self.bounds = bounds;
    }

    /// The current scale.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The current ds/dt, 1/s.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The scale it is moving toward.
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Whether it rests at its target.
    pub fn settled(&self) -> bool {
        self.scale == self.target && self.rate == 0.0
    }

    /// Moves toward `target` from now on (clamped to [0, 1]; NaN means 0: stop).
    pub fn set_target(&mut self, target: f64) {
        self.target = if target.is_nan() {
            0.0
        } else {
            target.clamp(0.0, 1.0)
        };
    }

    /// The time-optimal profile from the current state to rest at `target`: up to three pieces.
    fn profile(&self, target: f64) -> [Piece; 3] {
        let none = Piece {
            duration: 0.0,
            accel: 0.0,
        };
        let (r, a) = (self.bounds.max_rate, self.bounds.max_accel);
        let e = target - self.scale;
        let v0 = self.rate;
        // Where the scale would come to rest braking now.
        let stop = v0 * v0.abs() / (2.0 * a);
        let dir = if e - stop > 0.0 {
            1.0
        } else if e - stop < 0.0 {
            -1.0
        } else {
            // Braking now lands exactly on the target.
            return [
                Piece {
                    duration: v0.abs() / a,
                    accel: -v0.signum() * a,
                },
                none,
                none,
            ];
        };
        // In the direction of travel: distance E > V0 |V0| / 2a, start rate V0.
        let (big_e, big_v0) = (dir * e, dir * v0);
        let (peak, cruise) = if big_v0 > r {
            (r, big_e - big_v0 * big_v0 / (2.0 * a))
        } else {
            let peak = (a * big_e + 0.5 * big_v0 * big_v0).sqrt();
            if peak <= r {
                (peak, 0.0)
            } else {
                (
                    r,
                    big_e - (r * r - big_v0 * big_v0) / (2.0 * a) - r * r / (2.0 * a),
                )
            }
        };
        [
            Piece {
                duration: (peak - big_v0).abs() / a,
                accel: dir * a * (peak - big_v0).signum(),
            },
            Piece {
                duration: cruise.max(0.0) / r,
                accel: 0.0,
            },
            Piece {
                duration: peak / a,
                accel: -dir * a,
            },
        ]
    }

    /// Advances `dt` seconds along the profile toward the target.
    pub fn step(&mut self, dt: f64) -> ScaleStep {
        let mut left = dt.max(0.0);
        let mut plan_advance = 0.0;
        if !self.settled() {
            for piece in self.profile(self.target) {
                let t = piece.duration.min(left);
                if t > 0.0 {
                    let (s, rate, area) = advance(self.scale, self.rate, piece.accel, t);
                    self.scale = s;
                    self.rate = rate;
                    plan_advance += area;
                    left -= t;
                }
            }
            if (self.scale - self.target).abs() < SETTLED && self.rate.abs() < SETTLED.sqrt() {
                self.scale = self.target;
                self.rate = 0.0;
            }
            // Rounding only: the profile never leaves [0, 1] on its own.
            self.scale = self.scale.clamp(0.0, 1.0);
        }
        // Time left over is spent at rest at the target.
        plan_advance += self.scale * left;
        ScaleStep {
            plan_advance,
            scale: self.scale,
            rate: self.rate,
        }
    }

    /// The plan time (seconds) the motion still covers if it is told to stop now: the integral
    /// of s along the time-optimal profile to rest at 0.
    pub fn braking_distance(&self) -> f64 {
        self.profile_integral(0.0).0
    }

    /// How long (seconds) a stop from now takes.
    pub fn braking_time(&self) -> f64 {
        self.profile_integral(0.0).1
    }

    /// A stop from the current state that covers exactly `distance` plan seconds: the bounds
    /// slowed to (rate x k, accel x k^2) for the k in (0, 1] that makes the braking distance
    /// `distance` (a gentler stop covers more plan), found by bisection. The scale as it is,
    /// told to stop, when even the full bounds cover more than `distance` (no k <= 1 lands
    /// there); the gentlest stop that keeps the scale in [0, 1] when a rate under way leaves
    /// none that covers as much (it then covers less).
    pub fn stop_covering(&self, distance: f64) -> TimeScale {
        let mut stop = *self;
        stop.set_target(0.0);
        if !(distance.is_finite() && distance > 0.0) || stop.braking_distance() >= distance {
            return stop;
        }
        let slowed = |k: f64| {
            let mut ts = stop;
            ts.bounds = ScaleBounds {
                max_rate: self.bounds.max_rate * k,
                max_accel: self.bounds.max_accel * k * k,
            };
            ts
        };
        // The slowest bounds whose profile keeps the scale in [0, 1]: a rate already under way
        // needs v^2 / (2 a k^2) of scale to turn (below the scale when braking, above it up to
        // 1 when climbing). At rest or cruising, any k does.
        let room = if self.rate < 0.0 {
            self.scale
        } else {
            1.0 - self.scale
        };
        let k_min = if self.rate == 0.0 {
            0.0
        } else {
            (self.rate.abs() / (2.0 * self.bounds.max_accel * room).sqrt()) * (1.0 + 1e-9)
        };
        if k_min >= 1.0 {
            return stop;
        }
        // The distance grows as k falls (about as 1/k from a cruise): bracket it, then halve.
        let (mut lo, mut hi) = (0.5f64.max(k_min), 1.0);
        while slowed(lo).braking_distance() < distance {
            if lo <= k_min || lo < 1e-9 {
                // The gentlest stop there is still covers less.
                return slowed(lo);
            }
            hi = lo;
            lo = (lo * 0.5).max(k_min);
        }
        for _ in 0..STOP_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if slowed(mid).braking_distance() < distance {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        // `lo` covers at least `distance` (by a rounding residue at most): the stop ends on it.
        slowed(lo)
    }

    fn profile_integral(&self, target: f64) -> (f64, f64) {
        if self.scale == target && self.rate == 0.0 {
            return (0.0, 0.0);
        }
        let (mut s, mut rate) = (self.scale, self.rate);
        let (mut area, mut time) = (0.0, 0.0);
        for piece in self.profile(target) {
            let (s1, rate1, a) = advance(s, rate, piece.accel, piece.duration);
            s = s1;
            rate = rate1;
            area += a;
            time += piece.duration;
        }
        (area, time)
    }
}

#[cfg(test)]
mod tests;
