//! The job config through the real binary: `deburr config --print-default` parses back to the
//! same job (the same plan file, byte for byte), command-line flags override the file, and
//! unknown keys and bad values are errors naming the file, line and key.

use deburr::config::JobConfig;
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn deburr() -> Command {
    Command::new(env!("CARGO_BIN_EXE_deburr"))
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("run deburr")
}

fn ok(cmd: &mut Command) -> Output {
    let out = run(cmd);
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    out
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, text).unwrap();
    path
}

/// The header line of a .trj file: row count and dt.
fn header(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn the_printed_default_plans_byte_identically_to_the_built_in_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let printed = dir.path().join("printed.toml");
    ok(deburr()
        .args(["config", "--print-default", "-o"])
        .arg(&printed));
    let stdout = ok(deburr().args(["config", "--print-default"])).stdout;
    assert_eq!(
        std::fs::read(&printed).unwrap(),
        stdout,
        "-o and stdout differ"
    );

    // The same job and fingerprint through the library.
    let cfg = JobConfig::from_file(&printed).unwrap();
    assert_eq!(cfg, JobConfig::default());
    assert_eq!(cfg.job_spec(), JobSpec::default());
    // The default model is the built-in M-16iB/20.
    let model = RobotModel::m16ib20();
    assert_eq!(
        cfg.job_spec().fingerprint(&cfg.robot_model().unwrap()),
        JobSpec::default().fingerprint(&model)
    );

    // The same plan file through the binary.
    let a = dir.path().join("defaults.trj");
    let b = dir.path().join("from_config.trj");
    ok(deburr().arg("plan").arg("--out").arg(&a));
    ok(deburr()
        .arg("plan")
        .arg("--config")
        .arg(&printed)
        .arg("--out")
        .arg(&b));
    let (a, b) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // The feed timing's rows on the default robot.
    let rows = JobSpec {
        initial_guess: model.start_guess.expect("the model has a start guess"),
        ..JobSpec::default()
    }
    .path_for(&model)
    .rows();
    assert_eq!(header_of(&a), format!("{rows:10}    0.04000 "));
    assert!(
        a == b,
        "the plan from the printed config differs from the default plan"
    );
}

fn header_of(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .next()
        .unwrap_or("")
        .to_string()
}

#[test]
fn command_line_flags_override_the_config_which_overrides_the_default() {
    // Small jobs of the smooth timing, slow enough for the joints' limits (4 s or more per
    // edge): `plan` exits 1 on a plan beyond them.
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(
        dir.path(),
        "job.toml",
        "dt = 0.4\ntiming = \"smooth\"\n[path]\npoints_per_edge = 10\nturns = 2\n",
    );
    let out = dir.path().join("a.trj");
    ok(deburr()
        .arg("plan")
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&out));
    assert_eq!(header(&out), "        80    0.40000 ", "file over default");
    ok(deburr()
        .arg("plan")
        .arg("--config")
        .arg(&cfg)
        .args(["--turns", "1", "--dt", "0.5", "--out"])
        .arg(&out));
    assert_eq!(header(&out), "        40    0.50000 ", "flags over file");
    // A flag that makes the job impossible is named as the flag.
    let o = run(deburr()
        .arg("plan")
        .arg("--config")
        .arg(&cfg)
        .args(["--points-per-edge", "0", "--out"])
        .arg(&out));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--points-per-edge 0"), "{err}");
}

#[test]
fn unknown_keys_are_errors_naming_the_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key, line) in [
        ("dt = 0.04\nperiod = 40\n", "period", 2),
        ("[path]\nradius = 0.25\nradiuss = 0.3\n", "path.radiuss", 3),
        (
            "[stream]\nperiod_ms = 8\nlook_ahead = 8\n",
            "stream.look_ahead",
            3,
        ),
        ("[block]\nradius = 0.25\n", "block", 1),
    ] {
        let cfg = write(dir.path(), "job.toml", text);
        for args in [
            vec!["plan", "--out", "never.trj", "--config"],
            vec!["config", "--check"],
        ] {
            let o = run(deburr().current_dir(dir.path()).args(&args).arg(&cfg));
            assert_eq!(o.status.code(), Some(1), "{text:?}");
            let err = String::from_utf8_lossy(&o.stderr);
            let at = format!("{}:{line}:", cfg.display());
            assert!(err.contains(&at), "{text:?}: no {at} in {err}");
            assert!(
                err.contains(&format!("unknown key {key}")),
                "{text:?}: {err}"
            );
            assert!(err.contains("accepted"), "{text:?}: {err}");
        }
    }
    assert!(!dir.path().join("never.trj").exists());
}

#[test]
fn bad_values_are_errors_naming_the_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key, line) in [
        ("[path]\nradius = -1\n", "path.radius", 2),
        ("[path]\npoints_per_edge = 0\n", "path.points_per_edge", 2),
        ("[path]\nturns = \"four\"\n", "path.turns", 2),
        ("[path]\ncentre = [0.0, 1.0]\n", "path.centre", 2),
        ("task = \"sideways\"\n", "task", 1),
        ("\nprofile = \"matlab\"\n", "profile", 2),
        ("dt = -0.04\n", "dt", 1),
        ("[stream]\nperiod_ms = 0\n", "stream.period_ms", 2),
        ("[stream]\nlookahead = 0\n", "stream.lookahead", 2),
        ("[stream]\nlookahead = 100000\n", "stream.lookahead", 2),
        (
            "[stream]\nservice = \"deburr//m16ib\"\n",
            "stream.service",
            2,
        ),
    ] {
        let cfg = write(dir.path(), "job.toml", text);
        let o = run(deburr()
            .arg("plan")
            .arg("--out")
            .arg(dir.path().join("never.trj"))
            .arg("--config")
            .arg(&cfg));
        assert_eq!(o.status.code(), Some(1), "{text:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        let at = format!("{}:{line}:", cfg.display());
        assert!(err.contains(&at), "{text:?}: no {at} in {err}");
        assert!(err.contains(key), "{text:?}: no {key} in {err}");
        assert!(!err.contains("panicked"), "{err}");
        let e = JobConfig::from_file(&cfg).unwrap_err();
        assert_eq!(e.key.as_deref(), Some(key), "{text:?}: {e}");
        assert_eq!(e.line, Some(line), "{text:?}: {e}");
    }
    assert!(!dir.path().join("never.trj").exists());
}

/// The built-in model file with another name and joint 1's link length nudged, as a calibrated
/// model of a real cell would be: the fingerprint tells whether it was read.
fn calibrated_model() -> String {
    let builtin = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/robots/m16ib.toml"),
    )
    .unwrap();
    let text = builtin
        .replacen(
            "name = \"FANUC M-16iB (seed model)\"",
            "name = \"calibrated cell 3\"",
            1,
        )
        .replacen("a_m = 0.15\n", "a_m = 0.151\n", 1);
    assert_eq!(text.matches("calibrated cell 3").count(), 1);
    assert!(text.contains("a_m = 0.151\n"));
    text
}

#[test]
fn a_relative_robot_path_is_taken_from_the_config_folder() {
    let dir = tempfile::tempdir().unwrap();
    let custom = calibrated_model();
    write(dir.path(), "cell/robots/custom.toml", &custom);
    let cfg_path = write(
        dir.path(),
        "cell/job.toml",
        // Not coarser: at 5 points an edge and 0.8 s the motion between rows takes the burr to
        // the collision check's 5 mm margin from the block (issue 24).
        "robot = \"robots/custom.toml\"\ndt = 0.4\ntiming = \"smooth\"\n[path]\npoints_per_edge = 10\nturns = 1\n",
    );
    let cfg = JobConfig::from_file(&cfg_path).unwrap();
    assert_eq!(
        cfg.robot.as_deref(),
        Some(dir.path().join("cell/robots/custom.toml").as_path())
    );
    let loaded = cfg.robot_model().unwrap();
    assert_eq!(loaded.name, "calibrated cell 3");
    assert_eq!(loaded.joints[0].a, 0.151);
    assert_ne!(
        cfg.job_spec().fingerprint(&loaded),
        cfg.job_spec().fingerprint(&RobotModel::m16ib())
    );

    // Through the binary, from another working directory: the path is the config's, not the cwd's.
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let out = ok(deburr()
        .current_dir(&elsewhere)
        .args(["plan", "--out", "p.trj", "--config"])
        .arg(&cfg_path));
    assert_eq!(header(&elsewhere.join("p.trj")), "        40    0.40000 ");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("calibrated cell 3"), "{text}");
    let checked = ok(deburr()
        .current_dir(&elsewhere)
        .args(["config", "--check"])
        .arg(&cfg_path));
    let checked = String::from_utf8_lossy(&checked.stdout);
    assert!(
        checked.contains(&format!("{:016x}", cfg.job_spec().fingerprint(&loaded))),
        "{checked}"
    );

    // The file next to the working directory only, not next to the config: an error naming
    // the key and the resolved path.
    let moved = write(
        dir.path(),
        "other/job.toml",
        "robot = \"robots/custom.toml\"\n",
    );
    write(&elsewhere, "robots/custom.toml", &custom);
    let o = run(deburr()
        .current_dir(&elsewhere)
        .args(["plan", "--out", "q.trj", "--config"])
        .arg(&moved));
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    let resolved = dir.path().join("other/robots/custom.toml");
    assert!(err.contains("robot"), "{err}");
    assert!(err.contains(&resolved.display().to_string()), "{err}");
    assert!(!elsewhere.join("q.trj").exists());
}

#[test]
fn a_robot_flag_overrides_the_config_and_is_taken_from_the_working_directory() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "robots/custom.toml", &calibrated_model());
    let cfg = write(
        dir.path(),
        "cfg/job.toml",
        // Not coarser: at 2 points an edge the motion between the corners takes the burr
        // under the collision check's 5 mm margin from the block (issue 24).
        "dt = 0.4\ntiming = \"smooth\"\n[path]\npoints_per_edge = 10\nturns = 1\n",
    );
    let out = ok(deburr()
        .current_dir(dir.path())
        .args([
            "plan",
            "--out",
            "p.trj",
            "--robot",
            "robots/custom.toml",
            "--config",
        ])
        .arg(&cfg));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("calibrated cell 3"), "{text}");
}
