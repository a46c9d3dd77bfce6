//! Reading a job config: the file, its TOML, every key against the schema and every value
//! converted and checked, each error placed at the file, line and column of its key or value.
//! toml's own messages are passed on only for syntax errors; unknown keys, wrong types and
//! refused values are this module's own typed errors.

use super::schema::{ConfigError, JobConfig, PATH_KEYS, ROBOT_LINK_KEYS, STREAM_KEYS, TOP_KEYS};
use crate::job::InvalidValue;
use crate::job::Profile;
use crate::job::Timing;
use crate::kinematics::{RobotModel, TaskMode, BUILT_IN_MODELS};
use serde::Deserialize;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::de::{DeTable, DeValue};
use toml::{Spanned, Value};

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
            if built_in_name(robot).is_none() && !robot.is_file() {
                return Err(missing("robot", robot));
            }
        }
        super::cell::check_meshes(&cfg.cell, &origin)?;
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

    /// The robot model the config names: see [`load_robot_model`] (the seed profile's default
    /// is the seed's table).
    pub fn robot_model(&self) -> Result<RobotModel, ConfigError> {
        load_robot_model(Some(&self.robot_source()), self.profile)
    }

    /// The robot model file or built-in name the job runs with: `robot`, or the default built-in
    /// model's name for the job's profile (what another process is told with `--robot`).
    pub fn robot_source(&self) -> PathBuf {
        self.robot
            .clone()
            .unwrap_or_else(|| PathBuf::from(default_robot(self.profile)))
    }
}

/// The built-in model a job of `profile` runs with when it names none: the seed's table for the
/// seed profile (the 2006 program's arm), the M-16iB/20 otherwise.
fn default_robot(profile: Profile) -> &'static str {
    match profile {
        Profile::Seed => "seed",
        Profile::Exact => "m16ib20",
    }
}

/// `robot`'s built-in model name (one of [`BUILT_IN_MODELS`]), if it is one rather than a file.
pub fn built_in_name(robot: &Path) -> Option<&'static str> {
    let name = robot.to_str()?;
    BUILT_IN_MODELS.into_iter().find(|b| *b == name)
}

/// The robot model `robot` names: a built-in model (`m16ib20`, the real arm; `seed`, the seed's
/// table) or a model file. Left out: the seed's table for the seed profile (the 2006 program's
/// arm), the M-16iB/20 otherwise.
pub fn load_robot_model(robot: Option<&Path>, profile: Profile) -> Result<RobotModel, ConfigError> {
    let path = robot.unwrap_or(Path::new(default_robot(profile)));
    if let Some(model) = built_in_name(path).and_then(RobotModel::built_in) {
        return Ok(model);
    }
    let origin = path.display().to_string();
    let err = |message: String| ConfigError {
        origin: origin.clone(),
        line: None,
        column: None,
        key: Some("robot".into()),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        err(format!(
            "cannot read the robot model (key robot, flag --robot): {e}; accepted: a model file, or a built-in model: {}",
            BUILT_IN_MODELS.join(", ")
        ))
    })?;
    RobotModel::from_toml_str(&text, &origin).map_err(|e| err(e.to_string()))
}

type Leaf = Option<Spanned<Value>>;

/// The file as written: every leaf kept as a spanned TOML value, converted by hand so that a
/// wrong type names its key and line. Unknown keys and non-tables are refused before.
#[derive(Deserialize)]
struct RawConfig {
    robot: Leaf,
    dt: Leaf,
    task: Leaf,
    profile: Leaf,
    timing: Leaf,
    path: Option<RawPath>,
    stream: Option<RawStream>,
    robot_link: Option<RawRobotLink>,
    cell: Option<Value>,
}

#[derive(Deserialize)]
struct RawRobotLink {
    address: Leaf,
    start_move: Leaf,
    approach_speed_pct: Leaf,
    max_approach_deg: Leaf,
}

#[derive(Deserialize)]
struct RawPath {
    centre: Leaf,
    radius: Leaf,
    half_width: Leaf,
    spin_reference: Leaf,
    points_per_edge: Leaf,
    turns: Leaf,
    feed_mm_s: Leaf,
}

#[derive(Deserialize)]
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
    spans: HashMap<&'static str, Range<usize>>,
}

impl Parser<'_> {
    fn parse(mut self) -> Result<JobConfig, ConfigError> {
        self.check_keys()?;
        let raw: RawConfig = toml::from_str(self.text).map_err(|e| self.syntax_error(&e))?;
        let mut cfg = JobConfig::default();
        if let Some(v) = &raw.robot {
            cfg.robot = Some(self.path_value("robot", v)?);
        }
        if let Some(v) = &raw.dt {
            cfg.dt = self.number("dt", v, "seconds")?;
        }
        if let Some(v) = &raw.task {
            cfg.task = self.name::<TaskMode>("task", v)?;
        }
        if let Some(v) = &raw.profile {
            cfg.profile = self.name::<Profile>("profile", v)?;
        }
        if let Some(v) = &raw.timing {
            cfg.timing = self.name::<Timing>("timing", v)?;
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
            if let Some(v) = &p.feed_mm_s {
                path.feed_mm_s = Some(self.number("path.feed_mm_s", v, "mm/s")?);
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
        if let Some(r) = &raw.robot_link {
            let link = &mut cfg.robot_link;
            if let Some(v) = &r.address {
                link.address = Some(self.string("robot_link.address", v)?);
            }
            if let Some(v) = &r.start_move {
                let n = self.whole("robot_link.start_move", v, "commands")?;
                link.start_move = u8::try_from(n).unwrap_or(u8::MAX);
            }
            if let Some(v) = &r.approach_speed_pct {
                link.approach_speed_pct =
                    self.number("robot_link.approach_speed_pct", v, "percent")?;
            }
            if let Some(v) = &r.max_approach_deg {
                link.max_approach_deg =
                    Some(self.number("robot_link.max_approach_deg", v, "degrees")?);
            }
        }
        if let Some(c) = &raw.cell {
            cfg.cell = super::cell::parse_cell(c, &self.origin, &self.folder)?;
        }
        // A refused value is placed at its line; one refused only through another key's value
        // (half_width left at its default, radius made smaller) has no line of its own.
        let points_per_edge_given = raw
            .path
            .as_ref()
            .is_some_and(|p| p.points_per_edge.is_some());
        let given = match points_per_edge_given {
            true => cfg.job_spec().validate_points_per_edge_given(),
            false => Ok(()),
        };
        cfg.validate()
            .and(given)
            .map_err(|e| match self.spans.get(e.key) {
                Some(span) => self.at(span.start, e),
                None => ConfigError::of(&self.origin, e),
            })?;
        Ok(cfg)
    }

    /// Every key is one of the schema's, and `[path]` and `[stream]` are tables.
    fn check_keys(&self) -> Result<(), ConfigError> {
        let doc = DeTable::parse(self.text).map_err(|e| self.syntax_error(&e))?;
        for (key, value) in doc.get_ref().iter() {
            let name: &str = key.get_ref();
            let Some(known) = TOP_KEYS.iter().find(|k| **k == name) else {
                return Err(self.unknown(key.span(), name.to_string(), "the top level", &TOP_KEYS));
            };
            let (table, keys): (&str, &[&str]) = match *known {
                "path" => ("path", &PATH_KEYS),
                "stream" => ("stream", &STREAM_KEYS),
                "robot_link" => ("robot_link", &ROBOT_LINK_KEYS),
                _ => continue,
            };
            let DeValue::Table(entries) = value.get_ref() else {
                let found = value.get_ref().type_str();
                return Err(self.at(
                    value.span().start,
                    InvalidValue::new(
                        known,
                        &self.text[value.span()],
                        format!("expected the [{table}] table, found {}", article(found)),
                    ),
                ));
            };
            for (inner, _) in entries.iter() {
                let name: &str = inner.get_ref();
                if !keys.contains(&name) {
                    return Err(self.unknown(
                        inner.span(),
                        format!("{table}.{name}"),
                        &format!("[{table}]"),
                        keys,
                    ));
                }
            }
        }
        Ok(())
    }

    fn unknown(
        &self,
        span: Range<usize>,
        key: String,
        place: &str,
        accepted: &[&str],
    ) -> ConfigError {
        let (line, column) = line_column(self.text, span.start);
        ConfigError {
            origin: self.origin.clone(),
            line: Some(line),
            column: Some(column),
            message: format!(
                "unknown key {key}; accepted in {place}: {}",
                accepted.join(", ")
            ),
            key: Some(key),
        }
    }

    /// The refused value `e`, placed at byte `offset`.
    fn at(&self, offset: usize, e: InvalidValue) -> ConfigError {
        let (line, column) = line_column(self.text, offset);
        ConfigError {
            line: Some(line),
            column: Some(column),
            ..ConfigError::of(&self.origin, e)
        }
    }

    /// A TOML syntax error, with its line and the key of that line if it is a `key = value` one.
    fn syntax_error(&self, e: &toml::de::Error) -> ConfigError {
        let offset = e.span().map_or(0, |s| s.start);
        let (line, column) = line_column(self.text, offset);
        let key = key_at(self.text, offset);
        let raw = e.message().trim();
        ConfigError {
            origin: self.origin.clone(),
            line: Some(line),
            column: Some(column),
            message: match &key {
                Some(k) => format!("{k}: {raw}"),
                None => raw.to_string(),
            },
            key,
        }
    }

    fn wrong_type(&self, key: &'static str, v: &Spanned<Value>, expected: &str) -> ConfigError {
        self.at(
            v.span().start,
            InvalidValue::new(
                key,
                v.get_ref(),
                format!("expected {expected}, found a {}", v.get_ref().type_str()),
            ),
        )
    }

    fn remember(&mut self, key: &'static str, v: &Spanned<Value>) {
        self.spans.insert(key, v.span());
    }

    fn number(
        &mut self,
        key: &'static str,
        v: &Spanned<Value>,
        unit: &str,
    ) -> Result<f64, ConfigError> {
        self.remember(key, v);
        match v.get_ref() {
            Value::Float(x) => Ok(*x),
            Value::Integer(i) => Ok(*i as f64),
            _ => Err(self.wrong_type(key, v, &format!("a number ({unit})"))),
        }
    }

    fn whole(
        &mut self,
        key: &'static str,
        v: &Spanned<Value>,
        what: &str,
    ) -> Result<u64, ConfigError> {
        self.remember(key, v);
        let max = u32::MAX as i64;
        match v.get_ref() {
            Value::Integer(i) if (0..=max).contains(i) => Ok(*i as u64),
            Value::Integer(i) => Err(self.at(
                v.span().start,
                InvalidValue::new(
                    key,
                    i,
                    format!("must be a whole number of {what} from 1 to {max}"),
                ),
            )),
            _ => Err(self.wrong_type(key, v, &format!("a whole number of {what}"))),
        }
    }

    fn string(&mut self, key: &'static str, v: &Spanned<Value>) -> Result<String, ConfigError> {
        self.remember(key, v);
        match v.get_ref() {
            Value::String(s) => Ok(s.clone()),
            _ => Err(self.wrong_type(key, v, "a string in double quotes")),
        }
    }

    /// A name of `T` (a task mode, a profile), refused with every accepted one listed.
    fn name<T>(&mut self, key: &'static str, v: &Spanned<Value>) -> Result<T, ConfigError>
    where
        T: std::str::FromStr<Err = crate::kinematics::UnknownName>,
    {
        let name = self.string(key, v)?;
        name.parse::<T>().map_err(|e| {
            self.at(
                v.span().start,
                InvalidValue::new(key, format!("{name:?}"), e.to_string()),
            )
        })
    }

    fn path_value(
        &mut self,
        key: &'static str,
        v: &Spanned<Value>,
    ) -> Result<PathBuf, ConfigError> {
        let s = self.string(key, v)?;
        if s.is_empty() {
            return Err(self.at(
                v.span().start,
                InvalidValue::new(key, "\"\"", "must be a file path, or left out"),
            ));
        }
        // A built-in model's name stays a name (`robot = "seed"`), not a file beside the config.
        if key == "robot" && built_in_name(Path::new(&s)).is_some() {
            return Ok(PathBuf::from(s));
        }
        Ok(self.folder.join(s))
    }

    fn vec3(
        &mut self,
        key: &'static str,
        v: &Spanned<Value>,
        unit: &str,
    ) -> Result<[f64; 3], ConfigError> {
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
                v.span().start,
                InvalidValue::new(key, v.get_ref(), format!("expected {expected}")),
            )),
        }
    }
}

/// `a float`, `an integer`, `an array`.
fn article(type_name: &str) -> String {
    let vowel = type_name.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {type_name}", if vowel { "an" } else { "a" })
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
