//! `deburr plot robot --shapes`: the collision bodies at one row of a trajectory (the row of
//! the smallest clearance unless `--row` names one), two projections, the closest pair marked.

use super::common::TrajectoryArgs;
use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::config::JobConfig;
use deburr::geometry::{Mount, Scene};
use deburr::kinematics::RobotModel;
use deburr::offline::{self, DEFAULT_CLEARANCE_MM, DEFAULT_COLLISION_CYCLE_MS};
use deburr::report::plot::{ClosestMark, ShapeKind, ShapeOutline, ShapesPlot};
use deburr::trj::Trajectory;
use std::path::PathBuf;

/// The options of `plot robot` for the collision bodies.
#[derive(Args, Clone, Debug)]
pub struct ShapesArgs {
    /// Draw the collision bodies (hulls, capsules, tool, block, floor, the `[cell]`'s obstacles)
    /// at one row, side and top views, the closest pair marked, instead of the arm at moments.
    #[arg(long)]
    pub shapes: bool,
    /// The row to draw with --shapes (0-based) [default: the row of the smallest clearance].
    #[arg(long, value_name = "N", requires = "shapes")]
    pub row: Option<usize>,
    /// Job config whose `[cell]` (floor, obstacles) is drawn with --shapes.
    #[arg(long, value_name = "FILE", requires = "shapes")]
    pub config: Option<PathBuf>,
}

/// The picture of `t`'s bodies at the row `shapes` asks for.
pub fn shapes_plot(
    shapes: &ShapesArgs,
    input: &TrajectoryArgs,
    model: &RobotModel,
    t: &Trajectory,
    title: String,
) -> Result<ShapesPlot> {
    let cell = JobConfig::load(shapes.config.as_deref())?.cell;
    let path = input.path();
    let scene = offline::scene_for(model, input.robot.as_deref(), &path, &cell)
        .context("cannot build the collision bodies")?;
    let row = match shapes.row {
        Some(r) if r < t.rows.len() => r,
        Some(r) => bail!(
            "--row {r}: {} has {} rows; accepted 0 to {}",
            input.file.display(),
            t.rows.len(),
            t.rows.len() - 1
        ),
        None => {
            let report = offline::check_collisions(
                &scene,
                &t.rows,
                t.dt,
                DEFAULT_COLLISION_CYCLE_MS * 1e-3,
                DEFAULT_CLEARANCE_MM * 1e-3,
            );
            report
                .pairs
                .iter()
                .min_by(|a, b| a.min_clearance_m.total_cmp(&b.min_clearance_m))
                .map_or(0, |p| p.at.row)
        }
    };
    Ok(draw_row(&scene, t, row, title))
}

fn draw_row(scene: &Scene, t: &Trajectory, row: usize, title: String) -> ShapesPlot {
    let mut poses = scene.poses();
    scene.pose(&t.rows[row], &mut poses);
    let mut floor_z = 0.0;
    let mut bodies = Vec::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        let kind = match b.mount {
            Mount::Floor => {
                floor_z = b.parts[0].local.translation.z;
                continue;
            }
            Mount::Frame(_) => ShapeKind::Arm,
            Mount::Tool => ShapeKind::Tool,
            Mount::Cell if b.name == deburr::geometry::BLOCK => ShapeKind::Block,
            Mount::Cell => ShapeKind::Obstacle,
        };
        bodies.push(ShapeOutline {
            name: b.name.clone(),
            kind,
            points: scene.body_points(i, &poses),
        });
    }
    let closest = scene
        .pairs
        .iter()
        .filter_map(|&pair| {
            let (on_a, on_b, d) = scene.closest_points(pair, &poses)?;
            let (a, b) = scene.pair_names(pair);
            Some(ClosestMark {
                a: a.to_string(),
                b: b.to_string(),
                on_a,
                on_b,
                distance_m: d,
            })
        })
        .min_by(|x, y| x.distance_m.total_cmp(&y.distance_m));
    ShapesPlot {
        title: format!(
            "{title}: the collision bodies at row {row} (t = {:.2} s)",
            row as f64 * t.dt
        ),
        bodies,
        floor_z,
        closest,
    }
}
