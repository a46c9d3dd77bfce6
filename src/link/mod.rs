//! The robot side: FANUC Stream Motion (J519) over UDP. The emulator of a robot controller
//! (`deburr robot-sim`) and the motion limits both sides check in the controller's joint space.
//! Knows the robot model, never iceoryx2.

pub mod emulator;
pub mod limits;
