//! `deburr reach-map`: where the block can stand. Plans the job at every block centre of a grid
//! and says, for each, whether it plans, why not, and how close to the limits it runs.

use super::common::PlanArgs;
use anyhow::{Context, Result};
use clap::Args;
use deburr::offline::{reach_map, GridAxis};
use deburr::report::plot::{render, ReachMapPlot};
use std::path::PathBuf;
use std::process::ExitCode;

/// Options of `deburr reach-map`.
#[derive(Args)]
pub struct ReachMapCmd {
    #[command(flatten)]
    plan: PlanArgs,
    /// The block centres' x values, metres, as START:END:STEP (or one value).
    #[arg(long, value_name = "A:B:STEP", value_parser = GridAxis::parse, allow_negative_numbers = true)]
    x: GridAxis,
    /// The block centres' y values, metres, as START:END:STEP (or one value).
    #[arg(long, value_name = "A:B:STEP", value_parser = GridAxis::parse, allow_negative_numbers = true)]
    y: GridAxis,
    /// The block centres' z values, metres, as START:END:STEP (or one value).
    #[arg(long, value_name = "A:B:STEP", value_parser = GridAxis::parse, allow_negative_numbers = true)]
    z: GridAxis,
    /// Also write the map as JSON.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Also draw the map, one panel per z (PNG or SVG by the extension).
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

impl ReachMapCmd {
    /// Plans every grid point and prints the map; exit 0 whatever the points' verdicts.
    pub fn run(self) -> Result<ExitCode> {
        let (model, job) = self.plan.resolve()?;
        let axes = [self.x, self.y, self.z];
        let map = reach_map(&model, &job, axes, |done, total| {
            if done % 10 == 0 || done == total {
                eprint!("\r{done}/{total} block centres planned");
            }
        })?;
        eprintln!();
        print!("{}", map.text());
        if let Some(path) = &self.report {
            let json = serde_json::to_string_pretty(&map).expect("map serialises");
            std::fs::write(path, json + "\n")
                .with_context(|| format!("cannot write report {}", path.display()))?;
        }
        if let Some(path) = &self.plot {
            let half = |a: &GridAxis| if a.end > a.start { a.step / 2.0 } else { 0.05 };
            let picture = ReachMapPlot {
                robot: map.robot.clone(),
                task: map.task.clone(),
                points: map
                    .points
                    .iter()
                    .map(|p| (p.centre, p.plans.then_some(p.worst_ratio.unwrap_or(1.0))))
                    .collect(),
                half_step: [half(&self.x), half(&self.y)],
            };
            let panels = map
                .points
                .iter()
                .map(|p| p.centre[2].to_bits())
                .collect::<std::collections::BTreeSet<_>>()
                .len() as u32;
            render(&picture, path, (420 * panels.max(2), 520))?;
            println!("map drawn to {}", path.display());
        }
        Ok(ExitCode::SUCCESS)
    }
}
