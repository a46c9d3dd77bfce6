//! `deburr robot-sim` as a process, driven over real UDP on loopback by a scripted client that
//! speaks the protocol with fanuc_ucl's packet types (its session, report, record and faults),
//! and its refusals of bad arguments.

use crate::common;

use common::stmo::{free_robot_address, RobotSim};
use fanuc_ucl::joints::{JointFormat, JointTemplate};
use fanuc_ucl::stmo::proto::{
    MotionCommandPacket, RobotStatusPacket, RxPackets, StartPacket, StopPacket, TxPackets,
    VersionNumberRequestPacket,
};
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

/// A scripted Stream Motion client on its own socket.
struct Client {
    socket: UdpSocket,
    robot: SocketAddr,
}

impl Client {
    fn new(sim: &RobotSim) -> Client {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        Client {
            socket,
            robot: SocketAddr::new(sim.addr, 60015),
        }
    }

    fn send(&self, packet: TxPackets) {
        let mut buf = [0u8; 512];
        let n = packet.encode_into(2, &mut buf).unwrap();
        self.socket.send_to(&buf[..n], self.robot).unwrap();
    }

    /// A joint command for `seq` (fanuc_ucl's driver stamps the sequence number into the
    /// body's first field; so does this client).
    fn command(&self, seq: u32, deg: [f64; 6]) {
        let pkt =
            MotionCommandPacket::try_from_joints(JointFormat::FanucDeg, JointTemplate::SIX, deg)
                .unwrap();
        let mut buf = [0u8; 512];
        let n = TxPackets::MotionCommand(pkt)
            .encode_into(2, &mut buf)
            .unwrap();
        buf[8..12].copy_from_slice(&seq.to_be_bytes());
        self.socket.send_to(&buf[..n], self.robot).unwrap();
    }

    fn receive(&self) -> RxPackets {
        let mut buf = [0u8; 2048];
        let (n, from) = self
            .socket
            .recv_from(&mut buf)
            .expect("a packet from the robot");
        assert_eq!(from, self.robot);
        RxPackets::decode_from(&buf[..n]).expect("a Stream Motion packet")
    }

    fn status(&self) -> RobotStatusPacket {
        loop {
            if let RxPackets::RobotStatus(s) = self.receive() {
                return s;
            }
        }
    }
}

#[test]
fn a_session_answers_version_and_statuses_and_faults_a_client_that_stops_answering() {
    let sim = RobotSim::start(&[
        "--start-move",
        "2",
        "--client-timeout-s",
        "0.5",
        "--start-deg",
        "10,-20,30,0,40,0",
    ]);
    let client = Client::new(&sim);
    client.send(TxPackets::Start(StartPacket {}));
    client.send(TxPackets::VersionNumberRequest(
        VersionNumberRequestPacket {},
    ));
    let mut version = None;
    let mut first = None;
    while version.is_none() || first.is_none() {
        match client.receive() {
            RxPackets::VersionNumberResponse(v) => version = Some(v.version),
            RxPackets::RobotStatus(s) => {
                first.get_or_insert(s);
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(version, Some(2));
    assert_eq!(
        &first
            .unwrap()
            .joints(JointFormat::FanucDeg, JointTemplate::SIX)[..6],
        &[10.0, -20.0, 30.0, 0.0, 40.0, 0.0]
    );
    assert_eq!(sim.client(), client.socket.local_addr().unwrap());
    // A stranger's start and command are ignored.
    let stranger = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut buf = [0u8; 512];
    let n = TxPackets::Start(StartPacket {})
        .encode_into(2, &mut buf)
        .unwrap();
    stranger.send_to(&buf[..n], client.robot).unwrap();
    // Ten cycles answered with the held position, then silence.
    for _ in 0..10 {
        let s = client.status();
        client.command(s.seq, [10.0, -20.0, 30.0, 0.0, 40.0, 0.0]);
    }
    let end = sim.finish(Duration::from_secs(10));
    let r = &end.report;
    assert!(
        !end.output.status.success(),
        "{}",
        common::text(&end.output)
    );
    assert_eq!(r["commands"], 10, "{r:#}");
    assert_eq!(r["foreign_packets"], 1);
    assert_eq!(r["version_requests"], 1);
    assert_eq!(r["finished"], false);
    assert_eq!(r["start_move"], 2);
    let fault = &r["faults"][0];
    let code = fault["code"].as_str().unwrap();
    assert!(code == "QUEUE-DRY" || code == "MOTN-603", "{r:#}");
    assert!(fault["cycle"].as_u64().unwrap() > 10);
    assert!(fault["detail"].as_str().unwrap().len() > 20);
    assert!(
        r["ending"]
            .as_str()
            .unwrap()
            .contains("sent nothing for 0.5 s"),
        "{r:#}"
    );
    assert!(r["max_ratio"]["jerk"].as_f64().unwrap() == 0.0, "{r:#}");
    let stderr = String::from_utf8_lossy(&end.output.stderr);
    assert!(
        stderr.contains(&format!("fault {code} at cycle")),
        "{stderr}"
    );
    // The record: the held position, one row per executed cycle, dt = the cycle.
    let record = end.record.expect("a record");
    assert_eq!(record.dt, 0.008);
    assert!(!record.rows.is_empty() && record.rows.len() <= 10);
    assert!((record.rows[0][0] - 10f64.to_radians()).abs() < 1e-9);
}

#[test]
fn a_stop_packet_ends_the_session_cleanly() {
    let sim = RobotSim::start(&["--start-move", "1", "--cycle-ms", "4"]);
    let client = Client::new(&sim);
    client.send(TxPackets::Start(StartPacket {}));
    let s = client.status();
    assert_eq!(s.status & 0b0101, 0b0101, "ready and SYSRDY");
    client.send(TxPackets::Stop(StopPacket {}));
    let end = sim.finish(Duration::from_secs(10));
    assert!(end.output.status.success(), "{}", common::text(&end.output));
    assert_eq!(end.report["faults"], serde_json::json!([]));
    assert_eq!(end.report["ending"], "the client sent a stop packet");
    assert_eq!(end.report["cycle_ms"], 4.0);
    let stdout = String::from_utf8_lossy(&end.output.stdout);
    assert!(stdout.contains("robot-sim: listening on"), "{stdout}");
}

#[test]
fn sigterm_ends_the_emulator_with_its_report() {
    let sim = RobotSim::start(&[]);
    let client = Client::new(&sim);
    client.send(TxPackets::Start(StartPacket {}));
    client.status();
    sim.signal(libc::SIGTERM);
    let end = sim.finish(Duration::from_secs(10));
    assert!(end.output.status.success(), "{}", common::text(&end.output));
    assert_eq!(end.report["ending"], "stopped by a signal");
    assert!(end.report["cycles"].as_u64().unwrap() >= 1);
}

#[test]
fn bad_arguments_get_a_clear_error() {
    let taken = free_robot_address();
    let _holder = UdpSocket::bind(SocketAddr::new(taken, 60015)).unwrap();
    let taken = taken.to_string();
    let cases: [(&[&str], &str); 10] = [
        (&["--listen", "nowhere"], "--listen nowhere: not an address"),
        (
            &["--listen", "127.0.0.1", "--cycle-ms", "0"],
            "--cycle-ms 0",
        ),
        (
            &["--listen", "127.0.0.1", "--cycle-ms", "nan"],
            "--cycle-ms NaN",
        ),
        (
            &["--listen", "127.0.0.1", "--drop-status", "0"],
            "--drop-status `0`",
        ),
        (
            &["--listen", "127.0.0.1", "--drop-status", "5:x"],
            "COUNT `x`",
        ),
        (
            &["--listen", "127.0.0.1", "--start-deg", "1,2"],
            "six finite angles",
        ),
        (
            &["--listen", "127.0.0.1", "--start-move", "11"],
            "start-move 11 is outside 1..=10",
        ),
        (
            &["--listen", "127.0.0.1", "--start-deg", "0,0,0,0,180,0"],
            "the start position [0.0, 0.0, 0.0, 0.0, 180.0, 0.0] deg is outside the limits",
        ),
        (&["--listen", &taken], "cannot listen on"),
        (
            &["--listen", "127.0.0.1", "--rt-priority", "0"],
            "--rt-priority 0: accepted a SCHED_FIFO priority from 1 to 99",
        ),
    ];
    for (args, want) in cases {
        let out = common::deburr()
            .arg("robot-sim")
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains(want),
            "{args:?}: stderr lacks `{want}`: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
