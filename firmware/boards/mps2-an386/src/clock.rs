//! The time base: the CMSDK dual timer's first counter, free-running down from 2^32 - 1 at SYSCLK.
//!
//! QEMU implements no DWT cycle counter (CYCCNT reads 0), so `cycles()` is not the core's count: it
//! is SYSCLK time read off this counter (one register read, 40 ns steps, wraps every 171.8 s).
//! `micros()` extends it by the wraps, which its interrupt (IRQ 10, one every 171.8 s) counts, so it
//! wraps at 2^32 µs exactly. Neither depends on an interrupt per millisecond: a late handler (the
//! host descheduling QEMU) cannot lose time, as a SysTick millisecond count would. Without
//! `-icount`, QEMU runs the counter on the host's clock, i.e. this is wall time.

use core::sync::atomic::{AtomicU32, Ordering};

use crate::SYSCLK_HZ;
use crate::mmio::Block;

/// The CMSDK APB dual timer of the AN386 (hw/arm/mps2.c: 0x40002000, combined IRQ 10); counter 1.
const DUALTIMER: Block = Block::at(0x4000_2000);
const VALUE: usize = 0x04;
const CONTROL: usize = 0x08;
const INTCLR: usize = 0x0C;
const RIS: usize = 0x10;

/// 32-bit, no prescaler, free-running (MODE 0: wraps from 0 to 2^32 - 1), interrupt at the wrap.
const CONTROL_SIZE_32: u32 = 1 << 1;
const CONTROL_INTEN: u32 = 1 << 5;
const CONTROL_ENABLE: u32 = 1 << 7;

const CYCLES_PER_US: u32 = SYSCLK_HZ / 1_000_000;
/// 2^32 cycles = WRAP_US µs + WRAP_REM cycles.
const WRAP_US: u32 = (1u64 << 32) as u32 / CYCLES_PER_US;
const WRAP_REM: u32 = ((1u64 << 32) % CYCLES_PER_US as u64) as u32;

/// µs at the last counted wrap (mod 2^32), and the cycles beyond them (< CYCLES_PER_US). Written by
/// the wrap handler only; read in a critical section.
static BASE_US: AtomicU32 = AtomicU32::new(0);
static BASE_REM: AtomicU32 = AtomicU32::new(0);

/// Starts the counter at 0 cycles.
pub fn start() {
    DUALTIMER.write(CONTROL, CONTROL_SIZE_32);
    // In free-running mode a LOAD write sets the count without becoming a limit.
    DUALTIMER.write(0x00, u32::MAX);
    DUALTIMER.write(INTCLR, 1);
    DUALTIMER.write(CONTROL, CONTROL_SIZE_32 | CONTROL_INTEN | CONTROL_ENABLE);
}

/// SYSCLK cycles since `start` (wraps at 2^32).
pub fn cycles() -> u32 {
    !DUALTIMER.read(VALUE)
}

/// `base` advanced by one wrap.
fn after_wrap((us, rem): (u32, u32)) -> (u32, u32) {
    let rem = rem + WRAP_REM;
    if rem >= CYCLES_PER_US {
        (us.wrapping_add(WRAP_US + 1), rem - CYCLES_PER_US)
    } else {
        (us.wrapping_add(WRAP_US), rem)
    }
}

/// Microseconds since `start` (wraps at 2^32).
pub fn micros() -> u32 {
    let ((us, rem), lo) = cortex_m::interrupt::free(|_| {
        let base = (BASE_US.load(Ordering::Relaxed), BASE_REM.load(Ordering::Relaxed));
        let lo = cycles();
        // A wrap whose handler has not run (we hold it off, or a higher-priority handler called us):
        // the count is one wrap ahead of the base if it was read after the wrap, i.e. is small.
        if DUALTIMER.read(RIS) & 1 != 0 && lo < 1 << 31 { (after_wrap(base), lo) } else { (base, lo) }
    });
    let carry = (lo % CYCLES_PER_US + rem >= CYCLES_PER_US) as u32;
    us.wrapping_add(lo / CYCLES_PER_US).wrapping_add(carry)
}

/// Busy-waits `n` SYSCLK cycles (at least).
pub fn delay_cycles(n: u32) {
    let t0 = cycles();
    while cycles().wrapping_sub(t0) < n {}
}

/// The dual timer's interrupt handler (the vector table's entry 10): counts a wrap.
pub extern "C" fn on_wrap() {
    DUALTIMER.write(INTCLR, 1);
    let (us, rem) = after_wrap((BASE_US.load(Ordering::Relaxed), BASE_REM.load(Ordering::Relaxed)));
    BASE_US.store(us, Ordering::Relaxed);
    BASE_REM.store(rem, Ordering::Relaxed);
}
