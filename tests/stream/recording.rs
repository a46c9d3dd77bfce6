//! MCAP recordings (`--record FILE.mcap`, `plan --mcap FILE`): a one-turn demo's recording
//! opened by the `mcap` Python package (as a colleague's tools would: schemas valid, every
//! message valid against its schema, statistics agreeing) with one commanded-joint message per
//! tick with a command, one setpoint message per take, the commands equal to
//! `--record-commanded`'s; the same read back by deburr's own reader (`report::mcap`) and by
//! `check` and `plot`; a recording finished on SIGINT; the tick's allocations and locks 0 with
//! the recorder on; unwritable paths and files that are not recordings refused clearly.
//! The Python test is ignored without python3's `mcap` and `jsonschema` packages (build.rs
//! probes; CI installs them and always runs it).

use crate::common::observer::Observer;
use crate::common::{json, text, trj_rows, World};
use deburr::kinematics::{Joints, RobotModel};
use deburr::report::mcap::{read_recording, urdf_positions, JOINT_NAMES};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The real arm's model: its recordings carry the URDF's link frames.
fn model_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots/m16ib20.toml")
}

fn model() -> RobotModel {
    let text = std::fs::read_to_string(model_file()).unwrap();
    RobotModel::from_toml_str(&text, "m16ib20.toml").unwrap()
}

/// The rows of a `.trj` as numbers.
fn trj_numbers(path: &Path) -> Vec<[f64; 6]> {
    trj_rows(path)
        .iter()
        .map(|r| {
            let v: Vec<f64> = r.split_whitespace().map(|x| x.parse().unwrap()).collect();
            v.try_into().unwrap()
        })
        .collect()
}

/// A one-turn demo of the real arm at 4 ms ticks (a dry run 10x faster than real time) with
/// `--record run.mcap`, `--record-commanded commanded.trj` and `--report report.json`.
fn one_turn_demo(w: &World) -> (PathBuf, PathBuf, serde_json::Value) {
    let (mcap, commanded, report) = (
        w.path("run.mcap"),
        w.path("commanded.trj"),
        w.path("report.json"),
    );
    let out = w
        .cmd("demo")
        .arg("--robot")
        .arg(model_file())
        .args(["--turns", "1", "--period-ms", "4", "--record"])
        .arg(&mcap)
        .arg("--record-commanded")
        .arg(&commanded)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        !deburr::trj::partial_path(&mcap).exists(),
        "the finished recording was renamed into place"
    );
    let report = json(&report);
    // The recorder runs on the reporter's thread: the tick still allocates nothing.
    assert_eq!(report["tick_loop_allocations"], 0, "{report}");
    assert_eq!(report["tick_loop_locks"], 0, "{report}");
    assert_eq!(report["lost_records"], 0, "{report}");
    (mcap, commanded, report)
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
#[cfg_attr(
    not(deburr_python_mcap),
    ignore = "needs python3 with the mcap and jsonschema packages (pip install mcap jsonschema; .ci/run installs them)"
)]
fn a_one_turn_demo_recording_opens_with_the_mcap_package_a_message_per_tick_and_per_take() {
    let w = World::new("mcap_python");
    let (mcap, commanded, report) = one_turn_demo(&w);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/stream/check_recording.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the mcap package's checks: {}",
        text(&out)
    );
    let seen: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let counts = &seen["counts"];
    let schemas = &seen["schemas"];
    for (topic, schema) in [
        ("/joint_states", "foxglove.JointStates"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/log", "foxglove.Log"),
        ("/deburr/tick", "deburr.Tick"),
        ("/deburr/setpoint", "deburr.Setpoint"),
        ("/deburr/feedback", "deburr.Feedback"),
        ("/deburr/report", "deburr.Report"),
    ] {
        assert_eq!(schemas[topic], schema, "{seen}");
    }
    // One setpoint message per take, in order: the turn's rows of the feed timing, as the
    // recording's metadata says.
    let turn = report["consumed"].as_u64().unwrap();
    assert!((400..500).contains(&turn), "{report}");
    assert_eq!(
        seen["metadata"]["rows_per_turn"],
        turn.to_string(),
        "{seen}"
    );
    let seqs: Vec<u64> = serde_json::from_value(seen["setpoint_seqs"].clone()).unwrap();
    assert_eq!(seqs, (0..turn).collect::<Vec<u64>>());
    // One tick message per tick run, one feedback per tick.
    assert_eq!(counts["/deburr/tick"], report["ticks"], "{counts} {report}");
    assert_eq!(counts["/deburr/feedback"], report["ticks"]);
    // One commanded-joint message per tick with a command: the rows --record-commanded wrote,
    // the same commands (the .trj keeps 9 decimals).
    let rows = trj_numbers(&commanded);
    assert_eq!(counts["/joint_states"].as_u64(), Some(rows.len() as u64));
    assert_eq!(counts["/tf"].as_u64(), Some(rows.len() as u64));
    let tick_commanded: Vec<Vec<f64>> =
        serde_json::from_value(seen["tick_commanded"].clone()).unwrap();
    assert_eq!(tick_commanded.len(), rows.len());
    for (i, (a, b)) in tick_commanded.iter().zip(&rows).enumerate() {
        assert!(close(a, b, 6e-10), "command {i}: {a:?} vs {b:?}");
    }
    // The joint states are the URDF's joints, named as it names them, of the same commands.
    let names: Vec<String> = serde_json::from_value(seen["joint_names"].clone()).unwrap();
    assert_eq!(names, JOINT_NAMES);
    let positions: Vec<Vec<f64>> = serde_json::from_value(seen["joint_positions"].clone()).unwrap();
    let model = model();
    for (i, (p, theta)) in positions.iter().zip(&tick_commanded).enumerate() {
        let q = urdf_positions(&model, &Joints::from_column_slice(theta));
        assert!(close(p, &q, 1e-12), "joint state {i}: {p:?} vs {q:?}");
    }
    // The URDF's link frames, down to the tool.
    let children: Vec<String> = serde_json::from_value(seen["tf_children"].clone()).unwrap();
    for frame in ["link_1", "link_6", "tool0", "tool"] {
        assert!(children.iter().any(|c| c == frame), "{children:?}");
    }
    assert_eq!(seen["metadata"]["frames"], "urdf");
    assert_eq!(seen["report_finished"], true);
}

#[test]
fn a_recording_reads_back_as_the_setpoints_taken_the_commands_given_and_the_report() {
    let w = World::new("mcap_readback");
    let (mcap, commanded, report) = one_turn_demo(&w);
    let rec = read_recording(&mcap).unwrap();
    assert_eq!(rec.metadata["kind"], "controller");
    // One turn of the default job: the feed timing at 66.6 mm/s, its rows the metadata's.
    assert_eq!(
        (
            rec.metadata["timing"].as_str(),
            rec.metadata["feed_mm_s"].as_str()
        ),
        ("feed", "66.6")
    );
    let turn: u64 = rec.metadata["rows_per_turn"].parse().unwrap();
    assert!((400..500).contains(&turn), "{turn}");
    assert_eq!(rec.seqs, (0..turn).collect::<Vec<u64>>());
    assert_eq!(rec.rows.dt, 0.04);
    let rows = trj_numbers(&commanded);
    assert_eq!(rec.commanded.len(), rows.len());
    for (i, (a, b)) in rec.commanded.iter().zip(&rows).enumerate() {
        assert!(close(a.as_slice(), b, 6e-10), "command {i}");
    }
    assert_eq!(
        rec.commanded_dt_s, 0.04,
        "the plan's period between commands"
    );
    assert_eq!(rec.ticks.len() as u64, report["ticks"].as_u64().unwrap());
    assert!(rec.ticks.iter().all(|t| t.feed_percent == 100));
    let reserve = rec.ticks.iter().filter_map(|t| t.reserve_setpoints);
    assert!(
        reserve.fold(0.0f64, f64::max) > 10.0,
        "a braking reserve was kept"
    );
    assert_eq!(rec.report.as_ref().unwrap()["finished"], true);

    // The setpoints taken are the plan's rows, and `plan --mcap` records the same rows.
    let (plan_trj, plan_mcap) = (w.path("plan.trj"), w.path("plan.mcap"));
    let out = w
        .cmd("plan")
        .arg("--robot")
        .arg(model_file())
        .args(["--turns", "1", "--out"])
        .arg(&plan_trj)
        .arg("--mcap")
        .arg(&plan_mcap)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let plan = trj_numbers(&plan_trj);
    let planned = read_recording(&plan_mcap).unwrap();
    assert_eq!(planned.metadata["kind"], "plan");
    assert_eq!(planned.rows.rows.len() as u64, turn);
    for (i, ((taken, recorded), written)) in rec
        .rows
        .rows
        .iter()
        .zip(&planned.rows.rows)
        .zip(&plan)
        .enumerate()
    {
        assert!(close(taken.as_slice(), written, 6e-10), "row {i}");
        assert!(close(recorded.as_slice(), written, 6e-10), "row {i}");
    }

    // `check` and `plot` read it as they read a .trj.
    let check = w
        .cmd("check")
        .arg(&mcap)
        .arg("--robot")
        .arg(model_file())
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", text(&check));
    let said = String::from_utf8_lossy(&check.stdout);
    assert!(said.contains(&format!("{turn} rows, dt 0.04 s")), "{said}");
    assert!(said.contains("position error          max"), "{said}");
    assert!(
        said.contains(&format!("commanded motion        {} commands", rows.len())),
        "{said}"
    );
    for (what, file) in [
        ("joints", &mcap),
        ("latency", &mcap),
        ("feed", &mcap),
        ("joints", &plan_mcap),
    ] {
        let png = w.path(&format!("{what}.png"));
        let mut plot = w.cmd("plot");
        plot.arg(what).arg(file).arg("-o").arg(&png);
        if what == "joints" {
            plot.arg("--robot").arg(model_file());
        }
        let out = plot.output().unwrap();
        assert!(out.status.success(), "plot {what}: {}", text(&out));
        assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    }
}

#[test]
fn a_recording_interrupted_by_sigint_is_finished_with_its_report() {
    let w = World::new("mcap_sigint");
    let mcap = w.path("run.mcap");
    let mut demo = w.cmd("demo");
    demo.args(["--turns", "5", "--record"]).arg(&mcap);
    let mut observer = Observer::new(&w);
    let p = w.spawn(demo);
    observer.wait_consumed(20, Duration::from_secs(60));
    p.signal(libc::SIGINT);
    let out = p.wait(Duration::from_secs(60));
    assert!(
        !out.status.success(),
        "an interrupted demo did not finish the job"
    );
    let rec = read_recording(&mcap).unwrap_or_else(|e| panic!("{e}\n{}", text(&out)));
    assert!(rec.seqs.len() >= 20, "{} setpoints", rec.seqs.len());
    let report = rec
        .report
        .expect("the report went in before the file was finished");
    assert_eq!(report["ending_code"], "interrupted", "{report}");
    assert_eq!(report["finished"], false);
}

#[test]
fn an_unwritable_recording_path_is_refused_before_anything_streams() {
    let w = World::new("mcap_unwritable");
    let bad = w.path("no-such-dir").join("run.mcap");
    let shown = bad.display().to_string();
    for (sub, flag) in [
        ("demo", "--record"),
        ("soak", "--record"),
        ("controller", "--record"),
        ("plan", "--mcap"),
    ] {
        let mut c = w.cmd(sub);
        c.args(["--turns", "2"]).arg(flag).arg(&bad);
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{sub}: {}", text(&out));
        assert!(
            err.contains(&format!("{flag} {shown}: cannot write the recording")),
            "{sub}: {err}"
        );
        assert!(err.contains("No such file or directory"), "{sub}: {err}");
        assert!(
            !String::from_utf8_lossy(&out.stdout).contains("consumed"),
            "{sub} streamed nothing: {}",
            text(&out)
        );
    }
}

#[test]
fn a_file_that_is_not_a_recording_is_refused_clearly() {
    let w = World::new("mcap_not_a_recording");
    let junk = w.path("junk.mcap");
    std::fs::write(&junk, b"this is not an MCAP file\n").unwrap();
    let missing = w.path("missing.mcap");
    for (args, says) in [
        (vec!["check"], "is not a readable MCAP recording"),
        (vec!["plot", "joints"], "is not a readable MCAP recording"),
        (vec!["plot", "latency"], "is not a readable MCAP recording"),
        (vec!["plot", "feed"], "is not a readable MCAP recording"),
    ] {
        for (file, expect) in [(&junk, says), (&missing, "cannot read the recording")] {
            let mut c = w.cmd(args[0]);
            c.args(&args[1..]).arg(file);
            if args[0] == "plot" {
                c.arg("-o").arg(w.path("x.png"));
            }
            let out = c.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{args:?}: {}", text(&out));
            assert!(err.contains(expect), "{args:?} {}: {err}", file.display());
            assert!(!err.contains("panicked"), "{err}");
        }
    }
}
