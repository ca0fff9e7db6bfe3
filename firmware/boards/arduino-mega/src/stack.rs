//! Stack high-water measurement by painting the free RAM between the end of .bss and the stack at boot.

use core::arch::asm;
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

/// Bytes between the end of .bss and the lowest byte the stack has ever written (scans up from
/// __heap_start: ~7 cycles per free byte, up to ~3.5 ms when 8 KB would be free; call it rarely).
pub fn free() -> u32 {
    let start = heap_start();
    let end = stack_pointer();
    let mut p = start;
    while p < end && unsafe { read_volatile(p as *const u8) } == PAINT {
        p += 1;
    }
    (p - start) as u32
}
