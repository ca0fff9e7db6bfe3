//! TIM2, one 32-bit timer for both clocks: its counter runs free at 1 MHz (`micros`), and its
//! compare channel 1 raises the application's periodic tick, counted on the counter by
//! `cdpr_fw_cortex_m::tick` so that a handler held off past a period (interrupts masked) loses no
//! tick.

use cdpr_fw_cortex_m::tick::{self, MAX_PERIOD, Ticks, TimeBase};
use cortex_m::peripheral::NVIC;

use crate::clock::TIM2_HZ;
use crate::pac::{self, Interrupt, interrupt};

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

/// The tick's deadlines are µs on the counter.
struct Micros;

impl TimeBase for Micros {
    fn now() -> u32 {
        micros()
    }
}

static TICKS: Ticks<Micros> = Ticks::new();

/// The consumer's side of the tick: which tick it has seen last.
pub struct Tick(tick::Tick<Micros>);

impl Tick {
    /// A stopped tick (until `set_period_us`).
    pub const fn new() -> Self {
        Tick(tick::Tick::new(&TICKS))
    }

    /// Restarts the tick with a period of `period_us` (0 stops it); the next tick is one period
    /// from now. Periods above 2^31 µs (35 min) are cut to that.
    pub fn set_period_us(&mut self, period_us: u32) {
        let t = tim2();
        t.dier().modify(|_, w| w.cc1ie().clear_bit());
        t.sr().write(|w| unsafe { w.bits(!1) }); // CC1IF is rc_w0: write 0 to clear it alone
        // A match the NVIC latched before the stop would otherwise count as a tick of the new period.
        NVIC::unpend(Interrupt::TIM2);
        if let Some(next) = self.0.restart(period_us.min(MAX_PERIOD)) {
            t.ccr1().write(|w| unsafe { w.bits(next) });
            t.dier().modify(|_, w| w.cc1ie().set_bit());
        }
    }

    /// `Some(missed)` if a tick newer than the last one seen has come, with the ticks skipped in
    /// between (a caller late by more than a period gets the latest tick); `None` if none has.
    pub fn poll(&mut self) -> Option<u32> {
        self.0.poll()
    }
}

#[interrupt]
fn TIM2() {
    let t = tim2();
    t.sr().write(|w| unsafe { w.bits(!1) });
    TICKS.on_compare_interrupt(|next| {
        t.ccr1().write(|w| unsafe { w.bits(next) });
    });
}
