//! `record_cost`: what `--record FILE.mcap` costs the reporter's thread per tick. Records N
//! ticks of a moving arm (the real M-16iB/20's model, a take and a command every tick: the
//! busiest tick there is) with `deburr::report::mcap::Recorder` into a file in the temporary
//! directory, timing each `record` call, then finishes the file. Prints the per-tick times
//! (mean, p50, p99, p99.9, max), the file's bytes per tick and the finish time. The tick itself
//! never runs this code: it only pushes its record to the reporter's queue.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin record_cost -- [--ticks 20000]
//! ```

use clap::Parser;
use deburr::kinematics::RobotModel;
use deburr::report::mcap::{Recorder, RecordingSubject};
use deburr::report::ControllerReport;
use deburr::stream::{Command, MotionState, TickRecord};
use deburr_ipc::Setpoint;
use std::time::Instant;

#[derive(Parser)]
struct Args {
    /// Ticks to record.
    #[arg(long, default_value_t = 20_000)]
    ticks: u64,
}

fn main() {
    let args = Args::parse();
    let model = RobotModel::from_toml_str(
        include_str!("../../../deploy/robots/m16ib20.toml"),
        "m16ib20.toml",
    )
    .expect("the model");
    let path = std::env::temp_dir().join(format!("record_cost_{}.mcap", std::process::id()));
    let subject = RecordingSubject {
        model: &model,
        job: None,
        period_ns: 40_000_000,
    };
    let mut recorder = Recorder::create(&path, &subject).expect("the recording");
    let mut times = Vec::with_capacity(args.ticks as usize);
    for k in 0..args.ticks {
        let phase = k as f64 * 0.01;
        let joints: [f64; 6] = std::array::from_fn(|i| 0.5 * (phase + i as f64).sin());
        let rec = TickRecord {
            tick: k,
            lateness_ns: 20_000 + k % 7 * 1000,
            motion_time_ns: k * 40_000_000,
            consumed: Some(Setpoint {
                seq: k,
                joints,
                solve_ns: 900,
                ..Setpoint::default()
            }),
            command: Some(Command {
                joints,
                at_seq: k.saturating_sub(35),
                plan_seq: k as f64 - 35.0,
                scale: 1.0,
            }),
            motion: MotionState::Running,
            feed_percent: 100,
            ..TickRecord::default()
        };
        let t = Instant::now();
        recorder.record(&rec);
        times.push(t.elapsed().as_nanos() as u64);
    }
    let t = Instant::now();
    recorder
        .finish(&ControllerReport::default())
        .expect("the recording finishes");
    let finish_ms = t.elapsed().as_secs_f64() * 1e3;
    let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    let _ = std::fs::remove_file(&path);
    times.sort_unstable();
    let at = |q: f64| times[((times.len() - 1) as f64 * q) as usize] as f64 / 1e3;
    let mean = times.iter().sum::<u64>() as f64 / times.len() as f64 / 1e3;
    println!(
        "{:<8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>14} {:>11}",
        "ticks", "mean us", "p50 us", "p99 us", "p99.9 us", "max us", "bytes/tick", "finish ms"
    );
    println!(
        "{:<8} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>14.0} {:>11.1}",
        args.ticks,
        mean,
        at(0.5),
        at(0.99),
        at(0.999),
        at(1.0),
        bytes as f64 / args.ticks as f64,
        finish_ms
    );
}
