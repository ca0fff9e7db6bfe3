//! The application's periodic tick: CMSDK APB timer 0 (IRQ 8) at PCLK, one interrupt a period.
//!
//! The handler counts the periods elapsed on the time base (`clock::cycles`), not its own runs: if it
//! runs late by more than a period (interrupts masked, or the host descheduling QEMU), the timer's
//! single interrupt flag has merged several expiries into one, and counting runs would lose ticks.

use core::sync::atomic::{AtomicU32, Ordering};

use crate::clock;
use crate::mmio::Block;
use crate::vectors::Irq;

const CTRL: usize = 0x00;
const VALUE: usize = 0x04;
const RELOAD: usize = 0x08;
/// INTSTATUS on read, INTCLEAR (write 1 to clear) on write.
const INTCLEAR: usize = 0x0C;

const CTRL_EN: u32 = 1 << 0;
const CTRL_IRQEN: u32 = 1 << 3;

/// CMSDK APB timer 0 of the AN386 (hw/arm/mps2.c: 0x40000000, IRQ 8, PCLK = SYSCLK).
const TIMER0: Block = Block::at(0x4000_0000);

/// Ticks since boot, counted by the timer's interrupt handler (wraps).
static TICKS: AtomicU32 = AtomicU32::new(0);
/// The period in cycles, and the time (`clock::cycles`) of the next tick. Written with the timer
/// stopped (`set_period_us`) or by its handler only.
static PERIOD: AtomicU32 = AtomicU32::new(0);
static NEXT: AtomicU32 = AtomicU32::new(0);

/// The consumer's side of the tick: which tick it has seen last.
pub struct Tick {
    seen: u32,
}

impl Tick {
    /// A stopped tick (until `set_period_us`).
    pub const fn new() -> Self {
        Tick { seen: 0 }
    }

    /// Restarts the timer with a period of `period_us` (0 stops it); the next tick is one period
    /// from now. Periods longer than 2^31 SYSCLK cycles (85.9 s) are cut to that.
    pub fn set_period_us(&mut self, period_us: u32, pclk_hz: u32) {
        TIMER0.write(CTRL, 0);
        TIMER0.write(INTCLEAR, 1);
        // An expiry the NVIC latched before the stop would otherwise count as a tick of the new period.
        cortex_m::peripheral::NVIC::unpend(Irq::Timer0);
        let cycles = u64::from(period_us) * u64::from(pclk_hz / 1_000_000);
        // The counter goes RELOAD..=0 and holds 0 for a cycle: RELOAD + 1 cycles a period.
        let cycles = cycles.min(1 << 31) as u32;
        let reload = cycles.saturating_sub(1);
        // The counter too, so that the first tick is a full period away (QEMU also loads it on a
        // RELOAD write).
        TIMER0.write(RELOAD, reload);
        TIMER0.write(VALUE, reload);
        self.seen = TICKS.load(Ordering::Relaxed);
        PERIOD.store(cycles, Ordering::Relaxed);
        if reload != 0 {
            // The two clocks start a few cycles apart: the handler allows for it.
            NEXT.store(clock::cycles().wrapping_add(cycles), Ordering::Relaxed);
            TIMER0.write(CTRL, CTRL_EN | CTRL_IRQEN);
        }
    }

    /// Whether `poll` would return a tick.
    pub fn due(&self) -> bool {
        TICKS.load(Ordering::Relaxed) != self.seen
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

/// Timer 0's interrupt handler (the vector table's entry 8): counts every tick time passed.
pub extern "C" fn on_timer0() {
    TIMER0.write(INTCLEAR, 1);
    let (period, mut next) = (PERIOD.load(Ordering::Relaxed), NEXT.load(Ordering::Relaxed));
    if period == 0 {
        return; // stopped
    }
    // A quarter period of slack: timer 0 and the time base started a few cycles apart, so the
    // interrupt may come just before `next`. A handler late by more than 3/4 period counts the
    // next tick early; the interrupt for it then finds nothing new, so none is counted twice.
    let slack = period / 4;
    let now = clock::cycles();
    let mut n = 0u32;
    while now.wrapping_sub(next) as i32 >= -(slack as i32) {
        next = next.wrapping_add(period);
        n += 1;
    }
    NEXT.store(next, Ordering::Relaxed);
    TICKS.fetch_add(n, Ordering::Relaxed);
}
