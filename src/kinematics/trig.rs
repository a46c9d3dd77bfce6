//! Sine and cosine of a joint angle together, inlined: fdlibm's kernels (polynomials of degree 13
//! and 14 on [-pi/4, pi/4], under one unit in the last place there) after a two-constant
//! Cody-Waite reduction by pi/2. A forward kinematics evaluation needs six of them; libm's
//! `sin_cos` is a call each that the compiler cannot interleave, and was most of an evaluation's
//! time. Arguments beyond [`REDUCED_RANGE`] (never a joint angle, not even mid-iteration) go to
//! libm.

// fdlibm's constants as it publishes them (each parses to the double it names), so that they
// can be checked against its source.
#![allow(clippy::excessive_precision)]

/// Largest |x| reduced here; beyond it (or for a non-finite x) libm's `sin_cos` is used.
pub const REDUCED_RANGE: f64 = 256.0;

/// pi/2 to 33 bits: `k * PIO2_HI` is exact for |k| below 2^20.
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
/// pi/2 - PIO2_HI.
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5 x 2^52: adding and subtracting it rounds a double below 2^51 to the nearest integer
/// (ties to even) without `round`, which baseline x86-64 (no SSE4.1) makes a libm call.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// fdlibm's `__kernel_sin(x, 0)`, |x| <= pi/4.
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    let z = x * x;
    let v = z * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    x + v * (S1 + z * r)
}

/// fdlibm's `__kernel_cos(x, 0)`, |x| <= pi/4.
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    let z = x * x;
    let r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z * r)
}

/// `(sin x, cos x)`, within about one unit in the last place of libm's.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > REDUCED_RANGE {
        return x.sin_cos();
    }
    let k = (x * TWO_OVER_PI + ROUNDER) - ROUNDER;
    // x - k pi/2: the first product is exact and close to x, so the subtraction is too.
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let (s, c) = (kernel_sin(r), kernel_cos(r));
    // Quadrant q: (s, c), (c, -s), (-s, -c), (-c, s) for q = 0, 1, 2, 3, without branches.
    let q = k as i64;
    let (sin, cos) = if q & 1 == 0 { (s, c) } else { (c, s) };
    let sin_sign = if q & 2 == 0 { 1.0 } else { -1.0 };
    let cos_sign = if (q + 1) & 2 == 0 { 1.0 } else { -1.0 };
    (sin * sin_sign, cos * cos_sign)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance between two doubles in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    #[test]
    fn sin_cos_agrees_with_libm_over_every_joint_angle() {
        let mut worst = (0u64, 0.0f64);
        let n = 2_000_000;
        for k in 0..=n {
            // -16 .. 16 rad, past every joint range and any mid-iteration excursion.
            let x = -16.0 + 32.0 * k as f64 / n as f64;
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            // Near a zero of sin or cos, compare absolutely (an ulp of a tiny value is no error).
            for (v, l) in [(s, ls), (c, lc)] {
                let u = if l.abs() < 1e-3 {
                    ((v - l).abs() / f64::EPSILON) as u64
                } else {
                    ulps(v, l)
                };
                if u > worst.0 {
                    worst = (u, x);
                }
            }
        }
        assert!(worst.0 <= 1, "{} ulps at x = {}", worst.0, worst.1);
    }

    #[test]
    fn exact_values_and_the_libm_range() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() <= f64::EPSILON && c.abs() < 1e-16);
        for x in [1e3, -1e6, 1e300] {
            assert_eq!(sin_cos(x), x.sin_cos());
        }
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
    }
}
