//! The job config file (TOML): which robot, which path, which reach task and profile, and how the
//! setpoint stream runs (`[stream]`: period, lookahead, service, iceoryx2 config). Three parts:
//! `schema` (the types, defaults, accepted keys and the check of every value), `parse` (the file
//! read with errors that name the file, line and key) and `write` (the commented default that
//! `deburr config --print-default` writes). The command-line overrides of the stream settings
//! are checked by the schema too, and their errors name the flag.
//!
//! Precedence everywhere: a command-line flag > the config file > the built-in default.
//!
//! ```
//! use deburr::config::JobConfig;
//! let cfg = JobConfig::load(None).unwrap(); // no --config: the built-in defaults
//! assert_eq!(cfg.job_spec(), deburr::job::JobSpec::default());
//! assert_eq!(cfg.stream.period_ms, 40.0);
//! let text = cfg.to_commented_toml();
//! let back = JobConfig::from_toml_str(&text, "job.toml".as_ref()).unwrap();
//! assert_eq!(back, cfg);
//! ```

mod cell;
mod parse;
mod schema;
#[cfg(test)]
mod tests;
mod write;

pub use parse::{built_in_name, load_robot_model};
pub use schema::{
    parse_stmo_address, ConfigError, JobConfig, RobotLinkConfig, StreamConfig, StreamOverrides,
    STREAM_MOTION_PORT,
};
