//! The smooth law's ramps, chosen from the robot's joint limits.
//!
//! The joints follow the tool through the inverse kinematics: on edge e, `q(t) = Q_e(u(t))`,
//! with u the fraction of the edge's arc and `Q_e` the joint path. So
//!
//! ```text
//!   q'   = Q' u'
//!   q''  = Q'' u'^2 + Q' u''
//!   q''' = Q''' u'^3 + 3 Q'' u' u'' + Q' u'''
//! ```
//!
//! [`smooth_ramp`] solves `Q_e` precisely (reach to 1e-10, in the full task whatever the job's:
//! see `joint_grid`) at [`GRID`] + 1 points of each edge of the first turn and takes Q', Q'',
//! Q''' by central differences. For a candidate ramp it then predicts what the checks will
//! measure: those sums, continuous, in and between the ramps of every edge; and the rows of the
//! first turn (Taylor-expanded from the grid) with their finite differences at dt and their C2
//! interpolant's own peaks (which bound the differences at every servo cycle). It keeps the
//! shortest ramp, from [`MIN_RAMP_ROWS`] rows up, whose predicted ratios are within
//! [`TARGET_SPEED_RATIO`] of the speed and [`TARGET_RATIO`] of the acceleration and jerk limits
//! (the other half is for the controller's stops and feed override); failing that, the shortest
//! within [`WITHIN_LIMITS_RATIO`] of the limits; failing that, the one that asks least (the plan
//! and the checks then say by how much it is over).
//!
//! The result depends only on the model and the job: the same on every run and every resume
//! (a few hundred reach calls and a dozen candidate ramps: about 2 ms in a release build), and
//! it is remembered per process ([`smooth_ramp_cached`]).

use super::joint_grid::{edge_grids, JointGrid};
use super::Timing;
use crate::job::path::{smooth_arc_law, BlockPath, Spacing};
use crate::job::planner::JobSpec;
use crate::kinematics::{Joints, RobotModel, JOINTS};
use crate::motion::{interpolant_peaks, limit_ratios, JointLimits};
use std::sync::Mutex;

/// Points per edge at which the joint path is solved for the ramp choice.
pub const GRID: usize = 64;
/// The largest acceleration and jerk ratio (measured / limit) the chosen ramps may ask of any
/// joint: half, so that the controller's stops and feed override (a time scale whose changes add
/// `q' s'` to the acceleration and `3 q'' s s' + q' s''` to the jerk) have the other half.
pub const TARGET_RATIO: f64 = 0.5;
/// The largest speed ratio the chosen ramps may ask (a time scale never adds speed).
pub const TARGET_SPEED_RATIO: f64 = 0.95;
/// The largest ratio the fallback choice (when no ramp meets [`TARGET_RATIO`]) may ask: the
/// limits, less 2 % for what the prediction leaves out (the joint path between grid points).
pub const WITHIN_LIMITS_RATIO: f64 = 0.98;
/// Rows per edge up to which the prediction samples the whole first turn.
const WHOLE_TURN_ROWS: usize = 2000;
/// Rows on each side of a corner the prediction samples beyond [`WHOLE_TURN_ROWS`].
const CORNER_WINDOW_ROWS: usize = 2000;
/// The shortest ramp, in rows of the plan.
pub const MIN_RAMP_ROWS: f64 = 4.0;
/// The ramp taken when the joint path cannot be solved at the grid points (the plan itself will
/// then stop at a failing row, with its own error).
pub const FALLBACK_RAMP: f64 = 0.15;

/// The ramps of the smooth law and what they are expected to ask of the joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RampChoice {
    /// Share of each edge's time each ramp takes, in (0, 0.5].
    pub ramp_fraction: f64,
    /// Largest predicted speed, acceleration and jerk ratio over all joints and edges, at the
    /// plan's dt and after interpolation at the servo cycles.
    pub predicted: [f64; 3],
    /// Whether the joint path was solved at every grid point (false: `FALLBACK_RAMP`).
    pub analysed: bool,
}

/// The largest speed, acceleration and jerk ratio of the smooth law with `ramp`, continuous:
/// the chain rule of the module doc, in and between the ramps of every edge.
fn continuous_ratios(
    edges: &[JointGrid],
    limits: &JointLimits,
    ramp: f64,
    duration: f64,
) -> [f64; 3] {
    let (t1, t2) = (1.0 / duration, 1.0 / (duration * duration));
    let t3 = t1 * t2;
    let mut worst = [0.0f64; 3];
    // Dense in the ramps, where everything happens; the cruise only needs its geometry.
    let xs = (0..=48)
        .map(|i| ramp * i as f64 / 48.0)
        .chain((1..32).map(|i| ramp + (1.0 - 2.0 * ramp) * i as f64 / 32.0))
        .chain((0..=48).map(|i| 1.0 - ramp + ramp * i as f64 / 48.0));
    for x in xs {
        let [u, u1, u2, u3] = smooth_arc_law(x, ramp);
        for edge in edges {
            let (d1, d2, d3) = edge.derivatives_at(u);
            for j in 0..JOINTS {
                let v = d1[j] * u1 * t1;
                let a = (d2[j] * u1 * u1 + d1[j] * u2) * t2;
                let k = (d3[j] * u1 * u1 * u1 + 3.0 * d2[j] * u1 * u2 + d1[j] * u3) * t3;
                worst[0] = worst[0].max(v.abs() / limits.speed[j]);
                worst[1] = worst[1].max(a.abs() / limits.accel[j]);
                worst[2] = worst[2].max(k.abs() / limits.jerk[j]);
            }
        }
    }
    worst
}

/// The largest speed, acceleration and jerk ratio of the rows of the first turn (and the start
/// of the next, so that every corner is inside), as the checks measure them: by finite
/// differences at dt, and after interpolation at any servo cycle (by the interpolant's own
/// peaks, which bound its finite differences at every cycle).
fn sampled_ratios(
    edges: &[JointGrid],
    limits: &JointLimits,
    ramp: f64,
    n: usize,
    dt: f64,
) -> [f64; 3] {
    let m = ((ramp * n as f64).ceil() as usize + 8).min(n);
    let row = |e: usize, k: usize| {
        let u = smooth_arc_law(k as f64 / n as f64, ramp)[0];
        edges[e % 4].position_at(u)
    };
    // The whole first turn while it is short; beyond that, the stretches around each corner
    // (where the ramps are), each measured apart, the cruise between them being slow enough for
    // the continuous prediction alone.
    let windows: Vec<Vec<(usize, usize)>> = if n <= WHOLE_TURN_ROWS {
        vec![(0..4)
            .flat_map(|e| (0..n).map(move |k| (e, k)))
            .chain((0..=m).map(|k| (4, k)))
            .collect()]
    } else {
        let m = m.min(CORNER_WINDOW_ROWS);
        std::iter::once((0..m).map(|k| (0, k)).collect())
            .chain((1..5).map(|c| {
                (n - m..n)
                    .map(|k| (c - 1, k))
                    .chain((0..m).map(|k| (c, k)))
                    .collect()
            }))
            .collect()
    };
    let mut worst = [0.0f64; 3];
    for (i, cells) in windows.iter().enumerate() {
        let rows: Vec<Joints> = cells.iter().map(|&(e, k)| row(e, k)).collect();
        let r = limit_ratios(&rows, dt, limits);
        worst[0] = worst[0].max(r.speed.ratio);
        worst[1] = worst[1].max(r.accel.ratio);
        worst[2] = worst[2].max(r.jerk.ratio);
        // The segments the window's own rows determine: all but the last three (and the first
        // three, unless the window starts the job at rest).
        let from = if i == 0 { 0 } else { 3 };
        let p = interpolant_peaks(&rows, dt, from, rows.len().saturating_sub(3));
        for j in 0..JOINTS {
            worst[0] = worst[0].max(p.velocity[j] / limits.speed[j]);
            worst[1] = worst[1].max(p.acceleration[j] / limits.accel[j]);
            worst[2] = worst[2].max(p.jerk[j] / limits.jerk[j]);
        }
    }
    worst
}

/// The smooth law's ramp for this robot and job (see the module doc): the shortest ramp, from
/// [`MIN_RAMP_ROWS`] rows to half the edge, whose predicted ratios are within
/// [`TARGET_SPEED_RATIO`] and [`TARGET_RATIO`]; failing that, the shortest within
/// [`WITHIN_LIMITS_RATIO`] of the limits; failing that, the one that asks least.
pub fn smooth_ramp(model: &RobotModel, job: &JobSpec) -> RampChoice {
    let n = job.path.points_per_edge as usize;
    let duration = n as f64 * job.dt;
    let limits = JointLimits::of(model);
    let Some(edges) = edge_grids(model, job, GRID) else {
        return RampChoice {
            ramp_fraction: FALLBACK_RAMP,
            predicted: [f64::NAN; 3],
            analysed: false,
        };
    };
    let predict = |ramp: f64| {
        let c = continuous_ratios(&edges, &limits, ramp, duration);
        let s = sampled_ratios(&edges, &limits, ramp, n, job.dt);
        [c[0].max(s[0]), c[1].max(s[1]), c[2].max(s[2])]
    };
    let meets_target =
        |p: &[f64; 3]| p[0] <= TARGET_SPEED_RATIO && p[1] <= TARGET_RATIO && p[2] <= TARGET_RATIO;
    let within_limits = |p: &[f64; 3]| p.iter().all(|&r| r <= WITHIN_LIMITS_RATIO);
    // Candidates: from the shortest ramp to half the edge in steps of 25 %, then bisection
    // between the last that fails and the first that meets the test.
    let shortest = (MIN_RAMP_ROWS / n as f64).min(0.5);
    let mut candidates = vec![shortest];
    while let Some(&last) = candidates.last() {
        if last >= 0.5 {
            break;
        }
        candidates.push((last * 1.25).min(0.5));
    }
    // The first candidate that passes `test`, refined by bisection toward the one before it.
    let refine = |test: &dyn Fn(&[f64; 3]) -> bool, good: (f64, [f64; 3]), mut bad: f64| {
        let (mut good, mut good_prediction) = good;
        for _ in 0..8 {
            let mid = 0.5 * (bad + good);
            let p = predict(mid);
            if test(&p) {
                (good, good_prediction) = (mid, p);
            } else {
                bad = mid;
            }
        }
        RampChoice {
            ramp_fraction: good,
            predicted: good_prediction,
            analysed: true,
        }
    };
    let mut predictions: Vec<(f64, [f64; 3])> = Vec::with_capacity(candidates.len());
    for &ramp in &candidates {
        let p = predict(ramp);
        if meets_target(&p) {
            return match predictions.last() {
                Some(&(bad, _)) => refine(&meets_target, (ramp, p), bad),
                None => RampChoice {
                    ramp_fraction: ramp,
                    predicted: p,
                    analysed: true,
                },
            };
        }
        predictions.push((ramp, p));
    }
    if let Some(first) = predictions.iter().position(|(_, p)| within_limits(p)) {
        return match first {
            0 => RampChoice {
                ramp_fraction: predictions[0].0,
                predicted: predictions[0].1,
                analysed: true,
            },
            _ => refine(&within_limits, predictions[first], predictions[first - 1].0),
        };
    }
    let worst = |p: &[f64; 3]| p.iter().fold(0.0f64, |a, &b| a.max(b));
    let &(ramp_fraction, predicted) = predictions
        .iter()
        .min_by(|a, b| worst(&a.1).total_cmp(&worst(&b.1)))
        .expect("at least one candidate");
    RampChoice {
        ramp_fraction,
        predicted,
        analysed: true,
    }
}

/// Ramp choices already made in this process, newest last: the planner is made again on every
/// resume, and reports ask too, so the analysis runs once per job and robot.
static CHOICES: Mutex<Vec<(RobotModel, JobSpec, RampChoice)>> = Mutex::new(Vec::new());
/// How many choices [`CHOICES`] keeps.
const CHOICES_KEPT: usize = 8;

/// [`smooth_ramp`], remembered: the same model and job (whatever their path's spacing and their
/// timing) give the same choice without a second analysis.
pub fn smooth_ramp_cached(model: &RobotModel, job: &JobSpec) -> RampChoice {
    let key = JobSpec {
        path: BlockPath {
            spacing: Spacing::Uniform,
            ..job.path
        },
        timing: Timing::Smooth,
        ..*job
    };
    let remembered = |choices: &Vec<(RobotModel, JobSpec, RampChoice)>| {
        choices
            .iter()
            .find(|(m, j, _)| m == model && *j == key)
            .map(|(_, _, c)| *c)
    };
    // A poisoned lock only means another thread panicked while holding it: the list is intact.
    if let Some(c) = remembered(&CHOICES.lock().unwrap_or_else(|e| e.into_inner())) {
        return c;
    }
    let choice = smooth_ramp(model, &key);
    let mut choices = CHOICES.lock().unwrap_or_else(|e| e.into_inner());
    if remembered(&choices).is_none() {
        if choices.len() == CHOICES_KEPT {
            choices.remove(0);
        }
        choices.push((model.clone(), key, choice));
    }
    choice
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::planner::Profile;

    #[test]
    fn the_default_job_gets_a_short_ramp_within_the_target() {
        let model = RobotModel::m16ib();
        let choice = smooth_ramp(&model, &JobSpec::default());
        assert!(choice.analysed);
        assert!(
            choice.predicted.iter().all(|&r| r <= TARGET_RATIO),
            "{choice:?}"
        );
        // At least six rows, and short enough to leave most of the edge at constant feed.
        assert!(
            choice.ramp_fraction >= 0.06 && choice.ramp_fraction <= 0.15,
            "{choice:?}"
        );
        // Deterministic.
        assert_eq!(smooth_ramp(&model, &JobSpec::default()), choice);
    }

    #[test]
    fn tighter_limits_get_longer_ramps_and_the_seed_and_uniform_keep_uniform_steps() {
        let model = RobotModel::m16ib();
        let mut tight = model.clone();
        for j in &mut tight.joints {
            j.max_jerk /= 4.0;
        }
        let job = JobSpec::default();
        let (a, b) = (smooth_ramp(&model, &job), smooth_ramp(&tight, &job));
        assert!(b.ramp_fraction > a.ramp_fraction, "{a:?} {b:?}");
        let uniform = JobSpec {
            timing: Timing::Uniform,
            ..job
        };
        assert_eq!(uniform.spacing_for(&model), Spacing::Uniform);
        let seed = JobSpec {
            profile: Profile::Seed,
            ..job
        };
        assert_eq!(seed.spacing_for(&model), Spacing::Uniform);
        // The fingerprint tells the timings apart, and the robots' limits behind the ramps.
        assert_ne!(job.fingerprint(&model), uniform.fingerprint(&model));
        assert_ne!(job.fingerprint(&model), job.fingerprint(&tight));
        assert_eq!(
            job.fingerprint(&model),
            JobSpec::default().fingerprint(&model)
        );
    }

    #[test]
    fn the_cache_gives_what_the_analysis_gives() {
        let model = RobotModel::m16ib();
        let job = JobSpec {
            path: BlockPath {
                points_per_edge: 50,
                spacing: Spacing::Smooth { ramp_fraction: 0.3 },
                ..BlockPath::default()
            },
            timing: Timing::Uniform,
            ..JobSpec::default()
        };
        // Whatever spacing and timing the job came with, the choice is the smooth law's.
        let fresh = smooth_ramp(
            &model,
            &JobSpec {
                path: BlockPath {
                    spacing: Spacing::Uniform,
                    ..job.path
                },
                timing: Timing::Smooth,
                ..job
            },
        );
        assert_eq!(smooth_ramp_cached(&model, &job), fresh);
        assert_eq!(smooth_ramp_cached(&model, &job), fresh);
    }
}
