//! Options shared by several subcommands (the plan options) and process set-up (logging).

use anyhow::Result;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::Args;
use deburr::config::{load_robot_model, JobConfig};
use deburr::job::{timed_layout, whole_turns, BlockPath, JobSpec, Profile, Timing};
use deburr::kinematics::{RobotModel, TaskMode};
use deburr::trj::{self, Trajectory};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The `--task` values: [`TaskMode`]'s names, each with what it leaves free.
pub fn task_values() -> impl TypedValueParser<Value = TaskMode> {
    named(TaskMode::ALL.map(|t| (t.name(), t.summary())))
}

/// The `--profile` values: [`Profile`]'s names, each with what it is.
pub fn profile_values() -> impl TypedValueParser<Value = Profile> {
    named(Profile::ALL.map(|p| (p.name(), p.summary())))
}

/// The `--timing` values: [`Timing`]'s names, each with what it is.
pub fn timing_values() -> impl TypedValueParser<Value = Timing> {
    named(Timing::ALL.map(|t| (t.name(), t.summary())))
}

/// A value parser of the `(name, help)` pairs, parsed by the type's own `FromStr`.
fn named<T, const N: usize>(
    names: [(&'static str, &'static str); N],
) -> impl TypedValueParser<Value = T>
where
    T: FromStr + Clone + Send + Sync + 'static,
    T::Err: std::fmt::Debug,
{
    PossibleValuesParser::new(names.map(|(name, help)| PossibleValue::new(name).help(help))).map(
        |name| {
            name.parse::<T>()
                .expect("clap accepts only the possible values")
        },
    )
}

/// `X,Y,Z` in metres: three finite numbers separated by commas.
pub fn parse_centre(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Vec<f64> = parts.iter().filter_map(|p| p.parse::<f64>().ok()).collect();
    if parts.len() != 3 || numbers.len() != 3 || numbers.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{text:?} is not a point: give three finite numbers in metres separated by commas, e.g. 0,1.0,0.3"
        ));
    }
    Ok([numbers[0], numbers[1], numbers[2]])
}

/// The options that define a plan.
#[derive(Args, Clone, Debug, Default)]
pub struct PlanArgs {
    /// Rows per edge with --timing smooth or uniform or --profile seed (a turn has 4 x N rows);
    /// refused with the feed timing, which gives each edge the rows its time needs [default: 100].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub points_per_edge: Option<u32>,
    /// Continuous turns around the block [default: 4].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub turns: Option<u32>,
    /// Time between setpoints in seconds, written to the .trj header [default: 0.04].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Twist projector [default: full].
    #[arg(long, value_parser = task_values())]
    pub task: Option<TaskMode>,
    /// exact, or seed to reproduce the 2006 MATLAB program [default: exact].
    #[arg(long, value_parser = profile_values())]
    pub profile: Option<Profile>,
    /// How the rows are timed along each edge [default: feed].
    #[arg(long, value_parser = timing_values())]
    pub timing: Option<Timing>,
    /// Robot model: a TOML file, or a built-in model, m16ib20 (the real M-16iB/20) or seed (the
    /// seed's table) [default: m16ib20; seed for --profile seed].
    #[arg(long, value_name = "FILE|NAME")]
    pub robot: Option<PathBuf>,
    /// The tool's speed along the edge, mm/s, of the feed timing (the job config's `[path]
    /// feed_mm_s`): each edge gets the rows its time needs, slowed only where a joint limit binds
    /// [default: 66.6, the seed program's mean feed].
    #[arg(long, value_name = "MM_S", allow_negative_numbers = true)]
    pub feed_mm_s: Option<f64>,
    /// The block's sphere centre in the robot's base frame, metres, as X,Y,Z (the job config's
    /// `[path] centre`) [default: 0,1,0.3].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_centre, allow_negative_numbers = true)]
    pub block_centre: Option<[f64; 3]>,
    /// Job config TOML file (`deburr config --print-default`); the flags above override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl PlanArgs {
    /// The job config these options describe: `--config FILE` (or the built-in default) with
    /// each plan flag given replacing its value, checked. Precedence: flag > file > default.
    pub fn resolve_config(&self) -> Result<JobConfig> {
        let mut cfg = JobConfig::load(self.config.as_deref())?;
        if let Some(v) = self.points_per_edge {
            cfg.path.points_per_edge = v;
        }
        if let Some(v) = self.turns {
            cfg.path.turns = v;
        }
        if let Some(v) = self.dt {
            cfg.dt = v;
        }
        if let Some(v) = self.task {
            cfg.task = v;
        }
        if let Some(v) = self.profile {
            cfg.profile = v;
        }
        if let Some(v) = self.timing {
            cfg.timing = v;
        }
        if let Some(v) = &self.robot {
            cfg.robot = Some(v.clone());
        }
        if let Some(v) = self.block_centre {
            cfg.path.centre = v;
        }
        if let Some(v) = self.feed_mm_s {
            cfg.path.feed_mm_s = Some(v);
        }
        let job = cfg.job_spec();
        let given = match self.points_per_edge {
            Some(_) => job.validate_points_per_edge_given(),
            None => Ok(()),
        };
        job.validate().and(given).map_err(|e| {
            // Name the command-line flag where the setting is one and was given.
            let flag = match e.key {
                "dt" if self.dt.is_some() => Some("--dt"),
                "path.points_per_edge" if self.points_per_edge.is_some() => {
                    Some("--points-per-edge")
                }
                "path.turns" if self.turns.is_some() => Some("--turns"),
                "path.centre" if self.block_centre.is_some() => Some("--block-centre"),
                "path.feed_mm_s" if self.feed_mm_s.is_some() => Some("--feed-mm-s"),
                "task" if self.task.is_some() || self.profile.is_some() => Some("--task"),
                _ => None,
            };
            match flag {
                Some(flag) => anyhow::Error::new(e.for_flag(flag)),
                None => anyhow::Error::new(e).context("the job is not valid"),
            }
        })?;
        Ok(cfg)
    }

    /// The robot model and checked job these options describe, the job's path with the spacing
    /// its timing gives the rows on this robot (so `job.path.target(row)` is row's target).
    pub fn resolve(&self) -> Result<(RobotModel, JobSpec)> {
        let cfg = self.resolve_config()?;
        let model = load_model(cfg.robot.as_deref(), cfg.profile)?;
        let mut job = job_for_model(cfg.job_spec(), &model);
        job.path = job.path_for(&model);
        Ok((model, job))
    }
}

/// The job with the model's own start guess, if the model file carries one (another arm needs
/// another branch of the first reach).
pub fn job_for_model(mut job: JobSpec, model: &RobotModel) -> JobSpec {
    if let Some(guess) = model.start_guess {
        job.initial_guess = guess;
    }
    job
}

/// A trajectory file, the robot it is read with and the path layout it is compared with.
#[derive(Args)]
pub struct TrajectoryArgs {
    /// The trajectory file (.trj), or a recording (.mcap: its setpoints taken or plan rows).
    pub file: PathBuf,
    /// Robot model: a TOML file, or a built-in model, m16ib20 (the real M-16iB/20) or seed (the
    /// seed's table) [default: m16ib20].
    #[arg(long, value_name = "FILE|NAME")]
    pub robot: Option<PathBuf>,
    /// Rows per edge of the path layout the rows are compared with, for --timing smooth or
    /// uniform (a turn is 4 x N rows); refused with the feed timing [default: 100].
    #[arg(
        long,
        value_name = "N",
        value_parser = clap::value_parser!(u32).range(1..)
    )]
    pub points_per_edge: Option<u32>,
    /// The timing the rows were planned with (where along each edge row k lies); the 2006
    /// program's files are uniform [default: feed].
    #[arg(long, value_parser = timing_values())]
    pub timing: Option<Timing>,
    /// The block's sphere centre the rows were planned for, metres, as X,Y,Z [default: 0,1,0.3].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_centre, allow_negative_numbers = true)]
    pub block_centre: Option<[f64; 3]>,
    /// The feed the rows were planned with, mm/s, with the feed timing (the layout is the feed
    /// law's at it) [default: 66.6].
    #[arg(long, value_name = "MM_S", value_parser = parse_feed)]
    pub feed_mm_s: Option<f64>,
}

impl TrajectoryArgs {
    /// Why `t`'s rows match no path targets: not whole turns of the layout these flags give.
    pub fn not_whole_turns(&self, t: &Trajectory) -> String {
        let layout = match self.timing() {
            Timing::Feed => format!(
                "the feed timing's turns at {} mm/s on this robot at the file's dt {} s; pass the plan's --feed-mm-s, --robot and --timing",
                self.feed_mm_s.unwrap_or(deburr::job::DEFAULT_FEED_MM_S),
                t.dt
            ),
            timing => format!(
                "4 x {} rows ({timing} timing); pass the plan's --points-per-edge N and --timing",
                self.path().points_per_edge
            ),
        };
        format!(
            "{}: {} rows is not a whole number of turns of {layout}, so the rows cannot be matched with path targets",
            self.file.display(),
            t.rows.len()
        )
    }
}

/// A feed in mm/s: a finite number above 0 and at most `MAX_FEED_MM_S`.
pub fn parse_feed(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= deburr::job::MAX_FEED_MM_S => Ok(v),
        _ => Err(format!(
            "{text:?} is not a feed: give the tool's speed in mm/s, above 0 and at most {}",
            deburr::job::MAX_FEED_MM_S
        )),
    }
}

impl TrajectoryArgs {
    /// The trajectory, read strictly: a `.trj`, or a recording's rows (`.mcap`: the setpoints
    /// a run took, or a plan's rows, at the plan's dt).
    pub fn read(&self) -> Result<Trajectory> {
        self.validate()?;
        if deburr::report::mcap::is_mcap(&self.file) {
            return Ok(deburr::report::mcap::read_recording(&self.file)?.rows);
        }
        Ok(trj::read_file(&self.file, None)?)
    }

    /// Refuses a layout flag the timing does not use: `--feed-mm-s` with `--timing smooth` or
    /// `uniform`, `--points-per-edge` with the feed timing.
    pub fn validate(&self) -> Result<()> {
        let job = JobSpec {
            path: self.path(),
            timing: self.timing(),
            ..JobSpec::default()
        };
        let given = match self.points_per_edge {
            Some(_) => job.validate_points_per_edge_given(),
            None => Ok(()),
        };
        given.and_then(|()| job.validate_feed()).map_err(|e| {
            let flag = match e.key {
                "path.points_per_edge" => "--points-per-edge",
                _ => "--feed-mm-s",
            };
            anyhow::Error::new(e.for_flag(flag))
        })
    }

    /// The default path with `--points-per-edge` and `--block-centre`.
    pub fn path(&self) -> BlockPath {
        let defaults = BlockPath::default();
        BlockPath {
            points_per_edge: self.points_per_edge.unwrap_or(defaults.points_per_edge),
            centre: self.block_centre.unwrap_or(defaults.centre),
            feed_mm_s: self.feed_mm_s,
            ..defaults
        }
    }

    /// The timing the rows were planned with (the feed timing unless given).
    pub fn timing(&self) -> Timing {
        self.timing.unwrap_or_default()
    }

    /// The default path with `points_per_edge`, if `t`'s rows are a whole number of its turns,
    /// its rows spaced by the timing for `model` at `t`'s dt (the reach in `task`).
    pub fn layout(&self, model: &RobotModel, t: &Trajectory, task: TaskMode) -> Option<BlockPath> {
        let timed = timed_layout(model, &self.path(), t.dt, task, self.timing());
        whole_turns(&timed, t.rows.len())
    }
}

/// The robot model `--robot` names (a model file, or a built-in model: `m16ib20`, `seed`); left
/// out, the seed's table for the seed profile and the M-16iB/20 otherwise.
pub fn load_model(robot: Option<&Path>, profile: Profile) -> Result<RobotModel> {
    Ok(load_robot_model(robot, profile)?)
}

/// Sends `tracing` output to stderr; `-v` raises the level, `RUST_LOG` overrides it.
pub fn init_logging(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    // A viewer of `deburr monitor` that leaves without WebSocket's closing handshake (a closed
    // laptop, a killed browser tab) is routine, yet the foxglove SDK's connection poller logs it
    // as an ERROR; the monitor reports viewers coming and going itself (RUST_LOG shows it again).
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            "{level},foxglove::websocket::connected_client::poller=off"
        ))
    });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
    // iceoryx2 filters its own log before it reaches `tracing`: let it through at the same level
    // (IOX2_LOG_LEVEL still overrides).
    use deburr_ipc::iceoryx2::prelude::{set_log_level_from_env_or, LogLevel};
    set_log_level_from_env_or(match verbose {
        0 => LogLevel::Warn,
        1 => LogLevel::Info,
        2 => LogLevel::Debug,
        _ => LogLevel::Trace,
    });
}
