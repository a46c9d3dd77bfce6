//! `monitor_load`: what `deburr monitor` and its viewers cost the controller (issue 26). In one
//! sitting it runs the real demo (`deburr demo`, planner and controller processes) alternately
//! without observers and with `deburr monitor` and three viewers speaking Foxglove's WebSocket
//! protocol (tests/stream/monitor_client.py: two that read everything, one that subscribes to
//! every channel and never reads again), each run in its own iceoryx2 prefix, and prints the
//! tick lateness of each run from its report (p50, p99, p99.9, max) with the p99.9 ratio of the
//! viewed run to the run before it, and the tick-loop allocations. With `--beside record` the
//! second run of each pair records instead (`deburr demo --record FILE.mcap`): the demo's
//! lateness with and without the recorder, side by side.
//!
//! ```text
//! cargo build --release -p deburr --bin deburr
//! cargo run --release -p deburr-bench --bin monitor_load -- [--runs 3] [--turns 1] [--period-ms 40] [--beside viewers|record]
//! ```
//!
//! Needs python3 with the `websockets` package.

use clap::Parser;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

#[derive(Parser)]
struct Args {
    /// Pairs of runs (without, then with the viewers).
    #[arg(long, default_value_t = 3)]
    runs: u32,
    /// Turns of each demo.
    #[arg(long, default_value_t = 1)]
    turns: u32,
    /// The controller's tick period, ms.
    #[arg(long, default_value_t = 40)]
    period_ms: u32,
    /// The deburr binary [default: target/release/deburr beside this benchmark].
    #[arg(long)]
    deburr: Option<PathBuf>,
    /// Run the demo's controller with `--rt` (SCHED_FIFO, mlockall, a CPU of its own).
    #[arg(long)]
    rt: bool,
    /// What the second run of each pair adds: the monitor and its viewers, or a recording.
    #[arg(long, value_enum, default_value_t = Beside::Viewers)]
    beside: Beside,
}

/// What runs beside the demo in the second run of each pair.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Beside {
    /// `deburr monitor` with two reading viewers and one stalled.
    Viewers,
    /// The demo records its run (`--record FILE.mcap`).
    Record,
}

/// A child whose stdout lines arrive on a channel; killed when dropped.
struct Watched {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Watched {
    fn spawn(mut cmd: Command) -> Watched {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        let out = child.stdout.take().expect("piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Watched { child, lines }
    }

    /// The first stdout line starting with `prefix` (panics after a minute without one).
    fn wait_line(&self, prefix: &str) -> String {
        loop {
            match self.lines.recv_timeout(Duration::from_secs(60)) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => {}
                Err(e) => panic!("no line {prefix:?}: {e}"),
            }
        }
    }

    fn interrupt(&mut self) {
        // SAFETY: kill(2) on a child of ours.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGINT);
        }
        let _ = self.child.wait();
    }
}

impl Drop for Watched {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Tick lateness (p50, p99, p99.9, max, ns) and tick-loop allocations of a demo's report.
struct Run {
    lateness: [u64; 4],
    allocations: u64,
    ticks: u64,
}

fn demo(deburr: &Path, args: &Args, prefix: &str, report: &Path, record: Option<&Path>) -> Run {
    let mut cmd = Command::new(deburr);
    cmd.env("DEBURR_IOX_PREFIX", prefix)
        .args(["demo", "--turns", &args.turns.to_string()])
        .args(["--period-ms", &args.period_ms.to_string(), "--report"])
        .arg(report);
    if let Some(file) = record {
        cmd.arg("--record").arg(file);
    }
    if args.rt {
        cmd.arg("--rt");
    }
    let status = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("run the demo");
    assert!(status.success(), "the demo failed ({status})");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
    let h = &v["histograms"]["tick_lateness_ns"];
    let f = |k: &str| h[k].as_u64().unwrap_or(0);
    Run {
        lateness: [f("p50"), f("p99"), f("p999"), f("max")],
        allocations: v["tick_loop_allocations"].as_u64().unwrap_or(u64::MAX),
        ticks: v["ticks"].as_u64().unwrap_or(0),
    }
}

fn viewed_demo(deburr: &Path, args: &Args, prefix: &str, report: &Path) -> Run {
    let mut monitor = Command::new(deburr);
    monitor
        .env("DEBURR_IOX_PREFIX", prefix)
        .args(["monitor", "--listen", "127.0.0.1:0"]);
    let mut monitor = Watched::spawn(monitor);
    let line = monitor.wait_line("monitor: listening on ws://");
    let url = line
        .split_whitespace()
        .find(|s| s.starts_with("ws://"))
        .expect("an address")
        .to_string();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/stream/monitor_client.py");
    let viewers: Vec<Watched> = ["read", "read", "stall"]
        .iter()
        .map(|mode| {
            let mut c = Command::new("python3");
            c.arg(&script).arg(&url).arg(mode);
            let v = Watched::spawn(c);
            v.wait_line("SUBSCRIBED");
            v
        })
        .collect();
    let run = demo(deburr, args, prefix, report, None);
    drop(viewers);
    monitor.interrupt();
    run
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

fn main() {
    let args = Args::parse();
    let deburr = args.deburr.clone().unwrap_or_else(|| {
        let exe = std::env::current_exe().expect("this binary");
        exe.parent().unwrap().join("deburr")
    });
    assert!(
        deburr.is_file(),
        "{} is missing: cargo build --release -p deburr --bin deburr",
        deburr.display()
    );
    let dir = std::env::temp_dir().join(format!("monitor_load_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "| run | beside the demo | ticks | p50 us | p99 us | p99.9 us | max us | p99.9 ratio | tick-loop allocations |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut ratios = Vec::new();
    for i in 1..=args.runs {
        let mut without_p999 = 0;
        for viewed in [false, true] {
            let prefix = format!("dbml{}_{i}_{}_", std::process::id(), viewed as u8);
            let report = dir.join(format!("report_{i}_{}.json", viewed as u8));
            let recording = dir.join(format!("run_{i}.mcap"));
            let run = match (viewed, args.beside) {
                (false, _) => demo(&deburr, &args, &prefix, &report, None),
                (true, Beside::Viewers) => viewed_demo(&deburr, &args, &prefix, &report),
                (true, Beside::Record) => demo(&deburr, &args, &prefix, &report, Some(&recording)),
            };
            let [p50, p99, p999, max] = run.lateness;
            let ratio = if viewed {
                let r = p999 as f64 / without_p999.max(1) as f64;
                ratios.push(r);
                format!("{r:.2}")
            } else {
                without_p999 = p999;
                "".into()
            };
            println!(
                "| {i} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {ratio} | {} |",
                match (viewed, args.beside) {
                    (false, _) => "none",
                    (true, Beside::Viewers) => "monitor + 2 reading + 1 stalled",
                    (true, Beside::Record) => "--record FILE.mcap",
                },
                run.ticks,
                us(p50),
                us(p99),
                us(p999),
                us(max),
                run.allocations
            );
        }
    }
    ratios.sort_by(f64::total_cmp);
    if let Some(median) = ratios.get(ratios.len() / 2) {
        println!(
            "\nmedian p99.9 ratio (with / without) over {} pairs: {median:.2}",
            ratios.len()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
