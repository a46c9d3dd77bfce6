//! Every inverse solution of a tool pose, in closed form, for the arms whose DH table has the
//! ortho-parallel shoulder and spherical wrist of an industrial six-axis arm (OPW kinematics:
//! Brandstoetter, Angerer, Hofbaur 2014), and the singularity measures of a configuration.
//!
//! The structure asked of the table: joint 1 twisted a quarter turn, joints 2 and 3 parallel
//! (alpha2 = 0), joint 3 twisted a quarter turn, and a spherical wrist (a4 = a5 = d5 = a6 = 0,
//! alpha4 and alpha5 quarter turns). Both the seed's table (alpha3 = +90 deg, its elbow offset
//! one way) and the real M-16iB/20 (alpha3 = -90 deg, the other way) have it. The solution works
//! on the DH table itself, so no separate parameter set (and no mapping of joint conventions)
//! can disagree with the forward kinematics: each solution is checked by it in the tests.
//!
//! A pose has up to eight solutions, one per [`Branch`]: the shoulder (joint 1 facing the wrist
//! centre or turned away from it), the elbow (up or down) and the wrist (joint 5 positive or
//! negative: the flip `theta4 + pi, -theta5, theta6 + pi`). Along a path a branch moves
//! continuously except through a singularity, so a plan that keeps one branch never jumps.
//! Angles come in `(-pi, pi]`; joints whose range is wider than a turn have other lifts
//! (`+- 2 pi`), which the job's search chooses. Pure math, no allocation.

use super::forward::{jacobian, Pose};
use super::model::{Joints, RobotModel, JOINTS};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Largest |cos alpha| of a twist taken as a quarter turn, and |sin alpha| as none.
const TWIST_TOLERANCE: f64 = 1e-9;
/// |sin theta5| below which the wrist is taken as singular: joints 4 and 6 share an axis, only
/// their sum is determined (joint 4 is then kept at 0).
const WRIST_SINGULAR_SIN: f64 = 1e-12;

/// One of the (up to) eight inverse solutions of a pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Branch(u8);

impl Branch {
    /// The eight branches, in the order of their index.
    pub const ALL: [Branch; 8] = [
        Branch(0),
        Branch(1),
        Branch(2),
        Branch(3),
        Branch(4),
        Branch(5),
        Branch(6),
        Branch(7),
    ];

    /// The branch of index 0..8 (bit 2: shoulder back, bit 1: elbow down, bit 0: wrist flipped).
    pub const fn from_index(index: u8) -> Branch {
        Branch(index & 7)
    }

    /// Index 0..8.
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    /// Joint 1 turned away from the wrist centre (reaching over its own back).
    pub const fn shoulder_back(self) -> bool {
        self.0 & 4 != 0
    }

    /// The elbow's second solution (the first is `+acos`).
    pub const fn elbow_down(self) -> bool {
        self.0 & 2 != 0
    }

    /// Joint 5 negative (the wrist flipped).
    pub const fn wrist_flipped(self) -> bool {
        self.0 & 1 != 0
    }
}

impl std::fmt::Display for Branch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "shoulder {}, elbow {}, wrist {}",
            if self.shoulder_back() {
                "back"
            } else {
                "front"
            },
            if self.elbow_down() { "down" } else { "up" },
            if self.wrist_flipped() {
                "flipped"
            } else {
                "not flipped"
            }
        )
    }
}

/// Why a model has no closed-form inverse: the first DH value that breaks the structure.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("no closed-form inverse kinematics: {0} (needs alpha1, alpha3, alpha4, alpha5 quarter turns, alpha2 = 0, a4 = a5 = d5 = a6 = 0, a2 and the forearm non-zero)")]
pub struct NoClosedForm(pub String);

/// The closed-form inverse of one robot model, its constants precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedForm {
    d1: f64,
    a1: f64,
    sin_alpha1: f64,
    /// The lateral offset d2 + d3 of the arm plane from joint 1's axis.
    lateral: f64,
    a2: f64,
    /// Distance from joint 3's axis to the wrist centre, and its angle in frame 3's plane.
    forearm: f64,
    forearm_angle: f64,
    sin_alpha4: f64,
    sin_alpha5: f64,
    /// Rx(alpha6)^T: the flange frame to frame 5 after joint 6's turn.
    alpha6_t: Matrix3<f64>,
    d6: f64,
    tool_rotation_t: Matrix3<f64>,
    tool_translation: Vector3<f64>,
    twists: [(f64, f64); 3],
}

fn rot_x(cos: f64, sin: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, cos, -sin, 0.0, sin, cos)
}

fn rot_z(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn sign_of_quarter_turn(cos: f64, sin: f64) -> Option<f64> {
    (cos.abs() < TWIST_TOLERANCE && (sin.abs() - 1.0).abs() < TWIST_TOLERANCE)
        .then_some(sin.signum())
}

/// `theta` in (-pi, pi].
pub fn wrap_pi(theta: f64) -> f64 {
    let mut t = theta % (2.0 * PI);
    if t > PI {
        t -= 2.0 * PI;
    } else if t <= -PI {
        t += 2.0 * PI;
    }
    t
}

impl ClosedForm {
    /// The closed form of `model`, or why its table has none.
    pub fn of(model: &RobotModel) -> Result<ClosedForm, NoClosedForm> {
        let j = &model.joints;
        let quarter = |i: usize| {
            sign_of_quarter_turn(j[i].cos_alpha, j[i].sin_alpha).ok_or_else(|| {
                NoClosedForm(format!(
                    "alpha{} = {:.6} deg is not a quarter turn",
                    i + 1,
                    j[i].alpha.to_degrees()
                ))
            })
        };
        let zero = |value: f64, name: &str| {
            if value.abs() < 1e-12 {
                Ok(())
            } else {
                Err(NoClosedForm(format!("{name} = {value} is not 0")))
            }
        };
        let sin_alpha1 = quarter(0)?;
        if j[1].sin_alpha.abs() > TWIST_TOLERANCE || j[1].cos_alpha < 0.0 {
            return Err(NoClosedForm(format!(
                "alpha2 = {:.6} deg is not 0 (joints 2 and 3 parallel)",
                j[1].alpha.to_degrees()
            )));
        }
        let sin_alpha3 = quarter(2)?;
        zero(j[3].a, "a4")?;
        zero(j[4].a, "a5")?;
        zero(j[4].d, "d5")?;
        zero(j[5].a, "a6")?;
        let sin_alpha4 = quarter(3)?;
        let sin_alpha5 = quarter(4)?;
        let a3 = j[2].a;
        let d4 = j[3].d;
        let forearm = a3.hypot(d4);
        if j[1].a.abs() < 1e-9 || forearm < 1e-9 {
            return Err(NoClosedForm("a2 or the forearm (a3, d4) is 0".into()));
        }
        Ok(ClosedForm {
            d1: j[0].d,
            a1: j[0].a,
            sin_alpha1,
            lateral: j[1].d + j[2].d,
            a2: j[1].a,
            forearm,
            // Frame 3's origin to the wrist centre is `a3 x3 + d4 z3`: in frame 2's plane the
            // vector (a3, -d4 sin alpha3) turned by theta3.
            forearm_angle: (-d4 * sin_alpha3).atan2(a3),
            sin_alpha4,
            sin_alpha5,
            alpha6_t: rot_x(j[5].cos_alpha, j[5].sin_alpha).transpose(),
            d6: j[5].d,
            tool_rotation_t: model.tool_rotation.transpose(),
            tool_translation: model.tool_translation,
            twists: [
                (j[0].cos_alpha, j[0].sin_alpha),
                (j[1].cos_alpha, j[1].sin_alpha),
                (j[2].cos_alpha, j[2].sin_alpha),
            ],
        })
    }

    /// The solution of `branch` for the tool pose `(rotation, position)`, angles in (-pi, pi];
    /// `None` where that branch cannot reach the pose (out of reach, or the wrist centre on
    /// joint 1's axis). Joint limits are not looked at.
    pub fn solve(
        &self,
        rotation: &Matrix3<f64>,
        position: &Vector3<f64>,
        branch: Branch,
    ) -> Option<Joints> {
        let r06 = rotation * self.tool_rotation_t;
        let p06 = position - r06 * self.tool_translation;
        let wrist = p06 - r06 * (self.alpha6_t * Vector3::z()) * self.d6;
        // Joint 1: the arm's plane, `lateral` off joint 1's axis, through the wrist centre.
        let r = wrist.x.hypot(wrist.y);
        if r < 1e-9 {
            return None;
        }
        let k = self.lateral * self.sin_alpha1 / r;
        if k.abs() > 1.0 {
            return None;
        }
        let phi = wrist.y.atan2(wrist.x);
        let theta1 = if branch.shoulder_back() {
            phi + PI - k.asin()
        } else {
            phi + k.asin()
        };
        // Joints 2 and 3: two links in the plane of frame 1.
        let (s1, c1) = theta1.sin_cos();
        let (ca1, sa1) = self.twists[0];
        let o1 = Vector3::new(self.a1 * c1, self.a1 * s1, self.d1);
        let x1 = Vector3::new(c1, s1, 0.0);
        let y1 = Vector3::new(-s1 * ca1, c1 * ca1, sa1);
        let w = wrist - o1;
        let (px, py) = (w.dot(&x1), w.dot(&y1));
        let reach2 = px * px + py * py;
        let cos_gamma = (reach2 - self.a2 * self.a2 - self.forearm * self.forearm)
            / (2.0 * self.a2 * self.forearm);
        if cos_gamma.abs() > 1.0 + 1e-12 {
            return None;
        }
        let gamma =
            cos_gamma.clamp(-1.0, 1.0).acos() * if branch.elbow_down() { -1.0 } else { 1.0 };
        let theta3 = gamma - self.forearm_angle;
        let theta2 =
            py.atan2(px) - (self.forearm * gamma.sin()).atan2(self.a2 + self.forearm * gamma.cos());
        // The wrist: R36 = R03^T R06 = Rz4 Rx4 Rz5 Rx5 Rz6 Rx6.
        let r03 = self.rotation_03(theta1, theta2, theta3);
        let m = r03.transpose() * r06 * self.alpha6_t;
        let (s4a, s5a) = (self.sin_alpha4, self.sin_alpha5);
        let c5 = -s4a * s5a * m[(2, 2)];
        let mut s5 = m[(0, 2)].hypot(m[(1, 2)]);
        if branch.wrist_flipped() {
            s5 = -s5;
        }
        let theta5 = s5.atan2(c5);
        let (theta4, theta6) = if s5.abs() > WRIST_SINGULAR_SIN {
            (
                (s5a * m[(1, 2)] / s5).atan2(s5a * m[(0, 2)] / s5),
                (-s4a * m[(2, 1)] / s5).atan2(s4a * m[(2, 0)] / s5),
            )
        } else {
            // Joints 4 and 6 on one axis: joint 4 at 0, joint 6 takes the whole turn.
            let rest = (rot_x(0.0, s4a) * rot_z(theta5) * rot_x(0.0, s5a)).transpose() * m;
            (0.0, rest[(1, 0)].atan2(rest[(0, 0)]))
        };
        let q = Joints::new(theta1, theta2, theta3, theta4, theta5, theta6).map(wrap_pi);
        q.iter().all(|v| v.is_finite()).then_some(q)
    }

    /// Every branch's solution of `pose` (`None` where a branch has none).
    pub fn solve_all(&self, pose: &Pose) -> [Option<Joints>; 8] {
        Branch::ALL.map(|b| self.solve(&pose.rotation, &pose.position, b))
    }

    /// The branch a configuration lies on: the one whose solution of its own pose it is.
    pub fn branch_of(&self, model: &RobotModel, q: &Joints) -> Option<Branch> {
        let pose = super::forward(model, q);
        Branch::ALL.into_iter().find(|&b| {
            self.solve(&pose.rotation, &pose.position, b)
                .is_some_and(|s| (0..JOINTS).all(|i| wrap_pi(s[i] - q[i]).abs() < 1e-6))
        })
    }

    fn rotation_03(&self, t1: f64, t2: f64, t3: f64) -> Matrix3<f64> {
        let mut r = Matrix3::identity();
        for (i, t) in [t1, t2, t3].into_iter().enumerate() {
            let (ca, sa) = self.twists[i];
            r = r * rot_z(t) * rot_x(ca, sa);
        }
        r
    }
}

/// How far a spherical wrist is from its singularity (joints 4 and 6 on one axis): joint 5's
/// distance from 0 or pi, radians in [0, pi/2].
pub fn wrist_clearance_rad(q: &Joints) -> f64 {
    q[4].sin().abs().asin()
}

/// The condition number of the tool-point Jacobian at `q` (largest over smallest singular value;
/// infinite at a singularity). MoveIt Servo slows from 17 and stops at 30.
pub fn jacobian_condition(model: &RobotModel, q: &Joints) -> f64 {
    let j = jacobian(model, q);
    // A matrix with a NaN never converges in the SVD's iteration: bound it.
    if !j.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    let Some(svd) = nalgebra::SVD::try_new(j, false, false, f64::EPSILON, 200) else {
        return f64::INFINITY;
    };
    let s = svd.singular_values;
    let (lo, hi) = s.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    if lo <= 0.0 {
        f64::INFINITY
    } else {
        hi / lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward;

    fn real_arm() -> RobotModel {
        let text = include_str!("../../deploy/robots/m16ib20.toml");
        RobotModel::from_toml_str(text, "m16ib20.toml").unwrap()
    }

    /// A small deterministic generator (xorshift), so that the test needs no dependency.
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_in_limits(model: &RobotModel, state: &mut u64) -> Joints {
        Joints::from_fn(|i, _| {
            let j = &model.joints[i];
            let (lo, hi) = (j.min.max(-PI), j.max.min(PI));
            lo + (hi - lo) * uniform(state)
        })
    }

    fn same_angles(a: &Joints, b: &Joints) -> bool {
        (0..JOINTS).all(|i| wrap_pi(a[i] - b[i]).abs() < 1e-7)
    }

    #[test]
    fn every_solution_reproduces_the_pose_and_one_is_the_configuration_it_came_from() {
        for model in [RobotModel::m16ib(), real_arm()] {
            let ik = ClosedForm::of(&model).unwrap();
            let mut state = 0x9e37_79b9_7f4a_7c15u64;
            let mut solutions = 0;
            for _ in 0..2000 {
                let q = random_in_limits(&model, &mut state);
                if wrist_clearance_rad(&q) < 1e-3 {
                    continue;
                }
                let pose = forward(&model, &q);
                let all = ik.solve_all(&pose);
                let mut found_self = false;
                for s in all.iter().flatten() {
                    let back = forward(&model, s);
                    assert!(
                        (back.position - pose.position).norm() < 1e-9,
                        "{}: position off by {} m for {q:?} -> {s:?}",
                        model.name,
                        (back.position - pose.position).norm()
                    );
                    assert!(
                        (back.rotation - pose.rotation).norm() < 1e-9,
                        "{}",
                        model.name
                    );
                    found_self |= same_angles(s, &q);
                    solutions += 1;
                }
                assert!(
                    found_self,
                    "{}: {q:?} not among its pose's solutions",
                    model.name
                );
                assert!(ik.branch_of(&model, &q).is_some());
            }
            // Most poses in reach have all eight (some shoulder-back ones fall out of reach).
            assert!(solutions > 2000 * 4, "{}: {solutions}", model.name);
        }
    }

    #[test]
    fn the_wrist_flip_is_theta4_plus_pi_minus_theta5_theta6_plus_pi() {
        let model = real_arm();
        let ik = ClosedForm::of(&model).unwrap();
        let q = Joints::new(1.2, -0.5, 0.3, 0.4, 0.7, -1.1);
        let pose = forward(&model, &q);
        let b = ik.branch_of(&model, &q).unwrap();
        let flipped = Branch::from_index(b.index() as u8 ^ 1);
        let f = ik.solve(&pose.rotation, &pose.position, flipped).unwrap();
        assert!((wrap_pi(f[3] - q[3] - PI)).abs() < 1e-9);
        assert!((f[4] + q[4]).abs() < 1e-9);
        assert!((wrap_pi(f[5] - q[5] - PI)).abs() < 1e-9);
        assert!(
            (0..3).all(|i| (f[i] - q[i]).abs() < 1e-9),
            "{f:?} against {q:?}"
        );
    }

    #[test]
    fn a_table_without_a_spherical_wrist_is_refused_with_the_value() {
        let mut model = RobotModel::m16ib();
        model.joints[4].a = 0.05;
        let e = ClosedForm::of(&model).unwrap_err();
        assert!(e.to_string().contains("a5 = 0.05 is not 0"), "{e}");
        let mut model = RobotModel::m16ib();
        model.joints[1].alpha = 0.3;
        model.joints[1].sin_alpha = 0.3f64.sin();
        model.joints[1].cos_alpha = 0.3f64.cos();
        assert!(ClosedForm::of(&model)
            .unwrap_err()
            .to_string()
            .contains("alpha2"));
    }

    #[test]
    fn singularity_measures_see_the_wrist_singularity() {
        let model = real_arm();
        let open = Joints::new(0.3, 0.2, -0.4, 0.5, 0.8, 0.1);
        let mut closed = open;
        closed[4] = 1e-7;
        assert!((wrist_clearance_rad(&open) - 0.8).abs() < 1e-12);
        assert!(jacobian_condition(&model, &open) < 30.0);
        assert!(jacobian_condition(&model, &closed) > 1e5);
        let broken = Joints::new(f64::NAN, 0.0, 0.0, 0.0, 0.5, 0.0);
        assert_eq!(jacobian_condition(&model, &broken), f64::INFINITY);
    }
}
