//! The collision check (issue 24) through the real binary: the default job on both models is
//! collision-free with the smallest clearance of every pair in the report and the arm at least
//! 20 mm from the block; obstacles put into the arm's way (a box across the forearm, a fixture
//! under the block's edge, a low ceiling) are refused by `plan` and `check` naming the pair and
//! the row, and the same obstacles moved clear are accepted; bad `[cell]` input is refused
//! naming the file, the key and what is accepted.

use crate::common;

use common::bad_input::{assert_each_is_refused_clearly, case, Case};
use deburr::kinematics::{frames, RobotModel};
use deburr::trj;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const DEBURR: &str = env!("CARGO_BIN_EXE_deburr");

fn m16ib20_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots/m16ib20.toml")
}

fn deburr(dir: &Path, args: &[&str]) -> Output {
    Command::new(DEBURR)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the deburr binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `deburr plan` of the default job (with `robot`: that model) writing plan.trj and plan.json
/// in `dir`, with `cell` as the job config's text (empty: no config).
fn plan(dir: &Path, robot: Option<&Path>, cell: &str) -> Output {
    let mut args = vec!["plan", "--out", "plan.trj", "--report", "plan.json"];
    let robot_text;
    if let Some(r) = robot {
        robot_text = r.display().to_string();
        args.extend(["--robot", robot_text.as_str()]);
    }
    if !cell.is_empty() {
        std::fs::write(dir.join("job.toml"), cell).unwrap();
        args.extend(["--config", "job.toml"]);
    }
    deburr(dir, &args)
}

/// `deburr check plan.trj` in `dir` with the same robot and cell.
fn check(dir: &Path, robot: Option<&Path>, cell: &str) -> Output {
    let mut args = vec!["check", "plan.trj"];
    let robot_text;
    if let Some(r) = robot {
        robot_text = r.display().to_string();
        args.extend(["--robot", robot_text.as_str()]);
    }
    if !cell.is_empty() {
        std::fs::write(dir.join("cell.toml"), cell).unwrap();
        args.extend(["--config", "cell.toml"]);
    }
    deburr(dir, &args)
}

#[test]
fn the_default_job_is_collision_free_on_both_models_with_every_pair_reported() {
    for robot in [None, Some(m16ib20_file())] {
        let dir = tempfile::tempdir().unwrap();
        let out = plan(dir.path(), robot.as_deref(), "");
        assert!(
            out.status.success(),
            "{robot:?}: {}\n{}",
            text(&out.stdout),
            text(&out.stderr)
        );
        let report: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("plan.json")).unwrap())
                .unwrap();
        let c = &report["clearance"];
        assert_eq!(c["collisions"].as_array().unwrap().len(), 0, "{c:#}");
        let pairs = c["pairs"].as_array().unwrap();
        assert!(pairs.len() > 20, "{robot:?}: {} pairs", pairs.len());
        for p in pairs {
            let d = p["min_clearance_m"].as_f64().unwrap();
            assert!(d >= 0.005, "{robot:?}: {p}");
        }
        let arm = c["arm_to_block_m"].as_f64().unwrap();
        assert!(
            arm >= 0.020,
            "{robot:?}: the arm comes {arm} m near the block"
        );
        let tool = c["tool_to_block_m"].as_f64().unwrap();
        assert!(
            tool >= 0.005,
            "{robot:?}: the tool comes {tool} m near the block"
        );
        assert!(
            text(&out.stdout).contains("arm to block"),
            "{}",
            text(&out.stdout)
        );
        let checked = check(dir.path(), robot.as_deref(), "");
        assert!(
            checked.status.success(),
            "{}\n{}",
            text(&checked.stdout),
            text(&checked.stderr)
        );
        assert!(
            text(&checked.stdout).contains("0 of"),
            "{}",
            text(&checked.stdout)
        );
    }
}

fn obstacle_box(name: &str, centre: [f64; 3], size: [f64; 3]) -> String {
    format!(
        "robot = {:?}\n\n[[cell.obstacle]]\nname = {name:?}\nshape = \"box\"\ncentre_m = [{}, {}, {}]\nsize_m = [{}, {}, {}]\n",
        m16ib20_file().display().to_string(),
        centre[0],
        centre[1],
        centre[2],
        size[0],
        size[1],
        size[2]
    )
}

/// Plans with `cell` and expects a refusal naming `name`, one of `bodies` and a row; checks
/// the written plan with the same cell and expects the same; returns the row named.
fn assert_refused(cell: &str, name: &str, bodies: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let robot = m16ib20_file();
    let out = plan(dir.path(), None, cell);
    let err = text(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{name}: {}\n{err}",
        text(&out.stdout)
    );
    let obstacle = format!("obstacle \"{name}\"");
    for (what, err) in [
        ("plan", err.clone()),
        ("check", {
            let c = check(dir.path(), Some(&robot), cell);
            assert_eq!(
                c.status.code(),
                Some(1),
                "check {name}: {}",
                text(&c.stdout)
            );
            text(&c.stderr)
        }),
    ] {
        assert!(err.contains("the motion collides"), "{what} {name}: {err}");
        assert!(err.contains(&obstacle), "{what} {name}: {err}");
        assert!(err.contains("row "), "{what} {name}: {err}");
        assert!(
            bodies
                .iter()
                .any(|b| err.contains(&format!("{b} and {obstacle}"))),
            "{what} {name}: expected one of {bodies:?}: {err}"
        );
        assert!(
            err.contains("overlap by") || err.contains("clearance"),
            "{what}: {err}"
        );
    }
}

fn assert_accepted(cell: &str, what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = plan(dir.path(), None, cell);
    assert!(
        out.status.success(),
        "{what}: {}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    let c = check(dir.path(), Some(&m16ib20_file()), cell);
    assert!(
        c.status.success(),
        "check {what}: {}\n{}",
        text(&c.stdout),
        text(&c.stderr)
    );
}

/// The M-16iB/20's default plan's frames: (forearm midpoint of row `row`, highest elbow).
fn m16ib20_landmarks(row: usize) -> ([f64; 3], f64) {
    let dir = tempfile::tempdir().unwrap();
    let out = plan(dir.path(), Some(&m16ib20_file()), "");
    assert!(out.status.success(), "{}", text(&out.stderr));
    let t = trj::read_file(&dir.path().join("plan.trj"), None).unwrap();
    let model =
        RobotModel::from_toml_str(&std::fs::read_to_string(m16ib20_file()).unwrap(), "m").unwrap();
    let f = frames(&model, &t.rows[row]);
    let mid = (f.joint_frames[3].position + f.joint_frames[4].position) / 2.0;
    let top = t
        .rows
        .iter()
        .map(|q| frames(&model, q).joint_frames[3].position.z)
        .fold(f64::MIN, f64::max);
    ([mid.x, mid.y, mid.z], top)
}

#[test]
fn obstacles_in_the_arms_way_are_refused_and_accepted_once_moved_clear() {
    let (forearm, elbow_top) = m16ib20_landmarks(800);
    // A box across the forearm's sweep at row 800.
    assert_refused(
        &obstacle_box("beam", forearm, [0.08, 0.08, 0.08]),
        "beam",
        &["link_4", "link_3", "link_5"],
    );
    let [x, y, z] = forearm;
    assert_accepted(
        &obstacle_box("beam", [x, y, z + 1.5], [0.08, 0.08, 0.08]),
        "the beam 1.5 m higher",
    );
    // A fixture standing against the block's y = 1.125 face, its top 2 cm over the edge's middle
    // (the edge is at z = 0.5165 there): in the burr's and the spindle's way.
    let fixture = |top: f64| {
        let (bottom, y0) = (0.30, 1.125);
        obstacle_box(
            "clamp",
            [0.0, y0 + 0.03, (bottom + top) / 2.0],
            [0.10, 0.06, top - bottom],
        )
    };
    assert_refused(
        &fixture(0.5365),
        "clamp",
        &["burr", "spindle", "link_6", "link_5"],
    );
    assert_accepted(&fixture(0.40), "the clamp 12 cm under the edge");
    // A low ceiling just over the highest elbow; the same 1 m higher.
    let ceiling = |bottom: f64| obstacle_box("ceiling", [0.0, 0.0, bottom + 0.05], [6.0, 6.0, 0.1]);
    assert_refused(
        &ceiling(elbow_top + 0.02),
        "ceiling",
        &["link_3", "link_4", "link_2"],
    );
    assert_accepted(&ceiling(elbow_top + 1.0), "the ceiling 1 m over the elbow");
}

fn bad_cell(name: &'static str, cell: &str, stderr: &[&'static str]) -> Case {
    case(
        name,
        vec![("job.toml", cell.as_bytes().to_vec())],
        &["plan", "--config", "job.toml", "--out", "out.trj"],
        1,
        stderr,
    )
    .outputs(&["out.trj"])
}

#[test]
fn bad_cell_input_is_refused_naming_the_file_the_key_and_what_is_accepted() {
    let obstacle = |body: &str| {
        format!("[[cell.obstacle]]\nname = \"post\"\ncentre_m = [1.0, 0.0, 0.5]\n{body}")
    };
    let cases = vec![
        bad_cell(
            "a missing mesh",
            &obstacle("shape = \"mesh\"\nfile = \"nowhere.stl\"\n"),
            &[
                "job.toml",
                "cell.obstacle[1] (\"post\").file",
                "nowhere.stl",
                "cannot read",
            ],
        ),
        bad_cell(
            "a malformed mesh",
            &obstacle("shape = \"mesh\"\nfile = \"job.toml\"\n"),
            &[
                "job.toml",
                "cell.obstacle[1] (\"post\").file",
                "binary STL",
                "ASCII STL",
            ],
        ),
        bad_cell(
            "a box of zero size",
            &obstacle("shape = \"box\"\nsize_m = [0.1, 0.0, 0.2]\n"),
            &["job.toml", "cell.obstacle[1] (\"post\").size_m", "above 0"],
        ),
        bad_cell(
            "a sphere of negative radius",
            &obstacle("shape = \"sphere\"\nradius_m = -0.1\n"),
            &[
                "job.toml",
                "cell.obstacle[1] (\"post\").radius_m = -0.1",
                "above 0",
            ],
        ),
        bad_cell(
            "a cylinder without its length",
            &obstacle("shape = \"cylinder\"\nradius_m = 0.1\n"),
            &[
                "job.toml",
                "cell.obstacle[1] (\"post\").length_m",
                "missing",
            ],
        ),
        bad_cell(
            "an unknown key",
            &obstacle("shape = \"sphere\"\nradius_m = 0.1\ncolour = \"red\"\n"),
            &[
                "job.toml",
                "unknown key cell.obstacle[1].colour",
                "name, shape, centre_m, rpy_deg, size_m, radius_m, length_m, file",
            ],
        ),
        bad_cell(
            "an unknown shape",
            &obstacle("shape = \"cone\"\nradius_m = 0.1\n"),
            &[
                "job.toml",
                "cell.obstacle[1] (\"post\").shape = \"cone\"",
                "\"box\"",
                "\"cylinder\"",
                "\"sphere\"",
                "\"mesh\"",
            ],
        ),
        bad_cell(
            "a key of another shape",
            &obstacle("shape = \"sphere\"\nradius_m = 0.1\nsize_m = [1, 1, 1]\n"),
            &[
                "job.toml",
                "cell.obstacle[1] (\"post\").size_m",
                "a sphere takes no size_m",
            ],
        ),
        bad_cell(
            "an unknown [cell] key",
            "[cell]\nceiling_z_m = 2.0\n",
            &[
                "job.toml",
                "unknown key cell.ceiling_z_m",
                "floor_z_m, obstacle",
            ],
        ),
        bad_cell(
            "a floor that is no number",
            "[cell]\nfloor_z_m = \"low\"\n",
            &["job.toml", "cell.floor_z_m", "finite number of metres"],
        ),
        case(
            "a negative clearance margin",
            vec![],
            &["plan", "--clearance-mm", "-1", "--out", "out.trj"],
            1,
            &["--clearance-mm -1", "0 or more"],
        )
        .outputs(&[]),
    ];
    assert_each_is_refused_clearly(&cases, 11);
}

/// A robot model file's text: `file` under deploy/robots with `from` replaced by `to`.
fn model_text(file: &str, from: &str, to: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("deploy/robots")
        .join(file);
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{file} has no {from:?}");
    text.replacen(from, to, 1).into_bytes()
}

#[test]
fn bad_robot_model_bodies_and_approach_flags_are_refused_naming_the_file_the_key_and_what_is_accepted(
) {
    let plan = |name, files, stderr: &[&'static str]| {
        case(
            name,
            files,
            &[
                "plan",
                "--robot",
                "model.toml",
                "--turns",
                "1",
                "--out",
                "out.trj",
            ],
            1,
            stderr,
        )
        .outputs(&["out.trj"])
    };
    let link1 = "mesh = \"m16ib20/collision/link_1.stl\"";
    let cases = vec![
        // The model's meshes are not beside it.
        plan(
            "a model's missing mesh",
            vec![("model.toml", model_text("m16ib20.toml", "", ""))],
            &[
                "[[body]] \"base_link\" mesh",
                "m16ib20/collision/base_link.stl",
                "cannot read",
            ],
        ),
        plan(
            "a model's malformed mesh",
            vec![
                ("model.toml", {
                    let deploy = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20/");
                    let text =
                        String::from_utf8(model_text("m16ib20.toml", link1, "mesh = \"bad.stl\""))
                            .unwrap();
                    text.replace("mesh = \"m16ib20/", &format!("mesh = \"{deploy}"))
                        .into_bytes()
                }),
                ("bad.stl", b"solid nothing\nthis is no facet\n".to_vec()),
            ],
            &["bad.stl", "ASCII STL"],
        ),
        plan(
            "a negative spindle radius",
            vec![(
                "model.toml",
                model_text(
                    "m16ib20.toml",
                    "spindle_radius_m = 0.030",
                    "spindle_radius_m = -0.03",
                ),
            )],
            &["model.toml", "spindle_radius_m", "-0.03"],
        ),
        plan(
            "a capsule of zero radius",
            vec![(
                "model.toml",
                model_text(
                    "m16ib.toml",
                    "dh_capsule_radius_m = 0.15",
                    "dh_capsule_radius_m = 0.0",
                ),
            )],
            &["model.toml", "dh_capsule_radius_m"],
        ),
        case(
            "an approach lift of zero",
            vec![],
            &[
                "controller",
                "--robot-link",
                "stmo://127.0.0.9",
                "--approach-lift-mm",
                "0",
            ],
            1,
            &[
                "--approach-lift-mm 0",
                "accepted a number of millimetres from 1 to 500",
            ],
        )
        .outputs(&[]),
        case(
            "an approach margin below zero",
            vec![],
            &[
                "controller",
                "--robot-link",
                "stmo://127.0.0.9",
                "--clearance-mm",
                "-2",
            ],
            1,
            &["--clearance-mm -2", "0 or more"],
        )
        .outputs(&[]),
    ];
    assert_each_is_refused_clearly(&cases, 6);
}
