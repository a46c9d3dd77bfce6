//! The stop's bounds from the limits where the arm is: on the default plan of the seed's table
//! and on the real arm's at 150 mm/s, a stop from full feed mid-edge ends sooner than the
//! design's bounds would end it, and the commanded motion keeps every limit at the tick and
//! after interpolation at 8 and 4 ms.

use super::*;
use crate::kinematics::RobotModel;
use crate::motion::motion_check;

/// The ticks of the robot cycle these stops are driven at (8 ms).
const CYCLE_NS: u64 = 8_000_000;

/// The setpoints of one turn of the default job on `model`, at `feed_mm_s` if given.
fn turn(model: &RobotModel, feed_mm_s: Option<f64>) -> Vec<Setpoint> {
    let mut job = JobSpec::default();
    job.path.turns = 1;
    job.path.feed_mm_s = feed_mm_s;
    if let Some(g) = model.start_guess {
        job.initial_guess = g;
    }
    let rows: Vec<_> = Planner::new(model, job).collect();
    let total = rows.len() as u64;
    rows.iter()
        .map(|row| {
            let mut sp = setpoint_of(row, total, 0xdeb0_0023);
            sp.set_stream_start(row.row == 0);
            sp
        })
        .collect()
}

/// Runs `stage` over `setpoints` (one take a tick at most), stops it once the command passes
/// seq `at`, and ticks it to rest: the ticks the stop took and every command of the run.
fn stop_at(mut stage: CommandStage, setpoints: &[Setpoint], at: f64) -> (u64, Vec<Joints>) {
    let (mut next, mut tick, mut stopped) = (0usize, 0u64, None);
    let mut commands = Vec::new();
    for _ in 0..100_000 {
        if stage.wants() {
            if let Some(sp) = setpoints.get(next) {
                stage.take(sp);
                next += 1;
            }
        }
        let command = stage.advance(tick * CYCLE_NS);
        tick += 1;
        if let Some(c) = command {
            commands.push(Joints::from(c.joints));
            if stopped.is_none() && c.plan_seq >= at {
                assert_eq!(
                    stage.state(),
                    MotionState::Running,
                    "at full feed before the stop"
                );
                stage.stop(StopReason::Interrupted);
                stopped = Some(tick);
            }
        }
        if let Some(from) = stopped {
            if stage.state() == MotionState::Held(StopReason::Interrupted) {
                return (tick - from, commands);
            }
        }
    }
    panic!("the stop at seq {at} never came to rest");
}

fn assert_local_stop_is_shorter(label: &str, model: &RobotModel, setpoints: &[Setpoint]) {
    let design_s = CommandStage::new(model, DT, 1.0).reserve().braking_time_s;
    // Mid-edge: a third and a half of the first edge, and mid-way through the turn.
    let n = setpoints.len() as f64;
    for at in [n / 12.0, n / 8.0, n / 2.0 + n / 16.0] {
        let design = CommandStage::new(model, DT, 1.0).with_design_bounds();
        let (design_ticks, design_rows) = stop_at(design, setpoints, at);
        let (local_ticks, local_rows) = stop_at(CommandStage::new(model, DT, 1.0), setpoints, at);
        let (design_t, local_t) = (
            design_ticks as f64 * CYCLE_NS as f64 / 1e9,
            local_ticks as f64 * CYCLE_NS as f64 / 1e9,
        );
        eprintln!("{label} at seq {at:.0}: stop {local_t:.3} s (design's bounds {design_t:.3} s)");
        assert!(
            (design_t - design_s).abs() <= 2.0 * CYCLE_NS as f64 / 1e9,
            "{label}: the design's stop took {design_t} s, its bounds say {design_s} s"
        );
        assert!(
            local_t < 0.8 * design_t,
            "{label} at seq {at}: a local stop took {local_t} s, the design's {design_t} s"
        );
        for (which, rows) in [("design", &design_rows), ("local", &local_rows)] {
            let check = motion_check(model, rows, CYCLE_NS as f64 / 1e9);
            assert!(
                check.within_limits,
                "{label} at seq {at}, {which} bounds: {:?}",
                check.violations()
            );
        }
    }
}

#[test]
fn a_stop_from_full_feed_on_the_seed_table_is_shorter_with_the_local_bounds() {
    let plan = plan();
    assert_local_stop_is_shorter("seed's table", &plan.model, &plan.setpoints);
}

#[test]
fn a_stop_from_150_mm_s_on_the_real_arm_is_shorter_with_the_local_bounds() {
    let model = RobotModel::m16ib20();
    let setpoints = turn(&model, Some(150.0));
    assert_local_stop_is_shorter("M-16iB/20 at 150 mm/s", &model, &setpoints);
}
