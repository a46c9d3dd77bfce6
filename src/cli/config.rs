//! `deburr config`: writes the commented default job config, or checks a config file and says
//! which job it describes.

use anyhow::{Context, Result};
use clap::Args;
use deburr::config::JobConfig;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Options of `deburr config`.
#[derive(Args)]
#[command(group = clap::ArgGroup::new("action").required(true).args(["print_default", "check"]))]
pub struct ConfigCmd {
    /// Write the default job config, every key commented (what it is, unit, accepted values).
    #[arg(long)]
    print_default: bool,
    /// With --print-default: set `[stream] iox_config` to FILE in the printed config (relative
    /// paths are taken from the config file's folder).
    #[arg(long, value_name = "FILE", requires = "print_default")]
    iox_config: Option<PathBuf>,
    /// With --print-default: write to FILE instead of stdout.
    #[arg(short, long, value_name = "FILE", requires = "print_default")]
    out: Option<PathBuf>,
    /// Read FILE, check every value and the robot model, and print the job it describes.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
}

impl ConfigCmd {
    /// Prints the default, or checks a file (exit 1 on the first error, which names the key).
    pub fn run(self) -> Result<ExitCode> {
        if let Some(path) = &self.check {
            let cfg = JobConfig::from_file(path)?;
            let model = cfg.robot_model()?;
            let job = super::common::job_for_model(cfg.job_spec(), &model);
            println!("{}: ok", path.display());
            println!(
                "  robot        {} ({})",
                model.name,
                cfg.robot
                    .as_ref()
                    .map_or("built in".to_string(), |p| p.display().to_string())
            );
            println!(
                "  job          {} setpoints ({} turns of {}), dt {} s, task {}, profile {}, timing {}",
                job.path.rows(),
                job.path.turns,
                job.path.turn_rows_words(),
                job.dt,
                cfg.task,
                cfg.profile,
                cfg.timing
            );
            println!(
                "  stream       period {} ms, lookahead {}, service {}, iceoryx2 config {}",
                cfg.stream.period_ms,
                cfg.stream.lookahead,
                cfg.stream.service,
                cfg.stream
                    .iox_config
                    .as_ref()
                    .map_or("built-in defaults".to_string(), |p| p.display().to_string())
            );
            println!("  fingerprint  {:016x}", job.fingerprint(&model));
            return Ok(ExitCode::SUCCESS);
        }
        let cfg = JobConfig {
            stream: deburr::config::StreamConfig {
                iox_config: self.iox_config.clone(),
                ..Default::default()
            },
            ..JobConfig::default()
        };
        let text = cfg.to_commented_toml();
        match &self.out {
            Some(path) => std::fs::write(path, &text)
                .with_context(|| format!("cannot write {}", path.display()))?,
            None => {
                let mut stdout = std::io::stdout().lock();
                stdout
                    .write_all(text.as_bytes())
                    .and_then(|()| stdout.flush())
                    .context("cannot write to stdout")?;
            }
        }
        Ok(ExitCode::SUCCESS)
    }
}
