//! The monotonic clock both processes stamp messages with, and a drift-free periodic ticker on it.
//! No allocation anywhere here.
//!
//! CLOCK_MONOTONIC is shared by all processes of a host, so a planner's `publish_time_ns` and a
//! controller's `monotonic_ns()` can be subtracted to get the age of a setpoint.

use core::time::Duration;

/// Current CLOCK_MONOTONIC time in ns (a syscall-free vDSO read on Linux; never allocates).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) failed");
    (ts.tv_sec as u64)
        .wrapping_mul(1_000_000_000)
        .wrapping_add(ts.tv_nsec as u64)
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (absolute, `clock_nanosleep` with
/// `TIMER_ABSTIME`, restarted on EINTR); returns at once if the deadline has passed.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// One tick of a [`Ticker`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Tick number, 0 upwards (ticks skipped because of overruns are counted too).
    pub index: u64,
    /// The scheduled CLOCK_MONOTONIC time of this tick, in ns.
    pub deadline_ns: u64,
    /// How late the ticker woke up after `deadline_ns`, in ns.
    pub lateness_ns: u64,
    /// Ticks skipped before this one: their deadlines had passed when the caller asked.
    pub skipped: u64,
}

/// Drift-free periodic ticker: tick `n` is due at `start + n * period`, with ns resolution
/// (absolute `clock_nanosleep`), unlike the WaitSet interval whose wait is rounded up to whole ms.
#[derive(Debug, Clone)]
pub struct Ticker {
    period_ns: u64,
    start_ns: u64,
    next_index: u64,
    wake_ahead_ns: u64,
}

impl Ticker {
    /// A ticker whose first tick is due one `period` from now; `period` must be at least 1 µs.
    pub fn new(period: Duration) -> Self {
        Self::starting_at(monotonic_ns(), period)
    }

    /// A ticker whose tick 0 is due at `start_ns + period`.
    pub fn starting_at(start_ns: u64, period: Duration) -> Self {
        let period_ns = (period.as_nanos() as u64).max(1_000);
        Self {
            period_ns,
            start_ns,
            next_index: 0,
            wake_ahead_ns: 0,
        }
    }

    /// The same ticker, but each wait sleeps until `ahead` before the deadline and spins on the
    /// clock for the rest: a wake-up delayed by less than `ahead` no longer makes the tick late,
    /// at the cost of up to `ahead` of busy CPU a tick. `ahead` is capped at half the period.
    pub fn waking_ahead(mut self, ahead: Duration) -> Self {
        self.wake_ahead_ns = (ahead.as_nanos() as u64).min(self.period_ns / 2);
        self
    }

    /// The period in ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Sleeps until the next due tick and returns it. A tick whose deadline has already passed
    /// when the caller asks (the previous tick overran, or its wake-up came late) is skipped
    /// (counted in [`Tick::skipped`]), as cyclictest skips it: every tick returned is a wake-up
    /// at its own deadline, never one fired at once behind a late one.
    pub fn wait(&mut self) -> Tick {
        let now = monotonic_ns();
        let mut index = self.next_index;
        let mut deadline = self.deadline_of(index);
        let mut skipped = 0;
        if now >= deadline {
            let behind = (now - deadline) / self.period_ns + 1;
            skipped = behind;
            index += behind;
            deadline = self.deadline_of(index);
        }
        sleep_until_ns(deadline.saturating_sub(self.wake_ahead_ns));
        let mut woke = monotonic_ns();
        while woke < deadline {
            core::hint::spin_loop();
            woke = monotonic_ns();
        }
        self.next_index = index + 1;
        Tick {
            index,
            deadline_ns: deadline,
            lateness_ns: woke.saturating_sub(deadline),
            skipped,
        }
    }

    fn deadline_of(&self, index: u64) -> u64 {
        self.start_ns + (index + 1) * self.period_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_is_monotonic() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(b >= a);
        assert!(a > 0);
    }

    #[test]
    fn ticker_does_not_drift() {
        let start = monotonic_ns();
        let mut t = Ticker::starting_at(start, Duration::from_millis(2));
        let mut last = None;
        for _ in 0..20 {
            let tick = t.wait();
            last = Some(tick);
        }
        let last = last.unwrap();
        assert_eq!(last.deadline_ns, start + (last.index + 1) * 2_000_000);
        assert!(monotonic_ns() >= last.deadline_ns);
    }

    #[test]
    fn ticker_skips_overrun_periods() {
        let mut t = Ticker::new(Duration::from_millis(2));
        sleep_until_ns(monotonic_ns() + 7_000_000);
        let asked_at = monotonic_ns();
        let tick = t.wait();
        assert!(tick.skipped >= 3, "{tick:?}");
        assert_eq!(tick.index, tick.skipped);
        assert!(
            tick.deadline_ns > asked_at,
            "{tick:?} fired behind its deadline"
        );
    }

    #[test]
    fn a_ticker_waking_ahead_returns_at_its_deadlines_not_before() {
        let start = monotonic_ns();
        let period = Duration::from_millis(2);
        let mut t = Ticker::starting_at(start, period).waking_ahead(Duration::from_micros(300));
        for _ in 0..10 {
            let tick = t.wait();
            let now = monotonic_ns();
            assert!(
                now >= tick.deadline_ns,
                "{tick:?} returned {} ns early",
                tick.deadline_ns - now
            );
            assert_eq!(tick.deadline_ns, start + (tick.index + 1) * 2_000_000);
        }
        // More than half the period is capped: the ticker still ticks at its deadlines.
        let mut capped = Ticker::new(period).waking_ahead(Duration::from_secs(1));
        let tick = capped.wait();
        assert!(monotonic_ns() >= tick.deadline_ns);
    }

    #[test]
    fn a_tick_due_before_the_call_is_skipped_not_fired_at_once() {
        let start = monotonic_ns();
        let mut t = Ticker::starting_at(start, Duration::from_millis(2));
        // Tick 0 was due at start + 2 ms; ask 1 ms after it (or later, on a busy host): it is
        // skipped, and the tick returned is the first one still ahead, at its own deadline.
        sleep_until_ns(start + 3_000_000);
        let asked_at = monotonic_ns();
        let tick = t.wait();
        assert!(tick.skipped >= 1, "{tick:?}");
        assert_eq!(tick.index, tick.skipped, "{tick:?}");
        assert_eq!(tick.deadline_ns, start + (tick.index + 1) * 2_000_000);
        assert!(
            tick.deadline_ns > asked_at,
            "{tick:?} was due {} ns before it was asked for",
            asked_at - tick.deadline_ns
        );
        assert!(monotonic_ns() >= tick.deadline_ns);
    }
}
