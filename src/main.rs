//! The `deburr` command: parses the command line, calls the library, maps errors to exit codes.

mod cli;

use std::process::ExitCode;

/// Counts allocations per thread so the reports can show the real-time loops allocate nothing.
#[global_allocator]
static ALLOCATOR: deburr::alloc_count::CountingAllocator = deburr::alloc_count::CountingAllocator;

fn main() -> ExitCode {
    cli::main()
}
