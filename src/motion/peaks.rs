//! The peaks of the servo interpolant: the largest |velocity|, |acceleration| and |jerk| of each
//! quintic segment ([`segment_peaks`]), of a stretch of rows ([`interpolant_peaks`]), and the
//! fold of several segments into one ([`Peaks::sup`]). The planner's timing laws, the feed
//! report and the controller's local stop bounds all read the motion through these.
//!
//! Pure arithmetic on fixed-size arrays: no allocation.

use super::interpolate::{segment, LAG};
use crate::kinematics::{Joints, JOINTS};

/// The largest |velocity|, |acceleration| and |jerk| per joint of an interpolated stretch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peaks {
    /// Largest |velocity| per joint, rad/s (sampled at 17 points per segment).
    pub velocity: Joints,
    /// Largest |acceleration| per joint, rad/s^2 (exact: ends and turning points).
    pub acceleration: Joints,
    /// Largest |jerk| per joint, rad/s^3 (exact: ends and vertex of each segment's quadratic).
    pub jerk: Joints,
}

impl Peaks {
    /// No motion: every peak 0.
    pub fn zero() -> Peaks {
        Peaks {
            velocity: Joints::zeros(),
            acceleration: Joints::zeros(),
            jerk: Joints::zeros(),
        }
    }

    /// The larger of two stretches' peaks, joint by joint.
    pub fn sup(&self, other: &Peaks) -> Peaks {
        Peaks {
            velocity: self.velocity.sup(&other.velocity),
            acceleration: self.acceleration.sup(&other.acceleration),
            jerk: self.jerk.sup(&other.jerk),
        }
    }
}

/// The peaks of the interpolant's segment from `knots[2]` to `knots[3]` (knots k-2 ..= k+3 of
/// setpoints `period` apart).
pub fn segment_peaks(knots: &[Joints; 6], period: f64) -> Peaks {
    let mut peaks = Peaks::zero();
    let (s1, s2) = (1.0 / period, 1.0 / (period * period));
    let s3 = s1 * s2;
    let c = segment(knots);
    #[allow(clippy::needless_range_loop)] // j indexes six coefficient vectors and three peaks
    for j in 0..JOINTS {
        let (c1, c2, c3, c4, c5) = (c[1][j], c[2][j], c[3][j], c[4][j], c[5][j]);
        let jerk = |x: f64| (6.0 * c3 + 24.0 * c4 * x + 60.0 * c5 * x * x).abs();
        let accel =
            |x: f64| (2.0 * c2 + 6.0 * c3 * x + 12.0 * c4 * x * x + 20.0 * c5 * x * x * x).abs();
        let mut jmax = jerk(0.0).max(jerk(1.0));
        let mut amax = accel(0.0).max(accel(1.0));
        if c5 != 0.0 {
            let vertex = -c4 / (5.0 * c5);
            if (0.0..=1.0).contains(&vertex) {
                jmax = jmax.max(jerk(vertex));
            }
        }
        // The acceleration turns where the jerk is 0: 60 c5 x^2 + 24 c4 x + 6 c3 = 0.
        let (qa, qb, qc) = (60.0 * c5, 24.0 * c4, 6.0 * c3);
        let roots = if qa != 0.0 {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let r = disc.sqrt();
                [(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)]
            } else {
                [f64::NAN; 2]
            }
        } else if qb != 0.0 {
            [-qc / qb, f64::NAN]
        } else {
            [f64::NAN; 2]
        };
        for x in roots {
            if (0.0..=1.0).contains(&x) {
                amax = amax.max(accel(x));
            }
        }
        let mut vmax = 0.0f64;
        for i in 0..=16 {
            let x = i as f64 / 16.0;
            let v = c1 + x * (2.0 * c2 + x * (3.0 * c3 + x * (4.0 * c4 + x * 5.0 * c5)));
            vmax = vmax.max(v.abs());
        }
        peaks.velocity[j] = vmax * s1;
        peaks.acceleration[j] = amax * s2;
        peaks.jerk[j] = jmax * s3;
    }
    peaks
}

/// The largest |velocity|, |acceleration| and |jerk| of the interpolant over segments
/// `from .. to` of `rows` (setpoints `period` apart, at rest before the first and after the
/// last). Finite differences of the interpolant's positions at any cycle never exceed its
/// acceleration and jerk peaks (a difference is an average of the derivative), so these bound
/// what a servo-rate check can measure, at every cycle at once.
pub fn interpolant_peaks(rows: &[Joints], period: f64, from: usize, to: usize) -> Peaks {
    let mut peaks = Peaks::zero();
    if rows.is_empty() {
        return peaks;
    }
    let last = rows.len() as i64 - 1;
    let knot = |k: i64| rows[k.clamp(0, last) as usize];
    for k in from as i64..to.min(rows.len()) as i64 {
        let p: [Joints; 6] = std::array::from_fn(|i| knot(k - LAG + i as i64));
        peaks = peaks.sup(&segment_peaks(&p, period));
    }
    peaks
}
