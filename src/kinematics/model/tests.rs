//! Unit tests of the robot model and its file.

use super::*;

#[test]
fn degrees_that_overflow_in_radians_are_refused() {
    // Found while writing the fuzz/ robot_model checks: 1e308 deg/s became an infinite
    // speed limit, so every step passed the speed check.
    for (from, to, key) in [
        (
            "max_speed_deg_s = 520.0",
            "max_speed_deg_s = 1e308",
            "joint 6 max_speed_deg_s",
        ),
        ("alpha_deg = 0.0", "alpha_deg = -1e308", "joint 2 alpha_deg"),
        (
            "rpy_deg = [0.0, 25.2, 0.0]",
            "rpy_deg = [0.0, 1e308, 0.0]",
            "tool.rpy_deg[1]",
        ),
        (
            "max_accel_deg_s2 = 700.0",
            "max_accel_deg_s2 = 1e308",
            "joint 4 max_accel_deg_s2",
        ),
        (
            "max_jerk_deg_s3 = 1750.0",
            "max_jerk_deg_s3 = 1e308",
            "joint 3 max_jerk_deg_s3",
        ),
    ] {
        let text = M16IB_TOML.replacen(from, to, 1);
        let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
        assert!(e.to_string().contains("too large"), "{e}");
    }
}

#[test]
fn bad_convention_and_motion_limits_are_refused_with_the_key() {
    for (from, to, want) in [
        (
            "sign = [1, 1, 1, 1, 1, 1]",
            "sign = [1, 1, 2, 1, 1, 1]",
            "controller.sign[2] = 2; a joint's sign is 1 or -1",
        ),
        (
            "offset_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            "offset_deg = [0.0, nan, 0.0, 0.0, 0.0, 0.0]",
            "controller.offset_deg[1] = NaN is not a finite angle",
        ),
        (
            "j2_j3_coupled = false",
            "j2_j3_coupled = false\nmin_deg = [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0]",
            "only one of min_deg and max_deg",
        ),
        (
            "j2_j3_coupled = false",
            "j2_j3_coupled = false\nmin_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nmax_deg = [1.0, 1.0, 0.0, 1.0, 1.0, 1.0]",
            "controller J3: min_deg = 0 is not below max_deg = 0",
        ),
        (
            "max_accel_deg_s2 = 700.0",
            "max_accel_deg_s2 = 0.0",
            "joint 4: max_accel_deg_s2 = 0; a joint acceleration limit must be above 0",
        ),
        (
            "max_jerk_deg_s3 = 5200.0",
            "max_jerk_deg_s3 = -1.0",
            "joint 6: max_jerk_deg_s3 = -1; a joint jerk limit must be above 0",
        ),
        (
            "max_jerk_deg_s3 = 1650.0\n",
            "",
            "joint 1: max_jerk_deg_s3 is missing",
        ),
        (
            "j2_j3_coupled = false\n",
            "",
            "missing field `j2_j3_coupled`",
        ),
        (
            "name = \"FANUC M-16iB (seed model)\"",
            "name = \"x\"\nstart_guess_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 9.0]",
            "start_guess_rad: joint 6 = 9.000000000 is outside the limits",
        ),
    ] {
        let text = M16IB_TOML.replacen(from, to, 1);
        assert_ne!(text, M16IB_TOML, "{from}");
        let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
        assert!(e.to_string().contains(want), "{e}");
    }
}

#[test]
fn the_seed_models_convention_is_the_identity() {
    let m = RobotModel::m16ib();
    assert_eq!(m.convention, JointConvention::IDENTITY);
    let q = Joints::from([1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493]);
    let deg = m.convention.to_controller_deg(&q);
    for i in 0..JOINTS {
        assert!((deg[i] - q[i].to_degrees()).abs() < 1e-12);
    }
    assert!((m.convention.from_controller_deg(&deg) - q).norm() < 1e-15);
    assert_eq!(m.start_guess, None);
    assert!((m.joints[3].max_accel - 700f64.to_radians()).abs() < 1e-12);
    assert!((m.joints[5].max_jerk - 5200f64.to_radians()).abs() < 1e-12);
}

#[test]
fn built_in_accel_and_jerk_are_2x_and_10x_the_speed() {
    let m = RobotModel::m16ib();
    for (j, (accel, jerk)) in [
        (330.0, 1650.0),
        (330.0, 1650.0),
        (350.0, 1750.0),
        (700.0, 3500.0),
        (680.0, 3400.0),
        (1040.0, 5200.0),
    ]
    .into_iter()
    .enumerate()
    {
        let joint = &m.joints[j];
        assert!(
            (joint.max_accel - deg_to_rad(accel)).abs() < 1e-12,
            "J{}",
            j + 1
        );
        assert!(
            (joint.max_jerk - deg_to_rad(jerk)).abs() < 1e-12,
            "J{}",
            j + 1
        );
        assert!((joint.max_accel - 2.0 * joint.max_speed).abs() < 1e-12);
        assert!((joint.max_jerk - 10.0 * joint.max_speed).abs() < 1e-12);
    }
}

#[test]
fn accel_and_jerk_limits_are_required_finite_and_positive() {
    let cases = [
        (
            "max_accel_deg_s2 = 330.0\n",
            "",
            "joint 1: max_accel_deg_s2 is missing",
        ),
        (
            "max_accel_deg_s2 = 350.0",
            "max_accel_deg_s2 = nan",
            "joint 3 max_accel_deg_s2 = NaN is not a finite number",
        ),
        (
            "max_jerk_deg_s3 = 3500.0",
            "max_jerk_deg_s3 = inf",
            "joint 4 max_jerk_deg_s3 = inf is not a finite number",
        ),
        (
            "max_accel_deg_s2 = 680.0",
            "max_accel_deg_s2 = -2.0",
            "joint 5: max_accel_deg_s2 = -2; a joint acceleration limit must be above 0",
        ),
    ];
    for (from, to, expected) in cases {
        assert!(M16IB_TOML.contains(from), "{from}");
        let text = M16IB_TOML.replacen(from, to, 1);
        let e = RobotModel::from_toml_str(&text, "m.toml").unwrap_err();
        assert!(e.to_string().contains(expected), "{e}");
        assert!(e.to_string().starts_with("robot model m.toml"), "{e}");
    }
}

#[test]
fn built_in_model_matches_spec_table() {
    let m = RobotModel::m16ib();
    assert_eq!(m.joints[0].a, 0.15);
    assert_eq!(m.joints[3].d, 0.740);
    assert_eq!(m.joints[5].max, 7.8540);
    assert!((m.joints[0].max_speed - 165f64.to_radians()).abs() < 1e-12);
    let beta = deg_to_rad(-25.2);
    assert!((m.tool_rotation[(0, 2)] + beta.sin()).abs() < 1e-15);
    assert!((m.tool_rotation[(2, 0)] - beta.sin()).abs() < 1e-15);
    assert_eq!(m.tool_translation, Vector3::new(-0.0785, 0.0, 0.154));
}
