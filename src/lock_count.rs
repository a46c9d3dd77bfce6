//! Counts the POSIX mutex locks each thread takes, so that the binary can report (and the tests
//! assert) that the controller's tick takes none once it runs: the lock counterpart of
//! [`crate::alloc_count`].
//!
//! The library defines `pthread_mutex_lock` itself. A program linked with it (the `deburr`
//! binary, the test binaries) resolves every call to `pthread_mutex_lock` to this definition,
//! which counts the call on the calling thread and forwards it to the C library's (found once
//! with `dlsym(RTLD_NEXT)`). iceoryx2's locks are POSIX mutexes (`iceoryx2-pal-posix` calls
//! `pthread_mutex_lock`; its thread-safe ports lock one on every `receive`), and so are those of
//! C libraries; Rust's own `std::sync::Mutex` is a futex of its own on Linux and is not counted
//! (the tick's code holds none: it hands its records over a lock-free queue).

use std::cell::Cell;
use std::ffi::c_int;
use std::sync::atomic::{AtomicUsize, Ordering};

thread_local! {
    static THREAD_LOCKS: Cell<u64> = const { Cell::new(0) };
}

/// The C library's `pthread_mutex_lock`, once looked up (0: not yet).
static NEXT_LOCK: AtomicUsize = AtomicUsize::new(0);

type LockFn = unsafe extern "C" fn(*mut libc::pthread_mutex_t) -> c_int;

/// The `pthread_mutex_lock` after this one in the lookup order: the C library's.
fn next_lock() -> LockFn {
    let mut f = NEXT_LOCK.load(Ordering::Relaxed);
    if f == 0 {
        // SAFETY: a dlsym lookup with a NUL-terminated name; RTLD_NEXT finds the definition
        // after this object's, the C library's (present in every process that has threads).
        f = unsafe { libc::dlsym(libc::RTLD_NEXT, c"pthread_mutex_lock".as_ptr()) } as usize;
        assert!(f != 0, "the C library has no pthread_mutex_lock");
        NEXT_LOCK.store(f, Ordering::Relaxed);
    }
    // SAFETY: `f` is the address of the C library's pthread_mutex_lock, whose type this is.
    unsafe { std::mem::transmute::<usize, LockFn>(f) }
}

/// `pthread_mutex_lock`, counted: the calling thread's count goes up by one, then the C
/// library's locks `mutex`.
///
/// # Safety
///
/// As `pthread_mutex_lock(3)`: `mutex` is an initialised POSIX mutex.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pthread_mutex_lock(mutex: *mut libc::pthread_mutex_t) -> c_int {
    // A const-initialised Cell: no destructor, no allocation, usable while a thread exits.
    let _ = THREAD_LOCKS.try_with(|c| c.set(c.get() + 1));
    // SAFETY: forwarded with the caller's guarantee.
    unsafe { next_lock()(mutex) }
}

/// POSIX mutex locks taken so far by the calling thread (through `pthread_mutex_lock`).
pub fn thread_locks() -> u64 {
    THREAD_LOCKS.try_with(Cell::get).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_posix_mutex_lock_is_counted_on_its_thread_only() {
        let mut mutex = libc::PTHREAD_MUTEX_INITIALIZER;
        let before = thread_locks();
        // SAFETY: a statically initialised mutex, locked and unlocked on this thread.
        unsafe {
            assert_eq!(libc::pthread_mutex_lock(&mut mutex), 0);
            assert_eq!(libc::pthread_mutex_unlock(&mut mutex), 0);
            assert_eq!(libc::pthread_mutex_lock(&mut mutex), 0);
            assert_eq!(libc::pthread_mutex_unlock(&mut mutex), 0);
        }
        assert_eq!(thread_locks() - before, 2);
        // Another thread's lock is its own.
        let mine = thread_locks();
        let theirs = std::thread::spawn(|| {
            let mut mutex = libc::PTHREAD_MUTEX_INITIALIZER;
            let before = thread_locks();
            // SAFETY: as above, on the spawned thread.
            unsafe {
                assert_eq!(libc::pthread_mutex_lock(&mut mutex), 0);
                assert_eq!(libc::pthread_mutex_unlock(&mut mutex), 0);
            }
            thread_locks() - before
        })
        .join()
        .unwrap();
        assert_eq!((theirs, thread_locks()), (1, mine));
        // Rust's own mutex is not a POSIX one: not counted.
        let m = std::sync::Mutex::new(0);
        let after = thread_locks();
        *m.lock().unwrap() += 1;
        assert_eq!(thread_locks(), after);
    }
}
