//! Bad input through the real binary: malformed robot models, trajectory files and arguments.
//! Each case must exit non-zero with a short error that names the place (line, key, flag) and
//! what would be accepted, and never panic or hang (the shared harness, `common::bad_input`).

use crate::common;

use common::bad_input::{assert_each_is_refused_clearly, case, Case};
use deburr::job::SEED_GUESS;
use deburr::kinematics::Joints;
use deburr::trj;
use std::path::Path;
use std::process::Command;

const DEBURR: &str = env!("CARGO_BIN_EXE_deburr");

/// The shipped model file, the base of the malformed ones.
fn m16ib() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots/m16ib.toml"))
        .unwrap()
}

/// The model file with `from` replaced by `to` once (the replacement must apply).
fn model_with(from: &str, to: &str) -> Vec<u8> {
    let base = m16ib();
    assert!(base.contains(from), "the model file has no `{from}`");
    base.replacen(from, to, 1).into_bytes()
}

/// The model file without its last [[joint]] table (five joints).
fn model_with_five_joints() -> Vec<u8> {
    let base = m16ib();
    let last = base.rfind("[[joint]]").unwrap();
    base.as_bytes()[..last].to_vec()
}

/// The model file with a seventh joint (a copy of the sixth).
fn model_with_seven_joints() -> Vec<u8> {
    let base = m16ib();
    let last = base.rfind("[[joint]]").unwrap();
    // The last joint's table alone (the collision tables follow it).
    let end = base[last..]
        .find("\n\n")
        .map_or(base.len(), |e| last + e + 1);
    format!("{base}\n{}", &base[last..end]).into_bytes()
}

/// A valid trajectory of 16 rows (the seed guess, nudged so rows differ), which `deburr check`
/// accepts; the malformed files are edits of it. The nudges are slow (0.1 mrad per row): the
/// file starts and ends at full speed, and interpolated at a robot's cycle from rest and back to
/// rest that must stay within every joint's jerk limit.
fn good_trj() -> String {
    let rows: Vec<Joints> = (0..16)
        .map(|i| Joints::from(SEED_GUESS) + Joints::repeat(i as f64 * 1e-4))
        .collect();
    let mut bytes = Vec::new();
    trj::write_to(&mut bytes, 0.04, &rows).unwrap();
    String::from_utf8(bytes).unwrap()
}

/// The good trajectory with line `line` (1-based) passed through `edit`.
fn trj_with_line(line: usize, edit: impl Fn(&str) -> String) -> Vec<u8> {
    let good = good_trj();
    let mut lines: Vec<String> = good.split('\n').map(str::to_string).collect();
    lines[line - 1] = edit(&lines[line - 1]);
    lines.join("\n").into_bytes()
}

/// The good trajectory with field `field` (0-based) of line `line` replaced by `value`.
fn trj_with_field(line: usize, field: usize, value: &'static str) -> Vec<u8> {
    trj_with_line(line, |l| {
        let mut f: Vec<&str> = l.split(' ').collect();
        f[field] = value;
        f.join(" ")
    })
}

fn cases() -> Vec<Case> {
    let bad_robot = |name, bytes: Vec<u8>, stderr: &[&str]| {
        case(
            name,
            vec![("bad.toml", bytes)],
            &["plan", "--robot", "bad.toml", "--out", "out.trj"],
            1,
            stderr,
        )
    };
    let bad_trj = |name, bytes: Vec<u8>, stderr: &[&str]| {
        case(
            name,
            vec![("bad.trj", bytes)],
            // The good file is the seed's start guess, rows for the seed's table.
            &["check", "--robot", "seed", "bad.trj"],
            1,
            stderr,
        )
    };
    let bad_plan_args = |name, args: &[&'static str], code, stderr: &[&str]| {
        let mut all = vec!["plan", "--out", "out.trj"];
        all.extend_from_slice(args);
        case(name, vec![], &all, code, stderr)
    };
    vec![
        // Robot models.
        bad_robot(
            "model with five joints",
            model_with_five_joints(),
            &["bad.toml", "has 5 [[joint]] tables", "exactly 6"],
        ),
        bad_robot(
            "model with seven joints",
            model_with_seven_joints(),
            &["has 7 [[joint]] tables", "exactly 6"],
        ),
        bad_robot(
            "model with a nan length",
            model_with("d_m = 0.740", "d_m = nan"),
            &[
                "joint 4 d_m = NaN is not a finite number",
                "`nan` and `inf` are not accepted",
            ],
        ),
        bad_robot(
            "model with an infinite tool offset",
            model_with(
                "translation_m = [-0.0785, 0.0, 0.154]",
                "translation_m = [-0.0785, inf, 0.154]",
            ),
            &["tool.translation_m[1] = inf is not a finite number"],
        ),
        bad_robot(
            "model with min >= max",
            model_with("min_rad = -2.1817", "min_rad = 2.1817"),
            &[
                "joint 2",
                "min_rad = 2.1817 is not below max_rad = 2.1817",
                "min < max",
            ],
        ),
        bad_robot(
            "model with a zero speed",
            model_with("max_speed_deg_s = 340.0", "max_speed_deg_s = 0.0"),
            &["joint 5", "max_speed_deg_s = 0", "must be above 0"],
        ),
        bad_robot(
            "model with a negative speed",
            model_with("max_speed_deg_s = 520.0", "max_speed_deg_s = -520.0"),
            &["joint 6", "max_speed_deg_s = -520", "must be above 0"],
        ),
        bad_robot(
            "model with a zero acceleration limit",
            model_with("max_accel_deg_s2 = 700.0", "max_accel_deg_s2 = 0.0"),
            &["joint 4", "max_accel_deg_s2 = 0", "must be above 0"],
        ),
        bad_robot(
            "model with a negative jerk limit",
            model_with("max_jerk_deg_s3 = 1750.0", "max_jerk_deg_s3 = -1750.0"),
            &["joint 3", "max_jerk_deg_s3 = -1750", "must be above 0"],
        ),
        bad_robot(
            "model with an infinite jerk limit",
            model_with("max_jerk_deg_s3 = 5200.0", "max_jerk_deg_s3 = inf"),
            &["joint 6 max_jerk_deg_s3 = inf is not a finite number"],
        ),
        bad_robot(
            "model without an acceleration limit",
            model_with("max_accel_deg_s2 = 330.0\n", ""),
            &[
                "joint 1: max_accel_deg_s2 is missing",
                "a number above 0 in deg/s^2",
            ],
        ),
        bad_robot(
            "model with an unknown key",
            model_with("a_m = 0.770\n", "a_m = 0.770\nlength_m = 3\n"),
            &[
                "line 41, column 1",
                "unknown field `length_m`",
                "expected one of `a_m`",
            ],
        )
        // It lists the accepted keys of the table and of the whole file.
        .long_error(),
        bad_robot(
            "model with a string where a number belongs",
            model_with("a_m = 0.770", "a_m = \"0.770\""),
            &[
                "line 40, column 7",
                "invalid type: string \"0.770\", expected f64",
            ],
        ),
        bad_robot(
            "model without a tool",
            model_with(
                "[tool]\ntranslation_m = [-0.0785, 0.0, 0.154]",
                "[fixture]\ntranslation_m = [-0.0785, 0.0, 0.154]",
            ),
            &["unknown field `fixture`"],
        ),
        bad_robot(
            "model missing the tool table",
            {
                let base = m16ib();
                let (a, b) = (
                    base.find("[tool]").unwrap(),
                    base.find("[[joint]]").unwrap(),
                );
                format!("{}{}", &base[..a], &base[b..]).into_bytes()
            },
            &[
                "missing field `tool`",
                "a [tool] table with `translation_m = [x, y, z]`",
            ],
        ),
        bad_robot(
            "model with a two-number tool offset",
            model_with(
                "translation_m = [-0.0785, 0.0, 0.154]",
                "translation_m = [-0.0785, 0.154]",
            ),
            &["line 11", "invalid length 2, expected an array of length 3"],
        ),
        bad_robot(
            "model that is not TOML",
            model_with("a_m = 0.770", "a_m = 0.770 0.1"),
            &["line 40, column 7"],
        ),
        bad_robot(
            "empty model file",
            Vec::new(),
            &["missing field `name`", "six [[joint]] tables"],
        ),
        case(
            "missing model file",
            vec![],
            &["plan", "--robot", "nowhere.toml", "--out", "out.trj"],
            1,
            &[
                "nowhere.toml: cannot read the robot model",
                "accepted: a model file, or a built-in model: m16ib20, seed",
                "No such file or directory",
            ],
        ),
        case(
            "check with a bad model",
            vec![
                ("good.trj", good_trj().into_bytes()),
                ("bad.toml", model_with_five_joints()),
            ],
            &["check", "good.trj", "--robot", "bad.toml"],
            1,
            &["has 5 [[joint]] tables"],
        ),
        // Trajectory files.
        bad_trj(
            "header count too high",
            good_trj()
                .replacen("        16", "        17", 1)
                .into_bytes(),
            &[
                "bad.trj: line 17",
                "the header says 17 points but the file has 16 rows",
            ],
        ),
        bad_trj(
            "header count too low",
            good_trj()
                .replacen("        16", "        15", 1)
                .into_bytes(),
            &["the header says 15 points but the file has 16 rows"],
        ),
        bad_trj(
            "five numbers on a row",
            trj_with_line(6, |l| {
                let f: Vec<&str> = l.split(' ').collect();
                format!("{} ", f[..5].join(" "))
            }),
            &[
                "line 6",
                "found 5 fields",
                "expected six angles with 9 decimals",
            ],
        ),
        bad_trj(
            "seven numbers on a row",
            trj_with_line(7, |l| format!("{l}0.000000000 ")),
            &["line 7", "found 7 fields"],
        ),
        bad_trj(
            "nan angle",
            trj_with_field(8, 2, "NaN"),
            &["line 8", "joint 3: `NaN` is not a finite angle"],
        ),
        bad_trj(
            "infinite angle",
            trj_with_field(9, 0, "inf"),
            &["line 9", "joint 1: `inf` is not a finite angle"],
        ),
        bad_trj(
            "angle with 7 decimals",
            trj_with_field(10, 1, "-0.7087500"),
            &[
                "line 10",
                "joint 2: `-0.7087500` is not written as `%5.9f`",
                "like `-0.708750000`",
            ],
        ),
        bad_trj(
            "angle in exponent notation",
            trj_with_field(10, 3, "1e-1"),
            &["line 10", "joint 4: `1e-1` is not written as `%5.9f`"],
        ),
        bad_trj(
            "no trailing space",
            trj_with_line(12, |l| l.trim_end().to_string()),
            &["line 12", "does not end with a space"],
        ),
        bad_trj(
            "not a number",
            trj_with_field(4, 0, "abc"),
            &["line 4", "joint 1: `abc` is not a number"],
        ),
        bad_trj(
            "empty line",
            trj_with_line(5, |_| String::new()),
            &["line 5", "the line is empty", "expected six angles"],
        ),
        bad_trj(
            "empty file",
            Vec::new(),
            &[
                "line 1",
                "the file is empty",
                "expected a header like `      1600    0.04000 `",
            ],
        ),
        bad_trj(
            "header without the printf widths",
            trj_with_line(1, |_| "16 0.04".into()),
            &[
                "line 1",
                "found `16 0.04`",
                "the writer would write `        16    0.04000 `",
            ],
        ),
        bad_trj(
            "header of words",
            trj_with_line(1, |_| "points dt".into()),
            &["line 1", "point count `points` is not a whole number"],
        ),
        bad_trj(
            "header with a zero time step",
            trj_with_line(1, |_| "        16    0.00000 ".into()),
            &[
                "line 1",
                "time step 0.00000 must be a finite number of seconds above 0",
            ],
        ),
        bad_trj(
            "last line without a newline",
            good_trj().trim_end_matches('\n').as_bytes().to_vec(),
            &["line 17", "the last line does not end with a newline"],
        ),
        bad_trj(
            "Windows line ends",
            good_trj().replace('\n', "\r\n").into_bytes(),
            &["line 1", "carriage return"],
        ),
        bad_trj(
            "not UTF-8",
            {
                let good = good_trj();
                let mut b = good.clone().into_bytes();
                b.insert(good.find('\n').unwrap() + 5, 0xff);
                b
            },
            &["line 2", "is not UTF-8"],
        ),
        bad_trj(
            "angle outside the joint limits",
            trj_with_field(5, 1, "2.500000000"),
            &["LIMIT VIOLATION, first at line 5"],
        ),
        case(
            "missing trajectory file",
            vec![],
            &["check", "nowhere.trj"],
            1,
            &["nowhere.trj", "No such file or directory"],
        ),
        case(
            "check without a file",
            vec![],
            &["check"],
            2,
            &["required arguments were not provided", "<FILE>"],
        ),
        case(
            "check with zero points per edge",
            vec![("good.trj", good_trj().into_bytes())],
            &["check", "good.trj", "--points-per-edge", "0"],
            2,
            &["'--points-per-edge <N>'", "0 is not in 1.."],
        ),
        // Arguments.
        bad_plan_args(
            "zero points per edge",
            &["--points-per-edge", "0"],
            1,
            &["--points-per-edge 0: must be at least 1"],
        ),
        bad_plan_args(
            "negative points per edge",
            &["--points-per-edge", "-3"],
            2,
            &["invalid value '-3' for '--points-per-edge <N>'"],
        ),
        bad_plan_args(
            "points per edge not a number",
            &["--points-per-edge", "many"],
            2,
            &["invalid value 'many' for '--points-per-edge <N>'"],
        ),
        bad_plan_args(
            "too many rows for one file",
            &["--timing", "smooth", "--points-per-edge", "4294967295"],
            1,
            &["68719476720 rows", "accepts at most 10000000 rows"],
        ),
        bad_plan_args(
            "zero turns",
            &["--turns", "0"],
            1,
            &["--turns 0: must be at least 1"],
        ),
        bad_plan_args(
            "nan time step",
            &["--dt", "nan"],
            1,
            &["--dt NaN: must be a finite number of seconds above 0"],
        ),
        bad_plan_args(
            "negative time step",
            &["--dt", "-1"],
            1,
            &["--dt -1: must be a finite number of seconds above 0"],
        ),
        bad_plan_args(
            "zero time step",
            &["--dt", "0"],
            1,
            &["--dt 0: must be a finite number of seconds above 0"],
        ),
        bad_plan_args(
            "infinite time step",
            &["--dt", "inf"],
            1,
            &["--dt inf: must be a finite number of seconds above 0"],
        ),
        bad_plan_args(
            "time step finer than the header",
            &["--dt", "0.000001"],
            1,
            &["--dt 0.000001", "5 decimals", "multiple of 0.00001 s"],
        ),
        bad_plan_args(
            "unknown task",
            &["--task", "sideways"],
            2,
            &[
                "invalid value 'sideways' for '--task <TASK>'",
                "possible values: full, free-spin",
            ],
        ),
        bad_plan_args(
            "unknown profile",
            &["--profile", "matlab"],
            2,
            &[
                "invalid value 'matlab' for '--profile <PROFILE>'",
                "possible values: exact, seed",
            ],
        ),
        bad_plan_args(
            "seed profile with free spin",
            &["--profile", "seed", "--task", "free-spin"],
            1,
            &["--task free-spin", "full 6-D task only; use --task full"],
        ),
        bad_plan_args(
            "unknown flag",
            &["--sideways"],
            2,
            &["unexpected argument '--sideways' found"],
        ),
        case(
            "output in a missing directory",
            vec![],
            &["plan", "--out", "nowhere/out.trj"],
            1,
            &["nowhere/out.trj", "No such file or directory"],
        ),
        case(
            "report in a missing directory",
            vec![],
            &["plan", "--out", "out.trj", "--report", "nowhere/r.json"],
            1,
            &[
                "cannot write report nowhere/r.json",
                "No such file or directory",
            ],
        ),
    ]
}

#[test]
fn the_base_inputs_are_good() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("good.trj"), good_trj()).unwrap();
    std::fs::write(dir.path().join("good.toml"), m16ib()).unwrap();
    let out = Command::new(DEBURR)
        .args(["check", "good.trj", "--robot", "good.toml"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bad_input_gets_a_clear_error_and_no_panic() {
    assert_each_is_refused_clearly(&cases(), 15);
}
