//! Options shared by the streaming subcommands: the service namespace, lookahead, iceoryx2
//! config, and the controller's own options.

use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::report::hgrm::percentile_distribution;
use deburr::report::stream::{ControllerReport, ReporterTotals};
use deburr::stream::controller::ControllerOptions;
use deburr::stream::rt::RtRequest;
use deburr::trj;
use deburr_ipc::{Namespace, DEFAULT_LOOKAHEAD, DEFAULT_NAMESPACE, MAX_LOOKAHEAD};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where the two processes meet.
#[derive(Args, Clone, Debug)]
pub struct ServiceArgs {
    /// iceoryx2 service namespace shared by planner and controller.
    #[arg(long, value_name = "NAME", default_value = DEFAULT_NAMESPACE)]
    pub service: String,
    /// Setpoints the planner may run ahead: the controller's buffer (64 = 2.56 s at 40 ms).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_LOOKAHEAD)]
    pub lookahead: usize,
    /// iceoryx2 config file used by both processes [default: iceoryx2's built-in defaults].
    #[arg(long, value_name = "FILE")]
    pub iox_config: Option<PathBuf>,
}

impl ServiceArgs {
    /// The checked namespace and lookahead.
    pub fn resolve(&self) -> Result<(Namespace, usize)> {
        let ns = Namespace::new(&self.service).context("--service")?;
        if self.lookahead == 0 || self.lookahead > MAX_LOOKAHEAD {
            bail!(
                "--lookahead {}: accepted 1 to {MAX_LOOKAHEAD} setpoints",
                self.lookahead
            );
        }
        Ok((ns, self.lookahead))
    }
}

/// The controller's options (shared by `controller`, `demo` and `soak`).
#[derive(Args, Clone, Debug)]
pub struct ControllerArgs {
    /// Tick period in milliseconds (fractions allowed, e.g. 0.5).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 40.0,
        allow_negative_numbers = true
    )]
    pub period_ms: f64,
    /// Write the JSON report here.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Write every consumed setpoint's angles here (.trj, header dt = the period).
    #[arg(long, value_name = "FILE.trj")]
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
    /// The tick period, checked.
    pub fn period(&self) -> Result<Duration> {
        if !(self.period_ms.is_finite() && self.period_ms >= 0.1 && self.period_ms <= 10_000.0) {
            bail!(
                "--period-ms {}: accepted 0.1 to 10000 milliseconds",
                self.period_ms
            );
        }
        Ok(Duration::from_secs_f64(self.period_ms / 1000.0))
    }

    /// The controller options; steps are checked against the speed limits over `speed_check`.
    pub fn options(
        &self,
        service: &ServiceArgs,
        speed_check: Option<Duration>,
    ) -> Result<ControllerOptions> {
        let (namespace, lookahead) = service.resolve()?;
        let period = self.period()?;
        if !(self.idle_timeout_s.is_finite() && self.idle_timeout_s > 0.0) {
            bail!(
                "--idle-timeout-s {}: accepted a number of seconds above 0",
                self.idle_timeout_s
            );
        }
        if self.rt && !(1..=99).contains(&self.rt_priority) {
            bail!("--rt-priority {}: accepted 1 to 99", self.rt_priority);
        }
        Ok(ControllerOptions {
            namespace,
            lookahead,
            period,
            speed_check_period: speed_check.unwrap_or(period),
            idle_timeout: Duration::from_secs_f64(self.idle_timeout_s),
            rt: self.rt.then_some(RtRequest {
                priority: self.rt_priority,
                cpu: self.rt_cpu,
            }),
            iox_config: service.iox_config.clone(),
        })
    }

    /// Prints the final table and writes the report, the record and the .hgrm files.
    pub fn write_outputs(&self, report: &ControllerReport, totals: &ReporterTotals) -> Result<()> {
        for line in &report.rt {
            eprintln!("rt: {line}");
        }
        print!("{}", report.table());
        if let Some(path) = &self.report {
            let json = serde_json::to_string_pretty(report).expect("report serialises");
            write_atomically(path, json.as_bytes())?;
        }
        if let Some(path) = &self.record {
            trj::write_file(path, report.period_ns as f64 / 1e9, &totals.rows)?;
        }
        if let Some(dir) = &self.hgrm_dir {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            for (name, h) in [
                ("solve_ns", &totals.solve),
                ("tick_lateness_ns", &totals.lateness),
                ("age_ns", &totals.age),
            ] {
                let path = dir.join(format!("{name}.hgrm"));
                write_atomically(&path, percentile_distribution(h.histogram()).as_bytes())?;
            }
        }
        Ok(())
    }
}

/// Writes `bytes` to `path` through a `.partial` file, so a file that exists is complete.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let partial = trj::partial_path(path);
    std::fs::write(&partial, bytes).with_context(|| {
        format!(
            "cannot write {} (through {})",
            path.display(),
            partial.display()
        )
    })?;
    std::fs::rename(&partial, path).with_context(|| format!("cannot write {}", path.display()))
}
