//! The smallest clearance of every checked pair over a motion, and the first state where a
//! pair comes closer than the margin. A pair's exact distance is computed only when a lower
//! bound of it could be under the margin or under that pair's smallest so far: first the bound
//! of conservative advancement (its last exact distance less how far any point of either body
//! can have moved since: each body's mount displacement plus its turn times its reach), then its
//! bounding boxes' gap. No state that could collide is skipped, and none that could lower a
//! pair's smallest clearance by more than 0.1 mm + 2 % of it ([`MIN_TOLERANCE_M`],
//! [`MIN_TOLERANCE_FRACTION`]), at the cost of a few exact distances a state. Allocation-free per state.

use super::scene::{Poses, Scene};
use serde::Serialize;

/// How far a reported smallest clearance may lie above the true one: 0.1 mm plus this fraction
/// of it (2 %: 2 mm of a clearance of 100 mm). A state is skipped when it cannot lower a pair's
/// smallest clearance by more than that.
pub const MIN_TOLERANCE_M: f64 = 1e-4;
/// The part of the tolerance proportional to the clearance.
pub const MIN_TOLERANCE_FRACTION: f64 = 0.02;

/// Where in a motion a state lies: the row before it and the plan time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Place {
    /// The row at or before the state (0-based).
    pub row: usize,
    /// Plan time, seconds.
    pub time_s: f64,
}

/// A pair's smallest clearance over a motion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairClearance {
    /// One body.
    pub a: String,
    /// The other.
    pub b: String,
    /// The smallest distance, metres (negative: overlap depth).
    pub min_clearance_m: f64,
    /// Where it was smallest.
    pub at: Place,
}

/// A pair closer than the margin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Collision {
    /// One body.
    pub a: String,
    /// The other.
    pub b: String,
    /// Their distance, metres (negative: overlap depth).
    pub distance_m: f64,
    /// Where it first happened.
    pub at: Place,
}

impl std::fmt::Display for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = if self.distance_m < 0.0 {
            format!("overlap by {:.1} mm", -self.distance_m * 1e3)
        } else if self.distance_m == 0.0 {
            "touching".to_string()
        } else {
            format!("clearance {:.1} mm", self.distance_m * 1e3)
        };
        write!(
            f,
            "row {} (t = {:.3} s): {} and {}: {what}",
            self.at.row, self.at.time_s, self.a, self.b
        )
    }
}

/// Smallest distance per pair and the first state under the margin of each pair.
pub struct ClearanceTracker {
    margin: f64,
    min: Vec<(f64, Place)>,
    first: Vec<Option<(f64, Place)>>,
    /// Per pair: its last exact distance and how far its bodies can have closed in since.
    last: Vec<(f64, f64)>,
    /// The mounts' poses of the previous state (meaningless before the first).
    previous: Vec<parry3d_f64::math::Pose>,
    /// Per body: how far its points can have moved since the previous state.
    moved: Vec<f64>,
    /// Per pair: the last separation axis GJK found (its next start).
    axes: Vec<parry3d_f64::math::Vector>,
    simplex: parry3d_f64::query::gjk::VoronoiSimplex,
    /// States observed.
    pub states: u64,
    /// Exact distances computed (the rest were settled by their bounds).
    pub exact: u64,
    exact_pairs: Vec<u64>,
}

impl ClearanceTracker {
    /// A tracker for `scene`'s pairs; a distance below `margin` metres is a collision.
    pub fn new(scene: &Scene, margin: f64) -> ClearanceTracker {
        let start = Place {
            row: 0,
            time_s: 0.0,
        };
        ClearanceTracker {
            margin,
            min: vec![(f64::INFINITY, start); scene.pairs.len()],
            first: vec![None; scene.pairs.len()],
            last: vec![(f64::NEG_INFINITY, 0.0); scene.pairs.len()],
            previous: vec![parry3d_f64::math::Pose::identity(); scene.bodies.len()],
            moved: vec![f64::INFINITY; scene.bodies.len()],
            axes: vec![parry3d_f64::math::Vector::X; scene.pairs.len()],
            simplex: parry3d_f64::query::gjk::VoronoiSimplex::new(),
            states: 0,
            exact: 0,
            exact_pairs: vec![0; scene.pairs.len()],
        }
    }

    /// Takes one state (`poses` set by [`Scene::pose`]). Allocation-free.
    pub fn observe(&mut self, scene: &Scene, poses: &Poses, at: Place) {
        self.states += 1;
        let first = self.states == 1;
        for ((moved, (now, before)), body) in self
            .moved
            .iter_mut()
            .zip(poses.mounts.iter().zip(self.previous.iter_mut()))
            .zip(&scene.bodies)
        {
            if !first {
                let dot = now.rotation.dot(before.rotation).abs().min(1.0);
                let turn = 2.0 * dot.acos();
                *moved = (now.translation - before.translation).length() + turn * body.reach;
            }
            *before = *now;
        }
        for (k, &pair) in scene.pairs.iter().enumerate() {
            let (last, closed) = &mut self.last[k];
            *closed += self.moved[pair.0] + self.moved[pair.1];
            // Skipped only if the bound shows the state can neither collide nor lower the pair's
            // smallest clearance by more than the reporting tolerance.
            let min = self.min[k].0;
            let floor = if min.is_finite() {
                (min - MIN_TOLERANCE_M - MIN_TOLERANCE_FRACTION * min.abs()).max(self.margin)
            } else {
                f64::INFINITY
            };
            if *last - *closed >= floor {
                continue;
            }
            if scene.lower_bound(pair, poses) >= floor {
                continue;
            }
            self.exact += 1;
            self.exact_pairs[k] += 1;
            let d = scene.distance_from(pair, poses, &mut self.axes[k], &mut self.simplex);
            self.last[k] = (d, 0.0);
            if d < self.min[k].0 {
                self.min[k] = (d, at);
            }
            if d < self.margin && self.first[k].is_none() {
                self.first[k] = Some((d, at));
            }
        }
    }

    /// The exact distances computed per pair, with the pair's names (the pairs that cost).
    pub fn exact_per_pair<'s>(&self, scene: &'s Scene) -> Vec<(&'s str, &'s str, u64)> {
        scene
            .pairs
            .iter()
            .zip(&self.exact_pairs)
            .filter(|(_, n)| **n > 0)
            .map(|(&p, &n)| {
                let (a, b) = scene.pair_names(p);
                (a, b, n)
            })
            .collect()
    }

    /// Every pair's smallest clearance, in the scene's pair order.
    pub fn pairs(&self, scene: &Scene) -> Vec<PairClearance> {
        scene
            .pairs
            .iter()
            .zip(&self.min)
            .map(|(&pair, &(d, at))| {
                let (a, b) = scene.pair_names(pair);
                PairClearance {
                    a: a.to_string(),
                    b: b.to_string(),
                    min_clearance_m: d,
                    at,
                }
            })
            .collect()
    }

    /// Each pair that came under the margin, at its first such state, earliest first.
    pub fn collisions(&self, scene: &Scene) -> Vec<Collision> {
        let mut out: Vec<Collision> = scene
            .pairs
            .iter()
            .zip(&self.first)
            .filter_map(|(&pair, first)| {
                let (d, at) = (*first)?;
                let (a, b) = scene.pair_names(pair);
                Some(Collision {
                    a: a.to_string(),
                    b: b.to_string(),
                    distance_m: d,
                    at,
                })
            })
            .collect();
        out.sort_by(|x, y| x.at.time_s.total_cmp(&y.at.time_s));
        out
    }
}
