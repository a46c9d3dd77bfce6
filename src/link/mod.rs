//! The robot side: FANUC Stream Motion (J519) over UDP. The emulator of a robot controller
//! (`deburr robot-sim`), the link client's session (sans-I/O) and the motion limits both sides
//! check in the controller's joint space. Knows the robot model, never iceoryx2.

pub mod approach;
pub mod client;
pub mod emulator;
pub mod limits;
pub mod session;
pub mod telemetry;
