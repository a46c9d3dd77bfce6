//! `deburr feed PCT`: the operator's feed override for a running controller, as on a teach
//! pendant: publishes PCT (1-100 % of the plan's speed) on `<ns>/feed`; the controller ramps
//! its commanded motion to it within the joints' limits and lists the change in its report.

use anyhow::{bail, Result};
use clap::Args;
use deburr::config::{JobConfig, StreamOverrides};
use deburr_ipc::{build_config, create_node, open_feed_service, Role};
use std::path::PathBuf;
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
    /// iceoryx2 service namespace of the controller [default: deburr/m16ib].
    #[arg(long, value_name = "NAME")]
    service: Option<String>,
    /// iceoryx2 config file [default: iceoryx2's built-in defaults].
    #[arg(long, value_name = "FILE")]
    iox_config: Option<PathBuf>,
    /// Job config TOML file: its `[stream]` table's service and iceoryx2 config (the flags
    /// override it).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

impl FeedCmd {
    /// Sends the override; exit 1 if no controller listens.
    pub fn run(self) -> Result<ExitCode> {
        let cfg = JobConfig::load(self.config.as_deref())?;
        let mut stream = cfg.stream.clone();
        stream.apply(&StreamOverrides {
            service: self.service.clone(),
            iox_config: self.iox_config.clone(),
            ..StreamOverrides::default()
        })?;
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
