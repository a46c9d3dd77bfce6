//! Forward kinematics to the tool pose and the geometric Jacobian at the tool point, on fixed-size
//! nalgebra types with no heap allocation.

use super::model::{Joints, RobotModel, JOINTS};
use nalgebra::{Matrix3, Matrix6, Vector3};

/// A rigid pose in the base frame: rotation (columns = frame axes) and position in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Orientation; its columns are the x, y, z axes of the frame in base coordinates.
    pub rotation: Matrix3<f64>,
    /// Origin of the frame in base coordinates, in metres.
    pub position: Vector3<f64>,
}

/// Largest |cos alpha| of a twist taken as a quarter turn (`cos(pi/2)` is `6.1e-17` in doubles).
const QUARTER_TURN_COS: f64 = 1e-15;

/// A frame kept as its three axes and origin, so that one DH step is a few vector operations.
#[derive(Clone, Copy, Debug)]
struct Frame {
    x: Vector3<f64>,
    y: Vector3<f64>,
    z: Vector3<f64>,
    p: Vector3<f64>,
}

impl Frame {
    const BASE: Frame = Frame {
        x: Vector3::new(1.0, 0.0, 0.0),
        y: Vector3::new(0.0, 1.0, 0.0),
        z: Vector3::new(0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    /// This frame times `A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)`, expanded by hand, given
    /// `(sin theta, cos theta)`. The twists of an industrial arm are 0 or a quarter turn, and its
    /// offsets often 0: those cases skip their products (for a twist of 0 and an offset of 0
    /// the result is the same to the bit; for a quarter turn, `cos alpha`, which is `6e-17`
    /// only because pi/2 is not a double, is taken as the 0 it stands for).
    #[inline(always)]
    fn dh_step(&self, a: f64, d: f64, cos_alpha: f64, sin_alpha: f64, (s, c): (f64, f64)) -> Frame {
        let x = self.x * c + self.y * s;
        let w = self.y * c - self.x * s;
        let (y, z) = if sin_alpha == 0.0 && cos_alpha == 1.0 {
            (w, self.z)
        } else if cos_alpha.abs() < QUARTER_TURN_COS && sin_alpha.abs() == 1.0 {
            (self.z * sin_alpha, w * -sin_alpha)
        } else {
            (
                w * cos_alpha + self.z * sin_alpha,
                self.z * cos_alpha - w * sin_alpha,
            )
        };
        let mut p = self.p;
        if a != 0.0 {
            p += x * a;
        }
        if d != 0.0 {
            p += self.z * d;
        }
        Frame { x, y, z, p }
    }

    fn rotation(&self) -> Matrix3<f64> {
        Matrix3::from_columns(&[self.x, self.y, self.z])
    }

    fn pose(&self) -> Pose {
        Pose {
            rotation: self.rotation(),
            position: self.p,
        }
    }
}

/// The frames of one configuration: base and joint frames 0..=6 and the tool.
#[derive(Clone, Copy, Debug)]
pub struct Frames {
    /// Frame i (0 = base, 6 = flange) in base coordinates.
    pub joint_frames: [Pose; JOINTS + 1],
    /// The tool frame.
    pub tool: Pose,
}

#[inline(always)]
fn chain(model: &RobotModel, q: &Joints, mut visit: impl FnMut(usize, &Frame)) -> Frame {
    // The six sines and cosines first: they do not depend on each other, so they overlap,
    // where the frame products after them are one chain.
    let sin_cos = super::trig::sin_cos6(&(*q).into());
    let mut f = Frame::BASE;
    visit(0, &f);
    for (i, (j, &sc)) in model.joints.iter().zip(&sin_cos).enumerate() {
        f = f.dh_step(j.a, j.d, j.cos_alpha, j.sin_alpha, sc);
        visit(i + 1, &f);
    }
    f
}

#[inline(always)]
fn tool_of(model: &RobotModel, flange: &Frame) -> Pose {
    let r = flange.rotation();
    Pose {
        rotation: r * model.tool_rotation,
        position: flange.p + r * model.tool_translation,
    }
}

/// The tool pose at joint angles `q`.
#[inline]
pub fn forward(model: &RobotModel, q: &Joints) -> Pose {
    let flange = chain(model, q, |_, _| {});
    tool_of(model, &flange)
}

/// Every DH frame and the tool pose at `q` (for drawing the arm).
pub fn frames(model: &RobotModel, q: &Joints) -> Frames {
    let mut joint_frames = [Frame::BASE.pose(); JOINTS + 1];
    let flange = chain(model, q, |i, f| joint_frames[i] = f.pose());
    Frames {
        joint_frames,
        tool: tool_of(model, &flange),
    }
}

/// The joint axes and origins of one configuration with the tool pose: everything the Jacobian
/// and the wrist-split solve are made of.
#[derive(Clone, Copy, Debug)]
pub struct JointAxes {
    /// The tool pose.
    pub tool: Pose,
    /// z_{i-1}: the axis joint i turns about, in base coordinates.
    pub axes: [Vector3<f64>; JOINTS],
    /// o_{i-1}: a point on that axis (the origin of frame i-1).
    pub origins: [Vector3<f64>; JOINTS],
}

impl JointAxes {
    /// An evaluation of nothing (the base frame, zero axes), to be written over by
    /// `joint_axes_into`.
    pub fn blank() -> JointAxes {
        JointAxes {
            tool: Frame::BASE.pose(),
            axes: [Vector3::zeros(); JOINTS],
            origins: [Vector3::zeros(); JOINTS],
        }
    }

    /// The 6x6 geometric Jacobian at the tool point, angular rows on top.
    #[inline]
    pub fn jacobian(&self) -> Matrix6<f64> {
        let mut jac = Matrix6::zeros();
        for i in 0..JOINTS {
            let z = self.axes[i];
            let v = z.cross(&(self.tool.position - self.origins[i]));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&z);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&v);
        }
        jac
    }
}

/// The joint axes, their origins and the tool pose at `q`.
#[inline]
pub fn joint_axes(model: &RobotModel, q: &Joints) -> JointAxes {
    let mut out = JointAxes::blank();
    joint_axes_into(model, q, &mut out);
    out
}

/// [`joint_axes`] written into `out` (no copy of the result).
#[inline]
pub fn joint_axes_into(model: &RobotModel, q: &Joints, out: &mut JointAxes) {
    let flange = chain(model, q, |i, f| {
        if i < JOINTS {
            out.axes[i] = f.z;
            out.origins[i] = f.p;
        }
    });
    out.tool = tool_of(model, &flange);
}

/// The tool pose and the 6x6 geometric Jacobian at the tool point, angular rows on top:
/// column i is `[z_{i-1}; z_{i-1} x (p_tool - o_{i-1})]` in base coordinates.
#[inline]
pub fn pose_and_jacobian(model: &RobotModel, q: &Joints) -> (Pose, Matrix6<f64>) {
    let j = joint_axes(model, q);
    (j.tool, j.jacobian())
}

/// The geometric Jacobian at the tool point (see [`pose_and_jacobian`]).
pub fn jacobian(model: &RobotModel, q: &Joints) -> Matrix6<f64> {
    pose_and_jacobian(model, q).1
}

/// `vect(A) = 0.5 [A32 - A23, A13 - A31, A21 - A12]`: the axis times sine of a rotation's angle.
#[inline(always)]
pub fn vect(a: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (a[(2, 1)] - a[(1, 2)]),
        0.5 * (a[(0, 2)] - a[(2, 0)]),
        0.5 * (a[(1, 0)] - a[(0, 1)]),
    )
}

/// The orientation error vector `Q vect(Q^T Qf)` in base coordinates: rotation axis times the
/// sine of the angle that takes `q` to `qf`.
#[inline(always)]
pub fn orientation_error_vector(q: &Matrix3<f64>, qf: &Matrix3<f64>) -> Vector3<f64> {
    q * vect(&(q.transpose() * qf))
}

/// Angle whose sine is `norm`, clamped to the domain of asin.
#[inline(always)]
pub fn asin_clamped(norm: f64) -> f64 {
    norm.min(1.0).asin()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::model::RobotModel;
    use nalgebra::Matrix4;

    fn dh_matrix(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
        let (s, c) = theta.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        Matrix4::new(
            c,
            -ca * s,
            sa * s,
            a * c,
            s,
            ca * c,
            -sa * c,
            a * s,
            0.0,
            sa,
            ca,
            d,
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }

    #[test]
    fn forward_equals_product_of_dh_matrices_at_seed_guess() {
        let m = RobotModel::m16ib();
        let q = Joints::new(1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493);
        let mut t = Matrix4::identity();
        for (i, j) in m.joints.iter().enumerate() {
            t *= dh_matrix(q[i], j.d, j.a, j.alpha);
        }
        let mut tool = Matrix4::identity();
        tool.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&m.tool_rotation);
        tool.fixed_view_mut::<3, 1>(0, 3)
            .copy_from(&m.tool_translation);
        t *= tool;
        let pose = forward(&m, &q);
        assert!((pose.position - t.fixed_view::<3, 1>(0, 3)).norm() < 1e-12);
        assert!((pose.rotation - t.fixed_view::<3, 3>(0, 0)).norm() < 1e-12);
        // The seed guess is 0.86 mm off corner 1 (SPEC section 5).
        let z = 0.3 + (0.25f64.powi(2) - 0.125f64.powi(2) - 0.125f64.powi(2)).sqrt();
        let corner = Vector3::new(-0.125, 1.125, z);
        let off = (pose.position - corner).norm();
        assert!(
            (off - 0.86e-3).abs() < 0.05e-3,
            "guess is {off} m off corner 1"
        );
    }
}
