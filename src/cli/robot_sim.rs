//! `deburr robot-sim`: a FANUC Stream Motion robot controller emulated on UDP, to run a link
//! client against before a real robot moves.

use super::common::load_model;
use anyhow::{bail, Context, Result};
use clap::Args;
use deburr::app::write_atomically;
use deburr::job::Profile;
use deburr::link::{serve_emulator, DropRule, Emulator, EmulatorConfig, ServeOptions};
use deburr::trj;
use std::io::Write;
use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// The Stream Motion port: FANUC controllers listen on it, and fanuc_ucl's client always sends
/// to it.
const STMO_PORT: u16 = 60015;

/// Options of `deburr robot-sim`.
#[derive(Args)]
pub struct RobotSimCmd {
    /// Address to listen on: IP or IP:PORT [port default 60015, the only one fanuc_ucl's
    /// client sends to; loopback 127.x.y.z addresses let several emulators run side by side].
    #[arg(long, value_name = "ADDR")]
    listen: String,
    /// Interpolation cycle in milliseconds (a robot runs at 8, 4 or 2).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 8.0,
        allow_negative_numbers = true
    )]
    cycle_ms: f64,
    /// Robot model whose limits the robot enforces and reports: a TOML file, or a built-in
    /// model, m16ib20 or seed [default: m16ib20].
    #[arg(long, value_name = "FILE|NAME")]
    robot: Option<PathBuf>,
    /// `$STMO.$START_MOVE`: commands queued before the robot moves (1-10).
    #[arg(long, value_name = "N", default_value_t = 1)]
    start_move: u32,
    /// Write the JSON report here (cycles, commands, faults, max_ratio, finished, ...).
    #[arg(long, value_name = "F.json")]
    report: Option<PathBuf>,
    /// Write the executed positions here, one row per cycle (.trj in the model's DH radians,
    /// header dt = the cycle).
    #[arg(long, value_name = "F.trj")]
    record: Option<PathBuf>,
    /// Leave statuses unsent (they still count as announced): EVERY (every EVERY-th) or
    /// FROM:COUNT (COUNT in a row from sequence FROM). Repeatable.
    #[arg(long, value_name = "EVERY|FROM:COUNT")]
    drop_status: Vec<String>,
    /// Where the arm stands at power-on: six angles in the controller's degrees (as its pendant
    /// shows them), comma-separated [default: all 0].
    #[arg(long, value_name = "J1,..,J6", allow_hyphen_values = true)]
    start_deg: Option<String>,
    /// Press the e-stop at this cycle (status sequence number): SYSRDY and ready bits drop.
    #[arg(long, value_name = "CYCLE")]
    estop_at: Option<u32>,
    /// Run the robot's cycle loop at this SCHED_FIFO priority (1-99), memory locked, as a robot
    /// controller's is hard real-time [default: the normal scheduler].
    #[arg(long, value_name = "P")]
    rt_priority: Option<u8>,
    /// End the session when the client has sent nothing for this many seconds.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 2.0,
        allow_negative_numbers = true
    )]
    client_timeout_s: f64,
}

/// `IP` or `IP:PORT`, the port defaulting to 60015.
fn parse_listen(text: &str) -> Result<SocketAddr> {
    if let Ok(ip) = text.parse::<IpAddr>() {
        return Ok(SocketAddr::new(ip, STMO_PORT));
    }
    text.parse::<SocketAddr>().map_err(|_| {
        anyhow::anyhow!(
            "--listen {text}: not an address; accepted: an IP address (port 60015) or IP:PORT, e.g. 127.0.0.2 or 127.0.0.2:60015"
        )
    })
}

fn parse_start(text: &str) -> Result<[f64; 6]> {
    let values: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || {
        anyhow::anyhow!(
            "--start-deg {text}: accepted six finite angles in degrees separated by commas, e.g. 0,0,0,0,-90,0"
        )
    };
    if values.len() != 6 {
        return Err(bad());
    }
    let mut out = [0.0; 6];
    for (o, v) in out.iter_mut().zip(values) {
        *o = v
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(bad)?;
    }
    Ok(out)
}

impl RobotSimCmd {
    /// Serves one session, writes the report and the record; exit 1 if the robot faulted.
    pub fn run(self) -> Result<ExitCode> {
        let listen = parse_listen(&self.listen)?;
        if !(self.cycle_ms.is_finite() && (0.5..=100.0).contains(&self.cycle_ms)) {
            bail!(
                "--cycle-ms {}: accepted a number of milliseconds from 0.5 to 100 (a robot runs at 8, 4 or 2)",
                self.cycle_ms
            );
        }
        if !(self.client_timeout_s.is_finite() && self.client_timeout_s > 0.0) {
            bail!(
                "--client-timeout-s {}: accepted a number of seconds above 0",
                self.client_timeout_s
            );
        }
        if let Some(p) = self.rt_priority {
            if !(1..=99).contains(&p) {
                bail!("--rt-priority {p}: accepted a SCHED_FIFO priority from 1 to 99");
            }
        }
        let drops = self
            .drop_status
            .iter()
            .map(|d| DropRule::parse(d).map_err(|e| anyhow::anyhow!("--drop-status {e}")))
            .collect::<Result<Vec<_>>>()?;
        let start_deg = match &self.start_deg {
            Some(text) => parse_start(text)?,
            None => [0.0; 6],
        };
        let model = load_model(self.robot.as_deref(), Profile::Exact)?;
        let name = model.name.clone();
        let config = EmulatorConfig {
            cycle: Duration::from_secs_f64(self.cycle_ms / 1000.0),
            start_move: self.start_move,
            drops,
            start_deg,
            estop_at: self.estop_at,
        };
        let mut emulator = Emulator::new(model, config)
            .map_err(|e| anyhow::anyhow!("the robot cannot be set up: {e}"))?;
        let socket =
            UdpSocket::bind(listen).with_context(|| format!("cannot listen on {listen} (UDP)"))?;
        deburr::stream::install_stop_handlers();
        if let Some(p) = self.rt_priority {
            real_time(p);
        }
        println!(
            "robot-sim: listening on {listen} ({name}, cycle {} ms, START_MOVE {})",
            self.cycle_ms, self.start_move
        );
        if listen.port() != STMO_PORT {
            println!("robot-sim: note: Stream Motion clients (fanuc_ucl's) send to port {STMO_PORT} only");
        }
        let _ = std::io::stdout().flush();
        let mut on_client = |addr: SocketAddr| {
            println!("robot-sim: client {addr}");
            let _ = std::io::stdout().flush();
        };
        serve_emulator(
            &socket,
            &mut emulator,
            ServeOptions {
                client_timeout: Duration::from_secs_f64(self.client_timeout_s),
                stop_requested: &deburr::stream::stop_requested,
                on_client: &mut on_client,
            },
        )
        .with_context(|| format!("the UDP loop on {listen} failed"))?;
        let report = emulator.report();
        if let Some(path) = &self.report {
            let json = serde_json::to_string_pretty(report).expect("report serialises");
            write_atomically(path, json.as_bytes())?;
        }
        if let Some(path) = &self.record {
            trj::write_file(path, self.cycle_ms / 1000.0, emulator.record())?;
        }
        println!(
            "robot-sim: {} cycles, {} commands, {} executed, finished {}, max ratio v {:.3} a {:.3} j {:.3}, {} faults, {} foreign packets; {}",
            report.cycles,
            report.commands,
            report.executed,
            report.finished,
            report.max_ratio.velocity,
            report.max_ratio.acceleration,
            report.max_ratio.jerk,
            report.faults.len(),
            report.foreign_packets,
            report.ending
        );
        for f in &report.faults {
            eprintln!(
                "robot-sim: fault {} at cycle {}: {}",
                f.code, f.cycle, f.detail
            );
        }
        Ok(if report.faults.is_empty() {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        })
    }
}

/// SCHED_FIFO at `priority` and all memory locked, or a note of what the OS refused.
fn real_time(priority: u8) {
    let param = libc::sched_param {
        sched_priority: priority as libc::c_int,
    };
    // SAFETY: sched_setscheduler on this thread with a valid parameter; mlockall with flags.
    unsafe {
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
            eprintln!(
                "robot-sim: SCHED_FIFO {priority} refused ({}); running with the normal scheduler",
                std::io::Error::last_os_error()
            );
        }
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) != 0 {
            eprintln!(
                "robot-sim: mlockall refused ({})",
                std::io::Error::last_os_error()
            );
        }
    }
}
