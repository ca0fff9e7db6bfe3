//! Stack high-water measurement by painting the free RAM between the end of .bss and the stack at boot.

use core::arch::asm;
use core::cell::Cell;
use core::ptr::{read_volatile, write_volatile};

/// What unused RAM is painted with; any other value means the stack reached that byte once.
const PAINT: u8 = 0xC5;
/// Bytes just below the stack pointer left unpainted: `paint`'s own call frame lives at and above SP,
/// and this keeps a margin should the compiler ever give it a few bytes of spill space.
const MARGIN: usize = 16;

unsafe extern "C" {
    /// End of .bss/.noinit, defined by avr-libc's linker script (avr6.x); the stack grows down to it.
    static __heap_start: u8;
}

#[inline(always)]
fn heap_start() -> usize {
    &raw const __heap_start as usize
}

#[inline(always)]
fn stack_pointer() -> usize {
    let (lo, hi): (u8, u8);
    // SPL/SPH at I/O addresses 0x3D/0x3E (the PAC exposes no SP register)
    unsafe { asm!("in {0}, 0x3d", "in {1}, 0x3e", out(reg) lo, out(reg) hi, options(nomem, nostack)) };
    (hi as usize) << 8 | lo as usize
}

/// Paints [__heap_start, SP - MARGIN). Call once, first thing in `main`, before interrupts are
/// enabled. Volatile stores keep LLVM from turning the loop into a `memset` call, whose return
/// address would sit inside the area being painted.
#[inline(never)]
pub fn paint() {
    let start = heap_start();
    let end = stack_pointer().saturating_sub(MARGIN);
    let mut p = start;
    while p < end {
        unsafe { write_volatile(p as *mut u8, PAINT) };
        p += 1;
    }
}

/// Bytes one [`Sweep::step`] examines: ~7 cycles each, so a step costs ~60 µs, where a whole scan
/// of the ~1.9 KB the hybrid loop leaves free costs 0.84 ms, which a 40 Hz tick cannot spare.
const STEP: usize = 128;

/// The high-water scan spread over calls: each [`step`](Sweep::step) reads up to [`STEP`] bytes
/// upwards from where the last one stopped, and a sweep ends at the first byte the stack has written
/// (or at SP). A sweep started after the deepest point was reached finds it, so the answer lags the
/// stack by at most one sweep (free / STEP calls: 15 with 1.9 KB free).
pub struct Sweep {
    at: Cell<usize>,
    last: Cell<Option<u32>>,
}

impl Sweep {
    /// No sweep done yet.
    pub const fn new() -> Self {
        Sweep { at: Cell::new(0), last: Cell::new(None) }
    }

    /// Scans one more step (the first call a whole sweep, so that there is a figure from the start);
    /// the bytes between the end of .bss and the lowest byte the stack had written, as the last
    /// completed sweep found them.
    // One copy, called from the tick and `free`: inlined, the tick grew by 250 bytes of flash.
    #[inline(never)]
    pub fn step(&self) -> u32 {
        loop {
            if let Some(free) = self.advance() {
                self.last.set(Some(free));
                return free;
            }
            if let Some(free) = self.last.get() {
                return free;
            }
        }
    }

    /// Reads up to [`STEP`] bytes; the free bytes if that ended a sweep.
    #[inline(always)]
    fn advance(&self) -> Option<u32> {
        let start = heap_start();
        let end = stack_pointer();
        let mut p = self.at.get().max(start);
        let stop = (p + STEP).min(end);
        while p < stop && unsafe { read_volatile(p as *const u8) } == PAINT {
            p += 1;
        }
        if p < stop || p >= end {
            self.at.set(start);
            Some((p - start) as u32)
        } else {
            self.at.set(p);
            None
        }
    }
}

impl Default for Sweep {
    fn default() -> Self {
        Self::new()
    }
}

/// The whole scan at once (~7 cycles per free byte, 0.84 ms with 1.9 KB free): for reports that
/// run rarely and want the value now.
pub fn free() -> u32 {
    Sweep::new().step()
}
