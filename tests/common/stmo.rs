//! Helpers for the Stream Motion tests: a free loopback address for an emulator, the emulator
//! as a real `deburr robot-sim` process, and a jerk-limited joint trajectory to stream.

use super::Proc;
use deburr::kinematics::{Joints, RobotModel, JOINTS};
use deburr::link::AxisLimits;
use deburr::link::JointMove;
use deburr::link::{CyclePosition, CycleSource};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The SCHED_FIFO priority the tests ask for the emulator and the link (refused: normal
/// scheduler).
pub const RT_PRIORITY: &str = "20";

/// A loopback address (127.a.b.1) whose Stream Motion port 60015 is free: fanuc_ucl's client
/// always sends to that port, so each emulator needs an address of its own. The second octet
/// comes from the process id, the third from a counter, so parallel tests do not collide.
pub fn free_robot_address() -> IpAddr {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let a = (std::process::id() % 200 + 20) as u8;
    loop {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let ip = Ipv4Addr::new(127, a, (n % 250 + 1) as u8, (n / 250 % 250 + 1) as u8);
        if UdpSocket::bind(SocketAddr::new(ip.into(), 60015)).is_ok() {
            return ip.into();
        }
        assert!(n < 10_000, "no free loopback address for an emulator");
    }
}

/// What an emulator process left.
pub struct SimEnd {
    /// Exit status, stdout (as read) and stderr.
    pub output: Output,
    /// The JSON report (Null when none was written).
    pub report: serde_json::Value,
    /// The record of executed positions, when written.
    pub record: Option<deburr::trj::Trajectory>,
}

/// A `deburr robot-sim` process on a free loopback address, its stdout read as it comes.
pub struct RobotSim {
    /// Where it listens (port 60015).
    pub addr: IpAddr,
    /// Its JSON report.
    pub report: PathBuf,
    /// Its record of executed positions (read by [`RobotSim::finish`]).
    record: PathBuf,
    process: Proc,
    _dir: tempfile::TempDir,
}

impl RobotSim {
    /// Starts `deburr robot-sim` with `args` (besides --listen, --report, --record) and waits
    /// until it listens. Without a `--robot` in `args` it emulates the seed's table, which the
    /// tests' jobs are planned with unless they name a model (the built-in default is the
    /// M-16iB/20).
    pub fn start(args: &[&str]) -> RobotSim {
        let addr = free_robot_address();
        let dir = tempfile::tempdir().expect("temp dir");
        let report = dir.path().join("sim.json");
        let record = dir.path().join("sim.trj");
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_deburr"));
        cmd.arg("robot-sim")
            .arg("--listen")
            .arg(addr.to_string())
            .arg("--report")
            .arg(&report)
            .arg("--record")
            .arg(&record)
            // A robot controller is hard real-time: its emulator asks SCHED_FIFO (and runs on
            // the normal scheduler where that is refused).
            .args(["--rt-priority", RT_PRIORITY])
            .args(args);
        if !args.contains(&"--robot") {
            cmd.args(["--robot", "seed"]);
        }
        let sim = RobotSim {
            addr,
            report,
            record,
            process: Proc::spawn(cmd),
            _dir: dir,
        };
        sim.wait_line("robot-sim: listening", Duration::from_secs(10));
        sim
    }

    /// The first stdout line starting with `prefix`, waiting up to `timeout`.
    pub fn wait_line(&self, prefix: &str, timeout: Duration) -> String {
        self.process.wait_line(prefix, timeout)
    }

    /// The client's address, once one started a session.
    pub fn client(&self) -> SocketAddr {
        let line = self.wait_line("robot-sim: client ", Duration::from_secs(10));
        line["robot-sim: client ".len()..]
            .trim()
            .parse()
            .expect("an address")
    }

    /// Sends a signal to the emulator.
    pub fn signal(&self, sig: i32) {
        self.process.signal(sig);
    }

    /// Waits for the emulator to end (at most `timeout`), returning its output, its JSON
    /// report and its record (when written).
    pub fn finish(self, timeout: Duration) -> SimEnd {
        let output = self.process.wait(timeout);
        let report = super::json_if_written(&self.report);
        let record = deburr::trj::read_file(&self.record, None).ok();
        SimEnd {
            output,
            report,
            record,
        }
    }
}

/// A test job: rest-to-rest jerk-limited joint moves through waypoints (each the septic of
/// `deburr::link::approach`, in the model's joint space at `fraction` of its limits), sampled
/// at the robot's cycle. The positions are computed up front, so the tick only indexes them.
#[derive(Clone)]
pub struct WaypointJob {
    /// Every position, job cycle 0 first.
    pub rows: Vec<Joints>,
    /// The latest job cycle the link has asked for (shared by the clones): where the stream is.
    pub asked: Arc<AtomicU64>,
}

impl WaypointJob {
    /// Through `waypoints` (DH radians), at `fraction` of `model`'s limits, at cycle `dt` s.
    pub fn new(model: &RobotModel, waypoints: &[Joints], fraction: f64, dt: f64) -> WaypointJob {
        WaypointJob::holding(model, waypoints, fraction, dt, 0)
    }

    /// The same, holding `hold` cycles at rest at each waypoint between two moves (a stopped
    /// job: the held position, commanded every cycle).
    pub fn holding(
        model: &RobotModel,
        waypoints: &[Joints],
        fraction: f64,
        dt: f64,
        hold: usize,
    ) -> WaypointJob {
        let limits = AxisLimits::of_model(model).scaled(fraction);
        let deg = |q: &Joints| -> [f64; JOINTS] { std::array::from_fn(|i| q[i].to_degrees()) };
        let mut rows = vec![waypoints[0]];
        for (i, pair) in waypoints.windows(2).enumerate() {
            if i > 0 {
                rows.extend(std::iter::repeat_n(pair[0], hold));
            }
            let m = JointMove::plan(deg(&pair[0]), deg(&pair[1]), &limits, dt);
            for n in 1..=m.cycles() {
                let d = m.at(n);
                rows.push(Joints::from_fn(|i, _| d[i].to_radians()));
            }
        }
        WaypointJob {
            rows,
            asked: Arc::default(),
        }
    }

    /// Its duration in cycles.
    pub fn cycles(&self) -> usize {
        self.rows.len()
    }
}

impl CycleSource for WaypointJob {
    fn position(&mut self, k: u64) -> CyclePosition {
        self.asked.fetch_max(k, Ordering::Relaxed);
        let last = self.rows.len() - 1;
        let i = (k as usize).min(last);
        CyclePosition {
            joints: self.rows[i],
            last: i == last,
        }
    }
}

/// Another sender on loopback: well-formed robot statuses to the link's `client` port and to
/// the robot's, every 2 ms until `stop`; returns how many of each it sent.
pub fn foreign_sender(
    client: SocketAddr,
    robot: IpAddr,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<u64> {
    use fanuc_ucl::stmo::proto::{RobotStatusPacket, RxPackets};
    std::thread::spawn(move || {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut buf = [0u8; 512];
        let (mut sent, mut seq) = (0u64, 1_000_000u32);
        while !stop.load(Ordering::Relaxed) {
            seq += 1;
            let status = RobotStatusPacket::new(seq, 0b0111, 0, [5.0; 9]);
            let n = RxPackets::RobotStatus(status)
                .encode_into(2, &mut buf)
                .unwrap();
            let _ = socket.send_to(&buf[..n], client);
            let _ = socket.send_to(&buf[..n], (robot, 60015));
            sent += 1;
            // Not a wait: the intruder's own rate, a status every 2 ms.
            std::thread::sleep(Duration::from_millis(2));
        }
        sent
    })
}
