//! A FANUC Stream Motion (J519) robot controller, emulated: what `deburr robot-sim` runs, and
//! what the link client is tested against before a real robot moves.
//!
//! [`Emulator`] is the protocol as a sans-I/O state machine: it is handed each datagram with its
//! source address ([`Emulator::on_datagram`]) and each interpolation cycle
//! ([`Emulator::on_cycle`]), and returns the packets to send; [`udp::serve`] is the thin UDP loop
//! around it. Packets are encoded and decoded with `fanuc_ucl`'s own types (`TxPackets`,
//! `RxPackets`), the client's mirror image, so both sides share one wire format.
//!
//! The rules, as a real controller applies them:
//! - A start packet opens a session with its sender, the client; datagrams from any other
//!   address or port are ignored and counted (`foreign_packets`). Every cycle the robot sends a
//!   status: sequence number, joint positions (FANUC degrees), status bits.
//! - The version request and the velocity / acceleration / jerk table requests are answered
//!   from the robot model (each table constant over its 20 speed steps).
//! - Motion commands (joint format) queue up; the robot starts executing them, one per cycle,
//!   once `$START_MOVE` have arrived, and stops after the one flagged last-data. Status bits:
//!   ready for commands (cleared once last-data has come, on a fault and on an e-stop), command
//!   received, SYSRDY (cleared by an e-stop), in motion (while it executes the queue).
//! - Faults, each recorded with a code, the cycle and what happened, after which the robot stops
//!   and clears its ready bit: a cycle left unanswered longer than the queue can absorb
//!   (`MOTN-603`, also when a command skips a sequence), a command for a sequence never
//!   announced (`SEQ-UNANNOUNCED`) or answered twice (`SEQ-TWICE`), the queue running dry
//!   before last-data (`QUEUE-DRY`), a position
//!   jump of more than twice what the speed limit allows in a cycle (`MOTN-625`), an axis over its
//!   velocity, acceleration or jerk limit (`MOTN-609`, `MOTN-610`, `MOTN-611`, by finite
//!   differences of the executed positions at the cycle), a position outside the model's joint
//!   or stroke limits (`MOTN-017`), a Cartesian command (`CARTESIAN`, not emulated). The codes
//!   without a MOTN number are the emulator's own names.
//! - The queue cannot overflow under these rules (each announced cycle takes one command at most,
//!   and the robot executes one per cycle once `$START_MOVE` have come), so its depth never
//!   exceeds `$START_MOVE`.
//! - The executed positions are recorded (in the model's DH radians) for a `.trj`.
//!
//! Not emulated: command-position requests are not answered (fanuc_ucl offers no public
//! constructor for the reply, and its client does not need it), I/O reads and writes, and the
//! robot's tables varying with the Cartesian speed or the payload.

mod types;
pub(crate) mod udp;

pub use types::{DropRule, EmulatorConfig, EmulatorReport, Fault};

use super::limits::{AxisLimits, MotionCheck};
use crate::kinematics::{Joints, RobotModel, JOINTS};
use fanuc_ucl::stmo::proto::{
    RobotStatusPacket, RxPackets, ThresholdTableResponsePacket, TxPackets,
    VersionNumberResponsePacket, THRESHOLD_TABLE_LENGTH,
};
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::time::Duration;

/// Commands the robot's queue holds (as `fanuc_ucl` models it): the largest `$START_MOVE`.
pub const QUEUE_CAPACITY: usize = 10;

/// The Stream Motion protocol version the emulator reports (2: joint commands in double
/// precision).
pub const PROTOCOL_VERSION: u32 = 2;

/// The Cartesian speed the limit tables are indexed by (mm/s), as the tables report it.
pub const TABLE_VMAX_MM_S: u32 = 2000;

/// Status bit: the robot takes commands.
pub const READY_FOR_COMMANDS: u8 = 0b0000_0001;
/// Status bit: a command of this session has arrived.
pub const COMMAND_RECEIVED: u8 = 0b0000_0010;
/// Status bit: servo power on, no e-stop.
pub const SYSRDY: u8 = 0b0000_0100;
/// Status bit: the robot executes commands.
pub const IN_MOTION: u8 = 0b0000_1000;

/// A command in the robot's queue.
#[derive(Clone, Copy, Debug)]
struct Queued {
    position: [f64; JOINTS],
    last: bool,
}

/// One start-to-stop session with a client.
#[derive(Debug)]
struct Session {
    client: SocketAddr,
    /// The last sequence number announced.
    seq: u32,
    queue: VecDeque<Queued>,
    /// Commands accepted in this session (the robot moves once `start_move` have come).
    accepted: u64,
    moving: bool,
    /// The sequence the next command must carry (after the first command).
    next_seq: Option<u32>,
    last_data_received: bool,
    finished: bool,
    faulted: bool,
    estopped: bool,
}

/// The emulated robot controller (sans-I/O).
pub struct Emulator {
    config: EmulatorConfig,
    model: RobotModel,
    limits: AxisLimits,
    position: [f64; JOINTS],
    check: MotionCheck,
    session: Option<Session>,
    report: EmulatorReport,
    record: Vec<Joints>,
    ended: bool,
}

impl Emulator {
    /// A robot of `model` at `config.start_deg`; the start position must lie inside the limits.
    pub fn new(model: RobotModel, config: EmulatorConfig) -> Result<Emulator, String> {
        if !(1..=QUEUE_CAPACITY as u32).contains(&config.start_move) {
            return Err(format!(
                "start-move {} is outside 1..={QUEUE_CAPACITY} (the robot's queue holds {QUEUE_CAPACITY} commands)",
                config.start_move
            ));
        }
        let dt = config.cycle.as_secs_f64();
        if !(0.0005..=0.1).contains(&dt) {
            return Err(format!(
                "cycle {} ms is outside 0.5..=100 ms (Stream Motion runs at 2, 4 or 8 ms)",
                dt * 1e3
            ));
        }
        let dh = model.convention.from_controller_deg(&config.start_deg);
        if let Some(v) = model.limit_violation(&dh) {
            return Err(format!(
                "the start position {:?} deg is outside the limits of {}: {v}",
                config.start_deg, model.name
            ));
        }
        let limits = AxisLimits::of_model(&model);
        let report = EmulatorReport {
            start_move: config.start_move,
            cycle_ms: dt * 1e3,
            protocol_version: PROTOCOL_VERSION,
            ..EmulatorReport::default()
        };
        Ok(Emulator {
            check: MotionCheck::new(limits, dt, config.start_deg),
            position: config.start_deg,
            limits,
            config,
            model,
            session: None,
            report,
            record: Vec::new(),
            ended: false,
        })
    }

    /// The report so far.
    pub fn report(&self) -> &EmulatorReport {
        &self.report
    }

    /// The executed positions, one per cycle once moving, in the model's DH radians.
    pub fn record(&self) -> &[Joints] {
        &self.record
    }

    /// The interpolation cycle.
    pub fn cycle(&self) -> Duration {
        self.config.cycle
    }

    /// The client of the open session, if any.
    pub fn client(&self) -> Option<SocketAddr> {
        self.session.as_ref().map(|s| s.client)
    }

    /// Whether the session is over (the client stopped it, or [`Emulator::end`] was called).
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// Ends the session from outside (a silent client, a signal), saying why.
    pub fn end(&mut self, why: &str) {
        if !self.ended {
            self.ended = true;
            self.report.ending = why.to_string();
        }
        self.session = None;
    }

    /// Counts a cycle the UDP loop started late.
    pub fn note_late_cycle(&mut self) {
        self.report.late_cycles += 1;
    }

    /// The current position in the controller's joint degrees.
    pub fn position_deg(&self) -> [f64; JOINTS] {
        self.position
    }

    fn fault(&mut self, code: &'static str, cycle: u32, detail: String) {
        self.report.faults.push(Fault {
            code,
            cycle: cycle as u64,
            detail,
        });
        if let Some(s) = &mut self.session {
            s.faulted = true;
            s.moving = false;
        }
    }

    /// One datagram from `from`; returns the reply to send to it, if any.
    pub fn on_datagram(&mut self, from: SocketAddr, bytes: &[u8]) -> Option<RxPackets> {
        if let Some(s) = &self.session {
            if s.client != from {
                self.report.foreign_packets += 1;
                return None;
            }
        }
        let Some(packet) = TxPackets::decode_from(bytes) else {
            self.report.unexpected_packets += 1;
            return None;
        };
        if self.ended {
            self.report.unexpected_packets += 1;
            return None;
        }
        match packet {
            TxPackets::Start(_) => {
                if self.session.is_none() {
                    self.open_session(from);
                } else {
                    // A second start within a session: a real controller ignores it.
                    self.report.unexpected_packets += 1;
                }
                None
            }
            _ if self.session.is_none() => {
                self.report.unexpected_packets += 1;
                None
            }
            TxPackets::Stop(_) => {
                self.end("the client sent a stop packet");
                None
            }
            TxPackets::VersionNumberRequest(_) => {
                self.report.version_requests += 1;
                Some(RxPackets::VersionNumberResponse(
                    VersionNumberResponsePacket {
                        version: PROTOCOL_VERSION,
                    },
                ))
            }
            TxPackets::ThresholdTableRequest(req) => {
                self.limit_table(req.axis_number, req.limit_type)
            }
            TxPackets::CommandPositionRequest(_) => {
                self.report.position_requests += 1;
                None
            }
            TxPackets::MotionCommand(cmd) => {
                self.on_command(cmd);
                None
            }
        }
    }

    fn open_session(&mut self, client: SocketAddr) {
        self.report.client = Some(client.to_string());
        self.session = Some(Session {
            client,
            seq: 0,
            queue: VecDeque::with_capacity(QUEUE_CAPACITY + 1),
            accepted: 0,
            moving: false,
            next_seq: None,
            last_data_received: false,
            finished: false,
            faulted: false,
            estopped: false,
        });
    }

    fn limit_table(&mut self, axis: u32, kind: u32) -> Option<RxPackets> {
        let i = (axis as usize).checked_sub(1).filter(|&i| i < JOINTS);
        let table = match (i, kind) {
            (Some(i), 0) => self.limits.velocity[i],
            (Some(i), 1) => self.limits.acceleration[i],
            (Some(i), 2) => self.limits.jerk[i],
            _ => {
                self.report.unexpected_packets += 1;
                return None;
            }
        };
        self.report.limit_table_requests += 1;
        let row = [table as f32; THRESHOLD_TABLE_LENGTH];
        Some(RxPackets::ThresholdTableResponse(
            ThresholdTableResponsePacket {
                axis_number: axis,
                limit_type: kind,
                vmax: TABLE_VMAX_MM_S,
                inter_check_time: (self.config.cycle.as_secs_f64() * 1e3).round() as u32,
                no_payload: row,
                max_payload: row,
            },
        ))
    }

    fn on_command(&mut self, cmd: fanuc_ucl::stmo::proto::MotionCommandPacket) {
        let Some(s) = &mut self.session else { return };
        let announced = s.seq;
        if s.faulted || s.estopped || s.last_data_received {
            self.report.commands_after_end += 1;
            return;
        }
        let seq = cmd.seq();
        if !cmd.joint_format() {
            self.fault(
                "CARTESIAN",
                announced,
                format!("a Cartesian command (seq {seq}); the emulator takes joint commands only"),
            );
            return;
        }
        if seq > announced || seq == 0 {
            self.fault(
                "SEQ-UNANNOUNCED",
                announced,
                format!(
                    "a command for seq {seq}, which no status announced (the last was {announced})"
                ),
            );
            return;
        }
        if let Some(expected) = s.next_seq {
            if seq < expected {
                self.fault(
                    "SEQ-TWICE",
                    announced,
                    format!("a second command for seq {seq} (the next expected was {expected})"),
                );
                return;
            }
            if seq > expected {
                self.fault(
                    "MOTN-603",
                    announced,
                    format!(
                        "cycles {expected}..={} were never answered (a command for seq {seq} came next)",
                        seq - 1
                    ),
                );
                return;
            }
        }
        let position: [f64; JOINTS] = std::array::from_fn(|i| cmd.commanded_position()[i]);
        s.next_seq = Some(seq + 1);
        s.accepted += 1;
        s.last_data_received = cmd.is_last_command();
        s.queue.push_back(Queued {
            position,
            last: cmd.is_last_command(),
        });
        let depth = s.queue.len();
        let start_moving = !s.moving && s.accepted >= self.config.start_move as u64;
        if start_moving {
            s.moving = true;
        }
        self.report.commands += 1;
        self.report.max_queue_depth = self.report.max_queue_depth.max(depth as u64);
        if self.report.first_command_cycle.is_none() {
            self.report.first_command_cycle = Some(announced as u64);
        }
    }

    /// One interpolation cycle: execute the next queued command (once moving), check the
    /// motion, and announce the cycle. Returns the status to send and where, unless there is
    /// no session or the status is dropped.
    pub fn on_cycle(&mut self) -> Option<(SocketAddr, RxPackets)> {
        let start_move = self.config.start_move;
        let s = self.session.as_mut()?;
        s.seq += 1;
        let seq = s.seq;
        self.report.cycles += 1;
        if Some(seq) == self.config.estop_at && !s.estopped {
            s.estopped = true;
            s.moving = false;
            self.report.estop_cycle = Some(seq as u64);
        }
        let mut executed = None;
        if s.moving && !s.faulted && !s.estopped {
            match s.queue.pop_front() {
                Some(cmd) => executed = Some(cmd),
                None => {
                    let detail = format!(
                        "the command queue ran dry before last-data (last command seq {})",
                        s.next_seq.map_or(0, |n| n - 1)
                    );
                    self.fault("QUEUE-DRY", seq, detail);
                }
            }
        }
        let s = self.session.as_mut()?;
        if let Some(cmd) = executed {
            self.position = cmd.position;
            self.report.executed += 1;
            if cmd.last {
                s.finished = true;
                s.moving = false;
                self.report.finished = true;
            }
            self.record
                .push(self.model.convention.from_controller_deg(&cmd.position));
        }
        // Unanswered: the oldest sequence owed is older than the queue can absorb.
        if let Some(expected) = s.next_seq {
            if !s.last_data_received && !s.faulted && !s.estopped && seq > expected + start_move {
                let detail = format!(
                    "cycle {expected} was never answered ({} cycles later, with START_MOVE {start_move})",
                    seq - expected
                );
                self.fault("MOTN-603", seq, detail);
            }
        }
        self.check_motion(seq);
        let s = self.session.as_ref()?;
        let mut bits = 0;
        let healthy = !s.faulted && !s.estopped;
        // Once last-data has come the robot takes no more commands; it still moves through
        // what it holds (in motion) until it has executed the last one.
        if healthy && !s.last_data_received {
            bits |= READY_FOR_COMMANDS;
        }
        if s.accepted > 0 {
            bits |= COMMAND_RECEIVED;
        }
        if !s.estopped {
            bits |= SYSRDY;
        }
        if s.moving && healthy {
            bits |= IN_MOTION;
        }
        if self.config.drops.iter().any(|d| d.drops(seq)) {
            self.report.statuses_dropped += 1;
            return None;
        }
        let joints: [f32; 9] =
            std::array::from_fn(|i| self.position.get(i).map_or(0.0, |v| *v as f32));
        let time_stamp = (seq as f64 * self.config.cycle.as_secs_f64() * 1e3) as u32;
        let status = RobotStatusPacket::new(seq, bits, time_stamp, joints);
        Some((s.client, RxPackets::RobotStatus(status)))
    }

    /// Checks this cycle's position: stroke, jump, velocity, acceleration, jerk.
    fn check_motion(&mut self, seq: u32) {
        let Some(s) = &self.session else { return };
        if s.faulted || s.estopped {
            return;
        }
        let dh = self.model.convention.from_controller_deg(&self.position);
        if let Some(v) = self.model.limit_violation(&dh) {
            self.fault("MOTN-017", seq, format!("position outside the limits: {v}"));
            return;
        }
        let r = self.check.push(self.position);
        self.report.max_ratio = self.check.max();
        // Measured against the limit with a margin for the rounding of the differences.
        const OVER: f64 = 1.0 + 1e-6;
        let mut faults: Vec<(&'static str, String)> = Vec::new();
        if r.step.0 > 2.0 || r.step.0.is_nan() {
            faults.push((
                "MOTN-625",
                format!(
                    "position jump on J{}: {:.4} deg in one cycle, {:.2} x what its speed limit allows",
                    r.step.1 + 1,
                    r.step.0 * self.limits.velocity[r.step.1] * self.config.cycle.as_secs_f64(),
                    r.step.0
                ),
            ));
        } else {
            for (code, what, (ratio, axis), limit, unit) in [
                (
                    "MOTN-609",
                    "velocity",
                    r.velocity,
                    &self.limits.velocity,
                    "deg/s",
                ),
                (
                    "MOTN-610",
                    "acceleration",
                    r.acceleration,
                    &self.limits.acceleration,
                    "deg/s^2",
                ),
                ("MOTN-611", "jerk", r.jerk, &self.limits.jerk, "deg/s^3"),
            ] {
                if ratio > OVER {
                    faults.push((
                        code,
                        format!(
                            "J{} {what} {:.1} {unit} over its limit {:.1} ({ratio:.3} x)",
                            axis + 1,
                            ratio * limit[axis],
                            limit[axis]
                        ),
                    ));
                }
            }
        }
        for (code, detail) in faults {
            self.fault(code, seq, detail);
        }
    }
}

#[cfg(test)]
mod tests;
