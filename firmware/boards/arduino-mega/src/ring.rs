//! Byte ring buffers between an interrupt and the main loop, without locking: filled by a receive
//! interrupt and drained by the main loop, or filled by the main loop and drained by the transmit
//! interrupt.

use core::cell::UnsafeCell;
use core::ptr::{read_volatile, write_volatile};

/// A single-producer single-consumer queue of `N` bytes (a power of two, at most 256), holding up
/// to `N - 1`. Lock-free on AVR because each side owns one `u8` index and byte loads and stores
/// are atomic; volatile accesses keep the compiler from caching or reordering them across the ISR.
pub struct Ring<const N: usize> {
    buf: UnsafeCell<[u8; N]>,
    /// Next slot the producer writes; only the producer stores it.
    head: UnsafeCell<u8>,
    /// Next slot the consumer reads; only the consumer stores it.
    tail: UnsafeCell<u8>,
    /// Bytes dropped because the ring was full (wraps at 256); producer-owned.
    overruns: UnsafeCell<u8>,
}

// SAFETY: shared between one producer (push, try_push) and one consumer (pop, clear), one of them an
// interrupt handler and the other the main loop; each index has a single writer and byte accesses
// cannot tear.
unsafe impl<const N: usize> Sync for Ring<N> {}

impl<const N: usize> Ring<N> {
    const MASK: u8 = {
        assert!(N.is_power_of_two() && N >= 2 && N <= 256, "ring size must be a power of two <= 256");
        (N - 1) as u8
    };

    pub const fn new() -> Self {
        Self {
            buf: UnsafeCell::new([0; N]),
            head: UnsafeCell::new(0),
            tail: UnsafeCell::new(0),
            overruns: UnsafeCell::new(0),
        }
    }

    /// Appends a byte, or counts it as an overrun when full.
    ///
    /// # Safety
    /// Only one context (for a receive ring, its interrupt) may ever push.
    #[inline(always)]
    pub unsafe fn push(&self, byte: u8) {
        unsafe {
            let head = read_volatile(self.head.get());
            let next = head.wrapping_add(1) & Self::MASK;
            if next == read_volatile(self.tail.get()) {
                let o = read_volatile(self.overruns.get());
                write_volatile(self.overruns.get(), o.wrapping_add(1));
                return;
            }
            write_volatile((self.buf.get() as *mut u8).add(head as usize), byte);
            // published last, so the consumer never sees the slot before the byte is in it
            write_volatile(self.head.get(), next);
        }
    }

    /// Appends a byte if there is room; `false` (and nothing counted) when full.
    ///
    /// # Safety
    /// Only one context may ever push.
    #[inline(always)]
    pub unsafe fn try_push(&self, byte: u8) -> bool {
        unsafe {
            let head = read_volatile(self.head.get());
            let next = head.wrapping_add(1) & Self::MASK;
            if next == read_volatile(self.tail.get()) {
                return false;
            }
            write_volatile((self.buf.get() as *mut u8).add(head as usize), byte);
            write_volatile(self.head.get(), next);
            true
        }
    }

    /// Takes the oldest byte. Only one context may pop or clear (a single consumer).
    #[inline]
    pub fn pop(&self) -> Option<u8> {
        unsafe {
            let tail = read_volatile(self.tail.get());
            if tail == read_volatile(self.head.get()) {
                return None;
            }
            let byte = read_volatile((self.buf.get() as *const u8).add(tail as usize));
            write_volatile(self.tail.get(), tail.wrapping_add(1) & Self::MASK);
            Some(byte)
        }
    }

    /// Drops everything received so far (consumer side: moves the tail up to the head).
    #[inline]
    pub fn clear(&self) {
        unsafe { write_volatile(self.tail.get(), read_volatile(self.head.get())) }
    }

    /// Bytes dropped because the main loop did not drain the ring in time (wraps at 256: the board
    /// reports what it gained since it last looked).
    pub fn overruns(&self) -> u8 {
        unsafe { read_volatile(self.overruns.get()) }
    }
}
