//! Bad input, part two (issue 4): job values (an unreachable block, a negative radius, NaN, zero
//! points...) through `--config`, crossed limits in a robot model, replay files, and the
//! arguments of `planner`, `controller` and `demo`. `tests/cli/bad_input.rs` has the trajectory
//! files, robot models and `plan`/`check` arguments. Each case runs the real binary and must exit
//! non-zero with a short error naming the input, the place (line, key, flag) and the problem,
//! never panic or hang, and leave no output file that looks complete.

use crate::common;

use common::bad_input::{assert_each_is_refused_clearly, case, Case};
use deburr::job::SEED_GUESS;
use deburr::kinematics::Joints;
use deburr::trj;
use std::path::Path;
use std::process::Command;

const DEBURR: &str = env!("CARGO_BIN_EXE_deburr");

/// The shipped robot model with joint 3's limits crossed (min 1, max -1).
fn crossed_model() -> Vec<u8> {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots/m16ib.toml"),
    )
    .unwrap();
    let from = "min_rad = -4.0143\nmax_rad = 4.0143";
    assert!(base.contains(from));
    base.replacen(from, "min_rad = 1.0\nmax_rad = -1.0", 1)
        .into_bytes()
}

/// A trajectory of `n` slowly moving rows from the seed guess, with `edit` applied to the rows.
fn trj_file(n: usize, edit: impl Fn(&mut Vec<Joints>)) -> Vec<u8> {
    let mut rows: Vec<Joints> = (0..n)
        .map(|i| Joints::from(SEED_GUESS) + Joints::repeat(i as f64 * 1e-3))
        .collect();
    edit(&mut rows);
    let mut bytes = Vec::new();
    trj::write_to(&mut bytes, 0.04, &rows).unwrap();
    bytes
}

/// `deburr plan --config job.toml --out out.trj` with the job config `toml`.
fn bad_job(name: &'static str, toml: &str, code: i32, stderr: &[&'static str]) -> Case {
    case(
        name,
        vec![("job.toml", toml.as_bytes().to_vec())],
        &["plan", "--config", "job.toml", "--out", "out.trj"],
        code,
        stderr,
    )
    .outputs(&["out.trj"])
}

/// `deburr <sub> <args>` with no files; a controller also gets a report and a record to write.
fn bad_args(
    name: &'static str,
    sub: &'static str,
    args: &[&'static str],
    code: i32,
    stderr: &[&'static str],
) -> Case {
    let mut all = vec![sub];
    let mut outputs = vec![];
    match sub {
        "controller" | "demo" => {
            all.extend(["--report", "r.json", "--record", "rec.trj"]);
            outputs.extend(["r.json", "rec.trj"]);
        }
        "planner" => {
            all.extend(["--report", "p.json"]);
            outputs.push("p.json");
        }
        _ => {}
    }
    all.extend_from_slice(args);
    case(name, vec![], &all, code, stderr).outputs(&outputs)
}

/// A case with files.
fn with_files(c: Case, files: Vec<(&'static str, Vec<u8>)>) -> Case {
    c.files(files)
}

fn cases() -> Vec<Case> {
    let accepted_service = "segments of ASCII letters, digits";
    vec![
        // Job values through the job config.
        bad_job(
            "unreachable block (moved 2 m away)",
            "[path]\ncentre = [0.0, 3.0, 0.3]\n",
            1,
            &[
                "no IK branch can do this job at block centre [0.0, 3.0, 0.3]",
                "branches 0, 1, 2, 3, 4, 5, 6, 7: row 0 (edge 0, 0 % along): the pose is out of reach",
                "move the block (--block-centre",
            ],
        ),
        bad_job(
            "negative radius",
            "[path]\nradius = -0.25\n",
            1,
            &[
                "job.toml:2:10",
                "path.radius = -0.25",
                "must be a finite number above 0",
            ],
        ),
        bad_job(
            "zero radius",
            "[path]\nradius = 0.0\n",
            1,
            &["job.toml:2:10", "path.radius = 0", "above 0"],
        ),
        bad_job(
            "square wider than the sphere",
            "[path]\nhalf_width = 0.2\n",
            1,
            &[
                "job.toml:2:14",
                "path.half_width = 0.2",
                "below radius / sqrt(2) = 0.176777",
            ],
        ),
        bad_job(
            "NaN in the centre",
            "[path]\ncentre = [nan, 1.0, 0.3]\n",
            1,
            &[
                "job.toml:2:10",
                "path.centre = [NaN, 1.0, 0.3]",
                "three finite numbers",
            ],
        ),
        bad_job(
            "zero points per edge",
            "[path]\npoints_per_edge = 0\n",
            1,
            &["job.toml:2:19", "path.points_per_edge = 0", "at least 1"],
        ),
        bad_job(
            "negative points per edge",
            "[path]\npoints_per_edge = -3\n",
            1,
            &[
                "job.toml:2:19",
                "path.points_per_edge = -3",
                "whole number of setpoints per edge from 1",
            ],
        ),
        bad_job(
            "fractional points per edge",
            "[path]\npoints_per_edge = 2.5\n",
            1,
            &["job.toml:2:19", "expected a whole number", "found a float"],
        ),
        bad_job(
            "zero turns",
            "[path]\nturns = 0\n",
            1,
            &["job.toml:2:9", "path.turns = 0", "at least 1"],
        ),
        bad_job(
            "NaN time step",
            "dt = nan\n",
            1,
            &[
                "job.toml:1:6",
                "dt = NaN",
                "finite number of seconds above 0",
            ],
        ),
        bad_job(
            "negative time step",
            "dt = -0.04\n",
            1,
            &["job.toml:1:6", "dt = -0.04", "above 0"],
        ),
        bad_job(
            "zero spin reference",
            "[path]\nspin_reference = [0.0, 0.0, 0.0]\n",
            1,
            &["job.toml:2:18", "path.spin_reference", "non-zero direction"],
        ),
        bad_job(
            "a radius in words",
            "[path]\nradius = \"big\"\n",
            1,
            &[
                "job.toml:2:10",
                "path.radius = \"big\"",
                "expected a number (metres)",
            ],
        ),
        bad_job(
            "unknown key",
            "[path]\nwidth = 1\n",
            1,
            &[
                "job.toml:2:1",
                "unknown key path.width",
                "accepted in [path]: centre, radius",
            ],
        ),
        bad_job(
            "unknown task",
            "task = \"sideways\"\n",
            1,
            &[
                "job.toml:1:8",
                "task = \"sideways\"",
                "accepted: \"full\", \"free-spin\"",
            ],
        ),
        bad_job(
            "unknown profile",
            "profile = \"matlab\"\n",
            1,
            &[
                "job.toml:1:11",
                "profile = \"matlab\"",
                "accepted: \"exact\", \"seed\"",
            ],
        ),
        bad_job(
            "not TOML",
            "[path\nradius = 1\n",
            1,
            &["job.toml:1:6", "unclosed table"],
        ),
        bad_job(
            "robot file that is not there",
            "robot = \"nowhere.toml\"\n",
            1,
            &["job.toml", "robot: nowhere.toml is not a readable file"],
        ),
        with_files(
            bad_job(
                "robot model with crossed limits (from the config)",
                "robot = \"crossed.toml\"\n",
                1,
                &[
                    "crossed.toml",
                    "joint 3: min_rad = 1 is not below max_rad = -1",
                    "min < max",
                ],
            ),
            vec![
                ("job.toml", b"robot = \"crossed.toml\"\n".to_vec()),
                ("crossed.toml", crossed_model()),
            ],
        ),
        Case {
            name: "job config that is not there",
            files: vec![],
            args: vec!["plan", "--config", "nowhere.toml", "--out", "out.trj"],
            code: 1,
            stderr: vec![
                "nowhere.toml: cannot read the job config".into(),
                "No such file or directory".into(),
            ],
            outputs: vec!["out.trj"],
            long_error: false,
        },
        bad_args(
            "plan into a directory",
            "plan",
            &["--timing", "smooth", "--points-per-edge", "1", "--turns", "1", "--out", "."],
            1,
            &["cannot write .: it is a directory", "give a file name"],
        ),
        // The streaming planner: every check before it connects to iceoryx2.
        bad_args(
            "planner with a NaN time step",
            "planner",
            &["--dt", "nan"],
            1,
            &["--dt NaN: must be a finite number of seconds above 0"],
        ),
        bad_args(
            "planner with zero points per edge",
            "planner",
            &["--points-per-edge", "0"],
            1,
            &["--points-per-edge 0: must be at least 1"],
        ),
        with_files(
            bad_args(
                "planner with a crossed-limits model",
                "planner",
                &["--robot", "crossed.toml"],
                1,
                &[
                    "robot model crossed.toml",
                    "joint 3: min_rad = 1 is not below max_rad = -1",
                ],
            ),
            vec![("crossed.toml", crossed_model())],
        ),
        bad_args(
            "planner with lookahead 0",
            "planner",
            &["--lookahead", "0"],
            1,
            &["--lookahead 0: ", "1 to 16384"],
        ),
        bad_args(
            "planner with a refill mark of 0",
            "planner",
            &["--refill-below", "0"],
            1,
            &["--refill-below 0: accepted 1 to 64 (the lookahead)"],
        ),
        bad_args(
            "planner with a refill mark above the lookahead",
            "planner",
            &["--lookahead", "16", "--refill-below", "17"],
            1,
            &["--refill-below 17: accepted 1 to 16 (the lookahead)"],
        ),
        bad_args(
            "planner on a bad service name",
            "planner",
            &["--service", "bad//name"],
            1,
            &[
                "--service",
                "\"bad//name\"",
                "empty segment ('//')",
                accepted_service,
            ],
        ),
        bad_args(
            "planner with a zero controller timeout",
            "planner",
            &["--controller-timeout-s", "0"],
            1,
            &["--controller-timeout-s 0: accepted a number of seconds above 0"],
        ),
        bad_args(
            "planner with a negative controller timeout",
            "planner",
            &["--controller-timeout-s", "-1"],
            1,
            &["--controller-timeout-s -1: accepted a number of seconds above 0"],
        ),
        bad_args(
            "planner with a zero send wait",
            "planner",
            &["--max-send-wait-ms", "0"],
            1,
            &["--max-send-wait-ms 0: accepted 1 or more milliseconds"],
        ),
        bad_args(
            "planner with an unknown flag",
            "planner",
            &["--frobnicate"],
            2,
            &["unexpected argument '--frobnicate' found"],
        ),
        bad_args(
            "replay of a missing file",
            "planner",
            &["--trj", "nowhere.trj"],
            1,
            &[
                "--trj nowhere.trj: not replayed",
                "cannot read nowhere.trj",
                "No such file or directory",
            ],
        ),
        bad_args(
            "replay with a time step of its own",
            "planner",
            &["--trj", "x.trj", "--dt", "0.01"],
            2,
            &["'--trj <FILE.trj>' cannot be used with '--dt <S>'"],
        ),
        with_files(
            bad_args(
                "replay outside the joint limits",
                "planner",
                &["--trj", "bad.trj", "--robot", "seed"],
                1,
                &[
                    "bad.trj: line 7",
                    "joint 2 = -2.500000000 is outside the limits [-2.1817, 2.1817]",
                    "nothing was published",
                ],
            ),
            vec![("bad.trj", trj_file(10, |r| r[5][1] = -2.5))],
        ),
        with_files(
            bad_args(
                "replay with a too-fast step",
                "planner",
                &["--trj", "fast.trj"],
                1,
                &[
                    "fast.trj: line 5",
                    "joint 1 moves 0.2",
                    "time step of 0.04 s",
                    "cannot be replayed",
                ],
            ),
            vec![(
                "fast.trj",
                trj_file(10, |r| {
                    for q in r.iter_mut().skip(3) {
                        q[0] += 0.2;
                    }
                }),
            )],
        ),
        with_files(
            bad_args(
                "replay of a file without rows",
                "planner",
                &["--trj", "empty.trj"],
                1,
                &["empty.trj: line 1", "holds no rows"],
            ),
            vec![("empty.trj", trj_file(0, |_| {}))],
        ),
        with_files(
            bad_args(
                "replay of a file whose count is wrong",
                "planner",
                &["--trj", "short.trj"],
                1,
                &[
                    "short.trj: line 11",
                    "the header says 11 points but the file has 10 rows",
                ],
            ),
            vec![("short.trj", {
                let text = String::from_utf8(trj_file(10, |_| {})).unwrap();
                text.replacen("        10", "        11", 1).into_bytes()
            })],
        ),
        // The controller: every check before it opens its services.
        bad_args(
            "controller with a zero period",
            "controller",
            &["--period-ms", "0"],
            1,
            &["--period-ms 0: ", "0.1 to 10000"],
        ),
        bad_args(
            "controller with a NaN period",
            "controller",
            &["--period-ms", "nan"],
            1,
            &["--period-ms NaN: ", "0.1 to 10000"],
        ),
        bad_args(
            "controller with a negative period",
            "controller",
            &["--period-ms", "-5"],
            1,
            &["--period-ms -5: ", "0.1 to 10000"],
        ),
        bad_args(
            "controller with a period of minutes",
            "controller",
            &["--period-ms", "20000"],
            1,
            &["--period-ms 20000: ", "0.1 to 10000"],
        ),
        bad_args(
            "controller with lookahead 0",
            "controller",
            &["--lookahead", "0"],
            1,
            &["--lookahead 0: ", "1 to 16384"],
        ),
        bad_args(
            "controller with too much lookahead",
            "controller",
            &["--lookahead", "100000"],
            1,
            &["--lookahead 100000: ", "1 to 16384"],
        ),
        bad_args(
            "controller on a bad service name",
            "controller",
            &["--service", "bad//name"],
            1,
            &[
                "--service",
                "\"bad//name\"",
                "empty segment ('//')",
                accepted_service,
            ],
        ),
        bad_args(
            "controller on an empty service name",
            "controller",
            &["--service", ""],
            1,
            &["--service", "it is empty", accepted_service],
        ),
        bad_args(
            "controller on a service name with a leading slash",
            "controller",
            &["--service", "/deburr"],
            1,
            &["--service", "starts or ends with '/'"],
        ),
        bad_args(
            "controller with a zero idle timeout",
            "controller",
            &["--idle-timeout-s", "0"],
            1,
            &["--idle-timeout-s 0: accepted a number of seconds above 0"],
        ),
        bad_args(
            "controller with a real-time priority of 0",
            "controller",
            &["--rt", "--rt-priority", "0"],
            1,
            &["--rt-priority 0: accepted 1 to 99"],
        ),
        bad_args(
            "controller with a negative real-time priority",
            "controller",
            &["--rt", "--rt-priority", "-3"],
            1,
            &["--rt-priority -3: accepted 1 to 99"],
        ),
        bad_args(
            "controller spinning without --rt",
            "controller",
            &["--rt-spin-us", "50"],
            1,
            &["--rt-spin-us 50: accepted with --rt only"],
        ),
        bad_args(
            "controller spinning for half its period",
            "controller",
            &["--rt", "--period-ms", "1", "--rt-spin-us", "500"],
            1,
            &["--rt-spin-us 500: accepted 0 to 1000 and under half the period (500 us)"],
        ),
        bad_args(
            "controller with a zero speed-check period",
            "controller",
            &["--speed-check-period-ms", "0"],
            1,
            &["--speed-check-period-ms 0: accepted a number of milliseconds above 0"],
        ),
        with_files(
            bad_args(
                "controller with a crossed-limits model",
                "controller",
                &["--robot", "crossed.toml"],
                1,
                &[
                    "robot model crossed.toml",
                    "joint 3: min_rad = 1 is not below max_rad = -1",
                ],
            ),
            vec![("crossed.toml", crossed_model())],
        ),
        bad_args(
            "controller with a missing model",
            "controller",
            &["--robot", "nowhere.toml"],
            1,
            &[
                "nowhere.toml: cannot read the robot model", "accepted: a model file, or a built-in model: m16ib20, seed",
                "No such file or directory",
            ],
        ),
        bad_args(
            "controller with an unknown flag",
            "controller",
            &["--frobnicate"],
            2,
            &["unexpected argument '--frobnicate' found"],
        ),
        bad_args(
            "controller with a feed of 0 %",
            "controller",
            &["--feed", "0"],
            2,
            &[
                "invalid value '0' for '--feed <PCT>'",
                "0 is not in 1..=100",
            ],
        ),
        bad_args(
            "controller with a feed of 150 %",
            "controller",
            &["--feed", "150"],
            2,
            &[
                "invalid value '150' for '--feed <PCT>'",
                "150 is not in 1..=100",
            ],
        ),
        // The demo checks both sides before it starts either.
        bad_args(
            "demo with a zero period",
            "demo",
            &["--period-ms", "0"],
            1,
            &["--period-ms 0: ", "0.1 to 10000"],
        ),
        bad_args(
            "demo with lookahead 0",
            "demo",
            &["--lookahead", "0"],
            1,
            &["--lookahead 0: ", "1 to 16384"],
        ),
        bad_args(
            "demo on a bad service name",
            "demo",
            &["--service", "bad//name"],
            1,
            &["--service", "empty segment ('//')"],
        ),
    ]
}

#[test]
fn an_unreachable_block_is_refused_before_any_file_is_written() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("job.toml"),
        "[path]\ncentre = [0.0, 3.0, 0.3]\n",
    )
    .unwrap();
    let out = Command::new(DEBURR)
        .args(["plan", "--config", "job.toml", "--out", "out.trj"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(!dir.path().join("out.trj").exists());
    // A plan that fails on the way still leaves a file the strict reader rejects (the seed
    // profile plans from its own guess, without the search).
    let out = Command::new(DEBURR)
        .args([
            "plan",
            "--config",
            "job.toml",
            "--profile",
            "seed",
            "--out",
            "seed.trj",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = trj::read_file(&dir.path().join("seed.trj"), None).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("the header says 1600 points but the file has"),
        "{message}"
    );
}

#[test]
fn bad_job_values_and_arguments_get_a_clear_error_and_no_panic() {
    assert_each_is_refused_clearly(&cases(), 30);
}
