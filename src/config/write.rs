//! Writing a job config: the commented TOML that `deburr config --print-default` prints, every
//! key explained (what it is, its unit, the accepted values, named by the types that own them),
//! which parses back to the same config.

use super::schema::{JobConfig, MAX_PERIOD_MS, MIN_PERIOD_MS};
use crate::job::Profile;
use crate::job::Timing;
use crate::kinematics::TaskMode;
use deburr_ipc::MAX_LOOKAHEAD;
use std::path::PathBuf;
use toml::Value;

impl JobConfig {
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

# Robot model: a TOML file (DH rows, tool, joint limits and speeds) or a built-in model,
# "m16ib20" (the real FANUC M-16iB/20, the same as robots/m16ib20.toml) or "seed" (the seed's
# M-16iB table, robots/m16ib.toml). Left out: "seed" for profile "seed", else "m16ib20".
{robot}

# Time between setpoints of the plan, seconds (above 0); written to the .trj header.
dt = {dt}

# Twist projector of the reach step, one of:
{tasks}
task = {task}

{profiles}
profile = {profile}

# How the rows are timed along each edge, one of:
{timings}
# The seed profile keeps its own rows (its points_per_edge).
timing = {timing}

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
# Setpoints per edge N of timing "smooth" and "uniform" and of profile "seed", a whole
# number of at least 1; a turn has 4 x N setpoints. Refused with timing "feed".
{points_per_edge}
# Continuous turns around the block, a whole number of at least 1.
turns = {turns}
# The tool point's speed along the edge, mm/s, of timing "feed" (exact profile): each edge
# gets as many setpoints as its time needs, slowed only where a joint limit binds. Left out:
# {default_feed}, the seed program's mean feed. Refused with the other timings.
{feed_mm_s}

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

# The FANUC robot `deburr controller` (and `demo`, `soak`) streams to over Stream Motion
# (J519, UDP port 60015): its cycle drives the controller's tick. `--robot-link`,
# `--start-move`, `--approach-speed` and `--max-approach-deg` override these.
[robot_link]
# stmo://ADDR, ADDR the robot controller's IP address. Left out: no robot.
{address}
# The robot's $STMO.$START_MOVE: commands it queues before it moves, 1 to 10.
start_move = {start_move}
# Speed of the approach to the job's first position, percent of the limits (above 0, up to 100).
approach_speed_pct = {approach_speed_pct}
# Refuse to approach when a joint is farther than this from the job's first position,
# degrees (0 or more). Left out: no limit.
{max_approach_deg}
{cell}"#,
            robot = optional_path("robot", &self.robot, "robots/m16ib20.toml"),
            dt = f(self.dt),
            tasks = task_lines(),
            task = s(self.task.name()),
            profiles = profile_lines(),
            profile = s(self.profile.name()),
            timings = timing_lines(),
            timing = s(self.timing.name()),
            centre = v3(p.centre),
            radius = f(p.radius),
            half_width = f(p.half_width),
            spin_reference = v3(p.spin_reference),
            points_per_edge =
                match self.profile == Profile::Seed || self.timing.uses_points_per_edge() {
                    true => format!("points_per_edge = {}", p.points_per_edge),
                    false => format!("# points_per_edge = {}", p.points_per_edge),
                },
            default_feed = f(crate::job::DEFAULT_FEED_MM_S),
            turns = p.turns,
            feed_mm_s = match p.feed_mm_s {
                Some(v) => format!("feed_mm_s = {}", f(v)),
                None => format!("# feed_mm_s = {}", f(crate::job::DEFAULT_FEED_MM_S)),
            },
            min_period = MIN_PERIOD_MS,
            max_period = MAX_PERIOD_MS,
            period_ms = f(st.period_ms),
            max_lookahead = MAX_LOOKAHEAD,
            lookahead = st.lookahead,
            service = s(&st.service),
            iox_config = optional_path("iox_config", &st.iox_config, "iceoryx2.toml"),
            address = match &self.robot_link.address {
                Some(a) => format!("address = {}", s(a)),
                None => format!("# address = {}", s("stmo://192.168.0.10")),
            },
            start_move = self.robot_link.start_move,
            approach_speed_pct = f(self.robot_link.approach_speed_pct),
            max_approach_deg = match self.robot_link.max_approach_deg {
                Some(d) => format!("max_approach_deg = {}", f(d)),
                None => format!("# max_approach_deg = {}", f(5.0)),
            },
            cell = super::cell::cell_toml(&self.cell),
        )
    }
}

/// `"name"` as TOML writes it.
fn quoted(name: &str) -> String {
    Value::String(name.to_string()).to_string()
}

/// One comment line per task mode: its name and what it leaves free.
fn task_lines() -> String {
    let last = TaskMode::ALL.len() - 1;
    TaskMode::ALL
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let end = if i == last { '.' } else { ';' };
            format!("#   {:<24}{}{end}", quoted(t.name()), t.summary())
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// One comment line per timing: its name and what it is.
fn timing_lines() -> String {
    let last = Timing::ALL.len() - 1;
    Timing::ALL
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let end = if i == last { '.' } else { ';' };
            format!("#   {:<10}{}{end}", quoted(t.name()), t.summary())
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The profiles with what each is, and the seed's one constraint.
fn profile_lines() -> String {
    let [exact, seed] = Profile::ALL;
    format!(
        "# {} ({}) or {} ({};\n# it needs task = {}).",
        quoted(exact.name()),
        exact.summary(),
        quoted(seed.name()),
        seed.summary(),
        quoted(TaskMode::Full.name())
    )
}
