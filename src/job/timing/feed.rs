//! The feed-timed law: the tool point moves along each edge at the commanded feed (arc length
//! per second), at rest at each corner, slowed only where a joint's speed, acceleration or jerk
//! bound (where the path is) needs it; each edge gets as many rows at dt as its time needs.
//!
//! Per edge: the joint path is solved precisely at [`FEED_GRID`] + 1 points (as the smooth
//! law's ramp choice does: full task, reach to 1e-10) and differentiated; the speed cap at each
//! point is the feed, each joint's speed bound `V / |Q'|` and its jerk bound at constant speed
//! `(J / |Q'''|)^(1/3)`; [`topp`](super::topp) gives the time-optimal profile under the caps
//! and a share of the acceleration bounds, and its moving average over a window limits the
//! jerk. The bounds are the smooth law's targets (`TARGET_SPEED_RATIO` of the speed limits,
//! `TARGET_RATIO` of the acceleration and jerk limits: the other half is the controller's, for
//! its stops and feed override). For each share of the acceleration bounds in
//! [`ACCEL_SHARES`], the shortest window whose predicted ratios (the chain rule, continuous,
//! and the rows at dt with their C2 interpolant's peaks, as `ramp` predicts them) meet the
//! targets is found; the quickest pair is kept. Where no pair meets them (the moving average
//! can carry a speed past a narrow dip of the cap), the caps are lowered where the prediction
//! is over, by the ratio's root (speed 1, acceleration 2, jerk 3), and the search runs again.
//!
//! The result depends only on the model and the job; it is remembered per process.

use super::joint_grid::{edge_grids, JointGrid};
use super::ramp::{TARGET_RATIO, TARGET_SPEED_RATIO};
use super::topp::{topp, ToppInput, ToppLaw};
use crate::job::path::{BlockPath, Spacing};
use crate::job::planner::JobSpec;
use crate::kinematics::{Joints, RobotModel, JOINTS};
use crate::motion::{interpolant_peaks, limit_ratios, JointLimits};
use std::sync::Mutex;

/// The seed program's mean feed (SPEC section 11), mm/s: the default where a feed is asked for
/// without a value.
pub const DEFAULT_FEED_MM_S: f64 = 66.6;
/// Grid stages per edge of the joint path and the profile.
pub const FEED_GRID: usize = 160;
/// The shares of the acceleration bounds the profile is tried with (a ramp to a low feed is
/// quickest with less than the whole bound and a shorter jerk window).
pub const ACCEL_SHARES: [f64; 7] = [0.97, 0.7, 0.5, 0.35, 0.25, 0.17, 0.11];
/// The share of the speed target the caps ask (the moving average may add a little).
const SPEED_CAP_SHARE: f64 = 0.98;
/// Shortest and longest jerk window, s.
const FILTER_RANGE_S: (f64, f64) = (0.004, 4.0);
/// Times the caps are lowered before the quickest law that asks least is taken as it is.
const CAP_ROUNDS: usize = 8;
/// Samples per edge of the continuous prediction.
const CONTINUOUS_SAMPLES: usize = 1600;

/// One edge's time law.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeLaw {
    /// Rows of the edge at dt: `ceil(duration / dt)` (the rest of the last dt is rest at the
    /// corner).
    pub rows: u32,
    /// The edge's arc length, m.
    pub length_m: f64,
    /// The time-optimal profile under the caps.
    pub profile: ToppLaw,
    /// The jerk window, s.
    pub filter_s: f64,
    /// The share of the acceleration bounds the profile took.
    pub accel_share: f64,
    /// The predicted largest speed, acceleration and jerk ratio (to the limits).
    pub predicted: [f64; 3],
}

impl EdgeLaw {
    /// The edge's duration, s (profile plus window).
    pub fn duration_s(&self) -> f64 {
        self.profile.duration() + self.filter_s
    }

    /// `[u, u', u'', u''']` at time t from the edge's first corner.
    pub fn at(&self, t: f64) -> [f64; 4] {
        self.profile.filtered(t, self.filter_s)
    }
}

/// The feed-timed law of a job's four edges.
#[derive(Clone, Debug, PartialEq)]
pub struct FeedLaw {
    /// The commanded feed, m/s.
    pub feed_m_s: f64,
    /// The rows' time step, s.
    pub dt: f64,
    /// The four edges' laws.
    pub edges: Vec<EdgeLaw>,
    /// Whether the joint path was solved everywhere (false: a law from the feed alone).
    pub analysed: bool,
}

impl FeedLaw {
    /// Rows in one turn.
    pub fn rows_per_turn(&self) -> u64 {
        self.edges.iter().map(|e| e.rows as u64).sum()
    }

    /// Rows of edge `e` (0..4).
    pub fn edge_rows(&self, e: u32) -> u32 {
        self.edges[(e % 4) as usize].rows
    }

    /// The edge and the index in it of row `in_turn` of a turn.
    pub fn place_in_turn(&self, in_turn: u64) -> (u32, u32) {
        let mut left = in_turn;
        for (e, edge) in self.edges.iter().enumerate() {
            if left < edge.rows as u64 {
                return (e as u32, left as u32);
            }
            left -= edge.rows as u64;
        }
        (3, self.edges[3].rows.saturating_sub(1))
    }

    /// The arc fraction of row `k` of edge `e` (at time k dt from its corner).
    pub fn arc_fraction(&self, e: u32, k: u32) -> f64 {
        self.edges[(e % 4) as usize].at(k as f64 * self.dt)[0]
    }

    /// The largest predicted ratio of each kind over the edges.
    pub fn predicted(&self) -> [f64; 3] {
        let mut worst = [0.0f64; 3];
        for e in &self.edges {
            for (w, p) in worst.iter_mut().zip(e.predicted) {
                *w = w.max(p);
            }
        }
        worst
    }
}

/// The targets: speed, acceleration and jerk ratios the law may ask.
const TARGETS: [f64; 3] = [TARGET_SPEED_RATIO, TARGET_RATIO, TARGET_RATIO];

/// What the prediction of one candidate found: the largest ratio of each kind and, per grid
/// point, the factor its speed would have to come down by to meet the targets there.
struct Prediction {
    worst: [f64; 3],
    over: Vec<f64>,
}

impl Prediction {
    fn meets(&self) -> bool {
        self.worst.iter().zip(TARGETS).all(|(w, t)| *w <= t)
    }

    fn excess(&self) -> f64 {
        self.worst
            .iter()
            .zip(TARGETS)
            .fold(0.0f64, |a, (w, t)| a.max(w / t))
    }
}

/// The ratios of `law` on `grid` (see the module doc), continuous and at the rows.
fn predict(grid: &JointGrid, limits: &JointLimits, law: &EdgeLaw, dt: f64) -> Prediction {
    let mut worst = [0.0f64; 3];
    let mut over = vec![1.0f64; FEED_GRID + 1];
    let mut note = |u: f64, kind: usize, ratio: f64, over: &mut Vec<f64>| {
        worst[kind] = worst[kind].max(ratio);
        let factor = (ratio / TARGETS[kind]).powf(1.0 / (kind + 1) as f64);
        let i = (u.clamp(0.0, 1.0) * FEED_GRID as f64).round() as usize;
        if factor > over[i] {
            over[i] = factor;
        }
    };
    let duration = law.duration_s();
    for s in 0..=CONTINUOUS_SAMPLES {
        let t = duration * s as f64 / CONTINUOUS_SAMPLES as f64;
        let [u, u1, u2, u3] = law.at(t);
        let (d1, d2, d3) = grid.derivatives_at(u);
        for j in 0..JOINTS {
            let v = d1[j] * u1;
            let a = d2[j] * u1 * u1 + d1[j] * u2;
            let k = d3[j] * u1 * u1 * u1 + 3.0 * d2[j] * u1 * u2 + d1[j] * u3;
            note(u, 0, v.abs() / limits.speed[j], &mut over);
            note(u, 1, a.abs() / limits.accel[j], &mut over);
            note(u, 2, k.abs() / limits.jerk[j], &mut over);
        }
    }
    // The rows, three of rest at each corner around them.
    let mut us: Vec<f64> = vec![0.0; 3];
    us.extend((0..=law.rows).map(|k| law.at(k as f64 * dt)[0]));
    us.extend([1.0; 3]);
    let rows: Vec<Joints> = us.iter().map(|&u| grid.position_at(u)).collect();
    let r = limit_ratios(&rows, dt, limits);
    for (kind, peak) in [r.speed, r.accel, r.jerk].into_iter().enumerate() {
        note(us[peak.sample], kind, peak.ratio, &mut over);
    }
    let p = interpolant_peaks(&rows, dt, 0, rows.len());
    for j in 0..JOINTS {
        // Where: unknown per joint here; the grid point of the largest jerk of the rows.
        let at = us[r.jerk.sample];
        note(at, 0, p.velocity[j] / limits.speed[j], &mut over);
        note(at, 1, p.acceleration[j] / limits.accel[j], &mut over);
        note(at, 2, p.jerk[j] / limits.jerk[j], &mut over);
    }
    Prediction { worst, over }
}

/// One edge's law: the quickest (share, window) pair meeting the targets (module doc).
fn edge_law(grid: &JointGrid, limits: &JointLimits, length: f64, feed: f64, dt: f64) -> EdgeLaw {
    let g = FEED_GRID;
    let du = 1.0 / g as f64;
    let feed_u = feed / length;
    let base: Vec<f64> = (0..=g)
        .map(|i| {
            let mut cap = feed_u;
            for j in 0..JOINTS {
                let speed = SPEED_CAP_SHARE * TARGET_SPEED_RATIO * limits.speed[j];
                cap = cap.min(speed / grid.d1[i][j].abs().max(1e-12));
                let jerk = TARGET_RATIO * limits.jerk[j];
                cap = cap.min((jerk / grid.d3[i][j].abs().max(1e-12)).cbrt());
            }
            cap
        })
        .collect();
    let mut caps = vec![1.0f64; g + 1];
    let make = |profile: ToppLaw, filter_s: f64, accel_share: f64| {
        let rows = ((profile.duration() + filter_s) / dt).ceil().max(1.0) as u32;
        EdgeLaw {
            rows,
            length_m: length,
            profile,
            filter_s,
            accel_share,
            predicted: [0.0; 3],
        }
    };
    let mut least_bad: Option<(f64, EdgeLaw, Vec<f64>)> = None;
    for _ in 0..CAP_ROUNDS {
        let x_max: Vec<f64> = base
            .iter()
            .zip(&caps)
            .map(|(b, c)| (b * c) * (b * c))
            .collect();
        let mut best: Option<EdgeLaw> = None;
        for share in ACCEL_SHARES {
            let profile = topp(&ToppInput {
                du,
                d1: &grid.d1,
                d2: &grid.d2,
                x_max: &x_max,
                accel: limits.accel * (TARGET_RATIO * share),
            });
            if best
                .as_ref()
                .is_some_and(|b| profile.duration() + FILTER_RANGE_S.0 >= b.duration_s())
            {
                continue;
            }
            let try_filter = |f: f64| {
                let mut law = make(profile.clone(), f, share);
                let p = predict(grid, limits, &law, dt);
                law.predicted = p.worst;
                (law, p)
            };
            // Grow the window until the prediction meets the targets, then bisect.
            let mut f = FILTER_RANGE_S.0;
            let mut bad = 0.0;
            let found = loop {
                let (law, p) = try_filter(f);
                if p.meets() {
                    break Some(law);
                }
                let excess = p.excess();
                if least_bad.as_ref().is_none_or(|(e, _, _)| excess < *e) {
                    least_bad = Some((excess, law, p.over));
                }
                bad = f;
                f *= 1.3;
                if f > FILTER_RANGE_S.1 {
                    break None;
                }
            };
            let Some(mut good) = found else { continue };
            if bad > 0.0 {
                let (mut lo, mut hi) = (bad, good.filter_s);
                for _ in 0..6 {
                    let mid = 0.5 * (lo + hi);
                    let (law, p) = try_filter(mid);
                    if p.meets() {
                        (good, hi) = (law, mid);
                    } else {
                        lo = mid;
                    }
                }
            }
            if best
                .as_ref()
                .is_none_or(|b| good.duration_s() < b.duration_s())
            {
                best = Some(good);
            }
        }
        if let Some(best) = best {
            return best;
        }
        // Lower the caps where the least demanding candidate is over, and around.
        let Some((_, _, over)) = &least_bad else {
            break;
        };
        let mut lowered = false;
        for (i, &factor) in over.iter().enumerate() {
            if factor > 1.0 {
                for c in &mut caps[i.saturating_sub(3)..(i + 4).min(g + 1)] {
                    *c = c.min(1.0 / (factor * 1.02));
                }
                lowered = true;
            }
        }
        if !lowered {
            break;
        }
    }
    least_bad.map(|(_, law, _)| law).unwrap_or_else(|| {
        make(
            topp(&ToppInput {
                du,
                d1: &grid.d1,
                d2: &grid.d2,
                x_max: &base.iter().map(|b| b * b).collect::<Vec<_>>(),
                accel: limits.accel * TARGET_RATIO,
            }),
            FILTER_RANGE_S.1,
            1.0,
        )
    })
}

/// A law from the feed alone (the joint path could not be solved: the plan will stop at the
/// failing row with its own error): a straight 1-D profile under 1 m/s^2 at the tool, a
/// 0.25 s jerk window.
fn unanalysed_edge(length: f64, feed: f64, dt: f64) -> EdgeLaw {
    let g = FEED_GRID;
    let mut one = Joints::zeros();
    one[0] = length;
    let profile = topp(&ToppInput {
        du: 1.0 / g as f64,
        d1: &vec![one; g + 1],
        d2: &vec![Joints::zeros(); g + 1],
        x_max: &vec![(feed / length).powi(2); g + 1],
        accel: Joints::repeat(1.0),
    });
    let filter_s = 0.25;
    EdgeLaw {
        rows: ((profile.duration() + filter_s) / dt).ceil().max(1.0) as u32,
        length_m: length,
        profile,
        filter_s,
        accel_share: 1.0,
        predicted: [f64::NAN; 3],
    }
}

/// The feed-timed law of `job` on `model` at `feed_mm_s` (see the module doc).
pub fn feed_law(model: &RobotModel, job: &JobSpec, feed_mm_s: f64) -> FeedLaw {
    let feed = feed_mm_s / 1000.0;
    let limits = JointLimits::of(model);
    let lengths: Vec<f64> = (0..4).map(|e| job.path.edge_arc(e).length()).collect();
    match edge_grids(model, job, FEED_GRID) {
        Some(grids) => FeedLaw {
            feed_m_s: feed,
            dt: job.dt,
            edges: grids
                .iter()
                .zip(&lengths)
                .map(|(g, &l)| edge_law(g, &limits, l, feed, job.dt))
                .collect(),
            analysed: true,
        },
        None => FeedLaw {
            feed_m_s: feed,
            dt: job.dt,
            edges: lengths
                .iter()
                .map(|&l| unanalysed_edge(l, feed, job.dt))
                .collect(),
            analysed: false,
        },
    }
}

/// Laws already made in this process (leaked: a process plans a handful of jobs, and the
/// path's spacing refers to its law for as long as the process runs).
static LAWS: Mutex<Vec<(RobotModel, JobSpec, &'static FeedLaw)>> = Mutex::new(Vec::new());

/// [`feed_law`], remembered: the same model and job (whatever their path's spacing) give the
/// same law, made once.
pub fn feed_law_cached(model: &RobotModel, job: &JobSpec, feed_mm_s: f64) -> &'static FeedLaw {
    let key = JobSpec {
        path: BlockPath {
            spacing: Spacing::Uniform,
            feed_mm_s: Some(feed_mm_s),
            ..job.path
        },
        ..*job
    };
    let find = |laws: &Vec<(RobotModel, JobSpec, &'static FeedLaw)>| {
        laws.iter()
            .find(|(m, j, _)| m == model && *j == key)
            .map(|(_, _, l)| *l)
    };
    if let Some(l) = find(&LAWS.lock().unwrap_or_else(|e| e.into_inner())) {
        return l;
    }
    let law: &'static FeedLaw = Box::leak(Box::new(feed_law(model, &key, feed_mm_s)));
    let mut laws = LAWS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(l) = find(&laws) {
        return l;
    }
    laws.push((model.clone(), key, law));
    law
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::planner::JobSpec;

    #[test]
    fn each_edge_gets_the_rows_its_time_needs_at_rest_at_the_corners() {
        let model = RobotModel::m16ib();
        let job = JobSpec::default();
        let law = feed_law(&model, &job, DEFAULT_FEED_MM_S);
        assert!(law.analysed);
        let edges = law.edges.len() as u32;
        assert_eq!(edges, 4);
        for (e, edge) in law.edges.iter().enumerate() {
            let e = e as u32;
            // Its rows cover its time, and no more than one dt beyond.
            let rows_time = edge.rows as f64 * job.dt;
            assert!(rows_time >= edge.duration_s() && rows_time < edge.duration_s() + job.dt);
            // The edge at 66.6 mm/s (0.2665 m: 4.0 s) and ramps: under 4.5 s.
            assert!(
                edge.duration_s() > 4.0 && edge.duration_s() < 4.5,
                "{}",
                edge.duration_s()
            );
            // From rest at the corner to the next corner, forward only, at the feed between.
            assert_eq!(law.arc_fraction(e, 0), 0.0);
            assert_eq!(edge.at(edge.duration_s() + 1e-9)[..3], [1.0, 0.0, 0.0]);
            let mut last = 0.0;
            for k in 0..edge.rows {
                let u = law.arc_fraction(e, k);
                assert!(u >= last);
                last = u;
            }
            let cruise = edge.at(edge.duration_s() / 2.0)[1] * edge.length_m;
            assert!((cruise - 0.0666).abs() < 1e-6, "{cruise}");
            assert!(edge.predicted[0] <= TARGETS[0] && edge.predicted[1] <= TARGETS[1]);
            assert!(edge.predicted[2] <= TARGETS[2], "{:?}", edge.predicted);
        }
        // A row's place in the turn and back.
        let mut row = 0u64;
        for e in 0..4u32 {
            for k in 0..law.edge_rows(e) {
                assert_eq!(law.place_in_turn(row), (e, k));
                row += 1;
            }
        }
        assert_eq!(row, law.rows_per_turn());
        // A faster feed: fewer rows, still within the targets.
        let fast = feed_law(&model, &job, 150.0);
        assert!(fast.rows_per_turn() < law.rows_per_turn());
        assert!(fast.predicted().iter().zip(TARGETS).all(|(p, t)| *p <= t));
    }
}
