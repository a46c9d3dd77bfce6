//! The solids of a cell as parry shapes: the block (its spherical cap on its box), the floor,
//! the obstacles of `[[cell.obstacle]]`, the tool's cylinders and the arm's bodies (mesh hulls
//! or capsules along DH links), each part with its pose in the frame it rides on.

use super::stl::{parse_stl, read_stl_file, MeshError};
use crate::kinematics::{BodyShape, RobotModel, ToolSolids};
use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::SupportMap;
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, SharedShape};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;

/// The block as `[path]` defines it: the box `|x - cx|, |y - cy| <= half_width` from the floor
/// up to the sphere of `centre` and `radius` (SPEC section 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockSolid {
    /// The sphere's centre, metres (base frame).
    pub centre: [f64; 3],
    /// The sphere's radius, metres.
    pub radius: f64,
    /// Half the square's side, metres.
    pub half_width: f64,
    /// The block's bottom (the floor), metres.
    pub bottom_z: f64,
}

/// One obstacle's shape (`shape = "box" | "cylinder" | "sphere" | "mesh"`).
#[derive(Clone, Debug, PartialEq)]
pub enum ObstacleShape {
    /// A box of full lengths `size_m`.
    Box {
        /// Full lengths along x, y, z, metres.
        size_m: [f64; 3],
    },
    /// A cylinder along its z.
    Cylinder {
        /// Radius, metres.
        radius_m: f64,
        /// Full length, metres.
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, metres.
        radius_m: f64,
    },
    /// An STL mesh (metres), used as its convex hull.
    Mesh {
        /// The file, resolved against the config's folder.
        file: PathBuf,
    },
}

/// A `[[cell.obstacle]]`: a named shape posed in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// Its name, used in reports.
    pub name: String,
    /// Its shape.
    pub shape: ObstacleShape,
    /// Its centre (mesh: the origin of the mesh's frame), metres, base frame.
    pub centre_m: [f64; 3],
    /// Roll, pitch, yaw in degrees, applied as Rz(yaw) Ry(pitch) Rx(roll).
    pub rpy_deg: [f64; 3],
}

/// The `[cell]` table: the floor and the obstacles.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CellConfig {
    /// The floor's height in the base frame, metres; `None`: the robot's base plane (z = 0,
    /// where the DH base frame sits, the bottom of the base as the URDF's base_link has it),
    /// or lower where the block stands lower (see [`default_floor_z`]).
    pub floor_z_m: Option<f64>,
    /// The fixed obstacles.
    pub obstacles: Vec<Obstacle>,
}

/// The floor where `[cell]` names none: the robot's base plane (z = 0), or, for a block whose
/// edge corners stand less than its side (2 x `half_width`) above that plane (a block below a
/// robot on a pedestal), the block's side below those corners.
pub fn default_floor_z(centre: [f64; 3], radius: f64, half_width: f64) -> f64 {
    let corner = centre[2]
        + (radius * radius - 2.0 * half_width * half_width)
            .max(0.0)
            .sqrt();
    (corner - 2.0 * half_width).min(0.0)
}

/// A convex part of a body, posed in the body's frame.
#[derive(Clone)]
pub struct Part {
    /// The part's pose in its body's frame.
    pub local: Pose,
    /// The convex shape.
    pub shape: SharedShape,
    /// For a hull: its support by hill climbing (what GJK asks a hull most often).
    pub climb: Option<Arc<HillClimb>>,
}

impl Part {
    /// A part of `shape` posed at `local`.
    pub fn new(local: Pose, shape: SharedShape) -> Part {
        let climb = shape
            .as_convex_polyhedron()
            .map(|h| Arc::new(HillClimb::new(h)));
        Part {
            local,
            shape,
            climb,
        }
    }

    /// The support map GJK uses: the hill climb of a hull, else the shape's own.
    pub fn support_map(&self) -> Option<&dyn SupportMap> {
        match &self.climb {
            Some(c) => Some(c.as_ref()),
            None => self.shape.as_support_map(),
        }
    }
}

/// A hull's support function by hill climbing on its vertex graph, from the vertex the last
/// call ended at: a convex polytope's local maximum of `p . dir` over that graph is its maximum,
/// and from state to state the answer moves by a vertex or two (parry's own scans every
/// vertex).
pub struct HillClimb {
    points: Vec<Vector>,
    /// Vertex `v`'s neighbours are `neighbours[first[v]..first[v + 1]]`.
    first: Vec<u32>,
    neighbours: Vec<u32>,
    last: AtomicU32,
}

impl HillClimb {
    fn new(hull: &ConvexPolyhedron) -> HillClimb {
        let points = hull.points().to_vec();
        let mut lists = vec![Vec::new(); points.len()];
        for e in hull.edges() {
            let [a, b] = e.vertices;
            lists[a as usize].push(b);
            lists[b as usize].push(a);
        }
        let mut first = Vec::with_capacity(points.len() + 1);
        let mut neighbours = Vec::new();
        for l in &mut lists {
            l.sort_unstable();
            l.dedup();
            first.push(neighbours.len() as u32);
            neighbours.extend_from_slice(l);
        }
        first.push(neighbours.len() as u32);
        HillClimb {
            points,
            first,
            neighbours,
            last: AtomicU32::new(0),
        }
    }
}

impl SupportMap for HillClimb {
    fn local_support_point(&self, dir: Vector) -> Vector {
        let mut v = self.last.load(Ordering::Relaxed) as usize;
        let mut best = self.points[v].dot(dir);
        loop {
            let mut moved = false;
            let (from, to) = (self.first[v] as usize, self.first[v + 1] as usize);
            for &n in &self.neighbours[from..to] {
                let d = self.points[n as usize].dot(dir);
                if d > best {
                    best = d;
                    v = n as usize;
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
        self.last.store(v as u32, Ordering::Relaxed);
        self.points[v]
    }
}

/// Why the cell's solids could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A mesh file was missing or malformed.
    #[error("{key}: {mesh}")]
    Mesh {
        /// Where the mesh is named (`[[body]] link_1 mesh`, `cell.obstacle[2].file`).
        key: String,
        /// The mesh's error.
        mesh: MeshError,
    },
    /// A mesh whose points span no volume.
    #[error("{key}: the convex hull of {file} has no volume (its vertices lie in one plane or on one line); accepted: a mesh enclosing a solid")]
    FlatHull {
        /// Where it is named.
        key: String,
        /// The file.
        file: String,
    },
}

/// nalgebra's rotation and translation as parry's pose (parry 0.31 computes on glam).
pub fn pose_of(rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> Pose {
    let m = parry3d_f64::math::Matrix::from_cols_array(&[
        rotation[(0, 0)],
        rotation[(1, 0)],
        rotation[(2, 0)],
        rotation[(0, 1)],
        rotation[(1, 1)],
        rotation[(2, 1)],
        rotation[(0, 2)],
        rotation[(1, 2)],
        rotation[(2, 2)],
    ]);
    Pose::from_parts(
        Vector::new(translation.x, translation.y, translation.z),
        Rotation::from_mat3(&m).normalize(),
    )
}

/// Rz(yaw) Ry(pitch) Rx(roll) of angles in degrees, as parry's rotation.
pub fn rpy_deg_rotation(rpy_deg: [f64; 3]) -> Rotation {
    let [r, p, y] = rpy_deg.map(f64::to_radians);
    Rotation::from_rotation_z(y) * Rotation::from_rotation_y(p) * Rotation::from_rotation_x(r)
}

fn hull(points: &[[f64; 3]], key: &str, file: &str) -> Result<SharedShape, GeometryError> {
    let pts: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p[0], p[1], p[2]))
        .collect();
    ConvexPolyhedron::from_convex_hull(&pts)
        .map(SharedShape::new)
        .ok_or_else(|| GeometryError::FlatHull {
            key: key.to_string(),
            file: file.to_string(),
        })
}

/// The block's cap on its box as one convex hull holding it: the cap sampled on a 9 x 9 grid
/// over the square, each sample pushed out along the sphere's normal by the sagitta of the
/// grid's diagonal (`(sqrt 2 spacing)^2 / 8r`, 0.98 mm for the default block) so that the hull's
/// flat facets lie outside the sphere (a clearance to the cap reads at most that much low, never
/// high), and the box's four bottom corners.
pub fn block_part(block: &BlockSolid) -> Part {
    const N: usize = 9;
    let [cx, cy, cz] = block.centre;
    let h = block.half_width;
    let spacing = 2.0 * h / (N - 1) as f64;
    let out = 2.0 * spacing * spacing / (8.0 * block.radius);
    let scale = (block.radius + out) / block.radius;
    let mut pts = Vec::with_capacity(N * N + 4);
    for i in 0..N {
        for j in 0..N {
            let dx = -h + spacing * i as f64;
            let dy = -h + spacing * j as f64;
            let dz = (block.radius * block.radius - dx * dx - dy * dy)
                .max(0.0)
                .sqrt();
            pts.push([cx + dx * scale, cy + dy * scale, cz + dz * scale]);
        }
    }
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        pts.push([cx + sx * h, cy + sy * h, block.bottom_z]);
    }
    Part::new(
        Pose::identity(),
        hull(&pts, "path", "the block").expect("a block with a positive size has volume"),
    )
}

/// An obstacle's part, posed in the base frame; `key` names it in errors.
pub fn obstacle_part(o: &Obstacle, key: &str) -> Result<Part, GeometryError> {
    let [x, y, z] = o.centre_m;
    let mut local = Pose::from_parts(Vector::new(x, y, z), rpy_deg_rotation(o.rpy_deg));
    let shape = match &o.shape {
        ObstacleShape::Box { size_m } => SharedShape::new(Cuboid::new(Vector::new(
            size_m[0] / 2.0,
            size_m[1] / 2.0,
            size_m[2] / 2.0,
        ))),
        ObstacleShape::Cylinder { radius_m, length_m } => {
            // parry's cylinder stands along its y: turned onto the obstacle's z.
            local *= Pose::from_rotation(Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2));
            SharedShape::new(Cylinder::new(length_m / 2.0, *radius_m))
        }
        ObstacleShape::Sphere { radius_m } => SharedShape::new(Ball::new(*radius_m)),
        ObstacleShape::Mesh { file } => {
            let points = read_stl_file(file).map_err(|mesh| GeometryError::Mesh {
                key: format!("{key}.file"),
                mesh,
            })?;
            hull(&points, &format!("{key}.file"), &file.display().to_string())?
        }
    };
    Ok(Part::new(local, shape))
}

/// The tool's parts in the tool frame (z along the tool axis, out of the tool point): the
/// burr's tip zone, the rest of the burr, the spindle behind it, each a cylinder on the axis.
pub fn tool_parts(t: &ToolSolids) -> [(&'static str, Part); 3] {
    let cylinder = |from: f64, to: f64, radius: f64| {
        // From `from` to `to` metres behind the tool point (along -z).
        Part::new(
            Pose::from_parts(
                Vector::new(0.0, 0.0, -(from + to) / 2.0),
                Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2),
            ),
            SharedShape::new(Cylinder::new((to - from) / 2.0, radius)),
        )
    };
    let shank = (t.burr_length - t.burr_tip_zone).max(1e-6);
    [
        ("burr tip", cylinder(0.0, t.burr_tip_zone, t.burr_radius)),
        (
            "burr",
            cylinder(t.burr_tip_zone, t.burr_tip_zone + shank, t.burr_radius),
        ),
        (
            "spindle",
            cylinder(
                t.burr_length,
                t.burr_length + t.spindle_length,
                t.spindle_radius,
            ),
        ),
    ]
}

/// The M-16iB/20's meshes built in (deploy/robots/m16ib20/, BSD, ROS-Industrial), for a model
/// read without a folder (a built-in model naming them).
const EMBEDDED: [(&str, &[u8]); 7] = [
    (
        "m16ib20/collision/base_link.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/base_link.stl"),
    ),
    (
        "m16ib20/collision/link_1.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/link_1.stl"),
    ),
    (
        "m16ib20/collision/link_2.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/link_2.stl"),
    ),
    (
        "m16ib20/collision/link_3.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/link_3.stl"),
    ),
    (
        "m16ib20/collision/link_4.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/link_4.stl"),
    ),
    (
        "m16ib20/collision/link_5.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/link_5.stl"),
    ),
    (
        "m16ib20/collision/link_6.stl",
        include_bytes!("../../deploy/robots/m16ib20/collision/link_6.stl"),
    ),
];

/// The parts of model body `index` in its DH frame; meshes are read from `folder` (the model
/// file's), or, with no folder, from the meshes built in.
pub fn body_parts(
    model: &RobotModel,
    index: usize,
    folder: Option<&Path>,
) -> Result<Vec<Part>, GeometryError> {
    let body = &model.bodies[index];
    let key = format!("robot model [[body]] {:?} mesh", body.name);
    match &body.shape {
        BodyShape::Mesh {
            file,
            rotation,
            translation,
        } => {
            let points = match folder {
                Some(folder) => read_stl_file(&folder.join(file)),
                None => match EMBEDDED.iter().find(|(name, _)| name == file) {
                    Some((name, bytes)) => parse_stl(bytes, name),
                    None => read_stl_file(Path::new(file)),
                },
            }
            .map_err(|mesh| GeometryError::Mesh {
                key: key.clone(),
                mesh,
            })?;
            Ok(vec![Part::new(
                pose_of(rotation, translation),
                hull(&points, &key, file)?,
            )])
        }
        BodyShape::DhCapsule { radius } => {
            // DH link i, seen from frame i: frame i-1's origin at Rx(-alpha) (-a, 0, -d), the
            // d segment along z_{i-1} to Rx(-alpha) (-a, 0, 0), then the a segment to 0.
            let j = &model.joints[body.frame - 1];
            let (s, c) = (-j.alpha).sin_cos();
            let rx = |v: [f64; 3]| Vector::new(v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]);
            let p0 = rx([-j.a, 0.0, -j.d]);
            let p1 = rx([-j.a, 0.0, 0.0]);
            let p2 = Vector::ZERO;
            let mut parts = Vec::new();
            for (from, to, len) in [(p0, p1, j.d), (p1, p2, j.a)] {
                if len != 0.0 {
                    parts.push(Part::new(
                        Pose::identity(),
                        SharedShape::new(Capsule::new(from, to, *radius)),
                    ));
                }
            }
            Ok(parts)
        }
    }
}
