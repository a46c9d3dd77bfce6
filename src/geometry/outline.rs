//! The bodies as points to draw and the closest points of a pair: each body's convex parts
//! sampled in the base frame (a hull's vertices, a box's corners, a cylinder's two end circles,
//! a capsule's and a ball's spheres as three great circles; the floor is a plane, not sampled),
//! and the witness points of a pair's distance, for `deburr plot robot --shapes`.

use super::scene::{Poses, Scene};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{self, ClosestPoints};
use parry3d_f64::shape::SharedShape;

/// Points sampled round a circle of a ball or a cylinder's end.
const ROUND: usize = 24;

/// Points of `shape` posed at `pose`, base frame.
fn shape_points(pose: &Pose, shape: &SharedShape) -> Vec<[f64; 3]> {
    let mut local: Vec<Vector> = Vec::new();
    let ball = |centre: Vector, r: f64, out: &mut Vec<Vector>| {
        for k in 0..ROUND {
            let (s, c) = (std::f64::consts::TAU * k as f64 / ROUND as f64).sin_cos();
            out.push(centre + Vector::new(r * c, r * s, 0.0));
            out.push(centre + Vector::new(r * c, 0.0, r * s));
            out.push(centre + Vector::new(0.0, r * c, r * s));
        }
    };
    if let Some(h) = shape.as_convex_polyhedron() {
        local.extend_from_slice(h.points());
    } else if let Some(b) = shape.as_cuboid() {
        let e = b.half_extents;
        for i in 0..8 {
            let sign = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
            local.push(Vector::new(sign(1) * e.x, sign(2) * e.y, sign(4) * e.z));
        }
    } else if let Some(c) = shape.as_cylinder() {
        // parry's cylinder stands along its y.
        for k in 0..ROUND {
            let (s, co) = (std::f64::consts::TAU * k as f64 / ROUND as f64).sin_cos();
            for y in [-c.half_height, c.half_height] {
                local.push(Vector::new(c.radius * co, y, c.radius * s));
            }
        }
    } else if let Some(c) = shape.as_capsule() {
        ball(c.segment.a, c.radius, &mut local);
        ball(c.segment.b, c.radius, &mut local);
    } else if let Some(b) = shape.as_ball() {
        ball(Vector::ZERO, b.radius, &mut local);
    }
    local
        .into_iter()
        .map(|p| {
            let w = pose * p;
            [w.x, w.y, w.z]
        })
        .collect()
}

impl Scene {
    /// Body `index`'s points in the base frame in the state `poses` (empty for the floor).
    pub fn body_points(&self, index: usize, poses: &Poses) -> Vec<[f64; 3]> {
        let body = &self.bodies[index];
        body.parts
            .iter()
            .flat_map(|p| shape_points(&(poses.mounts[index] * p.local), &p.shape))
            .collect()
    }

    /// The closest points of pair `(a, b)` (on `a`, on `b`, base frame) and their distance,
    /// metres; overlapping bodies give their deepest contact's points and a negative distance.
    pub fn closest_points(
        &self,
        (a, b): (usize, usize),
        poses: &Poses,
    ) -> Option<([f64; 3], [f64; 3], f64)> {
        let mut best: Option<([f64; 3], [f64; 3], f64)> = None;
        let arr = |v: Vector| [v.x, v.y, v.z];
        for pa in &self.bodies[a].parts {
            let wa = poses.mounts[a] * pa.local;
            for pb in &self.bodies[b].parts {
                let wb = poses.mounts[b] * pb.local;
                let found = match query::closest_points(
                    &wa,
                    pa.shape.as_ref(),
                    &wb,
                    pb.shape.as_ref(),
                    f64::MAX,
                ) {
                    Ok(ClosestPoints::WithinMargin(p1, p2)) => {
                        Some((arr(p1), arr(p2), (p1 - p2).length()))
                    }
                    _ => query::contact(&wa, pa.shape.as_ref(), &wb, pb.shape.as_ref(), 0.0)
                        .ok()
                        .flatten()
                        .map(|c| (arr(c.point1), arr(c.point2), c.dist.min(0.0))),
                };
                if let Some(f) = found {
                    if best.is_none_or(|b| f.2 < b.2) {
                        best = Some(f);
                    }
                }
            }
        }
        best
    }
}
