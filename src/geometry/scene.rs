//! The cell as bodies and the pairs of them that are checked: which body rides on which frame,
//! which pairs are left out by design (as an SRDF does: adjacent links, the burr's tip zone
//! against the block, the model's `allowed_contacts`, two fixed bodies), and one state's poses,
//! distances and lower bounds.

use super::solids::{
    block_part, body_parts, obstacle_part, pose_of, tool_parts, BlockSolid, CellConfig,
    GeometryError, Part,
};
use crate::kinematics::{frames, Joints, RobotModel, JOINTS};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::query::gjk::{self, CsoPoint, GJKResult, VoronoiSimplex};
use parry3d_f64::shape::HalfSpace;
use std::path::Path;

/// What a body rides on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mount {
    /// DH frame `i` of the arm (0 = the base, fixed).
    Frame(usize),
    /// The tool frame.
    Tool,
    /// The cell (the block, an obstacle): fixed in the base frame.
    Cell,
    /// The floor: fixed, and touching the base by design.
    Floor,
}

impl Mount {
    /// The place along the chain (the tool after frame 6; fixed bodies none).
    fn link(self) -> Option<usize> {
        match self {
            Mount::Frame(i) => Some(i),
            Mount::Tool => Some(JOINTS + 1),
            Mount::Cell | Mount::Floor => None,
        }
    }

    fn moves(self) -> bool {
        !matches!(self, Mount::Cell | Mount::Floor | Mount::Frame(0))
    }
}

/// One rigid body: its convex parts, its mount and its bounding box in its own frame.
#[derive(Clone)]
pub struct Body {
    /// The body's name (`link_4`, `spindle`, `block`, `obstacle "beam"`).
    pub name: String,
    /// What it rides on.
    pub mount: Mount,
    /// Its convex parts in its mount's frame.
    pub parts: Vec<Part>,
    /// Its parts' bounding box in its mount's frame.
    local_aabb: Aabb,
    /// The farthest any of its points lies from its mount's origin, metres (a turn of angle
    /// `a` moves none of them farther than `a` times this).
    pub reach: f64,
}

/// The cell's bodies and the pairs checked, ready for one state after another.
#[derive(Clone)]
pub struct Scene {
    /// Every body: the arm's, the tool's, the block, the floor, the obstacles.
    pub bodies: Vec<Body>,
    /// The pairs checked (indices into `bodies`, the first the lower).
    pub pairs: Vec<(usize, usize)>,
    /// The pairs left out, with why.
    pub excluded: Vec<(usize, usize, &'static str)>,
    model: RobotModel,
}

/// Where each body is in one state (its mount's pose), reused from state to state, with what
/// [`Scene::pairs_within`] keeps between states (each body's box, each pair's last axis).
#[derive(Clone)]
pub struct Poses {
    /// The pose of each body's mount, base frame.
    pub mounts: Vec<Pose>,
    /// Each body's bounding box in the base frame (set by [`Scene::pairs_within`]).
    boxes: Vec<Aabb>,
    /// Each checked pair's last separating axis found by [`Scene::pairs_within`], base frame.
    axes: Vec<Vector>,
    simplex: VoronoiSimplex,
}

/// The name of the fixed block body.
pub const BLOCK: &str = "block";
/// The name of the burr's tip zone (the part of the tool that cuts the edge).
pub const BURR_TIP: &str = "burr tip";
/// The name of the floor body.
pub const FLOOR: &str = "floor";

impl Scene {
    /// The arm of `model` (meshes read from `model_folder`, or built in), its tool, the block,
    /// the floor and the cell's obstacles (`cell_key` names the config in errors).
    pub fn build(
        model: &RobotModel,
        model_folder: Option<&Path>,
        block: &BlockSolid,
        cell: &CellConfig,
    ) -> Result<Scene, GeometryError> {
        let mut bodies = Vec::new();
        let mut push = |name: String, mount: Mount, parts: Vec<Part>| {
            if parts.is_empty() {
                return;
            }
            let mut aabb = Aabb::new_invalid();
            for p in &parts {
                aabb.merge(&p.shape.compute_aabb(&p.local));
            }
            let reach = if mount == Mount::Floor {
                0.0
            } else {
                let far = aabb.mins.abs().max(aabb.maxs.abs());
                far.length()
            };
            bodies.push(Body {
                name,
                mount,
                parts,
                local_aabb: aabb,
                reach,
            });
        };
        for (i, b) in model.bodies.iter().enumerate() {
            push(
                b.name.clone(),
                Mount::Frame(b.frame),
                body_parts(model, i, model_folder)?,
            );
        }
        for (name, part) in tool_parts(&model.tool_solids) {
            push(name.to_string(), Mount::Tool, vec![part]);
        }
        push(BLOCK.to_string(), Mount::Cell, vec![block_part(block)]);
        push(
            FLOOR.to_string(),
            Mount::Floor,
            vec![Part::new(
                Pose::translation(0.0, 0.0, block.bottom_z),
                parry3d_f64::shape::SharedShape::new(HalfSpace::new(Vector::Z)),
            )],
        );
        for (i, o) in cell.obstacles.iter().enumerate() {
            let key = format!("cell.obstacle[{}]", i + 1);
            push(
                format!("obstacle {:?}", o.name),
                Mount::Cell,
                vec![obstacle_part(o, &key)?],
            );
        }
        let mut pairs = Vec::new();
        let mut excluded = Vec::new();
        for a in 0..bodies.len() {
            for b in a + 1..bodies.len() {
                match why_excluded(model, &bodies[a], &bodies[b]) {
                    Some(why) => excluded.push((a, b, why)),
                    None => pairs.push((a, b)),
                }
            }
        }
        Ok(Scene {
            bodies,
            pairs,
            excluded,
            model: model.clone(),
        })
    }

    /// Poses for this scene, all at the identity until [`Scene::pose`] sets them.
    pub fn poses(&self) -> Poses {
        Poses {
            mounts: vec![Pose::identity(); self.bodies.len()],
            boxes: vec![Aabb::new_invalid(); self.bodies.len()],
            axes: vec![Vector::X; self.pairs.len()],
            simplex: VoronoiSimplex::new(),
        }
    }

    /// Sets every body's mount pose at joints `q`. Allocation-free.
    pub fn pose(&self, q: &Joints, poses: &mut Poses) {
        let f = frames(&self.model, q);
        let joint = f.joint_frames.map(|p| pose_of(&p.rotation, &p.position));
        let tool = pose_of(&f.tool.rotation, &f.tool.position);
        for (body, pose) in self.bodies.iter().zip(&mut poses.mounts) {
            *pose = match body.mount {
                Mount::Frame(i) => joint[i],
                Mount::Tool => tool,
                Mount::Cell | Mount::Floor => Pose::identity(),
            };
        }
    }

    /// A lower bound of pair `(a, b)`'s distance (their bounding boxes' gap), metres.
    pub fn lower_bound(&self, (a, b): (usize, usize), poses: &Poses) -> f64 {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        if ba.mount == Mount::Floor || bb.mount == Mount::Floor {
            let (other, pose) = if ba.mount == Mount::Floor {
                (bb, &poses.mounts[b])
            } else {
                (ba, &poses.mounts[a])
            };
            let floor_z = if ba.mount == Mount::Floor {
                ba.parts[0].local.translation.z
            } else {
                bb.parts[0].local.translation.z
            };
            return other.local_aabb.transform_by(pose).mins.z - floor_z;
        }
        let x = ba.local_aabb.transform_by(&poses.mounts[a]);
        let y = bb.local_aabb.transform_by(&poses.mounts[b]);
        let gap = (x.mins - y.maxs).max(y.mins - x.maxs).max(Vector::ZERO);
        gap.length()
    }

    /// Pair `(a, b)`'s distance, metres; negative: they overlap by that depth.
    pub fn distance(&self, (a, b): (usize, usize), poses: &Poses) -> f64 {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        let mut best = f64::INFINITY;
        for pa in &ba.parts {
            let wa = poses.mounts[a] * pa.local;
            for pb in &bb.parts {
                let wb = poses.mounts[b] * pb.local;
                best = best.min(self.part_distance(&wa, pa, &wb, pb));
            }
        }
        best
    }

    /// Pair `(a, b)`'s distance as [`Scene::distance`], GJK started from `axis` (the unit
    /// separation axis from `a` to `b` in the base frame, last found for this pair) and `axis`
    /// updated: a pair measured state after state converges in a step or two.
    pub fn distance_from(
        &self,
        (a, b): (usize, usize),
        poses: &Poses,
        axis: &mut Vector,
        simplex: &mut VoronoiSimplex,
    ) -> f64 {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        let mut best = f64::INFINITY;
        for pa in &ba.parts {
            let wa = poses.mounts[a] * pa.local;
            for pb in &bb.parts {
                let wb = poses.mounts[b] * pb.local;
                let (Some(g1), Some(g2)) = (pa.support_map(), pb.support_map()) else {
                    best = best.min(self.part_distance(&wa, pa, &wb, pb));
                    continue;
                };
                let pos12 = wa.inv_mul(&wb);
                let dir = -(wa.rotation.inverse() * *axis);
                let dir = if dir.length_squared() > 1e-24 {
                    dir.normalize()
                } else {
                    Vector::X
                };
                simplex.reset(CsoPoint::from_shapes(&pos12, g1, g2, dir));
                let d = match gjk::closest_points(&pos12, g1, g2, f64::MAX, true, simplex) {
                    GJKResult::ClosestPoints(p1, p2, n) => {
                        *axis = wa.rotation * n;
                        (p1 - p2).length()
                    }
                    _ => self.part_distance(&wa, pa, &wb, pb),
                };
                best = best.min(d);
            }
        }
        best
    }

    fn part_distance(&self, wa: &Pose, pa: &Part, wb: &Pose, pb: &Part) -> f64 {
        let d = query::distance(wa, pa.shape.as_ref(), wb, pb.shape.as_ref())
            .expect("parry measures every pair of convex shapes and half-spaces")
            .distance;
        if d > 0.0 {
            return d;
        }
        query::contact(wa, pa.shape.as_ref(), wb, pb.shape.as_ref(), 0.0)
            .ok()
            .flatten()
            .map_or(0.0, |c| c.dist.min(0.0))
    }

    /// Whether pair `(a, b)` is closer than `margin` (GJK stopped as soon as it proves a gap of
    /// at least `margin`: cheaper than the distance).
    pub fn within(&self, (a, b): (usize, usize), poses: &Poses, margin: f64) -> bool {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        let mut simplex = VoronoiSimplex::new();
        ba.parts.iter().any(|pa| {
            let wa = poses.mounts[a] * pa.local;
            bb.parts.iter().any(|pb| {
                let wb = poses.mounts[b] * pb.local;
                let (Some(g1), Some(g2)) = (pa.support_map(), pb.support_map()) else {
                    return self.part_distance(&wa, pa, &wb, pb) < margin;
                };
                let pos12 = wa.inv_mul(&wb);
                let dir = -pos12.translation;
                let dir = if dir.length_squared() > 1e-24 {
                    dir.normalize()
                } else {
                    Vector::X
                };
                simplex.reset(CsoPoint::from_shapes(&pos12, g1, g2, dir));
                !matches!(
                    gjk::closest_points(&pos12, g1, g2, margin, false, &mut simplex),
                    GJKResult::NoIntersection(_)
                )
            })
        })
    }

    /// Calls `each(pair, distance)` for every checked pair closer than `margin` in the state
    /// `poses`: each body's bounding box once, then per pair the boxes' gap (the broad phase),
    /// GJK stopped as soon as it proves a gap of at least `margin` (started from the pair's
    /// axis of the state before, so it converges in a step or two) only for the pairs whose
    /// boxes are closer, and the exact distance only for those under the margin. Every step
    /// is a lower bound of the distance or the distance itself, so no pair under the margin is
    /// left out. Allocation-free.
    pub fn pairs_within(
        &self,
        poses: &mut Poses,
        margin: f64,
        mut each: impl FnMut((usize, usize), f64),
    ) {
        for ((body, pose), b) in self.bodies.iter().zip(&poses.mounts).zip(&mut poses.boxes) {
            if body.mount != Mount::Floor {
                *b = body.local_aabb.transform_by(pose);
            }
        }
        for (k, &pair) in self.pairs.iter().enumerate() {
            if self.box_gap(pair, poses) >= margin {
                continue;
            }
            let mut axis = poses.axes[k];
            if self.axis_gap(pair, poses, axis) >= margin {
                // The last separating axis still shows the margin: no GJK.
                continue;
            }
            let mut simplex = poses.simplex.clone();
            let near = self.within_from(pair, poses, margin, &mut axis, &mut simplex);
            poses.axes[k] = axis;
            if !near {
                continue;
            }
            let d = self.distance(pair, poses);
            if d < margin {
                each(pair, d);
            }
        }
    }

    /// The gap of pair `(a, b)`'s boxes in `poses.boxes` (the floor: the other's lowest point
    /// above it).
    fn box_gap(&self, (a, b): (usize, usize), poses: &Poses) -> f64 {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        if ba.mount == Mount::Floor {
            return poses.boxes[b].mins.z - ba.parts[0].local.translation.z;
        }
        if bb.mount == Mount::Floor {
            return poses.boxes[a].mins.z - bb.parts[0].local.translation.z;
        }
        let (x, y) = (&poses.boxes[a], &poses.boxes[b]);
        let gap = (x.mins - y.maxs).max(y.mins - x.maxs).max(Vector::ZERO);
        gap.length()
    }

    /// A lower bound of pair `(a, b)`'s distance: the gap between the two bodies' shadows on
    /// the line of `axis` (either way along it; any unit direction's gap is at most the
    /// distance), from each part's support point; `-inf` for the floor or a part without a
    /// support map.
    fn axis_gap(&self, (a, b): (usize, usize), poses: &Poses, axis: Vector) -> f64 {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        let axis = axis.normalize_or_zero();
        if ba.mount == Mount::Floor || bb.mount == Mount::Floor || axis == Vector::ZERO {
            return f64::NEG_INFINITY;
        }
        // The largest of p . dir over a body's parts.
        let reach = |body: &Body, mount: &Pose, dir: Vector| -> f64 {
            let mut most = f64::NEG_INFINITY;
            for p in &body.parts {
                let Some(g) = p.support_map() else {
                    return f64::INFINITY;
                };
                let w = *mount * p.local;
                most = most.max(g.support_point(&w, dir).dot(dir));
            }
            most
        };
        let (ma, mb) = (&poses.mounts[a], &poses.mounts[b]);
        let mut best = f64::NEG_INFINITY;
        for dir in [axis, -axis] {
            // B beyond A along dir: min over B of p . dir less max over A of p . dir.
            let gap = -reach(bb, mb, -dir) - reach(ba, ma, dir);
            best = best.max(gap);
        }
        best
    }

    /// [`Scene::within`] with GJK started from `axis` (as [`Scene::distance_from`] takes it) and
    /// `axis` updated to the separating axis it found.
    fn within_from(
        &self,
        (a, b): (usize, usize),
        poses: &Poses,
        margin: f64,
        axis: &mut Vector,
        simplex: &mut VoronoiSimplex,
    ) -> bool {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        for pa in &ba.parts {
            let wa = poses.mounts[a] * pa.local;
            for pb in &bb.parts {
                let wb = poses.mounts[b] * pb.local;
                let (Some(g1), Some(g2)) = (pa.support_map(), pb.support_map()) else {
                    if self.part_distance(&wa, pa, &wb, pb) < margin {
                        return true;
                    }
                    continue;
                };
                let pos12 = wa.inv_mul(&wb);
                let dir = -(wa.rotation.inverse() * *axis);
                let dir = if dir.length_squared() > 1e-24 {
                    dir.normalize()
                } else {
                    Vector::X
                };
                simplex.reset(CsoPoint::from_shapes(&pos12, g1, g2, dir));
                match gjk::closest_points(&pos12, g1, g2, margin, false, simplex) {
                    GJKResult::NoIntersection(n) => *axis = wa.rotation * n,
                    _ => return true,
                }
            }
        }
        false
    }

    /// This scene with the excluded pair of bodies named `a` and `b` checked after all (e.g.
    /// the burr's tip zone against the block, away from the edge it cuts); `None` when no such
    /// pair is excluded.
    pub fn with_pair_checked(&self, a: &str, b: &str) -> Option<Scene> {
        let k = self.excluded.iter().position(|&(x, y, _)| {
            let names = self.pair_names((x, y));
            names == (a, b) || names == (b, a)
        })?;
        let mut scene = self.clone();
        let (x, y, _) = scene.excluded.remove(k);
        scene.pairs.push((x, y));
        Some(scene)
    }

    /// The index of the body named `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// The two bodies of a pair by name.
    pub fn pair_names(&self, (a, b): (usize, usize)) -> (&str, &str) {
        (&self.bodies[a].name, &self.bodies[b].name)
    }
}

/// Why a pair is not checked, if it is not.
fn why_excluded(model: &RobotModel, a: &Body, b: &Body) -> Option<&'static str> {
    if !a.mount.moves() && !b.mount.moves() {
        return Some("both fixed");
    }
    if let (Some(i), Some(j)) = (a.mount.link(), b.mount.link()) {
        if i.abs_diff(j) <= 1 {
            return Some("adjacent links");
        }
    }
    let floor_next =
        |x: &Body, y: &Body| x.mount == Mount::Floor && matches!(y.mount, Mount::Frame(0 | 1));
    if floor_next(a, b) || floor_next(b, a) {
        return Some("the base stands on the floor");
    }
    let names = [a.name.as_str(), b.name.as_str()];
    if names.contains(&BLOCK) && names.contains(&BURR_TIP) {
        return Some("the burr's tip zone cuts the block");
    }
    if model
        .allowed_contacts
        .iter()
        .any(|[x, y]| (x == names[0] && y == names[1]) || (x == names[1] && y == names[0]))
    {
        return Some("allowed_contacts of the robot model");
    }
    None
}
