//! `link_turnaround`: the Stream Motion link's turnaround (robot status received to the command
//! for that cycle sent, as fanuc_ucl's driver thread does it, measured by the link's telemetry
//! sink) and the status inter-arrival, with the real link client (`deburr::link::RobotLink`)
//! streaming a jerk-limited job to the robot emulator in another process (this binary
//! re-executed with `--role robot`, the same code as `deburr robot-sim`) over loopback UDP.
//!
//! ```text
//! cargo run --release -p deburr-bench --bin link_turnaround -- [--seconds 10]
//!     [--cycle-ms 8,4,2] [--start-move 3] [--conditions idle,loaded] [--load auto]
//! ```

#[path = "../load/mod.rs"]
mod load;

use clap::{Parser, ValueEnum};
use deburr::kinematics::{Joints, RobotModel, JOINTS};
use deburr::link::AxisLimits;
use deburr::link::JointMove;
use deburr::link::{serve_emulator, Emulator, EmulatorConfig, ServeOptions};
use deburr::link::{CyclePosition, CycleSource};
use deburr::link::{LinkOptions, RobotLink};
use load::children::{self, WaitError};
use load::stress::{self, LoadChoice};
use load::{interrupt, machine, us};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket};
use std::process::{Command, ExitCode};
use std::time::{Duration, Instant};

/// Counts the tick thread's allocations for the report.
#[global_allocator]
static ALLOCATOR: deburr::alloc_count::CountingAllocator = deburr::alloc_count::CountingAllocator;

/// Turnaround of the Stream Motion link against the robot emulator, over loopback UDP.
#[derive(Parser, Debug)]
#[command(name = "link_turnaround", about, long_about = None)]
struct Args {
    /// Seconds of streaming per run.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Robot cycles to run, in ms.
    #[arg(long, value_delimiter = ',', default_values_t = [8.0, 4.0, 2.0])]
    cycle_ms: Vec<f64>,
    /// The robot's $STMO.$START_MOVE.
    #[arg(long, default_value_t = 3)]
    start_move: u8,
    /// Conditions to run.
    #[arg(long, value_delimiter = ',', default_values = ["idle", "loaded"])]
    conditions: Vec<Condition>,
    /// SCHED_FIFO priority for the link's driver thread and tick (and the emulator's loop).
    #[arg(long)]
    rt_priority: Option<u8>,
    /// CPU load for `loaded`.
    #[arg(long, value_enum, default_value = "auto")]
    load: LoadChoice,
    /// Internal: run as the robot emulator.
    #[arg(long, hide = true)]
    role: Option<String>,
    /// Internal: the emulator's address.
    #[arg(long, hide = true)]
    listen: Option<IpAddr>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Condition {
    /// Nothing else running (besides whatever the machine runs).
    Idle,
    /// Every CPU busy with a CPU hog.
    Loaded,
}

/// A back-and-forth of J1 and J4 at half the limits, precomputed so the tick only indexes it.
struct Swing {
    rows: Vec<Joints>,
}

impl Swing {
    fn new(model: &RobotModel, start: Joints, dt: f64, seconds: f64) -> Swing {
        let limits = AxisLimits::of_model(model).scaled(0.5);
        let deg = |q: &Joints| -> [f64; JOINTS] { std::array::from_fn(|i| q[i].to_degrees()) };
        let mut rows = vec![start];
        let mut far = start;
        far[0] += 0.35;
        far[3] -= 0.5;
        let mut at = start;
        while (rows.len() as f64) * dt < seconds {
            let to = if at == start { far } else { start };
            let m = JointMove::plan(deg(&at), deg(&to), &limits, dt);
            for n in 1..=m.cycles() {
                let d = m.at(n);
                rows.push(Joints::from_fn(|i, _| d[i].to_radians()));
            }
            at = to;
        }
        Swing { rows }
    }
}

impl CycleSource for Swing {
    fn position(&mut self, k: u64) -> CyclePosition {
        let last = self.rows.len() - 1;
        let i = (k as usize).min(last);
        CyclePosition {
            joints: self.rows[i],
            last: i == last,
        }
    }
}

/// A loopback address whose port 60015 is free.
fn free_address() -> Result<IpAddr, String> {
    let a = (std::process::id() % 200 + 20) as u8;
    for n in 1..250u8 {
        let ip = Ipv4Addr::new(127, a, 200, n);
        if UdpSocket::bind(SocketAddr::new(ip.into(), 60015)).is_ok() {
            return Ok(ip.into());
        }
    }
    Err("no free loopback address for the emulator".into())
}

/// The job's start (the seed's first row, roughly) in the emulator's degrees.
fn start_joints() -> Joints {
    Joints::from([1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493])
}

/// The child: one emulator session; prints its fault count.
fn robot(args: &Args) -> Result<(), String> {
    let listen = args.listen.ok_or("--listen is needed with --role robot")?;
    let model = RobotModel::m16ib();
    let start = model.convention.to_controller_deg(&start_joints());
    let config = EmulatorConfig {
        cycle: Duration::from_secs_f64(args.cycle_ms[0] / 1000.0),
        start_move: args.start_move as u32,
        drops: Vec::new(),
        start_deg: start,
        estop_at: None,
    };
    let mut emulator = Emulator::new(model, config)?;
    if let Some(p) = args.rt_priority {
        let param = libc::sched_param {
            sched_priority: p as libc::c_int,
        };
        // SAFETY: sched_setscheduler on this thread with a valid parameter.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
            eprintln!("the emulator's SCHED_FIFO {p} was refused");
        }
    }
    let socket = UdpSocket::bind(SocketAddr::new(listen, 60015)).map_err(|e| e.to_string())?;
    println!("listening");
    serve_emulator(
        &socket,
        &mut emulator,
        ServeOptions {
            client_timeout: Duration::from_secs(3),
            stop_requested: &|| false,
            on_client: &mut |_| {},
        },
    )
    .map_err(|e| e.to_string())?;
    let r = emulator.report();
    println!(
        "faults {} late {} finished {} {}",
        r.faults.len(),
        r.late_cycles,
        r.finished,
        r.faults
            .first()
            .map_or(String::new(), |f| format!("{} {}", f.code, f.detail))
    );
    Ok(())
}

/// One run; a table row.
fn run(args: &Args, condition: Condition, cycle_ms: f64) -> Result<String, String> {
    let addr = free_address()?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut cmd = Command::new(exe);
    cmd.args(["--role", "robot", "--listen", &addr.to_string()])
        .args(["--cycle-ms", &cycle_ms.to_string()])
        .args(["--start-move", &args.start_move.to_string()]);
    if let Some(p) = args.rt_priority {
        cmd.args(["--rt-priority", &p.to_string()]);
    }
    let dir = std::env::temp_dir().join(format!("link_turnaround-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut child = children::spawn("robot", cmd, Some(&dir))?;
    let deadline = Instant::now() + Duration::from_secs(10);
    while !child.stdout_text().contains("listening") {
        if !child.running() || Instant::now() > deadline {
            return Err(format!(
                "the emulator did not start: {}",
                child.stderr_tail(3)
            ));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let model = RobotModel::m16ib();
    let options = LinkOptions {
        start_move: args.start_move,
        rt_priority: args.rt_priority,
        ..LinkOptions::new(addr)
    };
    let link = RobotLink::connect(&model, options).map_err(|e| e.to_string())?;
    let job = Swing::new(
        &model,
        start_joints(),
        link.cycle().as_secs_f64(),
        args.seconds,
    );
    link.check_fit(job.rows.iter().copied())
        .map_err(|e| e.to_string())?;
    let outcome = link.run(job).map_err(|e| e.to_string())?;
    match child.wait_until(Instant::now() + Duration::from_secs(10)) {
        Ok(_) => {}
        Err(WaitError::Timeout) => return Err("the emulator did not end".into()),
        Err(WaitError::Interrupted) => return Err("interrupted".into()),
    }
    let robot = child.stdout_text();
    let robot = robot
        .lines()
        .find(|l| l.starts_with("faults"))
        .unwrap_or("?");
    let r = &outcome.report;
    let t = outcome.turnaround.histogram();
    let c = outcome.cycle_time.histogram();
    let q = |h: &hdrhistogram::Histogram<u64>, q: f64| us(h.value_at_quantile(q));
    Ok(format!(
        "| {:?} | {cycle_ms} | {} | {} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {robot} |",
        condition,
        r.robot_cycles,
        q(t, 0.5),
        q(t, 0.99),
        q(t, 0.999),
        us(t.max()),
        t.len(),
        q(c, 0.5),
        q(c, 0.999),
        us(c.max()),
        r.tick_allocations.map_or("-".into(), |a| a.to_string()),
        if outcome.finished() {
            "yes"
        } else {
            r.ending.as_str()
        },
    ))
}

fn main() -> ExitCode {
    if std::env::args().nth(1).as_deref() == Some(stress::SPIN_ARG) {
        stress::spin_forever();
    }
    let args = Args::parse();
    if args.rt_priority.is_some() {
        // Real-time threads must not wait for a page to come back from disk.
        // SAFETY: mlockall with flags only.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            eprintln!("mlockall refused: {}", std::io::Error::last_os_error());
        }
    }
    if args.role.as_deref() == Some("robot") {
        return match robot(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        };
    }
    interrupt::install();
    println!("{}", load::command_line("link_turnaround"));
    println!("{}", machine::describe());
    println!();
    println!("| condition | cycle ms | robot cycles | turnaround p50 us | p99 us | p99.9 us | max us | samples | cycle time p50 / p99.9 / max us | tick allocations | finished | emulator |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failed = false;
    for &condition in &args.conditions {
        let _load = match condition {
            Condition::Idle => None,
            Condition::Loaded => match stress::start(args.load, load::online_cpus()) {
                Ok(l) => Some(l),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            },
        };
        for &cycle_ms in &args.cycle_ms {
            if interrupt::requested() {
                return ExitCode::FAILURE;
            }
            match run(&args, condition, cycle_ms) {
                Ok(row) => println!("{row}"),
                Err(e) => {
                    println!("| {condition:?} | {cycle_ms} | failed: {e} |");
                    failed = true;
                }
            }
        }
    }
    println!("\nload average at the end: {}", machine::loadavg());
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
