//! The robot side over real UDP on loopback: the Stream Motion link client against the robot
//! emulator (`deburr robot-sim`) as a process, the emulator driven by a scripted client, and the
//! controller with a robot attached (`deburr controller --robot-link`) beside a real planner.
//! One test binary for the area (each module was a binary of its own).

#[path = "../common/mod.rs"]
mod common;

mod approach;
mod client;
mod controller;
mod recording;
mod robot_sim;

/// The tick's allocations are counted: the link's report's `tick_allocations` must be 0.
#[global_allocator]
static ALLOCATOR: deburr::alloc_count::CountingAllocator = deburr::alloc_count::CountingAllocator;
