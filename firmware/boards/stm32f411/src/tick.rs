//! TIM2, one 32-bit timer for both clocks: its counter runs free at 1 MHz (`micros`), and its
//! compare channel 1 raises the application's periodic tick.
//!
//! The compare handler counts the periods elapsed on the counter, not its own runs, so that a
//! handler held off past a period (interrupts masked) loses no tick: it counts every one passed.

use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::NVIC;

use crate::clock::TIM2_HZ;
use crate::pac::{self, Interrupt, interrupt};

/// Ticks since boot, counted by the compare handler (wraps).
static TICKS: AtomicU32 = AtomicU32::new(0);
/// The period, µs (0: stopped), and the counter value of the next tick. Written with the compare
/// interrupt off (`set_period_us`) or by its handler only.
static PERIOD: AtomicU32 = AtomicU32::new(0);
static NEXT: AtomicU32 = AtomicU32::new(0);

fn tim2() -> &'static pac::tim2::RegisterBlock {
    // SAFETY: TIM2 is this module's alone (the board takes the peripherals once); a shared
    // reference to memory-mapped registers is what the PAC hands out too.
    unsafe { &*pac::TIM2::ptr() }
}

/// Starts the counter at 0, counting µs (TIM2_HZ / 100 = 1 MHz), free-running over all 32 bits.
pub fn start(rcc: &pac::RCC) {
    rcc.apb1enr().modify(|_, w| w.tim2en().set_bit());
    let t = tim2();
    t.cr1().write(|w| w);
    t.psc().write(|w| unsafe { w.bits(TIM2_HZ / 1_000_000 - 1) });
    t.arr().write(|w| unsafe { w.bits(u32::MAX) });
    // The prescaler is loaded at an update event only: force one now.
    t.egr().write(|w| w.ug().set_bit());
    t.sr().write(|w| unsafe { w.bits(0) });
    t.cr1().write(|w| w.cen().set_bit());
}

/// µs since `start` (wraps at 2^32).
pub fn micros() -> u32 {
    tim2().cnt().read().bits()
}

/// The consumer's side of the tick: which tick it has seen last.
pub struct Tick {
    seen: u32,
}

impl Tick {
    /// A stopped tick (until `set_period_us`).
    pub const fn new() -> Self {
        Tick { seen: 0 }
    }

    /// Restarts the tick with a period of `period_us` (0 stops it); the next tick is one period
    /// from now. Periods above 2^31 µs (35 min) are cut to that.
    pub fn set_period_us(&mut self, period_us: u32) {
        let t = tim2();
        t.dier().modify(|_, w| w.cc1ie().clear_bit());
        t.sr().write(|w| unsafe { w.bits(!1) }); // CC1IF is rc_w0: write 0 to clear it alone
        // A match the NVIC latched before the stop would otherwise count as a tick of the new period.
        NVIC::unpend(Interrupt::TIM2);
        let period = period_us.min(1 << 31);
        self.seen = TICKS.load(Ordering::Relaxed);
        PERIOD.store(period, Ordering::Relaxed);
        if period != 0 {
            let next = micros().wrapping_add(period);
            NEXT.store(next, Ordering::Relaxed);
            t.ccr1().write(|w| unsafe { w.bits(next) });
            t.dier().modify(|_, w| w.cc1ie().set_bit());
        }
    }

    /// `Some(missed)` if a tick newer than the last one seen has come, with the ticks skipped in
    /// between (a caller late by more than a period gets the latest tick); `None` if none has.
    pub fn poll(&mut self) -> Option<u32> {
        let now = TICKS.load(Ordering::Relaxed);
        if now == self.seen {
            return None;
        }
        let missed = now.wrapping_sub(self.seen).wrapping_sub(1);
        self.seen = now;
        Some(missed)
    }
}

#[interrupt]
fn TIM2() {
    let t = tim2();
    t.sr().write(|w| unsafe { w.bits(!1) });
    let (period, mut next) = (PERIOD.load(Ordering::Relaxed), NEXT.load(Ordering::Relaxed));
    if period == 0 {
        return;
    }
    let mut n = 0u32;
    loop {
        let now = micros();
        while now.wrapping_sub(next) as i32 >= 0 {
            next = next.wrapping_add(period);
            n += 1;
        }
        t.ccr1().write(|w| unsafe { w.bits(next) });
        // A compare value the counter has already passed would match only after a full wrap
        // (71 min): if it passed while we wrote it, count that tick here too.
        if (micros().wrapping_sub(next) as i32) < 0 {
            break;
        }
    }
    NEXT.store(next, Ordering::Relaxed);
    TICKS.fetch_add(n, Ordering::Relaxed);
}
