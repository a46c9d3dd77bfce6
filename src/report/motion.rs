//! The commanded motion in the controller's report: what the arm was told at each tick (for
//! `--record-commanded` and its limit ratios), the stops (when, why, how long, the braking
//! time), the feed override history, and how many ticks were held or slowed.
//!
//! The reporter thread feeds a [`MotionLog`] with each [`TickRecord`]; at the end of the run
//! [`MotionReport::new`] adds the reserve and the ratios of the commanded record. Times are in
//! motion seconds from the run's first tick: real seconds, or the plan's in a dry run faster
//! than real time.

use crate::kinematics::{Joints, RobotModel};
use crate::motion::{MotionCheck, StreamingCheck};
use crate::stream::controller_core::{
    MotionState, ReserveInfo, TickRecord, PLAN_ACCEL_JERK_SHARE, PLAN_SPEED_SHARE,
};
use crate::stream::feed::FeedStats;
use serde::{Deserialize, Serialize};

/// One stop of the commanded motion: from the tick it began braking to the one it was back at
/// the feed (or the end of the run).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StopRecord {
    /// Why: `dry`, `refused`, `planner_aborted`, `interrupted`, `transport_failure`,
    /// `idle_timeout`.
    pub reason: String,
    /// Why, in words.
    pub detail: String,
    /// Tick the braking began.
    pub began_tick: u64,
    /// When the braking began, motion s.
    pub began_s: f64,
    /// Plan position (seq and fraction) where the braking began.
    pub began_at_seq: f64,
    /// Braking time to rest, motion s (`None`: the setpoints came back before it rested).
    pub braking_s: Option<f64>,
    /// Plan position where it rested.
    pub rest_at_seq: Option<f64>,
    /// How long it rested, motion s (to the ramp back up, or the end of the run).
    pub held_s: Option<f64>,
    /// When it ramped back up, motion s.
    pub resumed_s: Option<f64>,
    /// When the scale was back at the feed, motion s.
    pub back_at_feed_s: Option<f64>,
}

/// One feed override: when it took effect and when the motion reached it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FeedChange {
    /// The feed before, %.
    pub from_percent: u8,
    /// The feed asked for, %.
    pub to_percent: u8,
    /// Tick it took effect (the first tick that read it).
    pub tick: u64,
    /// When it took effect, motion s.
    pub at_s: f64,
    /// Plan position then.
    pub at_seq: f64,
    /// When the scale reached it, motion s (`None`: not before the next change or the end).
    pub reached_s: Option<f64>,
}

/// What the reporter gathers about the commanded motion.
#[derive(Clone, Debug, Default)]
pub struct MotionLog {
    /// What the arm was told, one row per tick from the first setpoint on (kept only when
    /// asked for: `--record-commanded`).
    pub commanded: Vec<Joints>,
    /// Whether to keep `commanded`.
    pub keep_commanded: bool,
    /// The commanded record's motion check, measured as it comes (made at the first tick).
    pub check: Option<StreamingCheck>,
    /// Ticks commanded.
    pub commanded_ticks: u64,
    /// The stops, in order.
    pub stops: Vec<StopRecord>,
    /// The feed overrides, in order.
    pub feed_changes: Vec<FeedChange>,
    /// Ticks held at rest by a stop.
    pub held_ticks: u64,
    /// Ticks slowed by a stop (braking, ramping back up) or rebuilding the reserve.
    pub slowed_ticks: u64,
    /// Ticks slower than the feed to rebuild a reserve that lost setpoints.
    pub recovering_ticks: u64,
    /// The feed at the start and at the end, %.
    pub first_feed: Option<u8>,
    /// The feed at the last tick, %.
    pub last_feed: u8,
    /// The smallest scale commanded once the motion had started.
    pub lowest_scale: Option<f64>,
    /// Motion time of the last tick, s.
    pub last_s: f64,
    open_stop: bool,
}

impl MotionLog {
    /// An empty log whose check measures positions `dt` apart against `model`'s limits,
    /// keeping the positions themselves when `keep_commanded`.
    pub fn new(model: &RobotModel, dt: f64, keep_commanded: bool) -> MotionLog {
        MotionLog {
            keep_commanded,
            check: Some(StreamingCheck::new(model, dt)),
            ..MotionLog::default()
        }
    }

    /// Takes in one tick's record.
    pub fn absorb(&mut self, rec: &TickRecord) {
        let at_s = rec.motion_time_ns as f64 / 1e9;
        self.first_feed.get_or_insert(rec.feed_percent);
        if rec.feed_changed {
            // A change superseded before it was reached stays unreached. One taken before
            // the motion starts (the operator's feed for the job) is listed at plan position 0.
            self.feed_changes.push(FeedChange {
                from_percent: self.last_feed,
                to_percent: rec.feed_percent,
                tick: rec.tick,
                at_s,
                at_seq: rec.command.map_or(0.0, |c| c.plan_seq),
                reached_s: None,
            });
        }
        self.last_feed = rec.feed_percent;
        if rec.feed_reached {
            if let Some(change) = self.feed_changes.last_mut() {
                change.reached_s.get_or_insert(at_s);
            }
        }
        let Some(command) = rec.command else {
            return;
        };
        let q = Joints::from(command.joints);
        if self.keep_commanded {
            self.commanded.push(q);
        }
        if let Some(check) = &mut self.check {
            check.push(&q);
        }
        self.commanded_ticks += 1;
        self.held_ticks += rec.motion.held() as u64;
        self.slowed_ticks += rec.motion.slowed() as u64;
        self.recovering_ticks += (rec.motion == MotionState::Recovering) as u64;
        if !matches!(rec.motion, MotionState::Idle | MotionState::Filling) {
            self.lowest_scale = Some(
                self.lowest_scale
                    .map_or(command.scale, |s| s.min(command.scale)),
            );
        }
        self.follow_stops(rec, at_s, command.plan_seq);
        self.last_s = at_s;
    }

    fn follow_stops(&mut self, rec: &TickRecord, at_s: f64, seq: f64) {
        let reason = match rec.motion {
            MotionState::Braking(r) | MotionState::Held(r) => Some(r),
            _ => None,
        };
        if let Some(r) = reason {
            let same = self.open_stop
                && self
                    .stops
                    .last()
                    .is_some_and(|s| s.reason == r.code() && s.detail == r.to_string());
            if !same {
                self.close_stop(at_s);
                self.stops.push(StopRecord {
                    reason: r.code().to_string(),
                    detail: r.to_string(),
                    began_tick: rec.tick,
                    began_s: at_s,
                    began_at_seq: seq,
                    ..StopRecord::default()
                });
                self.open_stop = true;
            }
        }
        if !self.open_stop {
            return;
        }
        let stop = self.stops.last_mut().expect("an open stop");
        match rec.motion {
            MotionState::Held(_) if stop.braking_s.is_none() => {
                stop.braking_s = Some(at_s - stop.began_s);
                stop.rest_at_seq = Some(seq);
            }
            MotionState::Resuming | MotionState::Running | MotionState::AtEnd
                if stop.resumed_s.is_none() =>
            {
                if let Some(braking) = stop.braking_s {
                    stop.held_s = Some(at_s - stop.began_s - braking);
                }
                stop.resumed_s = Some(at_s);
            }
            _ => {}
        }
        if rec.feed_reached || rec.motion == MotionState::AtEnd {
            stop.back_at_feed_s = Some(at_s);
            self.open_stop = false;
        }
    }

    /// Closes the open stop at `at_s` (the run ended, or another reason took over).
    fn close_stop(&mut self, at_s: f64) {
        if !self.open_stop {
            return;
        }
        if let Some(stop) = self.stops.last_mut() {
            if let (Some(braking), None) = (stop.braking_s, stop.resumed_s) {
                stop.held_s = Some(at_s - stop.began_s - braking);
            }
        }
        self.open_stop = false;
    }

    /// Closes what is open at the end of the run (at the last tick's time).
    pub fn finish(&mut self) {
        self.close_stop(self.last_s);
    }
}

/// The commanded motion section of the controller's JSON report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionReport {
    /// Setpoints the braking reserve holds ahead of the commanded position.
    pub reserve_setpoints: usize,
    /// Plan time a stop from full feed covers, s.
    pub braking_distance_s: f64,
    /// How long a stop from full feed takes, motion s.
    pub braking_time_s: f64,
    /// The time scale's largest rate, 1/s, and acceleration, 1/s^2.
    pub scale_bounds: [f64; 2],
    /// The share of each joint's speed and of its acceleration and jerk a plan may use, as the
    /// stop's bounds assume.
    pub plan_share: [f64; 2],
    /// The commanded motion's time per tick, s.
    pub dt_s: f64,
    /// Ticks commanded (from the first setpoint on).
    pub commanded_ticks: u64,
    /// Ticks held at rest by a stop.
    pub held_ticks: u64,
    /// Ticks slowed by a stop or rebuilding the reserve.
    pub slowed_ticks: u64,
    /// Of those, ticks rebuilding the reserve (slower than the feed, without a stop).
    pub recovering_ticks: u64,
    /// The commanded record's largest ratios at the tick and after interpolation at 8 and 4 ms
    /// (`None` with fewer than two commanded ticks).
    pub commanded: Option<MotionCheck>,
    /// The stops.
    pub stops: Vec<StopRecord>,
    /// The feed at the start, %.
    pub feed_initial_percent: u8,
    /// The feed at the end, %.
    pub feed_final_percent: u8,
    /// Each override, when it took effect and when it was reached.
    pub feed_overrides: Vec<FeedChange>,
    /// Overrides refused (outside 1..=100 %).
    pub feed_refused: u64,
}

impl MotionReport {
    /// The report of a run: the log (with the commanded record's ratios), the reserve.
    pub fn new(
        log: &MotionLog,
        reserve: &ReserveInfo,
        dt_s: f64,
        feed: &FeedStats,
    ) -> MotionReport {
        let commanded = log.check.as_ref().and_then(StreamingCheck::finish);
        MotionReport {
            reserve_setpoints: reserve.setpoints,
            braking_distance_s: reserve.braking_distance_s,
            braking_time_s: reserve.braking_time_s,
            scale_bounds: [reserve.bounds.max_rate, reserve.bounds.max_accel],
            plan_share: [PLAN_SPEED_SHARE, PLAN_ACCEL_JERK_SHARE],
            dt_s,
            commanded_ticks: log.commanded_ticks,
            held_ticks: log.held_ticks,
            slowed_ticks: log.slowed_ticks,
            recovering_ticks: log.recovering_ticks,
            commanded,
            stops: log.stops.clone(),
            feed_initial_percent: log.first_feed.unwrap_or(100),
            feed_final_percent: log.last_feed,
            feed_overrides: log.feed_changes.clone(),
            feed_refused: feed.refused,
        }
    }

    /// Whether the commanded motion kept every ratio at most 1 (true with nothing commanded).
    pub fn within_limits(&self) -> bool {
        self.commanded.as_ref().is_none_or(|c| c.within_limits)
    }

    /// The report table's lines about the commanded motion.
    pub fn lines(&self) -> String {
        let mut s = format!(
            "motion                reserve {} setpoints (a stop from full feed: {:.3} s of plan in {:.3} s)  held {} ticks  slowed {} ticks  feed {} %\n",
            self.reserve_setpoints,
            self.braking_distance_s,
            self.braking_time_s,
            self.held_ticks,
            self.slowed_ticks,
            self.feed_final_percent
        );
        if let Some(c) = &self.commanded {
            s.push_str(&format!(
                "commanded at {:<4} ms  {}\n",
                c.at_dt.cycle_ms,
                c.at_dt.line()
            ));
            for servo in &c.servo {
                s.push_str(&format!(
                    "commanded at {:<4} ms  {}\n",
                    servo.cycle_ms,
                    servo.line()
                ));
            }
            if !c.within_limits {
                s.push_str(&format!(
                    "COMMANDED MOTION OVER THE LIMITS: {}\n",
                    c.violations().join("; ")
                ));
            }
        }
        for (i, stop) in self.stops.iter().enumerate() {
            let mut line = format!(
                "stop {:<3}              {} at {:.2} s (seq {:.1})",
                i + 1,
                stop.detail,
                stop.began_s,
                stop.began_at_seq
            );
            match (stop.braking_s, stop.rest_at_seq) {
                (Some(b), Some(at)) => {
                    line.push_str(&format!(", braked {b:.2} s to rest at seq {at:.1}"))
                }
                _ => line.push_str(", slowed without coming to rest"),
            }
            if let Some(h) = stop.held_s {
                line.push_str(&format!(", held {h:.2} s"));
            }
            if let Some(b) = stop.back_at_feed_s {
                line.push_str(&format!(", back at the feed at {b:.2} s"));
            }
            s.push_str(&line);
            s.push('\n');
        }
        for f in &self.feed_overrides {
            s.push_str(&format!(
                "feed override         {} -> {} % at {:.2} s (seq {:.1}), {}\n",
                f.from_percent,
                f.to_percent,
                f.at_s,
                f.at_seq,
                f.reached_s.map_or("not reached".to_string(), |r| format!(
                    "reached {:.2} s later",
                    r - f.at_s
                ))
            ));
        }
        if self.feed_refused > 0 {
            s.push_str(&format!(
                "feed override         {} refused (outside 1-100 %)\n",
                self.feed_refused
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::controller_core::{Command, StopReason};

    fn rec(tick: u64, motion: MotionState, scale: f64) -> TickRecord {
        TickRecord {
            tick,
            motion_time_ns: tick * 40_000_000,
            motion,
            feed_percent: 100,
            command: Some(Command {
                joints: [0.1 * tick as f64; 6],
                at_seq: tick,
                plan_seq: tick as f64,
                scale,
            }),
            ..TickRecord::default()
        }
    }

    #[test]
    fn a_stop_is_followed_from_braking_to_the_feed_and_overrides_are_listed() {
        let mut log = MotionLog::new(&RobotModel::m16ib(), 0.04, true);
        let dry = StopReason::Dry;
        let mut ticks = vec![
            rec(0, MotionState::Filling, 0.0),
            rec(1, MotionState::Running, 1.0),
        ];
        ticks.extend((2..5).map(|t| rec(t, MotionState::Braking(dry), 0.5)));
        ticks.extend((5..9).map(|t| rec(t, MotionState::Held(dry), 0.0)));
        ticks.extend((9..12).map(|t| rec(t, MotionState::Resuming, 0.5)));
        let mut back = rec(12, MotionState::Running, 1.0);
        back.feed_reached = true;
        ticks.push(back);
        let mut slow = rec(13, MotionState::Running, 1.0);
        slow.feed_changed = true;
        slow.feed_percent = 30;
        ticks.push(slow);
        let mut reached = rec(20, MotionState::Running, 0.3);
        reached.feed_percent = 30;
        reached.feed_reached = true;
        ticks.push(reached);
        for t in &ticks {
            log.absorb(t);
        }
        log.finish();
        assert_eq!(log.commanded.len(), ticks.len());
        assert_eq!((log.held_ticks, log.slowed_ticks), (4, 6));
        assert_eq!(log.stops.len(), 1);
        let s = &log.stops[0];
        assert_eq!(s.reason, "dry");
        assert_eq!(s.began_tick, 2);
        assert!((s.braking_s.unwrap() - 0.12).abs() < 1e-9);
        assert!((s.held_s.unwrap() - 0.16).abs() < 1e-9);
        assert!((s.resumed_s.unwrap() - 0.36).abs() < 1e-9);
        assert!((s.back_at_feed_s.unwrap() - 0.48).abs() < 1e-9);
        assert_eq!(log.feed_changes.len(), 1);
        let f = &log.feed_changes[0];
        assert_eq!((f.from_percent, f.to_percent, f.tick), (100, 30, 13));
        assert!((f.reached_s.unwrap() - 0.8).abs() < 1e-9);
        let report = MotionReport::new(
            &log,
            &crate::stream::controller_core::CommandStage::new(&RobotModel::m16ib(), 0.04, 1.0)
                .reserve(),
            0.04,
            &FeedStats::default(),
        );
        let lines = report.lines();
        assert!(lines.contains("stop 1"), "{lines}");
        assert!(lines.contains("the stream ran dry at 0.08 s"), "{lines}");
        assert!(
            lines.contains("feed override         100 -> 30 %"),
            "{lines}"
        );
        assert!(lines.contains("commanded at 40"), "{lines}");
        assert!(
            lines.contains("COMMANDED MOTION OVER THE LIMITS"),
            "0.1 rad per tick: {lines}"
        );
    }

    #[test]
    fn a_feed_set_before_the_motion_starts_is_listed_at_plan_position_0() {
        let mut log = MotionLog::default();
        let mut idle = rec(0, MotionState::Idle, 0.0);
        idle.command = None;
        log.absorb(&idle);
        let mut set = rec(1, MotionState::Idle, 0.0);
        set.command = None;
        set.feed_percent = 40;
        set.feed_changed = true;
        log.absorb(&set);
        let mut running = rec(2, MotionState::Running, 0.4);
        running.feed_percent = 40;
        running.feed_reached = true;
        log.absorb(&running);
        assert_eq!(log.feed_changes.len(), 1);
        let f = &log.feed_changes[0];
        assert_eq!((f.from_percent, f.to_percent, f.tick), (100, 40, 1));
        assert_eq!(f.at_seq, 0.0);
        assert!((f.reached_s.unwrap() - 0.08).abs() < 1e-9);
        assert_eq!((log.first_feed, log.last_feed), (Some(100), 40));
    }

    #[test]
    fn a_stop_that_ends_the_run_is_held_to_the_end() {
        let mut log = MotionLog::default();
        let why = StopReason::Interrupted;
        log.absorb(&rec(0, MotionState::Running, 1.0));
        log.absorb(&rec(1, MotionState::Braking(why), 0.4));
        for t in 2..5 {
            log.absorb(&rec(t, MotionState::Held(why), 0.0));
        }
        log.finish();
        let s = &log.stops[0];
        assert_eq!(s.reason, "interrupted");
        assert!((s.braking_s.unwrap() - 0.04).abs() < 1e-9, "{s:?}");
        assert!((s.held_s.unwrap() - 0.08).abs() < 1e-9, "{s:?}");
        assert_eq!(s.resumed_s, None);
    }
}
