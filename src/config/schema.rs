//! What a job config is: its types, defaults, accepted keys and the checks of every value, each
//! refusal an [`InvalidValue`] naming its dotted key (or, for a command-line override, its flag).

use crate::job::BlockPath;
use crate::job::InvalidValue;
use crate::job::Timing;
use crate::job::{JobSpec, Profile};
use crate::kinematics::{ReachConfig, TaskMode};
use deburr_ipc::{Namespace, DEFAULT_LOOKAHEAD, DEFAULT_NAMESPACE, MAX_LOOKAHEAD};
use std::fmt;
use std::path::PathBuf;
use std::time::Duration;

/// Default controller period in milliseconds.
pub const DEFAULT_PERIOD_MS: f64 = 40.0;
/// Shortest accepted controller period in milliseconds.
pub const MIN_PERIOD_MS: f64 = 0.1;
/// Longest accepted controller period in milliseconds (ten seconds).
pub const MAX_PERIOD_MS: f64 = 10_000.0;

/// The keys of the top level, in the order they are written.
pub(super) const TOP_KEYS: [&str; 9] = [
    "robot",
    "dt",
    "task",
    "profile",
    "timing",
    "path",
    "stream",
    "robot_link",
    "cell",
];
/// The keys of the `[path]` table.
pub(super) const PATH_KEYS: [&str; 7] = [
    "centre",
    "radius",
    "half_width",
    "spin_reference",
    "points_per_edge",
    "turns",
    "feed_mm_s",
];
/// The keys of the `[stream]` table.
pub(super) const STREAM_KEYS: [&str; 4] = ["period_ms", "lookahead", "service", "iox_config"];
/// The keys of the `[robot_link]` table.
pub(super) const ROBOT_LINK_KEYS: [&str; 4] = [
    "address",
    "start_move",
    "approach_speed_pct",
    "max_approach_deg",
];
/// `stmo://ADDR` parsed as the link parses it.
pub use crate::link::client::parse_robot_link as parse_stmo_address;
/// The only port FANUC's Stream Motion (and fanuc_ucl's client) uses: the link's.
pub use crate::link::client::STMO_PORT as STREAM_MOTION_PORT;

/// A whole job config: everything `deburr plan|planner|controller|demo|soak` need to agree on.
#[derive(Clone, Debug, PartialEq)]
pub struct JobConfig {
    /// Robot model TOML file (already resolved against the config file's folder); `None` is the
    /// built-in FANUC M-16iB.
    pub robot: Option<PathBuf>,
    /// The block geometry and the path's sampling.
    pub path: BlockPath,
    /// Time between setpoints of the plan, in seconds (the `.trj` header).
    pub dt: f64,
    /// The reach step's twist projector.
    pub task: TaskMode,
    /// Exact, or the 2006 program's seed profile.
    pub profile: Profile,
    /// How the rows are timed along each edge (smooth or uniform).
    pub timing: Timing,
    /// How the setpoint stream runs.
    pub stream: StreamConfig,
    /// The robot the controller streams to, if any.
    pub robot_link: RobotLinkConfig,
    /// The cell's floor and obstacles (`[cell]`), for the collision check.
    pub cell: crate::geometry::CellConfig,
}

/// The `[robot_link]` table: the FANUC robot the controller streams to over Stream Motion
/// (J519). The command line's `--robot-link`, `--start-move`, `--approach-speed` and
/// `--max-approach-deg` override it.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotLinkConfig {
    /// `stmo://ADDR` (an IP address, port 60015 only); `None`: no robot.
    pub address: Option<String>,
    /// The robot's `$STMO.$START_MOVE`, 1 to 10.
    pub start_move: u8,
    /// The approach's speed, percent of the limits, above 0 and up to 100.
    pub approach_speed_pct: f64,
    /// Refuse to approach from farther than this (degrees per joint); `None`: no limit.
    pub max_approach_deg: Option<f64>,
}

impl Default for RobotLinkConfig {
    fn default() -> Self {
        RobotLinkConfig {
            address: None,
            start_move: 1,
            approach_speed_pct: 10.0,
            max_approach_deg: None,
        }
    }
}

impl RobotLinkConfig {
    /// Checks every value; the error names the key (`robot_link.start_move`, ...).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if let Some(a) = &self.address {
            parse_stmo_address(a)
                .map_err(|why| InvalidValue::new("robot_link.address", format!("{a:?}"), why))?;
        }
        if !(1..=10).contains(&self.start_move) {
            return Err(InvalidValue::new(
                "robot_link.start_move",
                self.start_move,
                "must be the robot's $STMO.$START_MOVE, a whole number from 1 to 10",
            ));
        }
        let v = self.approach_speed_pct;
        if !(v.is_finite() && v > 0.0 && v <= 100.0) {
            return Err(InvalidValue::new(
                "robot_link.approach_speed_pct",
                v,
                "must be a percentage of the limits above 0 and up to 100",
            ));
        }
        if let Some(d) = self.max_approach_deg {
            if !(d.is_finite() && d >= 0.0) {
                return Err(InvalidValue::new(
                    "robot_link.max_approach_deg",
                    d,
                    "must be a number of degrees of 0 or more, or left out (no limit)",
                ));
            }
        }
        Ok(())
    }
}

/// The `[stream]` table: how the planner and the controller talk over iceoryx2.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamConfig {
    /// Controller period: one setpoint per tick, in milliseconds.
    pub period_ms: f64,
    /// Setpoints the planner may run ahead: the controller's buffer capacity.
    pub lookahead: usize,
    /// Service namespace (`<service>/setpoints`, `<service>/feedback`).
    pub service: String,
    /// iceoryx2 config file (already resolved against the config file's folder); `None` is
    /// iceoryx2's built-in defaults.
    pub iox_config: Option<PathBuf>,
}

/// Command-line values that replace `[stream]` settings; `None` keeps the config's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamOverrides {
    /// `--period-ms`.
    pub period_ms: Option<f64>,
    /// `--lookahead`.
    pub lookahead: Option<usize>,
    /// `--service`.
    pub service: Option<String>,
    /// `--iox-config` (relative to the working directory, as any command-line path).
    pub iox_config: Option<PathBuf>,
}

/// Why a job config was rejected: where (file, line, column), which key, what is accepted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ConfigError {
    /// The config file, or `job config` for a value set in code.
    pub origin: String,
    /// 1-based line of the offending key or value, when known.
    pub line: Option<usize>,
    /// 1-based column (in characters) of the offending key or value, when known.
    pub column: Option<usize>,
    /// The offending key, dotted (`path.radius`, `stream.period_ms`); `None` for a TOML syntax
    /// error outside any `key = value` line.
    pub key: Option<String>,
    /// What is wrong and what would be accepted; it names the key.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        write!(f, ": {}", self.message)
    }
}

impl ConfigError {
    /// A refused value of `origin`, at no known line.
    pub(super) fn of(origin: &str, e: InvalidValue) -> ConfigError {
        ConfigError {
            origin: origin.to_string(),
            line: None,
            column: None,
            key: Some(e.key.to_string()),
            message: e.to_string(),
        }
    }
}

impl From<InvalidValue> for ConfigError {
    /// A refused value set in code (no file, no line).
    fn from(e: InvalidValue) -> ConfigError {
        ConfigError::of("job config", e)
    }
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            period_ms: DEFAULT_PERIOD_MS,
            lookahead: DEFAULT_LOOKAHEAD,
            service: DEFAULT_NAMESPACE.to_string(),
            iox_config: None,
        }
    }
}

impl Default for JobConfig {
    fn default() -> Self {
        let job = JobSpec::default();
        JobConfig {
            robot: None,
            path: job.path,
            dt: job.dt,
            task: job.reach.task,
            profile: job.profile,
            timing: job.timing,
            stream: StreamConfig::default(),
            robot_link: RobotLinkConfig::default(),
            cell: Default::default(),
        }
    }
}

impl StreamConfig {
    /// The controller period as a `Duration` (rounded to whole nanoseconds).
    pub fn period(&self) -> Duration {
        Duration::from_nanos((self.period_ms * 1e6).round() as u64)
    }

    /// The controller period in nanoseconds.
    pub fn period_ns(&self) -> u64 {
        self.period().as_nanos() as u64
    }

    /// The validated service namespace.
    pub fn namespace(&self) -> Result<Namespace, InvalidValue> {
        Namespace::new(&self.service).map_err(|e| {
            InvalidValue::new(
                "stream.service",
                format!("{:?}", self.service),
                e.to_string(),
            )
        })
    }

    /// Checks every value; the error names the key (`stream.period_ms`, ...).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.check_period()?;
        self.check_lookahead()?;
        self.namespace()?;
        self.check_iox_config()
    }

    /// Replaces the settings given on the command line and checks each of them; the error
    /// names the flag (`--period-ms 0: ...`).
    pub fn apply(&mut self, overrides: &StreamOverrides) -> Result<(), InvalidValue> {
        if let Some(v) = overrides.period_ms {
            self.period_ms = v;
            self.check_period().map_err(|e| e.for_flag("--period-ms"))?;
        }
        if let Some(v) = overrides.lookahead {
            self.lookahead = v;
            self.check_lookahead()
                .map_err(|e| e.for_flag("--lookahead"))?;
        }
        if let Some(v) = &overrides.service {
            self.service = v.clone();
            self.namespace().map_err(|e| e.for_flag("--service"))?;
        }
        if let Some(v) = &overrides.iox_config {
            self.iox_config = Some(v.clone());
            self.check_iox_config()
                .map_err(|e| e.for_flag("--iox-config"))?;
        }
        Ok(())
    }

    fn check_period(&self) -> Result<(), InvalidValue> {
        let v = self.period_ms;
        if !(v.is_finite() && (MIN_PERIOD_MS..=MAX_PERIOD_MS).contains(&v)) {
            return Err(InvalidValue::new(
                "stream.period_ms",
                v,
                format!("must be a number of milliseconds from {MIN_PERIOD_MS} to {MAX_PERIOD_MS}"),
            ));
        }
        Ok(())
    }

    fn check_lookahead(&self) -> Result<(), InvalidValue> {
        let v = self.lookahead;
        if v == 0 || v > MAX_LOOKAHEAD {
            return Err(InvalidValue::new(
                "stream.lookahead",
                v,
                format!("must be a whole number of setpoints from 1 to {MAX_LOOKAHEAD}"),
            ));
        }
        Ok(())
    }

    fn check_iox_config(&self) -> Result<(), InvalidValue> {
        if self
            .iox_config
            .as_ref()
            .is_some_and(|p| p.as_os_str().is_empty())
        {
            return Err(InvalidValue::new(
                "stream.iox_config",
                "\"\"",
                "must be a file path, or left out",
            ));
        }
        Ok(())
    }
}

impl JobConfig {
    /// The plan this config describes (reach gain, tolerances and the initial guess are the
    /// built-in ones).
    pub fn job_spec(&self) -> JobSpec {
        let defaults = JobSpec::default();
        JobSpec {
            path: self.path,
            dt: self.dt,
            reach: ReachConfig {
                task: self.task,
                ..defaults.reach
            },
            profile: self.profile,
            timing: self.timing,
            ..defaults
        }
    }

    /// Checks every value (the job through `JobSpec::validate`, then `[stream]` and
    /// `[robot_link]`); the error names the key (`path.radius`, `dt`, `stream.lookahead`, ...).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.job_spec().validate()?;
        self.stream.validate()?;
        self.robot_link.validate()
    }
}
