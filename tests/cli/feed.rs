//! `deburr plan --feed-mm-s` and `deburr check --feed-mm-s` through the real binary on real robot files:
//! the seed's table holds 66.6 mm/s (by forward kinematics of the rows as written, in the
//! test) over at least 90 % of each edge's length within every limit at 40, 8 and 4 ms; the
//! M-16iB/20 at the seed's placement passes the check and its report names each stretch below
//! the feed; a feed with the smooth or uniform timing or the seed profile is refused, naming the
//! flag, and so are rows per edge with the feed timing (the default).

use crate::common;

use deburr::kinematics::{forward, RobotModel};
use deburr::trj;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const DEBURR: &str = env!("CARGO_BIN_EXE_deburr");

fn deburr(dir: &Path, args: &[&str]) -> Output {
    Command::new(DEBURR)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the deburr binary runs")
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn robot(file: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("deploy/robots")
        .join(file)
        .display()
        .to_string()
}

/// Plans `--feed-mm-s feed` on `robot_file` (full task, 40 ms) in `dir`; the report's JSON.
fn plan(dir: &Path, robot_file: &str, feed: &str) -> Value {
    let robot = robot(robot_file);
    let out = deburr(
        dir,
        &[
            "plan",
            "--robot",
            &robot,
            "--feed-mm-s",
            feed,
            "--task",
            "full",
            "--out",
            "f.trj",
            "--report",
            "r.json",
        ],
    );
    assert!(out.status.success(), "plan failed:\n{}", text(&out));
    common::json(&dir.join("r.json"))
}

/// `deburr check f.trj --feed-mm-s feed` on `robot_file`: exit status and output.
fn check(dir: &Path, robot_file: &str, feed: &str) -> (bool, String) {
    let robot = robot(robot_file);
    let out = deburr(
        dir,
        &["check", "f.trj", "--robot", &robot, "--feed-mm-s", feed],
    );
    (out.status.success(), text(&out))
}

/// Every ratio of the report at dt and at the servo cycles.
fn ratios(report: &Value) -> Vec<(f64, f64)> {
    let set = |s: &Value| {
        let cycle = s["cycle_ms"].as_f64().expect("cycle");
        ["speed", "accel", "jerk"]
            .iter()
            .map(|k| (cycle, s[*k]["ratio"].as_f64().expect("ratio")))
            .collect::<Vec<_>>()
    };
    let mut all = set(&report["ratios"]);
    for s in report["servo"].as_array().expect("servo") {
        all.extend(set(s));
    }
    all
}

#[test]
fn the_seed_table_holds_66_6_mm_s_over_90_percent_of_each_edge_within_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let report = plan(dir.path(), "m16ib.toml", "66.6");
    let all = ratios(&report);
    let cycles: Vec<f64> = all.iter().map(|r| r.0).collect();
    for c in [40.0, 8.0, 4.0] {
        assert!(cycles.contains(&c), "no ratios at {c} ms: {all:?}");
    }
    assert!(all.iter().all(|&(_, r)| r <= 1.0), "{all:?}");
    // The tool's speed by FK of the rows as written, in the test's own arithmetic.
    let text = std::fs::read_to_string(robot("m16ib.toml")).unwrap();
    let model = RobotModel::from_toml_str(&text, "m16ib.toml").unwrap();
    let t = trj::read_file(&dir.path().join("f.trj"), None).unwrap();
    let edge_rows: Vec<usize> = report["timing"]["edge_rows"]
        .as_array()
        .expect("a feed-timed plan says its edges' rows")
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    let per_turn: usize = edge_rows.iter().sum();
    assert_eq!(t.rows.len() % per_turn, 0, "whole turns");
    let p: Vec<_> = t.rows.iter().map(|q| forward(&model, q).position).collect();
    let feed = 0.0666;
    let mut row = 0;
    while row + 1 < p.len() {
        // The edge of `row` within its turn.
        let mut left = row % per_turn;
        let mut edge = 0;
        while left >= edge_rows[edge] {
            left -= edge_rows[edge];
            edge += 1;
        }
        let n = edge_rows[edge];
        let (mut length, mut at_feed) = (0.0, 0.0);
        for k in row..(row + n).min(p.len() - 1) {
            let step = (p[k + 1] - p[k]).norm();
            length += step;
            if (step / t.dt - feed).abs() <= 0.01 * feed {
                at_feed += step;
            }
        }
        // Every edge of every turn: its length (0.2665 m) and at least 90 % of it at the feed.
        if row + n < p.len() {
            assert!(
                (length - 0.2665).abs() < 1e-3,
                "edge {edge} at row {row}: {length} m"
            );
        }
        assert!(
            at_feed >= 0.9 * length,
            "edge {edge} at row {row}: {:.1} % of its length at the feed",
            100.0 * at_feed / length
        );
        row += n;
    }
    // The check, from the file and the flags, agrees and lists the corners' ramps.
    let (ok, out) = check(dir.path(), "m16ib.toml", "66.6");
    assert!(ok, "{out}");
    assert!(
        out.contains("feed                    66.6 mm/s commanded"),
        "{out}"
    );
    assert!(out.contains("ramp from the corner") && out.contains("verdict                 ok"));
    // Checked with another feed, the rows do not fit its layout, and the check says so.
    let (_, out) = check(dir.path(), "m16ib.toml", "70");
    assert!(
        out.contains("not a whole number of turns of the feed-timed layout's"),
        "{out}"
    );
}

#[test]
fn the_real_arm_passes_the_check_at_the_feed_and_the_report_says_where_it_drops() {
    let dir = tempfile::tempdir().unwrap();
    let report = plan(dir.path(), "m16ib20.toml", "66.6");
    assert!(ratios(&report).iter().all(|&(_, r)| r <= 1.0));
    let (ok, out) = check(dir.path(), "m16ib20.toml", "66.6");
    assert!(ok, "{out}");
    // At 66.6 mm/s no limit binds inside an edge: only the ramps from and to rest are below.
    let stretches = report["feed"]["stretches"].as_array().expect("stretches");
    assert!(!stretches.is_empty());
    for s in stretches {
        let kind = s["kind"].as_str().unwrap();
        assert!(kind.starts_with("ramp"), "{s}");
    }
    assert!(report["feed"]["min_within_share"].as_f64().unwrap() >= 0.9);
    // Faster than the arm can follow on an edge: the report says which edge and joint bound
    // it, and the plan still keeps every limit.
    let fast = plan(dir.path(), "m16ib20.toml", "300");
    assert!(ratios(&fast).iter().all(|&(_, r)| r <= 1.0));
    let (ok, out) = check(dir.path(), "m16ib20.toml", "300");
    assert!(ok, "{out}");
    let bound: Vec<&Value> = fast["feed"]["stretches"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| !s["kind"].as_str().unwrap().starts_with("ramp"))
        .collect();
    assert!(!bound.is_empty(), "{out}");
    for s in &bound {
        assert!(s["joint"].as_u64().unwrap() < 6 && s["ratio"].as_f64().unwrap() > 0.0);
        assert!(["speed", "acceleration", "jerk"].contains(&s["limit"].as_str().unwrap()));
    }
    assert!(
        out.contains("whole edge") || out.contains("slowed"),
        "{out}"
    );
}

#[test]
fn plot_feed_draws_the_tool_speed_of_a_feed_timed_file_and_needs_its_feed() {
    let dir = tempfile::tempdir().unwrap();
    plan(dir.path(), "m16ib.toml", "150");
    let robot = robot("m16ib.toml");
    let out = deburr(
        dir.path(),
        &[
            "plot",
            "feed",
            "f.trj",
            "--robot",
            &robot,
            "--feed-mm-s",
            "150",
            "-o",
            "feed.png",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let png = std::fs::read(dir.path().join("feed.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(png.len() > 20_000, "{} bytes", png.len());
    // Without the plan's feed its rows are read as the default feed's (66.6 mm/s), which they
    // are not: refused, naming the flag.
    let out = deburr(
        dir.path(),
        &["plot", "feed", "f.trj", "--robot", &robot, "-o", "feed.png"],
    );
    assert!(!out.status.success());
    assert!(text(&out).contains("--feed-mm-s"), "{}", text(&out));
}

#[test]
fn a_feed_is_refused_where_the_rows_are_not_feed_timed() {
    let dir = tempfile::tempdir().unwrap();
    let robot = robot("m16ib.toml");
    for extra in [
        ["--timing", "uniform"],
        ["--timing", "smooth"],
        ["--profile", "seed"],
    ] {
        let mut args = vec![
            "plan",
            "--robot",
            &robot,
            "--feed-mm-s",
            "66.6",
            "--out",
            "f.trj",
        ];
        args.extend(extra);
        let out = deburr(dir.path(), &args);
        assert!(!out.status.success());
        let message = text(&out);
        assert!(
            message.contains("--feed-mm-s") && message.contains("66.6"),
            "{message}"
        );
    }
    for bad in ["0", "-5", "nan", "1e9"] {
        let out = deburr(
            dir.path(),
            &[
                "plan",
                "--robot",
                &robot,
                "--feed-mm-s",
                bad,
                "--out",
                "f.trj",
            ],
        );
        assert!(!out.status.success(), "--feed-mm-s {bad} accepted");
        assert!(text(&out).contains("--feed-mm-s"), "{}", text(&out));
    }
}

#[test]
fn rows_per_edge_are_refused_with_the_feed_timing_and_taken_with_the_smooth_one() {
    let dir = tempfile::tempdir().unwrap();
    let robot = robot("m16ib.toml");
    let refused = [
        vec!["plan", "--robot", &robot, "--points-per-edge", "10"],
        vec![
            "plan",
            "--robot",
            &robot,
            "--timing",
            "feed",
            "--points-per-edge",
            "10",
        ],
        vec![
            "check",
            "f.trj",
            "--robot",
            &robot,
            "--points-per-edge",
            "10",
        ],
    ];
    std::fs::write(
        dir.path().join("f.trj"),
        "         1    0.04000 \n0 0 0 0 0 0 \n",
    )
    .unwrap();
    for args in refused {
        let out = deburr(dir.path(), &args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", text(&out));
        let message = text(&out);
        assert!(
            message.contains("--points-per-edge 10:")
                && message.contains("the feed timing (the exact profile's default)")
                && message.contains("add --timing smooth"),
            "{args:?}: {message}"
        );
        assert!(!message.contains("panicked"), "{message}");
    }
    // The same in a job config: the key's line, and what would be accepted.
    std::fs::write(
        dir.path().join("job.toml"),
        "[path]\npoints_per_edge = 10\n",
    )
    .unwrap();
    let out = deburr(dir.path(), &["config", "--check", "job.toml"]);
    assert!(!out.status.success());
    let message = text(&out);
    assert!(
        message.contains("job.toml:2:19")
            && message.contains("path.points_per_edge = 10")
            && message.contains("timing = \"smooth\""),
        "{message}"
    );
    // With the smooth timing the rows per edge are the layout: 4 x 10 rows a turn.
    let out = deburr(
        dir.path(),
        &[
            "plan",
            "--robot",
            &robot,
            "--timing",
            "smooth",
            "--points-per-edge",
            "10",
            "--turns",
            "1",
            "--dt",
            "0.4",
            "--out",
            "s.trj",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("40 rows written"), "{}", text(&out));
}
