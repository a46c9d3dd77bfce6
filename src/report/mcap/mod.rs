//! MCAP recordings of a run (`--record FILE.mcap`) and of a plan (`plan --mcap FILE`), in the
//! robotics world's own format, for Foxglove and the `mcap` tools: the file and its channels
//! (`file`), their JSON schemas (`schemas`: Foxglove's well-known ones where one fits), the
//! arm's link frames (`frames`: the URDF's for the M-16iB/20), the scene messages (`scene`),
//! the controller's recorder on the reporter's thread ([`Recorder`]), a plan's recording
//! ([`record_plan`]) and the reading back ([`read_recording`]).
//!
//! Everything here runs off the tick: the recorder sees the [`crate::stream::TickRecord`]s the
//! reporter drains from the queue.

pub(crate) mod file;
pub(crate) mod frames;
pub(crate) mod plan;
pub(crate) mod read;
pub(crate) mod recorder;
pub(crate) mod scene;
pub(crate) mod schemas;
#[cfg(test)]
mod urdf_tests;

pub use file::{RecordError, Topic};
pub use frames::{urdf_positions, FrameSet, JOINT_NAMES};
pub use plan::record_plan;
pub use read::{read_recording, ReadError, Recording, TickSample};
pub use recorder::{Recorder, RecordingSubject};

/// Whether `path` names an MCAP recording (its extension is `.mcap`).
pub fn is_mcap(path: &std::path::Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}
