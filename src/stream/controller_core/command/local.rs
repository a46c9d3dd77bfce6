//! The stop's bounds from the limits where the arm is: the interpolant's peaks of every segment
//! the reserve holds ahead of the commanded position, folded into the local maxima of the
//! joints' velocity, acceleration and jerk, and the time-scale bounds those leave
//! ([`ScaleBounds::for_plan`]). The stop rule keeps every stop within the reserve, so the
//! segments it holds are all a stop begun now can pass through: bounds valid over them are
//! valid for the stop, and a fast stretch elsewhere in the plan no longer lengthens it.
//!
//! The knots are the stage's own (two before the first setpoint, then each setpoint in order,
//! then the extrapolation past the job's end), in the stage's knot index; a segment's peaks are
//! made when its last knot arrives ([`segment_peaks`] over six knots). Nothing allocates once
//! made: the peaks sit in a queue whose capacity is reserved, and the knots in a ring of six.

use super::{CommandStage, LOCAL_BOUNDS_CAP};
use crate::kinematics::{Joints, JOINTS};
use crate::motion::{segment_peaks, JointLimits, Peaks, PlanMaxima, ScaleBounds, TimeScale, LEAD};
use std::collections::VecDeque;

/// Knots a segment's peaks need (k-2 ..= k+3).
const SPAN: usize = 6;

/// The peaks of the segments ahead of the commanded position, and the bounds they allow.
#[derive(Clone, Debug)]
pub(super) struct SegmentWindow {
    period_s: f64,
    limits: JointLimits,
    margin: f64,
    /// The last [`SPAN`] knots, knot `i` at `i mod SPAN`.
    knots: [Joints; SPAN],
    /// Knot index of the newest knot pushed (-1 before any).
    newest: i64,
    /// Peaks of segments `front ..`, oldest first.
    segments: VecDeque<Peaks>,
    /// Segment index of `segments[0]`.
    front: i64,
    capacity: usize,
    /// The bounds of the segments held, once made (`None` after a change).
    cached: Option<Option<ScaleBounds>>,
}

impl SegmentWindow {
    /// An empty window for segments `period_s` apart, holding up to `capacity` of them, whose
    /// bounds keep `margin` x `limits`.
    pub(super) fn new(
        period_s: f64,
        limits: JointLimits,
        margin: f64,
        capacity: usize,
    ) -> SegmentWindow {
        SegmentWindow {
            period_s,
            limits,
            margin,
            knots: [Joints::zeros(); SPAN],
            newest: -1,
            segments: VecDeque::with_capacity(capacity),
            front: 0,
            capacity,
            cached: None,
        }
    }

    /// Forgets every knot and segment (the next knot pushed is knot 0).
    pub(super) fn clear(&mut self) {
        self.newest = -1;
        self.segments.clear();
        self.front = 0;
        self.cached = None;
    }

    fn knot(&self, k: i64) -> Joints {
        self.knots[k.rem_euclid(SPAN as i64) as usize]
    }

    /// The next knot; the segment it completes gets its peaks.
    pub(super) fn push(&mut self, q: Joints) {
        self.newest += 1;
        self.knots[self.newest.rem_euclid(SPAN as i64) as usize] = q;
        if self.newest + 1 < SPAN as i64 {
            return;
        }
        let first = self.newest + 1 - SPAN as i64;
        let p: [Joints; SPAN] = std::array::from_fn(|i| self.knot(first + i as i64));
        if self.segments.is_empty() {
            // Segment k runs from knot k to k + 1 and needs knots k - 2 ..= k + 3.
            self.front = first + 2;
        }
        if self.segments.len() == self.capacity {
            // Never with the stage's capacity (it drops what the motion passed); kept so that
            // the queue never grows.
            self.segments.pop_front();
            self.front += 1;
        }
        self.segments.push_back(segment_peaks(&p, self.period_s));
        self.cached = None;
    }

    /// The next knot continued from the last four, as the interpolator does past the end.
    pub(super) fn extrapolate(&mut self) {
        let k = |i: i64| self.knot(self.newest - i);
        let next = k(0) * 4.0 - k(1) * 6.0 + k(2) * 4.0 - k(3);
        self.push(next);
    }

    /// Drops the segments before segment `k` (the motion has passed them).
    pub(super) fn drop_before(&mut self, k: i64) {
        while self.front < k && !self.segments.is_empty() {
            self.segments.pop_front();
            self.front += 1;
            self.cached = None;
        }
    }

    /// The bounds the segments held allow (`None` when none is held, or when the plan there
    /// already uses all of a joint's acceleration or jerk: the caller keeps its own then).
    pub(super) fn bounds(&mut self) -> Option<ScaleBounds> {
        if let Some(cached) = self.cached {
            return cached;
        }
        let bounds = self.maxima().and_then(|m| {
            let plan = PlanMaxima {
                speed: m.velocity,
                accel: m.acceleration,
                jerk: m.jerk,
            };
            ScaleBounds::for_plan(&self.limits, &plan, self.margin).ok()
        });
        self.cached = Some(bounds);
        bounds
    }

    /// The largest peaks over the segments held.
    fn maxima(&self) -> Option<Peaks> {
        let mut segments = self.segments.iter();
        let first = *segments.next()?;
        let m = segments.fold(first, |m, p| m.sup(p));
        let finite = (0..JOINTS).all(|j| {
            m.velocity[j].is_finite() && m.acceleration[j].is_finite() && m.jerk[j].is_finite()
        });
        finite.then_some(m)
    }
}

impl CommandStage {
    /// The knots past the job's end, as the interpolator continues the curve there.
    pub(super) fn extrapolate_window(&mut self) {
        for _ in 0..LEAD {
            self.window.extrapolate();
        }
    }

    /// The bounds from the segments ahead of the commanded position. A scale at rest (at the
    /// feed, or at 0) takes them as they are; one on its way (a stop, a ramp) only tightens
    /// its own, so that a profile under way never runs on bounds a segment it is on would
    /// break.
    pub(super) fn refresh_bounds(&mut self) {
        if !self.local {
            return;
        }
        self.window.drop_before(self.u.floor() as i64);
        let cap = ScaleBounds {
            max_rate: self.design.max_rate * LOCAL_BOUNDS_CAP,
            max_accel: self.design.max_accel * LOCAL_BOUNDS_CAP * LOCAL_BOUNDS_CAP,
        };
        let mut here = self.window.bounds().unwrap_or(self.design).tighter(&cap);
        // At least the design's number of ticks a stop (rate x k, accel x k^2 stretch the
        // profile's time by 1 / k exactly).
        let quickest = self.design_braking_s * self.tick_s / self.period_s;
        let braking = TimeScale::new(here, 1.0).braking_time();
        if braking < quickest && braking > 0.0 {
            let k = braking / quickest;
            here = ScaleBounds {
                max_rate: here.max_rate * k,
                max_accel: here.max_accel * k * k,
            };
        }
        if self.scale.settled() {
            self.bounds = here;
            self.scale.set_bounds(here);
        } else {
            self.bounds = self.bounds.tighter(&here);
            let bounds = self.scale.bounds().tighter(&self.bounds);
            self.scale.set_bounds(bounds);
        }
    }
}

/// The longest braking distance (plan seconds) from any state of the ramp from rest to full
/// scale: every ramp up to a feed (from rest or from a lower feed) passes states whose rate is
/// at most that ramp's at the same scale, so this covers them all.
pub(super) fn ramp_braking_distance(bounds: ScaleBounds) -> f64 {
    let mut ramp = TimeScale::new(bounds, 0.0);
    ramp.set_target(1.0);
    let mut worst = TimeScale::new(bounds, 1.0).braking_distance();
    for _ in 0..100_000 {
        if ramp.settled() {
            break;
        }
        ramp.step(1e-3);
        worst = worst.max(ramp.braking_distance());
    }
    worst
}
