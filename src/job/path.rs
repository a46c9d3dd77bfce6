//! The deburring path of SPEC section 5 as data: the four edges of a square projected onto a
//! sphere, the tool normal to the sphere, the row layout every other tool relies on, and where
//! along its edge each row lies (the spacing: uniform steps, or the smooth timing law).
//!
//! Each edge keeps one x or y coordinate fixed, so it is an arc of the circle where that plane
//! cuts the sphere: its arc length is `rho * |phi_b - phi_a|` with `rho = sqrt(r^2 - h^2)` and
//! `phi = asin(w / rho)`, w the moving coordinate from the centre. Constant feed (arc length per
//! second) is constant speed in `phi`, so the smooth law needs no numerical arc-length inverse.

use super::setting::InvalidValue;
pub use super::spin::{spun, SpinProfile, SPIN_KNOTS_PER_EDGE};
use super::timing::FeedLaw;
use crate::kinematics::Target;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Geometry and sampling of the spherical-block job.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockPath {
    /// Sphere centre in the robot base frame, metres.
    pub centre: [f64; 3],
    /// Sphere radius, metres.
    pub radius: f64,
    /// Half the side of the square whose projection onto the sphere is the edge, metres.
    pub half_width: f64,
    /// The direction x0 that fixes the tool's spin about its axis.
    pub spin_reference: [f64; 3],
    /// Rows per edge N; a turn has 4 N rows.
    pub points_per_edge: u32,
    /// Continuous turns around the block.
    pub turns: u32,
    /// The tool point's speed along the edge, mm/s: with it (and the exact profile's smooth
    /// timing) each edge gets as many rows as its feed-timed law needs (`Spacing::Feed`), and
    /// `points_per_edge` is not used; `None`: `points_per_edge` rows per edge.
    #[serde(default)]
    pub feed_mm_s: Option<f64>,
    /// Where along its edge row `e*N + k` lies. Derived from the job's timing and the robot
    /// (see `JobSpec::path_for`); the default is the uniform steps of the first version.
    #[serde(default)]
    pub spacing: Spacing,
    /// The tool's spin about its axis along the turn, on top of the spin the reference fixes:
    /// none unless the job's search chose one for a free-spin task (see `JobSpec::configured`).
    #[serde(skip)]
    pub spin: SpinProfile,
}

/// Where row `e*N + k` lies along edge e, given x = k / N, the fraction of the edge's time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Spacing {
    /// At x of the straight x-y line between the corners, lifted onto the sphere: equal x-y
    /// steps, a 3-D speed that varies along the edge and is at full feed at the corners (the
    /// first version's rows, and the seed's targets).
    #[default]
    Uniform,
    /// The smooth rest-to-rest law [`smooth_arc_fraction`]: at rest at each corner, a ramp of
    /// `ramp_fraction` of the edge's time at each end (quintic-smoothstep speed: jerk
    /// continuous), constant feed along the arc in between.
    Smooth {
        /// The share of the edge's time each ramp takes, in (0, 0.5].
        ramp_fraction: f64,
    },
    /// The feed-timed law (`timing::feed`): row k of edge e at time k dt of that edge's law,
    /// each edge with its own row count. Derived for a job with a feed; never written.
    #[serde(skip)]
    Feed(&'static FeedLaw),
}

/// The fraction of the edge's arc covered at fraction `x` of its time under the smooth law with
/// ramps of `ramp` (in (0, 0.5]; taken into that range) at both ends: `[u, du/dx, d2u/dx2,
/// d3u/dx3]`. The speed ramps as `g(y) = 10 y^3 - 15 y^4 + 6 y^5` (y = x / ramp), so speed,
/// acceleration and jerk are continuous and zero at the corners; the cruise speed is
/// `1 / (1 - ramp)`.
pub fn smooth_arc_law(x: f64, ramp: f64) -> [f64; 4] {
    let x = x.clamp(0.0, 1.0);
    // The spacing is derived, never typed in; a ramp outside the law's range is taken into it.
    let ramp = if ramp.is_nan() {
        0.5
    } else {
        ramp.clamp(1e-15, 0.5)
    };
    let vc = 1.0 / (1.0 - ramp);
    let ramp_at = |y: f64| {
        let (y2, y3) = (y * y, y * y * y);
        let u = vc * ramp * y2 * y2 * (y2 - 3.0 * y + 2.5);
        let g = y3 * (10.0 - 15.0 * y + 6.0 * y2);
        let g1 = 30.0 * y2 * (1.0 - y) * (1.0 - y);
        let g2 = 60.0 * y * (1.0 - y) * (1.0 - 2.0 * y);
        (u, vc * g, vc * g1 / ramp, vc * g2 / (ramp * ramp))
    };
    if x < ramp {
        let (u, u1, u2, u3) = ramp_at(x / ramp);
        [u, u1, u2, u3]
    } else if x > 1.0 - ramp {
        let (u, u1, u2, u3) = ramp_at((1.0 - x) / ramp);
        [1.0 - u, u1, -u2, u3]
    } else {
        [vc * (x - 0.5 * ramp), vc, 0.0, 0.0]
    }
}

/// The fraction of the edge's arc covered at fraction `x` of its time (see `smooth_arc_law`).
pub fn smooth_arc_fraction(x: f64, ramp: f64) -> f64 {
    smooth_arc_law(x, ramp)[0]
}

/// One edge as an arc of a circle on the sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeArc {
    /// The coordinate (0 = x, 1 = y) that moves along the edge; the other stays at the corner's.
    pub moving: usize,
    /// Radius of the circle the edge lies on, metres.
    pub rho: f64,
    /// Angle of the first corner on that circle, from the top, radians.
    pub phi_start: f64,
    /// Angle of the second corner, radians.
    pub phi_end: f64,
}

impl EdgeArc {
    /// The edge's arc length, metres.
    pub fn length(&self) -> f64 {
        self.rho * (self.phi_end - self.phi_start).abs()
    }
}

impl Default for BlockPath {
    fn default() -> Self {
        BlockPath {
            centre: [0.0, 1.0, 0.3],
            radius: 0.25,
            half_width: 0.125,
            spin_reference: [0.0, -1.0, 0.0],
            points_per_edge: 100,
            turns: 4,
            feed_mm_s: None,
            spacing: Spacing::Uniform,
            spin: SpinProfile::NONE,
        }
    }
}

/// Where a row sits on the path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowPlace {
    /// Turn, from 0.
    pub turn: u32,
    /// Edge within the turn, 0..4: edge e runs from corner e to corner e+1.
    pub edge: u32,
    /// Steps of 1/N from the edge's first corner, 0..N.
    pub index_in_edge: u32,
}

/// A setting of the path (a key of the job config's `[path]` table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathKey {
    /// `centre`.
    Centre,
    /// `radius`.
    Radius,
    /// `half_width`.
    HalfWidth,
    /// `spin_reference`.
    SpinReference,
    /// `points_per_edge`.
    PointsPerEdge,
    /// `turns`.
    Turns,
    /// `feed_mm_s`.
    FeedMmS,
}

impl PathKey {
    /// The key in the `[path]` table.
    pub const fn name(self) -> &'static str {
        match self {
            PathKey::Centre => "centre",
            PathKey::Radius => "radius",
            PathKey::HalfWidth => "half_width",
            PathKey::SpinReference => "spin_reference",
            PathKey::PointsPerEdge => "points_per_edge",
            PathKey::Turns => "turns",
            PathKey::FeedMmS => "feed_mm_s",
        }
    }

    /// The job config's dotted key (`path.radius`).
    pub const fn dotted(self) -> &'static str {
        match self {
            PathKey::Centre => "path.centre",
            PathKey::Radius => "path.radius",
            PathKey::HalfWidth => "path.half_width",
            PathKey::SpinReference => "path.spin_reference",
            PathKey::PointsPerEdge => "path.points_per_edge",
            PathKey::Turns => "path.turns",
            PathKey::FeedMmS => "path.feed_mm_s",
        }
    }
}

/// Why a path is impossible: which of its settings, the value, and what would be accepted.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}", InvalidValue::from(self.clone()))]
pub struct PathError {
    /// The offending setting.
    pub key: PathKey,
    /// Its value as given.
    pub value: String,
    /// What is wrong and what is accepted.
    pub accepted: String,
}

impl From<PathError> for InvalidValue {
    fn from(e: PathError) -> InvalidValue {
        InvalidValue::new(e.key.dotted(), e.value, e.accepted)
    }
}

/// The fastest feed accepted, mm/s (5 m/s: beyond any deburring process).
pub const MAX_FEED_MM_S: f64 = 5000.0;

/// Corner directions in xy, in the seed's order: (-,+) -> (-,-) -> (+,-) -> (+,+).
const CORNER_SIGNS: [[f64; 2]; 4] = [[-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [1.0, 1.0]];

impl BlockPath {
    /// Checks that the path is well formed: finite numbers, positive sizes, the square inside the
    /// sphere, at least one row, and a spin reference not parallel to any tool axis on the path.
    pub fn validate(&self) -> Result<(), PathError> {
        let bad = |key: PathKey, value: String, accepted: &str| {
            Err(PathError {
                key,
                value,
                accepted: accepted.to_string(),
            })
        };
        if self.centre.iter().any(|v| !v.is_finite()) {
            return bad(
                PathKey::Centre,
                format!("{:?}", self.centre),
                "must be three finite numbers (metres)",
            );
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return bad(
                PathKey::Radius,
                self.radius.to_string(),
                "must be a finite number above 0 (metres)",
            );
        }
        if !(self.half_width.is_finite() && self.half_width > 0.0) {
            return bad(
                PathKey::HalfWidth,
                self.half_width.to_string(),
                "must be a finite number above 0 (metres)",
            );
        }
        if 2.0 * self.half_width * self.half_width >= self.radius * self.radius {
            return bad(
                PathKey::HalfWidth,
                self.half_width.to_string(),
                &format!(
                    "the square's corners must lie inside the sphere: half_width must be below radius / sqrt(2) = {:.6}",
                    self.radius / 2f64.sqrt()
                ),
            );
        }
        let x0 = Vector3::from(self.spin_reference);
        if !x0.iter().all(|v| v.is_finite()) || x0.norm() == 0.0 {
            return bad(
                PathKey::SpinReference,
                format!("{:?}", self.spin_reference),
                "must be a finite, non-zero direction",
            );
        }
        if self.points_per_edge == 0 {
            return bad(PathKey::PointsPerEdge, "0".into(), "must be at least 1");
        }
        if self.turns == 0 {
            return bad(PathKey::Turns, "0".into(), "must be at least 1");
        }
        if let Some(feed) = self.feed_mm_s {
            if !(feed.is_finite() && feed > 0.0 && feed <= MAX_FEED_MM_S) {
                return bad(
                    PathKey::FeedMmS,
                    feed.to_string(),
                    &format!("must be a tool speed in mm/s above 0 and at most {MAX_FEED_MM_S}"),
                );
            }
        }
        // The spin reference must not be parallel to the tool axis anywhere: the axis is at most
        // the corner's angle away from vertical, so check the tool axes at the corners and centre.
        let mut worst = f64::INFINITY;
        for row in [
            0,
            self.points_per_edge as u64 / 2,
            self.points_per_edge as u64,
        ] {
            for e in 0..4u64 {
                let t = self.target(
                    e * self.points_per_edge as u64 + row.min(self.points_per_edge as u64 - 1),
                );
                worst = worst.min(x0.normalize().cross(&t.rotation.column(2)).norm());
            }
        }
        if worst < 1e-3 {
            return bad(
                PathKey::SpinReference,
                format!("{:?}", self.spin_reference),
                "is (nearly) parallel to the tool axis on the path; pick a direction across it",
            );
        }
        Ok(())
    }

    /// Rows in one turn (4 N; with the feed-timed law, the sum of its edges' rows).
    pub fn rows_per_turn(&self) -> u64 {
        match self.spacing {
            Spacing::Feed(law) => law.rows_per_turn(),
            _ => 4 * self.points_per_edge as u64,
        }
    }

    /// Rows of edge `e` (N; with the feed-timed law, that edge's own).
    pub fn edge_rows(&self, e: u32) -> u32 {
        match self.spacing {
            Spacing::Feed(law) => law.edge_rows(e),
            _ => self.points_per_edge,
        }
    }

    /// A turn's rows in words: `4 x N`, or each edge's own with the feed law (`108 + 107 + ...`).
    pub fn turn_rows_words(&self) -> String {
        match self.spacing {
            Spacing::Feed(_) => (0..4)
                .map(|e| self.edge_rows(e).to_string())
                .collect::<Vec<_>>()
                .join(" + "),
            _ => format!("4 x {}", self.points_per_edge),
        }
    }

    /// The first row of edge `e` (0..=4: 4 is the next turn's first) within a turn.
    pub fn edge_first_row(&self, e: u32) -> u64 {
        (0..e.min(4)).map(|k| self.edge_rows(k) as u64).sum()
    }

    /// Rows in the whole job.
    pub fn rows(&self) -> u64 {
        self.rows_per_turn() * self.turns as u64
    }

    /// Where row `row` sits: row `e*N + k` of a turn is k steps of 1/N along edge e.
    pub fn place(&self, row: u64) -> RowPlace {
        let in_turn = row % self.rows_per_turn();
        let turn = (row / self.rows_per_turn()) as u32;
        if let Spacing::Feed(law) = self.spacing {
            let (edge, index_in_edge) = law.place_in_turn(in_turn);
            return RowPlace {
                turn,
                edge,
                index_in_edge,
            };
        }
        let n = self.points_per_edge as u64;
        RowPlace {
            turn,
            edge: (in_turn / n) as u32,
            index_in_edge: (in_turn % n) as u32,
        }
    }

    /// Corner `e` (0..4, wrapping) in xy.
    pub fn corner_xy(&self, e: u32) -> [f64; 2] {
        let s = CORNER_SIGNS[(e % 4) as usize];
        [
            self.centre[0] + s[0] * self.half_width,
            self.centre[1] + s[1] * self.half_width,
        ]
    }

    /// The point on the sphere above `(x, y)`.
    pub fn lift(&self, x: f64, y: f64) -> Vector3<f64> {
        let [cx, cy, cz] = self.centre;
        let z = cz + (self.radius * self.radius - (x - cx) * (x - cx) - (y - cy) * (y - cy)).sqrt();
        Vector3::new(x, y, z)
    }

    /// The tool orientation at `p`: z normal into the sphere, spin fixed by the reference x0.
    pub fn orientation_at(&self, p: &Vector3<f64>) -> Matrix3<f64> {
        tool_orientation(
            &Vector3::from(self.centre),
            self.radius,
            &Vector3::from(self.spin_reference),
            p,
        )
    }

    /// Edge `e` (0..4, wrapping) as an arc of a circle on the sphere.
    pub fn edge_arc(&self, e: u32) -> EdgeArc {
        let a = self.corner_xy(e);
        let b = self.corner_xy(e + 1);
        let moving = if a[0] == b[0] { 1 } else { 0 };
        let fixed = 1 - moving;
        let offset = a[fixed] - self.centre[fixed];
        let rho = (self.radius * self.radius - offset * offset).sqrt();
        let angle = |w: f64| ((w - self.centre[moving]) / rho).asin();
        EdgeArc {
            moving,
            rho,
            phi_start: angle(a[moving]),
            phi_end: angle(b[moving]),
        }
    }

    /// The point of edge `e` at fraction `u` of its arc length (u may lie a little outside
    /// [0, 1]: the same circle continued past the corner).
    pub fn point_on_edge(&self, e: u32, u: f64) -> Vector3<f64> {
        self.point_on_arc(e, u, || self.edge_arc(e))
    }

    /// [`BlockPath::point_on_edge`] with edge `e`'s arc from `arc` (called only where `u` is not
    /// 0), so that a caller walking a whole edge computes it once: the same values to the bit.
    #[inline(always)]
    fn point_on_arc(&self, e: u32, u: f64, arc: impl FnOnce() -> EdgeArc) -> Vector3<f64> {
        let mut xy = self.corner_xy(e);
        if u != 0.0 {
            let arc = arc();
            let phi = arc.phi_start + u * (arc.phi_end - arc.phi_start);
            xy[arc.moving] = self.centre[arc.moving] + arc.rho * phi.sin();
        }
        self.lift(xy[0], xy[1])
    }

    /// The target pose at `point` on the sphere.
    pub fn target_at(&self, point: Vector3<f64>) -> Target {
        Target {
            position: point,
            rotation: self.orientation_at(&point),
        }
    }

    /// The target pose at fraction `u` of edge `e`'s arc: [`BlockPath::target_at`] of that point,
    /// turned by the path's spin track there.
    pub fn target_on_edge(&self, e: u32, u: f64) -> Target {
        let target = self.target_at(self.point_on_edge(e, u));
        Target {
            rotation: self.spin.apply(target.rotation, e, u),
            ..target
        }
    }

    /// The target pose of row `row`: row `e*N + k` at k/N of edge e's time, placed by the
    /// spacing (uniform: `corner_e + k/N (corner_e+1 - corner_e)` in x-y; smooth: the smooth
    /// law's fraction of the arc).
    pub fn target(&self, row: u64) -> Target {
        let place = self.place(row);
        self.target_in_edge(place.edge, place.index_in_edge, || {
            self.edge_arc(place.edge)
        })
    }

    /// The targets of one turn's rows in order (rows `0..rows_per_turn()`, which every turn
    /// repeats): [`BlockPath::target`]'s values to the bit, each edge's arc computed once.
    pub fn turn_targets(&self) -> impl Iterator<Item = Target> + '_ {
        (0..4u32).flat_map(move |edge| {
            let arc = self.edge_arc(edge);
            (0..self.edge_rows(edge)).map(move |k| self.target_in_edge(edge, k, || arc))
        })
    }

    /// The target of the row `index_in_edge` steps along edge `edge`, the edge's arc from `arc`.
    #[inline(always)]
    fn target_in_edge(
        &self,
        edge: u32,
        index_in_edge: u32,
        arc: impl FnOnce() -> EdgeArc,
    ) -> Target {
        let f = index_in_edge as f64 / self.points_per_edge as f64;
        match self.spacing {
            Spacing::Uniform => {
                let a = self.corner_xy(edge);
                let b = self.corner_xy(edge + 1);
                let p = self.lift(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
                let mut rotation = self.orientation_at(&p);
                if self.spin.is_active() {
                    // The arc fraction of a uniform row (its x-y step is not one of arc).
                    let arc = arc();
                    let w = (p[arc.moving] - self.centre[arc.moving]) / arc.rho;
                    let u = (w.asin() - arc.phi_start) / (arc.phi_end - arc.phi_start);
                    rotation = self.spin.apply(rotation, edge, u);
                }
                Target {
                    position: p,
                    rotation,
                }
            }
            Spacing::Smooth { .. } | Spacing::Feed(_) => {
                let u = match self.spacing {
                    Spacing::Feed(law) => law.arc_fraction(edge, index_in_edge),
                    Spacing::Smooth { ramp_fraction } => smooth_arc_fraction(f, ramp_fraction),
                    Spacing::Uniform => f,
                };
                let point = self.point_on_arc(edge, u, arc);
                let target = self.target_at(point);
                Target {
                    rotation: self.spin.apply(target.rotation, edge, u),
                    ..target
                }
            }
        }
    }
}

/// SPEC section 5: `vz = (c - p)/r`, `vx = -cross(x0, vz)/|..|`, `vy = cross(vz, vx)/|..|`.
pub fn tool_orientation(
    centre: &Vector3<f64>,
    radius: f64,
    x0: &Vector3<f64>,
    p: &Vector3<f64>,
) -> Matrix3<f64> {
    let vz = (centre - p) / radius;
    let vx = x0.cross(&vz);
    let vx = -vx / vx.norm();
    let vy = vz.cross(&vx);
    let vy = vy / vy.norm();
    Matrix3::from_columns(&[vx, vy, vz])
}

#[cfg(test)]
#[path = "path_tests.rs"]
mod tests;
