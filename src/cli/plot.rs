//! `deburr plot`: pictures of a trajectory (joint angles, the arm in 3-D, path errors; a `.trj`
//! or a recording's setpoints), of controller reports (latency percentiles; a JSON report or a
//! recording's) and of a recorded run's feed, as PNG or SVG by the output's extension.

use super::common::{load_model, task_values, TrajectoryArgs};
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use deburr::job::{PathCheck, Profile, Timing, Tolerances};
use deburr::kinematics::TaskMode;
use deburr::report::mcap::{is_mcap, read_recording};
use deburr::report::plot::{
    self, default_moments, ErrorsPlot, FeedPlot, ImageFormat, JointsPlot, LatencyPlot,
    LatencyReport, RobotPlot, RunFeedPlot,
};
use deburr::trj::Trajectory;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Options of `deburr plot`.
#[derive(Args)]
pub struct PlotCmd {
    #[command(subcommand)]
    what: PlotWhat,
}

#[derive(Subcommand)]
enum PlotWhat {
    /// The six joint angles against time, each joint's limits shaded, turns and corners marked.
    Joints(JointsArgs),
    /// The arm drawn in 3-D over the block at chosen moments of the job, one panel each; with
    /// --shapes its collision bodies at one row, the closest pair marked.
    Robot(RobotArgs),
    /// Latency percentile plots (HdrHistogram convention) of one or more JSON reports, overlaid.
    Latency(LatencyArgs),
    /// Position and orientation error of every row against its target, with the tolerances.
    Errors(ErrorsArgs),
    /// The tool's speed against time (by FK of a plan's rows) with the commanded feed
    /// (`--feed-mm-s`) and each stretch below it marked; of a run's recording (`FILE.mcap`),
    /// the feed override aimed at, the time scale, the braking reserve and the tick lateness.
    Feed(FeedArgs),
}

#[derive(Args)]
struct FeedArgs {
    /// A plan's `.trj` (with its `--feed-mm-s`), or a run's recording (`deburr
    /// demo|controller|soak --record FILE.mcap`).
    #[command(flatten)]
    input: TrajectoryArgs,
    #[command(flatten)]
    out: OutArgs,
}

/// Output options every picture takes.
#[derive(Args)]
struct OutArgs {
    /// The picture to write; .png or .svg picks the format.
    #[arg(short, long, value_name = "FILE.png|FILE.svg")]
    out: PathBuf,
    /// Picture size in pixels, WIDTHxHEIGHT [default: per picture, at least 1600x800].
    #[arg(long, value_name = "WxH")]
    size: Option<String>,
}

impl OutArgs {
    /// Checks the extension and parses the size (before any input is read).
    fn resolve(&self, default: (u32, u32)) -> Result<(u32, u32)> {
        ImageFormat::from_path(&self.out)?;
        let Some(size) = &self.size else {
            return Ok(default);
        };
        let parsed = size.split_once(['x', 'X']).and_then(|(w, h)| {
            Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?))
        });
        match parsed {
            Some(wh) => Ok(wh),
            None => bail!("--size {size}: expected WIDTHxHEIGHT in pixels, e.g. --size 1600x1000"),
        }
    }
}

/// Reads the trajectory to draw, which must have rows.
fn read_to_plot(input: &TrajectoryArgs) -> Result<Trajectory> {
    let t = input.read()?;
    if t.rows.is_empty() {
        bail!(
            "{}: the trajectory has no rows to plot",
            input.file.display()
        );
    }
    Ok(t)
}

#[derive(Args)]
struct JointsArgs {
    #[command(flatten)]
    input: TrajectoryArgs,
    /// Also draw every joint's velocity and acceleration under the angles, as a percentage of
    /// its limit.
    #[arg(long)]
    derivatives: bool,
    #[command(flatten)]
    out: OutArgs,
}

#[derive(Args)]
struct RobotArgs {
    #[command(flatten)]
    input: TrajectoryArgs,
    /// Fractions of the job to draw, 0 = first row .. 1 = last row, comma-separated (1 to 9)
    /// [default: the middle of each edge of the first turn].
    #[arg(
        long,
        value_name = "F,F,..",
        allow_hyphen_values = true,
        conflicts_with = "shapes"
    )]
    at: Option<String>,
    #[command(flatten)]
    shapes: super::plot_shapes::ShapesArgs,
    #[command(flatten)]
    out: OutArgs,
}

#[derive(Args)]
struct LatencyArgs {
    /// JSON reports (controller reports with `histograms`, or plan reports); label = file stem.
    #[arg(required = true, value_name = "REPORT.json")]
    reports: Vec<PathBuf>,
    /// Only these histograms, one panel each (e.g. solve_ns, tick_lateness_ns, age_ns).
    #[arg(long = "histogram", value_name = "NAME")]
    histograms: Vec<String>,
    /// Latency on a log axis (default linear, as HdrHistogram's plotter).
    #[arg(long)]
    log_y: bool,
    #[command(flatten)]
    out: OutArgs,
}

#[derive(Args)]
struct ErrorsArgs {
    #[command(flatten)]
    input: TrajectoryArgs,
    /// Task mode the errors are measured in.
    #[arg(long, value_parser = task_values(), default_value = "full")]
    task: TaskMode,
    #[command(flatten)]
    out: OutArgs,
}

/// Parses `--at`: comma-separated fractions of the job in `0..=1`, 1 to 9 of them.
fn parse_fractions(text: &str) -> Result<Vec<f64>> {
    let give = "give fractions of the job from 0 (first row) to 1 (last row), e.g. --at 0,0.25,0.5";
    let mut out = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let Ok(v) = part.parse::<f64>() else {
            bail!("--at: `{part}` is not a number; {give}");
        };
        if !(0.0..=1.0).contains(&v) {
            bail!("--at: {part} is outside 0..1; {give}");
        }
        out.push(v);
    }
    if out.is_empty() || out.len() > 9 {
        bail!("--at: {} fractions given; give 1 to 9", out.len());
    }
    Ok(out)
}

fn title(path: &Path) -> String {
    path.display().to_string()
}

fn done(out: &Path, size: (u32, u32)) -> Result<ExitCode> {
    println!("wrote {} ({}x{})", out.display(), size.0, size.1);
    Ok(ExitCode::SUCCESS)
}

impl PlotCmd {
    /// Draws the picture.
    pub fn run(self) -> Result<ExitCode> {
        match self.what {
            PlotWhat::Joints(a) => {
                let size = a.out.resolve(if a.derivatives {
                    JointsPlot::SIZE_WITH_DERIVATIVES
                } else {
                    JointsPlot::SIZE
                })?;
                let model = load_model(a.input.robot.as_deref(), Profile::Exact)?;
                let t = read_to_plot(&a.input)?;
                let picture = JointsPlot {
                    model: &model,
                    trajectory: &t,
                    layout: a.input.layout(&model, &t, TaskMode::Full),
                    title: title(&a.input.file),
                    derivatives: a.derivatives,
                };
                plot::render(&picture, &a.out.out, size)?;
                done(&a.out.out, size)
            }
            PlotWhat::Robot(a) if a.shapes.shapes => {
                let size = a.out.resolve(plot::ShapesPlot::SIZE)?;
                let model = load_model(a.input.robot.as_deref(), Profile::Exact)?;
                let t = read_to_plot(&a.input)?;
                let picture = super::plot_shapes::shapes_plot(
                    &a.shapes,
                    &a.input,
                    &model,
                    &t,
                    title(&a.input.file),
                )?;
                plot::render(&picture, &a.out.out, size)?;
                done(&a.out.out, size)
            }
            PlotWhat::Robot(a) => {
                let size = a.out.resolve(RobotPlot::SIZE)?;
                let at = a.at.as_deref().map(parse_fractions).transpose()?;
                let model = load_model(a.input.robot.as_deref(), Profile::Exact)?;
                let t = read_to_plot(&a.input)?;
                let layout = a.input.layout(&model, &t, TaskMode::Full);
                let at = at.unwrap_or_else(|| default_moments(t.rows.len(), layout.as_ref()));
                let picture = RobotPlot {
                    model: &model,
                    trajectory: &t,
                    block: layout.unwrap_or_default(),
                    follows_layout: layout.is_some(),
                    at,
                    title: title(&a.input.file),
                };
                plot::render(&picture, &a.out.out, size)?;
                done(&a.out.out, size)
            }
            PlotWhat::Latency(a) => {
                let size = a.out.resolve(LatencyPlot::SIZE)?;
                let reports = a
                    .reports
                    .iter()
                    .map(|p| LatencyReport::read(p))
                    .collect::<Result<Vec<_>, _>>()?;
                let picture = LatencyPlot {
                    reports,
                    only: a.histograms,
                    log_y: a.log_y,
                };
                picture.panels()?;
                plot::render(&picture, &a.out.out, size)?;
                done(&a.out.out, size)
            }
            PlotWhat::Feed(a) => {
                let size = a.out.resolve(FeedPlot::SIZE)?;
                if is_mcap(&a.input.file) {
                    let recording = read_recording(&a.input.file)?;
                    if recording.ticks.is_empty() {
                        bail!(
                        "{}: the recording has no ticks (a plan's recording?); plot feed draws a run's (--record FILE.mcap on demo, controller or soak)",
                        a.input.file.display()
                    );
                    }
                    let picture = RunFeedPlot {
                        ticks: &recording.ticks,
                        title: title(&a.input.file),
                    };
                    plot::render(&picture, &a.out.out, size)?;
                    return done(&a.out.out, size);
                }
                if a.input.timing() != Timing::Feed {
                    bail!("--timing {}: deburr plot feed draws a plan of the feed timing (the default; --feed-mm-s MM_S its feed), the commanded feed and the rows' layout", a.input.timing());
                }
                let model = load_model(a.input.robot.as_deref(), Profile::Exact)?;
                let t = read_to_plot(&a.input)?;
                let Some(layout) = a.input.layout(&model, &t, TaskMode::Full) else {
                    bail!("{}", a.input.not_whole_turns(&t));
                };
                let picture = FeedPlot {
                    model: &model,
                    trajectory: &t,
                    layout,
                    title: title(&a.input.file),
                };
                plot::render(&picture, &a.out.out, size)
                    .with_context(|| format!("plotting {}", a.input.file.display()))?;
                done(&a.out.out, size)
            }
            PlotWhat::Errors(a) => {
                let size = a.out.resolve(ErrorsPlot::SIZE)?;
                let model = load_model(a.input.robot.as_deref(), Profile::Exact)?;
                let t = read_to_plot(&a.input)?;
                let Some(layout) = a.input.layout(&model, &t, a.task) else {
                    bail!("{}", a.input.not_whole_turns(&t));
                };
                let picture = ErrorsPlot {
                    trajectory: &t,
                    check: PathCheck::new(&model, layout, a.task, Tolerances::default()),
                    title: title(&a.input.file),
                };
                plot::render(&picture, &a.out.out, size)
                    .with_context(|| format!("plotting {}", a.input.file.display()))?;
                done(&a.out.out, size)
            }
        }
    }
}
