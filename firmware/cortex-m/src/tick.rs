//! The periodic tick, board-independent: counting deadlines a period apart on a board's time base.
//!
//! The handler counts the deadlines the time base has passed, not its own runs: a handler held off
//! past a period (interrupts masked, an emulator descheduled) finds one interrupt flag for several
//! expiries, and counting runs would lose ticks. The board supplies the time base (`TimeBase`) and
//! the timer that raises the interrupt; this module holds the state and does the arithmetic, which
//! is pure so that it is tested on the host.

use core::marker::PhantomData;
use core::sync::atomic::{AtomicU32, Ordering};

/// A board's time base: a free-running counter that wraps at 2^32, in the board's unit (cycles,
/// µs). A tick's period is in that unit too.
pub trait TimeBase {
    /// The counter now.
    fn now() -> u32;
}

/// The longest period: times compare by the sign of their wrapping difference, which orders
/// them only within 2^31 units of each other.
pub const MAX_PERIOD: u32 = 1 << 31;

/// The deadlines that `now` has reached, the first at `next` and one every `period` (> 0) after
/// it, each taken as reached up to `slack` early: returns how many, and the first deadline not
/// reached. Wrap-safe as long as `now` is less than 2^31 past `next` and `period + slack` is at
/// most 2^31 (past that, the first deadline not reached can look reached, a full wrap ahead).
pub fn catch_up(mut next: u32, period: u32, now: u32, slack: u32) -> (u32, u32) {
    let mut n = 0u32;
    while now.wrapping_sub(next) as i32 >= -(slack as i32) {
        next = next.wrapping_add(period);
        n += 1;
    }
    (n, next)
}

/// What a tick's interrupt handler and its consumer (`Tick`) share; a board keeps one in a
/// `static`. Written by the handler only, but for `Tick::restart`, which runs with the
/// handler kept off.
pub struct Ticks<T> {
    /// Ticks counted since boot (wraps).
    count: AtomicU32,
    /// The period in time-base units; 0: stopped.
    period: AtomicU32,
    /// The time of the next tick.
    next: AtomicU32,
    /// `fn() -> T`: the time base is a type, not data, so `Ticks` is `Sync` whatever `T` is.
    time_base: PhantomData<fn() -> T>,
}

impl<T> Ticks<T> {
    /// Stopped, no tick counted.
    pub const fn new() -> Self {
        Ticks { count: AtomicU32::new(0), period: AtomicU32::new(0), next: AtomicU32::new(0), time_base: PhantomData }
    }
}

impl<T> Default for Ticks<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: TimeBase> Ticks<T> {
    /// The handler of a timer of the tick's own, which reloads itself every period: counts the
    /// ticks passed. That timer and the time base started a few units apart, so the interrupt may
    /// come just before the deadline: a quarter period of slack allows for it. A handler late by
    /// more than 3/4 period counts the next tick early; the interrupt for that one then finds
    /// nothing new, so none is counted twice.
    pub fn on_periodic_interrupt(&self) {
        let (period, next) = (self.period.load(Ordering::Relaxed), self.next.load(Ordering::Relaxed));
        if period == 0 {
            return; // stopped
        }
        let (n, next) = catch_up(next, period, T::now(), period / 4);
        self.next.store(next, Ordering::Relaxed);
        self.count.fetch_add(n, Ordering::Relaxed);
    }

    /// The handler of a compare channel on the time base itself: counts the ticks passed and
    /// gives `set_compare` the next deadline to match. No slack: the compare matches the time base
    /// exactly.
    pub fn on_compare_interrupt(&self, mut set_compare: impl FnMut(u32)) {
        let (period, mut next) = (self.period.load(Ordering::Relaxed), self.next.load(Ordering::Relaxed));
        if period == 0 {
            return; // stopped
        }
        let mut n = 0u32;
        loop {
            let (passed, after) = catch_up(next, period, T::now(), 0);
            n += passed;
            next = after;
            set_compare(next);
            // A compare value the time base has already passed would match only after a full wrap:
            // if it passed while being set, count that tick here too.
            if (T::now().wrapping_sub(next) as i32) < 0 {
                break;
            }
        }
        self.next.store(next, Ordering::Relaxed);
        self.count.fetch_add(n, Ordering::Relaxed);
    }
}

/// The consumer's side of a tick (the main loop's): which tick it has seen last.
pub struct Tick<T: 'static> {
    ticks: &'static Ticks<T>,
    seen: u32,
}

impl<T: TimeBase> Tick<T> {
    /// The consumer of `ticks`, stopped until `restart`.
    pub const fn new(ticks: &'static Ticks<T>) -> Self {
        Tick { ticks, seen: 0 }
    }

    /// Restarts the tick with a period of `period` time-base units (0 stops it; at most
    /// `MAX_PERIOD`): the next tick is one period from now. Returns that time for the board's timer,
    /// `None` when stopped. Call it with the tick's interrupt off and no longer pending, so that the
    /// handler does not run meanwhile and no expiry of the old period counts in the new one.
    pub fn restart(&mut self, period: u32) -> Option<u32> {
        self.seen = self.ticks.count.load(Ordering::Relaxed);
        self.ticks.period.store(period, Ordering::Relaxed);
        if period == 0 {
            return None;
        }
        let next = T::now().wrapping_add(period);
        self.ticks.next.store(next, Ordering::Relaxed);
        Some(next)
    }

    /// Whether `poll` would return a tick.
    pub fn due(&self) -> bool {
        self.ticks.count.load(Ordering::Relaxed) != self.seen
    }

    /// `Some(missed)` if a tick newer than the last one seen has come, with the ticks skipped in
    /// between (a caller late by more than a period gets the latest tick); `None` if none has.
    pub fn poll(&mut self) -> Option<u32> {
        let now = self.ticks.count.load(Ordering::Relaxed);
        if now == self.seen {
            return None;
        }
        let missed = now.wrapping_sub(self.seen).wrapping_sub(1);
        self.seen = now;
        Some(missed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_nothing_before_the_deadline() {
        assert_eq!(catch_up(1000, 100, 999, 0), (0, 1000));
        assert_eq!(catch_up(1000, 100, 0, 0), (0, 1000));
    }

    #[test]
    fn counts_the_deadline_reached_and_every_period_passed() {
        assert_eq!(catch_up(1000, 100, 1000, 0), (1, 1100));
        assert_eq!(catch_up(1000, 100, 1099, 0), (1, 1100));
        // Late by 3.5 periods: the ticks at 1000, 1100, 1200 and 1300.
        assert_eq!(catch_up(1000, 100, 1350, 0), (4, 1400));
    }

    #[test]
    fn slack_counts_a_deadline_that_early_and_no_earlier() {
        assert_eq!(catch_up(1000, 100, 975, 25), (1, 1100));
        assert_eq!(catch_up(1000, 100, 974, 25), (0, 1000));
        // Late by 3/4 period, the next tick comes within the slack: counted now, not again later.
        assert_eq!(catch_up(1000, 100, 1075, 25), (2, 1200));
        assert_eq!(catch_up(1200, 100, 1100, 25), (0, 1200));
    }

    #[test]
    fn wraps_at_2_pow_32() {
        let next = u32::MAX - 49;
        assert_eq!(catch_up(next, 100, u32::MAX - 50, 0), (0, next));
        assert_eq!(catch_up(next, 100, u32::MAX, 0), (1, 50));
        assert_eq!(catch_up(next, 100, 149, 0), (2, 150));
        // Early by the slack across the wrap.
        assert_eq!(catch_up(10, 100, u32::MAX - 14, 25), (1, 110));
    }

    #[test]
    fn the_longest_period_counts_once() {
        assert_eq!(catch_up(0, MAX_PERIOD, 0, 0), (1, MAX_PERIOD));
        assert_eq!(catch_up(0, MAX_PERIOD, MAX_PERIOD - 1, 0), (1, MAX_PERIOD));
    }

    /// A time base the test sets by hand. Each test has its own, tests running in parallel.
    macro_rules! fake_time_base {
        ($name:ident, $now:ident) => {
            static $now: AtomicU32 = AtomicU32::new(0);
            struct $name;
            impl TimeBase for $name {
                fn now() -> u32 {
                    $now.load(Ordering::Relaxed)
                }
            }
        };
    }

    #[test]
    fn a_periodic_timer_late_by_periods_loses_no_tick() {
        fake_time_base!(Clock, NOW);
        static TICKS: Ticks<Clock> = Ticks::new();
        let mut tick = Tick::new(&TICKS);
        NOW.store(u32::MAX - 150, Ordering::Relaxed);
        assert_eq!(tick.restart(100), Some(u32::MAX - 50));
        // Before the first deadline by more than the slack: no tick.
        NOW.store(u32::MAX - 100, Ordering::Relaxed);
        TICKS.on_periodic_interrupt();
        assert!(!tick.due());
        assert_eq!(tick.poll(), None);
        // The interrupt a little early (the timer started a few units before the time base read).
        NOW.store(u32::MAX - 60, Ordering::Relaxed);
        TICKS.on_periodic_interrupt();
        assert!(tick.due());
        assert_eq!(tick.poll(), Some(0));
        assert!(!tick.due());
        // The next handler late by two periods, past the wrap: three ticks, of which the consumer
        // missed two.
        NOW.store(250, Ordering::Relaxed);
        TICKS.on_periodic_interrupt();
        assert_eq!(tick.poll(), Some(2));
        assert_eq!(tick.poll(), None);
    }

    #[test]
    fn a_compare_set_too_late_is_counted_at_once() {
        fake_time_base!(Clock, NOW);
        static TICKS: Ticks<Clock> = Ticks::new();
        let mut tick = Tick::new(&TICKS);
        assert_eq!(tick.restart(100), Some(100));
        NOW.store(100, Ordering::Relaxed);
        let mut set = [0u32; 4];
        let mut i = 0;
        // The time base reaches each compare value just as it is set, twice.
        TICKS.on_compare_interrupt(|next| {
            set[i] = next;
            i += 1;
            if i < 3 {
                NOW.store(next, Ordering::Relaxed);
            }
        });
        assert_eq!(&set[..i], &[200, 300, 400]);
        assert_eq!(tick.poll(), Some(2));
        // The tick's restart forgets the ticks of the old period, and 0 stops it.
        NOW.store(1000, Ordering::Relaxed);
        TICKS.on_compare_interrupt(|_| {});
        assert_eq!(tick.restart(0), None);
        assert!(!tick.due());
        NOW.store(5000, Ordering::Relaxed);
        TICKS.on_compare_interrupt(|_| panic!("a stopped tick sets no compare"));
        assert_eq!(tick.poll(), None);
    }
}
