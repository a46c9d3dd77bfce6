//! The servo-rate interpolator: turns the setpoint stream (one every `period`, e.g. 40 ms) into
//! positions at any plan time, so that a robot cycle of 8, 4 or 2 ms gets a position of its own.
//!
//! Each segment between knots k and k+1 is a quintic Hermite polynomial whose end velocities and
//! accelerations come from the five-point central differences of the neighbouring setpoints:
//!
//! ```text
//!   v_k = (p_{k-2} - 8 p_{k-1} + 8 p_{k+1} - p_{k+2}) / 12T
//!   a_k = (-p_{k-2} + 16 p_{k-1} - 30 p_k + 16 p_{k+1} - p_{k+2}) / 12T^2
//! ```
//!
//! Neighbouring segments share position, velocity and acceleration at their knot, so the curve
//! is C2 and passes through every setpoint exactly; it is local (a segment needs knots k-2 ..
//! k+3 only), so it works from a small fixed window of setpoints and lags the newest setpoint by
//! three periods. Why five points: a quintic's jerk is very sensitive to its end velocities
//! (36 / T^2 per unit of error), and the three-point difference's error `T^2 q''' / 6` made the
//! interpolated jerk several times the motion's own wherever the jerk was not zero (measured on
//! the smooth law's ramps: 5 x at 4 ms); the five-point error is `T^4 q^(5) / 30`.
//!
//! Before the first setpoint the arm is taken to be at rest there (the knots before it repeat
//! it); after the stream ends, [`ServoInterpolator::hold`] repeats the last one (the arm stays
//! there) or [`ServoInterpolator::extrapolate`] continues the curve (for a motion that is
//! brought to rest on the last one by its time scale, as the controller's is). Nothing here
//! allocates: the window is an array of [`WINDOW`] joint vectors.

use crate::kinematics::{Joints, JOINTS};

/// Setpoints the interpolator keeps (the newest and the seven before it).
pub const WINDOW: usize = 8;

/// The interpolated motion at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Joint positions, rad.
    pub position: Joints,
    /// Joint velocities, rad/s.
    pub velocity: Joints,
    /// Joint accelerations, rad/s^2.
    pub acceleration: Joints,
    /// Joint jerks, rad/s^3 (piecewise: it may jump at a knot, the curve being C2).
    pub jerk: Joints,
}

/// Why a sample could not be taken: the plan time lies outside what the window holds.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum WindowError {
    /// The segment needs a setpoint not pushed yet (push more, or `hold` at the end).
    #[error("plan time {time_s} s needs setpoint {needed}, the newest is {newest}")]
    Ahead {
        /// The plan time asked for, seconds.
        time_s: f64,
        /// The setpoint index it needs.
        needed: i64,
        /// The newest setpoint pushed.
        newest: i64,
    },
    /// The segment needs a setpoint that has left the window.
    #[error("plan time {time_s} s needs setpoint {needed}, the oldest kept is {oldest}")]
    Behind {
        /// The plan time asked for, seconds.
        time_s: f64,
        /// The setpoint index it needs.
        needed: i64,
        /// The oldest setpoint kept.
        oldest: i64,
    },
    /// The plan time is not a finite number.
    #[error("plan time {0} s is not a finite number")]
    NotFinite(f64),
}

/// A C2 quintic-Hermite interpolator over a sliding window of setpoints; setpoint k is at plan
/// time `k * period`.
#[derive(Clone, Debug)]
pub struct ServoInterpolator {
    period: f64,
    /// Ring of knots; knot k lives at `k mod WINDOW` (k may be negative before the start).
    knots: [Joints; WINDOW],
    /// Index of the newest knot.
    newest: i64,
}

impl ServoInterpolator {
    /// An interpolator whose setpoint 0 is `first`, setpoints `period` seconds apart (> 0). The
    /// arm is at rest at `first` before it.
    pub fn new(period: f64, first: Joints) -> ServoInterpolator {
        ServoInterpolator {
            period,
            knots: [first; WINDOW],
            newest: 0,
        }
    }

    /// The setpoint period, seconds.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Appends the next setpoint (index `newest + 1`).
    pub fn push(&mut self, q: Joints) {
        self.newest += 1;
        self.knots[self.newest.rem_euclid(WINDOW as i64) as usize] = q;
    }

    /// Appends the newest setpoint again: the stream has ended and the arm stays there.
    pub fn hold(&mut self) {
        let last = self.knot(self.newest);
        self.push(last);
    }

    /// Appends a knot extrapolated (cubic) from the newest four: where the stream would have
    /// gone next. After a stream that ends in motion, such knots keep the curve on the path up
    /// to its last setpoint (held knots would bend the last segment toward a stop).
    pub fn extrapolate(&mut self) {
        let k = |i: i64| self.knot(self.newest - i);
        let next = k(0) * 4.0 - k(1) * 6.0 + k(2) * 4.0 - k(3);
        self.push(next);
    }

    /// Index of the newest setpoint pushed (0 after `new`).
    pub fn newest(&self) -> i64 {
        self.newest
    }

    /// The latest plan time that can be sampled with the setpoints pushed so far, seconds.
    pub fn latest_time(&self) -> f64 {
        (self.newest - LEAD + 1) as f64 * self.period
    }

    /// The earliest plan time still in the window, seconds.
    pub fn earliest_time(&self) -> f64 {
        (self.newest - WINDOW as i64 + 1 + LAG) as f64 * self.period
    }

    fn knot(&self, k: i64) -> Joints {
        self.knots[k.rem_euclid(WINDOW as i64) as usize]
    }

    /// The interpolated motion at plan time `t` seconds (setpoint k at `k * period`). Needs
    /// setpoints `floor(t / period) - 2 ..= floor(t / period) + 3` in the window.
    pub fn sample(&self, t: f64) -> Result<Sample, WindowError> {
        if !t.is_finite() {
            return Err(WindowError::NotFinite(t));
        }
        let u = t / self.period;
        let mut k = u.floor() as i64;
        // The last sampleable instant is the end of the last complete segment.
        if k + LEAD > self.newest && u == (self.newest - LEAD + 1) as f64 {
            k -= 1;
        }
        if k + LEAD > self.newest {
            return Err(WindowError::Ahead {
                time_s: t,
                needed: k + LEAD,
                newest: self.newest,
            });
        }
        let oldest = self.newest - WINDOW as i64 + 1;
        if k - LAG < oldest {
            return Err(WindowError::Behind {
                time_s: t,
                needed: k - LAG,
                oldest,
            });
        }
        let x = u - k as f64;
        let p: [Joints; 6] = std::array::from_fn(|i| self.knot(k - LAG + i as i64));
        let mut sample = evaluate(&segment(&p), x, self.period);
        if x == 1.0 {
            // The end of a segment is its knot, exactly (the coefficients' sum is not).
            sample.position = p[3];
        }
        Ok(sample)
    }
}

/// Setpoints a segment needs before its first knot.
pub(super) const LAG: i64 = 2;
/// Setpoints a segment needs after its first knot (its second knot and two more): to sample plan
/// time t, setpoints up to `floor(t / period) + LEAD` must have been pushed.
pub const LEAD: i64 = 3;

/// The knot velocity (in knot units: per period) and acceleration (per period squared) at
/// `p[2]` from the five-point central differences.
#[inline]
fn knot_derivatives(p: &[f64; 5]) -> (f64, f64) {
    let v = (p[0] - 8.0 * p[1] + 8.0 * p[3] - p[4]) / 12.0;
    let a = (-p[0] + 16.0 * p[1] - 30.0 * p[2] + 16.0 * p[3] - p[4]) / 12.0;
    (v, a)
}

/// The six coefficients (in the segment's own time x in [0, 1]) of each joint's quintic.
pub(super) type Coefficients = [Joints; 6];

/// The quintic Hermite of the segment from `p[2]` to `p[3]`, `p[0..6]` being knots k-2 ..= k+3.
#[inline]
pub(super) fn segment(p: &[Joints; 6]) -> Coefficients {
    let mut c = [Joints::zeros(); 6];
    for j in 0..JOINTS {
        // Position, velocity and acceleration at both ends, in units of the segment's x.
        let (a, b) = (p[2][j], p[3][j]);
        let (va, aa) = knot_derivatives(&[p[0][j], p[1][j], p[2][j], p[3][j], p[4][j]]);
        let (vb, ab) = knot_derivatives(&[p[1][j], p[2][j], p[3][j], p[4][j], p[5][j]]);
        let d = b - a;
        c[0][j] = a;
        c[1][j] = va;
        c[2][j] = 0.5 * aa;
        c[3][j] = 10.0 * d - 6.0 * va - 4.0 * vb - 1.5 * aa + 0.5 * ab;
        c[4][j] = -15.0 * d + 8.0 * va + 7.0 * vb + 1.5 * aa - ab;
        c[5][j] = 6.0 * d - 3.0 * (va + vb) - 0.5 * (aa - ab);
    }
    c
}

/// Position and its first three time derivatives at `x` in [0, 1] of a segment of `period` s.
#[inline]
fn evaluate(c: &Coefficients, x: f64, period: f64) -> Sample {
    let (x2, x3) = (x * x, x * x * x);
    let (x4, x5) = (x3 * x, x3 * x2);
    let (s1, s2) = (1.0 / period, 1.0 / (period * period));
    let s3 = s2 * s1;
    Sample {
        position: c[0] + c[1] * x + c[2] * x2 + c[3] * x3 + c[4] * x4 + c[5] * x5,
        velocity: (c[1]
            + c[2] * (2.0 * x)
            + c[3] * (3.0 * x2)
            + c[4] * (4.0 * x3)
            + c[5] * (5.0 * x4))
            * s1,
        acceleration: (c[2] * 2.0 + c[3] * (6.0 * x) + c[4] * (12.0 * x2) + c[5] * (20.0 * x3))
            * s2,
        jerk: (c[3] * 6.0 + c[4] * (24.0 * x) + c[5] * (60.0 * x2)) * s3,
    }
}

/// Feeds `rows` (setpoints `period` apart) through an interpolator and calls `each` with the
/// plan time and the motion at every `cycle` seconds from the first row to the last
/// (`t = m * cycle`), holding the last row after the end. The streaming use, for whole files: nothing is allocated. Nothing is
/// sampled unless `period` and `cycle` are finite and above 0.
pub fn for_each_servo_sample(
    rows: &[Joints],
    period: f64,
    cycle: f64,
    mut each: impl FnMut(f64, &Sample),
) {
    let Some(first) = rows.first() else {
        return;
    };
    if !(period.is_finite() && period > 0.0 && cycle.is_finite() && cycle > 0.0) {
        return;
    }
    let mut interpolator = ServoInterpolator::new(period, *first);
    let mut pushed = 1usize;
    let end = (rows.len() - 1) as f64 * period;
    let steps = (end / cycle + 1e-9).floor() as u64;
    for m in 0..=steps {
        let t = (m as f64 * cycle).min(end);
        // The segment of t needs the three setpoints after its first knot.
        let needed = (t / period).floor() as i64 + LEAD;
        while interpolator.newest() < needed {
            match rows.get(pushed) {
                Some(q) => interpolator.push(*q),
                None => interpolator.hold(),
            }
            pushed += 1;
        }
        let sample = interpolator
            .sample(t)
            .expect("the window holds the segment's four setpoints: they were just pushed");
        each(t, &sample);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::interpolant_peaks;

    fn wave(t: f64) -> Joints {
        Joints::from_fn(|j, _| (0.7 * t + j as f64).sin() * (1.0 + 0.1 * j as f64) + 0.2 * t)
    }

    fn filled(period: f64, knots: &[Joints]) -> ServoInterpolator {
        let mut s = ServoInterpolator::new(period, knots[0]);
        for q in &knots[1..] {
            s.push(*q);
        }
        s
    }

    #[test]
    fn passes_through_every_setpoint() {
        let period = 0.04;
        let knots: Vec<Joints> = (0..8).map(|k| wave(k as f64 * period)).collect();
        let s = filled(period, &knots);
        // Knots 2 ..= 5 have their neighbours in the window; knot 5 is the latest instant.
        for (k, q) in knots.iter().enumerate().take(6).skip(2) {
            let at = s.sample(k as f64 * period).unwrap();
            assert!((at.position - q).amax() < 1e-14, "knot {k}");
        }
        assert!(s.sample(5.0 * period + 1e-9).is_err());
        assert_eq!(s.latest_time(), 5.0 * period);
        assert_eq!(s.earliest_time(), 2.0 * period);
    }

    /// At each knot, the segment before and the segment after agree in position, velocity and
    /// acceleration (C2), and the velocity and acceleration are the five-point differences.
    #[test]
    fn is_c2_at_the_knots() {
        let period = 0.008;
        let knots: Vec<Joints> = (0..8)
            .map(|k| {
                // Rough data (not a smooth function): continuity must not depend on smoothness.
                Joints::from_fn(|j, _| ((k * 7 + j * 3) % 5) as f64 * 0.01)
            })
            .collect();
        let s = filled(period, &knots);
        // Knots 3 and 4 have a whole segment on each side in the window.
        for k in 3..5 {
            let t = k as f64 * period;
            let eps = 1e-9 * period;
            let (before, after) = (s.sample(t - eps).unwrap(), s.sample(t + eps).unwrap());
            let at = s.sample(t).unwrap();
            assert!((before.position - after.position).amax() < 1e-9);
            assert!(
                (before.velocity - after.velocity).amax() < 1e-5,
                "knot {k}: {} vs {}",
                before.velocity,
                after.velocity
            );
            assert!((before.acceleration - after.acceleration).amax() < 1e-2);
            let (m2, m1, c, p1, p2) = (
                knots[k - 2],
                knots[k - 1],
                knots[k],
                knots[k + 1],
                knots[k + 2],
            );
            let v = (m2 - m1 * 8.0 + p1 * 8.0 - p2) / (12.0 * period);
            let a = (-m2 + m1 * 16.0 - c * 30.0 + p1 * 16.0 - p2) / (12.0 * period * period);
            assert!((at.velocity - v).amax() < 1e-9 * v.amax().max(1.0));
            assert!((at.acceleration - a).amax() < 1e-7 * a.amax().max(1.0));
        }
    }

    /// The derivatives it reports are those of its positions (checked by finite differences).
    #[test]
    fn derivatives_are_those_of_the_positions() {
        let period = 0.04;
        let knots: Vec<Joints> = (0..8).map(|k| wave(k as f64 * period)).collect();
        let s = filled(period, &knots);
        let h = 1e-5;
        // Away from the knots (multiples of 0.04 s), where the jerk may jump.
        for t in [0.085, 0.11, 0.1234, 0.19] {
            let (m, c, p) = (
                s.sample(t - h).unwrap(),
                s.sample(t).unwrap(),
                s.sample(t + h).unwrap(),
            );
            let v = (p.position - m.position) / (2.0 * h);
            let a = (p.velocity - m.velocity) / (2.0 * h);
            let k = (p.acceleration - m.acceleration) / (2.0 * h);
            assert!((v - c.velocity).amax() < 1e-6);
            assert!((a - c.acceleration).amax() < 1e-4);
            assert!((k - c.jerk).amax() < 1e-2);
        }
    }

    /// On a smooth motion the interpolant is close to it between the knots, and so are its
    /// velocity and acceleration (central differences are second-order accurate).
    #[test]
    fn follows_a_smooth_motion_between_knots() {
        let period = 0.04;
        let knots: Vec<Joints> = (0..8).map(|k| wave(k as f64 * period)).collect();
        let s = filled(period, &knots);
        for i in 0..=100 {
            let t = period * (2.0 + 3.0 * i as f64 / 100.0);
            let at = s.sample(t).unwrap();
            assert!((at.position - wave(t)).amax() < 2e-8, "t {t}");
            // Its jerk is the motion's, to a few parts in a thousand (the motion's jerk is
            // about 0.4 rad/s^3 here).
            let h = 1e-4;
            let jerk = (wave(t + 2.0 * h) - wave(t + h) * 2.0 + wave(t - h) * 2.0
                - wave(t - 2.0 * h))
                / (2.0 * h * h * h);
            assert!(
                (at.jerk - jerk).amax() < 2e-3,
                "t {t}: {} vs {}",
                at.jerk,
                jerk
            );
        }
    }

    #[test]
    fn reproduces_a_quartic_exactly() {
        let period = 0.01;
        let f = |t: f64| {
            Joints::from_fn(|j, _| {
                1.0 + (j as f64 - 2.5) * t + 3.0 * t * t - 2.0 * t.powi(3) + t.powi(4)
            })
        };
        let knots: Vec<Joints> = (0..8).map(|k| f(k as f64 * period)).collect();
        let s = filled(period, &knots);
        for i in 0..=50 {
            let t = 2.0 * period + 3.0 * period * i as f64 / 50.0;
            let at = s.sample(t).unwrap();
            assert!((at.position - f(t)).amax() < 1e-12);
            let jerk = -12.0 + 24.0 * t;
            assert!(
                (at.jerk - Joints::repeat(jerk)).amax() < 1e-4,
                "{}",
                at.jerk
            );
        }
    }

    #[test]
    fn starts_at_rest_and_holds_at_the_end() {
        let q = Joints::repeat(0.3);
        let mut s = ServoInterpolator::new(0.04, q);
        s.hold();
        s.hold();
        let at = s.sample(0.0).unwrap();
        assert_eq!(at.position, q);
        assert!(at.velocity.amax() < 1e-12);
        // A window that has moved on refuses old times and times not yet pushed, with the reason.
        for _ in 0..10 {
            s.hold();
        }
        assert!(matches!(s.sample(0.0), Err(WindowError::Behind { .. })));
        assert!(matches!(s.sample(1.0), Err(WindowError::Ahead { .. })));
        assert!(matches!(s.sample(f64::NAN), Err(WindowError::NotFinite(_))));
        assert!(s.sample(s.latest_time()).is_ok());
        assert!(s.sample(s.earliest_time()).is_ok());
    }

    /// The peaks bound what finite differences of servo samples measure, and are reached.
    #[test]
    fn interpolant_peaks_bound_the_servo_differences() {
        let period = 0.04;
        let rows: Vec<Joints> = (0..40)
            .map(|k| {
                let t = k as f64 * period;
                Joints::from_fn(|j, _| {
                    (3.0 * t + j as f64).sin() * (0.2 + 0.05 * j as f64)
                        + if k > 20 { 0.01 } else { 0.0 }
                })
            })
            .collect();
        let peaks = interpolant_peaks(&rows, period, 0, rows.len());
        for cycle in [0.008, 0.004, 0.001] {
            let mut history: Vec<Joints> = Vec::new();
            let (mut amax, mut jmax) = (Joints::zeros(), Joints::zeros());
            for_each_servo_sample(&rows, period, cycle, |_, s| {
                history.push(s.position);
                let n = history.len();
                if n >= 4 {
                    let (a, b, c, d) = (
                        history[n - 4],
                        history[n - 3],
                        history[n - 2],
                        history[n - 1],
                    );
                    amax = amax.sup(&((d - c * 2.0 + b) / (cycle * cycle)).abs());
                    jmax = jmax.sup(&((d - c * 3.0 + b * 3.0 - a) / (cycle * cycle * cycle)).abs());
                }
            });
            for j in 0..JOINTS {
                assert!(
                    amax[j] <= peaks.acceleration[j] * (1.0 + 1e-9),
                    "{cycle} J{j}"
                );
                assert!(jmax[j] <= peaks.jerk[j] * (1.0 + 1e-9), "{cycle} J{j}");
                if cycle == 0.001 {
                    // At a fine cycle the differences come close to the peaks (a jerk that jumps at a
                    // knot is averaged over three cycles, so not all the way).
                    assert!(
                        jmax[j] >= 0.75 * peaks.jerk[j],
                        "J{j}: {} vs {}",
                        jmax[j],
                        peaks.jerk[j]
                    );
                    assert!(amax[j] >= 0.98 * peaks.acceleration[j]);
                }
            }
        }
    }

    #[test]
    fn servo_samples_cover_the_rows_at_the_cycle() {
        let period = 0.04;
        let rows: Vec<Joints> = (0..50).map(|k| wave(k as f64 * period)).collect();
        let mut n = 0usize;
        let mut last = None;
        for_each_servo_sample(&rows, period, 0.004, |_, s| {
            n += 1;
            last = Some(s.position);
        });
        assert_eq!(n, 49 * 10 + 1);
        assert!((last.unwrap() - rows[49]).amax() < 1e-12);
    }
}
