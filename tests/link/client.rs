//! The Stream Motion link client (`deburr::link::client`, over fanuc_ucl's driver) against the
//! robot emulator as a real `deburr robot-sim` process, over real UDP on loopback: a job
//! streamed to its end at 8 and 4 ms, with the seed model and the real M-16iB/20; lost statuses;
//! a second sender; an emulator killed mid-stream; an e-stop; and the refusals before anything
//! moves (too fast for the robot's tables, too far to approach, no robot).

use crate::common;

use common::stmo::{RobotSim, WaypointJob};
use deburr::job::{JobSpec, Planner};
use deburr::kinematics::{Joints, RobotModel};
use deburr::link::{LinkError, LinkOptions, LinkOutcome, RobotLink};
use deburr::link::{SessionState, StopReason};
use fanuc_ucl::stmo::proto::{RobotStatusPacket, RxPackets};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

const M16IB20: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");

fn m16ib20() -> RobotModel {
    RobotModel::from_toml_str(&std::fs::read_to_string(M16IB20).unwrap(), M16IB20).unwrap()
}

/// The default job's corners (each edge's first row, and row 0 again) as waypoints of a test job:
/// the real plan's joint angles, joined by jerk-limited joint moves (not on the path between
/// them: until the servo-rate interpolator lands, this is what the link streams).
fn corner_waypoints(model: &RobotModel) -> Vec<Joints> {
    let job = JobSpec {
        initial_guess: model
            .start_guess
            .unwrap_or(JobSpec::default().initial_guess),
        ..JobSpec::default()
    };
    let planner = Planner::new(model, job);
    let path = planner.job().path;
    let rows: Vec<Joints> = planner
        .take(path.rows_per_turn() as usize)
        .map(|r| r.outcome.joints)
        .collect();
    let corner = |e: u32| rows[path.edge_first_row(e) as usize];
    vec![corner(0), corner(1), corner(2), corner(3), rows[0]]
}

/// The controller's degrees of DH angles `q`, as `--start-deg` takes them.
fn start_deg(model: &RobotModel, q: &Joints, offset: [f64; 6]) -> String {
    let d = model.convention.to_controller_deg(q);
    (0..6)
        .map(|i| format!("{}", d[i] + offset[i]))
        .collect::<Vec<_>>()
        .join(",")
}

/// The link's options for `sim`, SCHED_FIFO asked as for the emulator.
fn options(sim: &RobotSim, start_move: u8) -> LinkOptions {
    LinkOptions {
        start_move,
        rt_priority: Some(common::stmo::RT_PRIORITY.parse().unwrap()),
        ..LinkOptions::new(sim.addr)
    }
}

/// Connects, checks the fit, streams `job` to its end.
fn stream(model: &RobotModel, options: LinkOptions, job: WaypointJob) -> LinkOutcome {
    let link = RobotLink::connect(model, options).expect("connect");
    let fit = link
        .check_fit(job.rows.iter().copied())
        .expect("the job fits");
    assert!(fit.max_ratio.jerk <= 1.0);
    link.run(job).expect("run")
}

/// The emulator's end: its report (checked to exist) and record.
fn finish(sim: RobotSim) -> common::stmo::SimEnd {
    let end = sim.finish(Duration::from_secs(10));
    assert!(end.report.is_object(), "{}", common::text(&end.output));
    end
}

/// Every property of a clean run, on both sides.
fn assert_clean(outcome: &LinkOutcome, report: &serde_json::Value, job: &WaypointJob) {
    let r = &outcome.report;
    assert!(outcome.finished(), "{}: {report:#}\n{r:#?}", r.ending);
    assert_eq!(report["faults"], serde_json::json!([]), "{report:#}");
    assert_eq!(report["finished"], true);
    // Every command the session produced was executed, once, in order.
    assert_eq!(
        report["commands"].as_u64().unwrap(),
        r.commands,
        "{report:#}"
    );
    assert_eq!(report["executed"].as_u64().unwrap(), r.commands);
    assert_eq!(r.commands, r.approach_cycles + job.cycles() as u64 - 1);
    for what in ["velocity", "acceleration", "jerk"] {
        let v = report["max_ratio"][what].as_f64().unwrap();
        assert!(v <= 1.0, "{what} {v}: {report:#}");
    }
    assert!(r.commanded_max_ratio.jerk <= 1.0);
    assert_eq!(r.driver.mid_stream_fillers, 0);
    assert_eq!(r.tick_allocations, Some(0), "the tick allocated");
    // One turnaround per command whose status arrived; the refills of lost cycles have none.
    assert_eq!(
        r.turnaround_ns.count,
        r.commands_sent - r.driver.lost_statuses,
        "{r:#?}"
    );
    assert_eq!(r.commands_sent, r.commands);
}

fn run_clean(model_file: Option<&str>, cycle_ms: &str, start_move: u8, drops: &[&str]) {
    // Streaming at 4-8 ms is judged by the robot: one stream at a time on two cores.
    let _serial = common::serial();
    let model = match model_file {
        Some(_) => m16ib20(),
        None => RobotModel::m16ib(),
    };
    let waypoints = corner_waypoints(&model);
    let cycle = cycle_ms.parse::<f64>().unwrap() / 1000.0;
    let job = WaypointJob::new(&model, &waypoints, 0.5, cycle);
    let start = start_deg(&model, &waypoints[0], [2.0, -1.5, 1.0, 3.0, -2.0, 4.0]);
    let sm = start_move.to_string();
    let mut args = vec![
        "--cycle-ms",
        cycle_ms,
        "--start-move",
        &sm,
        "--start-deg",
        &start,
    ];
    // No model named: the seed's table, which the job was planned with.
    args.extend(["--robot", model_file.unwrap_or("seed")]);
    for d in drops {
        args.extend(["--drop-status", d]);
    }
    let sim = RobotSim::start(&args);
    let outcome = stream(&model, options(&sim, start_move), job.clone());
    let end = finish(sim);
    let report = end.report;
    assert_clean(&outcome, &report, &job);
    let record = end.record.expect("the emulator wrote its record");
    assert_eq!(record.dt, cycle);
    let rows = record.rows;
    assert_eq!(rows.len() as u64, outcome.report.commands);
    let last = rows.last().unwrap();
    assert!((last - job.rows.last().unwrap()).norm() < 3e-9);
    // The job's part of the record is the job, row for row (controller degrees and back).
    let a = outcome.report.approach_cycles as usize;
    for (k, row) in rows[a..].iter().enumerate() {
        // The .trj keeps nine decimals.
        assert!((row - job.rows[k + 1]).norm() < 3e-9, "job cycle {}", k + 1);
    }
    if !drops.is_empty() {
        let dropped = report["statuses_dropped"].as_u64().unwrap();
        println!(
            "dropped by the emulator {dropped}, lost: the session {}, the driver {}; refills {}",
            outcome.report.statuses_lost,
            outcome.report.driver.lost_statuses,
            outcome.report.driver.catchup_commands
        );
        // The statuses were left unsent, and the link noticed (lost statuses, lost cycles
        // refilled) and went on: no fault, every command executed once (above). How many of
        // each is timing: a host that runs the link late makes it count more lost (statuses the
        // emulator sent) and refill more (it answers only the newest status), a drop after the
        // job's last command needs no refill: reported, not matched.
        assert!(dropped > 0);
        assert!(outcome.report.statuses_lost > 0, "{report:#}");
        assert!(outcome.report.driver.catchup_commands > 0, "{report:#}");
    }
    println!(
        "{cycle_ms} ms START_MOVE {start_move}: {} commands ({} approach), turnaround {:?}",
        outcome.report.commands, outcome.report.approach_cycles, outcome.report.turnaround_ns
    );
}

#[test]
fn a_job_streams_to_its_end_at_8_ms() {
    run_clean(None, "8", 3, &[]);
}

#[test]
fn a_job_streams_to_its_end_at_4_ms() {
    // START_MOVE 5: 20 ms of queue at 4 ms, as 3 at 8 ms (tests/link/controller.rs says why).
    run_clean(None, "4", 5, &[]);
}

#[test]
fn the_real_m16ib20_streams_to_its_end_in_its_own_convention() {
    run_clean(Some(M16IB20), "8", 3, &[]);
}

#[test]
fn lost_statuses_single_and_in_bursts_up_to_4_do_not_fault_with_start_move_5() {
    run_clean(
        None,
        "8",
        5,
        &["97", "150:2", "300:3", "450:4", "600:4", "777:1"],
    );
}

#[test]
fn a_second_sender_on_loopback_is_ignored_and_counted() {
    // Streaming at 4-8 ms is judged by the robot: one stream at a time on two cores.
    let _serial = common::serial();
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    let job = WaypointJob::new(&model, &waypoints, 0.5, 0.008);
    let start = start_deg(&model, &waypoints[0], [0.0; 6]);
    let sim = RobotSim::start(&["--start-deg", &start, "--start-move", "3"]);
    let addr = sim.addr;
    let link = RobotLink::connect(&model, options(&sim, 3)).unwrap();
    let client = sim.client();
    // Another process's socket on loopback: well-formed statuses to the client's port, and
    // well-formed statuses to the emulator, every 2 ms while the job runs.
    let stop = Arc::new(AtomicBool::new(false));
    let intruder = common::stmo::foreign_sender(client, addr, Arc::clone(&stop));
    let outcome = link.run(job.clone()).unwrap();
    stop.store(true, Ordering::Relaxed);
    let sent = intruder.join().unwrap();
    let report = finish(sim).report;
    assert_clean(&outcome, &report, &job);
    // The emulator counted the intruder's packets and ignored them; the client's socket never
    // let them through: its driver saw no stale status, and none of the intruder's (seq
    // 1000001 on) was answered, or the robot would have faulted (a sequence never announced;
    // no fault, above). Lost statuses are reported, not asserted: a host that runs the link late
    // makes its driver count some the emulator sent.
    let foreign = report["foreign_packets"].as_u64().unwrap();
    println!(
        "intruder: {sent} sent, {foreign} counted by the emulator; lost: the session {}, the driver {}",
        outcome.report.statuses_lost, outcome.report.driver.lost_statuses
    );
    assert!(foreign > 0 && foreign <= sent, "{foreign} of {sent}");
    assert_eq!(outcome.report.statuses_stale, 0);
    assert_eq!(outcome.report.driver.stale_statuses, 0);
}

#[test]
fn an_emulator_killed_mid_stream_ends_the_link_with_a_clear_reason() {
    // Streaming at 4-8 ms is judged by the robot: one stream at a time on two cores.
    let _serial = common::serial();
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    let job = WaypointJob::new(&model, &waypoints, 0.5, 0.008);
    let start = start_deg(&model, &waypoints[0], [0.0; 6]);
    // START_MOVE 3, as the other streams here: with 1, one host stall of a cycle runs the
    // robot's queue dry and it faults (not ready) before the kill this test is about.
    let sim = RobotSim::start(&["--start-deg", &start, "--start-move", "3"]);
    let link = RobotLink::connect(&model, options(&sim, 3)).unwrap();
    let (asked, half) = (Arc::clone(&job.asked), job.cycles() as u64 / 2);
    let runner = std::thread::spawn(move || {
        let outcome = link.run(job).unwrap();
        (outcome, Instant::now())
    });
    // Mid-stream: once the link has asked for the job's middle cycle.
    let mid = common::poll_until(Duration::from_secs(60), || {
        (asked.load(Ordering::Relaxed) >= half).then_some(())
    });
    assert!(mid.is_some(), "the stream never reached cycle {half}");
    sim.signal(libc::SIGKILL);
    let killed = Instant::now();
    let (outcome, ended) = runner.join().unwrap();
    let took = ended.duration_since(killed);
    println!(
        "the link ended {took:?} after the emulator was killed: {}",
        outcome.report.ending
    );
    assert!(!outcome.finished());
    assert!(
        matches!(
            outcome.state,
            SessionState::Stopped(StopReason::Silent { last_seq: Some(_), ms }) if ms >= 100
        ),
        "{:?}",
        outcome.state
    );
    assert!(
        outcome.report.ending.contains("the robot went silent"),
        "{}",
        outcome.report.ending
    );
    drop(sim);
}

#[test]
fn an_estop_stops_the_link_and_says_so() {
    // Streaming at 4-8 ms is judged by the robot: one stream at a time on two cores.
    let _serial = common::serial();
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    let job = WaypointJob::new(&model, &waypoints, 0.5, 0.008);
    let start = start_deg(&model, &waypoints[0], [0.0; 6]);
    let sim = RobotSim::start(&[
        "--start-deg",
        &start,
        "--estop-at",
        "150",
        "--start-move",
        "3",
    ]);
    let link = RobotLink::connect(&model, options(&sim, 3)).unwrap();
    let outcome = link.run(job).unwrap();
    assert!(
        matches!(
            outcome.state,
            SessionState::Stopped(StopReason::EStop { seq: 150 })
        ),
        "{:?}",
        outcome.state
    );
    assert!(
        outcome.report.ending.contains("e-stop"),
        "{}",
        outcome.report.ending
    );
    let report = finish(sim).report;
    assert_eq!(report["estop_cycle"], 150);
    assert_eq!(report["faults"], serde_json::json!([]), "{report:#}");
}

#[test]
fn a_job_too_fast_for_the_robots_tables_is_refused_before_anything_moves() {
    // The robot's J1 acceleration table is a fifth of the model's.
    let dir = tempfile::tempdir().unwrap();
    let slow = dir.path().join("slow.toml");
    let text = deburr::kinematics::M16IB_TOML.replacen(
        "max_accel_deg_s2 = 330.0",
        "max_accel_deg_s2 = 66.0",
        1,
    );
    std::fs::write(&slow, text).unwrap();
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    let job = WaypointJob::new(&model, &waypoints, 0.5, 0.008);
    let start = start_deg(&model, &waypoints[0], [0.0; 6]);
    let sim = RobotSim::start(&["--start-deg", &start, "--robot", slow.to_str().unwrap()]);
    let link = RobotLink::connect(&model, options(&sim, 1)).unwrap();
    assert_eq!(link.robot_limits().acceleration[0], 66.0);
    assert_eq!(link.limits().acceleration[0], 66.0);
    let err = link.check_fit(job.rows.iter().copied()).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, LinkError::TooFast(_)));
    assert!(
        text.contains("J1 acceleration") && text.contains("robot's table 66.0, model 330.0"),
        "{text}"
    );
    assert!(text.contains("nothing was commanded"), "{text}");
    link.close();
    let report = finish(sim).report;
    assert_eq!(report["commands"], 0, "{report:#}");
    assert_eq!(report["limit_table_requests"], 18);
    assert_eq!(report["faults"], serde_json::json!([]));
}

#[test]
fn an_approach_longer_than_allowed_is_refused_naming_each_joint() {
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    let job = WaypointJob::new(&model, &waypoints, 0.5, 0.008);
    let start = start_deg(&model, &waypoints[0], [0.5, 12.0, 0.0, -7.0, 0.0, 0.0]);
    let sim = RobotSim::start(&["--start-deg", &start]);
    let link = RobotLink::connect(
        &model,
        LinkOptions {
            max_approach_deg: Some(5.0),
            ..options(&sim, 1)
        },
    )
    .unwrap();
    let err = link.run(job).err().expect("refused");
    let text = err.to_string();
    assert!(matches!(err, LinkError::TooFar { .. }), "{text}");
    assert!(text.contains("J2 12.000 deg (too far)"), "{text}");
    assert!(text.contains("J4 7.000 deg (too far)"), "{text}");
    assert!(text.contains("J1 0.500 deg,"), "{text}");
    let report = finish(sim).report;
    assert_eq!(report["commands"], 0, "{report:#}");
}

#[test]
fn no_robot_at_the_address_is_a_clear_error() {
    let addr = common::stmo::free_robot_address();
    let started = Instant::now();
    let err = RobotLink::connect(
        &RobotModel::m16ib(),
        LinkOptions {
            connect_timeout: Duration::from_millis(300),
            ..LinkOptions::new(addr)
        },
    )
    .err()
    .expect("no robot");
    assert!(matches!(err, LinkError::NoRobot { .. }), "{err}");
    assert!(err.to_string().contains(&format!("{addr}:60015")), "{err}");
    assert!(started.elapsed() < Duration::from_secs(10));
}

#[test]
fn a_held_job_is_answered_every_cycle_with_the_held_position() {
    // Streaming at 4-8 ms is judged by the robot: one stream at a time on two cores.
    let _serial = common::serial();
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    // Half a second at rest at each corner: the link keeps commanding the held position.
    let job = WaypointJob::holding(&model, &waypoints, 0.5, 0.008, 60);
    let start = start_deg(&model, &waypoints[0], [0.0; 6]);
    let sim = RobotSim::start(&["--start-deg", &start, "--start-move", "3"]);
    let outcome = stream(&model, options(&sim, 3), job.clone());
    let end = finish(sim);
    assert_clean(&outcome, &end.report, &job);
    let rows = end.record.unwrap().rows;
    let a = outcome.report.approach_cycles as usize;
    let held = rows[a..]
        .windows(2)
        .filter(|w| (w[0] - w[1]).norm() == 0.0)
        .count();
    assert!(held >= 3 * 60, "{held} held cycles");
    assert_eq!(outcome.report.driver.idle_holds, 0);
}

#[test]
fn a_robot_fault_stops_the_link_and_says_the_robot_stopped_taking_commands() {
    // Streaming at 4-8 ms is judged by the robot: one stream at a time on two cores.
    let _serial = common::serial();
    // The robot's J1 jerk limit is a tenth of the model's, and the job is not checked first.
    let dir = tempfile::tempdir().unwrap();
    let strict = dir.path().join("strict.toml");
    let text = deburr::kinematics::M16IB_TOML.replacen(
        "max_jerk_deg_s3 = 1650.0",
        "max_jerk_deg_s3 = 165.0",
        1,
    );
    std::fs::write(&strict, text).unwrap();
    let model = RobotModel::m16ib();
    let waypoints = corner_waypoints(&model);
    let job = WaypointJob::new(&model, &waypoints, 0.5, 0.008);
    let start = start_deg(&model, &waypoints[0], [0.0; 6]);
    let sim = RobotSim::start(&[
        "--start-deg",
        &start,
        "--start-move",
        "3",
        "--robot",
        strict.to_str().unwrap(),
    ]);
    let link = RobotLink::connect(&model, options(&sim, 3)).unwrap();
    let outcome = link.run(job).unwrap();
    assert!(
        matches!(
            outcome.state,
            SessionState::Stopped(StopReason::NotReady { .. })
        ),
        "{:?}",
        outcome.state
    );
    assert!(
        outcome.report.ending.contains("stopped taking commands"),
        "{}",
        outcome.report.ending
    );
    let end = finish(sim);
    assert!(!end.output.status.success());
    assert_eq!(
        end.report["faults"][0]["code"], "MOTN-611",
        "{:#}",
        end.report
    );
    assert_eq!(end.report["ending"], "the client sent a stop packet");
}

#[test]
fn limit_tables_that_never_come_are_a_bounded_error() {
    // A robot that starts and reports its cycle but never answers a table request.
    let addr = common::stmo::free_robot_address();
    let socket = UdpSocket::bind((addr, 60015)).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(2)))
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let robot = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            let mut client = None;
            let mut seq = 0u32;
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                if let Ok((n, from)) = socket.recv_from(&mut buf) {
                    if let Some(fanuc_ucl::stmo::proto::TxPackets::VersionNumberRequest(_)) =
                        fanuc_ucl::stmo::proto::TxPackets::decode_from(&buf[..n])
                    {
                        let reply = RxPackets::VersionNumberResponse(
                            fanuc_ucl::stmo::proto::VersionNumberResponsePacket { version: 2 },
                        );
                        let mut out = [0u8; 64];
                        let n = reply.encode_into(2, &mut out).unwrap();
                        socket.send_to(&out[..n], from).unwrap();
                    }
                    client = Some(from);
                }
                if let Some(to) = client {
                    if Instant::now() >= next {
                        next += Duration::from_millis(8);
                        seq += 1;
                        let status = RobotStatusPacket::new(seq, 0b0101, seq * 8, [0.0; 9]);
                        let mut out = [0u8; 512];
                        let n = RxPackets::RobotStatus(status)
                            .encode_into(2, &mut out)
                            .unwrap();
                        let _ = socket.send_to(&out[..n], to);
                    }
                }
            }
        })
    };
    let started = Instant::now();
    let err = RobotLink::connect(
        &RobotModel::m16ib(),
        LinkOptions {
            limits_timeout: Duration::from_millis(500),
            ..LinkOptions::new(addr)
        },
    )
    .err()
    .expect("no tables");
    let took = started.elapsed();
    stop.store(true, Ordering::Relaxed);
    robot.join().unwrap();
    println!("gave up on the tables after {took:?}");
    assert!(
        matches!(err, LinkError::LimitsTimeout { received: 0, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("0 of 18 replies"), "{err}");
}
