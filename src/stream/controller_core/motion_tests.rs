//! The controller core's commanded motion on the real plan of the smooth timing (one turn, 100
//! points per edge, 40 ms; the feed timing's stops are `local_stop`'s), driven by a scripted ring: normal running, a stream that runs dry, a refused
//! setpoint, a feed override, a robot's cycle as the clock, a successor starting mid-job and a
//! signal. Each judges the commanded positions by finite differences at the tick and after C2
//! interpolation at 8 and 4 ms (`motion_check`), by forward kinematics against the path, and the
//! consumed setpoints against the plan.

use super::command::{RECOVERY_SCALE, RESERVE_SLACK};
use super::*;
use crate::job::path::smooth_arc_fraction;
use crate::job::{BlockPath, JobSpec, Planner, Spacing};
use crate::kinematics::{forward, Joints};
use crate::motion::{motion_check, MotionCheck, ServoInterpolator, LEAD};
use crate::stream::source::setpoint_of;
use std::collections::VecDeque;
use std::sync::OnceLock;

const PERIOD_NS: u64 = 40_000_000;
const DT: f64 = 0.04;

struct Plan {
    model: RobotModel,
    setpoints: Vec<Setpoint>,
    path: BlockPath,
    ramp: f64,
}

/// One turn of the default job, planned once for all tests.
fn plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let model = RobotModel::m16ib();
        // The smooth law over 100 rows an edge: the path between rows is its closed form.
        let mut job = JobSpec {
            timing: crate::job::Timing::Smooth,
            ..JobSpec::default()
        };
        job.path.turns = 1;
        let planner = Planner::new(&model, job);
        let job = *planner.job();
        let Spacing::Smooth { ramp_fraction } = job.path.spacing else {
            panic!("the job is smooth");
        };
        let planned: Vec<_> = planner.collect();
        let total = planned.len() as u64;
        let setpoints: Vec<Setpoint> = planned
            .iter()
            .map(|row| {
                let mut sp = setpoint_of(row, total, 0xdeb0_0002);
                sp.set_stream_start(row.row == 0);
                sp
            })
            .collect();
        Plan {
            model,
            setpoints,
            path: job.path,
            ramp: ramp_fraction,
        }
    })
}

/// The path point at fractional row `row` (the smooth law between rows).
fn on_path(plan: &Plan, row: f64) -> nalgebra::Vector3<f64> {
    let n = plan.path.points_per_edge as f64;
    let e = ((row / n).floor() as u64 % 4) as u32;
    let x = (row / n).fract();
    plan.path
        .point_on_edge(e, smooth_arc_fraction(x, plan.ramp))
}

/// A scripted world: a planner filling a ring of `lookahead` (unless paused), the core ticked
/// every `tick_ns` of motion time, feedback published at once.
struct World {
    core: ControllerCore,
    setpoints: Vec<Setpoint>,
    ring: VecDeque<Setpoint>,
    next: usize,
    lookahead: usize,
    paused: bool,
    tick: u64,
    tick_ns: u64,
    announced: u64,
    feed: Option<u8>,
    outs: Vec<TickOutput>,
    taken: Vec<u64>,
}

impl World {
    fn new(lookahead: usize, tick_ns: u64, feed_percent: u8) -> World {
        let plan = plan();
        World {
            core: ControllerCore::new(
                &plan.model,
                ControllerConfig {
                    period_ns: tick_ns,
                    lookahead,
                    speed_check_period_s: DT,
                    idle_timeout_ns: 60_000_000_000,
                    controller_id: 7,
                    feed_percent,
                },
            ),
            setpoints: plan.setpoints.clone(),
            ring: VecDeque::new(),
            next: 0,
            lookahead,
            paused: false,
            tick: 0,
            tick_ns,
            announced: 0,
            feed: None,
            outs: Vec::new(),
            taken: Vec::new(),
        }
    }

    /// A successor's world: the planner starts at `seq`, flagged.
    fn from_seq(seq: usize, lookahead: usize) -> World {
        let mut w = World::new(lookahead, PERIOD_NS, 100);
        w.next = seq;
        w
    }

    fn tick_with(&mut self, stop: bool) -> &TickOutput {
        while !self.paused && self.ring.len() < self.lookahead && self.next < self.setpoints.len() {
            let mut sp = self.setpoints[self.next];
            sp.set_stream_start(self.taken.is_empty() && self.ring.is_empty());
            self.ring.push_back(sp);
            self.next += 1;
        }
        let index = self.tick;
        self.tick += 1;
        self.core.begin_tick(TickInput {
            index,
            time_ns: (index + 1) * self.tick_ns,
            lateness_ns: 0,
            skipped: 0,
            announced_consumed: self.announced,
            motion_time_ns: index * self.tick_ns,
            feed_percent: self.feed,
        });
        if self.core.wants_buffer_state() {
            self.core.buffer_state(!self.ring.is_empty());
        }
        while self.core.wants_setpoint() {
            match self.ring.pop_front() {
                Some(sp) => {
                    self.taken.push(sp.seq);
                    self.core.offer(&sp, 0);
                }
                None => self.core.ring_empty(),
            }
        }
        let out = self.core.end_tick(stop);
        self.announced = out.feedback.consumed;
        self.outs.push(out);
        self.outs.last().unwrap()
    }

    fn tick(&mut self) -> &TickOutput {
        self.tick_with(false)
    }

    /// Ticks until the run ends (at most `limit` ticks).
    fn run_to_end(&mut self, limit: usize) -> Ending {
        for _ in 0..limit {
            if let Some(end) = self.tick().ending.clone() {
                return end;
            }
        }
        panic!("the run did not end within {limit} ticks");
    }

    /// Ticks until `seq` is consumed.
    fn until_consumed(&mut self, seq: u64) {
        for _ in 0..10_000 {
            let out = self.tick();
            assert!(
                out.ending.is_none(),
                "ended before seq {seq}: {:?}",
                out.ending
            );
            if out.record.consumed.is_some_and(|s| s.seq >= seq) {
                return;
            }
        }
        panic!("seq {seq} never consumed");
    }

    fn commands(&self) -> Vec<Command> {
        self.outs.iter().filter_map(|o| o.command).collect()
    }

    fn count(&self, f: impl Fn(&TickRecord) -> bool) -> usize {
        self.outs.iter().filter(|o| f(&o.record)).count()
    }

    /// The commanded record's motion check at the tick (in motion time) and at 8 and 4 ms.
    fn check(&self, label: &str) -> MotionCheck {
        let rows: Vec<Joints> = self
            .commands()
            .iter()
            .map(|c| Joints::from(c.joints))
            .collect();
        let check = motion_check(&plan().model, &rows, self.tick_ns as f64 / 1e9);
        eprintln!(
            "{label}: {} commanded ticks; at {} ms {}; {}",
            rows.len(),
            check.at_dt.cycle_ms,
            check.at_dt.line(),
            check
                .servo
                .iter()
                .map(|s| format!("at {} ms {}", s.cycle_ms, s.line()))
                .collect::<Vec<_>>()
                .join("; ")
        );
        assert!(check.within_limits, "{label}: {:?}", check.violations());
        check
    }

    /// Every command within 1e-4 m of the path at its plan position; returns the worst.
    fn assert_on_path(&self, label: &str) -> f64 {
        let plan = plan();
        let mut worst = 0.0f64;
        for c in self.commands() {
            let p = forward(&plan.model, &Joints::from(c.joints)).position;
            worst = worst.max((p - on_path(plan, c.plan_seq)).norm());
        }
        eprintln!("{label}: commanded poses within {worst:.2e} m of the path");
        assert!(worst <= 1e-4, "{label}: {worst} m off the path");
        worst
    }

    /// The job's consumed setpoints: each row once, in order, from `first`.
    fn assert_consumed_whole(&self, first: u64) {
        let consumed: Vec<u64> = self
            .outs
            .iter()
            .filter_map(|o| o.record.consumed.map(|s| s.seq))
            .collect();
        let expected: Vec<u64> = (first..plan().setpoints.len() as u64).collect();
        assert_eq!(consumed, expected);
        for o in &self.outs {
            if let Some(sp) = o.record.consumed {
                assert_eq!(sp.joints, plan().setpoints[sp.seq as usize].joints);
            }
        }
    }
}

/// The plan's own interpolant (knots before row 0 repeat it, knots past the end continue it) at
/// each command's plan position.
fn assert_commands_are_the_plan_interpolated(commands: &[Command]) {
    assert_commands_are_the_plan_interpolated_in(&plan().setpoints, commands);
}

/// Normal running: the commands are the setpoints exactly, the reserve later, every row once,
/// until the stop on the last one, where the run finishes.
#[test]
fn in_normal_running_the_commands_are_the_setpoints_a_reserve_later() {
    let mut w = World::new(64, PERIOD_NS, 100);
    let ending = w.run_to_end(2000);
    assert_eq!(ending, Ending::Finished);
    w.assert_consumed_whole(0);
    let reserve = w.core.stage().reserve();
    eprintln!(
        "reserve {} setpoints; stop from full scale: {:.3} s of plan in {:.3} s; bounds {:?}",
        reserve.setpoints, reserve.braking_distance_s, reserve.braking_time_s, reserve.bounds
    );
    // 40 ms: a stop from anywhere on a ramp from rest to full scale (about 1 s of plan at
    // most) is some 25 setpoints; plus LEAD - 1 and the slack.
    let expected =
        (reserve.ramp_braking_distance_s / DT + (LEAD - 1) as f64).ceil() as usize + RESERVE_SLACK;
    assert_eq!(reserve.setpoints, expected);
    assert!(reserve.ramp_braking_distance_s > reserve.braking_distance_s);
    // Each row is commanded exactly, once, `setpoints` ticks after it was taken.
    let taken_at: Vec<u64> = w
        .outs
        .iter()
        .filter(|o| o.record.consumed.is_some())
        .map(|o| o.record.tick)
        .collect();
    let rows = &plan().setpoints;
    let mut commanded_at = vec![None; rows.len()];
    for o in &w.outs {
        let Some(c) = o.command else { continue };
        let normal = matches!(o.record.motion, MotionState::Running | MotionState::AtEnd);
        if c.plan_seq.fract() == 0.0 && normal {
            assert_eq!(c.joints, rows[c.plan_seq as usize].joints, "{c:?}");
            commanded_at[c.plan_seq as usize].get_or_insert(o.record.tick);
        }
        let between = matches!(
            o.record.motion,
            MotionState::Filling | MotionState::Finishing
        );
        assert!(c.plan_seq.fract() == 0.0 || between, "{c:?} {:?}", o.record);
    }
    // The last rows are reached in the stop on the last one, after their turn at the feed.
    let finishing_from = w
        .outs
        .iter()
        .position(|o| o.record.motion == MotionState::Finishing)
        .expect("the end of the job is a stop") as u64;
    let at_feed = (1..rows.len())
        .take_while(|&k| commanded_at[k].is_some_and(|t| t < finishing_from))
        .count();
    assert!(
        at_feed > rows.len() - 40,
        "{at_feed} of {} at the feed",
        rows.len()
    );
    let mut delays: Vec<u64> = (1..=at_feed)
        .map(|k| commanded_at[k].expect("commanded") - taken_at[k])
        .collect();
    delays.dedup();
    // The rows of the first fill wait one tick more (the tick the motion starts takes none).
    let r = reserve.setpoints as u64;
    assert_eq!(delays, vec![r, r - 1]);
    assert_eq!(w.count(|r| r.motion.slowed() || r.motion.held()), 0);
    assert_eq!(w.count(|r| r.underrun), 0);
    let last = w.outs.last().unwrap();
    assert_eq!(last.feedback.last_executed(), Some(rows.len() as u64 - 1));
    assert_eq!(last.command.unwrap().joints, rows.last().unwrap().joints);
    w.check("normal running");
}

/// The planner paused for longer than ring and reserve hold: the motion brakes on the
/// reserve, rests on the path, resumes when the reserve is full again; every ratio at most 1,
/// every pose on the path, every row consumed once.
#[test]
fn a_stream_that_runs_dry_stops_on_the_path_within_the_limits_and_resumes() {
    let mut w = World::new(16, PERIOD_NS, 100);
    w.until_consumed(150); // mid-edge, at full feed
    w.paused = true;
    for _ in 0..120 {
        w.tick();
    }
    let paused = w.outs.len();
    w.paused = false;
    assert_eq!(w.run_to_end(3000), Ending::Finished);
    w.assert_consumed_whole(0);
    let states: Vec<MotionState> = w.outs.iter().map(|o| o.record.motion).collect();
    let first = |m: MotionState| states.iter().position(|s| *s == m);
    let braking = first(MotionState::Braking(StopReason::Dry)).expect("braked");
    let held = first(MotionState::Held(StopReason::Dry)).expect("came to rest");
    let resumed = first(MotionState::Resuming).expect("resumed");
    assert!(
        braking < held && held < paused && paused < resumed,
        "{braking} {held} {paused} {resumed}"
    );
    // It braked as late as it could: the ring and the reserve ran at full feed first.
    let underruns_before_braking = w.outs[..braking]
        .iter()
        .filter(|o| o.record.underrun)
        .count();
    assert!(underruns_before_braking >= 3, "{underruns_before_braking}");
    let reserve = w.core.stage().reserve();
    // No longer than a stop from full scale (shorter when the first missing setpoints had it
    // slowing to rebuild the reserve).
    let braking_s = (held - braking) as f64 * DT;
    assert!(
        braking_s <= reserve.braking_time_s + DT + 1e-9,
        "braked {braking_s} s, a stop from full scale takes {} s",
        reserve.braking_time_s
    );
    // At rest: the same position each held tick.
    let rest = w.outs[held].command.unwrap();
    assert!(w.outs[held..resumed]
        .iter()
        .all(|o| o.command.unwrap().joints == rest.joints));
    assert_eq!(rest.scale, 0.0);
    // Feedback: holding while stopped, executed at the rest position's setpoint.
    assert_eq!(w.outs[held].feedback.state(), Ok(ControllerState::Holding));
    assert_eq!(w.outs[held].feedback.last_executed(), Some(rest.at_seq));
    let slowed = w.count(|r| r.motion.slowed());
    let held_ticks = w.count(|r| r.motion.held());
    eprintln!(
        "dry stream: braking from tick {braking} ({:.1} s), at rest at seq {:.2} from tick {held}, resumed at tick {resumed}; {held_ticks} ticks held, {slowed} slowed, {} underruns",
        braking_s,
        rest.plan_seq,
        w.count(|r| r.underrun)
    );
    assert!(held_ticks > 10 && slowed > 20);
    w.check("dry stream");
    w.assert_on_path("dry stream");
    assert_commands_are_the_plan_interpolated(&w.commands());
}

/// One or two missing setpoints slow nothing; more than the slack holds, and the reserve
/// comes back by running slower for a while (one take per tick cannot rebuild it at the feed).
#[test]
fn a_short_gap_slows_nothing_and_a_longer_one_is_made_up_by_running_slower() {
    let mut w = World::new(1, PERIOD_NS, 100);
    w.until_consumed(120);
    w.paused = true;
    w.tick();
    w.paused = false;
    w.until_consumed(140);
    assert_eq!(w.count(|r| r.underrun), 1);
    assert_eq!(
        w.count(|r| r.motion.slowed()),
        0,
        "one missing setpoint slows nothing"
    );
    // Two more: the reserve is 3 short, beyond what it may lose at the feed.
    w.paused = true;
    w.tick();
    w.tick();
    w.paused = false;
    assert_eq!(w.run_to_end(3000), Ending::Finished);
    let recovering = w.count(|r| r.motion == MotionState::Recovering);
    assert!(recovering > 0, "the reserve was rebuilt by running slower");
    assert_eq!(w.count(|r| r.motion.held()), 0, "without a stop");
    let scale_min = w
        .outs
        .iter()
        .skip_while(|o| o.record.motion != MotionState::Running)
        .take_while(|o| o.record.motion != MotionState::Finishing)
        .filter_map(|o| o.command)
        .map(|c| c.scale)
        .fold(1.0, f64::min);
    eprintln!("short gaps: {recovering} ticks recovering, lowest scale {scale_min:.3}");
    assert!((RECOVERY_SCALE - 1e-9..1.0).contains(&scale_min));
    w.assert_consumed_whole(0);
    w.check("short gaps");
    w.assert_on_path("short gaps");
}

/// A refused setpoint mid-edge: no take after it, the motion brakes within the limits on
/// the reserve, and only at rest does the run end in the fault.
#[test]
fn a_refused_setpoint_stops_the_motion_within_the_limits_then_faults() {
    let mut w = World::new(64, PERIOD_NS, 100);
    w.until_consumed(180);
    // The next setpoint in the ring jumps J4 by 0.3 rad: too fast.
    let bad = w.ring.front_mut().unwrap();
    bad.joints[3] += 0.3;
    let bad_seq = bad.seq;
    let refused_at = w.outs.len();
    let ending = w.run_to_end(500);
    let why = w.outs[refused_at].record.rejected.expect("refused").1;
    assert!(
        matches!(why, Rejection::TooFast { joint: 3, .. }),
        "{why:?}"
    );
    assert_eq!(ending, Ending::Fault { seq: bad_seq, why });
    let reason = StopReason::Refused { seq: bad_seq, why };
    assert_eq!(
        w.outs[refused_at].record.motion,
        MotionState::Braking(reason)
    );
    let ended_at = w.outs.len() - 1;
    assert!(w.outs[refused_at..ended_at]
        .iter()
        .all(|o| o.ending.is_none() && o.record.consumed.is_none()));
    assert_eq!(w.outs[ended_at].record.motion, MotionState::Held(reason));
    assert_eq!(w.outs[ended_at].command.unwrap().scale, 0.0);
    assert!(w.outs[refused_at..]
        .iter()
        .all(|o| o.feedback.state() == Ok(ControllerState::Holding)));
    let braking_s = (ended_at - refused_at) as f64 * DT;
    eprintln!(
        "refusal of seq {bad_seq}: at rest {braking_s:.2} s later at seq {:.2}",
        w.outs[ended_at].command.unwrap().plan_seq
    );
    let rest = w.outs[ended_at].command.unwrap();
    assert!(
        rest.plan_seq < bad_seq as f64 - 2.0,
        "stopped on received setpoints"
    );
    w.check("refusal");
    w.assert_on_path("refusal");
    assert_commands_are_the_plan_interpolated(&w.commands());
}

/// The feed from 100 % to 30 % and back while running: the scale ramps within the limits,
/// nothing is lost, fewer takes than ticks while slow, and the job takes longer.
#[test]
fn a_feed_override_to_30_and_back_ramps_within_the_limits_and_loses_nothing() {
    let mut full = World::new(64, PERIOD_NS, 100);
    full.run_to_end(3000);
    let mut w = World::new(64, PERIOD_NS, 100);
    w.until_consumed(100);
    w.feed = Some(30);
    let changed_at = w.outs.len();
    for _ in 0..300 {
        w.tick();
    }
    w.feed = Some(100);
    let back_at = w.outs.len();
    assert_eq!(w.run_to_end(3000), Ending::Finished);
    w.assert_consumed_whole(0);
    let rec = |i: usize| w.outs[i].record;
    assert!(rec(changed_at).feed_changed && rec(changed_at).feed_percent == 30);
    let reached = (changed_at..back_at)
        .find(|&i| rec(i).feed_reached)
        .expect("30 % reached");
    assert!((w.outs[reached].command.unwrap().scale - 0.3).abs() < 1e-12);
    let reached_back = (back_at..w.outs.len())
        .find(|&i| rec(i).feed_reached)
        .expect("100 % reached");
    // While at 30 %: a take on about 3 ticks in 10, none an underrun.
    let takes = (reached..back_at)
        .filter(|&i| rec(i).consumed.is_some())
        .count();
    let share = takes as f64 / (back_at - reached) as f64;
    assert!((share - 0.3).abs() < 0.02, "{share}");
    assert_eq!(w.count(|r| r.underrun), 0);
    let odd: Vec<(u64, MotionState)> = w
        .outs
        .iter()
        .filter(|o| o.record.motion.slowed() || o.record.motion.held())
        .map(|o| (o.record.tick, o.record.motion))
        .collect();
    assert!(odd.is_empty(), "{odd:?}");
    eprintln!(
        "feed 100 -> 30 % in {:.2} s, back in {:.2} s; job {} ticks against {} at 100 %",
        (reached - changed_at) as f64 * DT,
        (reached_back - back_at) as f64 * DT,
        w.outs.len(),
        full.outs.len()
    );
    assert!(w.outs.len() > full.outs.len() + 150);
    w.check("feed override");
    w.assert_on_path("feed override");
    assert_commands_are_the_plan_interpolated(&w.commands());
}

/// A successor taking over mid-edge: the arm is at rest there, so the motion ramps up from 0;
/// within the limits and on the path from its first command.
#[test]
fn a_successor_starting_mid_edge_ramps_up_from_rest_on_the_path() {
    let mut w = World::from_seq(150, 64);
    assert_eq!(w.run_to_end(3000), Ending::Finished);
    w.assert_consumed_whole(150);
    let first_moving = w
        .outs
        .iter()
        .position(|o| !matches!(o.record.motion, MotionState::Idle | MotionState::Filling))
        .unwrap();
    assert_eq!(w.outs[first_moving].record.motion, MotionState::Resuming);
    assert_eq!(w.outs[first_moving].command.unwrap().scale, 0.0);
    w.check("successor");
    w.assert_on_path("successor");
}

/// SIGINT mid-edge: the tick completes, the motion brakes to rest, then the run ends.
#[test]
fn a_signal_brakes_to_rest_before_the_run_ends() {
    let mut w = World::new(64, PERIOD_NS, 100);
    w.until_consumed(150);
    let at = w.outs.len();
    assert!(w.tick_with(true).ending.is_none(), "braking first");
    let ending = w.run_to_end(500);
    assert_eq!(ending, Ending::Interrupted);
    assert_eq!(
        w.outs[at].record.motion,
        MotionState::Braking(StopReason::Interrupted)
    );
    assert_eq!(w.outs.last().unwrap().command.unwrap().scale, 0.0);
    assert!(w.outs[at + 1..].iter().all(|o| o.record.consumed.is_none()));
    w.check("signal");
}

/// [`assert_commands_are_the_plan_interpolated`] for any setpoints.
pub(super) fn assert_commands_are_the_plan_interpolated_in(
    setpoints: &[Setpoint],
    commands: &[Command],
) {
    let rows: Vec<Joints> = setpoints.iter().map(|s| Joints::from(s.joints)).collect();
    let mut reference = ServoInterpolator::new(1.0, rows[0]);
    let mut pushed = 1;
    for c in commands {
        while reference.newest() < c.plan_seq.floor() as i64 + LEAD {
            match rows.get(pushed) {
                Some(q) => reference.push(*q),
                // Past the end the stage continues the curve (and rests on the last row).
                None => reference.extrapolate(),
            }
            pushed += 1;
        }
        let q = reference.sample(c.plan_seq).unwrap().position;
        assert!(
            (q - Joints::from(c.joints)).amax() < 1e-12,
            "{}",
            c.plan_seq
        );
    }
}

#[cfg(test)]
mod fast_cruise;
#[cfg(test)]
mod local_stop;
#[cfg(test)]
mod robot_cycle;
