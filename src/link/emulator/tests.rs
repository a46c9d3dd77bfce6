//! The emulator's rules, driven by scripted datagrams and cycles (no sockets).

use super::*;
use fanuc_ucl::joints::{JointFormat, JointTemplate};
use fanuc_ucl::stmo::proto::{
    MotionCommandPacket, StartPacket, StopPacket, ThresholdTableRequestPacket,
    VersionNumberRequestPacket,
};

fn client() -> SocketAddr {
    "127.0.0.1:57001".parse().unwrap()
}

fn stranger() -> SocketAddr {
    "127.0.0.1:57002".parse().unwrap()
}

fn encode(packet: TxPackets) -> Vec<u8> {
    let mut buf = [0u8; 512];
    let n = packet.encode_into(PROTOCOL_VERSION, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// A joint command for `seq` at `deg`, encoded by fanuc_ucl; the sequence number (which only
/// its driver may set) is written into the body's first field, as its driver stamps it.
fn command(seq: u32, deg: [f64; JOINTS], last: bool) -> Vec<u8> {
    let mut pkt =
        MotionCommandPacket::try_from_joints(JointFormat::FanucDeg, JointTemplate::SIX, deg)
            .unwrap();
    pkt.set_last_command(last);
    let mut bytes = encode(TxPackets::MotionCommand(pkt));
    bytes[8..12].copy_from_slice(&seq.to_be_bytes());
    match TxPackets::decode_from(&bytes) {
        Some(TxPackets::MotionCommand(back)) => assert_eq!(back.seq(), seq),
        other => panic!("{other:?}"),
    }
    bytes
}

fn config(start_move: u32) -> EmulatorConfig {
    EmulatorConfig {
        cycle: Duration::from_millis(8),
        start_move,
        drops: Vec::new(),
        start_deg: [10.0, -20.0, 30.0, 0.0, 40.0, 0.0],
        estop_at: None,
    }
}

fn emulator(start_move: u32) -> Emulator {
    Emulator::new(RobotModel::m16ib(), config(start_move)).unwrap()
}

fn started(start_move: u32) -> Emulator {
    let mut e = emulator(start_move);
    assert!(e
        .on_datagram(client(), &encode(TxPackets::Start(StartPacket {})))
        .is_none());
    e
}

fn status(e: &mut Emulator) -> RobotStatusPacket {
    match e.on_cycle() {
        Some((to, RxPackets::RobotStatus(s))) => {
            assert_eq!(to, client());
            s
        }
        other => panic!("expected a status, got {other:?}"),
    }
}

fn codes(e: &Emulator) -> Vec<&'static str> {
    e.report().faults.iter().map(|f| f.code).collect()
}

/// A smooth move of J1 by `amplitude` deg over `cycles`, at rest at both ends (cosine ramp).
fn smooth(start: [f64; JOINTS], amplitude: f64, cycles: u32) -> Vec<[f64; JOINTS]> {
    (1..=cycles)
        .map(|k| {
            let s = 0.5 - 0.5 * (std::f64::consts::PI * k as f64 / cycles as f64).cos();
            let mut p = start;
            p[0] += amplitude * s;
            p
        })
        .collect()
}

/// Answers each status with the next position, the last flagged last-data; returns statuses.
fn stream(e: &mut Emulator, positions: &[[f64; JOINTS]]) -> Vec<RobotStatusPacket> {
    let mut seen = Vec::new();
    for (i, p) in positions.iter().enumerate() {
        let s = status(e);
        e.on_datagram(client(), &command(s.seq, *p, i + 1 == positions.len()));
        seen.push(s);
    }
    for _ in 0..12 {
        if let Some((_, RxPackets::RobotStatus(s))) = e.on_cycle() {
            seen.push(s);
        }
    }
    seen
}

#[test]
fn a_session_starts_with_a_start_packet_and_a_status_every_cycle() {
    let mut e = emulator(1);
    assert!(e.on_cycle().is_none(), "no status before a start");
    e.on_datagram(client(), &encode(TxPackets::Start(StartPacket {})));
    let s1 = status(&mut e);
    let s2 = status(&mut e);
    assert_eq!((s1.seq, s2.seq), (1, 2));
    assert_eq!(s1.status, READY_FOR_COMMANDS | SYSRDY);
    let joints = s1.joints(JointFormat::FanucDeg, JointTemplate::SIX);
    assert_eq!(&joints[..JOINTS], &[10.0, -20.0, 30.0, 0.0, 40.0, 0.0]);
    assert_eq!(e.report().cycles, 2);
    assert_eq!(e.report().client.as_deref(), Some("127.0.0.1:57001"));
}

#[test]
fn version_and_limit_tables_are_answered_from_the_model() {
    let mut e = started(1);
    match e.on_datagram(
        client(),
        &encode(TxPackets::VersionNumberRequest(
            VersionNumberRequestPacket {},
        )),
    ) {
        Some(RxPackets::VersionNumberResponse(v)) => assert_eq!(v.version, PROTOCOL_VERSION),
        other => panic!("{other:?}"),
    }
    let model = RobotModel::m16ib();
    for axis in 1..=6u32 {
        for kind in 0..3u32 {
            let req = ThresholdTableRequestPacket {
                axis_number: axis,
                limit_type: kind,
            };
            let Some(RxPackets::ThresholdTableResponse(t)) =
                e.on_datagram(client(), &encode(TxPackets::ThresholdTableRequest(req)))
            else {
                panic!("no table for axis {axis} type {kind}");
            };
            let j = &model.joints[axis as usize - 1];
            let want = [j.max_speed, j.max_accel, j.max_jerk][kind as usize].to_degrees();
            assert_eq!((t.axis_number, t.limit_type), (axis, kind));
            assert!(t.no_payload.iter().all(|v| (*v as f64 - want).abs() < 1e-3));
            assert_eq!(t.no_payload, t.max_payload);
        }
    }
    let bad = ThresholdTableRequestPacket {
        axis_number: 7,
        limit_type: 0,
    };
    assert!(e
        .on_datagram(client(), &encode(TxPackets::ThresholdTableRequest(bad)))
        .is_none());
    assert_eq!(e.report().limit_table_requests, 18);
    assert_eq!(e.report().unexpected_packets, 1);
}

#[test]
fn packets_from_another_address_are_ignored_and_counted() {
    let mut e = started(1);
    let s = status(&mut e);
    let home = e.position_deg();
    // A stranger sends a start, a stop and a command for the announced cycle.
    e.on_datagram(stranger(), &encode(TxPackets::Start(StartPacket {})));
    e.on_datagram(stranger(), &encode(TxPackets::Stop(StopPacket {})));
    e.on_datagram(stranger(), &command(s.seq, home, false));
    assert_eq!(e.report().foreign_packets, 3);
    assert_eq!(e.report().commands, 0);
    assert!(!e.ended());
    assert_eq!(e.client(), Some(client()));
    // Garbage from the client is counted apart.
    e.on_datagram(client(), &[1, 2, 3]);
    assert_eq!(e.report().unexpected_packets, 1);
}

#[test]
fn a_smooth_stream_moves_after_start_move_commands_and_finishes() {
    let mut e = started(3);
    let home = e.position_deg();
    let path = smooth(home, 2.0, 100);
    let seen = stream(&mut e, &path);
    assert_eq!(codes(&e), Vec::<&str>::new());
    let r = e.report();
    assert!(r.finished);
    assert_eq!(r.commands, 100);
    assert_eq!(r.executed, 100);
    assert_eq!(r.max_queue_depth, 3);
    assert!(r.max_ratio.velocity > 0.0 && r.max_ratio.velocity < 1.0);
    // The first two statuses are before the robot moves; the arm starts on the third cycle
    // after the first command, then follows one command per cycle.
    assert_eq!(seen[0].status & IN_MOTION, 0);
    assert!(seen[3].status & IN_MOTION != 0);
    let j1 = |s: &RobotStatusPacket| s.joints(JointFormat::FanucDeg, JointTemplate::SIX)[0] as f64;
    assert_eq!(j1(&seen[2]), home[0]);
    assert!((j1(&seen[3]) - path[0][0]).abs() < 1e-5);
    assert!((j1(&seen[50]) - path[47][0]).abs() < 1e-4);
    // After last-data the ready bit drops and the arm rests at the end.
    let last = seen.last().unwrap();
    assert_eq!(last.status & READY_FOR_COMMANDS, 0);
    assert!((j1(last) - path[99][0]).abs() < 1e-4);
    assert_eq!(e.record().len(), 100);
    let end = RobotModel::m16ib()
        .convention
        .from_controller_deg(&path[99]);
    assert!((e.record()[99] - end).norm() < 1e-12);
}

#[test]
fn sequence_faults_name_the_rule() {
    // Answered twice.
    let mut e = started(2);
    let home = e.position_deg();
    let s = status(&mut e);
    e.on_datagram(client(), &command(s.seq, home, false));
    e.on_datagram(client(), &command(s.seq, home, false));
    assert_eq!(codes(&e), ["SEQ-TWICE"]);
    // Never announced.
    let mut e = started(2);
    let s = status(&mut e);
    e.on_datagram(client(), &command(s.seq + 1, home, false));
    assert_eq!(codes(&e), ["SEQ-UNANNOUNCED"]);
    assert_eq!(e.report().faults[0].cycle, 1);
    // A skipped cycle.
    let mut e = started(2);
    let a = status(&mut e);
    e.on_datagram(client(), &command(a.seq, home, false));
    status(&mut e);
    let c = status(&mut e);
    e.on_datagram(client(), &command(c.seq, home, false));
    assert_eq!(codes(&e), ["MOTN-603"]);
    assert!(
        e.report().faults[0].detail.contains("cycles 2..=2"),
        "{:?}",
        e.report()
    );
    // After a fault the robot stops taking commands and says so in its status bits.
    let s = status(&mut e);
    assert_eq!(s.status & READY_FOR_COMMANDS, 0);
    e.on_datagram(client(), &command(s.seq, home, false));
    assert_eq!(e.report().commands_after_end, 1);
}

#[test]
fn a_client_that_stops_answering_faults_the_robot() {
    // START_MOVE 5: the queue absorbs 5 cycles; the oldest unanswered cycle then faults.
    let mut e = started(5);
    let home = e.position_deg();
    for _ in 0..10 {
        let s = status(&mut e);
        e.on_datagram(client(), &command(s.seq, home, false));
    }
    for _ in 0..7 {
        e.on_cycle();
    }
    let c = codes(&e);
    assert!(c.contains(&"MOTN-603") || c.contains(&"QUEUE-DRY"), "{c:?}");
    assert!(
        e.report().faults.iter().all(|f| f.cycle >= 15),
        "{:?}",
        e.report().faults
    );
}

#[test]
fn a_dry_queue_is_a_fault() {
    // START_MOVE 1: one lost answer and the moving robot has nothing to execute.
    let mut e = started(1);
    let home = e.position_deg();
    let s = status(&mut e);
    e.on_datagram(client(), &command(s.seq, home, false));
    status(&mut e); // executes seq 1; the client does not answer seq 2
    e.on_cycle();
    assert_eq!(codes(&e), ["QUEUE-DRY"]);
}

#[test]
fn limits_faults_carry_their_motn_codes() {
    let home = emulator(1).position_deg();
    let model = RobotModel::m16ib();
    let vmax = model.joints[0].max_speed.to_degrees();
    let dt = 0.008;
    // A jump of 5 x what the speed limit allows in one cycle.
    let mut jump = home;
    jump[0] += 5.0 * vmax * dt;
    let mut e = started(1);
    stream(&mut e, &[jump]);
    assert_eq!(codes(&e), ["MOTN-625"]);
    // Constant speed at 1.5 x the limit after a gentle start: velocity, and the ramp's jerk.
    let mut e = started(1);
    let path: Vec<_> = (1..=40)
        .map(|k| {
            let mut p = home;
            p[0] += 1.5 * vmax * dt * k as f64;
            p
        })
        .collect();
    stream(&mut e, &path);
    assert!(codes(&e).contains(&"MOTN-609"), "{:?}", e.report().faults);
    // A slow move whose speed steps: acceleration and jerk over, velocity within.
    let mut e = started(1);
    let path: Vec<_> = (1..=5)
        .map(|k| {
            let mut p = home;
            p[0] += 0.5 * vmax * dt * k as f64;
            p
        })
        .collect();
    stream(&mut e, &path);
    let c = codes(&e);
    assert!(c.contains(&"MOTN-610") && c.contains(&"MOTN-611"), "{c:?}");
    assert!(!c.contains(&"MOTN-609"), "{c:?}");
    assert!(
        e.report().faults[0].detail.contains("J1"),
        "{:?}",
        e.report().faults
    );
}

#[test]
fn a_position_outside_the_joint_limits_is_a_stroke_fault() {
    let model = RobotModel::m16ib();
    let mut cfg = config(1);
    cfg.start_deg[4] = model.joints[4].max.to_degrees() - 0.0001;
    let mut e = Emulator::new(model.clone(), cfg).unwrap();
    e.on_datagram(client(), &encode(TxPackets::Start(StartPacket {})));
    let mut p = e.position_deg();
    p[4] += 0.0002;
    stream(&mut e, &[p]);
    assert_eq!(codes(&e), ["MOTN-017"]);
    // And a start position outside them is refused up front.
    let mut cfg = config(1);
    cfg.start_deg[4] = 180.0;
    let err = Emulator::new(model, cfg).err().unwrap();
    assert!(err.contains("outside the limits"), "{err}");
}

#[test]
fn dropped_statuses_are_announced_but_not_sent() {
    let mut cfg = config(1);
    cfg.drops = vec![DropRule::Every(4), DropRule::Burst { from: 6, count: 2 }];
    let mut e = Emulator::new(RobotModel::m16ib(), cfg).unwrap();
    e.on_datagram(client(), &encode(TxPackets::Start(StartPacket {})));
    let sent: Vec<u32> = (0..9)
        .filter_map(|_| match e.on_cycle() {
            Some((_, RxPackets::RobotStatus(s))) => Some(s.seq),
            _ => None,
        })
        .collect();
    assert_eq!(sent, [1, 2, 3, 5, 9]);
    assert_eq!(e.report().statuses_dropped, 4);
    assert_eq!(e.report().cycles, 9);
    assert_eq!(
        DropRule::parse("200:4"),
        Ok(DropRule::Burst {
            from: 200,
            count: 4
        })
    );
    assert_eq!(DropRule::parse("37"), Ok(DropRule::Every(37)));
    for bad in ["0", "x", "3:", ":4", "3:0", "-1"] {
        let e = DropRule::parse(bad).unwrap_err();
        assert!(e.contains("EVERY") && e.contains(bad), "{e}");
    }
}

#[test]
fn an_estop_clears_sysrdy_and_ready_and_holds_the_arm() {
    let mut cfg = config(1);
    cfg.estop_at = Some(4);
    let mut e = Emulator::new(RobotModel::m16ib(), cfg).unwrap();
    e.on_datagram(client(), &encode(TxPackets::Start(StartPacket {})));
    let home = e.position_deg();
    let path = smooth(home, 1.0, 100);
    let seen = stream(&mut e, &path);
    assert_eq!(
        seen[2].status & (SYSRDY | READY_FOR_COMMANDS),
        SYSRDY | READY_FOR_COMMANDS
    );
    assert_eq!(seen[3].status & (SYSRDY | READY_FOR_COMMANDS), 0);
    assert_eq!(e.report().estop_cycle, Some(4));
    assert!(!e.report().finished);
    assert!(e.report().faults.is_empty(), "{:?}", e.report().faults);
    assert!(e.report().commands_after_end > 0);
}

#[test]
fn a_stop_packet_ends_the_session() {
    let mut e = started(1);
    status(&mut e);
    e.on_datagram(client(), &encode(TxPackets::Stop(StopPacket {})));
    assert!(e.ended());
    assert!(e.on_cycle().is_none());
    assert_eq!(e.report().ending, "the client sent a stop packet");
}

#[test]
fn a_cartesian_command_is_refused() {
    use fanuc_ucl::stmo::proto::PoseData;
    let mut e = started(1);
    let s = status(&mut e);
    let pose = PoseData::new(1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut bytes = encode(TxPackets::MotionCommand(
        MotionCommandPacket::from_pose(pose).unwrap(),
    ));
    bytes[8..12].copy_from_slice(&s.seq.to_be_bytes());
    e.on_datagram(client(), &bytes);
    assert_eq!(codes(&e), ["CARTESIAN"]);
}
