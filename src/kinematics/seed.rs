//! The 2006 MATLAB program's kinematics, reproduced quirks included for `--profile seed`: its
//! flange-point Jacobian with the wrong r-vector recursion, its SVD pseudo-inverse, and its stop
//! rule that ends when EITHER tolerance holds. Never the default (SPEC sections 3 to 5).

use super::forward::{asin_clamped, vect};
use super::model::{Joints, RobotModel, JOINTS};
use super::reach::{wrap_two_turns, ReachOutcome, ReachStatus, Target};
use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

/// The seed's local DH rotation `angle(teta, lu, u)` and translation `membrure(teta, a, b)`.
fn seed_link(model: &RobotModel, i: usize, theta: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let j = &model.joints[i];
    let (lu, u) = (j.cos_alpha, j.sin_alpha);
    let (c, s) = (theta.cos(), theta.sin());
    let q = Matrix3::new(c, -lu * s, u * s, s, lu * c, -u * c, 0.0, u, lu);
    (q, Vector3::new(j.a * c, j.a * s, j.d))
}

fn homogeneous(q: &Matrix3<f64>, a: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(q);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(a);
    m
}

/// The seed's `mgd_tot`: tool position, tool orientation and its (wrong) Jacobian.
pub fn seed_mgd(model: &RobotModel, q: &Joints) -> (Vector3<f64>, Matrix3<f64>, Matrix6<f64>) {
    let links: [(Matrix3<f64>, Vector3<f64>); JOINTS] =
        std::array::from_fn(|i| seed_link(model, i, q[i]));
    let mut total = homogeneous(&links[0].0, &links[0].1);
    for (rot, trans) in &links[1..] {
        total *= homogeneous(rot, trans);
    }
    total *= homogeneous(&model.tool_rotation, &model.tool_translation);
    let p = total.fixed_view::<3, 1>(0, 3).into_owned();
    let rot = total.fixed_view::<3, 3>(0, 0).into_owned();

    // Q1i: orientation of frame i in the base; e_i = Q1(i-1) k.
    let mut q1 = [Matrix3::identity(); JOINTS];
    q1[0] = links[0].0;
    for i in 1..JOINTS {
        q1[i] = q1[i - 1] * links[i].0;
    }
    let k = Vector3::new(0.0, 0.0, 1.0);
    let mut e = [k; JOINTS];
    for i in 1..JOINTS {
        e[i] = q1[i - 1] * k;
    }
    // The seed's recursion: r6 = a6, r_i = a_i + Q1i r_(i+1) (a global rotation where a local
    // one belongs), then r_i = Q1(i-1) r_i.
    let mut r = [Vector3::zeros(); JOINTS];
    r[5] = links[5].1;
    for i in (0..5).rev() {
        r[i] = links[i].1 + q1[i] * r[i + 1];
    }
    for i in 1..JOINTS {
        r[i] = q1[i - 1] * r[i];
    }
    let mut jac = Matrix6::zeros();
    for i in 0..JOINTS {
        jac.fixed_view_mut::<3, 1>(0, i).copy_from(&e[i]);
        jac.fixed_view_mut::<3, 1>(3, i)
            .copy_from(&e[i].cross(&r[i]));
    }
    (p, rot, jac)
}

/// MATLAB's `pinv`: SVD, singular values below `max(size) * eps(norm)` dropped.
fn matlab_pinv(jac: &Matrix6<f64>) -> Matrix6<f64> {
    let svd = jac.svd(true, true);
    let largest = svd.singular_values.max();
    let tol = 6.0 * largest * f64::EPSILON;
    svd.pseudo_inverse(tol).unwrap_or_else(|_| Matrix6::zeros())
}

/// The seed's `reach.m` with its full 6-D twist projector (T = I), gain `gain`, 25 iterations,
/// and its stop when either tolerance holds. The joints are wrapped to [-2 pi, 2 pi] afterwards,
/// as `path.m` does.
pub fn seed_reach(model: &RobotModel, target: &Target, start: &Joints, gain: f64) -> ReachOutcome {
    const BUDGET: u32 = 25;
    let mut t = *start;
    let (mut p, mut rot, mut jac) = seed_mgd(model, &t);
    let (mut ep, mut ee) = (1.0f64, 10.0f64);
    let mut n = BUDGET;
    while n > 0 && ep > 0.0001 && ee > 0.001 {
        let dp = (target.position - p) * gain;
        let dq = (rot * gain) * vect(&(rot.transpose() * target.rotation));
        let dx = Vector6::new(dq.x, dq.y, dq.z, dp.x, dp.y, dp.z);
        let dt = matlab_pinv(&jac) * dx;
        t += dt;
        (p, rot, jac) = seed_mgd(model, &t);
        ep = (target.position - p).norm();
        ee = asin_clamped((rot * vect(&(rot.transpose() * target.rotation))).norm());
        n -= 1;
    }
    for v in t.iter_mut() {
        *v = wrap_two_turns(*v);
    }
    ReachOutcome {
        joints: t,
        iterations: BUDGET - n,
        position_error: ep,
        orientation_error: ee,
        status: if n == 0 {
            ReachStatus::BudgetExhausted
        } else {
            ReachStatus::Converged
        },
    }
}
