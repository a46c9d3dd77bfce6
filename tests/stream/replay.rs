//! Replay of a pre-recorded trajectory, `deburr planner --trj FILE`, with real processes over
//! real iceoryx2 services: a checked file is streamed row for row; a file with a limit violation,
//! a too-fast step or a pose off its target is refused before anything is published.

use crate::common;

use common::observer::Observer;
use common::{json, text, trj_rows, World};
use deburr::job::Tolerances;
use deburr::job::{BlockPath, JobSpec, Timing};
use deburr::kinematics::{forward, ReachStatus, RobotModel, TaskMode};
use deburr::stream::SetpointSource;
use deburr::stream::{replay_fingerprint, ReplayCheck, ReplaySource};
use deburr::trj;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const MINUTE: Duration = Duration::from_secs(60);
/// Rows per edge of the test plans (the smooth timing), and their time step: 4 s per edge in 400
/// rows, within every joint's speed, acceleration and jerk limits at that dt.
const POINTS: &str = "25";
const DT: &str = "0.16";
const ROWS: usize = 400;

/// `deburr plan` of the 400-row job (`POINTS` per edge, four turns).
fn plan(w: &World) -> PathBuf {
    common::plan_file(w, POINTS.parse().expect("a number"))
}

/// A copy of the trajectory at `from` with field `joint` (0-based) of row `row` (0-based) moved
/// by `delta` radians, written canonically (so only the value is wrong, never the format).
fn with_nudge(from: &Path, to: &Path, row: usize, joint: usize, delta: f64) {
    let mut t = trj::read_file(from, None).unwrap();
    t.rows[row][joint] += delta;
    trj::write_file(to, t.dt, &t.rows).unwrap();
}

/// A controller (`common::controller`: report `controller.json`, record `controller.trj`) at
/// `period_ms`, steps and the commanded motion over the plans' `DT`, giving up after
/// `idle_timeout_s`.
fn controller(w: &World, idle_timeout_s: &str, period_ms: &str) -> Command {
    common::controller(
        w,
        "controller",
        &[
            "--period-ms",
            period_ms,
            "--idle-timeout-s",
            idle_timeout_s,
            "--speed-check-period-ms",
            "160",
        ],
    )
}

/// [`controller`], started and seen ticking (its ports open) before this returns.
fn controller_ticking(w: &World, idle_timeout_s: &str, period_ms: &str) -> common::Proc {
    let mut obs = Observer::new(w);
    let c = w.spawn(controller(w, idle_timeout_s, period_ms));
    obs.wait_ticking(MINUTE);
    c
}

/// A replaying planner (`common::planner`, summary `planner.json`).
fn replay(w: &World, file: &Path) -> Command {
    replay_with(w, file, &[])
}

/// A replaying planner with `extra` arguments; the file's layout is the smooth timing's at
/// `POINTS` per edge unless `extra` gives a timing.
fn replay_with(w: &World, file: &Path, extra: &[&str]) -> Command {
    let file = file.to_str().expect("a UTF-8 temporary path");
    let mut args = vec!["--trj", file, "--points-per-edge", POINTS];
    args.extend(common::unless_given(&[("--timing", "smooth")], extra));
    common::planner(w, "planner", &args)
}

#[test]
fn a_replay_streams_the_planned_file_row_for_row() {
    let w = World::new("replayok");
    let file = plan(&w);
    let c = controller_ticking(&w, "20", "2");
    let p = w.spawn(replay(&w, &file)).wait(MINUTE);
    let c = c.wait(MINUTE);
    assert!(p.status.success(), "planner: {}", text(&p));
    assert!(c.status.success(), "controller: {}", text(&c));
    let err = String::from_utf8_lossy(&p.stderr);
    assert!(
        err.contains("replaying")
            && err.contains("400 rows")
            && err.contains("poses within tolerance"),
        "{err}"
    );

    let record = trj_rows(&w.path("controller.trj"));
    assert_eq!(record.len(), ROWS);
    assert_eq!(
        record,
        trj_rows(&file),
        "the replayed stream differs from the file"
    );
    let r = json(&w.path("controller.json"));
    assert_eq!(r["consumed"], ROWS as u64, "{r:#}");
    assert_eq!(r["first_seq"], 0, "{r:#}");
    assert_eq!(r["last_seq"], ROWS as u64 - 1, "{r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert_eq!(r["gaps"], 0, "{r:#}");
    assert_eq!(r["finished"], true, "{r:#}");

    // The fingerprint is the file's, not the planned job's.
    let fingerprint = replay_fingerprint(&std::fs::read(&file).unwrap());
    let planned = JobSpec {
        path: BlockPath {
            points_per_edge: 25,
            ..BlockPath::default()
        },
        dt: 0.16,
        timing: Timing::Smooth,
        ..JobSpec::default()
    }
    .fingerprint(&RobotModel::m16ib());
    assert_ne!(fingerprint, planned);
    let p = json(&w.path("planner.json"));
    assert_eq!(p["job_fingerprint"], fingerprint, "{p:#}");
    assert_eq!(r["job_fingerprint"], fingerprint, "{r:#}");
    assert_eq!(p["publish_loop_allocations"], 0, "{p:#}");
}

#[test]
fn a_file_off_the_path_layout_streams_with_its_own_poses_as_targets() {
    let w = World::new("replayfree");
    let full = plan(&w);
    let t = trj::read_file(&full, None).unwrap();
    // Rows 0 ..= 25: from corner 1 to corner 2, at rest at both ends (a file that stopped
    // mid-edge would ask the arm to stop from full feed at once, and is refused).
    let part = w.path("part.trj");
    trj::write_file(&part, t.dt, &t.rows[..26]).unwrap();

    // In the library: targets are the rows' own poses, errors 0, no iterations, no solve time.
    let model = RobotModel::m16ib();
    let check = ReplayCheck {
        path: BlockPath {
            points_per_edge: 25,
            ..BlockPath::default()
        },
        timing: Timing::Smooth,
        task: TaskMode::Full,
        tolerances: Tolerances::default(),
    };
    let mut source = ReplaySource::from_file(&part, &model, &check).unwrap();
    assert!(source.layout().is_none());
    assert_eq!(source.total_rows(), 26);
    source.seek(19);
    for row in 19..26u64 {
        let r = source.next_row().unwrap();
        assert_eq!(r.row, row);
        assert_eq!(r.outcome.joints, t.rows[row as usize]);
        assert_eq!(
            r.target.position,
            forward(&model, &t.rows[row as usize]).position
        );
        assert_eq!(
            (r.outcome.iterations, r.solve_ns, r.outcome.status),
            (0, 0, ReachStatus::Converged)
        );
        assert_eq!(r.outcome.position_error, 0.0);
    }
    assert!(source.next_row().is_none());

    // With the whole layout the targets are the path's, and the measured errors are the plan's.
    let mut whole = ReplaySource::from_file(&full, &model, &check).unwrap();
    assert_eq!(whole.layout().map(|p| p.turns), Some(4));
    let r = whole.next_row().unwrap();
    assert_eq!(r.target, whole.layout().unwrap().target(0));
    assert!(r.outcome.position_error > 0.0 && r.outcome.position_error <= 1e-4);

    // And through the processes.
    let c = controller_ticking(&w, "20", "2");
    let p = w.spawn(replay(&w, &part)).wait(MINUTE);
    let c = c.wait(MINUTE);
    assert!(p.status.success(), "planner: {}", text(&p));
    assert!(c.status.success(), "controller: {}", text(&c));
    assert!(
        String::from_utf8_lossy(&p.stderr).contains("poses not compared"),
        "{}",
        text(&p)
    );
    assert_eq!(trj_rows(&w.path("controller.trj")), trj_rows(&part));
}

/// Starts a controller that gives up after 2 s without a setpoint, runs the replay of `file`
/// while it waits, and checks that the planner failed with every fragment of `expected` and that
/// the controller saw nothing.
fn assert_refused_before_publishing(w: &World, file: &Path, expected: &[&str]) {
    assert_refused_with(w, file, &[], expected)
}

/// [`assert_refused_before_publishing`] of a replay with `extra` arguments.
fn assert_refused_with(w: &World, file: &Path, extra: &[&str], expected: &[&str]) {
    let c = controller_ticking(w, "2", "2");
    let p = w.spawn(replay_with(w, file, extra)).wait(MINUTE);
    let c = c.wait(MINUTE);
    assert_eq!(p.status.code(), Some(1), "planner: {}", text(&p));
    let err = String::from_utf8_lossy(&p.stderr);
    for fragment in expected
        .iter()
        .chain(&["not replayed (nothing was published)"])
    {
        assert!(
            err.contains(fragment),
            "planner stderr lacks `{fragment}`: {err}"
        );
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!c.status.success(), "controller: {}", text(&c));
    let r = json(&w.path("controller.json"));
    assert_eq!(r["consumed"], 0, "the controller received setpoints: {r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert!(
        r["ending"]
            .as_str()
            .unwrap()
            .contains("no setpoint arrived"),
        "{r:#}"
    );
    let record = w.path("controller.trj");
    assert!(
        !record.exists() || trj_rows(&record).is_empty(),
        "the controller recorded setpoints"
    );
}

#[test]
fn a_replay_with_a_limit_violation_is_refused_before_anything_is_published() {
    let w = World::new("replaylimit");
    let good = plan(&w);
    let bad = w.path("limit.trj");
    // Row 28 (line 30): joint 2 pushed from about -0.7 to beyond its limit of -2.1817.
    with_nudge(&good, &bad, 28, 1, -1.6);
    assert_refused_before_publishing(
        &w,
        &bad,
        &["limit.trj: line 30", "joint 2 =", "is outside the limits"],
    );
}

#[test]
fn a_replay_with_a_too_fast_step_is_refused_before_anything_is_published() {
    let w = World::new("replayfast");
    let good = plan(&w);
    let bad = w.path("fast.trj");
    // Row 98 (line 100): joint 1 jumps 0.6 rad, beyond 165 deg/s x 160 ms = 0.46 rad.
    with_nudge(&good, &bad, 98, 0, 0.6);
    assert_refused_before_publishing(
        &w,
        &bad,
        &[
            "fast.trj: line 100",
            "joint 1 moves",
            "time step of 0.16 s",
            "cannot be replayed",
        ],
    );
}

#[test]
fn a_replay_off_its_targets_is_refused_before_anything_is_published() {
    let w = World::new("replaypose");
    let good = plan(&w);
    let bad = w.path("pose.trj");
    // Row 200 (line 202): joint 2 off by 2 mrad (a slow step, but the tool ~2 mm off).
    with_nudge(&good, &bad, 200, 1, 0.002);
    assert_refused_before_publishing(
        &w,
        &bad,
        &[
            "pose.trj: line 202",
            "from the target of row 200",
            "beyond the tolerances",
        ],
    );
}

/// The first version's uniform timing at the same speeds: within the limits at its own dt of
/// 160 ms, but full feed into each corner; interpolated at a robot's 8 or 4 ms cycle, joint 4's
/// jerk is 4 x its limit. Refused before anything is published.
#[test]
fn a_replay_over_the_jerk_limit_after_interpolation_is_refused_before_anything_is_published() {
    let w = World::new("replayjerk");
    let file = w.path("uniform.trj");
    let o = w
        .cmd("plan")
        .args([
            "--robot",
            "seed",
            "--points-per-edge",
            POINTS,
            "--dt",
            DT,
            "--timing",
            "uniform",
        ])
        .arg("--out")
        .arg(&file)
        .output()
        .unwrap();
    // The plan says so too (and writes the file).
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("jerk 4.037 x (joint 4, line 352, 4 ms)"),
        "{}",
        text(&o)
    );
    assert_refused_with(
        &w,
        &file,
        &["--timing", "uniform"],
        &[
            "uniform.trj: line 252: beyond the joints' limits: acceleration 1.107 x (joint 4, line 252, 4 ms), jerk 4.037 x (joint 4, line 352, 4 ms)",
            "cannot be replayed",
        ],
    );
}

#[test]
fn a_killed_replay_resumes_where_the_controller_is() {
    let w = World::new("replayresume");
    let file = plan(&w);
    // 10 ms ticks: the 400 rows take 4 s, so the kill lands mid-file.
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "20", "10"));
    obs.wait_ticking(MINUTE);
    let first = w.spawn(replay(&w, &file));
    // Mid-file: 100 of the 400 rows consumed.
    obs.wait_consumed(100, MINUTE);
    first.signal(libc::SIGKILL);
    drop(first);
    let p = w.spawn(replay(&w, &file)).wait(MINUTE);
    let c = c.wait(MINUTE);
    assert!(p.status.success(), "planner: {}", text(&p));
    assert!(c.status.success(), "controller: {}", text(&c));
    let s = json(&w.path("planner.json"));
    let resumed = s["resumed_at"].as_u64().unwrap();
    assert!(resumed > 0 && resumed < ROWS as u64, "{s:#}");
    let r = json(&w.path("controller.json"));
    assert_eq!(r["consumed"], ROWS as u64, "{r:#}");
    // Setpoints still buffered when the first planner died are re-sent: dropped as duplicates.
    assert_eq!(r["gaps"], 0, "{r:#}");
    assert_eq!(r["rejected"], 0, "{r:#}");
    assert_eq!(trj_rows(&w.path("controller.trj")), trj_rows(&file));
}

#[test]
fn a_controller_mid_way_in_a_planned_job_refuses_a_replay() {
    let w = World::new("replayother");
    let file = plan(&w);
    let mut obs = Observer::new(&w);
    let c = w.spawn(controller(&w, "20", "10"));
    obs.wait_ticking(MINUTE);
    let mut planned = w.cmd("planner");
    planned.args([
        "--timing",
        "smooth",
        "--points-per-edge",
        POINTS,
        "--dt",
        DT,
    ]);
    planned.args(["--robot", "seed"]);
    planned.args(["--controller-timeout-s", "20"]);
    let planned = w.spawn(planned);
    // Mid-way: 100 of the 400 rows consumed.
    obs.wait_consumed(100, MINUTE);
    planned.signal(libc::SIGKILL);
    drop(planned);
    // The same rows, but as a replay: another job to a controller mid-way in the planned one.
    let p = w.spawn(replay(&w, &file)).wait(MINUTE);
    assert_eq!(p.status.code(), Some(1), "planner: {}", text(&p));
    let err = String::from_utf8_lossy(&p.stderr);
    assert!(err.contains("executing another job"), "{err}");
    c.signal(libc::SIGTERM);
    let c = c.wait(MINUTE);
    let r = json(&w.path("controller.json"));
    assert!(r["consumed"].as_u64().unwrap() < ROWS as u64, "{r:#}");
    assert_eq!(
        r["rejected"], 0,
        "the refused replay published nothing: {r:#}"
    );
    drop(c);
}

#[test]
fn replay_flags_that_contradict_the_file_are_refused() {
    let w = World::new("replayflags");
    let file = plan(&w);
    for flag in [["--dt", "0.01"], ["--turns", "2"], ["--profile", "seed"]] {
        let o = w
            .cmd("planner")
            .arg("--trj")
            .arg(&file)
            .args(flag)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag:?}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("cannot be used with"), "{flag:?}: {err}");
    }
    // The checks never need a controller: a missing file fails at once.
    let o = w
        .cmd("planner")
        .args(["--trj", "nowhere.trj"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("nowhere.trj"),
        "{}",
        text(&o)
    );
}
