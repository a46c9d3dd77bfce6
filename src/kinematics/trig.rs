//! Sine and cosine of a joint angle together, inlined: fdlibm's kernels (polynomials of degree 13
//! and 14 on [-pi/4, pi/4], under one unit in the last place there) after a two-constant
//! Cody-Waite reduction by pi/2. A forward kinematics evaluation needs six of them; libm's
//! `sin_cos` is a call each that the compiler cannot interleave, and was most of an evaluation's
//! time. Arguments beyond [`REDUCED_RANGE`] (never a joint angle, not even mid-iteration) go to
//! libm. [`sin_cos6`] takes an evaluation's six angles at once, two at a time on x86-64.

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

/// The sines and cosines of six joint angles: [`sin_cos`] of each, to the bit. Where all six
/// are within [`REDUCED_RANGE`], on x86-64 they are computed two at a time in SSE2's two lanes
/// (baseline on x86-64: the same operations on the same values, so the same bits, in three
/// independent chains the processor overlaps, where six scalar calls were a loop).
#[inline(always)]
pub fn sin_cos6(x: &[f64; 6]) -> [(f64, f64); 6] {
    #[cfg(target_arch = "x86_64")]
    if x.iter().all(|v| v.abs() <= REDUCED_RANGE) {
        return lanes::sin_cos6(x);
    }
    x.map(sin_cos)
}

#[cfg(target_arch = "x86_64")]
mod lanes {
    //! [`sin_cos`] two angles at a time, in SSE2's lanes. Every intrinsic here is SSE2's, which
    //! every x86-64 processor has (it is in the target's baseline), and none touches memory:
    //! that is each `unsafe` block's whole justification.

    use super::*;
    use std::arch::x86_64::*;

    /// Six angles as three pairs, each pair [`sin_cos2`]'d.
    #[inline(always)]
    pub(super) fn sin_cos6(x: &[f64; 6]) -> [(f64, f64); 6] {
        let mut out = [(0.0, 0.0); 6];
        for (pair, out) in x.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
            let (s, c) = sin_cos2(unsafe { _mm_set_pd(pair[1], pair[0]) });
            unsafe {
                out[0] = (_mm_cvtsd_f64(s), _mm_cvtsd_f64(c));
                out[1] = (
                    _mm_cvtsd_f64(_mm_unpackhi_pd(s, s)),
                    _mm_cvtsd_f64(_mm_unpackhi_pd(c, c)),
                );
            }
        }
        out
    }

    #[inline(always)]
    fn splat(v: f64) -> __m128d {
        unsafe { _mm_set1_pd(v) }
    }

    #[inline(always)]
    fn add(a: __m128d, b: __m128d) -> __m128d {
        unsafe { _mm_add_pd(a, b) }
    }

    #[inline(always)]
    fn sub(a: __m128d, b: __m128d) -> __m128d {
        unsafe { _mm_sub_pd(a, b) }
    }

    #[inline(always)]
    fn mul(a: __m128d, b: __m128d) -> __m128d {
        unsafe { _mm_mul_pd(a, b) }
    }

    /// `a` where `mask` is set, else `b`.
    #[inline(always)]
    fn select(mask: __m128d, a: __m128d, b: __m128d) -> __m128d {
        unsafe { _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b)) }
    }

    /// [`super::sin_cos`] of each lane, for lanes within [`REDUCED_RANGE`]: its operations in
    /// its order, lane by lane.
    #[inline(always)]
    fn sin_cos2(x: __m128d) -> (__m128d, __m128d) {
        let rounded = add(mul(x, splat(TWO_OVER_PI)), splat(ROUNDER));
        let k = sub(rounded, splat(ROUNDER));
        let r = sub(sub(x, mul(k, splat(PIO2_HI))), mul(k, splat(PIO2_LO)));

        let z = mul(r, r);
        let v = mul(z, r);
        // fdlibm's Horner forms spelled out, in their order of operations.
        let poly = add(
            splat(S2),
            mul(
                z,
                add(
                    splat(S3),
                    mul(z, add(splat(S4), mul(z, add(splat(S5), mul(z, splat(S6)))))),
                ),
            ),
        );
        let s = add(r, mul(v, add(splat(S1), mul(z, poly))));

        let poly = mul(
            z,
            add(
                splat(C1),
                mul(
                    z,
                    add(
                        splat(C2),
                        mul(
                            z,
                            add(
                                splat(C3),
                                mul(z, add(splat(C4), mul(z, add(splat(C5), mul(z, splat(C6)))))),
                            ),
                        ),
                    ),
                ),
            ),
        );
        let hz = mul(splat(0.5), z);
        let w = sub(splat(1.0), hz);
        let c = add(w, add(sub(sub(splat(1.0), w), hz), mul(z, poly)));

        // `rounded` is 1.5 x 2^52 + k, where a unit in the last place is worth 1: the low bits
        // of its representation are k's (two's complement, as `k as i64`'s), the lowest two the
        // quadrant.
        unsafe {
            let bits = _mm_castpd_si128(rounded);
            // Each lane's low 32 bits copied into its high half, so a 32-bit compare masks 64 bits.
            let low = _mm_shuffle_epi32::<0b10_10_00_00>(bits);
            let one = _mm_set1_epi32(1);
            let odd = _mm_castsi128_pd(_mm_cmpeq_epi32(_mm_and_si128(low, one), one));
            let sign = _mm_set1_epi64x(i64::MIN);
            // Bit 1 of the quadrant (of the quadrant + 1 for the cosine) moved to the sign bit.
            let sin_flip = _mm_castsi128_pd(_mm_and_si128(_mm_slli_epi64::<62>(bits), sign));
            let cos_bits = _mm_add_epi64(bits, _mm_set1_epi64x(1));
            let cos_flip = _mm_castsi128_pd(_mm_and_si128(_mm_slli_epi64::<62>(cos_bits), sign));
            (
                _mm_xor_pd(select(odd, c, s), sin_flip),
                _mm_xor_pd(select(odd, s, c), cos_flip),
            )
        }
    }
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
    fn six_at_a_time_are_each_one_to_the_bit() {
        // Every quadrant, both signs, the range's edges and beyond them (libm's share).
        let mut angles: Vec<f64> = (0..=60_000)
            .map(|k| -16.0 + k as f64 * 32.0 / 60_000.0)
            .collect();
        angles.extend([0.0, -0.0, REDUCED_RANGE, -REDUCED_RANGE, 1e3, f64::NAN]);
        for (i, window) in angles.windows(6).enumerate() {
            // Shuffled so that each lane sees angles of every quadrant.
            let x: [f64; 6] = std::array::from_fn(|j| window[(j * 5 + i) % 6]);
            for (got, &v) in sin_cos6(&x).iter().zip(&x) {
                let want = sin_cos(v);
                assert_eq!(
                    (got.0.to_bits(), got.1.to_bits()),
                    (want.0.to_bits(), want.1.to_bits()),
                    "x = {v}"
                );
            }
        }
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
