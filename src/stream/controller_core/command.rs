//! The stage between what the controller consumed and what it commands. Today it commands the
//! last accepted setpoint and holds it when nothing new comes, so the commanded motion has
//! reached a setpoint as soon as it is taken.
//!
//! This is where issue 11's controlled stop goes: a braking reserve of consumed setpoints ahead
//! of the commanded position and a time scale that walks through them. Such a stage keeps the
//! same three calls: [`CommandStage::take`] for every accepted setpoint (in order, once),
//! [`CommandStage::advance`] once per tick for the position to command, and
//! [`CommandStage::executed`] for the last setpoint the commanded motion has reached (what
//! feedback announces as `last_executed_seq`, before the arm is commanded past it).

use crate::kinematics::JOINTS;
use deburr_ipc::Setpoint;

/// What to command this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Joint angles to command, rad.
    pub joints: [f64; JOINTS],
    /// The consumed setpoint these joints are at (the last one the motion has reached).
    pub at_seq: u64,
}

/// Today's stage: the commanded position is the last accepted setpoint.
#[derive(Clone, Debug, Default)]
pub struct CommandStage {
    last: Option<Command>,
}

impl CommandStage {
    /// An empty stage: nothing to command before the first setpoint.
    pub fn new() -> Self {
        CommandStage { last: None }
    }

    /// A setpoint the gate accepted enters the stage.
    pub fn take(&mut self, sp: &Setpoint) {
        self.last = Some(Command {
            joints: sp.joints,
            at_seq: sp.seq,
        });
    }

    /// The position to command this tick (`None` before the first setpoint): the last taken
    /// setpoint, held while nothing new arrives.
    pub fn advance(&mut self) -> Option<Command> {
        self.last
    }

    /// The last setpoint the commanded motion has reached (`None` before any).
    pub fn executed(&self) -> Option<u64> {
        self.last.map(|c| c.at_seq)
    }
}
