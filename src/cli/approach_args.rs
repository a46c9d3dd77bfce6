//! The robot link approach's collision check options (`controller`, `demo` and `soak` with a
//! robot): the clearance margin and the via position's lift, and the check they make of the
//! job's scene (the plan check's bodies: the model's, the tool's, the block, the floor and the
//! job config's `[cell]`).

use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::app::{ApproachCheck, DEFAULT_APPROACH_LIFT_MM};
use deburr::config::JobConfig;
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use deburr::offline::{self, DEFAULT_CLEARANCE_MM};

/// Options of the approach's collision check.
#[derive(Args, Clone, Debug)]
pub struct ApproachArgs {
    /// Clearance margin of the robot link's approach, millimetres: an approach in which two
    /// bodies come closer than this is not taken (refused when no route is clear).
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_CLEARANCE_MM, allow_negative_numbers = true)]
    pub clearance_mm: f64,
    /// The approach's via position: the job's first row lifted this far along the block's
    /// normal, millimetres (the approach goes there, then down onto the first row).
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_APPROACH_LIFT_MM, allow_negative_numbers = true)]
    pub approach_lift_mm: f64,
}

impl ApproachArgs {
    /// The check of the approach to `job` on `model` in the cell of `cfg`; refuses a margin or
    /// a lift it cannot use, naming the flag.
    pub fn check(
        &self,
        cfg: &JobConfig,
        model: &RobotModel,
        job: &JobSpec,
    ) -> Result<ApproachCheck> {
        if !(self.clearance_mm.is_finite() && self.clearance_mm >= 0.0) {
            bail!(
                "--clearance-mm {}: the clearance margin must be a finite number of millimetres, 0 or more (default {DEFAULT_CLEARANCE_MM})",
                self.clearance_mm
            );
        }
        if !(self.approach_lift_mm.is_finite() && (1.0..=500.0).contains(&self.approach_lift_mm)) {
            bail!(
                "--approach-lift-mm {}: accepted a number of millimetres from 1 to 500 (default {DEFAULT_APPROACH_LIFT_MM})",
                self.approach_lift_mm
            );
        }
        let scene = offline::scene_for(model, cfg.robot.as_deref(), &job.path, &cfg.cell)
            .context("cannot build the collision bodies for the approach's check")?;
        Ok(ApproachCheck {
            scene,
            clearance_m: self.clearance_mm * 1e-3,
            lift_m: self.approach_lift_mm * 1e-3,
            block_centre: job.path.centre,
        })
    }
}
