//! The core ticked at a robot's cycle (8 and 4 ms) with setpoints 40 ms apart: the motion
//! between setpoints, and the end of a job as a stop on its last setpoint.

use super::*;
use crate::stream::controller_core::command::LOCAL_BOUNDS_CAP;

/// A robot's cycle as the clock: ticks 8 ms apart, setpoints 40 ms apart. A take on one tick
/// in five; a dry stream stops and resumes the same way; the commands at 8 ms within the limits.
#[test]
fn ticked_at_a_robot_cycle_the_motion_is_sampled_between_setpoints() {
    let mut w = World::new(16, 8_000_000, 100);
    w.until_consumed(150);
    w.paused = true;
    for _ in 0..600 {
        w.tick();
    }
    w.paused = false;
    assert_eq!(w.run_to_end(20_000), Ending::Finished);
    w.assert_consumed_whole(0);
    assert!(w.count(|r| r.motion.held()) > 0);
    let fractional = w
        .commands()
        .iter()
        .filter(|c| c.plan_seq.fract() != 0.0)
        .count();
    assert!(
        fractional > w.commands().len() / 2,
        "sampled between setpoints"
    );
    w.check("8 ms ticks");
    w.assert_on_path("8 ms ticks");
    assert_commands_are_the_plan_interpolated(&w.commands());
}

/// The end of a job is a stop on its last setpoint. The default job's last row is one row
/// before its closing corner, still slowing (a stream that stops dead on it is over J2's jerk
/// limit at a 4 ms cycle: 1.43 x), and a job cut off mid-edge ends at the feed. Ticked at 4 ms,
/// both come to rest exactly on their last setpoint, within the limits (the robot's hold after
/// it included), on the path, with nothing slowed or held before.
#[test]
fn the_end_of_a_job_is_a_stop_on_its_last_setpoint_at_a_4_ms_cycle() {
    let whole = plan().setpoints.len();
    for rows in [whole, 250] {
        let label = format!("end of a {rows}-row job at 4 ms");
        let mut w = World::new(16, 4_000_000, 100);
        w.setpoints.truncate(rows);
        for sp in &mut w.setpoints {
            sp.total_rows = rows as u64;
        }
        w.setpoints[rows - 1].set_end_of_job(true);
        assert_eq!(w.run_to_end(40_000), Ending::Finished, "{label}");
        let last = w.outs.last().unwrap();
        assert_eq!(last.feedback.last_executed(), Some(rows as u64 - 1));
        let end = last.command.unwrap();
        assert_eq!(end.joints, w.setpoints[rows - 1].joints, "{label}");
        assert_eq!(
            (end.scale, end.plan_seq),
            (0.0, (rows - 1) as f64),
            "{label}"
        );
        let finishing = w.count(|r| r.motion == MotionState::Finishing);
        // The quickest stop the local bounds allow (LOCAL_BOUNDS_CAP x the design's rate).
        let quickest_s = w.core.stage().reserve().braking_time_s / LOCAL_BOUNDS_CAP;
        let stop_ticks = (quickest_s / 0.004) as usize;
        assert!(
            finishing >= stop_ticks / 2,
            "{label}: {finishing} ticks finishing"
        );
        assert_eq!(w.count(|r| r.motion.slowed() || r.motion.held()), 0);
        w.check(&label);
        let mut held: Vec<Joints> = w
            .commands()
            .iter()
            .map(|c| Joints::from(c.joints))
            .collect();
        held.extend([Joints::from(end.joints); 3]);
        let with_hold = motion_check(&plan().model, &held, 0.004);
        assert!(
            with_hold.within_limits,
            "{label}: {:?}",
            with_hold.violations()
        );
        eprintln!(
            "{label}: {finishing} ticks finishing; with the hold {}",
            with_hold.at_dt.line()
        );
        w.assert_on_path(&label);
    }
}
