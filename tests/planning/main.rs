//! The planning side as a library and through `deburr plan`: the kinematic core against
//! independent references, the warm start, the real M-16iB/20 model, the motion a controller
//! accepts, the free-spin task, and the allocation counts of the reach, the planner and the
//! protocol cores. One test binary for the area (each module was a binary of its own).

#[path = "../common/mod.rs"]
mod common;

mod alloc_cores;
mod alloc_reach;
mod feed;
mod freespin;
mod kinematics;
mod motion;
mod robot_model;
mod warm_start;

/// The library's counting allocator, the one the binary installs: it counts per thread, so each
/// test counts only its own work (`common::alloc`).
#[global_allocator]
static ALLOCATOR: deburr::alloc_count::CountingAllocator = deburr::alloc_count::CountingAllocator;
