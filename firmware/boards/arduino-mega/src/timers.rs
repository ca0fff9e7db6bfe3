//! Timer3 as the free-running clock (`cycles`, `micros`) and Timer1 as the periodic tick.

use core::arch::asm;
use core::ptr::{read_volatile, write_volatile};

use avr_device::atmega2560 as pac;

/// Timer3 overflows (every 65 536 cycles = 4.096 ms); the high half of the cycle counter.
static mut T3_OVERFLOWS: u32 = 0;
/// Timer1 compare matches since boot: one per tick.
static mut TICKS: u32 = 0;

// TCCRnB clock-select value CSn2:0 = 001: the timer counts every CPU cycle.
const CS_CLK1: u8 = 0b001;
/// TCCR1B WGM12 (with WGM13:10 otherwise 0): mode 4, CTC, counting 0..=OCR1A then restarting.
const WGM12: u8 = 1 << 3;
const TOV: u8 = 1 << 0;
const OCF_A: u8 = 1 << 1;
const OCIE_A: u8 = 1 << 1;
const TOIE: u8 = 1 << 0;
/// SMCR: sleep enable with SM2:0 = 0 (idle: timers and USARTs keep running, any interrupt wakes).
pub(crate) const SMCR_IDLE: u8 = 1;

/// Shortest tick accepted: below this the tick interrupt alone would eat a noticeable share of CPU.
pub const MIN_PERIOD_US: u32 = 50;
/// Longest tick: 65 536 counts at clk/1024 (64 µs each) = 4.194 s.
pub const MAX_PERIOD_US: u32 = 4_194_304;

/// Starts Timer3 at clk/1 in normal mode (compare outputs off: PE3..PE5 stay GPIO) with its
/// overflow interrupt, and selects idle sleep for `wait_tick`.
pub fn init(tc3: &pac::TC3, cpu: &pac::CPU) {
    tc3.tccr3a().write(|w| unsafe { w.bits(0) });
    tc3.tcnt3().write(|w| unsafe { w.bits(0) });
    tc3.tifr3().write(|w| unsafe { w.bits(TOV) });
    tc3.timsk3().write(|w| unsafe { w.bits(TOIE) });
    tc3.tccr3b().write(|w| unsafe { w.bits(CS_CLK1) });
    cpu.smcr().write(|w| unsafe { w.bits(SMCR_IDLE) });
}

/// The 32-bit cycle count, `(overflows << 16) | TCNT3`, consistent even across an overflow that
/// has happened but whose interrupt has not run yet. About 30 cycles, interrupts off for ~20.
#[inline]
pub fn cycles(tc3: &pac::TC3) -> u32 {
    avr_device::interrupt::free(|_| {
        let count = tc3.tcnt3().read().bits();
        let mut ovf = unsafe { read_volatile(&raw const T3_OVERFLOWS) };
        // TOV3 pending and a small count: the wrap happened before we read TCNT3
        if tc3.tifr3().read().bits() & TOV != 0 && count < 0x8000 {
            ovf = ovf.wrapping_add(1);
        }
        (ovf << 16) | count as u32
    })
}

/// Microseconds since boot, 1 µs resolution, wrapping at 2^32 µs (71.6 min) like a plain u32
/// counter: built as `(overflows << 12) | (TCNT3 >> 4)` (16 cycles per µs, 4096 µs per overflow),
/// so it does not wrap with `cycles` (2^32 cycles = 268 s).
#[inline]
pub fn micros(tc3: &pac::TC3) -> u32 {
    avr_device::interrupt::free(|_| {
        let count = tc3.tcnt3().read().bits();
        let mut ovf = unsafe { read_volatile(&raw const T3_OVERFLOWS) };
        if tc3.tifr3().read().bits() & TOV != 0 && count < 0x8000 {
            ovf = ovf.wrapping_add(1);
        }
        (ovf << 12) | (count >> 4) as u32
    })
}

/// Ticks since boot (or since the last `set_period`).
#[inline]
pub fn ticks() -> u32 {
    avr_device::interrupt::free(|_| unsafe { read_volatile(&raw const TICKS) })
}

/// (Re)starts Timer1 in CTC mode with the finest prescaler whose 16-bit range holds the period;
/// returns the tick count at the restart. The period is exact when `period_us × 16` is a multiple
/// of the prescaler: always below 4096 µs (clk/1), in 0.5 µs steps to 32 768 µs (clk/8), 4 µs
/// steps to 262 ms (clk/64), then 16 µs and 64 µs steps; otherwise it is rounded down.
pub fn set_period(tc1: &pac::TC1, period_us: u32) -> u32 {
    let period_us = period_us.clamp(MIN_PERIOD_US, MAX_PERIOD_US);
    let cycles = period_us * (crate::CPU_HZ / 1_000_000);
    // (CS1 bits, log2 of the prescaler): the finest clock whose 16-bit count holds the period
    let (cs, shift) = match cycles {
        0..=0x1_0000 => (0b001, 0),
        0x1_0001..=0x8_0000 => (0b010, 3),
        0x8_0001..=0x40_0000 => (0b011, 6),
        0x40_0001..=0x100_0000 => (0b100, 8),
        _ => (0b101, 10),
    };
    let top = ((cycles >> shift) - 1) as u16;
    avr_device::interrupt::free(|_| {
        tc1.tccr1b().write(|w| unsafe { w.bits(0) }); // stop while reprogramming
        tc1.tccr1a().write(|w| unsafe { w.bits(0) });
        tc1.tcnt1().write(|w| unsafe { w.bits(0) });
        tc1.ocr1a().write(|w| unsafe { w.bits(top) });
        tc1.tifr1().write(|w| unsafe { w.bits(OCF_A) }); // a stale match must not count as a tick
        tc1.timsk1().write(|w| unsafe { w.bits(OCIE_A) });
        tc1.tccr1b().write(|w| unsafe { w.bits(WGM12 | cs) });
        unsafe { read_volatile(&raw const TICKS) }
    })
}

/// Sleeps (idle mode) until the tick count differs from `last`; returns the new count.
pub fn wait_tick_after(last: u32) -> u32 {
    loop {
        avr_device::interrupt::disable();
        let now = unsafe { read_volatile(&raw const TICKS) };
        if now != last {
            unsafe { avr_device::interrupt::enable() };
            return now;
        }
        // `sei` lets the next instruction run before any pending interrupt, so a tick that fires
        // between the check above and here still wakes this `sleep` instead of being slept through.
        unsafe { asm!("sei", "sleep") };
    }
}

#[avr_device::interrupt(atmega2560)]
fn TIMER3_OVF() {
    unsafe {
        let p = &raw mut T3_OVERFLOWS;
        write_volatile(p, read_volatile(p).wrapping_add(1));
    }
}

#[avr_device::interrupt(atmega2560)]
fn TIMER1_COMPA() {
    unsafe {
        let p = &raw mut TICKS;
        write_volatile(p, read_volatile(p).wrapping_add(1));
    }
}
