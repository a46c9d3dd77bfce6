//! `deburr soak` with the real processes (the planner as a child process of the soak, the
//! controller in it) over real iceoryx2 services, each test in its own iceoryx2 prefix: the
//! default job (the feed timing) at 1, 2 and 4 ms periods passes every check; a robot whose speed limit
//! the plan exceeds makes the verdict FAIL with a non-zero exit; the real 40 ms runs are
//! `#[ignore]`d (run them with `cargo test --release --test stream -- --ignored soak::`).

use crate::common;

use common::{default_plan_rows, json, plan_rows, serial, text, trj_rows, World};
use std::process::Output;
use std::time::Duration;

/// The check names of the verdict, in the order they are printed.
const CHECKS: [&str; 6] = [
    "job finished",
    "once, in order",
    "no underrun",
    "on target",
    "commanded motion within the limits",
    "memory flat",
];

/// Runs `deburr soak` in `w` with `args`, a report and a record, within `timeout`.
fn soak(w: &World, args: &[&str], timeout: Duration) -> Output {
    // The soaks check "no underrun" and tick timing: one at a time.
    let _serial = serial();
    let mut c = w.cmd("soak");
    c.arg("--report").arg(w.path("soak.json"));
    c.arg("--record").arg(w.path("record.trj"));
    c.args(common::unless_given(&[common::TEST_ROBOT], args));
    let out = w.spawn(c).wait(timeout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{}", text(&out));
    out
}

/// A soak of the default job (or with `smooth`, the smooth timing at that many points per
/// edge) at `period_ms` passes every check, and its figures agree with what the record file and
/// `deburr plan` say independently.
fn soak_passes(name: &str, smooth: Option<u32>, period_ms: &str, timeout: Duration) {
    let w = World::new(name);
    let points = smooth.map(|n| n.to_string());
    let mut args = vec!["--period-ms", period_ms];
    let expected = match &points {
        Some(n) => {
            args.extend(["--timing", "smooth", "--points-per-edge", n]);
            plan_rows(&w, smooth.unwrap_or_default())
        }
        None => default_plan_rows(&w),
    };
    let total = expected.len() as u64;
    let out = soak(&w, &args, timeout);
    assert!(out.status.success(), "{}", text(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    for check in CHECKS {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(check))
            .unwrap_or_else(|| panic!("no line for check {check:?}: {}", text(&out)));
        assert!(line.contains(" PASS "), "{line}\n{}", text(&out));
    }
    assert!(
        stdout.contains("soak verdict: PASS (6 checks)"),
        "{}",
        text(&out)
    );
    // The job's line counts the rows a turn as the plan lays them out.
    let err = String::from_utf8_lossy(&out.stderr);
    let turn = if smooth.is_some() {
        "4 turns of 4 x "
    } else {
        " + "
    };
    assert!(
        err.contains(&format!("soak: {total} setpoints (")) && err.contains(turn),
        "{err}"
    );

    let r = json(&w.path("soak.json"));
    assert_eq!(r["verdict"], "PASS", "{r:#}");
    assert_eq!(r["passed"], true, "{r:#}");
    assert_eq!(r["total_rows"], total, "{r:#}");
    let checks = r["checks"].as_array().expect("checks");
    let names: Vec<&str> = checks.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, CHECKS, "{r:#}");
    assert!(checks.iter().all(|c| c["passed"] == true), "{r:#}");
    let c = &r["controller"];
    assert_eq!(c["consumed"], total, "{r:#}");
    assert_eq!(c["first_seq"], 0, "{r:#}");
    assert_eq!(c["last_seq"], total - 1, "{r:#}");
    assert_eq!(c["underruns"], 0, "{r:#}");
    assert_eq!(c["duplicates"], 0, "{r:#}");
    assert_eq!(c["rejected"], 0, "{r:#}");
    assert_eq!(c["finished"], true, "{r:#}");
    let period_ns = (period_ms.parse::<f64>().unwrap() * 1e6).round() as u64;
    assert_eq!(c["period_ns"], period_ns, "{r:#}");
    let after = c["rss_bytes"]["after_first_turn"]
        .as_u64()
        .expect("sampled");
    let end = c["rss_bytes"]["at_end"].as_u64().unwrap();
    assert!(after > 0 && end.abs_diff(after) <= 1 << 20, "{r:#}");

    // The figures, for the run's log (`--nocapture`).
    eprintln!("{name}:\n{stdout}");

    // Independently of the soak's own checks: what the controller consumed is the plan.
    assert_eq!(
        trj_rows(&w.path("record.trj")),
        expected,
        "the consumed rows differ from deburr plan's"
    );
}

#[test]
fn soak_of_the_default_job_at_1_ms_passes() {
    soak_passes("soak1ms", None, "1", Duration::from_secs(60));
}

#[test]
fn soak_of_the_default_job_at_2_ms_passes() {
    soak_passes("soak2ms", None, "2", Duration::from_secs(60));
}

#[test]
fn soak_of_the_smooth_timing_at_4_ms_passes() {
    soak_passes("soak4ms", Some(100), "4", Duration::from_secs(90));
}

/// A robot model whose joint 1 may turn 1 deg/s only: the plan (made for 165 deg/s) steps
/// faster, so the controller refuses the second setpoint and the soak must say FAIL.
#[test]
fn soak_fails_when_the_controller_refuses_a_step() {
    let w = World::new("soakslow");
    let model = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/deploy/robots/m16ib.toml"
    ))
    .unwrap();
    let slow = model.replacen("max_speed_deg_s = 165.0", "max_speed_deg_s = 1.0", 1);
    assert_ne!(slow, model, "the model file's first speed limit moved");
    let robot = w.path("slow.toml");
    std::fs::write(&robot, slow).unwrap();
    let out = soak(
        &w,
        // Uniform timing: full feed from the first step, so seq 1 is already too fast (the smooth
        // timing starts at rest and is refused later).
        &[
            "--period-ms",
            "2",
            "--robot",
            robot.to_str().unwrap(),
            "--timing",
            "uniform",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let finished = stdout
        .lines()
        .find(|l| l.starts_with("job finished"))
        .unwrap_or_else(|| panic!("{}", text(&out)));
    assert!(
        finished.contains(" FAIL ") && finished.contains("refused setpoint seq 1: joint 1 steps"),
        "{finished}"
    );
    let in_order = stdout
        .lines()
        .find(|l| l.starts_with("once, in order"))
        .unwrap();
    assert!(
        in_order.contains(" FAIL ") && in_order.contains("consumed 1 of 1600"),
        "{in_order}"
    );
    assert!(stdout.contains("soak verdict: FAIL"), "{}", text(&out));

    let r = json(&w.path("soak.json"));
    assert_eq!(r["verdict"], "FAIL", "{r:#}");
    assert_eq!(r["passed"], false, "{r:#}");
    assert_eq!(r["controller"]["rejected"], 1, "{r:#}");
    assert_eq!(r["controller"]["finished"], false, "{r:#}");
}

/// A soak of a single turn cannot compare memory after the first turn: refused up front.
#[test]
fn soak_of_one_turn_is_refused_clearly() {
    let w = World::new("soakoneturn");
    let out = soak(
        &w,
        &["--turns", "1", "--period-ms", "2"],
        Duration::from_secs(30),
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--turns 1") && err.contains("at least 2 turns"),
        "{err}"
    );
    assert!(
        !w.path("soak.json").exists(),
        "no report for a soak that never ran"
    );
}

/// The real job at the real period: the default job's setpoints (about 1730) at 40 ms, about
/// 70 s. Run with `cargo test --release --test stream -- --ignored soak::`.
#[test]
#[ignore = "the real 40 ms run takes about 70 s: cargo test --release --test stream -- --ignored soak::"]
fn soak_real_40_ms_default_job() {
    soak_passes("soak40ms", None, "40", Duration::from_secs(180));
}

/// The long real job: 1000 points per edge, 16000 setpoints at 40 ms, about 11 minutes.
/// Run with `cargo test --release --test stream -- --ignored soak::`.
#[test]
#[ignore = "the real 40 ms run of 16000 setpoints takes about 11 minutes: cargo test --release --test stream -- --ignored soak::"]
fn soak_real_40_ms_16000_setpoints() {
    soak_passes(
        "soak40ms16000",
        Some(1000),
        "40",
        Duration::from_secs(20 * 60),
    );
}

/// The block elsewhere, on the real arm: the soak's planner child plans the block where the
/// soak was told it stands (every plan flag goes to the child), and the arm is told exactly
/// the rows `deburr plan` writes for that placement.
#[test]
fn a_soak_with_the_block_elsewhere_streams_that_placements_plan() {
    let w = World::new("soakcentre");
    let job = [
        "--robot",
        "m16ib20",
        "--task",
        "free-spin",
        "--block-centre=0,1.2,0",
        "--turns",
        "2",
    ];
    let planned = w.path("plan.trj");
    let run = w
        .cmd("plan")
        .args(job)
        .arg("--out")
        .arg(&planned)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    let mut args = job.to_vec();
    args.extend(["--period-ms", "2"]);
    let out = soak(&w, &args, Duration::from_secs(120));
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(
        trj_rows(&w.path("record.trj")),
        trj_rows(&planned),
        "the soak streamed another placement's rows"
    );
}
