//! `deburr` plans and streams the joint setpoints of a FANUC M-16iB deburring the four edges of
//! a spherical block: resolved-motion-rate inverse kinematics ahead of time, published over
//! iceoryx2 shared memory to a controller that takes one setpoint per period.
//!
//! The public API is the modules below (the rooms), each with its types re-exported at its
//! root; their submodules are private. The wire types and the iceoryx2 services are the crate
//! `deburr-ipc`; the command line is the binary (`src/main.rs`, `src/cli/`), which only calls
//! this library.
//!
//! # How it fits together
//!
//! The rooms, lowest first (each imports only rooms above it in this list, never one below):
//!
//! | room | owns |
//! |---|---|
//! | [`kinematics`] | the robot model (DH rows, tool, limits, joint convention), forward kinematics, the Jacobian, the reach step. Pure math, no I/O |
//! | [`alloc_count`] | the counting global allocator that proves the real-time loops allocate nothing |
//! | [`lock_count`] | the POSIX mutex locks each thread takes, counted: the proof that the controller's tick takes none |
//! | [`latency`] | latency histograms (HdrHistogram) and their summaries: what the stream, the link and the reports record |
//! | [`trj`] | the `.trj` file format, written byte for byte as the 2006 program did, read strictly |
//! | [`motion`] | limit ratios, the C2 servo-rate interpolator, the jerk-limited time scale, the motion check. Pure, no I/O |
//! | [`geometry`] | the arm, the tool and the cell as solids (parry3d-f64): mesh hulls or DH capsules per link, the tool's cylinders, the block, the floor, obstacles; the pairs checked and the smallest clearance per pair |
//! | [`job`] | the spherical-block path, its timing law, the planner that walks it with the reach, the one path check |
//! | [`stream`] | the planner and controller protocols as sans-I/O cores, the thin iceoryx2 loops around them, the setpoint gate, real-time set-up, signals |
//! | [`link`] | the robot side: FANUC Stream Motion over UDP (fanuc_ucl), its sans-I/O session, the robot emulator |
//! | [`config`] | the job config file (TOML): robot, path, task, `[stream]`, `[robot_link]`, `[cell]`; schema, parse with errors naming file, line and key, the commented default; above the rooms whose settings it holds |
//! | [`report`] | histograms, JSON reports, `.hgrm`, the reporter thread, the soak verdict, pictures ([`report::plot`]) |
//! | [`offline`] | the offline pipelines: a whole job planned into a `.trj` with its summary; any `.trj` checked |
//! | [`app`] | the process runners that wire `stream`, `report`, `link` and the I/O: controller (with or without a robot link), streaming planner, the two-process run, the emulator child |
//!
//! The arrows (`a -> b`: `a` imports `b`), all one way; `tests/cli/architecture.rs` checks them:
//!
//! ```text
//! kinematics   -> (nothing of the project)
//! lock_count   -> (nothing of the project)
//! trj          -> kinematics
//! motion       -> kinematics
//! geometry     -> kinematics
//! job          -> kinematics, motion, geometry
//! stream       -> job, kinematics, motion, trj, alloc_count, lock_count (never report, app, link)
//! latency      -> (nothing of the project)
//! link         -> kinematics, motion, alloc_count, lock_count, latency (never report, stream, iceoryx2 / deburr-ipc)
//! config       -> job, kinematics, geometry, link (never read by job, stream or link)
//! report       -> stream, link, job, kinematics, motion, trj, latency
//! offline      -> job, config, report, kinematics, motion, trj, geometry
//! app          -> stream, report, link, job, config, kinematics, motion, trj
//! ```
//!
//! Nothing in the library imports `app`, `offline` or the command line; `deburr-ipc` knows
//! nothing of this crate; the planner and the controller processes share only `deburr-ipc`.
//!
//! **Real-time code** (no allocation, no lock, no log, no I/O once warmed up; the counting
//! allocator's figures are in every report): the reach loop ([`kinematics::reach`], driven by
//! [`kinematics::WarmStart`] and [`job::Planner`]), the controller's tick
//! ([`stream::ControllerCore`] with the setpoint gate and its command stage, run by the tick
//! loop in `stream::controller`), the interpolator ([`motion::ServoInterpolator`]) and the time
//! scale ([`motion::TimeScale`]), and the link's tick (the [`link::Session`] run by
//! [`link::RobotLink`]'s tick, which with `--robot-link` runs the controller core's tick for
//! each robot cycle: [`app::run_linked_controller`]).
//!
//! **How a setpoint travels**: [`job::BlockPath`] gives row `i`'s target and its timing law the
//! row's place; [`job::Planner`] reaches it from the previous row's joints (warm started) into a
//! [`job::PlannedRow`]; [`stream::setpoint_of`] turns it into a `deburr_ipc::Setpoint`, which
//! the planner loop (`stream::planner`, driven by [`stream::PlannerCore`]) publishes into the
//! iceoryx2 ring (the lookahead). In the controller process the tick loop hands what arrived to
//! [`stream::ControllerCore`]: the gate checks each setpoint (sequence, limits, speed), the
//! command stage keeps a braking reserve and runs the plan on the time scale (feed override,
//! controlled stop), and with a robot attached (`--robot-link`) the core ticks once per robot
//! cycle, its command (the interpolant at the cycle's plan time) going to the robot through
//! [`link`] ([`app::run_linked_controller`]). What each tick did goes, as a
//! [`stream::TickRecord`], through a lock-free queue to the reporter thread
//! ([`report::ControllerReport`]); the feedback (last consumed setpoint) goes back to the planner
//! from the tick's side over its own iceoryx2 service, so a restarted planner resumes after it.
//!
//! # Example
//!
//! Plan a small job, check every row against its target with the library's path check, write
//! the rows as a `.trj` file and read them back:
//!
//! ```
//! use deburr::job::{BlockPath, JobSpec, PathCheck, Planner, Tolerances};
//! use deburr::kinematics::{ReachStatus, RobotModel};
//! use deburr::trj;
//!
//! let model = RobotModel::m16ib();
//! let job = JobSpec {
//!     path: BlockPath { turns: 1, points_per_edge: 10, ..BlockPath::default() },
//!     ..JobSpec::default()
//! };
//! job.validate().expect("a valid job");
//!
//! let planner = Planner::new(&model, job);
//! let layout = planner.job().path; // the path with the spacing of the job's timing law
//! let rows: Vec<_> = planner
//!     .map(|row| {
//!         assert_eq!(row.outcome.status, ReachStatus::Converged);
//!         row.outcome.joints
//!     })
//!     .collect();
//! assert_eq!(rows.len() as u64, layout.rows()); // 4 edges x 10 points, one turn
//!
//! // Forward kinematics of each row against its path target, within the reach's tolerances.
//! let check = PathCheck::new(&model, layout, job.reach.task, Tolerances::from(&job.reach));
//! assert!(check.first_failure(&rows).is_none());
//!
//! let dir = tempfile::tempdir().unwrap();
//! let file = dir.path().join("small.trj");
//! trj::write_file(&file, job.dt, &rows).unwrap();
//! let back = trj::read_file(&file, Some(&model)).unwrap();
//! assert_eq!(back.dt, job.dt);
//! // The file keeps nine decimals: what comes back is each row as written.
//! let as_written: Vec<_> = rows.iter().map(trj::as_written).collect();
//! assert_eq!(back.rows, as_written);
//! assert!(check.first_failure(&back.rows).is_none());
//! ```

#![deny(missing_docs)]

pub mod alloc_count;
pub mod app;
pub mod config;
pub mod geometry;
pub mod job;
pub mod kinematics;
pub mod latency;
pub mod link;
pub mod lock_count;
pub mod motion;
pub mod offline;
pub mod report;
pub mod stream;
pub mod trj;
