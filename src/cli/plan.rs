//! `deburr plan`: solves the whole job offline, writes the .trj file and prints a summary.

use super::collision_args::CollisionArgs;
use super::common::PlanArgs;
use anyhow::{Context, Result};
use clap::Args;
use deburr::offline;
use deburr::report::mcap::record_plan;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Options of `deburr plan`.
#[derive(Args)]
pub struct PlanCmd {
    #[command(flatten)]
    plan: PlanArgs,
    /// The trajectory file to write.
    #[arg(long, value_name = "FILE.trj", default_value = "full_path.trj")]
    out: PathBuf,
    /// Also write the summary as JSON.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Also write the plan as an MCAP recording Foxglove opens: each row at its time, the arm,
    /// the block, the tool's trail (docs/recording.md).
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    #[command(flatten)]
    collision: CollisionArgs,
}

impl PlanCmd {
    /// Runs the planner over the job.
    pub fn run(self) -> Result<ExitCode> {
        self.collision.validate()?;
        let cfg = self.plan.resolve_config()?;
        // Before the feed law is timed at this step.
        deburr::offline::check_dt_in_header(cfg.dt)?;
        let (model, job) = self.plan.resolve()?;
        let scene = self
            .collision
            .scene(&model, cfg.robot.as_deref(), &job.path, &cfg.cell)?;
        let recording = match &self.mcap {
            Some(path) => Some(
                record_plan(path, &model, &job)
                    .map_err(|e| anyhow::anyhow!("--mcap {}: {e}", path.display()))?,
            ),
            None => None,
        };
        let bar = ProgressBar::new(job.path.rows());
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} rows {elapsed_precise} eta {eta}")
                .expect("static progress template"),
        );
        let plan = offline::plan(&model, job, |row| bar.set_position(row))?;
        bar.finish_and_clear();
        plan.write(&self.out)?;
        let mut report = plan.report(&model, &job, &self.out);
        let clearance = self.collision.check_in(&scene, &plan.rows, plan.dt);
        print!("{}{}", report.text(), clearance.text());
        let collides = clearance.violations();
        report.clearance = Some(clearance);
        if let (Some(recording), Some(path)) = (recording, &self.mcap) {
            let json = serde_json::to_value(&report).expect("report serialises");
            recording.finish(&model, &job, &plan.rows, &json)?;
            println!("recording           {}", path.display());
        }
        if let Some(path) = &self.report {
            let json = serde_json::to_string_pretty(&report).expect("report serialises");
            std::fs::write(path, json + "\n")
                .with_context(|| format!("cannot write report {}", path.display()))?;
        }
        plan.verdict(&report)?;
        if let Some(collides) = collides {
            eprintln!(
                "error: {collides}; {} is written but must not be run",
                self.out.display()
            );
            return Ok(ExitCode::FAILURE);
        }
        Ok(ExitCode::SUCCESS)
    }
}
