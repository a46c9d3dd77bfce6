//! A stop from a fast cruise: the braking reserve's bounds used, the limits kept.

use super::*;

/// A plan that drives J1 at 0.6 of its speed limit (a smoothstep ramp over 1.2 s: at most half
/// its acceleration and jerk limits, as the stop's bounds assume) and cruises, and the stream
/// running dry during the cruise: the plan asks no acceleration there, so what the commanded
/// motion asks is the stop's own (`q' s'`, about 0.47 x 0.6 of J1's limit at the bounds' rate),
/// within every limit, and the whole run too.
#[test]
fn a_stop_from_a_fast_cruise_uses_the_headroom_and_keeps_the_limits() {
    let model = RobotModel::m16ib();
    let vmax = model.joints[0].max_speed;
    let (v, ramp) = (0.6 * vmax, 1.2);
    // Position of the smoothstep-velocity ramp and cruise: v g(t / ramp), g = 10y^3 - 15y^4 + 6y^5.
    let q1 = |t: f64| {
        let y = (t / ramp).min(1.0);
        let ramp_part = v * ramp * (2.5 * y.powi(4) - 3.0 * y.powi(5) + y.powi(6));
        ramp_part + v * (t - ramp).max(0.0) - 2.9
    };
    let rows = 100;
    let setpoints: Vec<Setpoint> = (0..rows)
        .map(|k| {
            let mut joints = plan().setpoints[0].joints;
            joints[0] = q1(k as f64 * DT);
            let mut sp = Setpoint {
                seq: k,
                total_rows: rows,
                job_fingerprint: 0xdeb0_0003,
                joints,
                ..Setpoint::default()
            };
            sp.set_end_of_job(k == rows - 1);
            sp
        })
        .collect();
    assert!(setpoints.iter().all(|s| s.joints[0] < model.joints[0].max));
    let mut w = World::new(8, PERIOD_NS, 100);
    w.setpoints = setpoints;
    // The ramp ends at row 30; with 35 setpoints of reserve, the arm is in the cruise from here.
    w.until_consumed(72);
    w.paused = true;
    for _ in 0..200 {
        let out = w.tick();
        assert!(out.ending.is_none(), "{:?}", out.ending);
        if out.record.motion == MotionState::Held(StopReason::Dry) {
            break;
        }
    }
    let braking = w
        .outs
        .iter()
        .position(|o| matches!(o.record.motion, MotionState::Braking(_)))
        .expect("braked");
    assert_eq!(
        w.outs.last().unwrap().record.motion,
        MotionState::Held(StopReason::Dry)
    );
    assert!(
        w.outs[braking].command.unwrap().plan_seq > 31.0,
        "in the cruise"
    );
    w.check("the whole run, from a cruise at 0.6 of J1's speed limit");
    let stop: Vec<Joints> = w.outs[braking - 3..]
        .iter()
        .map(|o| Joints::from(o.command.unwrap().joints))
        .collect();
    // Only the slice's tick differences are its own: its servo interpolation would start it
    // from rest (knots before the first repeat it); the whole run's servo ratios are checked above.
    let check = motion_check(&model, &stop, DT);
    eprintln!("the stop alone: {}", check.at_dt.line());
    assert!(
        check.at_dt.within_limits(),
        "{:?}",
        check.at_dt.violations()
    );
    let accel = check.at_dt.accel.per_joint[0];
    assert!(
        (0.2..=0.5).contains(&accel),
        "the stop asks J1 for {accel:.3} of its acceleration limit"
    );
    assert_commands_are_the_plan_interpolated_in(&w.setpoints, &w.commands());
}
