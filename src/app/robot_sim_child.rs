//! The robot emulator (`deburr robot-sim`) as a child process on a loopback address of its
//! own, for `deburr demo --robot-sim` and `deburr soak --robot-sim`: its report and its record
//! of executed positions read back when it ends.

use crate::trj::Trajectory;
use std::io::{BufRead, BufReader};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How the emulator child is started.
#[derive(Clone, Debug)]
pub struct SimSetup {
    /// The `deburr` executable.
    pub exe: PathBuf,
    /// Its robot model file (`None`: the built-in model).
    pub robot: Option<PathBuf>,
    /// The robot's cycle, ms.
    pub cycle_ms: f64,
    /// Its `$START_MOVE`.
    pub start_move: u8,
    /// Where the arm starts, controller degrees.
    pub start_deg: [f64; 6],
    /// Where its report and record go.
    pub dir: PathBuf,
}

/// A running emulator child.
pub struct SimChild {
    /// Where it listens (port 60015).
    pub addr: IpAddr,
    report: PathBuf,
    record: PathBuf,
    child: Child,
}

/// What the emulator left.
pub struct SimEnd {
    /// Its JSON report.
    pub report: serde_json::Value,
    /// Its record of executed positions (model DH radians, header dt = the cycle).
    pub record: Option<Trajectory>,
    /// Its summary line.
    pub summary: String,
}

/// A loopback address whose Stream Motion port is free (fanuc_ucl's client always sends to
/// port 60015, so an emulator needs an address of its own).
pub fn free_loopback_address() -> Option<IpAddr> {
    let a = (std::process::id() % 200 + 20) as u8;
    (0..2000u32).find_map(|n| {
        let ip = Ipv4Addr::new(127, a, (n % 250 + 1) as u8, (200 + n / 250) as u8);
        UdpSocket::bind(SocketAddr::new(ip.into(), 60015))
            .ok()
            .map(|_| ip.into())
    })
}

impl SimChild {
    /// Starts the emulator and waits (up to 10 s) until it listens.
    pub fn start(setup: &SimSetup) -> Result<SimChild, String> {
        let addr = free_loopback_address().ok_or("no free loopback address for the emulator")?;
        let report = setup.dir.join("robot-sim.json");
        let record = setup.dir.join("robot-sim.trj");
        let start = setup
            .start_deg
            .iter()
            .map(|d| format!("{d}"))
            .collect::<Vec<_>>()
            .join(",");
        let mut cmd = Command::new(&setup.exe);
        cmd.arg("robot-sim")
            .arg("--listen")
            .arg(addr.to_string())
            .arg("--cycle-ms")
            .arg(setup.cycle_ms.to_string())
            .arg("--start-move")
            .arg(setup.start_move.to_string())
            .arg("--start-deg")
            .arg(start)
            .arg("--report")
            .arg(&report)
            .arg("--record")
            .arg(&record);
        if let Some(r) = &setup.robot {
            cmd.arg("--robot").arg(r);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| format!("cannot start deburr robot-sim: {e}"))?;
        let stdout = child.stdout.take().expect("piped");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(l) if l.starts_with("robot-sim: listening") => {
                    eprintln!("{l}");
                    break;
                }
                Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    let _ = child.wait();
                    return Err("deburr robot-sim ended before it listened".into());
                }
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                return Err("deburr robot-sim did not listen within 10 s".into());
            }
        }
        // Its later lines (the summary) go to stderr, as this process's own.
        std::thread::spawn(move || {
            for line in rx {
                eprintln!("{line}");
            }
        });
        Ok(SimChild {
            addr,
            report,
            record,
            child,
        })
    }

    /// Waits (up to `timeout`, then SIGTERM and a second `timeout`) for the emulator to end
    /// and reads what it left.
    pub fn finish(mut self, timeout: Duration) -> SimEnd {
        let wait = |child: &mut Child, t: Duration| {
            let start = Instant::now();
            while start.elapsed() < t {
                if let Ok(Some(_)) = child.try_wait() {
                    return true;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            false
        };
        if !wait(&mut self.child, timeout) {
            // SAFETY: kill(2) on our own child.
            unsafe {
                libc::kill(self.child.id() as i32, libc::SIGTERM);
            }
            if !wait(&mut self.child, timeout) {
                let _ = self.child.kill();
            }
        }
        let _ = self.child.wait();
        let report = read_json(&self.report);
        let record = crate::trj::read_file(&self.record, None).ok();
        let summary = format!(
            "robot-sim: {} cycles, {} commands, {} executed, faults {}, max ratio {}",
            report["cycles"],
            report["commands"],
            report["executed"],
            report["faults"],
            report["max_ratio"]
        );
        SimEnd {
            report,
            record,
            summary,
        }
    }
}

fn read_json(path: &Path) -> serde_json::Value {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null)
}
