//! Streaming between real processes over real iceoryx2 services: the built binary twice, each
//! test in its own iceoryx2 prefix.

use crate::common;

use common::observer::Observer;
use common::{default_plan_rows, json, text, trj_rows, unless_given, World};
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);
/// The lookahead as time, not count: 1000 setpoints at 2 ms is 2 s of motion, like the default
/// 64 at 40 ms (2.56 s), so a busy test machine does not starve the controller.
const LOOKAHEAD: &str = "1000";

/// A controller (`common::controller`, report `controller.json`, record `controller.trj`) with
/// the lookahead of these tests unless `extra` gives one.
fn controller(w: &World, extra: &[&str]) -> std::process::Command {
    common::controller(
        w,
        "controller",
        &unless_given(&[("--lookahead", LOOKAHEAD)], extra),
    )
}

/// A planner (`common::planner`, summary `planner.json`) with the lookahead of these tests
/// unless `extra` gives one.
fn planner(w: &World, extra: &[&str]) -> std::process::Command {
    common::planner(
        w,
        "planner",
        &unless_given(&[("--lookahead", LOOKAHEAD)], extra),
    )
}

fn assert_complete_job(w: &World, rows: usize) {
    let r = json(&w.path("controller.json"));
    assert_eq!(r["consumed"], rows as u64, "{r:#}");
    assert_eq!(r["first_seq"], 0, "{r:#}");
    assert_eq!(r["last_seq"], rows as u64 - 1, "{r:#}");
    assert_eq!(r["underruns"], 0, "{r:#}");
    assert_eq!(r["duplicates"], 0, "{r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert_eq!(r["gaps"], 0, "{r:#}");
    assert_eq!(r["finished"], true, "{r:#}");
    assert_eq!(r["period_ns"], 2_000_000, "{r:#}");
    for h in ["solve_ns", "tick_lateness_ns", "age_ns"] {
        assert!(
            r["histograms"][h]["count"].as_u64().unwrap() >= rows as u64,
            "{h}: {r:#}"
        );
        assert!(
            r["histograms"][h]["p50"].as_u64().unwrap() > 0,
            "{h}: {r:#}"
        );
    }
    assert_eq!(
        r["tick_loop_allocations"], 0,
        "the tick loop allocated: {r:#}"
    );
    // The tick's ports are single-threaded ones (no mutex around their state): it takes no
    // POSIX lock either (src/lock_count.rs).
    assert_eq!(r["tick_loop_locks"], 0, "the tick took locks: {r:#}");
    let p = json(&w.path("planner.json"));
    // iceoryx2 0.10 puts one reference-counted handle per loaned sample on the heap (its
    // `ChunkMutSharedState`), counted apart; everything else in the publish loop allocates nothing.
    assert_eq!(
        p["publish_loop_allocations"], 0,
        "the publish loop allocated: {p:#}"
    );
    assert!(
        p["send_allocations"].as_u64().unwrap() >= p["sent"].as_u64().unwrap() - 8,
        "{p:#}"
    );
    assert_eq!(p["resumed_at"], 0, "{p:#}");
}

/// The default job streamed controller first (the controller with `controller_extra`): both
/// exit 0, the job is complete and the recorded rows are `deburr plan`'s. Returns those rows.
fn controller_first_streams_the_plan(w: &World, controller_extra: &[&str]) -> Vec<String> {
    let expected = default_plan_rows(w);
    let mut obs = Observer::new(w);
    let c = w.spawn(controller(w, controller_extra));
    obs.wait_ticking(MINUTE);
    let p = w.spawn(planner(w, &[]));
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    assert_complete_job(w, expected.len());
    assert_eq!(
        trj_rows(&w.path("controller.trj")),
        expected,
        "recorded rows differ from deburr plan"
    );
    expected
}

#[test]
fn controller_first_four_turns_every_setpoint_once_in_order_and_equal_to_plan() {
    let w = World::new("ctlfirst");
    let expected = controller_first_streams_the_plan(&w, &[]);
    // The feed timing's rows on the seed's table: four turns of a little over 4 s of 40 ms rows.
    assert!((1600..2000).contains(&expected.len()), "{}", expected.len());
    let header = std::fs::read_to_string(w.path("controller.trj")).unwrap();
    assert!(
        header.starts_with(&format!("{:10}    0.00200 \n", expected.len())),
        "record header gives the period"
    );
}

#[test]
fn a_controller_spinning_to_its_deadlines_streams_the_whole_job_without_allocating_or_locking() {
    let w = World::new("ctlspin");
    controller_first_streams_the_plan(&w, &["--rt", "--rt-spin-us", "200"]);
    let r = json(&w.path("controller.json"));
    let said_it_spins = r["rt"].as_array().is_some_and(|notes| {
        notes.iter().any(|n| {
            n.as_str()
                .is_some_and(|n| n.contains("wakes 200 us before each deadline"))
        })
    });
    assert!(said_it_spins, "the report's rt lines: {r:#}");
}

#[test]
fn planner_first_works_too() {
    let w = World::new("plnfirst");
    let expected = default_plan_rows(&w);
    let p = w.spawn(planner(&w, &[]));
    p.wait_stderr("waiting for a controller", MINUTE);
    let c = w.spawn(controller(&w, &[]));
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    assert_complete_job(&w, expected.len());
    assert_eq!(trj_rows(&w.path("controller.trj")), expected);
}

#[test]
fn planner_with_more_lookahead_than_the_controller_buffer_is_refused_clearly() {
    let w = World::new("lookahead");
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(
        &w,
        &["--lookahead", "32", "--idle-timeout-s", "5"],
    ));
    obs.wait_ticking(MINUTE);
    let p = w.spawn(planner(&w, &["--lookahead", "64"]));
    let p = p.wait(MINUTE);
    assert!(!p.status.success(), "{}", text(&p));
    let err = String::from_utf8_lossy(&p.stderr);
    assert!(
        err.contains("32") && err.contains("64") && err.contains("lookahead"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    drop(c);
}

#[test]
fn controller_that_exits_early_is_reported_by_the_planner() {
    let w = World::new("ctlearly");
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, &[]));
    obs.wait_ticking(MINUTE);
    let p = w.spawn(planner(&w, &["--controller-timeout-s", "2"]));
    // Mid-job: 100 of the job's setpoints consumed.
    obs.wait_consumed(100, MINUTE);
    c.signal(libc::SIGTERM);
    let c = c.wait(MINUTE);
    assert!(
        !c.status.success(),
        "a controller stopped mid-job does not report success: {}",
        text(&c)
    );
    let cerr = String::from_utf8_lossy(&c.stderr);
    assert!(cerr.contains("did not finish"), "{cerr}");
    let p = p.wait(MINUTE);
    assert!(!p.status.success(), "{}", text(&p));
    let err = String::from_utf8_lossy(&p.stderr);
    assert!(
        err.contains("went away") && err.contains("no controller"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}
