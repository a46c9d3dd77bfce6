//! Unit tests of the job config: round trips, relative paths, errors at their key and line.

use super::*;
use crate::job::{BlockPath, Timing};
use crate::job::{JobSpec, Profile};
use crate::kinematics::TaskMode;
use deburr_ipc::{DEFAULT_LOOKAHEAD, DEFAULT_NAMESPACE};
use std::path::Path;
use std::time::Duration;

fn parse(text: &str) -> Result<JobConfig, ConfigError> {
    JobConfig::from_toml_str(text, Path::new("/cell/etc/job.toml"))
}

#[test]
fn default_is_the_default_job_and_round_trips() {
    let cfg = JobConfig::default();
    assert_eq!(cfg.job_spec(), JobSpec::default());
    cfg.validate().unwrap();
    let text = cfg.to_commented_toml();
    assert_eq!(parse(&text).unwrap(), cfg);
    assert_eq!(parse("").unwrap(), cfg, "an empty file is the default");
}

#[test]
fn every_value_round_trips_through_the_commented_text() {
    let cfg = JobConfig {
        robot: Some("/cell/etc/robots/other.toml".into()),
        path: BlockPath {
            centre: [0.1, -1.0 / 3.0, 0.7],
            radius: 0.3,
            half_width: 0.1,
            spin_reference: [1.0, 0.0, 0.0],
            points_per_edge: 7,
            turns: 2,
            ..BlockPath::default()
        },
        dt: 0.008,
        task: TaskMode::FreeSpinAndPlunge,
        profile: Profile::Exact,
        timing: Timing::Uniform,
        stream: StreamConfig {
            period_ms: 0.5,
            lookahead: 3,
            service: "cell/a-1".into(),
            iox_config: Some("/cell/etc/iox.toml".into()),
        },
        robot_link: RobotLinkConfig {
            address: Some("stmo://192.168.0.10".into()),
            start_move: 5,
            approach_speed_pct: 25.0,
            max_approach_deg: Some(2.5),
        },
        cell: crate::geometry::CellConfig {
            floor_z_m: Some(-0.25),
            obstacles: vec![
                crate::geometry::Obstacle {
                    name: "post".into(),
                    shape: crate::geometry::ObstacleShape::Cylinder {
                        radius_m: 0.05,
                        length_m: 1.5,
                    },
                    centre_m: [1.0, 0.5, 0.75],
                    rpy_deg: [0.0, 0.0, 30.0],
                },
                crate::geometry::Obstacle {
                    name: "beam".into(),
                    shape: crate::geometry::ObstacleShape::Box {
                        size_m: [2.0, 0.1, 0.1],
                    },
                    centre_m: [0.0, 0.0, 2.5],
                    rpy_deg: [0.0; 3],
                },
                crate::geometry::Obstacle {
                    name: "ball".into(),
                    shape: crate::geometry::ObstacleShape::Sphere { radius_m: 0.2 },
                    centre_m: [-1.0, 0.0, 0.5],
                    rpy_deg: [0.0; 3],
                },
            ],
        },
    };
    let text = cfg.to_commented_toml();
    assert_eq!(parse(&text).unwrap(), cfg, "{text}");
}

#[test]
fn relative_paths_are_taken_from_the_config_folder() {
    let cfg = parse("robot = \"robots/x.toml\"\n[stream]\niox_config = \"../iox.toml\"\n").unwrap();
    assert_eq!(cfg.robot.unwrap(), Path::new("/cell/etc/robots/x.toml"));
    assert_eq!(
        cfg.stream.iox_config.unwrap(),
        Path::new("/cell/etc/../iox.toml")
    );
    let abs = parse("robot = \"/opt/r.toml\"\n").unwrap();
    assert_eq!(abs.robot.unwrap(), Path::new("/opt/r.toml"));
}

#[test]
fn a_partial_file_keeps_the_other_defaults() {
    let cfg = parse("[path]\nturns = 2\n[stream]\nperiod_ms = 8\n").unwrap();
    assert_eq!(cfg.path.turns, 2);
    assert_eq!(cfg.path.points_per_edge, 100);
    assert_eq!(cfg.stream.period_ms, 8.0);
    assert_eq!(cfg.stream.period(), Duration::from_millis(8));
    assert_eq!(cfg.stream.lookahead, DEFAULT_LOOKAHEAD);
}

#[test]
fn errors_name_the_key_and_line() {
    let cases: &[(&str, &str, usize)] = &[
        ("dt = 0.04\nradiuss = 1\n", "radiuss", 2),
        ("[path]\nradiuss = 1\n", "path.radiuss", 2),
        ("[stream]\n\nperod_ms = 1\n", "stream.perod_ms", 3),
        ("[path]\nradius = -1\n", "path.radius", 2),
        ("[path]\nradius = \"big\"\n", "path.radius", 2),
        ("[path]\npoints_per_edge = 0\n", "path.points_per_edge", 2),
        ("[path]\npoints_per_edge = -3\n", "path.points_per_edge", 2),
        ("[path]\nturns = 1.5\n", "path.turns", 2),
        ("[path]\ncentre = [1, 2]\n", "path.centre", 2),
        ("[path]\nhalf_width = 0.2\n", "path.half_width", 2),
        ("task = \"sideways\"\n", "task", 1),
        ("profile = \"seed\"\ntask = \"free-spin\"\n", "task", 2),
        ("dt = 0.04\ntiming = \"fast\"\n", "timing", 2),
        ("timing = 1\n", "timing", 1),
        ("dt = 0\n", "dt", 1),
        ("[stream]\nperiod_ms = 0\n", "stream.period_ms", 2),
        ("[stream]\nlookahead = 0\n", "stream.lookahead", 2),
        ("[stream]\nservice = \"/bad\"\n", "stream.service", 2),
        ("robot = 3\n", "robot", 1),
        ("[robot_link]\nadress = 1\n", "robot_link.adress", 2),
        (
            "[robot_link]\naddress = \"udp://1.2.3.4\"\n",
            "robot_link.address",
            2,
        ),
        (
            "[robot_link]\naddress = \"stmo://1.2.3.4:60016\"\n",
            "robot_link.address",
            2,
        ),
        ("[robot_link]\nstart_move = 0\n", "robot_link.start_move", 2),
        (
            "[robot_link]\nstart_move = 11\n",
            "robot_link.start_move",
            2,
        ),
        (
            "[robot_link]\napproach_speed_pct = 0\n",
            "robot_link.approach_speed_pct",
            2,
        ),
        (
            "[robot_link]\napproach_speed_pct = 101\n",
            "robot_link.approach_speed_pct",
            2,
        ),
        (
            "[robot_link]\nmax_approach_deg = -1\n",
            "robot_link.max_approach_deg",
            2,
        ),
        ("path = 3\n", "path", 1),
    ];
    for (text, key, line) in cases {
        let e = parse(text).expect_err(text);
        assert_eq!(e.key.as_deref(), Some(*key), "{text:?} -> {e}");
        assert_eq!(e.line, Some(*line), "{text:?} -> {e}");
        let shown = e.to_string();
        assert!(
            shown.starts_with(&format!("/cell/etc/job.toml:{line}:")),
            "{shown}"
        );
        assert!(shown.contains(key), "{shown}");
    }
}

#[test]
fn a_key_invalid_only_through_another_keeps_its_name() {
    // half_width is the default, made impossible by a smaller radius: no line for it.
    let e = parse("[path]\nradius = 0.1\n").unwrap_err();
    assert_eq!(e.key.as_deref(), Some("path.half_width"));
    assert_eq!(e.line, None);
    assert!(e
        .to_string()
        .starts_with("/cell/etc/job.toml: path.half_width"));
}

#[test]
fn syntax_errors_carry_the_line() {
    let e = parse("dt = 0.04\n[path\n").unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
}

#[test]
fn overrides_replace_and_are_checked_by_flag() {
    let mut s = StreamConfig::default();
    s.apply(&StreamOverrides {
        period_ms: Some(2.0),
        lookahead: Some(8),
        ..Default::default()
    })
    .unwrap();
    assert_eq!((s.period_ms, s.lookahead), (2.0, 8));
    assert_eq!(s.service, DEFAULT_NAMESPACE);
    let e = s
        .apply(&StreamOverrides {
            period_ms: Some(0.0),
            ..Default::default()
        })
        .unwrap_err();
    assert_eq!(e.key, "--period-ms");
    assert!(e.to_string().contains("--period-ms 0: must be"), "{e}");
    let e = s
        .apply(&StreamOverrides {
            service: Some("a//b".into()),
            ..Default::default()
        })
        .unwrap_err();
    assert_eq!(e.key, "--service", "{e}");
}

#[test]
fn the_commented_text_lists_every_accepted_name() {
    let text = JobConfig::default().to_commented_toml();
    let names = TaskMode::ALL.iter().map(|t| t.name());
    let names = names.chain(Profile::ALL.iter().map(|p| p.name()));
    for name in names.chain(Timing::ALL.iter().map(|t| t.name())) {
        assert!(
            text.contains(&format!("\"{name}\"")),
            "{name} is not explained"
        );
    }
}

#[test]
fn every_task_and_profile_name_is_read_back() {
    for task in TaskMode::ALL {
        let cfg = parse(&format!("task = \"{task}\"\n")).unwrap();
        assert_eq!(cfg.task, task);
    }
    for profile in Profile::ALL {
        let cfg = parse(&format!("profile = \"{profile}\"\n")).unwrap();
        assert_eq!(cfg.profile, profile);
    }
    for timing in Timing::ALL {
        let cfg = parse(&format!("timing = \"{timing}\"\n")).unwrap();
        assert_eq!(cfg.timing, timing);
    }
}

#[test]
fn a_built_in_model_is_named_and_the_profile_picks_the_default() {
    use crate::kinematics::RobotModel;
    let name = |cfg: &JobConfig| cfg.robot_model().unwrap().name;
    // Left out: the real M-16iB/20, or the seed's table for the seed profile.
    assert_eq!(name(&parse("").unwrap()), RobotModel::m16ib20().name);
    let seed_profile = parse("profile = \"seed\"").unwrap();
    assert_eq!(name(&seed_profile), RobotModel::m16ib().name);
    assert_eq!(seed_profile.robot_source(), Path::new("seed"));
    // A built-in name stays a name (not a file beside the config) and round-trips.
    for (text, model) in [
        ("robot = \"seed\"", RobotModel::m16ib()),
        ("robot = \"m16ib20\"", RobotModel::m16ib20()),
    ] {
        let cfg = parse(text).unwrap();
        assert_eq!(
            cfg.robot.as_deref(),
            Some(Path::new(&text[9..text.len() - 1]))
        );
        assert_eq!(cfg.robot_model().unwrap(), model);
        assert_eq!(parse(&cfg.to_commented_toml()).unwrap(), cfg);
    }
    // Anything else is a file, and a missing one says what would be accepted.
    let missing = load_robot_model(Some(Path::new("/nowhere/m16.toml")), Profile::Exact)
        .unwrap_err()
        .to_string();
    assert!(
        missing.contains("/nowhere/m16.toml")
            && missing.contains("a built-in model: m16ib20, seed"),
        "{missing}"
    );
}
