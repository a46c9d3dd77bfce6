//! The "both cores loaded" condition: `stress-ng --cpu N` when it is installed, else N copies of
//! a built-in busy loop (this binary re-executed with [`SPIN_ARG`]). Ended when [`Load`] drops.

use super::children::{self, Guarded};
use std::process::{Command, Stdio};
use std::time::Duration;

/// First argument that makes a benchmark binary run [`spin_forever`] instead of its main.
pub const SPIN_ARG: &str = "--internal-spin";

/// Which CPU load to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LoadChoice {
    /// stress-ng if installed, else the built-in busy loop.
    Auto,
    /// `stress-ng --cpu N` (an error if it is not installed).
    StressNg,
    /// N busy-looping child processes.
    Builtin,
}

/// A running CPU load; its processes end when it drops.
pub struct Load {
    procs: Vec<Guarded>,
    /// What runs, e.g. `stress-ng --cpu 2`.
    pub description: String,
}

/// Whether `stress-ng` runs on this machine.
pub fn stress_ng_installed() -> bool {
    Command::new("stress-ng")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Starts `cpus` CPU hogs of the chosen kind and checks that they are running after a second.
pub fn start(choice: LoadChoice, cpus: usize) -> Result<Load, String> {
    let use_stress = match choice {
        LoadChoice::Auto => stress_ng_installed(),
        LoadChoice::StressNg if !stress_ng_installed() => {
            return Err("--load stress-ng: stress-ng is not installed (apt-get install -y stress-ng), or use --load builtin".into())
        }
        LoadChoice::StressNg => true,
        LoadChoice::Builtin => false,
    };
    let mut load = if use_stress {
        let mut cmd = Command::new("stress-ng");
        cmd.args(["--cpu", &cpus.to_string(), "--quiet"]);
        Load {
            procs: vec![children::spawn("stress-ng", cmd, None)?],
            description: format!("stress-ng --cpu {cpus}"),
        }
    } else {
        let exe = std::env::current_exe()
            .map_err(|e| format!("cannot find this benchmark's binary: {e}"))?;
        let mut procs = Vec::new();
        for i in 0..cpus {
            let mut cmd = Command::new(&exe);
            cmd.arg(SPIN_ARG);
            procs.push(children::spawn(&format!("spin{i}"), cmd, None)?);
        }
        Load {
            procs,
            description: format!("built-in busy loop x {cpus} processes (stress-ng not installed)"),
        }
    };
    std::thread::sleep(Duration::from_secs(1));
    if let Some(dead) = load.procs.iter().find(|p| !p.running()) {
        let name = dead.name().to_owned();
        load.stop();
        return Err(format!("the CPU load ({name}) exited at once"));
    }
    Ok(load)
}

impl Load {
    /// Ends the load now (also done on drop).
    pub fn stop(&mut self) {
        for p in &mut self.procs {
            p.stop(Duration::from_secs(3));
        }
        self.procs.clear();
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Busy-loops until killed (or until the parent dies: the parent-death signal is SIGTERM).
pub fn spin_forever() -> ! {
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    loop {
        for _ in 0..1_000_000 {
            x = std::hint::black_box(x ^ (x << 13) ^ (x >> 7) ^ (x << 17));
        }
    }
}
