//! The smallest clearance of every checked pair over a motion, and the first state where a
//! pair comes closer than the margin: a pair's exact distance is computed only when its bounding
//! boxes' gap (a lower bound) is below the margin or below that pair's smallest so far, so a
//! state costs the broad phase plus the few pairs that matter. Allocation-free per state.

use super::scene::{Poses, Scene};
use serde::Serialize;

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
    /// States observed.
    pub states: u64,
    /// Exact distances computed (the rest were settled by their bounding boxes).
    pub exact: u64,
}

impl ClearanceTracker {
    /// A tracker for `scene`'s pairs; a distance below `margin` metres is a collision.
    pub fn new(scene: &Scene, margin: f64) -> ClearanceTracker {
        let start = Place { row: 0, time_s: 0.0 };
        ClearanceTracker {
            margin,
            min: vec![(f64::INFINITY, start); scene.pairs.len()],
            first: vec![None; scene.pairs.len()],
            states: 0,
            exact: 0,
        }
    }

    /// Takes one state (`poses` set by [`Scene::pose`]). Allocation-free.
    pub fn observe(&mut self, scene: &Scene, poses: &Poses, at: Place) {
        self.states += 1;
        for (k, &pair) in scene.pairs.iter().enumerate() {
            let bound = scene.lower_bound(pair, poses);
            if bound >= self.min[k].0 && bound >= self.margin {
                continue;
            }
            self.exact += 1;
            let d = scene.distance(pair, poses);
            if d < self.min[k].0 {
                self.min[k] = (d, at);
            }
            if d < self.margin && self.first[k].is_none() {
                self.first[k] = Some((d, at));
            }
        }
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
