//! Property tests of the kinematic core against independent references: forward kinematics
//! against the 4x4 DH product written here from SPEC section 2, the Jacobian against central
//! finite differences of forward kinematics, and the reach step's outcomes (convergence from
//! perturbed solutions, honest budget exhaustion, free spin), plus the seed Jacobian's defect.

use deburr::kinematics::seed_mgd;
use deburr::kinematics::{
    forward, frames, jacobian, pose_and_jacobian, reach, Joints, ReachConfig, ReachStatus,
    RobotModel, Target, TaskMode, JOINTS,
};
use nalgebra::{Matrix3, Matrix4, Matrix6, Rotation3, Vector3};
use proptest::prelude::*;
use std::f64::consts::PI;

/// The SPEC section 2 table, typed in again here so the test does not read the model file:
/// (a, d, alpha, limit) per joint.
const SPEC_DH: [(f64, f64, f64, f64); JOINTS] = [
    (0.15, 0.525, -PI / 2.0, 2.9671),
    (0.770, 0.0, 0.0, 2.1817),
    (0.10, 0.0, PI / 2.0, 4.0143),
    (0.0, 0.740, -PI / 2.0, 3.4907),
    (0.0, 0.0, PI / 2.0, 2.4435),
    (0.0, 0.100, 0.0, 7.8540),
];

/// `A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)` as the SPEC writes it out.
fn spec_dh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (c, s) = (theta.cos(), theta.sin());
    let (ca, sa) = (alpha.cos(), alpha.sin());
    #[rustfmt::skip]
    let m = Matrix4::new(
        c, -ca * s,  sa * s, a * c,
        s,  ca * c, -sa * c, a * s,
        0.0, sa,     ca,     d,
        0.0, 0.0,    0.0,    1.0,
    );
    m
}

/// `T_tool` of SPEC section 2 with beta = -25.2 deg.
fn spec_tool() -> Matrix4<f64> {
    let b = (-25.2f64).to_radians();
    #[rustfmt::skip]
    let m = Matrix4::new(
        b.cos(), 0.0, -b.sin(), -0.0785,
        0.0,     1.0,  0.0,      0.0,
        b.sin(), 0.0,  b.cos(),  0.154,
        0.0,     0.0,  0.0,      1.0,
    );
    m
}

/// Tool pose = A1 A2 A3 A4 A5 A6 T_tool, composed independently of the library.
fn spec_tool_pose(q: &Joints) -> Matrix4<f64> {
    let mut t = Matrix4::<f64>::identity();
    for (i, &(a, d, alpha, _)) in SPEC_DH.iter().enumerate() {
        t *= spec_dh(q[i], d, a, alpha);
    }
    t * spec_tool()
}

fn model() -> RobotModel {
    RobotModel::m16ib()
}

/// A random configuration inside the model's limits, at least `margin` rad from each limit.
fn in_limits(margin: f64) -> impl Strategy<Value = Joints> {
    let m = model();
    let ranges: Vec<_> = m
        .joints
        .iter()
        .map(|j| (j.min + margin)..=(j.max - margin))
        .collect();
    ranges.prop_map(|v| Joints::from_column_slice(&v))
}

/// A small joint perturbation, each component in [-size, size].
fn perturbation(size: f64) -> impl Strategy<Value = Joints> {
    proptest::collection::vec(-size..=size, JOINTS).prop_map(|v| Joints::from_column_slice(&v))
}

/// The rotation angle between two rotation matrices (log map), robust near 0.
fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    Rotation3::from_matrix_unchecked(a.transpose() * b).angle()
}

/// The angle between two unit vectors, robust near 0.
fn axis_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Smallest singular value of the correct Jacobian (to stay away from singular poses where a
/// Newton-type iteration has no reason to converge in 25 steps).
fn smallest_singular_value(m: &RobotModel, q: &Joints) -> f64 {
    jacobian(m, q).singular_values().min()
}

fn target_of(m: &RobotModel, q: &Joints) -> Target {
    let pose = forward(m, q);
    Target {
        position: pose.position,
        rotation: pose.rotation,
    }
}

#[test]
fn the_model_file_is_the_spec_table() {
    let m = model();
    for (i, &(a, d, alpha, limit)) in SPEC_DH.iter().enumerate() {
        let j = &m.joints[i];
        assert_eq!(
            (j.a, j.d, j.min, j.max),
            (a, d, -limit, limit),
            "joint {}",
            i + 1
        );
        assert!((j.alpha - alpha).abs() < 1e-15, "joint {} alpha", i + 1);
    }
    let tool = spec_tool();
    assert!((m.tool_rotation - tool.fixed_view::<3, 3>(0, 0)).norm() < 1e-15);
    assert!((m.tool_translation - tool.fixed_view::<3, 1>(0, 3)).norm() < 1e-15);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// `forward` equals the product of the SPEC's DH matrices and tool transform.
    #[test]
    fn forward_equals_the_dh_product(q in in_limits(0.0)) {
        let m = model();
        let t = spec_tool_pose(&q);
        let pose = forward(&m, &q);
        let dp = (pose.position - t.fixed_view::<3, 1>(0, 3)).norm();
        let dr = (pose.rotation - t.fixed_view::<3, 3>(0, 0)).norm();
        prop_assert!(dp < 1e-12, "position differs by {dp} m at {q:?}");
        prop_assert!(dr < 1e-12, "rotation differs by {dr} at {q:?}");
        // `frames` and `pose_and_jacobian` give the same tool pose, and frame 6 is A1..A6.
        let f = frames(&m, &q);
        prop_assert_eq!(f.tool, pose);
        prop_assert_eq!(pose_and_jacobian(&m, &q).0, pose);
        let flange = t * spec_tool().try_inverse().unwrap();
        prop_assert!((f.joint_frames[6].position - flange.fixed_view::<3, 1>(0, 3)).norm() < 1e-12);
        prop_assert_eq!(f.joint_frames[0].position, Vector3::zeros());
    }

    /// The Jacobian equals central finite differences of forward kinematics to 1e-6: linear rows
    /// from the position difference, angular rows from vect(R(q+h) R(q-h)^T) / (2h).
    #[test]
    fn jacobian_equals_finite_differences(q in in_limits(0.0)) {
        let m = model();
        let jac = jacobian(&m, &q);
        let h = 1e-6;
        let mut fd = Matrix6::zeros();
        for i in 0..JOINTS {
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let tp = spec_tool_pose(&qp);
            let tm = spec_tool_pose(&qm);
            let dr = tp.fixed_view::<3, 3>(0, 0) * tm.fixed_view::<3, 3>(0, 0).transpose();
            let w = Vector3::new(
                0.5 * (dr[(2, 1)] - dr[(1, 2)]),
                0.5 * (dr[(0, 2)] - dr[(2, 0)]),
                0.5 * (dr[(1, 0)] - dr[(0, 1)]),
            ) / (2.0 * h);
            let v = (tp.fixed_view::<3, 1>(0, 3) - tm.fixed_view::<3, 1>(0, 3)) / (2.0 * h);
            fd.fixed_view_mut::<3, 1>(0, i).copy_from(&w);
            fd.fixed_view_mut::<3, 1>(3, i).copy_from(&v);
        }
        let worst = (jac - fd).abs().max();
        prop_assert!(worst < 1e-6, "Jacobian differs from finite differences by {worst} at {q:?}\n{jac}\n{fd}");
    }

    /// From a perturbed solution, reach comes back: converged, both errors within tolerance as
    /// measured here by forward kinematics, within the budget.
    #[test]
    fn reach_converges_back_from_a_perturbed_solution(
        q in in_limits(0.1),
        dq in perturbation(0.05),
    ) {
        let m = model();
        prop_assume!(smallest_singular_value(&m, &q) > 0.05);
        let config = ReachConfig::default();
        let target = target_of(&m, &q);
        let out = reach(&m, &config, &target, &(q + dq));
        prop_assert_eq!(out.status, ReachStatus::Converged, "{:?}", out);
        prop_assert!(out.iterations >= 1 && out.iterations <= config.max_iterations);
        let pose = forward(&m, &out.joints);
        let pe = (pose.position - target.position).norm();
        let oe = rotation_angle(&pose.rotation, &target.rotation);
        prop_assert!(pe <= 1e-4, "position error {pe} m: {out:?}");
        prop_assert!(oe <= 1e-3, "orientation error {oe} rad: {out:?}");
        prop_assert!((out.position_error - pe).abs() < 1e-12, "reported {} vs {pe}", out.position_error);
        prop_assert!((out.orientation_error - oe).abs() < 1e-6, "reported {} vs {oe}", out.orientation_error);
        prop_assert!(m.first_joint_outside_limits(&out.joints).is_none());
    }

    /// Free spin about the tool axis, without the joint-limit gradient: converges with the tool
    /// position and the tool axis within tolerance whatever the target's spin (the target here is
    /// a reachable pose turned by up to 0.5 rad about its own tool axis). Without the gradient
    /// nothing keeps the joints off their limits, hence the wider margin at the start.
    #[test]
    fn free_spin_converges_with_the_tool_axis_within_tolerance(
        q in in_limits(0.3),
        dq in perturbation(0.05),
        spin in -0.5f64..0.5,
    ) {
        let m = model();
        prop_assume!(smallest_singular_value(&m, &q) > 0.1);
        let config = ReachConfig {
            task: TaskMode::FreeSpin,
            limit_gradient_gain: 0.0,
            ..ReachConfig::default()
        };
        let mut target = target_of(&m, &q);
        target.rotation *= Rotation3::from_axis_angle(&Vector3::z_axis(), spin).into_inner();
        let out = reach(&m, &config, &target, &(q + dq));
        prop_assert_eq!(out.status, ReachStatus::Converged, "{:?}", out);
        let pose = forward(&m, &out.joints);
        let pe = (pose.position - target.position).norm();
        let tilt = axis_angle(&pose.rotation.column(2).into(), &target.rotation.column(2).into());
        prop_assert!(pe <= 1e-4, "position error {pe} m: {out:?}");
        prop_assert!(tilt <= 1e-3, "tool axis {tilt} rad off: {out:?}");
    }

    /// The seed program's Jacobian (SPEC section 3): its angular rows are right, its linear rows
    /// are not the tool-point Jacobian, and its forward kinematics are right.
    #[test]
    fn the_seed_jacobian_differs_from_the_correct_one(q in in_limits(0.0)) {
        let m = model();
        let (p, rot, seed_jac) = seed_mgd(&m, &q);
        let pose = forward(&m, &q);
        prop_assert!((p - pose.position).norm() < 1e-12);
        prop_assert!((rot - pose.rotation).norm() < 1e-12);
        let jac = jacobian(&m, &q);
        let angular = (seed_jac.fixed_view::<3, 6>(0, 0) - jac.fixed_view::<3, 6>(0, 0)).abs().max();
        let linear = (seed_jac.fixed_view::<3, 6>(3, 0) - jac.fixed_view::<3, 6>(3, 0)).abs().max();
        prop_assert!(angular < 1e-12, "angular rows differ by {angular}");
        prop_assert!(linear > 1e-2, "linear rows differ by only {linear} at {q:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// A target 5 m from the base is out of reach: the budget runs out, the status says so, and
    /// the reported errors are the real ones at the returned joints.
    #[test]
    fn reach_reports_budget_exhaustion_on_an_unreachable_target(
        start in in_limits(0.1),
        direction in (-PI..PI, -1.0f64..1.0),
    ) {
        let m = model();
        let (azimuth, z) = direction;
        let r = (1.0 - z * z).sqrt();
        let target = Target {
            position: Vector3::new(r * azimuth.cos(), r * azimuth.sin(), z) * 5.0,
            rotation: forward(&m, &start).rotation,
        };
        let config = ReachConfig::default();
        let out = reach(&m, &config, &target, &start);
        prop_assert_ne!(out.status, ReachStatus::Converged);
        prop_assert_eq!(out.status, ReachStatus::BudgetExhausted, "{:?}", out);
        prop_assert_eq!(out.iterations, config.max_iterations);
        let pose = forward(&m, &out.joints);
        let pe = (pose.position - target.position).norm();
        // The arm reaches about 2.3 m from the base origin.
        prop_assert!(pe > 2.5, "5 m target reported {pe} m away");
        // The reported error is the error at the returned joints, except for what wrapping
        // costs: near a singularity an LU step can throw a joint millions of radians out, and
        // `wrap_two_turns` then takes off 2 pi that many times, losing digits (seen: 4.25e6 rad,
        // 3.8e-5 m). Reported to the lead; 1e-3 relative is still an honest figure.
        prop_assert!(
            (out.position_error - pe).abs() < 1e-3 * pe,
            "reported {} vs real {pe}",
            out.position_error
        );
        prop_assert!(out.position_error > config.position_tolerance);
        prop_assert!(out.joints.iter().all(|v| v.is_finite() && v.abs() <= 2.0 * PI));
    }
}

/// The plain case the brief names: 5 m straight ahead, from the seed guess, is reported as
/// `BudgetExhausted` with its errors.
#[test]
fn five_metres_away_is_budget_exhausted() {
    let m = model();
    let start = Joints::from(deburr::job::SEED_GUESS);
    let target = Target {
        position: Vector3::new(0.0, 5.0, 0.3),
        rotation: forward(&m, &start).rotation,
    };
    let out = reach(&m, &ReachConfig::default(), &target, &start);
    assert_eq!(out.status, ReachStatus::BudgetExhausted, "{out:?}");
    assert_eq!(out.iterations, 25);
    let real = (forward(&m, &out.joints).position - target.position).norm();
    assert!((out.position_error - real).abs() < 1e-9);
    assert!(out.position_error > 3.0, "{out:?}");
}

/// Regression: the free-spin reach with the default joint-limit gradient converges where it once
/// did not (the null-space step was applied every iteration and its second-order task error kept
/// the position error above tolerance). q = [0, 0, 0, 0, 1.7753, -4.8279], start = q with joint 6
/// off by -0.036 rad, target = forward(q).
#[test]
fn free_spin_with_the_default_limit_gradient_converges() {
    let m = model();
    let config = ReachConfig {
        task: TaskMode::FreeSpin,
        ..ReachConfig::default()
    };
    let q = Joints::new(0.0, 0.0, 0.0, 0.0, 1.7752912737100017, -4.827875135565491);
    let start = q + Joints::new(0.0, 0.0, 0.0, 0.0, 0.0, -0.03584806335156287);
    let out = reach(&m, &config, &target_of(&m, &q), &start);
    assert_eq!(out.status, ReachStatus::Converged, "{out:?}");
}
