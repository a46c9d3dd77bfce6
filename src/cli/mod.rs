//! The command line: clap definitions, one file per subcommand. Only the binary uses it.

mod approach_args;
mod check;
mod collision_args;
mod common;
mod config;
mod controller;
mod demo;
mod feed;
mod monitor;
mod plan;
mod planner;
mod plot;
mod plot_shapes;
mod reach_map;
mod robot_sim;
mod soak;
mod stream_args;

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::process::ExitCode;

/// Plans and streams the joint setpoints of a FANUC M-16iB deburring a spherical block.
#[derive(Parser)]
#[command(name = "deburr", version, about, long_about = None)]
pub struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the whole job offline and write a .trj file with a summary.
    Plan(plan::PlanCmd),
    /// Read any .trj file and report limit, speed and (on the default layout) path errors.
    Check(check::CheckCmd),
    /// Write the commented default job config (--print-default), or check one (--check FILE).
    Config(config::ConfigCmd),
    /// Stream the plan to a controller over iceoryx2, up to the lookahead ahead.
    Planner(planner::PlannerCmd),
    /// Take the checked setpoints and command the arm along them (a braking reserve, the feed
    /// override, a controlled stop); report latency histograms and the commanded motion.
    Controller(controller::ControllerCmd),
    /// The main job on its defaults: planner child process plus controller in the foreground.
    Demo(demo::DemoCmd),
    /// Change a running controller's feed override (1-100 % of the plan's speed).
    Feed(feed::FeedCmd),
    /// Serve a running controller's live view to Foxglove (WebSocket, default 127.0.0.1:8765).
    Monitor(monitor::MonitorCmd),
    /// Draw a picture (PNG or SVG) of a trajectory or of latency reports.
    Plot(plot::PlotCmd),
    /// Run the whole job with the real processes and check it: order, underruns, targets, memory.
    Soak(soak::SoakCmd),
    /// Where the block can stand: plan the job at every block centre of a grid and say why not.
    ReachMap(reach_map::ReachMapCmd),
    /// Emulate a FANUC Stream Motion robot controller on UDP (to test a link before a robot moves).
    RobotSim(robot_sim::RobotSimCmd),
}

/// Parses a command line (the program's name first) as `deburr` does, without running it.
pub fn parse<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    Cli::try_parse_from(args)
}

/// Runs the command line and returns the process exit code (1 on any failure).
pub fn main() -> ExitCode {
    let cli = parse(std::env::args_os()).unwrap_or_else(|e| e.exit());
    common::init_logging(cli.verbose);
    let result = match cli.command {
        Command::Plan(cmd) => cmd.run(),
        Command::Check(cmd) => cmd.run(),
        Command::Config(cmd) => cmd.run(),
        Command::Planner(cmd) => cmd.run(),
        Command::Controller(cmd) => cmd.run(),
        Command::Demo(cmd) => cmd.run(),
        Command::Feed(cmd) => cmd.run(),
        Command::Monitor(cmd) => cmd.run(),
        Command::Plot(cmd) => cmd.run(),
        Command::Soak(cmd) => cmd.run(),
        Command::RobotSim(cmd) => cmd.run(),
        Command::ReachMap(cmd) => cmd.run(),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
