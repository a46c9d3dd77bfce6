//! Unit tests of the reach step and of the freed tasks' steps.

use super::freed::*;
use super::*;
use crate::kinematics::model::JOINTS;
use nalgebra::Matrix6;

#[test]
fn solve6_matches_nalgebra_lu() {
    let a = Matrix6::from_fn(|r, c| ((r * 7 + c * 3) % 11) as f64 + if r == c { 5.0 } else { 0.0 });
    let b = Vector6::new(1.0, -2.0, 3.0, 0.5, 0.25, -1.0);
    let (x, ratio) = solve6(a, b);
    let expected = a.lu().solve(&b).unwrap();
    assert!((x - expected).norm() < 1e-12);
    assert!(ratio > 0.0);
}

#[test]
fn wrist_split_equals_the_full_solve() {
    let model = RobotModel::m16ib();
    assert!(model.has_spherical_wrist());
    let dx = Vector6::new(0.01, -0.02, 0.005, 0.003, 0.001, -0.002);
    for k in 0..50 {
        let f = k as f64 / 50.0;
        let q = Joints::from_fn(|i, _| {
            let j = &model.joints[i];
            j.min + (j.max - j.min) * ((f * (i as f64 + 1.7) * 3.1).sin() * 0.4 + 0.5)
        });
        let axes = joint_axes(&model, &q);
        let (full, ratio) = solve6(axes.jacobian(), dx);
        if let Some(split) = wrist_split_step(&axes, &dx) {
            assert!(ratio > 0.0);
            assert!(
                (split - full).norm() <= 1e-9 * full.norm().max(1.0),
                "{split} vs {full}"
            );
        }
    }
}

/// The free-spin cost whose gradient `spin_cost_gradient` is.
fn spin_cost(model: &RobotModel, q: &Joints) -> f64 {
    let mut c = 0.0;
    for i in 0..JOINTS {
        let j = &model.joints[i];
        let weight = if i < 3 {
            ARM_LIMIT_WEIGHT
        } else {
            WRIST_LIMIT_WEIGHT
        };
        let u = (q[i] - 0.5 * (j.max + j.min)) / (0.5 * (j.max - j.min));
        c -= weight * (1.0 - u * u).ln();
    }
    let (j4, j5) = (&model.joints[3], &model.joints[4]);
    let cos_a = j4.cos_alpha * j5.cos_alpha - j4.sin_alpha * j5.sin_alpha * q[4].cos();
    c - WRIST_SINGULARITY_WEIGHT * (1.0 - cos_a * cos_a).ln()
}

fn configurations(model: &RobotModel) -> impl Iterator<Item = Joints> + '_ {
    (0..40).map(move |k| {
        let f = k as f64 / 40.0;
        Joints::from_fn(|i, _| {
            let j = &model.joints[i];
            j.min + (j.max - j.min) * ((f * (i as f64 + 1.3) * 2.9).sin() * 0.4 + 0.5)
        })
    })
}

#[test]
fn spin_cost_gradient_is_the_slope_of_the_cost() {
    let model = RobotModel::m16ib();
    for q in configurations(&model) {
        if q[4].sin().abs() < 0.05 {
            continue;
        }
        let g = spin_cost_gradient(&model, &q);
        for i in 0..JOINTS {
            let h = 1e-6;
            let mut up = q;
            up[i] += h;
            let mut down = q;
            down[i] -= h;
            let slope = (spin_cost(&model, &up) - spin_cost(&model, &down)) / (2.0 * h);
            assert!(
                (slope - g[i]).abs() <= 1e-5 * slope.abs().max(1.0),
                "joint {}: {slope} vs {} at {q:?}",
                i + 1,
                g[i]
            );
        }
    }
    // The singularity term pushes J5 away from 0 (on either side).
    let mut q = Joints::zeros();
    q[4] = 0.3;
    assert!(spin_cost_gradient(&model, &q)[4] < 0.0);
    q[4] = -0.3;
    assert!(spin_cost_gradient(&model, &q)[4] > 0.0);
}

/// After the first iteration the free-spin step is the weighted least-norm solution of the
/// 5-D task: it meets the projected task `T J step = T dx`, and moving it along the spin
/// would only add weighted motion. On the first iteration it differs from that by a spin
/// (null-space) motion of at most `MAX_LIMIT_STEP` per joint.
#[test]
fn the_free_spin_step_is_the_weighted_least_norm_task_step() {
    let model = RobotModel::m16ib();
    let config = ReachConfig {
        task: TaskMode::FreeSpin,
        ..ReachConfig::default()
    };
    let mut checked = 0;
    for q in configurations(&model) {
        let axes = joint_axes(&model, &q);
        let jac = axes.jacobian();
        let e = axes.tool.rotation.column(2).into_owned();
        let dq = e.cross(&Vector3::new(0.3, -0.2, 0.9).normalize()) * 0.01;
        let dx = Vector6::new(dq.x, dq.y, dq.z, 0.004, -0.002, 0.001);
        let Some(step) = free_spin_step(&model, &config, &axes, &q, &dx, false) else {
            continue;
        };
        let moved = jac * step;
        let angular = Vector3::new(moved[0], moved[1], moved[2]);
        let off_axis = (angular - dq) - e * e.dot(&(angular - dq));
        let linear = Vector3::new(moved[3] - dx[3], moved[4] - dx[4], moved[5] - dx[5]);
        assert!(
            off_axis.norm() < 1e-9 && linear.norm() < 1e-9,
            "{moved} vs {dx}"
        );
        let spin = wrist_split_step(&axes, &Vector6::new(e.x, e.y, e.z, 0.0, 0.0, 0.0))
            .expect("the split solved the step");
        let weighted = Vector6::from(WRIST_DAMPING).component_mul(&step);
        assert!(weighted.dot(&spin).abs() < 1e-9 * weighted.norm() * spin.norm());
        let first = free_spin_step(&model, &config, &axes, &q, &dx, true).unwrap();
        let extra = first - step;
        assert!(extra.amax() <= MAX_LIMIT_STEP + 1e-12);
        assert!(
            (extra.normalize().dot(&spin.normalize())).abs() > 1.0 - 1e-9 || extra.amax() < 1e-15
        );
        checked += 1;
    }
    assert!(checked > 30, "only {checked} configurations split");
    let off = ReachConfig {
        limit_gradient_gain: 0.0,
        ..config
    };
    let q = configurations(&model).next().unwrap();
    let axes = joint_axes(&model, &q);
    assert!(free_spin_step(&model, &off, &axes, &q, &Vector6::zeros(), true).is_none());
}

#[test]
fn the_small_asin_is_libms_to_an_ulp() {
    for k in 0..=200_000 {
        let x = k as f64 * (1.5 * SMALL_SINE / 200_000.0);
        let (ours, libm) = (asin_of_small(x), x.asin());
        assert!(
            (ours - libm).abs() <= f64::EPSILON * libm.abs(),
            "{x}: {ours} vs {libm}"
        );
    }
}

#[test]
fn solve6_reports_singular_matrix() {
    let mut a = Matrix6::identity();
    a[(3, 3)] = 0.0;
    let (_, ratio) = solve6(a, Vector6::repeat(1.0));
    assert_eq!(ratio, 0.0);
}

#[test]
fn wrap_keeps_angles_within_two_turns() {
    assert_eq!(wrap_two_turns(1.0), 1.0);
    assert!((wrap_two_turns(7.0) - (7.0 - TAU)).abs() < 1e-15);
    // -13 + 2 pi is still below -2 pi, so two turns come off.
    assert!((wrap_two_turns(-13.0) - (-13.0 + 2.0 * TAU)).abs() < 1e-15);
}
