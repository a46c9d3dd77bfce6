//! The controller with a robot attached (`deburr controller --robot-link`), as real processes:
//! the planner and the controller over real iceoryx2 services, the controller and the robot
//! emulator (`deburr robot-sim`) over real UDP on loopback. The robot's cycle drives the
//! controller core's tick; these tests judge the robot's side: the emulator's faults (none:
//! every cycle answered once, nothing over the limits), its record of executed positions by
//! forward kinematics against the edge curves (within 1e-4 m), its ratios (<= 1), and the
//! controller's report (finished, the link's counters, no allocation on the tick).
//!
//! CI runs one turn at 8 and 4 ms, the real M-16iB/20 at 8 and 4 ms, lost statuses, a plan
//! too fast for the robot, an emulator killed mid-job; the four-turn runs are `#[ignore]`d for
//! time (run them with `cargo test --test link -- --ignored controller::`).

use crate::common;

use common::observer::Observer;
use common::path::distance_to_path;
use common::stmo::{RobotSim, SimEnd};
use common::{planner, poll_until, serial, text, World};
use deburr::job::JobSpec;
use deburr::kinematics::{forward, Joints, RobotModel};
use deburr_ipc::{ControllerFeedback, ControllerState};
use std::process::Output;
use std::time::{Duration, Instant};

const M16IB20: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");

const MINUTE: Duration = Duration::from_secs(60);

/// A seq well into a one-turn job (about 430 rows of 40 ms): 4 s of motion, past the approach and
/// the filling of the braking reserve.
const WELL_INTO_THE_JOB: u64 = 100;

/// A job, as `deburr planner` and `deburr controller` both take it.
#[derive(Clone, Copy)]
struct Job<'a> {
    turns: &'a str,
    /// `--timing smooth --points-per-edge N`; `None`: the feed timing (the default).
    points: Option<&'a str>,
    dt: &'a str,
    robot: Option<&'a str>,
    /// `--feed-mm-s` of the feed timing; `None`: its default, 66.6 mm/s.
    feed: Option<&'a str>,
}

impl Job<'_> {
    fn args(&self) -> Vec<String> {
        let mut a = vec![
            "--turns".to_string(),
            self.turns.into(),
            "--dt".into(),
            self.dt.into(),
        ];
        if let Some(n) = self.points {
            a.extend(["--timing", "smooth", "--points-per-edge", n].map(String::from));
        }
        // No model named: the seed's table (the built-in default is the M-16iB/20).
        a.extend(["--robot".into(), self.robot.unwrap_or("seed").into()]);
        if let Some(f) = self.feed {
            a.extend(["--feed-mm-s".into(), f.into()]);
        }
        a
    }

    fn model(&self) -> RobotModel {
        match self.robot {
            Some(f) => RobotModel::from_toml_str(&std::fs::read_to_string(f).unwrap(), f).unwrap(),
            None => RobotModel::m16ib(),
        }
    }
}

/// The first row of `deburr plan` of `job`.
fn first_row(w: &World, job: &Job) -> Joints {
    let out = w.path("plan.trj");
    let run = w
        .cmd("plan")
        .args(job.args())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    deburr::trj::read_file(&out, None).unwrap().rows[0]
}

/// `q` in the controller's degrees plus `offset`, as `--start-deg` takes it.
fn start_deg(model: &RobotModel, q: &Joints, offset: [f64; 6]) -> String {
    let d = model.convention.to_controller_deg(q);
    (0..6)
        .map(|i| format!("{}", d[i] + offset[i]))
        .collect::<Vec<_>>()
        .join(",")
}

/// What a run left.
struct Run {
    controller: Output,
    report: serde_json::Value,
    sim: SimEnd,
    model: RobotModel,
}

/// How a run is set up.
struct Setup<'a> {
    name: &'a str,
    job: Job<'a>,
    cycle_ms: &'a str,
    start_move: &'a str,
    sim_extra: &'a [&'a str],
    controller_extra: &'a [&'a str],
}

/// The robot's queue (`$START_MOVE` commands) for a cycle: about 20 ms at either cycle (3 at
/// 8 ms, 5 at 4 ms). It is what absorbs a client that the host runs late; this 2-core guest
/// pauses a process for 10-20 ms under load (cyclictest sees it too), which 3 cycles of 4 ms
/// would turn into a robot fault that says nothing about the link.
fn start_move_for(cycle_ms: &str) -> &'static str {
    if cycle_ms == "4" {
        "5"
    } else {
        "3"
    }
}

impl<'a> Setup<'a> {
    fn new(name: &'a str, job: Job<'a>, cycle_ms: &'a str) -> Setup<'a> {
        Setup {
            name,
            job,
            cycle_ms,
            start_move: start_move_for(cycle_ms),
            sim_extra: &[],
            controller_extra: &[],
        }
    }
}

/// What `run_with` calls while the controller runs: the world, the emulator, the planner (which
/// it may replace) and an observer of the controller's feedback (where the job is).
type During<'d> = dyn FnMut(&World, &RobotSim, &mut common::Proc, &mut Observer) + 'd;

/// The emulator, the planner and the controller for `s`, in a world of its own; `during` runs
/// while the controller does.
fn run_with(s: &Setup, during: &mut During) -> Run {
    let w = World::new(s.name);
    let mut observer = Observer::new(&w);
    let model = s.job.model();
    let q0 = first_row(&w, &s.job);
    // A few degrees from the job's start: a short approach.
    let start = start_deg(&model, &q0, [2.0, -1.5, 1.0, 3.0, -2.0, 4.0]);
    let mut sim_args = vec![
        "--cycle-ms",
        s.cycle_ms,
        "--start-move",
        s.start_move,
        "--start-deg",
        &start,
    ];
    sim_args.extend(["--robot", s.job.robot.unwrap_or("seed")]);
    sim_args.extend_from_slice(s.sim_extra);
    let sim = RobotSim::start(&sim_args);
    let job_args = s.job.args();
    let mut planner = {
        // The job's own arguments (its robot among them) instead of the planner's defaults.
        let job: Vec<&str> = job_args.iter().map(String::as_str).collect();
        w.spawn(planner(&w, "planner", &job))
    };
    let mut c = w.cmd("controller");
    c.env("NO_COLOR", "1")
        .arg("--report")
        .arg(w.path("controller.json"))
        .args(&job_args)
        .args(["--robot-link", &format!("stmo://{}", sim.addr)])
        .args(["--start-move", s.start_move])
        .args(["--link-rt-priority", common::stmo::RT_PRIORITY])
        .args(["--idle-timeout-s", "20"])
        .args(s.controller_extra);
    let controller = w.spawn(c);
    during(&w, &sim, &mut planner, &mut observer);
    let controller = controller.wait(Duration::from_secs(300));
    let report = common::json_if_written(&w.path("controller.json"));
    let sim = sim.finish(Duration::from_secs(10));
    drop(planner);
    Run {
        controller,
        report,
        sim,
        model,
    }
}

fn run(s: &Setup) -> Run {
    run_with(s, &mut |_, _, _, _| {})
}

/// What says that the host, not the link, was slow during a run on the robot's clock: the
/// emulator's cycle loop started late (a robot's cycle never does), the controller's tick woke
/// more than a cycle late, or its link's tick went unscheduled for longer than it ever waits.
/// The robot's queue of `$START_MOVE` commands absorbs a few cycles of a slow client; a shared
/// machine that pauses a process for tens of ms makes a real robot fault too. Nothing is
/// asserted on it: it is printed with each run, so that a failure says whether the host
/// stalled. `None` when neither was seen.
fn host_stall(
    sim: &serde_json::Value,
    controller: &serde_json::Value,
    cycle_ms: &str,
) -> Option<String> {
    let cycle_ns = cycle_ms.parse::<f64>().expect("a cycle in ms") * 1e6;
    let late = sim["late_cycles"].as_u64().unwrap_or(0);
    let tick_ns = controller["histograms"]["tick_lateness_ns"]["max"]
        .as_f64()
        .unwrap_or(0.0);
    let paused_us = controller["link"]["tick_longest_pause_us"]
        .as_u64()
        .unwrap_or(0);
    let mut seen = Vec::new();
    // The link's tick waits for a status at most 12.5 ms (an eighth of its 100 ms silence).
    if paused_us > 25_000 {
        seen.push(format!(
            "the controller's tick was not run for {:.1} ms",
            paused_us as f64 / 1e3
        ));
    }
    if late > 0 {
        seen.push(format!("the emulator's cycle started late {late} times"));
    }
    if tick_ns > cycle_ns {
        seen.push(format!(
            "a controller tick woke {:.1} ms late (the cycle is {cycle_ms} ms)",
            tick_ns / 1e6
        ));
    }
    (!seen.is_empty()).then(|| seen.join(", "))
}

/// Prints what [`host_stall`] saw of a run (captured: shown when the test fails).
fn note_host(label: &str, sim: &serde_json::Value, controller: &serde_json::Value, cycle_ms: &str) {
    match host_stall(sim, controller, cycle_ms) {
        Some(why) => println!("{label}: the host stalled: {why}"),
        None => println!("{label}: no host stall seen"),
    }
}

/// A run of `s` that [`assert_clean_with`] passes, and its worst distance from the path.
fn clean_run(s: &Setup, alloc_free: bool, during: &mut During) -> (Run, f64) {
    let r = run_with(s, during);
    note_host(s.name, &r.sim.report, &r.report, s.cycle_ms);
    let worst = assert_clean_with(&r, alloc_free);
    (r, worst)
}

/// Every property of a clean run: the controller finished (exit 0) and says so, the robot saw
/// no fault, executed every command once and finished, nothing over a limit, the record after
/// the approach on the path, and the tick allocation-free unless not `alloc_free` (after a
/// planner restart, iceoryx2's reconnection in `receive` allocates on the tick thread once);
/// returns the worst distance from the path, m.
fn assert_clean_with(r: &Run, alloc_free: bool) -> f64 {
    let c = &r.report;
    let sim = &r.sim.report;
    assert!(
        r.controller.status.success(),
        "{}\nsim: {sim:#}",
        text(&r.controller)
    );
    assert_eq!(c["finished"], true, "{c:#}");
    let link = &c["link"];
    assert_eq!(link["finished"], true, "{link:#}");
    assert_eq!(sim["faults"], serde_json::json!([]), "{sim:#}");
    assert_eq!(sim["finished"], true, "{sim:#}");
    // Every cycle answered once: what the link produced is what the robot executed.
    let commands = link["commands"].as_u64().unwrap();
    assert_eq!(sim["commands"].as_u64().unwrap(), commands, "{sim:#}");
    assert_eq!(sim["executed"].as_u64().unwrap(), commands, "{sim:#}");
    assert_eq!(link["driver"]["mid_stream_fillers"], 0, "{link:#}");
    assert_eq!(c["consumed"], c["total_rows"], "{c:#}");
    for what in ["velocity", "acceleration", "jerk"] {
        let v = sim["max_ratio"][what].as_f64().unwrap();
        assert!(v <= 1.0, "robot {what} ratio {v}: {sim:#}");
        let v = link["commanded_max_ratio"][what].as_f64().unwrap();
        assert!(v <= 1.0, "commanded {what} ratio {v}: {link:#}");
    }
    if alloc_free {
        assert_eq!(c["tick_loop_allocations"], 0, "the tick allocated: {c:#}");
        assert_eq!(c["tick_loop_locks"], 0, "the tick took locks: {c:#}");
    }
    let record = r.sim.record.as_ref().expect("the emulator's record");
    assert_eq!(record.rows.len() as u64, commands);
    let approach = link["approach_cycles"].as_u64().unwrap() as usize;
    let path = JobSpec::default().path;
    let worst = record.rows[approach..]
        .iter()
        .map(|q| distance_to_path(&path, &forward(&r.model, q).position))
        .fold(0.0, f64::max);
    assert!(worst <= 1e-4, "an executed pose {worst} m off the path");
    worst
}

/// The figures of a run, printed for the closing note.
fn figures(label: &str, r: &Run, worst: f64) {
    let link = &r.report["link"];
    let h = &link["histograms"];
    let us = |v: &serde_json::Value| v.as_f64().unwrap_or(0.0) / 1000.0;
    let line = |name: &str| {
        let x = &h[name];
        format!(
            "{name} p50 {:.0} p99 {:.0} p99.9 {:.0} max {:.0} us (n {})",
            us(&x["p50"]),
            us(&x["p99"]),
            us(&x["p999"]),
            us(&x["max"]),
            x["count"]
        )
    };
    println!(
        "{label}: {} robot cycles, {} commands ({} approach), lost {}, faults {}, FK worst {worst:.2e} m, robot ratios {}, {}; {}; {}",
        link["robot_cycles"],
        link["commands"],
        link["approach_cycles"],
        link["statuses_lost"],
        r.sim.report["faults"],
        r.sim.report["max_ratio"],
        line("turnaround_ns"),
        line("status_to_queued_ns"),
        line("cycle_time_ns"),
    );
}

fn clean(name: &str, job: Job, cycle_ms: &str) {
    let _serial = serial();
    let (r, worst) = clean_run(&Setup::new(name, job, cycle_ms), true, &mut |_, _, _, _| {});
    figures(&format!("{name} {cycle_ms} ms"), &r, worst);
}

const ONE_TURN: Job = Job {
    turns: "1",
    points: None,
    dt: "0.04",
    robot: None,
    feed: None,
};

const FOUR_TURNS: Job = Job {
    points: None,
    turns: "4",
    dt: "0.04",
    robot: None,
    feed: None,
};

// The real M-16iB/20 at the mission's 40 ms per row, in the branch the search chooses (issue 22;
// the start guess's branch took J5 within 7 deg of the wrist singularity and J4's cruise over
// the assumed jerk limit, so these jobs used to run at 60 ms per row).
// The clean one-turn runs at 4 ms keep the smooth timing's 100 rows an edge, so the link runs
// both laws: the feed timing's (the default job's) are `fed`'s below.
const M16IB20_ONE_TURN: Job = Job {
    turns: "1",
    points: Some("100"),
    dt: "0.04",
    robot: Some(M16IB20),
    feed: None,
};

const M16IB20_FOUR_TURNS: Job = Job {
    turns: "4",
    points: None,
    dt: "0.04",
    robot: Some(M16IB20),
    feed: None,
};

// At 4 ms, the smooth timing's job too (the feed timing's, the default, are `fed`'s below): its
// last row is one row before its closing corner, still slowing, and the controller's end of a
// job is a stop on its last setpoint (a stream that stopped dead there was J2 jerk 1.43 x the
// limit at 4 ms, refused by the fit check).
#[test]
fn one_turn_of_the_smooth_timing_through_the_controller_to_the_emulator_at_4_ms() {
    let smooth = Job {
        points: Some("100"),
        ..ONE_TURN
    };
    clean("link_ctl_4ms", smooth, "4");
}

#[test]
#[ignore = "four turns take ~70 s each on two cores; run with --ignored (figures in the closing note)"]
fn four_turns_through_the_controller_to_the_emulator_at_8_ms() {
    clean("link_ctl_4t_8ms", FOUR_TURNS, "8");
}

#[test]
#[ignore = "four turns take ~70 s each on two cores; run with --ignored (figures in the closing note)"]
fn four_turns_through_the_controller_to_the_emulator_at_4_ms() {
    clean("link_ctl_4t_4ms", FOUR_TURNS, "4");
}

#[test]
fn the_real_m16ib20_one_turn_of_the_smooth_timing_through_the_emulator_at_4_ms() {
    clean("link_ctl_m20_4", M16IB20_ONE_TURN, "4");
}

#[test]
#[ignore = "four turns take ~100 s on two cores; run with --ignored (figures in the closing note)"]
fn the_real_m16ib20_four_turns_at_8_ms() {
    clean("link_ctl_m20_4t_8", M16IB20_FOUR_TURNS, "8");
}

#[test]
#[ignore = "four turns take ~100 s on two cores; run with --ignored (figures in the closing note)"]
fn the_real_m16ib20_four_turns_at_4_ms() {
    clean("link_ctl_m20_4t_4", M16IB20_FOUR_TURNS, "4");
}

/// The seed's table as a file (the built-in model may be another).
const M16IB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib.toml");

/// One turn of the feed-timed law at `feed` mm/s on `robot`, rows of 40 ms.
const fn fed(robot: &'static str, feed: &'static str, turns: &'static str) -> Job<'static> {
    Job {
        turns,
        points: None,
        dt: "0.04",
        robot: Some(robot),
        feed: Some(feed),
    }
}

#[test]
fn the_seed_table_at_66_6_and_150_mm_s_one_turn_each_through_the_emulator_at_4_ms() {
    clean("link_feed_seed_66", fed(M16IB, "66.6", "1"), "4");
    clean("link_feed_seed_150", fed(M16IB, "150", "1"), "4");
}

#[test]
/// The real arm at the robot's two cycles: 66.6 mm/s (the default job) at 4 ms, 150 mm/s at
/// 8 ms (its smooth timing's 40 ms rows at 4 ms are the test above).
fn the_real_m16ib20_at_66_6_mm_s_at_4_ms_and_150_mm_s_at_8_ms_one_turn_each_through_the_emulator() {
    clean("link_feed_m20_66", fed(M16IB20, "66.6", "1"), "4");
    clean("link_feed_m20_150", fed(M16IB20, "150", "1"), "8");
}

#[test]
#[ignore = "four turns at two feeds on two models take ~4 min on two cores; run with --ignored"]
fn both_models_four_turns_at_two_feeds_through_the_emulator_at_4_ms() {
    for robot in [M16IB, M16IB20] {
        for feed in ["66.6", "150"] {
            clean("link_feed_4t", fed(robot, feed, "4"), "4");
        }
    }
}

#[test]
fn a_plan_too_fast_for_the_robots_tables_is_refused_before_anything_moves() {
    let _serial = serial();
    // 25 rows per edge at 40 ms: the default path four times faster, far over the
    // acceleration limits. The robot is named in the job config's [robot_link] table.
    let w = World::new("link_ctl_fast");
    let sim = RobotSim::start(&["--cycle-ms", "8", "--start-move", "3"]);
    let config = w.path("job.toml");
    std::fs::write(
        &config,
        format!(
            "timing = \"smooth\"\n[path]\npoints_per_edge = 25\nturns = 1\n[robot_link]\naddress = \"stmo://{}\"\nstart_move = 3\n",
            sim.addr
        ),
    )
    .unwrap();
    let out = w
        .cmd("controller")
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    sim.signal(libc::SIGTERM);
    let end = sim.finish(Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("too fast for this robot") && err.contains("nothing was commanded"),
        "{err}"
    );
    assert!(
        err.contains("acceleration") || err.contains("jerk"),
        "{err}"
    );
    assert_eq!(end.report["commands"], 0, "{:#}", end.report);
    assert_eq!(
        end.report["faults"],
        serde_json::json!([]),
        "{:#}",
        end.report
    );
}

#[test]
fn an_emulator_killed_mid_job_ends_the_controller_with_a_clear_message_and_exit_1() {
    let _serial = serial();
    let s = Setup::new("link_ctl_kill", ONE_TURN, "8");
    let mut killed_at = None;
    let r = run_with(&s, &mut |_, sim, _, observer| {
        // Well into the job (past the approach and the reserve's filling).
        observer.wait_consumed(WELL_INTO_THE_JOB, MINUTE);
        sim.signal(libc::SIGKILL);
        killed_at = Some(Instant::now());
    });
    let ended = killed_at.unwrap().elapsed();
    assert_eq!(
        r.controller.status.code(),
        Some(1),
        "{}",
        text(&r.controller)
    );
    let err = String::from_utf8_lossy(&r.controller.stderr);
    assert!(
        err.contains("robot link") && (err.contains("silent") || err.contains("could not be sent")),
        "{err}"
    );
    let c = &r.report;
    assert_eq!(c["finished"], false, "{c:#}");
    assert_eq!(c["ending_code"], "robot_link", "{c:#}");
    println!(
        "emulator SIGKILLed: the controller process ended {:.0} ms later (including its report and exit): {}",
        ended.as_secs_f64() * 1e3,
        c["ending"]
    );
}

#[test]
fn controller_link_flags_are_checked() {
    let w = World::new("link_ctl_flags");
    let out = w
        .cmd("controller")
        .args(["--robot-link", "udp://127.0.0.1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--robot-link") && err.contains("stmo://ADDR"),
        "{err}"
    );
    let out = w
        .cmd("controller")
        .args(["--robot-link", "stmo://127.0.0.1:60016"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("60015"));
}

#[test]
fn soak_with_the_robot_emulator_passes_every_check_including_the_robots() {
    let _serial = serial();
    let w = World::new("link_ctl_soak");
    let out = w
        .cmd("soak")
        .env("NO_COLOR", "1")
        .args(["--robot-sim", "--turns", "2", "--start-move", "3"])
        .args(["--link-rt-priority", common::stmo::RT_PRIORITY])
        .arg("--report")
        .arg(w.path("soak.json"))
        .output()
        .unwrap();
    let report = common::json_if_written(&w.path("soak.json"));
    // The emulator runs inside the soak: the controller's side of a host stall is what shows.
    note_host("soak", &serde_json::Value::Null, &report["controller"], "8");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", text(&out));
    for check in [
        "robot: no fault",
        "robot: on the path",
        "robot: within limits",
        "robot: job finished",
    ] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(check))
            .unwrap_or_else(|| panic!("no `{check}` line: {stdout}"));
        assert!(line.contains("PASS"), "{line}");
    }
    assert!(stdout.contains("soak verdict: PASS"), "{stdout}");
    assert!(
        report.to_string().contains("robot: on the path"),
        "{report:#}"
    );
}

/// Waits until the controller has held the arm at rest for 1 s (125 cycles at 8 ms) on a dry
/// stream (the planner stopped or gone), as its feedback says: holding, ticks wanting a
/// setpoint and finding none, and the motion's executed seq standing still. (Braking, from full
/// feed over about 1.5 s, the motion passes a row every few cycles at first and only about one
/// in its last second.) Returns that feedback.
fn wait_at_rest(observer: &mut Observer) -> ControllerFeedback {
    let mut since: Option<ControllerFeedback> = None;
    poll_until(MINUTE, || {
        let fb = observer.poll()?;
        let holding = fb.state() == Ok(ControllerState::Holding);
        match since {
            Some(s) if holding && s.last_executed_seq == fb.last_executed_seq => {
                (fb.underruns >= s.underruns + 125).then_some(fb)
            }
            _ => {
                since = holding.then_some(fb);
                None
            }
        }
    })
    .unwrap_or_else(|| panic!("the arm never rested; last feedback {since:?}"))
}

/// The arm came to rest and resumed: held ticks and a stop for a dry stream in the report.
fn assert_rested_and_resumed(r: &Run) {
    let m = &r.report["motion"];
    assert!(m["held_ticks"].as_u64().unwrap() > 0, "never held: {m:#}");
    let stops = m["stops"].as_array().expect("stops");
    assert!(!stops.is_empty(), "{m:#}");
    assert!(r.report["underruns"].as_u64().unwrap() > 0);
}

#[test]
fn the_planner_sigstopped_past_ring_and_reserve_the_arm_rests_on_the_path_and_resumes() {
    let _serial = serial();
    let s = Setup::new("link_ctl_sigstop", ONE_TURN, "8");
    let (r, worst) = clean_run(&s, true, &mut |_, _, planner, observer| {
        observer.wait_consumed(WELL_INTO_THE_JOB, MINUTE);
        planner.signal(libc::SIGSTOP);
        // Stopped until the ring (64 setpoints, 2.56 s) and the reserve (35, 1.4 s) have run
        // dry and the arm has rested, as the feedback says.
        wait_at_rest(observer);
        planner.signal(libc::SIGCONT);
    });
    assert_rested_and_resumed(&r);
    figures("planner SIGSTOPped until the arm rested, 8 ms", &r, worst);
}

#[test]
fn the_planner_sigkilled_and_restarted_the_arm_rests_on_the_path_and_resumes() {
    let _serial = serial();
    let s = Setup::new("link_ctl_sigkill", ONE_TURN, "8");
    let job_args = s.job.args();
    let (r, worst) = clean_run(&s, false, &mut |w, _, planner, observer| {
        observer.wait_consumed(WELL_INTO_THE_JOB, MINUTE);
        planner.signal(libc::SIGKILL);
        // Restarted once the ring and the reserve have run dry and the arm is at rest.
        wait_at_rest(observer);
        let job: Vec<&str> = job_args.iter().map(String::as_str).collect();
        *planner = w.spawn(common::planner(w, "planner2", &job));
    });
    assert_rested_and_resumed(&r);
    figures(
        "planner SIGKILLed, restarted with the arm at rest, 8 ms",
        &r,
        worst,
    );
}

#[test]
/// One turn at 8 ms, the default job's clean run, with START_MOVE 5, statuses left unsent by the
/// emulator (single and in bursts of up to 4) and another sender on loopback all along: each was
/// a run of its own (the same 16 s job, every check of it made here too).
fn one_turn_at_8_ms_with_lost_statuses_and_another_senders_packets_does_not_fault() {
    let _serial = serial();
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let mut s = Setup::new("link_ctl_8ms", ONE_TURN, "8");
    s.start_move = "5";
    s.sim_extra = &[
        "--drop-status",
        "97",
        "--drop-status",
        "700:4",
        "--drop-status",
        "1500:2",
    ];
    let mut sent = 0u64;
    let (r, worst) = clean_run(&s, true, &mut |_, sim, _, observer| {
        let client = sim.client();
        let addr = sim.addr;
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = Arc::clone(&stop);
        // Another socket on loopback: well-formed statuses to the controller's port and to the
        // emulator, every 2 ms while the job runs (to its last quarter).
        let intruder = common::stmo::foreign_sender(client, addr, stop2);
        observer.wait_consumed(300, MINUTE);
        stop.store(true, Ordering::Relaxed);
        sent = intruder.join().unwrap();
    });
    // What the product promises is the clean run's checks: the robot saw every cycle answered
    // (no fault), every command executed once, in order. The counts are reported, not matched:
    // a host that runs the link late makes its driver count statuses lost that the emulator
    // sent (seen: 7 dropped, 30 lost), and refill them too.
    let link = &r.report["link"];
    let lost = link["statuses_lost"].as_u64().unwrap();
    let driver_lost = link["driver"]["lost_statuses"].as_u64().unwrap();
    let refills = link["driver"]["catchup_commands"].as_u64().unwrap();
    let dropped = r.sim.report["statuses_dropped"].as_u64().unwrap();
    let foreign = r.sim.report["foreign_packets"].as_u64().unwrap();
    println!(
        "dropped by the emulator {dropped}, lost: the driver {driver_lost}, the session {lost}; \
         refills {refills}; intruder: {sent} sent, {foreign} counted by the emulator"
    );
    // Every 97th status and the bursts at 700 and 1500 were left unsent, and the link noticed
    // (lost statuses, lost cycles refilled) and went on. How many of each is timing: a drop
    // after the job's last command needs no refill, one while the client stops is never read.
    assert!(dropped > 6, "{:#}", r.sim.report);
    assert!(driver_lost > 0 && lost > 0, "{link:#}");
    assert!(refills > 0, "{link:#}");
    // The emulator counted the intruder's packets and ignored them; the controller's socket
    // never let them through: its link saw no stale status, its driver neither, and none of
    // the intruder's (seq 1000001 on) was answered, or the robot would have faulted.
    assert!(foreign > 0 && foreign <= sent, "{foreign} of {sent}");
    assert_eq!(link["statuses_stale"], 0, "{link:#}");
    assert_eq!(link["driver"]["stale_statuses"], 0, "{link:#}");
    figures(
        &format!("link_ctl_8ms 8 ms START_MOVE 5, drops, another sender ({sent} packets sent)"),
        &r,
        worst,
    );
}

#[test]
fn an_estop_mid_job_stops_the_controller_commanding_and_says_so_exit_1() {
    let _serial = serial();
    let mut s = Setup::new("link_ctl_estop", ONE_TURN, "8");
    s.sim_extra = &["--estop-at", "700"];
    let r = run(&s);
    assert_eq!(
        r.controller.status.code(),
        Some(1),
        "{}",
        text(&r.controller)
    );
    let err = String::from_utf8_lossy(&r.controller.stderr);
    assert!(
        err.contains("robot link") && err.contains("e-stop"),
        "{err}"
    );
    assert_eq!(r.report["ending_code"], "robot_link", "{:#}", r.report);
    assert_eq!(r.sim.report["estop_cycle"], 700, "{:#}", r.sim.report);
    assert_eq!(
        r.sim.report["faults"],
        serde_json::json!([]),
        "{:#}",
        r.sim.report
    );
}

#[test]
fn an_arm_farther_than_max_approach_deg_is_refused_naming_each_joint_nothing_commanded() {
    let _serial = serial();
    let mut s = Setup::new("link_ctl_far", ONE_TURN, "8");
    // The emulator starts 1-4 degrees off the job's first position.
    s.controller_extra = &["--max-approach-deg", "1.5"];
    let r = run(&s);
    assert_eq!(
        r.controller.status.code(),
        Some(1),
        "{}",
        text(&r.controller)
    );
    let err = String::from_utf8_lossy(&r.controller.stderr);
    assert!(
        err.contains("too far") && err.contains("J4") && err.contains("nothing was commanded"),
        "{err}"
    );
    assert_eq!(r.sim.report["commands"], 0, "{:#}", r.sim.report);
}

#[test]
fn demo_with_robot_link_streams_one_turn_to_an_external_emulator() {
    let _serial = serial();
    let job = ONE_TURN;
    let model = job.model();
    let w = World::new("link_ctl_demo");
    let q0 = first_row(&w, &job);
    let start = start_deg(&model, &q0, [0.5, -0.5, 0.5, 0.5, -0.5, 0.5]);
    let sim = RobotSim::start(&[
        "--cycle-ms",
        "8",
        "--start-move",
        "3",
        "--start-deg",
        &start,
    ]);
    let out = w
        .cmd("demo")
        .env("NO_COLOR", "1")
        .args(job.args())
        .args(["--robot-link", &format!("stmo://{}", sim.addr)])
        .args(["--start-move", "3"])
        .args(["--link-rt-priority", common::stmo::RT_PRIORITY])
        .arg("--report")
        .arg(w.path("demo.json"))
        .output()
        .unwrap();
    let end = sim.finish(Duration::from_secs(10));
    let report = common::json_if_written(&w.path("demo.json"));
    note_host("demo", &end.report, &report, "8");
    assert!(
        out.status.success(),
        "{}\nrobot-sim: {:#}",
        text(&out),
        end.report
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("robot link: protocol v2"), "{stdout}");
    assert!(stdout.contains("robot link ending: finished"), "{stdout}");
    assert_eq!(
        end.report["faults"],
        serde_json::json!([]),
        "{:#}",
        end.report
    );
    assert_eq!(end.report["finished"], true, "{:#}", end.report);
    assert_eq!(
        report["link"]["commands"], end.report["executed"],
        "{report:#}"
    );
}
