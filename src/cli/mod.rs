//! The command line: clap definitions, one file per subcommand. Only the binary uses it.

mod check;
mod common;
mod plan;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Plans and streams the joint setpoints of a FANUC M-16iB deburring a spherical block.
#[derive(Parser)]
#[command(name = "deburr", version, about, long_about = None)]
struct Cli {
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
}

/// Runs the command line and returns the process exit code (1 on any failure).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    common::init_logging(cli.verbose);
    let result = match cli.command {
        Command::Plan(cmd) => cmd.run(),
        Command::Check(cmd) => cmd.run(),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
