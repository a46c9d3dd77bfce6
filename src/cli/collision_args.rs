//! The collision check's options, shared by `deburr plan` and `deburr check`, and the one call
//! both make: the scene of the model, the block and the cell, every row and the motion between
//! rows checked.

use anyhow::{Context, Result};
use clap::Args;
use deburr::geometry::{CellConfig, Scene};
use deburr::job::BlockPath;
use deburr::kinematics::{Joints, RobotModel};
use deburr::offline::{self, ClearanceReport, DEFAULT_CLEARANCE_MM, DEFAULT_COLLISION_CYCLE_MS};
use std::path::Path;

/// Options of the collision check.
#[derive(Args, Clone, Debug)]
pub struct CollisionArgs {
    /// Clearance margin in millimetres: two bodies closer than this are a collision.
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_CLEARANCE_MM, allow_negative_numbers = true)]
    pub clearance_mm: f64,
    /// The robot cycle the motion between rows is checked at, milliseconds.
    #[arg(long, value_name = "MS", default_value_t = DEFAULT_COLLISION_CYCLE_MS, allow_negative_numbers = true)]
    pub collision_cycle_ms: f64,
}

impl CollisionArgs {
    /// Refuses a margin or a cycle the check cannot use, naming the flag.
    pub fn validate(&self) -> Result<()> {
        if !(self.clearance_mm.is_finite() && self.clearance_mm >= 0.0) {
            anyhow::bail!(
                "--clearance-mm {}: the clearance margin must be a finite number of millimetres, 0 or more (default {DEFAULT_CLEARANCE_MM})",
                self.clearance_mm
            );
        }
        if !(self.collision_cycle_ms.is_finite() && self.collision_cycle_ms >= 0.1) {
            anyhow::bail!(
                "--collision-cycle-ms {}: the robot cycle must be a finite number of milliseconds, at least 0.1 (default {DEFAULT_COLLISION_CYCLE_MS})",
                self.collision_cycle_ms
            );
        }
        Ok(())
    }

    /// The bodies of `model` (read from `model_file`, or built in), the block of `path` and the
    /// `cell`: built before planning, so that a bad mesh or cell is refused before any output.
    pub fn scene(
        &self,
        model: &RobotModel,
        model_file: Option<&Path>,
        path: &BlockPath,
        cell: &CellConfig,
    ) -> Result<Scene> {
        self.validate()?;
        offline::scene_for(model, model_file, path, cell)
            .context("cannot build the collision bodies")
    }

    /// Checks `rows` (`dt` apart) in `scene`.
    pub fn check_in(&self, scene: &Scene, rows: &[Joints], dt: f64) -> ClearanceReport {
        offline::check_collisions(
            scene,
            rows,
            dt,
            self.collision_cycle_ms * 1e-3,
            self.clearance_mm * 1e-3,
        )
    }

    /// Checks `rows` of `model` (read from `model_file`, or built in) against the block of
    /// `path` and the `cell`.
    pub fn check(
        &self,
        model: &RobotModel,
        model_file: Option<&Path>,
        path: &BlockPath,
        cell: &CellConfig,
        rows: &[Joints],
        dt: f64,
    ) -> Result<ClearanceReport> {
        self.validate()?;
        let scene = offline::scene_for(model, model_file, path, cell)
            .context("cannot build the collision bodies")?;
        Ok(offline::check_collisions(
            &scene,
            rows,
            dt,
            self.collision_cycle_ms * 1e-3,
            self.clearance_mm * 1e-3,
        ))
    }
}
