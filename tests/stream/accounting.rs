//! The planner's accounting of the setpoints it delivered (issue 15), with real processes over
//! real iceoryx2 services: a deliberately naive controller (in this test process, on deburr-ipc
//! directly: it takes 100 setpoints, publishes no feedback and leaves) followed by a successor
//! (the real `deburr controller`). No seq below 100 may reach the successor unless the operator
//! says so with `deburr planner --resume-from`.

use crate::common;

use common::observer::Observer;
use common::{
    controller, default_plan_rows, json, poll_until, serial, text, trj_rows, Proc, World,
};
use deburr_ipc::{
    build_config, create_node, open_setpoint_service, ControllerFeedback, Namespace, Role,
};
use std::process::Command;
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);
const LOOKAHEAD: u64 = 64;

/// A planner with the ring of the naive controller below (the rest as `common::planner`).
fn planner(w: &World, name: &str, extra: &[&str]) -> Command {
    let mut c = common::planner(w, name, &["--lookahead", "64"]);
    c.args(extra);
    c
}

/// The naive controller: subscribes like a controller, takes `n` setpoints as fast as they
/// come, waits until `planner` says it refilled the ring and found it full, and leaves without
/// ever publishing feedback.
fn naive_controller_takes(w: &World, planner: &Proc, n: usize) -> Vec<u64> {
    let config = build_config(None, Some(&w.prefix)).unwrap();
    let node = create_node(&config, "naive-controller").unwrap();
    let ns = Namespace::new(&w.service).unwrap();
    let service = open_setpoint_service(&node, &ns, LOOKAHEAD as usize, Role::Controller).unwrap();
    let subscriber = service.subscriber().unwrap();
    let mut took = Vec::new();
    let all = poll_until(MINUTE, || {
        while took.len() < n {
            took.push(subscriber.receive().unwrap()?.seq);
        }
        Some(())
    });
    assert!(all.is_some(), "the planner sent only {took:?}");
    // The planner refills the ring at once (100 + 63 delivered), then waits on it full until it
    // says so (its longest single wait, 1 s).
    planner.wait_stderr("the controller's buffer stayed full", MINUTE);
    drop(subscriber);
    drop(service);
    drop(node);
    took
}

/// The newest feedback on the service, read as an observer: the last one a controller
/// published, or `None` when none came within 2 s.
fn latest_feedback(w: &World) -> Option<ControllerFeedback> {
    let mut observer = Observer::new(w);
    poll_until(Duration::from_secs(2), || observer.poll())
}

#[test]
fn a_controller_that_took_100_without_feedback_is_never_replayed_to_its_successor() {
    let _serial = serial();
    let w = World::new("naive");
    let expected = default_plan_rows(&w);
    let rows = expected.len() as u64;
    let first = w.spawn(planner(&w, "first", &[]));
    let took = naive_controller_takes(&w, &first, 100);
    assert_eq!(took, (0..100).collect::<Vec<u64>>());

    let successor = w.spawn(controller(&w, "successor", &["--idle-timeout-s", "30"]));

    // The planner stops instead of rewinding: it names the seqs and how to go on.
    let first = first.wait(MINUTE);
    assert_eq!(first.status.code(), Some(1), "{}", text(&first));
    let err = String::from_utf8_lossy(&first.stderr);
    assert!(!err.contains("panicked"), "{err}");
    let error = err
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_else(|| panic!("no error line: {err}"));
    for part in [
        &format!(
            "the controller on {}/setpoints went away without confirming setpoints",
            w.service
        )[..],
        "seqs 0..=99 were certainly taken from its ring (seq 163 was delivered into a ring of 64)",
        "and 100..=163 may have been",
        "it published no feedback",
        "they are not sent to another controller",
        "`deburr planner --resume-from SEQ`",
        "e.g. 100 if it executed every one it certainly took",
    ] {
        assert!(error.contains(part), "{part:?} not in: {error}");
    }
    assert!(
        !w.path("first.json").exists(),
        "no report of an unfinished job"
    );
    eprintln!("the planner after the naive controller left: {error}");

    // The successor is there, waiting: it has consumed nothing.
    let fb = latest_feedback(&w).expect("the successor publishes feedback");
    assert_eq!(fb.last_consumed(), None, "{fb:?}");
    assert_eq!(fb.consumed, 0, "{fb:?}");

    // The operator decides the arm executed 0..99: the stream goes on at 100.
    let second = w.spawn(planner(&w, "second", &["--resume-from", "100"]));
    let successor = successor.wait(MINUTE);
    let second = second.wait(MINUTE);
    assert!(
        successor.status.success(),
        "successor: {}",
        text(&successor)
    );
    assert!(second.status.success(), "planner: {}", text(&second));
    let r = json(&w.path("successor.json"));
    assert_eq!(r["first_seq"], 100, "{r:#}");
    assert_eq!(r["last_seq"], rows - 1, "{r:#}");
    assert_eq!(r["consumed"], rows - 100, "{r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert_eq!(r["ending_code"], "finished", "{r:#}");
    assert_eq!(
        trj_rows(&w.path("successor.trj")),
        expected[100..],
        "the successor's stream differs from deburr plan's rows from seq 100"
    );
    let p = json(&w.path("second.json"));
    assert_eq!(p["resumed_at"], 100, "{p:#}");
    assert_eq!(p["controller_restarts"], 0, "{p:#}");
}

#[test]
fn resume_from_past_the_end_of_the_job_is_refused_clearly() {
    let w = World::new("resumeend");
    let rows = default_plan_rows(&w).len();
    let out = w
        .spawn(planner(&w, "p", &["--resume-from", &rows.to_string()]))
        .wait(MINUTE);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "--resume-from {rows}: the job has {rows} rows (seq 0 to {}); accepted a seq below {rows}",
            rows - 1
        )),
        "{err}"
    );
}
