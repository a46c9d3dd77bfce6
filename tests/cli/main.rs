//! The command line and the shipped files through the real binary: `deburr plan` and `check`,
//! bad input of every kind, the job config, the pictures of `deburr plot`, `deploy/`, the
//! guide's command lines and links (README.md, docs/), and the layout's rules read from the
//! sources. One test binary for the area (each module was a binary of its own).

#[path = "../common/mod.rs"]
mod common;

mod architecture;
mod architecture_table;
mod bad_input;
mod bad_input_job;
mod collision_cli;
mod config;
mod deploy;
mod docs;
mod feed;
mod plan_cli;
mod plots;
