//! Adaptors for the peer solvers a user could pick instead of deburr's reach, built from the
//! same [`RobotModel`] so that they solve the same poses: the `k` crate's Jacobian IK on a chain
//! made of the DH rows, and `ik-geo`'s closed form for a spherical wrist with parallel axes 2 and 3
//! on the product-of-exponentials form of the model.

use deburr::kinematics::{frames, Joints, ReachConfig, RobotModel, Target, JOINTS};
use ik_geo::inverse_kinematics::auxiliary::{Kinematics, Matrix3x7};
use ik_geo::robot::IKSolver;
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::TAU;

/// nalgebra 0.32, the version `ik-geo` is built on.
use ik_geo::nalgebra as gna;
/// nalgebra 0.30, the version `k` is built on.
use k::nalgebra as kna;

/// `k`'s `JacobianIkSolver` on a `k` chain equivalent to the DH model: one revolute-z node per
/// joint whose fixed origin is the previous DH row's `Tz(d) Tx(a) Rx(alpha)`, and a fixed end
/// node carrying the last row and the tool transform.
pub struct KPeer {
    arm: k::SerialChain<f64>,
    solver: k::JacobianIkSolver<f64>,
}

/// A target pose in `k`'s own input type, converted once outside the timed call.
#[derive(Clone, Copy, Debug)]
pub struct KTarget(kna::Isometry3<f64>);

fn k_dh_origin(a: f64, d: f64, alpha: f64) -> kna::Isometry3<f64> {
    kna::Isometry3::from_parts(
        kna::Translation3::new(a, 0.0, d),
        kna::UnitQuaternion::from_axis_angle(&kna::Vector3::x_axis(), alpha),
    )
}

fn k_rotation(r: &Matrix3<f64>) -> kna::UnitQuaternion<f64> {
    let m = kna::Matrix3::from_fn(|i, j| r[(i, j)]);
    kna::UnitQuaternion::from_rotation_matrix(&kna::Rotation3::from_matrix_unchecked(m))
}

impl KPeer {
    /// The chain of `model` with `config`'s gain, tolerances and iteration budget.
    pub fn new(model: &RobotModel, config: &ReachConfig) -> KPeer {
        let mut nodes = Vec::with_capacity(JOINTS + 1);
        for i in 0..JOINTS {
            let origin = if i == 0 {
                kna::Isometry3::identity()
            } else {
                let prev = &model.joints[i - 1];
                k_dh_origin(prev.a, prev.d, prev.alpha)
            };
            let j = &model.joints[i];
            nodes.push(
                k::NodeBuilder::new()
                    .name(&format!("joint{}", i + 1))
                    .origin(origin)
                    .joint_type(k::JointType::Rotational {
                        axis: kna::Vector3::z_axis(),
                    })
                    .limits(Some(k::joint::Range::new(j.min, j.max)))
                    .into_node(),
            );
        }
        let last = &model.joints[JOINTS - 1];
        let tool = kna::Isometry3::from_parts(
            kna::Translation3::new(
                model.tool_translation.x,
                model.tool_translation.y,
                model.tool_translation.z,
            ),
            k_rotation(&model.tool_rotation),
        );
        nodes.push(
            k::NodeBuilder::new()
                .name("tool")
                .origin(k_dh_origin(last.a, last.d, last.alpha) * tool)
                .into_node(),
        );
        for pair in nodes.windows(2) {
            pair[1].set_parent(&pair[0]);
        }
        let arm = k::SerialChain::new_unchecked(k::Chain::from_root(nodes[0].clone()));
        let solver = k::JacobianIkSolver::new(
            config.position_tolerance,
            config.orientation_tolerance,
            config.gain,
            config.max_iterations as usize,
        );
        KPeer { arm, solver }
    }

    /// `target` in `k`'s input type.
    pub fn target(&self, target: &Target) -> KTarget {
        let p = target.position;
        KTarget(kna::Isometry3::from_parts(
            kna::Translation3::new(p.x, p.y, p.z),
            k_rotation(&target.rotation),
        ))
    }

    /// Puts the arm at `start` (outside the timed part of a call).
    pub fn set_start(&self, start: &Joints) -> Result<(), String> {
        self.arm
            .set_joint_positions(start.as_slice())
            .map_err(|e| format!("k rejected the start joints: {e}"))
    }

    /// Solves from the joints the arm holds now (see [`KPeer::set_start`]) and returns the answer.
    pub fn solve(&self, target: &KTarget) -> Result<Joints, String> {
        use k::InverseKinematicsSolver;
        self.solver
            .solve(&self.arm, &target.0)
            .map_err(|e| format!("k did not solve: {e}"))?;
        Ok(Joints::from_iterator(self.arm.joint_positions()))
    }

    /// The tool pose by `k`'s own forward kinematics at `q` (to check the chain against ours).
    pub fn forward(&self, q: &Joints) -> (Matrix3<f64>, Vector3<f64>) {
        self.arm.set_joint_positions_unchecked(q.as_slice());
        let t = self.arm.end_transform();
        let r = t.rotation.to_rotation_matrix();
        let r = Matrix3::from_fn(|i, j| r[(i, j)]);
        let p = t.translation.vector;
        (r, Vector3::new(p.x, p.y, p.z))
    }
}

/// `ik-geo`'s closed-form `spherical_two_parallel` solver on the product-of-exponentials form of
/// the model at its zero configuration (DH angle 0 = PoE angle 0, so angles map one to one, up to
/// whole turns), choosing the solution nearest the previous joints.
pub struct IkGeoPeer {
    robot: ik_geo::robot::Robot,
    /// Tool orientation at the zero configuration; ik-geo's end frame is the base frame there.
    tool_at_zero_transposed: Matrix3<f64>,
}

/// A target pose in ik-geo's input type, converted once outside the timed call.
#[derive(Clone, Copy, Debug)]
pub struct IkGeoTarget {
    rotation: gna::Matrix3<f64>,
    position: gna::Vector3<f64>,
}

/// Distance from point `x` to the line through `p` along unit `h`.
fn distance_to_axis(x: &Vector3<f64>, p: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let v = x - p;
    (v - h * h.dot(&v)).norm()
}

/// `angle` moved by whole turns to the one nearest `reference`.
fn nearest_turn(angle: f64, reference: f64) -> f64 {
    angle + TAU * ((reference - angle) / TAU).round()
}

impl IkGeoPeer {
    /// The PoE form of `model`: axes h_i = z_{i-1} and a point on each axis at the zero
    /// configuration, with the wrist centre (frame 4's origin) as the point of axes 4, 5 and 6.
    /// Fails, saying why, if the arm is not of the spherical-wrist, two-parallel kind.
    pub fn new(model: &RobotModel) -> Result<IkGeoPeer, String> {
        let zero = frames(model, &Joints::zeros());
        let axis = |i: usize| zero.joint_frames[i].rotation.column(2).into_owned();
        let origin = |i: usize| zero.joint_frames[i].position;
        let wrist = origin(4);
        for i in 3..6 {
            let off = distance_to_axis(&wrist, &origin(i), &axis(i));
            if off > 1e-9 {
                return Err(format!(
                    "axis {} misses the wrist centre by {off} m: not a spherical wrist",
                    i + 1
                ));
            }
        }
        if axis(1).cross(&axis(2)).norm() > 1e-9 {
            return Err("axes 2 and 3 are not parallel".into());
        }
        let points = [
            origin(0),
            origin(1),
            origin(2),
            wrist,
            wrist,
            wrist,
            zero.tool.position,
        ];
        let g3 = |v: &Vector3<f64>| gna::Vector3::new(v.x, v.y, v.z);
        let mut h = gna::Matrix3x6::zeros();
        for i in 0..JOINTS {
            h.set_column(i, &g3(&axis(i)));
        }
        let mut p = Matrix3x7::zeros();
        p.set_column(0, &g3(&points[0]));
        for i in 1..7 {
            p.set_column(i, &g3(&(points[i] - points[i - 1])));
        }
        Ok(IkGeoPeer {
            robot: ik_geo::robot::Robot::spherical_two_parallel(Kinematics { h, p }),
            tool_at_zero_transposed: zero.tool.rotation.transpose(),
        })
    }

    /// `target` in ik-geo's input type: the end frame's rotation relative to its zero pose.
    pub fn target(&self, target: &Target) -> IkGeoTarget {
        let r = target.rotation * self.tool_at_zero_transposed;
        let p = target.position;
        IkGeoTarget {
            rotation: gna::Matrix3::from_fn(|i, j| r[(i, j)]),
            position: gna::Vector3::new(p.x, p.y, p.z),
        }
    }

    /// All closed-form solutions, then the exact one nearest `start` (each angle moved by whole
    /// turns to the nearest of `start`'s); a least-squares one only if none is exact.
    pub fn solve(&self, target: &IkGeoTarget, start: &Joints) -> Option<Joints> {
        let solutions = self.robot.ik(target.rotation, target.position);
        let any_exact = solutions.iter().any(|(_, ls)| !ls);
        let mut best: Option<(f64, Joints)> = None;
        for (q, is_ls) in &solutions {
            if any_exact && *is_ls {
                continue;
            }
            let q = Joints::from_fn(|i, _| nearest_turn(q[i], start[i]));
            if !q.iter().all(|v| v.is_finite()) {
                continue;
            }
            let d = (q - start).norm_squared();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, q));
            }
        }
        best.map(|(_, q)| q)
    }

    /// Tool pose by ik-geo's own forward kinematics at `q` (to check the PoE form against ours).
    pub fn forward(&self, q: &Joints) -> (Matrix3<f64>, Vector3<f64>) {
        let (r, p) = self.robot.fk(&std::array::from_fn(|i| q[i]));
        let r = Matrix3::from_fn(|i, j| r[(i, j)]) * self.tool_at_zero_transposed.transpose();
        (r, Vector3::new(p.x, p.y, p.z))
    }
}
