//! The robot link's approach checked for collisions (issue 24), as real processes: the planner,
//! `deburr controller --robot-link` and the robot emulator (`deburr robot-sim`, which records
//! what it executed). From the robot's home the real M-16iB/20 is routed through the via
//! position above the first row, the report shows the approach's smallest clearance at or above
//! the margin, and the emulator's record of the approach, checked here against the same bodies,
//! keeps every pair (the burr's tip zone too, away from the first row) clear of the margin. An
//! obstacle in the approach's way (a job config `[[cell.obstacle]]`) is refused before any
//! motion command is sent: the emulator received none. So is one in the job's own way (a
//! fixture where the tool passes at the third corner): the link checks the job's motion at the
//! robot's cycle against the same bodies before it starts.

use crate::common;

use common::stmo::RobotSim;
use common::{planner, serial, text, World};
use deburr::app::{via_position, ApproachCheck, DEFAULT_APPROACH_LIFT_MM};
use deburr::config::JobConfig;
use deburr::geometry::{CellConfig, BLOCK, BURR_TIP};
use deburr::kinematics::{forward, RobotModel};
use deburr::offline;
use std::path::Path;
use std::time::Duration;

const M16IB20: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");

/// One turn of the real arm at 40 ms rows, as planner and controller take it (the smooth timing's
/// 100 rows an edge: the fixture's row below is counted in them).
const JOB: [&str; 8] = [
    "--turns", "1", "--dt", "0.04", "--timing", "smooth", "--robot", M16IB20,
];

fn model() -> RobotModel {
    RobotModel::from_toml_str(&std::fs::read_to_string(M16IB20).unwrap(), M16IB20).unwrap()
}

/// The first row of `deburr plan` of [`JOB`], controller degrees.
fn first_row_deg(w: &World, model: &RobotModel) -> [f64; 6] {
    let out = w.path("plan.trj");
    let run = w
        .cmd("plan")
        .args(JOB)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    let q = deburr::trj::read_file(&out, None).unwrap().rows[0];
    model.convention.to_controller_deg(&q)
}

/// The emulator at its power-on home (all joints 0) at 8 ms, the planner of [`JOB`] and the
/// controller streaming to the emulator (`extra` after the job), to their ends.
fn run_from_home(
    w: &World,
    extra: &[&str],
) -> (
    std::process::Output,
    serde_json::Value,
    common::stmo::SimEnd,
) {
    let sim = RobotSim::start(&["--robot", M16IB20, "--start-move", "3"]);
    let _planner = w.spawn(planner(w, "planner", &JOB));
    let mut c = w.cmd("controller");
    c.env("NO_COLOR", "1")
        .arg("--report")
        .arg(w.path("controller.json"))
        .args(JOB)
        .args(["--robot-link", &format!("stmo://{}", sim.addr)])
        .args(["--start-move", "3"])
        .args(["--approach-speed", "30"])
        .args(["--link-rt-priority", common::stmo::RT_PRIORITY])
        .args(["--idle-timeout-s", "20"])
        .args(extra);
    let controller = w.spawn(c).wait(Duration::from_secs(300));
    let report = common::json_if_written(&w.path("controller.json"));
    let end = sim.finish(Duration::from_secs(10));
    (controller, report, end)
}

#[test]
fn the_real_m16ib20_from_home_is_routed_through_the_via_position_clear_of_the_margin() {
    let _serial = serial();
    let w = World::new("link_approach_home");
    let model = model();
    let first = first_row_deg(&w, &model);
    let (out, report, sim) = run_from_home(&w, &[]);
    assert!(
        out.status.success(),
        "{}\nsim: {:#}",
        text(&out),
        sim.report
    );
    let link = &report["link"];
    let approach = &link["approach"];
    assert!(
        approach["route"].as_str().unwrap().contains("via position"),
        "{approach:#}"
    );
    assert_eq!(approach["margin_mm"], 5.0, "{approach:#}");
    let clearance = approach["min_clearance_mm"].as_f64().unwrap();
    assert!(clearance >= 5.0, "{approach:#}");
    assert!(
        text(&out).contains("robot link approach: through the via position"),
        "{}",
        text(&out)
    );
    assert_eq!(
        sim.report["faults"],
        serde_json::json!([]),
        "{:#}",
        sim.report
    );
    for what in ["velocity", "acceleration", "jerk"] {
        let v = sim.report["max_ratio"][what].as_f64().unwrap();
        assert!(v <= 1.0, "robot {what} ratio {v}: {:#}", sim.report);
    }

    // What the robot executed: from home through the via onto the first row.
    let record = sim.record.expect("the emulator's record");
    let cycles = link["approach_cycles"].as_u64().unwrap() as usize;
    let executed = &record.rows[..cycles];
    let deg = |q| model.convention.to_controller_deg(q);
    let via: [f64; 6] = serde_json::from_value(approach["via_deg"][0].clone()).unwrap();
    let near = |a: [f64; 6], b: [f64; 6]| (0..6).all(|i| (a[i] - b[i]).abs() < 1e-6);
    assert!(
        executed.iter().any(|q| near(deg(q), via)),
        "the via was not executed"
    );
    assert!(near(deg(&executed[cycles - 1]), first));
    let goal = forward(&model, &model.convention.from_controller_deg(&first)).position;
    let lifted = forward(&model, &model.convention.from_controller_deg(&via)).position;
    assert!(((lifted - goal).norm() - 0.05).abs() < 1e-3);

    // The executed approach against the same bodies, independently of the controller's check:
    // no pair closer than 5 mm, the burr's tip zone against the block included wherever the
    // tool point is more than the lift from the first row's.
    let cfg = JobConfig::load(None).unwrap();
    let job = cfg.job_spec();
    let scene = offline::scene_for(&model, Some(Path::new(M16IB20)), &job.path, &cfg.cell).unwrap();
    let with_tip = scene.with_pair_checked(BURR_TIP, BLOCK).unwrap();
    let mut poses = scene.poses();
    let mut smallest = f64::INFINITY;
    for (n, q) in executed.iter().enumerate() {
        let far = (forward(&model, q).position - goal).norm() > DEFAULT_APPROACH_LIFT_MM * 1e-3;
        let s = if far { &with_tip } else { &scene };
        s.pose(q, &mut poses);
        s.pairs_within(&mut poses, 0.005, |pair, d| {
            let (a, b) = s.pair_names(pair);
            panic!(
                "executed approach cycle {n}: {a} / {b} at {:.1} mm",
                d * 1e3
            );
        });
        let (tip, block) = (
            s.body_index(BURR_TIP).unwrap(),
            s.body_index(BLOCK).unwrap(),
        );
        if far {
            smallest = smallest.min(s.distance((tip.min(block), tip.max(block)), &poses));
        }
    }
    println!(
        "approach from home: {cycles} cycles, smallest clearance {clearance:.1} mm ({}), burr tip to block away from the first row {:.1} mm",
        approach["closest_pair"],
        smallest * 1e3
    );
}

/// A job config with one `[[cell.obstacle]]`: a sphere `name` of `radius_m` at `p` (base frame).
fn sphere_obstacle(
    w: &World,
    name: &str,
    p: nalgebra::Vector3<f64>,
    radius_m: f64,
) -> std::path::PathBuf {
    let config = w.path("cell.toml");
    std::fs::write(
        &config,
        format!(
            "[[cell.obstacle]]\nname = \"{name}\"\nshape = \"sphere\"\ncentre_m = [{}, {}, {}]\nradius_m = {radius_m}\n",
            p.x, p.y, p.z
        ),
    )
    .unwrap();
    config
}

#[test]
fn an_obstacle_in_the_approachs_way_is_refused_before_any_motion_command_is_sent() {
    let _serial = serial();
    let w = World::new("link_approach_blocked");
    let model = model();
    let first = first_row_deg(&w, &model);
    // A ball round the tool point halfway (in joint space) from home to the via position.
    let cfg = JobConfig::load(None).unwrap();
    let scene = offline::scene_for(
        &model,
        Some(Path::new(M16IB20)),
        &cfg.job_spec().path,
        &CellConfig::default(),
    )
    .unwrap();
    let check = ApproachCheck {
        scene,
        clearance_m: 0.005,
        lift_m: DEFAULT_APPROACH_LIFT_MM * 1e-3,
        block_centre: cfg.job_spec().path.centre,
    };
    let via = via_position(&model, &check, &first).unwrap();
    let mid: [f64; 6] = std::array::from_fn(|i| via[i] / 2.0);
    let p = forward(&model, &model.convention.from_controller_deg(&mid)).position;
    let config = sphere_obstacle(&w, "beam", p, 0.04);
    let config = config.to_str().unwrap();
    let (out, _, sim) = run_from_home(&w, &["--config", config]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    for part in [
        "the approach to the job's first position collides",
        "through the via position",
        "direct joint move",
        "sample ",
        "(t = ",
        "and obstacle \"beam\"",
        "nothing was commanded",
    ] {
        assert!(err.contains(part), "{part}: {err}");
    }
    // Nothing moved: the emulator received and executed no motion command.
    assert_eq!(sim.report["commands"], 0, "{:#}", sim.report);
    assert_eq!(sim.report["executed"], 0, "{:#}", sim.report);
}

#[test]
fn an_obstacle_in_the_jobs_way_is_refused_before_any_motion_command_is_sent() {
    let _serial = serial();
    let w = World::new("link_job_blocked");
    let model = model();
    first_row_deg(&w, &model);
    // A ball at the tool point of row 200 (the third corner), far from the approach.
    let rows = deburr::trj::read_file(&w.path("plan.trj"), None)
        .unwrap()
        .rows;
    let p = forward(&model, &rows[200]).position;
    let config = sphere_obstacle(&w, "fixture", p, 0.02);
    let config = config.to_str().unwrap();
    let (out, _, sim) = run_from_home(&w, &["--config", config]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    for part in [
        "the job's motion at the robot's cycle collides",
        "obstacle \"fixture\"",
        "nothing was commanded",
    ] {
        assert!(err.contains(part), "{part}: {err}");
    }
    // The row named is where the tool nears the fixture: before row 200, not at the start.
    let row: usize = err
        .split("collides: row ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no row named: {err}"));
    assert!((100..=200).contains(&row), "row {row}: {err}");
    assert_eq!(sim.report["commands"], 0, "{:#}", sim.report);
    assert_eq!(sim.report["executed"], 0, "{:#}", sim.report);
}
