//! The application's periodic tick: CMSDK APB timer 0 (IRQ 8) at PCLK, one interrupt a period,
//! counted on the time base (`clock::cycles`) by `cdpr_fw_cortex_m::tick`, so that a handler late by
//! more than a period (interrupts masked, or the host descheduling QEMU) loses no tick.

use cdpr_fw_cortex_m::tick::{self, MAX_PERIOD, Ticks, TimeBase};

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

/// The tick's deadlines are SYSCLK cycles.
struct Cycles;

impl TimeBase for Cycles {
    fn now() -> u32 {
        clock::cycles()
    }
}

static TICKS: Ticks<Cycles> = Ticks::new();

/// The consumer's side of the tick: which tick it has seen last.
pub struct Tick(tick::Tick<Cycles>);

impl Tick {
    /// A stopped tick (until `set_period_us`).
    pub const fn new() -> Self {
        Tick(tick::Tick::new(&TICKS))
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
        let cycles = cycles.min(u64::from(MAX_PERIOD)) as u32;
        let reload = cycles.saturating_sub(1);
        // The counter too, so that the first tick is a full period away (QEMU also loads it on a
        // RELOAD write).
        TIMER0.write(RELOAD, reload);
        TIMER0.write(VALUE, reload);
        // A RELOAD of 0 (a period of 0 or 1 cycle) is no period: the timer stays stopped.
        // The two clocks start a few cycles apart: the handler allows for it.
        if self.0.restart(if reload != 0 { cycles } else { 0 }).is_some() {
            TIMER0.write(CTRL, CTRL_EN | CTRL_IRQEN);
        }
    }

    /// Whether `poll` would return a tick.
    pub fn due(&self) -> bool {
        self.0.due()
    }

    /// `Some(missed)` if a tick newer than the last one seen has come, with the ticks skipped in
    /// between (a caller late by more than a period gets the latest tick); `None` if none has.
    pub fn poll(&mut self) -> Option<u32> {
        self.0.poll()
    }
}

/// Timer 0's interrupt handler (the vector table's entry 8): counts every tick time passed.
pub extern "C" fn on_timer0() {
    TIMER0.write(INTCLEAR, 1);
    TICKS.on_periodic_interrupt();
}
