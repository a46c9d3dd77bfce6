//! The arm's link frames as a recording names them: the URDF's link frames (`base_link`,
//! `link_1` .. `link_6`, `flange`, `tool0`) when the model is the arm whose URDF deburr knows
//! (the M-16iB/20 of ROS-Industrial's `fanuc_m16ib_support`), so that Foxglove's URDF layer
//! places the URDF's meshes on them; otherwise the model's DH frames (`frame_1` .. `frame_6`).
//! Both end in the model's tool frame (`tool`). Which one a model gets is decided by
//! comparing, at a few configurations, the URDF chain's `tool0` with the model's own flange
//! frame (forward kinematics): no name is trusted.

use crate::kinematics::{frames, Joints, Pose, RobotModel, JOINTS};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// One transform of the arm: `child` in `parent`'s coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkTransform {
    /// The parent frame's name.
    pub parent: &'static str,
    /// The child frame's name.
    pub child: &'static str,
    /// The child's origin in the parent frame, m.
    pub translation: Vector3<f64>,
    /// The child's orientation in the parent frame.
    pub rotation: UnitQuaternion<f64>,
}

/// The root frame of every recording: the robot's base (the model's frame 0, the URDF's
/// `base_link`).
pub const ROOT_FRAME: &str = "base_link";

/// The URDF joints of the M-16iB/20 (`m16ib20_macro.xacro`, fanuc_m16ib_support): each joint's
/// origin in its parent link (all with rpy 0) and its axis.
const URDF_JOINTS: [([f64; 3], [f64; 3]); JOINTS] = [
    ([0.0, 0.0, 0.525], [0.0, 0.0, 1.0]),
    ([0.150, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([0.0, 0.0, 0.770], [0.0, -1.0, 0.0]),
    ([0.0, 0.0, 0.100], [-1.0, 0.0, 0.0]),
    ([0.740, 0.0, 0.0], [0.0, -1.0, 0.0]),
    ([0.100, 0.0, 0.0], [-1.0, 0.0, 0.0]),
];

const URDF_LINKS: [&str; JOINTS + 1] = [
    "base_link",
    "link_1",
    "link_2",
    "link_3",
    "link_4",
    "link_5",
    "link_6",
];

const DH_FRAMES: [&str; JOINTS] = [
    "frame_1", "frame_2", "frame_3", "frame_4", "frame_5", "frame_6",
];

/// The URDF's joint names, in order: the names a recording gives the commanded joints.
pub const JOINT_NAMES: [&str; JOINTS] = [
    "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6",
];

/// Which frames a model's recording carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameSet {
    /// The URDF's link frames (the model is the M-16iB/20 the URDF describes).
    Urdf,
    /// The model's DH frames.
    Dh,
}

impl FrameSet {
    /// The frames for `model`: the URDF's when its chain's `tool0` is the model's flange at
    /// every configuration tried (to 1e-9 m and rad), else the DH frames.
    pub fn for_model(model: &RobotModel) -> FrameSet {
        let tries: [[f64; JOINTS]; 3] = [
            [0.0; JOINTS],
            [0.3, -0.4, 0.5, -0.6, 0.7, -0.8],
            [-1.1, 0.6, -0.2, 1.4, -0.9, 2.0],
        ];
        let matches = tries.iter().all(|q| {
            let theta = theta_of(model, q);
            let flange = frames(model, &theta).joint_frames[JOINTS];
            let tool0 = urdf_tool0(q);
            (flange.position - tool0.position).norm() < 1e-9
                && (flange.rotation - tool0.rotation).abs().max() < 1e-9
        });
        if matches {
            FrameSet::Urdf
        } else {
            FrameSet::Dh
        }
    }

    /// The transforms of the arm at DH angles `theta` (the planner's joints), root first.
    pub fn transforms(self, model: &RobotModel, theta: &Joints) -> Vec<LinkTransform> {
        let mut out = Vec::with_capacity(JOINTS + 3);
        match self {
            FrameSet::Urdf => {
                let q = urdf_positions(model, theta);
                for (i, (origin, axis)) in URDF_JOINTS.iter().enumerate() {
                    let axis = nalgebra::Unit::new_normalize(Vector3::from(*axis));
                    out.push(LinkTransform {
                        parent: URDF_LINKS[i],
                        child: URDF_LINKS[i + 1],
                        translation: Vector3::from(*origin),
                        rotation: UnitQuaternion::from_axis_angle(&axis, q[i]),
                    });
                }
                out.push(LinkTransform {
                    parent: "link_6",
                    child: "flange",
                    translation: Vector3::zeros(),
                    rotation: UnitQuaternion::identity(),
                });
                out.push(LinkTransform {
                    parent: "flange",
                    child: "tool0",
                    translation: Vector3::zeros(),
                    rotation: quaternion(&tool0_on_flange()),
                });
                out.push(tool_transform(model, "tool0"));
            }
            FrameSet::Dh => {
                let f = frames(model, theta);
                for (i, name) in DH_FRAMES.iter().enumerate() {
                    let p: &Pose = &f.joint_frames[i + 1];
                    out.push(LinkTransform {
                        parent: ROOT_FRAME,
                        child: name,
                        translation: p.position,
                        rotation: quaternion(&p.rotation),
                    });
                }
                out.push(tool_transform(model, "frame_6"));
            }
        }
        out
    }
}

/// The URDF's joint positions (rad, along the chain) of DH angles `theta`: the model's
/// convention without the controller's J2/J3 coupling, `q = sign (theta - offset)`.
pub fn urdf_positions(model: &RobotModel, theta: &Joints) -> [f64; JOINTS] {
    let c = &model.convention;
    std::array::from_fn(|i| c.sign[i] * (theta[i] - c.offset[i]))
}

fn theta_of(model: &RobotModel, q: &[f64; JOINTS]) -> Joints {
    let c = &model.convention;
    Joints::from_fn(|i, _| c.sign[i] * q[i] + c.offset[i])
}

fn tool_transform(model: &RobotModel, parent: &'static str) -> LinkTransform {
    LinkTransform {
        parent,
        child: "tool",
        translation: model.tool_translation,
        rotation: quaternion(&model.tool_rotation),
    }
}

/// `tool0` on `flange`: rpy = (pi, -pi/2, 0), i.e. Rz(0) Ry(-pi/2) Rx(pi).
fn tool0_on_flange() -> Matrix3<f64> {
    let r = Rotation3::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    *r.matrix()
}

/// The URDF chain's `tool0` in `base_link` at URDF joint positions `q`.
fn urdf_tool0(q: &[f64; JOINTS]) -> Pose {
    let mut rotation = Matrix3::identity();
    let mut position = Vector3::zeros();
    for (i, (origin, axis)) in URDF_JOINTS.iter().enumerate() {
        position += rotation * Vector3::from(*origin);
        let axis = nalgebra::Unit::new_normalize(Vector3::from(*axis));
        rotation *= Rotation3::from_axis_angle(&axis, q[i]).matrix();
    }
    Pose {
        rotation: rotation * tool0_on_flange(),
        position,
    }
}

fn quaternion(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m))
}

#[cfg(test)]
mod tests {
    use super::*;

    const M16IB20: &str = include_str!("../../../deploy/robots/m16ib20.toml");
    const SEED: &str = include_str!("../../../deploy/robots/m16ib.toml");

    /// Composes the transforms root first into each frame's pose in the root frame.
    fn compose(ts: &[LinkTransform], frame: &str) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let t = ts.iter().find(|t| t.child == frame).expect("the frame");
        if t.parent == ROOT_FRAME {
            return (t.translation, t.rotation);
        }
        let (p, r) = compose(ts, t.parent);
        (p + r * t.translation, r * t.rotation)
    }

    #[test]
    fn the_m16ib20_gets_the_urdf_frames_and_its_tool_is_the_models() {
        let model = RobotModel::from_toml_str(M16IB20, "m16ib20.toml").expect("the model");
        assert_eq!(FrameSet::for_model(&model), FrameSet::Urdf);
        let theta = Joints::from_column_slice(&[1.2, -0.5, 0.4, -0.7, -1.3, 0.9]);
        let ts = FrameSet::Urdf.transforms(&model, &theta);
        let f = frames(&model, &theta);
        let (p, r) = compose(&ts, "tool");
        assert!(
            (p - f.tool.position).norm() < 1e-12,
            "{p} vs {}",
            f.tool.position
        );
        let rm = r.to_rotation_matrix();
        assert!((rm.matrix() - f.tool.rotation).abs().max() < 1e-12);
        let (p6, _) = compose(&ts, "tool0");
        assert!((p6 - f.joint_frames[JOINTS].position).norm() < 1e-12);
    }

    #[test]
    fn the_seed_model_gets_its_dh_frames_ending_at_its_tool() {
        let model = RobotModel::from_toml_str(SEED, "m16ib.toml").expect("the model");
        assert_eq!(FrameSet::for_model(&model), FrameSet::Dh);
        let theta = Joints::from_column_slice(&[0.2, 0.5, -0.4, 0.7, 1.3, -0.9]);
        let ts = FrameSet::Dh.transforms(&model, &theta);
        let (p, _) = compose(&ts, "tool");
        assert!((p - frames(&model, &theta).tool.position).norm() < 1e-12);
    }
}
