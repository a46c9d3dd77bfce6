//! The job config file (TOML): which robot, which path, which reach task and profile, and how the
//! setpoint stream runs (`[stream]`: period, lookahead, service, iceoryx2 config). Owns parsing
//! with errors that name the file, line and key, the commented default that `deburr config
//! --print-default` writes, and the command-line overrides of the stream settings.
//!
//! Precedence everywhere: a command-line flag > the config file > the built-in default.
//!
//! ```
//! use deburr::job::JobConfig;
//! let cfg = JobConfig::load(None).unwrap(); // no --config: the built-in defaults
//! assert_eq!(cfg.job_spec(), deburr::job::JobSpec::default());
//! assert_eq!(cfg.stream.period_ms, 40.0);
//! let text = cfg.to_commented_toml();
//! let back = JobConfig::from_toml_str(&text, "job.toml".as_ref()).unwrap();
//! assert_eq!(back, cfg);
//! ```

use super::path::{BlockPath, PathError};
use super::planner::{JobSpec, Profile};
use crate::kinematics::{ReachConfig, RobotModel, TaskMode};
use deburr_ipc::{Namespace, DEFAULT_LOOKAHEAD, DEFAULT_NAMESPACE, MAX_LOOKAHEAD};
use serde::Deserialize;
use std::collections::HashMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Duration;
use toml::{Spanned, Value};

/// Default controller period in milliseconds.
pub const DEFAULT_PERIOD_MS: f64 = 40.0;
/// Shortest accepted controller period in milliseconds.
pub const MIN_PERIOD_MS: f64 = 0.1;
/// Longest accepted controller period in milliseconds (ten seconds).
pub const MAX_PERIOD_MS: f64 = 10_000.0;

/// The task-mode names accepted in the file and on the command line, in `TaskMode` order.
pub const TASK_NAMES: [&str; 4] = ["full", "free-spin", "free-plunge", "free-spin-and-plunge"];
/// The profile names accepted in the file and on the command line.
pub const PROFILE_NAMES: [&str; 2] = ["exact", "seed"];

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
    /// How the setpoint stream runs.
    pub stream: StreamConfig,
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
    /// The config file, or `the command line` for an override, or `job config` for a value
    /// set in code.
    pub origin: String,
    /// 1-based line of the offending key or value, when known.
    pub line: Option<usize>,
    /// 1-based column (in characters) of the offending key or value, when known.
    pub column: Option<usize>,
    /// The offending key, dotted (`path.radius`, `stream.period_ms`) or the flag
    /// (`--period-ms`); `None` for a TOML syntax error.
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
            stream: StreamConfig::default(),
        }
    }
}

/// The name of a task mode in the file and on the command line.
pub fn task_name(task: TaskMode) -> &'static str {
    match task {
        TaskMode::Full => TASK_NAMES[0],
        TaskMode::FreeSpin => TASK_NAMES[1],
        TaskMode::FreePlunge => TASK_NAMES[2],
        TaskMode::FreeSpinAndPlunge => TASK_NAMES[3],
    }
}

/// The task mode called `name` (one of [`TASK_NAMES`]).
pub fn parse_task(name: &str) -> Option<TaskMode> {
    match name {
        "full" => Some(TaskMode::Full),
        "free-spin" => Some(TaskMode::FreeSpin),
        "free-plunge" => Some(TaskMode::FreePlunge),
        "free-spin-and-plunge" => Some(TaskMode::FreeSpinAndPlunge),
        _ => None,
    }
}

/// The name of a profile in the file and on the command line.
pub fn profile_name(profile: Profile) -> &'static str {
    match profile {
        Profile::Exact => PROFILE_NAMES[0],
        Profile::Seed => PROFILE_NAMES[1],
    }
}

/// The profile called `name` (one of [`PROFILE_NAMES`]).
pub fn parse_profile(name: &str) -> Option<Profile> {
    match name {
        "exact" => Some(Profile::Exact),
        "seed" => Some(Profile::Seed),
        _ => None,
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
    pub fn namespace(&self) -> Result<Namespace, ConfigError> {
        Namespace::new(&self.service).map_err(|e| {
            ConfigError::code(
                "stream.service",
                format!("stream.service = {:?}: {e}", self.service),
            )
        })
    }

    /// Checks every value; the error names the key (`stream.period_ms`, ...).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_stream_value("stream.period_ms", self, Which::Period)?;
        check_stream_value("stream.lookahead", self, Which::Lookahead)?;
        check_stream_value("stream.service", self, Which::Service)?;
        check_stream_value("stream.iox_config", self, Which::IoxConfig)?;
        Ok(())
    }

    /// Replaces the settings given on the command line and checks each of them; the error
    /// names the flag (`--period-ms 0: ...`).
    pub fn apply(&mut self, overrides: &StreamOverrides) -> Result<(), ConfigError> {
        let flag_err = |e: ConfigError, flag: &str, value: String| ConfigError {
            origin: "the command line".into(),
            line: None,
            column: None,
            key: Some(flag.to_string()),
            message: format!(
                "{flag} {value}: {}",
                e.message.split_once(": ").map_or(&*e.message, |(_, m)| m)
            ),
        };
        if let Some(v) = overrides.period_ms {
            self.period_ms = v;
            check_stream_value("", self, Which::Period)
                .map_err(|e| flag_err(e, "--period-ms", v.to_string()))?;
        }
        if let Some(v) = overrides.lookahead {
            self.lookahead = v;
            check_stream_value("", self, Which::Lookahead)
                .map_err(|e| flag_err(e, "--lookahead", v.to_string()))?;
        }
        if let Some(v) = &overrides.service {
            self.service = v.clone();
            check_stream_value("", self, Which::Service)
                .map_err(|e| flag_err(e, "--service", format!("{v:?}")))?;
        }
        if let Some(v) = &overrides.iox_config {
            self.iox_config = Some(v.clone());
            check_stream_value("", self, Which::IoxConfig)
                .map_err(|e| flag_err(e, "--iox-config", v.display().to_string()))?;
        }
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Which {
    Period,
    Lookahead,
    Service,
    IoxConfig,
}

fn check_stream_value(key: &str, s: &StreamConfig, which: Which) -> Result<(), ConfigError> {
    let bad = |message: String| Err(ConfigError::code(key, message));
    match which {
        Which::Period => {
            let v = s.period_ms;
            if !(v.is_finite() && (MIN_PERIOD_MS..=MAX_PERIOD_MS).contains(&v)) {
                return bad(format!(
                    "{key} = {v}: must be a number of milliseconds from {MIN_PERIOD_MS} to {MAX_PERIOD_MS}"
                ));
            }
        }
        Which::Lookahead => {
            let v = s.lookahead;
            if v == 0 || v > MAX_LOOKAHEAD {
                return bad(format!(
                    "{key} = {v}: must be a whole number of setpoints from 1 to {MAX_LOOKAHEAD}"
                ));
            }
        }
        Which::Service => {
            if let Err(e) = Namespace::new(&s.service) {
                return bad(format!("{key} = {:?}: {e}", s.service));
            }
        }
        Which::IoxConfig => {
            if s.iox_config
                .as_ref()
                .is_some_and(|p| p.as_os_str().is_empty())
            {
                return bad(format!("{key} = \"\": must be a file path, or left out"));
            }
        }
    }
    Ok(())
}

impl ConfigError {
    /// An error about a value set in code (no file, no line).
    fn code(key: &str, message: String) -> ConfigError {
        ConfigError {
            origin: "job config".into(),
            line: None,
            column: None,
            key: (!key.is_empty()).then(|| key.to_string()),
            message,
        }
    }
}

impl JobConfig {
    /// The config of `--config FILE` if given, else the built-in default: the one call every
    /// subcommand makes before applying its command-line overrides.
    pub fn load(path: Option<&Path>) -> Result<JobConfig, ConfigError> {
        match path {
            Some(path) => JobConfig::from_file(path),
            None => Ok(JobConfig::default()),
        }
    }

    /// Reads and checks a config file; relative paths in it are resolved against its folder,
    /// and the files they name must exist.
    pub fn from_file(path: &Path) -> Result<JobConfig, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            origin: origin.clone(),
            line: None,
            column: None,
            key: None,
            message: format!("cannot read the job config: {e}"),
        })?;
        let cfg = JobConfig::from_toml_str(&text, path)?;
        let missing = |key: &str, file: &Path| {
            ConfigError {
            origin: origin.clone(),
            line: None,
            column: None,
            key: Some(key.to_string()),
            message: format!(
                "{key}: {} is not a readable file (relative paths are taken from the config file's folder)",
                file.display()
            ),
        }
        };
        if let Some(robot) = &cfg.robot {
            if !robot.is_file() {
                return Err(missing("robot", robot));
            }
        }
        if let Some(iox) = &cfg.stream.iox_config {
            if !iox.is_file() {
                return Err(missing("stream.iox_config", iox));
            }
        }
        Ok(cfg)
    }

    /// Parses and checks config text; `origin` is the file it came from, named in errors and
    /// used to resolve relative paths (against its folder). Reads no file.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<JobConfig, ConfigError> {
        Parser {
            text,
            origin: origin.display().to_string(),
            folder: origin.parent().unwrap_or(Path::new("")).to_path_buf(),
            spans: HashMap::new(),
        }
        .parse()
    }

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
            ..defaults
        }
    }

    /// Loads the robot model file, or the built-in M-16iB.
    pub fn robot_model(&self) -> Result<RobotModel, ConfigError> {
        let Some(path) = &self.robot else {
            return Ok(RobotModel::m16ib());
        };
        let origin = path.display().to_string();
        let err = |message: String| ConfigError {
            origin: origin.clone(),
            line: None,
            column: None,
            key: Some("robot".into()),
            message,
        };
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(format!("cannot read the robot model (key robot): {e}")))?;
        RobotModel::from_toml_str(&text, &origin).map_err(|e| err(e.to_string()))
    }

    /// Checks every value (the job through `JobSpec::validate`, then `[stream]`); the error
    /// names the key (`path.radius`, `dt`, `stream.lookahead`, ...).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.job_spec()
            .validate()
            .map_err(|e| ConfigError::code(&dotted(e.key), path_error_message(&e)))?;
        self.stream.validate()
    }

    /// The config as TOML, every key with a comment saying what it is, its unit and the
    /// accepted values; parses back to the same config. Unset optional paths (`robot`,
    /// `stream.iox_config`) are written commented out.
    pub fn to_commented_toml(&self) -> String {
        let f = |x: f64| Value::Float(x).to_string();
        let s = |x: &str| Value::String(x.to_string()).to_string();
        let v3 = |x: [f64; 3]| format!("[{}, {}, {}]", f(x[0]), f(x[1]), f(x[2]));
        let optional_path = |key: &str, value: &Option<PathBuf>, example: &str| match value {
            Some(p) => format!("{key} = {}", s(&p.to_string_lossy())),
            None => format!("# {key} = {}", s(example)),
        };
        let p = &self.path;
        let st = &self.stream;
        format!(
            r#"# deburr job config: the job the planner solves and the setpoint stream that carries it.
# Read by `deburr plan|planner|controller|demo|soak --config FILE`; a command-line flag
# overrides the value here, and a key left out takes the built-in default. Unknown keys
# are errors. Relative paths are taken from this file's folder.
# `deburr config --print-default` writes the default; `deburr config --check FILE` checks one.

# Robot model TOML file: DH rows, tool, joint limits and speeds. Left out: the built-in
# FANUC M-16iB (the same as robots/m16ib.toml).
{robot}

# Time between setpoints of the plan, seconds (above 0); written to the .trj header.
dt = {dt}

# Twist projector of the reach step, one of:
#   "full"                  the full 6-D task;
#   "free-spin"             spin about the tool axis free (joint-limit gradient there);
#   "free-plunge"           position along the tool axis free;
#   "free-spin-and-plunge"  both free.
task = {task}

# "exact" (the corrected algorithm) or "seed" (the 2006 MATLAB program, quirks included;
# it needs task = "full").
profile = {profile}

# The block and the path on it: the four edges of a square of side 2 x half_width around
# the centre, projected onto the sphere, the tool normal to the sphere.
[path]
# Sphere centre in the robot base frame, [x, y, z] metres.
centre = {centre}
# Sphere radius, metres (above 0).
radius = {radius}
# Half the side of the square, metres (above 0 and below radius / sqrt(2)).
half_width = {half_width}
# Direction x0 that fixes the tool's spin about its axis, [x, y, z] (any length above 0,
# never along the tool axis on the path).
spin_reference = {spin_reference}
# Setpoints per edge N, a whole number of at least 1; a turn has 4 x N setpoints.
points_per_edge = {points_per_edge}
# Continuous turns around the block, a whole number of at least 1.
turns = {turns}

# The setpoint stream from `deburr planner` to `deburr controller` (iceoryx2 shared memory).
[stream]
# Controller period, milliseconds ({min_period} to {max_period}): one setpoint per tick.
# Normally dt x 1000; a shorter period plays the plan faster than it was planned.
period_ms = {period_ms}
# Setpoints the planner may run ahead of the controller: the controller's buffer, 1 to {max_lookahead}.
lookahead = {lookahead}
# Service namespace: the services are <service>/setpoints and <service>/feedback;
# '/'-separated segments of ASCII letters, digits, '_', '-' and '.'.
service = {service}
# iceoryx2 config file (prefix, root path), the same for both processes. Left out:
# iceoryx2's built-in defaults (prefix iox2_, root /tmp/iceoryx2/).
{iox_config}
"#,
            robot = optional_path("robot", &self.robot, "robots/m16ib.toml"),
            dt = f(self.dt),
            task = s(task_name(self.task)),
            profile = s(profile_name(self.profile)),
            centre = v3(p.centre),
            radius = f(p.radius),
            half_width = f(p.half_width),
            spin_reference = v3(p.spin_reference),
            points_per_edge = p.points_per_edge,
            turns = p.turns,
            min_period = MIN_PERIOD_MS,
            max_period = MAX_PERIOD_MS,
            period_ms = f(st.period_ms),
            max_lookahead = MAX_LOOKAHEAD,
            lookahead = st.lookahead,
            service = s(&st.service),
            iox_config = optional_path("iox_config", &st.iox_config, "iceoryx2.toml"),
        )
    }
}

/// `JobSpec::validate`'s key as the config's dotted key.
fn dotted(key: &str) -> String {
    match key {
        "centre" | "radius" | "half_width" | "spin_reference" | "points_per_edge" | "turns" => {
            format!("path.{key}")
        }
        other => other.to_string(),
    }
}

fn path_error_message(e: &PathError) -> String {
    format!("{} = {}: {}", dotted(e.key), e.value, e.problem)
}

type Leaf = Option<Spanned<Value>>;

/// The file as written: every leaf kept as a spanned TOML value, converted by hand so that a
/// wrong type names its key and line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    robot: Leaf,
    dt: Leaf,
    task: Leaf,
    profile: Leaf,
    path: Option<RawPath>,
    stream: Option<RawStream>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPath {
    centre: Leaf,
    radius: Leaf,
    half_width: Leaf,
    spin_reference: Leaf,
    points_per_edge: Leaf,
    turns: Leaf,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStream {
    period_ms: Leaf,
    lookahead: Leaf,
    service: Leaf,
    iox_config: Leaf,
}

struct Parser<'t> {
    text: &'t str,
    origin: String,
    folder: PathBuf,
    /// Where each key's value sits, for validation errors.
    spans: HashMap<String, Range<usize>>,
}

impl Parser<'_> {
    fn parse(mut self) -> Result<JobConfig, ConfigError> {
        let raw: RawConfig = toml::from_str(self.text).map_err(|e| self.toml_error(&e))?;
        let mut cfg = JobConfig::default();
        if let Some(v) = &raw.robot {
            cfg.robot = Some(self.path_value("robot", v)?);
        }
        if let Some(v) = &raw.dt {
            cfg.dt = self.number("dt", v, "seconds")?;
        }
        if let Some(v) = &raw.task {
            let name = self.string("task", v)?;
            cfg.task = parse_task(&name).ok_or_else(|| {
                self.at(
                    "task",
                    v.span(),
                    format!(
                        "task = {name:?}: unknown task; accepted: {}",
                        quoted_list(&TASK_NAMES)
                    ),
                )
            })?;
        }
        if let Some(v) = &raw.profile {
            let name = self.string("profile", v)?;
            cfg.profile = parse_profile(&name).ok_or_else(|| {
                self.at(
                    "profile",
                    v.span(),
                    format!(
                        "profile = {name:?}: unknown profile; accepted: {}",
                        quoted_list(&PROFILE_NAMES)
                    ),
                )
            })?;
        }
        if let Some(p) = &raw.path {
            let path = &mut cfg.path;
            if let Some(v) = &p.centre {
                path.centre = self.vec3("path.centre", v, "metres")?;
            }
            if let Some(v) = &p.radius {
                path.radius = self.number("path.radius", v, "metres")?;
            }
            if let Some(v) = &p.half_width {
                path.half_width = self.number("path.half_width", v, "metres")?;
            }
            if let Some(v) = &p.spin_reference {
                path.spin_reference = self.vec3("path.spin_reference", v, "a direction")?;
            }
            if let Some(v) = &p.points_per_edge {
                path.points_per_edge =
                    self.whole("path.points_per_edge", v, "setpoints per edge")? as u32;
            }
            if let Some(v) = &p.turns {
                path.turns = self.whole("path.turns", v, "turns")? as u32;
            }
        }
        if let Some(s) = &raw.stream {
            let stream = &mut cfg.stream;
            if let Some(v) = &s.period_ms {
                stream.period_ms = self.number("stream.period_ms", v, "milliseconds")?;
            }
            if let Some(v) = &s.lookahead {
                stream.lookahead = self.whole("stream.lookahead", v, "setpoints")? as usize;
            }
            if let Some(v) = &s.service {
                stream.service = self.string("stream.service", v)?;
            }
            if let Some(v) = &s.iox_config {
                stream.iox_config = Some(self.path_value("stream.iox_config", v)?);
            }
        }
        if let Err(e) = cfg.validate() {
            let key = e.key.clone().unwrap_or_default();
            return Err(match self.spans.get(&key) {
                Some(span) => self.at(&key, span.clone(), e.message),
                None => ConfigError {
                    origin: self.origin.clone(),
                    ..e
                },
            });
        }
        Ok(cfg)
    }

    /// An error at `span` about `key`.
    fn at(&self, key: &str, span: Range<usize>, message: String) -> ConfigError {
        let (line, column) = line_column(self.text, span.start);
        ConfigError {
            origin: self.origin.clone(),
            line: Some(line),
            column: Some(column),
            key: Some(key.to_string()),
            message,
        }
    }

    fn wrong_type(&self, key: &str, v: &Spanned<Value>, expected: &str) -> ConfigError {
        self.at(
            key,
            v.span(),
            format!(
                "{key} = {}: expected {expected}, found a {}",
                v.get_ref(),
                v.get_ref().type_str()
            ),
        )
    }

    fn remember(&mut self, key: &str, v: &Spanned<Value>) {
        self.spans.insert(key.to_string(), v.span());
    }

    fn number(&mut self, key: &str, v: &Spanned<Value>, unit: &str) -> Result<f64, ConfigError> {
        self.remember(key, v);
        match v.get_ref() {
            Value::Float(x) => Ok(*x),
            Value::Integer(i) => Ok(*i as f64),
            _ => Err(self.wrong_type(key, v, &format!("a number ({unit})"))),
        }
    }

    fn whole(&mut self, key: &str, v: &Spanned<Value>, what: &str) -> Result<u64, ConfigError> {
        self.remember(key, v);
        let max = u32::MAX as i64;
        match v.get_ref() {
            Value::Integer(i) if (0..=max).contains(i) => Ok(*i as u64),
            Value::Integer(i) => Err(self.at(
                key,
                v.span(),
                format!("{key} = {i}: must be a whole number of {what} from 1 to {max}"),
            )),
            _ => Err(self.wrong_type(key, v, &format!("a whole number of {what}"))),
        }
    }

    fn string(&mut self, key: &str, v: &Spanned<Value>) -> Result<String, ConfigError> {
        self.remember(key, v);
        match v.get_ref() {
            Value::String(s) => Ok(s.clone()),
            _ => Err(self.wrong_type(key, v, "a string in double quotes")),
        }
    }

    fn path_value(&mut self, key: &str, v: &Spanned<Value>) -> Result<PathBuf, ConfigError> {
        let s = self.string(key, v)?;
        if s.is_empty() {
            return Err(self.at(
                key,
                v.span(),
                format!("{key} = \"\": must be a file path, or left out"),
            ));
        }
        Ok(self.folder.join(s))
    }

    fn vec3(&mut self, key: &str, v: &Spanned<Value>, unit: &str) -> Result<[f64; 3], ConfigError> {
        self.remember(key, v);
        let expected = format!("three numbers [x, y, z] ({unit})");
        let Value::Array(items) = v.get_ref() else {
            return Err(self.wrong_type(key, v, &expected));
        };
        let numbers: Option<Vec<f64>> = items
            .iter()
            .map(|x| match x {
                Value::Float(f) => Some(*f),
                Value::Integer(i) => Some(*i as f64),
                _ => None,
            })
            .collect();
        match numbers {
            Some(n) if n.len() == 3 => Ok([n[0], n[1], n[2]]),
            _ => Err(self.at(
                key,
                v.span(),
                format!("{key} = {}: expected {expected}", v.get_ref()),
            )),
        }
    }

    /// A TOML syntax error, unknown key or misplaced table, with its line and the key.
    fn toml_error(&self, e: &toml::de::Error) -> ConfigError {
        let span = e.span().unwrap_or(0..0);
        let (line, column) = line_column(self.text, span.start);
        let raw = e.message().trim();
        let (key, message) = match unknown_field(raw) {
            Some((name, accepted)) => {
                let table = table_of(accepted);
                let key = if table.is_empty() {
                    name.to_string()
                } else {
                    format!("{table}.{name}")
                };
                let message = format!(
                    "unknown key {key}; accepted in {}: {}",
                    if table.is_empty() {
                        "the top level".to_string()
                    } else {
                        format!("[{table}]")
                    },
                    accepted.replace('`', "")
                );
                (Some(key), message)
            }
            None => {
                let key = key_at(self.text, span.start);
                let message = raw
                    .replace("struct RawPath", "the [path] table")
                    .replace("struct RawStream", "the [stream] table")
                    .replace("struct RawConfig", "a job config");
                let message = match &key {
                    Some(k) => format!("{k}: {message}"),
                    None => message,
                };
                (key, message)
            }
        };
        ConfigError {
            origin: self.origin.clone(),
            line: Some(line),
            column: Some(column),
            key,
            message,
        }
    }
}

/// `unknown field `x`, expected one of `a`, `b`` -> (`x`, "`a`, `b`").
fn unknown_field(message: &str) -> Option<(&str, &str)> {
    let rest = message.strip_prefix("unknown field `")?;
    let (name, rest) = rest.split_once('`')?;
    let accepted = rest
        .trim_start_matches(", ")
        .trim_start_matches("expected one of ")
        .trim_start_matches("expected ");
    Some((name, accepted))
}

/// Which table a list of accepted keys belongs to.
fn table_of(accepted: &str) -> &'static str {
    if accepted.contains("`period_ms`") {
        "stream"
    } else if accepted.contains("`radius`") {
        "path"
    } else {
        ""
    }
}

/// The dotted key of the `key = value` line holding byte `offset`, if it is one.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    let (name, _) = line.split_once('=')?;
    let name = name.trim();
    if name.is_empty() || name.starts_with('#') || name.starts_with('[') {
        return None;
    }
    let table = text[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && !l.starts_with("[["))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{name}"),
        _ => name.to_string(),
    })
}

/// 1-based line and character column of byte `offset`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

fn quoted_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<JobConfig, ConfigError> {
        JobConfig::from_toml_str(text, Path::new("/cell/etc/job.toml"))
    }

    #[test]
    fn default_is_the_default_job_and_round_trips() {
        let cfg = JobConfig::default();
        assert_eq!(cfg.job_spec(), JobSpec::default());
        cfg.validate().unwrap();
        let text = cfg.to_commented_toml();
        assert_eq!(parse(&text).unwrap(), cfg);
        assert_eq!(parse("").unwrap(), cfg, "an empty file is the default");
    }

    #[test]
    fn every_value_round_trips_through_the_commented_text() {
        let cfg = JobConfig {
            robot: Some("/cell/etc/robots/other.toml".into()),
            path: BlockPath {
                centre: [0.1, -1.0 / 3.0, 0.7],
                radius: 0.3,
                half_width: 0.1,
                spin_reference: [1.0, 0.0, 0.0],
                points_per_edge: 7,
                turns: 2,
            },
            dt: 0.008,
            task: TaskMode::FreeSpinAndPlunge,
            profile: Profile::Exact,
            stream: StreamConfig {
                period_ms: 0.5,
                lookahead: 3,
                service: "cell/a-1".into(),
                iox_config: Some("/cell/etc/iox.toml".into()),
            },
        };
        let text = cfg.to_commented_toml();
        assert_eq!(parse(&text).unwrap(), cfg, "{text}");
    }

    #[test]
    fn relative_paths_are_taken_from_the_config_folder() {
        let cfg =
            parse("robot = \"robots/x.toml\"\n[stream]\niox_config = \"../iox.toml\"\n").unwrap();
        assert_eq!(cfg.robot.unwrap(), Path::new("/cell/etc/robots/x.toml"));
        assert_eq!(
            cfg.stream.iox_config.unwrap(),
            Path::new("/cell/etc/../iox.toml")
        );
        let abs = parse("robot = \"/opt/r.toml\"\n").unwrap();
        assert_eq!(abs.robot.unwrap(), Path::new("/opt/r.toml"));
    }

    #[test]
    fn a_partial_file_keeps_the_other_defaults() {
        let cfg = parse("[path]\nturns = 2\n[stream]\nperiod_ms = 8\n").unwrap();
        assert_eq!(cfg.path.turns, 2);
        assert_eq!(cfg.path.points_per_edge, 100);
        assert_eq!(cfg.stream.period_ms, 8.0);
        assert_eq!(cfg.stream.period(), Duration::from_millis(8));
        assert_eq!(cfg.stream.lookahead, DEFAULT_LOOKAHEAD);
    }

    #[test]
    fn errors_name_the_key_and_line() {
        let cases: &[(&str, &str, usize)] = &[
            ("dt = 0.04\nradiuss = 1\n", "radiuss", 2),
            ("[path]\nradiuss = 1\n", "path.radiuss", 2),
            ("[stream]\n\nperod_ms = 1\n", "stream.perod_ms", 3),
            ("[path]\nradius = -1\n", "path.radius", 2),
            ("[path]\nradius = \"big\"\n", "path.radius", 2),
            ("[path]\npoints_per_edge = 0\n", "path.points_per_edge", 2),
            ("[path]\npoints_per_edge = -3\n", "path.points_per_edge", 2),
            ("[path]\nturns = 1.5\n", "path.turns", 2),
            ("[path]\ncentre = [1, 2]\n", "path.centre", 2),
            ("[path]\nhalf_width = 0.2\n", "path.half_width", 2),
            ("task = \"sideways\"\n", "task", 1),
            ("profile = \"seed\"\ntask = \"free-spin\"\n", "task", 2),
            ("dt = 0\n", "dt", 1),
            ("[stream]\nperiod_ms = 0\n", "stream.period_ms", 2),
            ("[stream]\nlookahead = 0\n", "stream.lookahead", 2),
            ("[stream]\nservice = \"/bad\"\n", "stream.service", 2),
            ("robot = 3\n", "robot", 1),
            ("path = 3\n", "path", 1),
        ];
        for (text, key, line) in cases {
            let e = parse(text).expect_err(text);
            assert_eq!(e.key.as_deref(), Some(*key), "{text:?} -> {e}");
            assert_eq!(e.line, Some(*line), "{text:?} -> {e}");
            let shown = e.to_string();
            assert!(
                shown.starts_with(&format!("/cell/etc/job.toml:{line}:")),
                "{shown}"
            );
            assert!(shown.contains(key), "{shown}");
        }
    }

    #[test]
    fn a_key_invalid_only_through_another_keeps_its_name() {
        // half_width is the default, made impossible by a smaller radius: no line for it.
        let e = parse("[path]\nradius = 0.1\n").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("path.half_width"));
        assert_eq!(e.line, None);
        assert!(e
            .to_string()
            .starts_with("/cell/etc/job.toml: path.half_width"));
    }

    #[test]
    fn syntax_errors_carry_the_line() {
        let e = parse("dt = 0.04\n[path\n").unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
    }

    #[test]
    fn overrides_replace_and_are_checked_by_flag() {
        let mut s = StreamConfig::default();
        s.apply(&StreamOverrides {
            period_ms: Some(2.0),
            lookahead: Some(8),
            ..Default::default()
        })
        .unwrap();
        assert_eq!((s.period_ms, s.lookahead), (2.0, 8));
        assert_eq!(s.service, DEFAULT_NAMESPACE);
        let e = s
            .apply(&StreamOverrides {
                period_ms: Some(0.0),
                ..Default::default()
            })
            .unwrap_err();
        assert_eq!(e.key.as_deref(), Some("--period-ms"));
        assert!(e.to_string().contains("--period-ms 0: must be"), "{e}");
        let e = s
            .apply(&StreamOverrides {
                service: Some("a//b".into()),
                ..Default::default()
            })
            .unwrap_err();
        assert_eq!(e.key.as_deref(), Some("--service"), "{e}");
    }

    #[test]
    fn the_commented_text_lists_every_accepted_name() {
        let text = JobConfig::default().to_commented_toml();
        for name in TASK_NAMES.iter().chain(&PROFILE_NAMES) {
            assert!(
                text.contains(&format!("\"{name}\"")),
                "{name} is not explained"
            );
        }
    }

    #[test]
    fn task_and_profile_names_are_their_inverses() {
        for name in TASK_NAMES {
            assert_eq!(task_name(parse_task(name).unwrap()), name);
        }
        for name in PROFILE_NAMES {
            assert_eq!(profile_name(parse_profile(name).unwrap()), name);
        }
    }
}
