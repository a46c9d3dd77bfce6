//! Faults with real processes (the built binary) over real iceoryx2 services, each test in its
//! own iceoryx2 prefix: the planner killed and restarted mid-job, paused past the lookahead, the
//! controller killed (with and without a successor), a second planner, a peer with another
//! setpoint layout, and the resources of killed processes reclaimed on the next start.
//!
//! Progress is read the way the planner reads it: the test subscribes to the controller's
//! feedback service as an observer, so each fault is injected at a known sequence number.
//! Controllers tick at 2 ms with steps checked over the plan's 40 ms (a dry run 20x faster than
//! real time).

use crate::common;

use common::observer::Observer;
use common::{
    controller, default_plan_rows, json, plan_rows, planner, poll_until, serial, text, trj_rows,
    World,
};
use deburr_ipc::iceoryx2::node::Node;
use deburr_ipc::iceoryx2::prelude::{
    CallbackProgression, NodeState, SemanticString, ServiceName, ZeroCopySend,
};
use deburr_ipc::iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use deburr_ipc::{build_config, create_node, ControllerState, IpcService};
use std::collections::BTreeSet;
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

const MINUTE: Duration = Duration::from_secs(60);

/// The controller's options for the 400-row plans (`common::SMOOTH_25_AT_016`): steps and the
/// commanded motion over their own dt.
const PLAN_016: &[&str] = &["--speed-check-period-ms", "160"];

/// stderr without ANSI colour sequences.
fn stderr_of(out: &Output) -> String {
    let raw = String::from_utf8_lossy(&out.stderr);
    let mut s = String::with_capacity(raw.len());
    let mut chars = raw.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            s.push(c);
        }
    }
    s
}

/// Asserts that a process did not panic and returns its stderr.
fn no_panic(who: &str, out: &Output) -> String {
    let err = stderr_of(out);
    assert!(!err.contains("panicked"), "{who} panicked: {}", text(out));
    err
}

/// The number after `key` in `text` (e.g. `seq=` or `up to seq `), first occurrence.
fn number_after(text: &str, key: &str) -> Option<u64> {
    let at = text.find(key)? + key.len();
    let digits: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.parse().ok()
}

/// The controller's report of a whole job of `rows` that was consumed to the end, in order.
fn assert_finished_in_order(report: &serde_json::Value, first: u64, rows: u64) {
    let r = report;
    assert_eq!(r["finished"], true, "{r:#}");
    assert_eq!(r["first_seq"], first, "{r:#}");
    assert_eq!(r["last_seq"], rows - 1, "{r:#}");
    assert_eq!(r["consumed"], rows - first, "{r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert_eq!(r["gaps"], 0, "{r:#}");
}

#[test]
fn planner_killed_at_five_points_and_restarted_gives_the_uninterrupted_stream() {
    let _serial = serial();
    let w = World::new("plnkill");
    let expected = default_plan_rows(&w);
    let rows = expected.len() as u64;
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "controller", &[]));
    let mut p = w.spawn(planner(&w, "planner", &[]));
    // (seq consumed when killed, underruns so far, where the next planner resumed)
    let mut kills: Vec<(u64, u64, u64)> = Vec::new();
    let mut killed_stderr = Vec::new();
    for (i, at) in [160u64, 480, 800, 1120, 1440].into_iter().enumerate() {
        let fb = obs.wait_consumed(at, MINUTE);
        p.signal(libc::SIGKILL);
        let out = p.wait(MINUTE);
        assert_eq!(
            std::os::unix::process::ExitStatusExt::signal(&out.status),
            Some(libc::SIGKILL),
            "{}",
            text(&out)
        );
        killed_stderr.push(no_panic("a killed planner", &out));
        p = w.spawn(planner(&w, &format!("planner{i}"), &[]));
        kills.push((fb.last_consumed().unwrap(), fb.underruns, 0));
    }
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    no_panic("controller", &c);
    no_panic("planner", &p);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));

    // Each restarted planner resumed after the seq consumed when its predecessor was killed
    // (never from 0), and before the end of the job.
    let last = json(&w.path("planner4.json"));
    for i in 0..kills.len() {
        let resumed = if i + 1 < kills.len() {
            number_after(
                &killed_stderr[i + 1],
                "resuming after its last consumed setpoint seq=",
            )
            .unwrap_or_else(|| panic!("planner {i} logs no resume: {}", killed_stderr[i + 1]))
        } else {
            last["resumed_at"].as_u64().unwrap()
        };
        assert!(
            resumed > kills[i].0 && resumed < rows,
            "planner {i} resumed at {resumed}, after seq {} was consumed",
            kills[i].0
        );
        kills[i].2 = resumed;
    }
    let r = json(&w.path("controller.json"));
    assert_finished_in_order(&r, 0, rows);
    assert_eq!(
        trj_rows(&w.path("controller.trj")),
        expected,
        "the consumed stream differs from an uninterrupted one (deburr plan's rows)"
    );
    let total_underruns = r["underruns"].as_u64().unwrap();
    let per_kill: Vec<u64> = (0..kills.len())
        .map(|i| kills.get(i + 1).map_or(total_underruns, |k| k.1) - kills[i].1)
        .collect();
    eprintln!(
        "planner kills (consumed seq, next planner resumed at): {:?}; underruns after each kill {per_kill:?}; controller: duplicates {}, underruns {total_underruns}, ticks {}",
        kills.iter().map(|k| (k.0, k.2)).collect::<Vec<_>>(),
        r["duplicates"],
        r["ticks"]
    );
}

#[test]
fn planner_paused_longer_than_the_lookahead_holds_counts_underruns_and_loses_nothing() {
    let _serial = serial();
    let w = World::new("plnstop");
    let expected = default_plan_rows(&w);
    let rows = expected.len() as u64;
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "controller", &[]));
    let p = w.spawn(planner(&w, "planner", &[]));
    obs.wait_consumed(400, MINUTE);
    p.signal(libc::SIGSTOP);
    // 64 setpoints of lookahead last 128 ms at 2 ms: the controller must run dry and hold.
    let holding = obs.wait_for("the controller holding", MINUTE, |fb| {
        fb.state() == Ok(ControllerState::Holding) && fb.underruns > 0
    });
    // Paused until the controller has held 250 more ticks (0.5 s at 2 ms), as its feedback says.
    let paused = obs.wait_for("250 ticks held", MINUTE, |fb| {
        fb.underruns >= holding.underruns + 250
    });
    p.signal(libc::SIGCONT);
    assert_eq!(
        paused.last_consumed(),
        holding.last_consumed(),
        "nothing consumed while the planner was stopped"
    );
    assert!(paused.underruns > holding.underruns, "{paused:?}");
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    no_panic("controller", &c);
    no_panic("planner", &p);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));

    let r = json(&w.path("controller.json"));
    assert_finished_in_order(&r, 0, rows);
    let underruns = r["underruns"].as_u64().unwrap();
    assert!(underruns >= paused.underruns, "{r:#}");
    assert_eq!(r["duplicates"], 0, "{r:#}");
    let table = String::from_utf8_lossy(&c.stdout);
    assert!(
        table.contains(&format!("underruns {underruns} ")),
        "the final table reports the underruns: {table}"
    );
    assert_eq!(trj_rows(&w.path("controller.trj")), expected);
    eprintln!(
        "planner stopped at seq {:?}: held {} ticks while paused, {underruns} underruns in all, duplicates {}",
        holding.last_consumed(),
        paused.underruns,
        r["duplicates"]
    );
}

#[test]
fn controller_killed_without_successor_the_planner_gives_up_within_its_timeout() {
    let _serial = serial();
    let w = World::new("ctlkill");
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "controller", &[]));
    let p = w.spawn(planner(&w, "planner", &["--controller-timeout-s", "3"]));
    let seen = obs.wait_consumed(800, MINUTE);
    c.signal(libc::SIGKILL);
    let killed = Instant::now();
    let c = c.wait(MINUTE);
    no_panic("controller", &c);
    // Bounded: a hang would end the test here (the wait panics after a minute).
    let p = p.wait(MINUTE);
    let gave_up_after = killed.elapsed();
    let err = no_panic("planner", &p);
    assert_eq!(p.status.code(), Some(1), "{}", text(&p));
    let service = format!("{}/setpoints", w.service);
    assert!(
        err.contains(&format!("the controller on {service} went away")),
        "{err}"
    );
    let error = err
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_else(|| panic!("no error line: {err}"));
    assert!(
        error.contains(&format!(
            "no controller on {service} taking over within 3 s"
        )),
        "{error}"
    );
    let consumed_up_to = number_after(&err, "after consuming up to seq ").expect("seq");
    let waiting_for = number_after(error, "waiting to send seq ").expect("seq");
    assert_eq!(waiting_for, consumed_up_to + 1, "{err}");
    // The planner's words: "after consuming up to seq N" names the last seq the dead
    // controller's motion reached (its braking reserve had taken more).
    assert!(
        consumed_up_to >= seen.last_executed().unwrap(),
        "the planner resumes no earlier than the feedback the test saw: {err}"
    );
    assert!(
        !w.path("planner.json").exists(),
        "no report of a job that did not finish"
    );
    eprintln!(
        "controller killed after seq {:?}: the planner gave up after {:.2} s (timeout 3 s) waiting to send seq {waiting_for}",
        seen.last_consumed(),
        gave_up_after.as_secs_f64()
    );
}

#[test]
fn controller_killed_and_restarted_continues_without_a_lost_setpoint() {
    let _serial = serial();
    let w = World::new("ctlrestart");
    let expected = default_plan_rows(&w);
    let rows = expected.len() as u64;
    let mut obs = Observer::new(&w);
    let first = w.spawn(controller(&w, "first", &[]));
    let p = w.spawn(planner(&w, "planner", &[]));
    obs.wait_consumed(800, MINUTE);
    first.signal(libc::SIGKILL);
    let first = first.wait(MINUTE);
    no_panic("first controller", &first);
    assert!(
        !w.path("first.json").exists(),
        "a killed controller writes no report"
    );
    // The last feedback the dead controller published (reaped: nothing more can come from it,
    // and all it sent is in the observer's buffer).
    let dead = obs.poll().unwrap();
    let second = w.spawn(controller(&w, "second", &[]));
    let p = p.wait(MINUTE);
    let mut perr = no_panic("planner", &p);
    // A kill in the microseconds between a take and its feedback (more than microseconds on a
    // loaded host, whose feedback thread runs late) leaves that take unconfirmed: the planner
    // then sends nothing to the successor and asks the operator for --resume-from. The test
    // is that operator: it knows from the feedback what the arm executed last.
    let resumed_by_operator = (!p.status.success()
        && perr.contains("went away without confirming setpoints"))
    .then(|| dead.last_executed().unwrap() + 1);
    let p = match resumed_by_operator {
        None => p,
        Some(seq) => {
            eprintln!(
                "the kill left a take unconfirmed: the planner stopped; resuming at seq {seq}"
            );
            let resumed = w
                .spawn(planner(&w, "planner", &["--resume-from", &seq.to_string()]))
                .wait(MINUTE);
            perr = no_panic("resumed planner", &resumed);
            resumed
        }
    };
    let second = second.wait(MINUTE);
    no_panic("second controller", &second);
    assert!(
        second.status.success(),
        "second controller: {}\nthe planner (after the kill): {}",
        text(&second),
        text(&p)
    );
    assert!(p.status.success(), "planner: {}", text(&p));

    let r = json(&w.path("second.json"));
    let first_seq = r["first_seq"].as_u64().expect("first_seq");
    assert!(first_seq > 0, "{r:#}");
    assert_finished_in_order(&r, first_seq, rows);
    assert_eq!(r["duplicates"], 0, "{r:#}");
    let planner = json(&w.path("planner.json"));
    // "went away ...; waiting ... to continue at seq N" when the planner notices the death
    // first, else only "a new controller took over ...; continuing at seq N" (a loaded host can
    // start the successor before the planner's next look).
    let told = match resumed_by_operator {
        Some(seq) => seq,
        None => {
            assert_eq!(planner["controller_restarts"], 1, "{planner:#}");
            number_after(&perr, "continuing at seq ")
                .or_else(|| number_after(&perr, "continue at seq "))
                .unwrap_or_else(|| panic!("the planner names the seq it continues at: {perr}"))
        }
    };
    assert_eq!(first_seq, told, "{perr}");
    let dead_last = dead.last_executed().unwrap();
    assert!(
        dead.last_consumed().unwrap() > dead_last,
        "the dead controller's braking reserve held setpoints it had not executed: {dead:?}"
    );
    // No setpoint lost: the successor starts right after the dead controller's last
    // published execution (its reserve's setpoints are sent again). A kill in the microseconds
    // between a take and its feedback would leave that take unconfirmed: the planner would then
    // stop and ask for --resume-from rather than resend it (the safe side; see
    // stream::planner_core and the report's take_to_announce_ns).
    assert_eq!(first_seq, dead_last + 1, "{perr}");
    let rows = trj_rows(&w.path("second.trj"));
    assert_eq!(
        rows,
        expected[first_seq as usize..],
        "the successor's stream differs from deburr plan's rows from seq {first_seq}"
    );
    eprintln!(
        "controller killed: its last published feedback was seq {dead_last} (tick {}); the successor started at seq {first_seq}: duplicates {}, underruns {}",
        dead.tick, r["duplicates"], r["underruns"]
    );
}

#[test]
fn a_second_planner_is_refused_and_the_running_job_is_not_disturbed() {
    let _serial = serial();
    let w = World::new("secondpln");
    let expected = default_plan_rows(&w);
    let rows = expected.len() as u64;
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "controller", &[]));
    let p = w.spawn(planner(&w, "planner", &[]));
    obs.wait_consumed(300, MINUTE);
    let intruder = w.spawn(planner(&w, "intruder", &[])).wait(MINUTE);
    let err = no_panic("second planner", &intruder);
    assert_eq!(intruder.status.code(), Some(1), "{}", text(&intruder));
    assert!(
        err.contains(&format!(
            "another planner is already publishing on {}/setpoints",
            w.service
        )),
        "{err}"
    );
    let during = obs.poll().unwrap();
    assert!(
        during.last_consumed().unwrap() < rows - 1,
        "the intruder was refused while the job ran: {during:?}"
    );
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    no_panic("controller", &c);
    no_panic("planner", &p);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    let r = json(&w.path("controller.json"));
    assert_finished_in_order(&r, 0, rows);
    assert_eq!(r["duplicates"], 0, "{r:#}");
    assert_eq!(r["underruns"], 0, "{r:#}");
    assert_eq!(json(&w.path("planner.json"))["resumed_at"], 0);
    assert_eq!(trj_rows(&w.path("controller.trj")), expected);
    assert!(!w.path("intruder.json").exists());
}

/// The same service name, another setpoint layout: what a peer built from an incompatible
/// version sees and shows. (Built here, in the test process: a real iceoryx2 peer.)
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("deburr.Setpoint.v3")]
#[repr(C)]
struct SetpointV3 {
    seq: u64,
    joints: [f64; 7],
}

#[test]
fn a_peer_with_another_setpoint_layout_is_refused_on_both_sides() {
    let _serial = serial();
    let w = World::new("layout");
    let config = build_config(None, Some(&w.prefix)).unwrap();
    let service = format!("{}/setpoints", w.service);
    let name = ServiceName::new(&service).unwrap();

    // 1. The v3 peer is there first: deburr's controller and planner refuse its service.
    {
        let peer = create_node(&config, "v3-peer").unwrap();
        let _v3 = peer
            .service_builder(&name)
            .publish_subscribe::<SetpointV3>()
            .max_publishers(1)
            .max_subscribers(1)
            .subscriber_max_buffer_size(64)
            .history_size(0)
            .subscriber_max_borrowed_samples(1)
            .enable_safe_overflow(false)
            .max_nodes(8)
            .create()
            .unwrap();
        for (who, cmd) in [
            ("controller", controller(&w, "refused", &[])),
            ("planner", planner(&w, "refused-planner", &[])),
        ] {
            let out = w.spawn(cmd).wait(MINUTE);
            let err = no_panic(who, &out);
            assert_eq!(out.status.code(), Some(1), "{who}: {}", text(&out));
            assert!(
                err.contains(&format!("layout version mismatch on {service}"))
                    && err.contains("\"deburr.Setpoint.v3\" (64 bytes)")
                    && err.contains("\"deburr.Setpoint.v2\" (136 bytes)")
                    && err.contains("docs/controller-contract.md"),
                "{who}: {err}"
            );
            eprintln!("{who} against a v3 service: {}", err.trim());
        }
    }

    // 2. deburr is there first: the v3 peer cannot open its service, and the job goes on.
    let expected = plan_rows(&w, 25);
    let c = w.spawn(controller(&w, "controller", PLAN_016));
    let peer = create_node(&config, "v3-peer").unwrap();
    let err = poll_until(MINUTE, || {
        match peer
            .service_builder(&name)
            .publish_subscribe::<SetpointV3>()
            .open()
        {
            Err(PublishSubscribeOpenError::DoesNotExist) => None,
            Err(e) => Some(e),
            Ok(_) => panic!("the v3 peer opened deburr's v2 service"),
        }
    })
    .expect("deburr's controller made its service within a minute");
    assert_eq!(err, PublishSubscribeOpenError::IncompatibleTypes);
    let err2 = peer
        .service_builder(&name)
        .publish_subscribe::<SetpointV3>()
        .open_or_create()
        .unwrap_err();
    assert_eq!(
        err2,
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleTypes
        )
    );
    eprintln!("the v3 peer against deburr's service: {err:?} ({err})");
    let p = w.spawn(planner(&w, "planner", common::SMOOTH_25_AT_016));
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    no_panic("controller", &c);
    no_panic("planner", &p);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    assert_eq!(trj_rows(&w.path("controller.trj")), expected);
}

/// iceoryx2 files of `prefix`: POSIX shared memory in /dev/shm and the node and service state
/// under the config's root path.
fn iox_files(root: &Path, prefix: &str) -> BTreeSet<String> {
    fn walk(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let path = e.path();
            if path.is_dir() {
                walk(&path, prefix, out);
            } else if e.file_name().to_string_lossy().starts_with(prefix) {
                out.insert(path.display().to_string());
            }
        }
    }
    let mut files = BTreeSet::new();
    walk(Path::new("/dev/shm"), prefix, &mut files);
    walk(root, prefix, &mut files);
    files
}

/// (dead, alive, other) nodes under the prefix.
fn node_states(config: &deburr_ipc::iceoryx2::config::Config) -> (usize, usize, usize) {
    let (mut dead, mut alive, mut other) = (0, 0, 0);
    Node::<IpcService>::list(config, |state| {
        match state {
            NodeState::Dead(_) => dead += 1,
            NodeState::Alive(_) => alive += 1,
            _ => other += 1,
        }
        CallbackProgression::Continue
    })
    .unwrap();
    (dead, alive, other)
}

#[test]
fn resources_of_killed_processes_are_reclaimed_on_the_next_start() {
    let _serial = serial();
    let w = World::new("reclaim");
    let config = build_config(None, Some(&w.prefix)).unwrap();
    let root = String::from_utf8_lossy(config.global.root_path().as_bytes()).into_owned();
    let root = Path::new(&root);
    let expected = plan_rows(&w, 25);

    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "killed", &[]));
    let p = w.spawn(planner(&w, "killed-planner", &[]));
    obs.wait_consumed(200, MINUTE);
    // The observer leaves first: a node that ends cleanly removes the dead nodes it finds
    // (iceoryx2's cleanup on destruction), which would do the next start's work for it.
    drop(obs);
    p.signal(libc::SIGKILL);
    c.signal(libc::SIGKILL);
    no_panic("planner", &p.wait(MINUTE));
    no_panic("controller", &c.wait(MINUTE));

    let stale = iox_files(root, &w.prefix);
    assert_eq!(
        node_states(&config),
        (4, 0, 0),
        "the killed planner and the controller's three nodes (its tick's, its threads' and its reporter's telemetry) are dead nodes; files: {stale:#?}"
    );
    let node_files = |files: &BTreeSet<String>| {
        files
            .iter()
            .filter(|f| f.contains("/nodes/"))
            .cloned()
            .collect::<Vec<_>>()
    };
    assert!(
        !node_files(&stale).is_empty() && stale.iter().any(|f| f.starts_with("/dev/shm/")),
        "the killed processes left resources behind: {stale:#?}"
    );

    // A fresh planner and controller, nothing deleted by hand: they complete a job...
    let c = w.spawn(controller(&w, "controller", PLAN_016));
    let p = w.spawn(planner(&w, "planner", common::SMOOTH_25_AT_016));
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    no_panic("controller", &c);
    no_panic("planner", &p);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    assert_eq!(trj_rows(&w.path("controller.trj")), expected);

    // ...and nothing of the dead ones is left: no node, no node or service file, and in
    // /dev/shm only iceoryx2's global management segment of the prefix (shared by all nodes;
    // a clean run leaves it too).
    let after = iox_files(root, &w.prefix);
    assert_eq!(node_states(&config), (0, 0, 0), "left: {after:#?}");
    let left: Vec<&String> = after
        .iter()
        .filter(|f| !f.ends_with(".global_mgmt"))
        .collect();
    assert!(
        left.is_empty(),
        "stale resources left after a clean start and end: {left:#?} (before: {stale:#?})"
    );
    eprintln!(
        "reclaimed: {} stale iceoryx2 files of 4 dead nodes before; after a clean job: {} ({:?})",
        stale.len(),
        after.len(),
        after
    );
}
