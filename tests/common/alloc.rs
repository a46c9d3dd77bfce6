//! Counting allocations in a test, with the library's counting allocator (the one the binary
//! installs). A test binary that uses this installs it too:
//! `#[global_allocator] static ALLOCATOR: CountingAllocator = CountingAllocator;`.

use deburr::alloc_count::thread_allocations;

/// The heap allocations (alloc, alloc_zeroed, realloc) the calling thread makes in `f`.
pub fn allocations_in(f: impl FnOnce()) -> u64 {
    let before = thread_allocations()
        .expect("the test binary installs deburr::alloc_count::CountingAllocator");
    f();
    thread_allocations().expect("still installed") - before
}
