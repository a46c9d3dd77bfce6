//! The stage between what the controller consumed and what it commands: a braking reserve of
//! accepted setpoints ahead of the commanded position, and a jerk-limited time scale
//! ([`crate::motion::TimeScale`]) that walks through them. In normal running the scale is the
//! feed (1 at 100 %) and the commanded positions are the setpoints, a reserve later; when the
//! stream runs dry, a setpoint is refused or the run must end, the scale comes down to 0 within
//! the limits and the arm rests on the path, at a point the reserve holds.
//!
//! The three calls the core makes: [`CommandStage::take`] for every accepted setpoint (in order,
//! once), [`CommandStage::advance`] once per tick with the tick's motion time, for the position
//! to command, and [`CommandStage::executed`] for the last setpoint the commanded motion has
//! reached (what feedback announces as `last_executed_seq`, before the arm is commanded past it).
//! [`CommandStage::wants`] says whether the reserve wants another setpoint this tick.
//!
//! **The clock.** Each tick says the commanded motion's time ("tick at motion time t"): real
//! seconds in which the joint limits apply. A robot's cycle can drive it (ticks 8 ms apart with
//! setpoints 40 ms apart), and so can a dry run faster than real time, whose loop counts one
//! plan period of motion per tick. The commanded position at a tick is the setpoints' C2
//! interpolant ([`crate::motion::ServoInterpolator`]) at the plan position the time scale has
//! reached, so it can be sampled at any cycle.
//!
//! **The reserve.** Plan position u (in setpoints) advances by `s dt / period`. The interpolant
//! at u needs setpoints up to `floor(u) + LEAD`, so the latest position the reserve can command
//! is `newest - LEAD + 1`. Every tick the stage first tries the step toward its target scale
//! (the feed), and keeps it only if, after it, a stop from the state it leads to
//! ([`TimeScale::braking_distance`]) still ends within that latest position; otherwise it brakes
//! toward 0 from now (which fits: it did last tick). So whatever the stream does, the arm can
//! always stop within the limits on received setpoints. The reserve it asks for is the braking
//! distance (the longest from any state of a ramp from rest to full scale: a stop begun while
//! the scale still climbs covers more plan than one from full scale), plus `LEAD - 1` for the
//! interpolant, plus [`RESERVE_SLACK`] setpoints so that a late setpoint or two slow nothing.
//! When one take per tick cannot rebuild a reserve that lost more than [`RECOVER_AFTER`]
//! setpoints (a tick per setpoint at the feed), the motion runs at [`RECOVERY_SCALE`] of the
//! feed until it is full again.
//!
//! **The bounds.** The time scale's rate and acceleration come from [`ScaleBounds::for_plan`]
//! with the limits where the arm is: the interpolant's largest velocity, acceleration and jerk
//! per joint over the segments the reserve holds ahead of the commanded position (the stop rule
//! keeps every stop within them), so a stop or an override ramp on a slow stretch is quicker
//! than on a fast one (`local.rs`; at most [`LOCAL_BOUNDS_CAP`] times the design's rate). A
//! scale at rest takes the bounds of its window as they come; one under way only tightens its
//! own. The reserve is sized for the design's bounds, those of a plan asking all of each
//! joint's speed (the gate refuses more) and [`PLAN_ACCEL_JERK_SHARE`] of its acceleration and
//! jerk (the share the timing laws leave the plan so that stops and the feed override have the
//! rest, `job::timing::ramp::TARGET_RATIO`): no local stop is longer than that. A plan that
//! asks more is not refused for that; the report measures what the commanded motion asked of
//! the joints.
//!
//! **Start and resume.** The motion starts once the reserve is full (or holds the end of the
//! job): at the feed when the job starts at seq 0 (a plan starts at rest, and its checks
//! interpolate it from rest there), else from scale 0 (a successor taking over mid-job: the arm
//! is at rest; the interpolant's knots before the first setpoint are extrapolated from the
//! next four, so the curve keeps to the path). After a stop for a dry stream, the arm rests
//! until the reserve is full again, then ramps back up to the feed.
//!
//! **The end.** The end of a job is a stop on its last setpoint. A plan need not be at rest
//! there (the default job's last row is one row before its closing corner, still slowing: a
//! stream that stops dead on it is over the jerk limit at a 4 ms cycle), so once the last
//! setpoint is in the reserve the stop rule takes it as the latest position: the motion runs
//! at the feed until a stop would no longer end on it, then stops on it exactly
//! ([`TimeScale::stop_covering`]: the bounds slowed so that the stop covers just the plan left),
//! in state [`MotionState::Finishing`]. A job shorter than a stop from the feed reaches its end
//! while still braking.
//!
//! Nothing here allocates once made: the reserve is a queue with its capacity reserved, the
//! interpolator and the time scale are fixed-size.

mod local;
mod states;

use crate::job::timing::ramp::TARGET_RATIO;
use crate::kinematics::{Joints, RobotModel, JOINTS};
use crate::motion::{JointLimits, PlanMaxima, ScaleBounds, ServoInterpolator, TimeScale, LEAD};
use deburr_ipc::Setpoint;
use local::{ramp_braking_distance, SegmentWindow};
pub use states::{MotionState, StopReason};
use std::collections::VecDeque;

/// The share of each joint's speed limit a streamed plan may use, as the stop's bounds assume
/// (all of it: a time scale never adds speed, and the gate refuses faster steps).
pub const PLAN_SPEED_SHARE: f64 = 1.0;
/// The share of each joint's acceleration and jerk limits a streamed plan may use, as the
/// stop's bounds assume: what the smooth timing law leaves the plan.
pub const PLAN_ACCEL_JERK_SHARE: f64 = TARGET_RATIO;
/// The share of the limits the stop's bounds are made for (2 % for the rounding of the sums).
pub const BOUNDS_MARGIN: f64 = 0.98;
/// Setpoints of reserve beyond the braking distance, so that a late setpoint slows nothing.
pub const RESERVE_SLACK: usize = 3;
/// The scale (times the feed) the motion runs at while it rebuilds a reserve that lost more
/// than [`RECOVER_AFTER`] setpoints, when one take per tick cannot rebuild it at the feed.
pub const RECOVERY_SCALE: f64 = 0.8;
/// Setpoints missing from the reserve before the motion slows to rebuild it.
pub const RECOVER_AFTER: f64 = 1.5;
/// The largest reserve, in setpoints (a plan with a tiny dt would otherwise ask a huge one; the
/// stop rule keeps it safe with less, by running slower).
pub const MAX_RESERVE: usize = 4096;
/// How much quicker than the design's a local stop may be: the local bounds are at most this
/// times its rate and its square times its acceleration (where the plan barely moves, the
/// local maxima would allow a stop in a tick; capped, a change of bounds mid-profile stays
/// small). A stop also spans at least as many ticks as the design's does at the plan's period
/// (so at a tick of the plan's period it is the design's: the commands a robot interpolates
/// from a coarse tick keep the limits only for a profile that slow; measured at 40 ms, a local
/// stop 4 x quicker broke J1's jerk 2.3 x after interpolation at 8 ms).
pub const LOCAL_BOUNDS_CAP: f64 = 4.0;
/// Interpolant knots before the first setpoint.
const HISTORY: i64 = 2;
/// Rounding allowance of the stop rule, in setpoints.
const FIT_EPS: f64 = 1e-9;
/// At rest this close to the job's last setpoint (in setpoints) is on it: the stop's rounding.
const END_EPS: f64 = 1e-6;

/// What to command this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Joint angles to command, rad.
    pub joints: [f64; JOINTS],
    /// The last consumed setpoint the motion has reached (at or before `plan_seq`).
    pub at_seq: u64,
    /// Where in the plan the command is, in setpoints (seq plus the fraction to the next).
    pub plan_seq: f64,
    /// The time scale: the plan's speed times this (the feed in normal running, 0 at rest).
    pub scale: f64,
}

/// The reserve and the stop it allows, for the report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReserveInfo {
    /// Setpoints the reserve holds ahead of the commanded position in normal running.
    pub setpoints: usize,
    /// Plan time a stop from full scale covers, s.
    pub braking_distance_s: f64,
    /// How long a stop from full scale takes, in motion seconds.
    pub braking_time_s: f64,
    /// The longest plan time a stop covers from anywhere on a ramp from rest to full scale, s
    /// (a stop begun while the scale still climbs covers more than one from full scale).
    pub ramp_braking_distance_s: f64,
    /// The time scale's bounds.
    pub bounds: ScaleBounds,
}

/// The bounds of the time scale for `model`'s limits and what a streamed plan may ask of them.
pub fn stop_bounds(model: &RobotModel) -> ScaleBounds {
    let limits = JointLimits::of(model);
    let plan = PlanMaxima {
        speed: limits.speed * PLAN_SPEED_SHARE,
        accel: limits.accel * PLAN_ACCEL_JERK_SHARE,
        jerk: limits.jerk * PLAN_ACCEL_JERK_SHARE,
    };
    // A model's limits are finite and > 0 (validated), so the shares leave headroom.
    ScaleBounds::for_plan(&limits, &plan, BOUNDS_MARGIN)
        .expect("half of finite positive limits leaves headroom")
}

/// The braking reserve and the time scale that walks through it.
#[derive(Clone, Debug)]
pub struct CommandStage {
    period_s: f64,
    /// The bounds for any plan within the shares: what the reserve is sized for.
    design: ScaleBounds,
    /// The bounds in force: from the segments ahead ([`SegmentWindow`]), or the design's.
    bounds: ScaleBounds,
    /// Whether the bounds come from the segments ahead (else the design's, as before).
    local: bool,
    /// The interpolant's peaks over the segments the reserve holds.
    window: SegmentWindow,
    /// The motion time of the last tick, s (the plan period before the first).
    tick_s: f64,
    /// How long a stop from full scale takes at the design's bounds, s.
    design_braking_s: f64,
    scale: TimeScale,
    feed: f64,
    /// Setpoints wanted ahead of the commanded position.
    target_ahead: f64,
    capacity: usize,
    /// Accepted setpoints not yet handed to the interpolator (the first one included).
    queue: VecDeque<Joints>,
    /// Knots in setpoint units (period 1); made when the motion starts.
    interpolator: Option<ServoInterpolator>,
    /// The seq of knot index `HISTORY`.
    start_seq: u64,
    /// Knot index of the newest accepted setpoint.
    newest: i64,
    /// Knot index of the job's last setpoint, once accepted.
    end: Option<i64>,
    /// Commanded plan position, in knot index units.
    u: f64,
    first: Joints,
    state: MotionState,
    stop: Option<StopReason>,
    /// At rest after a dry stream: resume once the reserve is full again.
    refilling: bool,
    /// Running slower to rebuild the reserve.
    recovering: bool,
    /// Stopping on the job's last setpoint.
    finishing: bool,
    last_time_ns: Option<u64>,
    command: Option<Command>,
}

impl CommandStage {
    /// An empty stage for `model`'s limits, setpoints `period_s` apart in motion time, at
    /// `feed` (clamped to [0.01, 1]).
    pub fn new(model: &RobotModel, period_s: f64, feed: f64) -> Self {
        let bounds = stop_bounds(model);
        let period_s = if period_s.is_finite() && period_s > 0.0 {
            period_s
        } else {
            1.0
        };
        let braking = ramp_braking_distance(bounds) / period_s;
        let wanted = (braking + (LEAD - 1) as f64).ceil() as usize + RESERVE_SLACK;
        let target = wanted.min(MAX_RESERVE);
        CommandStage {
            period_s,
            design: bounds,
            bounds,
            local: true,
            tick_s: period_s,
            design_braking_s: TimeScale::new(bounds, 1.0).braking_time(),
            window: SegmentWindow::new(
                period_s,
                JointLimits::of(model),
                BOUNDS_MARGIN,
                target + 2 * LEAD as usize + 2,
            ),
            scale: TimeScale::new(bounds, 0.0),
            feed: clamp_feed(feed),
            target_ahead: target as f64,
            capacity: target + 2,
            queue: VecDeque::with_capacity(target + 2),
            interpolator: None,
            start_seq: 0,
            newest: HISTORY - 1,
            end: None,
            u: HISTORY as f64,
            first: Joints::zeros(),
            state: MotionState::Idle,
            stop: None,
            refilling: false,
            recovering: false,
            finishing: false,
            last_time_ns: None,
            command: None,
        }
    }

    /// The same stage with the design's bounds everywhere (a stop as long as the most
    /// demanding plan within the shares needs, wherever the arm is): the stop as it was before
    /// the local bounds, for comparison.
    pub fn with_design_bounds(mut self) -> Self {
        self.local = false;
        self
    }

    /// The reserve and the longest stop from full scale it allows (the design's bounds: the
    /// stop where the arm is takes at most that, [`Self::bounds`]).
    pub fn reserve(&self) -> ReserveInfo {
        let full = TimeScale::new(self.design, 1.0);
        ReserveInfo {
            setpoints: self.target_ahead as usize,
            braking_distance_s: full.braking_distance(),
            braking_time_s: full.braking_time(),
            ramp_braking_distance_s: ramp_braking_distance(self.design),
            bounds: self.design,
        }
    }

    /// The time scale's bounds in force (as of the last `advance`): those of the segments the
    /// reserve holds, capped at [`LOCAL_BOUNDS_CAP`] x the design's.
    pub fn bounds(&self) -> ScaleBounds {
        self.bounds
    }

    /// The feed (the scale aimed at in normal running), in (0, 1].
    pub fn feed(&self) -> f64 {
        self.feed
    }

    /// Sets the feed (clamped to [0.01, 1]); the scale ramps to it within the bounds.
    pub fn set_feed(&mut self, feed: f64) {
        self.feed = clamp_feed(feed);
    }

    /// The current time scale.
    pub fn scale(&self) -> f64 {
        self.scale.scale()
    }

    /// Whether the scale rests at the feed.
    pub fn at_feed(&self) -> bool {
        self.scale.settled() && self.scale.scale() == self.feed
    }

    /// What the commanded motion does (as of the last `advance`).
    pub fn state(&self) -> MotionState {
        self.state
    }

    /// Whether the reserve wants a setpoint this tick.
    pub fn wants(&self) -> bool {
        match self.state {
            MotionState::Idle => true,
            MotionState::AtEnd => false,
            _ if self.stop.is_some() || self.end.is_some() => false,
            _ => {
                (self.newest as f64 - self.u) < self.target_ahead
                    && self.queue.len() < self.capacity
            }
        }
    }

    /// A setpoint the gate accepted enters the reserve.
    pub fn take(&mut self, sp: &Setpoint) {
        debug_assert!(
            self.queue.len() < self.capacity,
            "a take the reserve did not want"
        );
        let q = Joints::from(sp.joints);
        if self.state == MotionState::Idle {
            self.start_seq = sp.seq;
            self.first = q;
            self.state = MotionState::Filling;
            self.command = Some(Command {
                joints: sp.joints,
                at_seq: sp.seq,
                plan_seq: sp.seq as f64,
                scale: 0.0,
            });
        }
        self.newest += 1;
        self.queue.push_back(q);
        if self.local && self.interpolator.is_some() {
            self.window.push(q);
        }
        if sp.end_of_job == 1 {
            self.end = Some(self.newest);
            if self.local && self.interpolator.is_some() {
                self.extrapolate_window();
            }
        }
    }

    /// Brings the motion to rest within the limits and keeps it there (the first reason stays).
    pub fn stop(&mut self, reason: StopReason) {
        if self.stop.is_none() {
            self.stop = Some(reason);
        }
    }

    /// Whether the commanded motion is still (before the start, filling, held or at the end).
    pub fn at_rest(&self) -> bool {
        matches!(
            self.state,
            MotionState::Idle | MotionState::Filling | MotionState::AtEnd | MotionState::Held(_)
        )
    }

    /// Whether the motion has reached the job's last setpoint.
    pub fn finished(&self) -> bool {
        self.state == MotionState::AtEnd
    }

    /// The last setpoint the commanded motion has reached (`None` before any).
    pub fn executed(&self) -> Option<u64> {
        self.command.map(|c| c.at_seq)
    }

    /// The command of the last `advance` (`None` before the first setpoint).
    pub fn command(&self) -> Option<Command> {
        self.command
    }

    /// Advances the motion to the tick at `motion_time_ns` and returns the position to command
    /// (`None` before the first setpoint).
    pub fn advance(&mut self, motion_time_ns: u64) -> Option<Command> {
        let dt = self
            .last_time_ns
            .map_or(0.0, |t| motion_time_ns.saturating_sub(t) as f64 / 1e9);
        self.last_time_ns = Some(motion_time_ns);
        match self.state {
            MotionState::Idle | MotionState::AtEnd => {}
            MotionState::Filling => {
                if let Some(reason) = self.stop {
                    self.state = MotionState::Held(reason);
                } else if !self.wants() {
                    self.begin_motion();
                }
            }
            _ => self.step(dt),
        }
        self.command
    }

    /// The reserve is full (or holds the end): the interpolator takes the first setpoint and
    /// the motion starts, at the feed from the job's start, else from rest.
    fn begin_motion(&mut self) {
        let x = |i: usize| self.queue.get(i).copied().unwrap_or(self.first);
        let (before2, before1) = if self.start_seq == 0 || self.queue.len() < 4 {
            (self.first, self.first)
        } else {
            // Cubic extrapolation backwards from the first four setpoints.
            let b1 = x(0) * 4.0 - x(1) * 6.0 + x(2) * 4.0 - x(3);
            let b2 = b1 * 4.0 - x(0) * 6.0 + x(1) * 4.0 - x(2);
            (b2, b1)
        };
        let mut interpolator = ServoInterpolator::new(1.0, before2);
        interpolator.push(before1);
        if let Some(q) = self.queue.pop_front() {
            interpolator.push(q);
        }
        self.interpolator = Some(interpolator);
        if self.local {
            self.window.clear();
            self.window.push(before2);
            self.window.push(before1);
            self.window.push(self.first);
            for i in 0..self.queue.len() {
                self.window.push(self.queue[i]);
            }
            if self.end.is_some() {
                self.extrapolate_window();
            }
            self.scale = TimeScale::new(self.bounds, 0.0);
            self.refresh_bounds();
        }
        let from_rest_at_feed = self.start_seq == 0;
        self.scale = TimeScale::new(self.bounds, if from_rest_at_feed { self.feed } else { 0.0 });
        self.state = if from_rest_at_feed {
            MotionState::Running
        } else {
            MotionState::Resuming
        };
        self.sample();
    }

    /// The latest plan position the reserve's setpoints can command (the interpolant's lead
    /// short of the newest; once the end is in, [`Self::fits`] aims at the end instead).
    fn latest(&self) -> f64 {
        (self.newest - LEAD + 1) as f64
    }

    /// Whether a stop from `scale`, after advancing `advance` plan seconds, ends within the
    /// reserve (on or before the job's last setpoint, once it is in).
    fn fits(&self, scale: &TimeScale, advance: f64) -> bool {
        let latest = self.end.map_or(self.latest(), |end| end as f64);
        let u = self.u + advance / self.period_s;
        u + scale.braking_distance() / self.period_s <= latest + FIT_EPS
    }

    fn step(&mut self, dt: f64) {
        if dt > 0.0 {
            self.tick_s = dt;
        }
        self.refresh_bounds();
        let missing = self.target_ahead - (self.newest as f64 - self.u);
        if self.refilling && missing <= 0.0 {
            self.refilling = false;
        }
        // At most one take per tick: when the feed consumes nearly that, a reserve that lost
        // setpoints comes back only if the motion runs slower for a while.
        let per_tick = self.feed * dt / self.period_s;
        if missing > RECOVER_AFTER && per_tick > 0.9 && self.end.is_none() {
            self.recovering = true;
        } else if missing <= 0.0 || self.end.is_some() {
            self.recovering = false;
        }
        let desired = if self.stop.is_some() || self.refilling {
            0.0
        } else if self.recovering {
            self.feed * RECOVERY_SCALE
        } else {
            self.feed
        };
        let plan_left = |end: i64| (end as f64 - self.u) * self.period_s;
        let mut next = self.scale;
        let mut short = false;
        let step = match self.end {
            // On the way to rest on the last setpoint: the stop, made again from where the
            // motion is, so that rounding does not pile up.
            Some(end) if self.finishing => {
                next = self.scale.stop_covering(plan_left(end));
                next.step(dt)
            }
            _ => {
                next.set_target(desired);
                let step = next.step(dt);
                if desired > 0.0 && !self.fits(&next, step.plan_advance) {
                    next = match self.end {
                        // The end of the job: a stop that ends on it exactly.
                        Some(end) => {
                            self.finishing = true;
                            self.scale.stop_covering(plan_left(end))
                        }
                        None => {
                            let mut brake = self.scale;
                            brake.set_target(0.0);
                            brake
                        }
                    };
                    short = true;
                    next.step(dt)
                } else {
                    step
                }
            }
        };
        let was = self.state;
        self.scale = next;
        let mut u = self.u + step.plan_advance / self.period_s;
        if self.end.is_none() {
            u = u.min(self.latest());
        }
        self.u = u.max(self.u);
        let at_rest = self.scale.settled() && self.scale.scale() == 0.0;
        let on_end = |end: i64| self.u >= end as f64 || (at_rest && self.u >= end as f64 - END_EPS);
        self.state = match (self.end, self.stop) {
            (Some(end), _) if on_end(end) => {
                self.u = end as f64;
                MotionState::AtEnd
            }
            (_, Some(reason)) if at_rest => MotionState::Held(reason),
            (_, Some(reason)) => MotionState::Braking(reason),
            (Some(_), None) if self.finishing => {
                if at_rest {
                    // Short of the end (a stop under way that could not slow enough to reach
                    // it): the next ticks move on to it, and stop on it.
                    self.finishing = false;
                }
                MotionState::Finishing
            }
            _ if short && at_rest => {
                self.refilling = true;
                MotionState::Held(StopReason::Dry)
            }
            _ if short => MotionState::Braking(StopReason::Dry),
            _ if self.refilling => MotionState::Held(StopReason::Dry),
            _ if self.recovering => MotionState::Recovering,
            _ if was.slowed() || was.held() => {
                if self.at_feed() {
                    MotionState::Running
                } else {
                    MotionState::Resuming
                }
            }
            _ => MotionState::Running,
        };
        self.sample();
    }

    /// The command at the current plan position (the previous one if the window cannot give it,
    /// which the stop rule never lets happen).
    fn sample(&mut self) {
        let Some(interpolator) = self.interpolator.as_mut() else {
            return;
        };
        let k = self.u.floor() as i64;
        while interpolator.newest() < k + LEAD {
            match self.queue.pop_front() {
                Some(q) => interpolator.push(q),
                // Past the end: the curve continued, so that it keeps to the path up to the
                // last setpoint (the time scale rests on it; nothing past it is commanded).
                None if self.end.is_some() => interpolator.extrapolate(),
                None => break,
            }
        }
        let Ok(sample) = interpolator.sample(self.u) else {
            debug_assert!(false, "the stop rule keeps u within the window");
            return;
        };
        let offset = self.u - HISTORY as f64;
        self.command = Some(Command {
            joints: sample.position.into(),
            at_seq: self.start_seq + offset.floor().max(0.0) as u64,
            plan_seq: self.start_seq as f64 + offset,
            scale: self.scale.scale(),
        });
    }
}

fn clamp_feed(feed: f64) -> f64 {
    if feed.is_nan() {
        1.0
    } else {
        feed.clamp(0.01, 1.0)
    }
}
