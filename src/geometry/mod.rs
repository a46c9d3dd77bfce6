//! The arm, the tool and the cell as solids (parry3d-f64): collision bodies per link (the
//! model's meshes as convex hulls, or capsules along DH links), the tool's spindle and burr, the
//! block's cap on its box, the floor and the cell's obstacles; the pairs checked (an SRDF's
//! exclusions), the distance of every pair in one state, and the smallest clearance of each pair
//! over a motion. Imports only `kinematics`; reads mesh files (STL) when a scene is built.

mod clearance;
mod outline;
mod scene;
mod solids;
mod stl;
#[cfg(test)]
mod tests;

pub use clearance::{
    ClearanceTracker, Collision, PairClearance, Place, MIN_TOLERANCE_FRACTION, MIN_TOLERANCE_M,
};
pub use scene::{Body, Mount, Poses, Scene, BLOCK, BURR_TIP, FLOOR};
pub use solids::{
    default_floor_z, pose_of, BlockSolid, CellConfig, GeometryError, Obstacle, ObstacleShape, Part,
};
pub use stl::{parse_stl, read_stl_file, MeshError};
