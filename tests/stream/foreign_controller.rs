//! Foreign controllers against the real planner: the Python examples in examples/controllers/
//! (iceoryx2's Python bindings and the generated ipc/python/deburr_wire.py, nothing of deburr's
//! Rust code) run as real processes beside the built `deburr planner`, each test in its own
//! iceoryx2 prefix. Without python3 and the iceoryx2 0.10.0 module these tests are ignored
//! (build.rs probes; CI installs the module and always runs them).

use crate::common;

use common::observer::Observer;
use common::{text, trj_rows, Proc, World};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/controllers/python")
        .join(name)
}

/// A Python example in `w`'s iceoryx2 prefix and service namespace.
fn python(w: &World, script: &str, args: &[&str]) -> Command {
    let mut c = Command::new("python3");
    c.arg(example(script))
        .env("DEBURR_IOX_PREFIX", &w.prefix)
        .args(["--service", &w.service])
        .args(args);
    c
}

/// `deburr plan` rows of one turn of the default job.
fn one_turn_plan(w: &World) -> Vec<String> {
    let out = w.path("plan.trj");
    let o = w
        .cmd("plan")
        .args(["--turns", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let rows = trj_rows(&out);
    // One turn of the feed timing: a little over 4 s an edge at 40 ms.
    assert!((400..500).contains(&rows.len()), "{} rows", rows.len());
    rows
}

/// The first of two processes, seen ready before this returns, so that a test's start order
/// does not depend on how fast python3 starts: a planner is ready once it says it waits for a
/// controller, a controller once its feedback says it ticks (its ports are open).
fn started_first(w: &World, cmd: Command, is_planner: bool) -> Proc {
    if is_planner {
        let p = w.spawn(cmd);
        p.wait_stderr("waiting for a controller", MINUTE);
        p
    } else {
        let mut obs = Observer::new(w);
        let c = w.spawn(cmd);
        obs.wait_ticking(MINUTE);
        c
    }
}

/// A planner of one turn (`-v`: it says when it waits for a controller).
fn planner(w: &World, extra: &[&str]) -> Command {
    let mut c = w.cmd("planner");
    c.env("NO_COLOR", "1");
    c.args(["-v", "--turns", "1", "--controller-timeout-s", "20"]);
    c.args(extra);
    c
}

/// The Python controller's record: (seq, the .trj row text of its joints).
fn record(path: &Path) -> Vec<(u64, String)> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .map(|l| {
            let (seq, row) = l.split_once(' ').expect("seq, then the joints");
            (seq.parse().expect("a seq"), row.to_string())
        })
        .collect()
}

/// The record holds exactly `seqs`, in order, each equal to the plan's row to the printed decimals.
fn assert_record_is_plan(rec: &[(u64, String)], seqs: std::ops::Range<u64>, plan: &[String]) {
    let got: Vec<u64> = rec.iter().map(|(s, _)| *s).collect();
    assert_eq!(
        got,
        seqs.collect::<Vec<_>>(),
        "not every setpoint once and in order"
    );
    for (seq, row) in rec {
        assert_eq!(
            row, &plan[*seq as usize],
            "setpoint {seq} differs from deburr plan"
        );
    }
}

fn python_controller_takes_one_turn(controller_first: bool) {
    let w = World::new(if controller_first {
        "pyctlfirst"
    } else {
        "pyplanfirst"
    });
    let plan = one_turn_plan(&w);
    let rec = w.path("record.txt");
    let mut controller = python(&w, "controller.py", &["--period-ms", "4", "--record"]);
    controller.arg(&rec);
    let (c, p) = if controller_first {
        let c = started_first(&w, controller, false);
        (c, w.spawn(planner(&w, &[])))
    } else {
        let p = started_first(&w, planner(&w, &[]), true);
        (w.spawn(controller), p)
    };
    let c = c.wait(MINUTE);
    let p = p.wait(MINUTE);
    assert!(c.status.success(), "python controller: {}", text(&c));
    assert!(p.status.success(), "planner: {}", text(&p));
    let n = plan.len();
    assert!(
        String::from_utf8_lossy(&c.stdout)
            .contains(&format!("consumed {n} (seq 0 .. {}) of {n}", n - 1)),
        "{}",
        text(&c)
    );
    assert_record_is_plan(&record(&rec), 0..n as u64, &plan);
}

#[test]
#[cfg_attr(
    not(deburr_python_iceoryx2),
    ignore = "needs python3 with the iceoryx2 0.10.0 module (pip install iceoryx2==0.10.0; .ci/run installs it)"
)]
fn python_controller_started_first_takes_a_whole_turn_in_order_equal_to_the_plan() {
    python_controller_takes_one_turn(true);
}

#[test]
#[cfg_attr(
    not(deburr_python_iceoryx2),
    ignore = "needs python3 with the iceoryx2 0.10.0 module (pip install iceoryx2==0.10.0; .ci/run installs it)"
)]
fn python_controller_started_second_takes_a_whole_turn_in_order_equal_to_the_plan() {
    python_controller_takes_one_turn(false);
}

/// A Python controller asking for a subscriber buffer of 32 against a planner's lookahead of 64
/// is refused from either start order, the error naming both numbers: by deburr's planner when
/// the controller made the service, by deburr_iox.py's check when the planner did.
#[test]
#[cfg_attr(
    not(deburr_python_iceoryx2),
    ignore = "needs python3 with the iceoryx2 0.10.0 module (pip install iceoryx2==0.10.0; .ci/run installs it)"
)]
fn a_python_controller_with_another_lookahead_is_refused_from_either_start_order() {
    let names_both = |out: &std::process::Output| {
        let err = String::from_utf8_lossy(&out.stderr);
        !out.status.success() && err.contains("32") && err.contains("64")
    };
    // The controller first: the planner refuses the service it made.
    let w = World::new("pylookctl");
    let c = started_first(
        &w,
        python(
            &w,
            "controller.py",
            &[
                "--lookahead",
                "32",
                "--period-ms",
                "4",
                "--idle-timeout-s",
                "10",
            ],
        ),
        false,
    );
    let p = w.spawn(planner(&w, &["--lookahead", "64"])).wait(MINUTE);
    assert!(names_both(&p), "planner: {}", text(&p));
    drop(c);
    // The planner first: the controller is refused.
    let w = World::new("pylookplan");
    let p = started_first(&w, planner(&w, &["--lookahead", "64"]), true);
    let c = w
        .spawn(python(&w, "controller.py", &["--lookahead", "32"]))
        .wait(MINUTE);
    assert!(names_both(&c), "python controller: {}", text(&c));
    assert!(
        String::from_utf8_lossy(&c.stderr).contains("subscriber buffer (lookahead) of 64"),
        "{}",
        text(&c)
    );
    drop(p);
}

/// What it checks: a controller that took setpoints 0..99 and left without one word of feedback
/// is followed by a successor, and no seq below 100 reaches that successor unless the operator
/// says so: the planner stops instead of replaying the job (exit 1, naming `--resume-from`), and
/// `deburr planner --resume-from 100` continues at 100, every later setpoint once, in order and
/// equal to the plan. (On a planner that trusts feedback alone, the successor is sent the whole
/// job again from seq 0: the first 100 points cut twice.)
#[test]
#[cfg_attr(
    not(deburr_python_iceoryx2),
    ignore = "needs python3 with the iceoryx2 0.10.0 module (pip install iceoryx2==0.10.0; .ci/run installs it)"
)]
fn after_a_naive_controller_no_successor_gets_a_seq_below_100_without_resume_from() {
    let w = World::new("pynaive");
    let plan = one_turn_plan(&w);
    let first = w.spawn(planner(&w, &[]));
    let naive_rec = w.path("naive.txt");
    let mut naive = python(&w, "naive_controller.py", &["--take", "100", "--record"]);
    naive.arg(&naive_rec);
    let naive = w.spawn(naive).wait(MINUTE);
    assert!(naive.status.success(), "naive controller: {}", text(&naive));
    let taken: Vec<u64> = std::fs::read_to_string(&naive_rec)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(taken, (0..100).collect::<Vec<_>>());

    let rec = w.path("successor.txt");
    let mut successor = python(
        &w,
        "controller.py",
        &["--period-ms", "4", "--idle-timeout-s", "30", "--record"],
    );
    successor.arg(&rec);
    let successor = w.spawn(successor);
    let first = first.wait(MINUTE);
    let early: Vec<u64> = record(&rec)
        .iter()
        .map(|(s, _)| *s)
        .filter(|&s| s < 100)
        .collect();
    assert!(
        early.is_empty(),
        "the successor was sent seqs the naive controller had already taken, without --resume-from: {early:?}\nplanner: {}",
        text(&first)
    );
    assert!(
        !first.status.success() && String::from_utf8_lossy(&first.stderr).contains("--resume-from"),
        "the planner must stop and name --resume-from: {}",
        text(&first)
    );

    let resumed = w.spawn(planner(&w, &["--resume-from", "100"]));
    let successor = successor.wait(MINUTE);
    let resumed = resumed.wait(MINUTE);
    assert!(
        successor.status.success(),
        "successor: {}",
        text(&successor)
    );
    assert!(
        resumed.status.success(),
        "resumed planner: {}",
        text(&resumed)
    );
    assert_record_is_plan(&record(&rec), 100..plan.len() as u64, &plan);
}

/// What it checks: an observer written in Python (examples/controllers/python/observer.py, with
/// deburr_iox.py's telemetry and feed services) reads a running demo's ticks in order and sets
/// the feed override to 40 %: the ticks show the controller taking it, and the demo's report
/// lists the one override, as for `deburr feed 40`.
#[test]
#[cfg_attr(
    not(deburr_python_iceoryx2),
    ignore = "needs python3 with the iceoryx2 0.10.0 module (pip install iceoryx2==0.10.0; .ci/run installs it)"
)]
fn a_python_observer_reads_the_telemetry_and_sets_the_feed() {
    let w = World::new("pyobserver");
    let observer = w.spawn(python(
        &w,
        "observer.py",
        &["--feed", "40", "--ticks", "30"],
    ));
    let report = w.path("report.json");
    let mut demo = w.cmd("demo");
    demo.args(["--turns", "1", "--period-ms", "10", "--report"])
        .arg(&report);
    let demo = w.spawn(demo);
    let line = observer.wait_line("RESULT ", 3 * MINUTE);
    let result: serde_json::Value = serde_json::from_str(&line["RESULT ".len()..]).unwrap();
    let out = observer.wait(MINUTE);
    assert!(out.status.success(), "observer: {}", text(&out));
    let demo = demo.wait(3 * MINUTE);
    assert!(demo.status.success(), "demo: {}", text(&demo));

    assert!(result["ticks"].as_u64() >= Some(60), "{result:#}");
    assert_eq!(result["increasing"], true, "{result:#}");
    assert_eq!(result["feeds"], serde_json::json!([40, 100]), "{result:#}");
    assert_eq!(result["last_feed"], 40, "{result:#}");
    let r = common::json(&report);
    let overrides = r["motion"]["feed_overrides"].as_array().unwrap();
    assert_eq!(overrides.len(), 1, "{r:#}");
    assert_eq!(overrides[0]["to_percent"], 40, "{r:#}");
}
