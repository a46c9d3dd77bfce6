//! The collision check of a whole trajectory, for `deburr plan` and `deburr check`: every row
//! and the motion between rows as the robot executes it (the C2 interpolant sampled at the
//! robot's cycle), each state's checked pairs measured, the smallest clearance of every pair
//! reported, and the plan refused where a pair comes closer than the clearance margin.

use crate::geometry::{
    default_floor_z, BlockSolid, CellConfig, ClearanceTracker, Collision, GeometryError, Mount,
    PairClearance, Place, Scene, BLOCK,
};
use crate::job::BlockPath;
use crate::kinematics::{Joints, RobotModel};
use crate::motion::for_each_servo_sample;
use serde::Serialize;
use std::path::Path;

/// The default clearance margin, millimetres: closer than this is a collision.
pub const DEFAULT_CLEARANCE_MM: f64 = 5.0;
/// The default robot cycle the motion between rows is sampled at, milliseconds (Stream Motion's).
pub const DEFAULT_COLLISION_CYCLE_MS: f64 = 4.0;

/// What the collision check found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClearanceReport {
    /// The margin, millimetres.
    pub clearance_mm: f64,
    /// The cycle the motion was sampled at, milliseconds.
    pub cycle_ms: f64,
    /// States checked (rows and samples between them).
    pub states: u64,
    /// Every checked pair's smallest clearance, in the scene's order.
    pub pairs: Vec<PairClearance>,
    /// The pairs left out by design, with why.
    pub excluded: Vec<(String, String, String)>,
    /// Each pair closer than the margin, at its first such state, earliest first.
    pub collisions: Vec<Collision>,
    /// The arm's (its links') smallest clearance to the block, metres.
    pub arm_to_block_m: Option<f64>,
    /// The tool's (spindle, burr above its tip zone) smallest clearance to the block, metres.
    pub tool_to_block_m: Option<f64>,
}

/// The block of `path` standing on the floor of `cell`.
pub fn block_solid(path: &BlockPath, cell: &CellConfig) -> BlockSolid {
    BlockSolid {
        centre: path.centre,
        radius: path.radius,
        half_width: path.half_width,
        bottom_z: cell
            .floor_z_m
            .unwrap_or_else(|| default_floor_z(path.centre, path.radius, path.half_width)),
    }
}

/// Builds the scene of `model` (its meshes from `model_file`'s folder, or built in), the
/// block of `path` and the `cell`.
pub fn scene_for(
    model: &RobotModel,
    model_file: Option<&Path>,
    path: &BlockPath,
    cell: &CellConfig,
) -> Result<Scene, GeometryError> {
    // A model file's meshes lie beside it; a built-in model's (`--robot m16ib20`) are built in.
    let folder = model_file
        .filter(|f| crate::config::built_in_name(f).is_none())
        .map(|f| f.parent().unwrap_or(Path::new("")).to_path_buf());
    Scene::build(model, folder.as_deref(), &block_solid(path, cell), cell)
}

/// Checks `rows` (setpoints `dt` apart): every row, and the interpolant every `cycle` seconds.
pub fn check_collisions(
    scene: &Scene,
    rows: &[Joints],
    dt: f64,
    cycle: f64,
    clearance_m: f64,
) -> ClearanceReport {
    let mut tracker = ClearanceTracker::new(scene, clearance_m);
    let mut poses = scene.poses();
    for (row, q) in rows.iter().enumerate() {
        scene.pose(q, &mut poses);
        tracker.observe(
            scene,
            &poses,
            Place {
                row,
                time_s: row as f64 * dt,
            },
        );
    }
    for_each_servo_sample(rows, dt, cycle, |t, sample| {
        scene.pose(&sample.position, &mut poses);
        let row = ((t / dt + 1e-9).floor() as usize).min(rows.len().saturating_sub(1));
        tracker.observe(scene, &poses, Place { row, time_s: t });
    });
    let pairs = tracker.pairs(scene);
    let to_block = |tool: bool| {
        pairs
            .iter()
            .filter(|p| p.a == BLOCK || p.b == BLOCK)
            .filter(|p| {
                let other = if p.a == BLOCK { &p.b } else { &p.a };
                let body = scene.bodies.iter().find(|b| &b.name == other);
                match body.map(|b| b.mount) {
                    Some(Mount::Tool) => tool,
                    Some(Mount::Frame(_)) => !tool,
                    _ => false,
                }
            })
            .map(|p| p.min_clearance_m)
            .reduce(f64::min)
    };
    let (arm_to_block_m, tool_to_block_m) = (to_block(false), to_block(true));
    ClearanceReport {
        clearance_mm: clearance_m * 1e3,
        cycle_ms: cycle * 1e3,
        states: tracker.states,
        collisions: tracker.collisions(scene),
        pairs,
        excluded: scene
            .excluded
            .iter()
            .map(|&(a, b, why)| {
                let (x, y) = scene.pair_names((a, b));
                (x.to_string(), y.to_string(), why.to_string())
            })
            .collect(),
        arm_to_block_m,
        tool_to_block_m,
    }
}

impl ClearanceReport {
    /// The report as `plan` and `check` print it: the closest pairs, the arm to the block, the
    /// collisions.
    pub fn text(&self) -> String {
        let mut sorted: Vec<&PairClearance> = self.pairs.iter().collect();
        sorted.sort_by(|x, y| x.min_clearance_m.total_cmp(&y.min_clearance_m));
        let mut out = format!(
            "  collisions              {} of {} pairs under the {:.1} mm margin ({} states: every row and the motion at {} ms)\n",
            self.collisions.len(),
            self.pairs.len(),
            self.clearance_mm,
            self.states,
            self.cycle_ms
        );
        for (what, d) in [
            ("arm to block            ", self.arm_to_block_m),
            ("tool to block           ", self.tool_to_block_m),
        ] {
            if let Some(d) = d {
                let whose = if what.starts_with("arm") {
                    "its links"
                } else {
                    "spindle, burr above its tip zone"
                };
                out.push_str(&format!(
                    "  {what}{:.1} mm at the least ({whose})\n",
                    d * 1e3
                ));
            }
        }
        for p in sorted.iter().take(6) {
            out.push_str(&format!(
                "  clearance               {:>8.1} mm  {} / {} (row {})\n",
                p.min_clearance_m * 1e3,
                p.a,
                p.b,
                p.at.row
            ));
        }
        out
    }

    /// The collisions in words, if any.
    pub fn violations(&self) -> Option<String> {
        if self.collisions.is_empty() {
            return None;
        }
        let list: Vec<String> = self.collisions.iter().map(|c| c.to_string()).collect();
        Some(format!(
            "the motion collides (closer than the {:.1} mm clearance margin): {}",
            self.clearance_mm,
            list.join("; ")
        ))
    }
}
