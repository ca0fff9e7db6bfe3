//! Stack high-water mark: cortex-m-rt's `paint-stack` fills the stack with 0xCCCCCCCC before main;
//! the words still painted, counted from the low end, were never written.

use cortex_m_rt::STACK_PAINT_VALUE;

unsafe extern "C" {
    /// Low end of the stack (the board's memory.x).
    static _stack_end: u32;
    /// High end, the initial SP (memory.x).
    static _stack_start: u32;
}

/// Bytes at the low end of the stack never written since boot. Scans word by word up to the
/// deepest point reached, so it costs about one load per 4 free bytes (64 KiB stack: 16 Ki loads).
pub fn free_bytes() -> u32 {
    let low = &raw const _stack_end;
    let high = &raw const _stack_start;
    let mut p = low;
    // SAFETY: [low, high) is the stack, mapped RAM; volatile because handlers push onto it while
    // we read, and a word below SP is only ever written by such pushes, never freed memory.
    while p < high && unsafe { p.read_volatile() } == STACK_PAINT_VALUE {
        p = unsafe { p.add(1) };
    }
    (p as usize - low as usize) as u32
}

/// Size of the stack, bytes.
pub fn size_bytes() -> u32 {
    (&raw const _stack_start as usize - &raw const _stack_end as usize) as u32
}
