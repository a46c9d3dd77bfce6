//! `deburr feed PCT`: the operator's feed override for a running controller, as on a teach
//! pendant: publishes PCT (1-100 % of the plan's speed) on `<ns>/feed`; the controller ramps
//! its commanded motion to it within the joints' limits and lists the change in its report.

use super::stream_args::ObserverArgs;
use anyhow::{bail, Result};
use clap::Args;
use deburr_ipc::{build_config, create_node, open_feed_service, Role};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// How long `deburr feed` keeps its publisher after sending: the controller's reader (polling
/// every 10 ms) must connect to it while it lives to read the value.
const LINGER: Duration = Duration::from_millis(500);
/// How often it sends the value again meanwhile (the same value changes nothing).
const RESEND: Duration = Duration::from_millis(100);

/// Options of `deburr feed`.
#[derive(Args)]
pub struct FeedCmd {
    /// The feed, % of the plan's speed (1-100).
    #[arg(value_name = "PCT", value_parser = clap::value_parser!(u32).range(1..=100))]
    percent: u32,
    #[command(flatten)]
    observer: ObserverArgs,
}

impl FeedCmd {
    /// Sends the override; exit 1 if no controller listens.
    pub fn run(self) -> Result<ExitCode> {
        let (_, stream) = self.observer.resolve()?;
        let namespace = stream.namespace()?;
        let config = build_config(stream.iox_config.as_deref(), None)?;
        let node = create_node(&config, "deburr-feed")?;
        let publisher = open_feed_service(&node, &namespace, Role::Operator)?.publisher()?;
        let reached = publisher.send(self.percent)?;
        if reached == 0 {
            bail!(
                "no controller listens on {}: is `deburr controller --service {}` running (with the same iceoryx2 config and DEBURR_IOX_PREFIX)?",
                namespace.feed(),
                namespace.as_str()
            );
        }
        let since = Instant::now();
        while since.elapsed() < LINGER {
            std::thread::sleep(RESEND);
            publisher.send(self.percent)?;
        }
        println!(
            "feed {} % sent to the controller on {}; its report lists when the motion reached it",
            self.percent,
            namespace.feed()
        );
        Ok(ExitCode::SUCCESS)
    }
}
