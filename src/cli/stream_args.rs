//! Options shared by the streaming subcommands: the service namespace, lookahead, iceoryx2
//! config, and the controller's own options.

use anyhow::{bail, Result};
use clap::Args;
use deburr::app::ControllerOutputs;
use deburr::config::{JobConfig, RobotLinkConfig, StreamConfig, StreamOverrides};
use deburr::job::JobSpec;
use deburr::kinematics::RobotModel;
use deburr::link::{parse_robot_link, LinkOptions};
use deburr::report::mcap::{is_mcap, Recorder, RecordingSubject};
use deburr::stream::ControllerOptions;
use deburr::stream::RtRequest;
use std::path::PathBuf;
use std::time::Duration;

/// Where the two processes meet. Each flag overrides the job config's `[stream]` table.
#[derive(Args, Clone, Debug)]
pub struct ServiceArgs {
    /// iceoryx2 service namespace shared by planner and controller [default: deburr/m16ib].
    #[arg(long, value_name = "NAME")]
    pub service: Option<String>,
    /// Setpoints the planner may run ahead: the controller's buffer [default: 64 = 2.56 s at 40 ms].
    #[arg(long, value_name = "N")]
    pub lookahead: Option<usize>,
    /// iceoryx2 config file used by both processes [default: iceoryx2's built-in defaults].
    #[arg(long, value_name = "FILE")]
    pub iox_config: Option<PathBuf>,
}

impl ServiceArgs {
    /// The `[stream]` settings: the job config's, with each flag given (and `period_ms`)
    /// replacing its value, checked. Precedence: flag > file > default.
    pub fn stream(&self, cfg: &JobConfig, period_ms: Option<f64>) -> Result<StreamConfig> {
        let mut stream = cfg.stream.clone();
        stream.apply(&StreamOverrides {
            period_ms,
            lookahead: self.lookahead,
            service: self.service.clone(),
            iox_config: self.iox_config.clone(),
        })?;
        Ok(stream)
    }
}

/// How a command beside a running controller finds it (shared by `feed` and `monitor`): the
/// controller's service and iceoryx2 config, each flag overriding the job config's `[stream]`.
#[derive(Args, Clone, Debug)]
pub struct ObserverArgs {
    /// iceoryx2 service namespace of the controller [default: deburr/m16ib].
    #[arg(long, value_name = "NAME")]
    pub service: Option<String>,
    /// iceoryx2 config file [default: iceoryx2's built-in defaults].
    #[arg(long, value_name = "FILE")]
    pub iox_config: Option<PathBuf>,
    /// Job config TOML file: its `[stream]` table's service and iceoryx2 config (the flags
    /// override it); `monitor` also draws its robot and block.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl ObserverArgs {
    /// The job config and its `[stream]` settings with the flags applied, checked.
    pub fn resolve(&self) -> Result<(JobConfig, StreamConfig)> {
        let cfg = JobConfig::load(self.config.as_deref())?;
        let mut stream = cfg.stream.clone();
        stream.apply(&StreamOverrides {
            service: self.service.clone(),
            iox_config: self.iox_config.clone(),
            ..StreamOverrides::default()
        })?;
        Ok((cfg, stream))
    }
}

/// The controller's options (shared by `controller`, `demo` and `soak`).
#[derive(Args, Clone, Debug)]
pub struct ControllerArgs {
    /// Tick period in milliseconds, fractions allowed [default: 40].
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    pub period_ms: Option<f64>,
    /// Write the JSON report here.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Write every consumed setpoint's angles here (.trj, header dt = the period); a name
    /// ending in .mcap records every tick instead, as an MCAP file Foxglove opens
    /// (docs/recording.md).
    #[arg(long, value_name = "FILE.trj|FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Write each histogram as an HdrHistogram percentile-distribution file (values in us).
    #[arg(long, value_name = "DIR")]
    pub hgrm_dir: Option<PathBuf>,
    /// Ask for SCHED_FIFO, mlockall and a CPU of its own for the tick thread.
    #[arg(long)]
    pub rt: bool,
    /// SCHED_FIFO priority with --rt (1-99).
    #[arg(
        long,
        value_name = "P",
        default_value_t = 80,
        allow_negative_numbers = true
    )]
    pub rt_priority: i32,
    /// CPU for the tick thread with --rt [default: the last CPU].
    #[arg(long, value_name = "N")]
    pub rt_cpu: Option<usize>,
    /// With --rt, wake this many µs before each deadline and spin on the clock to it (0-1000,
    /// under half the period): a late wake-up within it no longer makes the tick late, for up
    /// to that much busy CPU a tick [default: 0, sleep to the deadline].
    #[arg(long, value_name = "US", default_value_t = 0)]
    pub rt_spin_us: u32,
    /// Feed override to start at, % of the plan's speed (1-100); `deburr feed PCT` changes it
    /// while the controller runs.
    #[arg(long, value_name = "PCT", default_value_t = 100, value_parser = clap::value_parser!(u8).range(1..=100))]
    pub feed: u8,
    /// Write what the arm is told, one row per tick, here (.trj, header dt = the plan's period).
    #[arg(long, value_name = "FILE.trj")]
    pub record_commanded: Option<PathBuf>,
    /// Give up after this many seconds without a setpoint (waiting for the first, or holding).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        allow_negative_numbers = true
    )]
    pub idle_timeout_s: f64,
}

impl ControllerArgs {
    /// The controller options for `stream`; steps are checked against the speed limits over
    /// `speed_check` (default: the period).
    pub fn options_for(
        &self,
        stream: &StreamConfig,
        speed_check: Option<Duration>,
    ) -> Result<ControllerOptions> {
        if !(self.idle_timeout_s.is_finite() && self.idle_timeout_s > 0.0) {
            bail!(
                "--idle-timeout-s {}: accepted a number of seconds above 0",
                self.idle_timeout_s
            );
        }
        if self.rt && !(1..=99).contains(&self.rt_priority) {
            bail!("--rt-priority {}: accepted 1 to 99", self.rt_priority);
        }
        let period = stream.period();
        let spin = Duration::from_micros(u64::from(self.rt_spin_us));
        if self.rt_spin_us > 0 {
            if !self.rt {
                bail!(
                    "--rt-spin-us {}: accepted with --rt only (a tick without SCHED_FIFO can be \
                     preempted while it spins)",
                    self.rt_spin_us
                );
            }
            if self.rt_spin_us > 1000 || spin >= period / 2 {
                bail!(
                    "--rt-spin-us {}: accepted 0 to 1000 and under half the period ({} us)",
                    self.rt_spin_us,
                    (period / 2).as_micros()
                );
            }
        }
        Ok(ControllerOptions {
            namespace: stream.namespace()?,
            lookahead: stream.lookahead,
            period,
            speed_check_period: speed_check.unwrap_or(period),
            idle_timeout: Duration::from_secs_f64(self.idle_timeout_s),
            rt: self.rt.then_some(RtRequest {
                priority: self.rt_priority,
                cpu: self.rt_cpu,
                spin,
            }),
            iox_config: stream.iox_config.clone(),
            feed_percent: self.feed,
            keep_commanded: self.record_commanded.is_some(),
        })
    }

    /// The MCAP recorder of `--record FILE.mcap` for a run of `model` (the job streamed, when
    /// known), its file created now: an unwritable path fails here, before anything streams.
    pub fn recording(
        &self,
        model: &RobotModel,
        job: Option<&JobSpec>,
        options: &ControllerOptions,
    ) -> Result<Option<Recorder>> {
        let Some(path) = self.record.as_ref().filter(|p| is_mcap(p)) else {
            return Ok(None);
        };
        let subject = RecordingSubject {
            model,
            job,
            period_ns: u64::try_from(options.period.as_nanos()).unwrap_or(u64::MAX),
        };
        Ok(Some(Recorder::create(path, &subject).map_err(|e| {
            anyhow::anyhow!("--record {}: {e}", path.display())
        })?))
    }

    /// Where the run's report, record and .hgrm files go.
    pub fn outputs(&self) -> ControllerOutputs {
        ControllerOutputs {
            report: self.report.clone(),
            record: self.record.clone(),
            record_commanded: self.record_commanded.clone(),
            hgrm_dir: self.hgrm_dir.clone(),
        }
    }
}

/// The robot link's options (shared by `controller`, `demo` and `soak`).
#[derive(Args, Clone, Debug)]
pub struct LinkArgs {
    /// Stream the commanded motion to a FANUC robot over Stream Motion (J519, UDP port 60015):
    /// stmo://ADDR, e.g. stmo://192.168.0.10. Its cycle drives the controller's tick.
    #[arg(long, value_name = "stmo://ADDR")]
    pub robot_link: Option<String>,
    /// The robot controller's $STMO.$START_MOVE (1-10): commands it queues before it moves
    /// [default: 1].
    #[arg(long, value_name = "N")]
    pub start_move: Option<u8>,
    /// Speed of the approach to the job's first position, % of the (tighter) limits
    /// [default: 10].
    #[arg(long, value_name = "PCT", allow_negative_numbers = true)]
    pub approach_speed: Option<f64>,
    /// Refuse to approach when a joint is farther than this from the job's first position
    /// (controller degrees) [default: no limit].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub max_approach_deg: Option<f64>,
    /// SCHED_FIFO priority (1-99) for the link's threads (fanuc_ucl's I/O thread, the link
    /// thread, the tick) [default: the normal scheduler].
    #[arg(long, value_name = "P")]
    pub link_rt_priority: Option<u8>,
    #[command(flatten)]
    pub approach: super::approach_args::ApproachArgs,
}

impl LinkArgs {
    /// The `[robot_link]` settings: the job config's, with each flag given replacing its value.
    /// Precedence: flag > file > default.
    pub fn settings(&self, cfg: &JobConfig) -> RobotLinkConfig {
        let mut link = cfg.robot_link.clone();
        if let Some(a) = &self.robot_link {
            link.address = Some(a.clone());
        }
        if let Some(n) = self.start_move {
            link.start_move = n;
        }
        if let Some(p) = self.approach_speed {
            link.approach_speed_pct = p;
        }
        if let Some(d) = self.max_approach_deg {
            link.max_approach_deg = Some(d);
        }
        link
    }

    /// The link's options for `robot` (the address), checked by `RobotLink::connect`.
    pub fn options_for(&self, cfg: &JobConfig, robot: std::net::IpAddr) -> LinkOptions {
        let link = self.settings(cfg);
        LinkOptions {
            start_move: link.start_move,
            approach_pct: link.approach_speed_pct,
            max_approach_deg: link.max_approach_deg,
            rt_priority: self.link_rt_priority,
            ..LinkOptions::new(robot)
        }
    }

    /// The link's options, when `--robot-link` or the config's `robot_link.address` is given.
    pub fn options(&self, cfg: &JobConfig) -> Result<Option<LinkOptions>> {
        match &self.settings(cfg).address {
            None => Ok(None),
            Some(text) => {
                let ip = parse_robot_link(text).map_err(|e| match &self.robot_link {
                    Some(_) => anyhow::anyhow!("--robot-link {e}"),
                    None => anyhow::anyhow!("robot_link.address {e}"),
                })?;
                Ok(Some(self.options_for(cfg, ip)))
            }
        }
    }
}
