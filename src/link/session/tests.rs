//! The session driven by scripted statuses (no driver, no sockets, no threads).

use super::*;
use crate::kinematics::RobotModel;

const CYCLE: Duration = Duration::from_millis(8);

fn limits() -> AxisLimits {
    AxisLimits::of_model(&RobotModel::m16ib())
}

/// A job of `n` positions: J1 from `start` by `amplitude` rad along a cosine, at rest at both
/// ends (slow enough for every limit).
#[derive(Clone)]
struct Ramp {
    start: Joints,
    amplitude: f64,
    n: u64,
    asked: Vec<u64>,
}

impl CycleSource for Ramp {
    fn position(&mut self, k: u64) -> CyclePosition {
        self.asked.push(k);
        let x = (k.min(self.n - 1)) as f64 / (self.n - 1) as f64;
        let mut joints = self.start;
        joints[0] += self.amplitude * (0.5 - 0.5 * (std::f64::consts::PI * x).cos());
        CyclePosition {
            joints,
            last: k + 1 >= self.n,
        }
    }
}

fn ramp(n: u64) -> Ramp {
    Ramp {
        start: Joints::from([1.0, -0.5, 0.3, 0.2, 0.5, 0.1]),
        amplitude: 0.05,
        n,
        asked: Vec::new(),
    }
}

fn status(seq: u32, deg: [f64; JOINTS], bits: u8) -> StatusView {
    StatusView {
        seq,
        bits,
        joints_deg: deg,
        time_stamp_ms: seq.wrapping_mul(8),
    }
}

const RUNNING: u8 = READY_FOR_COMMANDS | SYSRDY | IN_MOTION;

fn at_deg(q: Joints) -> [f64; JOINTS] {
    JointConvention::IDENTITY.to_controller_deg(&q)
}

/// A session whose robot stands `offset_deg` from the job's start on J2.
fn session(n: u64, offset_deg: f64, lead: u32) -> Session<Ramp> {
    let source = ramp(n);
    let mut robot = at_deg(source.start);
    robot[1] += offset_deg;
    let (s, first) = Session::new(
        JointConvention::IDENTITY,
        source,
        &status(100, robot, READY_FOR_COMMANDS | SYSRDY),
        &limits().scaled(0.1),
        limits(),
        CYCLE,
        lead,
        1,
    );
    assert!(!first.last);
    s
}

#[test]
fn the_lead_is_produced_up_front_then_one_command_per_robot_cycle() {
    let mut s = session(50, 0.0, 3);
    let mut out = Vec::new();
    let mut push = |c: Command| {
        out.push(c);
        true
    };
    assert_eq!(s.start(&mut push), SessionState::Running);
    assert_eq!(s.approach().cycles(), 0);
    let robot = at_deg(ramp(1).start);
    s.on_status(&status(101, robot, RUNNING), &mut push);
    // A lost status (102): its cycle is refilled by the driver, so two commands.
    s.on_status(&status(103, robot, RUNNING), &mut push);
    // A repeat and an older one: nothing.
    s.on_status(&status(103, robot, RUNNING), &mut push);
    s.on_status(&status(99, robot, RUNNING), &mut push);
    assert_eq!(out.len(), 3 + 1 + 2);
    let c = s.counts();
    assert_eq!((c.statuses, c.lost, c.stale, c.commands), (2, 1, 2, 6));
    // Job cycles 1.. in order, once each (0 is where the approach ends).
    assert_eq!(s.source.asked, [0, 1, 2, 3, 4, 5, 6]);
    let want = at_deg(ramp(50).position(3).joints);
    assert_eq!(out[2].deg, want);
}

#[test]
fn the_approach_comes_first_and_ends_at_the_jobs_first_position() {
    let mut s = session(400, 5.0, 2);
    let a = s.approach().cycles();
    assert!(a > 10, "{a}");
    let mut out = Vec::new();
    let mut push = |c: Command| {
        out.push(c);
        true
    };
    s.start(&mut push);
    let robot = at_deg(ramp(1).start);
    for seq in 101..101 + a as u32 + 500 {
        if s.on_status(&status(seq, robot, RUNNING), &mut push) != SessionState::Running {
            break;
        }
    }
    let first = at_deg(ramp(400).position(0).joints);
    assert_eq!(out[a as usize - 1].deg, first);
    assert_eq!(out[a as usize].deg, at_deg(ramp(400).position(1).joints));
    assert_eq!(s.counts().approach, a);
    // The approach moves J2 only, and the commanded motion is within the limits.
    assert!(out[..a as usize]
        .iter()
        .all(|c| (c.deg[0] - first[0]).abs() < 1e-12));
    let r = s.commanded_ratios();
    assert!(
        r.velocity <= 0.1 + 1e-9 && r.acceleration <= 0.1 + 1e-9 && r.jerk <= 0.1 + 1e-9,
        "{r:?}"
    );
    // Last command flagged; the session waits for the robot to execute it.
    assert!(out.last().unwrap().last);
    assert_eq!(out.iter().filter(|c| c.last).count(), 1);
    assert_eq!(s.state(), SessionState::Ending);
}

#[test]
fn the_end_is_when_the_robot_stands_still_at_the_last_position() {
    let mut s = session(10, 0.0, 2);
    let mut push = |_: Command| true;
    s.start(&mut push);
    let last = at_deg(ramp(10).position(9).joints);
    let mut seq = 101;
    while s.state() == SessionState::Running {
        s.on_status(&status(seq, last, RUNNING), &mut push);
        seq += 1;
    }
    // Still moving, then ready cleared (last-data came) but in motion, then at rest.
    assert_eq!(
        s.on_status(&status(seq, last, SYSRDY | IN_MOTION), &mut push),
        SessionState::Ending
    );
    assert_eq!(
        s.on_status(&status(seq + 1, last, SYSRDY), &mut push),
        SessionState::Finished
    );
    // At rest elsewhere: the robot did not execute the job's end.
    let mut s = session(10, 0.0, 2);
    s.start(&mut push);
    let mut seq = 101;
    while s.state() == SessionState::Running {
        s.on_status(&status(seq, last, RUNNING), &mut push);
        seq += 1;
    }
    let mut short = last;
    short[0] -= 1.0;
    assert!(matches!(
        s.on_status(&status(seq, short, SYSRDY), &mut push),
        SessionState::Stopped(StopReason::NotReady { .. })
    ));
}

#[test]
fn robot_bits_and_silence_stop_the_session_and_say_why() {
    let robot = at_deg(ramp(1).start);
    let mut push = |_: Command| true;
    let mut s = session(100, 0.0, 2);
    s.start(&mut push);
    s.on_status(&status(101, robot, RUNNING), &mut push);
    let st = s.on_status(
        &status(102, robot, READY_FOR_COMMANDS | IN_MOTION),
        &mut push,
    );
    assert_eq!(st, SessionState::Stopped(StopReason::EStop { seq: 102 }));
    assert!(st_text(st).contains("e-stop"));
    // Once stopped, nothing more is produced.
    let before = s.counts().commands;
    s.on_status(&status(103, robot, RUNNING), &mut push);
    assert_eq!(s.counts().commands, before);

    let mut s = session(100, 0.0, 2);
    s.start(&mut push);
    let st = s.on_status(&status(101, robot, SYSRDY), &mut push);
    assert_eq!(
        st,
        SessionState::Stopped(StopReason::NotReady {
            seq: 101,
            bits: SYSRDY
        })
    );
    assert!(st_text(st).contains("stopped taking commands at cycle 101"));

    let mut s = session(100, 0.0, 2);
    s.start(&mut push);
    s.on_status(&status(101, robot, RUNNING), &mut push);
    let st = s.on_silence(Duration::from_millis(120));
    assert_eq!(
        st,
        SessionState::Stopped(StopReason::Silent {
            last_seq: Some(101),
            ms: 120
        })
    );
    assert!(st_text(st).contains("no status for 120 ms after cycle 101"));
}

fn st_text(s: SessionState) -> String {
    match s {
        SessionState::Stopped(r) => r.to_string(),
        other => format!("{other:?}"),
    }
}

#[test]
fn a_full_queue_to_the_driver_stops_rather_than_drops_a_command() {
    let mut s = session(100, 0.0, 3);
    let mut room = 2;
    let mut push = |_: Command| {
        if room == 0 {
            return false;
        }
        room -= 1;
        true
    };
    let st = s.start(&mut push);
    assert_eq!(
        st,
        SessionState::Stopped(StopReason::QueueFull { command: 2 })
    );
    assert_eq!(s.counts().commands, 2);
}

#[test]
fn the_controller_convention_is_applied_to_every_command() {
    let model = RobotModel::from_toml_str(
        include_str!("../../../deploy/robots/m16ib20.toml"),
        "m16ib20.toml",
    )
    .unwrap();
    let mut source = ramp(30);
    source.start = model.start_guess.unwrap();
    let robot = model.convention.to_controller_deg(&source.start);
    let (mut s, _) = Session::new(
        model.convention,
        source.clone(),
        &status(7, robot, READY_FOR_COMMANDS | SYSRDY),
        &limits().scaled(0.1),
        limits(),
        CYCLE,
        1,
        1,
    );
    let mut out = Vec::new();
    s.start(&mut |c| {
        out.push(c);
        true
    });
    let want = model
        .convention
        .to_controller_deg(&source.position(1).joints);
    assert_eq!(out[0].deg, want);
    // FANUC's J3 is measured from the ground: j3 = q3 - q2 with q = the joints along the chain.
    let q = source.position(1).joints;
    let q2 = (q[1] + std::f64::consts::FRAC_PI_2).to_degrees();
    let q3 = (-q[2]).to_degrees();
    assert!((out[0].deg[2] - (q3 - q2)).abs() < 1e-9);
}

/// The model's joint convention (kinematics, which knows no wire) makes the very steps of
/// fanuc_ucl's `JointFormat` (`AbsRad` <-> `FanucDeg`), to the bit, on both models.
#[test]
fn the_models_convention_is_fanuc_ucls_joint_format_to_the_bit() {
    use fanuc_ucl::joints::{JointFormat, JointTemplate};
    let real = crate::kinematics::RobotModel::from_toml_str(
        include_str!("../../../deploy/robots/m16ib20.toml"),
        "m16ib20.toml",
    )
    .unwrap();
    for convention in [real.convention, JointConvention::IDENTITY] {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..1000 {
            let theta = Joints::from_fn(|_, _| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 * 12.0 - 6.0
            });
            let mut q = [0.0f64; 9];
            for i in 0..6 {
                q[i] = convention.sign[i] * (theta[i] - convention.offset[i]);
            }
            let from = if convention.j2_j3_coupled {
                JointFormat::AbsRad
            } else {
                JointFormat::FanucRad
            };
            let wire = JointFormat::FanucDeg.convert_from(from, &JointTemplate::SIX, q);
            let ours = convention.to_controller_deg(&theta);
            assert_eq!(ours, std::array::from_fn(|i| wire[i]), "{theta:?}");
            let back = from.convert_from(JointFormat::FanucDeg, &JointTemplate::SIX, wire);
            let ours_back = convention.from_controller_deg(&ours);
            let expected =
                Joints::from_fn(|i, _| convention.sign[i] * back[i] + convention.offset[i]);
            assert_eq!(ours_back, expected);
        }
    }
}

#[test]
fn the_robots_cycle_is_read_off_its_own_clock_whatever_the_arrivals() {
    let a = status(100, [0.0; JOINTS], 0);
    let b = status(120, [0.0; JOINTS], 0);
    // 20 statuses, 160 ms of the robot's clock: 8 ms, however late they came.
    assert_eq!(b.cycle_since(&a), Some(0.008));
    // A 4 ms robot's stamps across the u32 wrap.
    let c = StatusView {
        time_stamp_ms: u32::MAX - 7,
        ..a
    };
    let d = StatusView {
        seq: a.seq + 4,
        time_stamp_ms: 8,
        ..a
    };
    assert_eq!(d.cycle_since(&c), Some(0.004));
    // Stamps that stand still or run backwards say nothing: the arrivals decide.
    let still = StatusView { seq: 120, ..a };
    assert_eq!(still.cycle_since(&a), None);
    assert_eq!(a.cycle_since(&b), None);
}
