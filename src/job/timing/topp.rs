//! The time law of one edge under the feed: a time-optimal path-parameter profile under the
//! joints' speed and acceleration bounds where the path is (TOPP-RA), then a jerk-limiting
//! moving average of it in time.
//!
//! The edge's arc fraction u in [0, 1] is gridded at `u_i = i du`; the joint path's first and
//! second derivatives `Q'(u_i)`, `Q''(u_i)` are given. The profile is `x = u'^2` at the grid
//! points with a constant path acceleration `w_i = u''` on each stage, so
//! `x_{i+1} = x_i + 2 du w_i` (Pham and Pham 2018, reachability analysis). Each joint's
//! acceleration `Q'' x + Q' w` is bounded at both ends of every stage (at the far end with
//! `x_{i+1}`: the first-order interpolation variant), the speed by a cap on x per grid point. The
//! backward pass computes each point's largest controllable x (from which the edge can still
//! come to rest at its end), the forward pass takes the largest acceleration that stays
//! controllable, from rest: the time-optimal profile on the grid.
//!
//! The jerk pass: the profile's acceleration is piecewise constant, so its jerk is unbounded. Its
//! moving average over a window of `filter` seconds, `uf(t) = (1/T) int_{t-T}^t u(s) ds`,
//! has `uf''' = (u''(t) - u''(t - T)) / T`: bounded, rest to rest, the distance unchanged and
//! the time longer by T (the FIR construction of jerk-limited motion, as in Biagiotti and
//! Melchiorri's FIR trajectory generators). The caller chooses T (and the share of the
//! acceleration bounds) from the checks' prediction.

use crate::kinematics::{Joints, JOINTS};

/// The path's derivatives at the grid points and the bounds the profile must keep.
pub struct ToppInput<'a> {
    /// Grid step of the arc fraction.
    pub du: f64,
    /// `Q'(u_i)`, i = 0 ..= G.
    pub d1: &'a [Joints],
    /// `Q''(u_i)`, i = 0 ..= G.
    pub d2: &'a [Joints],
    /// The largest `x = u'^2` at each grid point (speed caps: the feed and the joints' speeds).
    pub x_max: &'a [f64],
    /// The acceleration bound per joint, rad/s^2.
    pub accel: Joints,
}

/// The time-optimal profile on the grid and its time law (piecewise constant acceleration).
#[derive(Clone, Debug, PartialEq)]
pub struct ToppLaw {
    /// Grid step of the arc fraction.
    pub du: f64,
    /// Time at each grid point, s (`t[0] = 0`).
    pub t: Vec<f64>,
    /// `u'` at each grid point, 1/s.
    pub v: Vec<f64>,
    /// `u''` on each stage, 1/s^2.
    pub w: Vec<f64>,
    /// `int_0^{t_i} u dt` at each grid point (for the moving average), s.
    pub area: Vec<f64>,
}

/// The interval of stage accelerations w feasible at `x` on stage i, given the next point's
/// largest controllable `next_hi`; `None` if empty.
fn feasible_w(input: &ToppInput, i: usize, x: f64, next_hi: f64) -> Option<(f64, f64)> {
    let two_du = 2.0 * input.du;
    let mut lo = -x / two_du;
    let mut hi = (next_hi - x) / two_du;
    for j in 0..JOINTS {
        let a = input.accel[j];
        // At u_i: d2 x + d1 w; at u_{i+1}: d2' (x + 2 du w) + d1' w.
        let ends = [
            (input.d2[i][j] * x, input.d1[i][j]),
            (
                input.d2[i + 1][j] * x,
                input.d1[i + 1][j] + two_du * input.d2[i + 1][j],
            ),
        ];
        for (c, b) in ends {
            if b.abs() < 1e-300 {
                if c.abs() > a {
                    return None;
                }
                continue;
            }
            let (l, h) = ((-a - c) / b, (a - c) / b);
            let (l, h) = if b > 0.0 { (l, h) } else { (h, l) };
            lo = lo.max(l);
            hi = hi.min(h);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// The time-optimal profile (see the module doc): at rest at both ends of the edge.
pub fn topp(input: &ToppInput) -> ToppLaw {
    let g = input.x_max.len() - 1;
    // Backward pass: the largest controllable x at each point; x = 0 always is (w = 0).
    let mut hi = vec![0.0f64; g + 1];
    for i in (0..g).rev() {
        let top = input.x_max[i].max(0.0);
        hi[i] = if feasible_w(input, i, top, hi[i + 1]).is_some() {
            top
        } else {
            let (mut ok, mut bad) = (0.0f64, top);
            for _ in 0..60 {
                let mid = 0.5 * (ok + bad);
                if feasible_w(input, i, mid, hi[i + 1]).is_some() {
                    ok = mid;
                } else {
                    bad = mid;
                }
            }
            ok
        };
    }
    hi[0] = 0.0;
    // Forward pass: the largest acceleration that stays controllable.
    let mut x = vec![0.0f64; g + 1];
    let mut w = vec![0.0f64; g];
    for i in 0..g {
        let wi = match feasible_w(input, i, x[i], hi[i + 1]) {
            Some((_, top)) => top,
            // Only by rounding (x[i] is controllable): the largest step that stays so.
            None => (hi[i + 1] - x[i]) / (2.0 * input.du),
        };
        x[i + 1] = (x[i] + 2.0 * input.du * wi).clamp(0.0, hi[i + 1].max(0.0));
        w[i] = (x[i + 1] - x[i]) / (2.0 * input.du);
    }
    let v: Vec<f64> = x.iter().map(|x| x.sqrt()).collect();
    let mut t = vec![0.0f64; g + 1];
    let mut area = vec![0.0f64; g + 1];
    for i in 0..g {
        // A point of zero speed inside the edge (a cap of zero) would never be left: floor it.
        let dt = 2.0 * input.du / (v[i] + v[i + 1]).max(1e-9);
        t[i + 1] = t[i] + dt;
        let u0 = i as f64 * input.du;
        area[i + 1] = area[i] + u0 * dt + v[i] * dt * dt / 2.0 + w[i] * dt * dt * dt / 6.0;
    }
    ToppLaw {
        du: input.du,
        t,
        v,
        w,
        area,
    }
}

impl ToppLaw {
    /// The profile's duration, s.
    pub fn duration(&self) -> f64 {
        *self.t.last().expect("at least one stage")
    }

    /// `[u, u', u'', int_0^t u]` at time t (at rest before 0 and after the end).
    pub fn at(&self, t: f64) -> [f64; 4] {
        let end = self.duration();
        if t <= 0.0 {
            return [0.0; 4];
        }
        if t >= end {
            let area = self.area.last().copied().unwrap_or(0.0);
            return [1.0, 0.0, 0.0, area + (t - end)];
        }
        let i = self.t.partition_point(|&ti| ti <= t).saturating_sub(1);
        let i = i.min(self.w.len() - 1);
        let s = t - self.t[i];
        let (u0, v0, w) = (i as f64 * self.du, self.v[i], self.w[i]);
        [
            u0 + v0 * s + w * s * s / 2.0,
            v0 + w * s,
            w,
            self.area[i] + u0 * s + v0 * s * s / 2.0 + w * s * s * s / 6.0,
        ]
    }

    /// The moving average over `filter` seconds at time t: `[u, u', u'', u''']` (see the module
    /// doc); `filter` 0 is the profile itself (u''' then 0).
    pub fn filtered(&self, t: f64, filter: f64) -> [f64; 4] {
        if filter <= 0.0 {
            let [u, v, a, _] = self.at(t);
            return [u, v, a, 0.0];
        }
        if t >= self.duration() + filter {
            return [1.0, 0.0, 0.0, 0.0];
        }
        let now = self.at(t);
        let then = self.at(t - filter);
        [
            ((now[3] - then[3]) / filter).clamp(0.0, 1.0),
            (now[0] - then[0]) / filter,
            (now[1] - then[1]) / filter,
            (now[2] - then[2]) / filter,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight joint path `q = u` on joint 0 (others fixed): the profile is the 1-D
    /// time-optimal one, bang-bang under the acceleration bound, capped by the speed.
    #[test]
    fn a_straight_path_gets_the_bang_bang_profile() {
        let g = 200;
        let mut one = Joints::zeros();
        one[0] = 1.0;
        let d1 = vec![one; g + 1];
        let d2 = vec![Joints::zeros(); g + 1];
        let x_max = vec![1.0; g + 1]; // speed 1 /s
        let mut accel = Joints::repeat(1e9);
        accel[0] = 4.0;
        let law = topp(&ToppInput {
            du: 1.0 / g as f64,
            d1: &d1,
            d2: &d2,
            x_max: &x_max,
            accel,
        });
        // Ramp 0.25 s (0.125 of the distance) each end, 0.75 of it at speed 1: 1.25 s.
        assert!((law.duration() - 1.25).abs() < 1e-9, "{}", law.duration());
        assert!((law.at(0.625)[1] - 1.0).abs() < 1e-12);
        assert!((law.at(0.1)[2] - 4.0).abs() < 1e-9);
        // The moving average: same distance, longer by the window, jerk within 2 a / T.
        let filter = 0.1;
        let end = law.duration() + filter;
        assert!((law.filtered(end, filter)[0] - 1.0).abs() < 1e-12);
        let mut last_u = 0.0;
        for k in 0..=1000 {
            let [u, v, a, j] = law.filtered(end * k as f64 / 1000.0, filter);
            assert!(u >= last_u - 1e-15 && (-1e-12..=1.0 + 1e-12).contains(&v));
            assert!(a.abs() <= 4.0 + 1e-9 && j.abs() <= 4.0 / filter + 1e-9);
            last_u = u;
        }
        assert_eq!(law.filtered(0.0, filter), [0.0; 4]);
    }

    /// A path whose second derivative is large in the middle: the centripetal term
    /// `Q'' u'^2` must stay within the bound there, so the profile slows there and only there.
    #[test]
    fn curvature_slows_the_profile_where_it_is() {
        let g = 100;
        let mut d1 = vec![Joints::zeros(); g + 1];
        let mut d2 = vec![Joints::zeros(); g + 1];
        for i in 0..=g {
            d1[i][0] = 1.0;
            if (45..=55).contains(&i) {
                d2[i][1] = 16.0;
            }
        }
        let law = topp(&ToppInput {
            du: 1.0 / g as f64,
            d1: &d1,
            d2: &d2,
            x_max: &vec![1.0; g + 1],
            accel: Joints::repeat(4.0),
        });
        // At the curved stretch: 16 x <= 4, x <= 0.25, speed 0.5.
        assert!((law.v[50] - 0.5).abs() < 1e-9, "{}", law.v[50]);
        assert!((law.v[25] - 1.0).abs() < 1e-9 && (law.v[75] - 1.0).abs() < 1e-9);
        for i in 0..=g {
            let x = law.v[i] * law.v[i];
            assert!(16.0 * x * (45..=55).contains(&i) as u8 as f64 <= 4.0 + 1e-9);
        }
    }
}
