//! The tool's spin about its axis along a turn, as the branch search chooses it for a free-spin
//! job: a smooth periodic function of the place on the turn that the path's targets carry.

use nalgebra::Matrix3;

/// Knots of a [`SpinProfile`] per edge.
pub const SPIN_KNOTS_PER_EDGE: usize = 32;

/// A spin about the tool axis along one turn: a periodic uniform cubic B-spline (C2, so the
/// joints it turns keep continuous accelerations) over the turn's arc parameter `w = edge + u`,
/// `SPIN_KNOTS_PER_EDGE` control points per edge, radians, plus `winding` whole turns spread
/// evenly over the turn (a tool whose spin goes once round per turn ends in the orientation it
/// began with). Every turn repeats it, so a plan with it closes each turn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinProfile {
    /// Control points of the periodic part, radians; all zero for no spin.
    knots: [f64; 4 * SPIN_KNOTS_PER_EDGE],
    /// Whole turns of spin per turn of the path.
    winding: i32,
    /// Whether any knot is set (a track of zeros is no track: the targets stay the path's own).
    active: bool,
}

impl Default for SpinProfile {
    fn default() -> Self {
        SpinProfile::NONE
    }
}

impl SpinProfile {
    /// No spin: the spin reference alone fixes the tool's spin.
    pub const NONE: SpinProfile = SpinProfile {
        knots: [0.0; 4 * SPIN_KNOTS_PER_EDGE],
        winding: 0,
        active: false,
    };

    /// The track of the periodic part `knots` (control points, radians, edge 0's first) and
    /// `winding` whole turns per turn.
    pub fn from_knots(knots: [f64; 4 * SPIN_KNOTS_PER_EDGE], winding: i32) -> SpinProfile {
        SpinProfile {
            knots,
            winding,
            active: true,
        }
    }

    /// Whole turns of spin per turn of the path.
    pub fn winding(&self) -> i32 {
        self.winding
    }

    /// Whether the track turns the tool at all (a searched free spin).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The control points, radians.
    pub fn knots(&self) -> &[f64; 4 * SPIN_KNOTS_PER_EDGE] {
        &self.knots
    }

    /// The spin at fraction `u` of edge `edge`'s arc (u may lie a little outside [0, 1]), radians.
    #[inline]
    pub fn at(&self, edge: u32, u: f64) -> f64 {
        if !self.active {
            return 0.0;
        }
        let n = self.knots.len() as f64;
        let w = (edge % 4) as f64 + u;
        let x = (w * SPIN_KNOTS_PER_EDGE as f64).rem_euclid(n);
        let i = x.floor();
        let t = x - i;
        let i = i as usize;
        let len = self.knots.len();
        let c = |k: usize| self.knots[(i + len + k - 1) % len];
        let t2 = t * t;
        let t3 = t2 * t;
        let one = 1.0 - t;
        (one * one * one * c(0)
            + (3.0 * t3 - 6.0 * t2 + 4.0) * c(1)
            + (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * c(2)
            + t3 * c(3))
            / 6.0
            + self.winding as f64 * std::f64::consts::TAU * w / 4.0
    }

    /// `rotation` turned by the spin at `(edge, u)` about its own z axis (the tool axis).
    #[inline]
    pub fn apply(&self, rotation: Matrix3<f64>, edge: u32, u: f64) -> Matrix3<f64> {
        if !self.active {
            return rotation;
        }
        spun(&rotation, self.at(edge, u))
    }
}

/// `rotation` turned by `angle` radians about its own z axis (the tool axis).
#[inline]
pub fn spun(rotation: &Matrix3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let x = rotation.column(0) * c + rotation.column(1) * s;
    let y = rotation.column(1) * c - rotation.column(0) * s;
    Matrix3::from_columns(&[x, y, rotation.column(2).into_owned()])
}
