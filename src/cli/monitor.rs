//! `deburr monitor`: the live view of a running controller for Foxglove (Open connection ->
//! Foxglove WebSocket -> ws://HOST:8765), with the operator's feed override from the view
//! (docs/monitor.md).

use super::stream_args::ObserverArgs;
use anyhow::Result;
use clap::Args;
use deburr::app::{run_monitor, MonitorOptions, DEFAULT_LISTEN, FEED_TOPIC};
use std::io::Write;
use std::net::SocketAddr;
use std::process::ExitCode;

/// Options of `deburr monitor`.
#[derive(Args)]
pub struct MonitorCmd {
    /// Address and port of the Foxglove WebSocket server (port 0 picks a free one; 0.0.0.0
    /// serves viewers on other hosts).
    #[arg(long, value_name = "ADDR:PORT", default_value = DEFAULT_LISTEN)]
    listen: SocketAddr,
    #[command(flatten)]
    observer: ObserverArgs,
}

impl MonitorCmd {
    /// Serves the live view until SIGINT or SIGTERM.
    pub fn run(self) -> Result<ExitCode> {
        let (cfg, stream) = self.observer.resolve()?;
        let options = MonitorOptions {
            listen: self.listen,
            namespace: stream.namespace()?,
            iox_config: stream.iox_config.clone(),
            model: cfg.robot_model()?,
            block: Some(cfg.job_spec().path),
        };
        let summary = run_monitor(&options, |addr| {
            println!(
                "monitor: listening on ws://{addr} (Foxglove WebSocket; controller {}; feed override on {FEED_TOPIC})",
                options.namespace
            );
            let _ = std::io::stdout().flush();
        })?;
        eprintln!(
            "monitor: stopped after {} ticks and {} feedbacks; {} feed overrides sent, {} viewer messages refused",
            summary.ticks, summary.feedbacks, summary.feed_sent, summary.refused
        );
        Ok(ExitCode::SUCCESS)
    }
}
