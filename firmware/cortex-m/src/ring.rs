//! A single-producer single-consumer byte ring: an interrupt handler pushes, the main loop pops.

use core::cell::UnsafeCell;
use core::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

/// `N` bytes (a power of two). `head` and `tail` count bytes pushed and popped since boot and wrap;
/// the slot is the count modulo `N`, so a full ring (head - tail == N) is told from an empty one.
pub struct Ring<const N: usize> {
    buf: UnsafeCell<[u8; N]>,
    /// Written only by the producer (the RX interrupt).
    head: AtomicUsize,
    /// Written only by the consumer (the main loop).
    tail: AtomicUsize,
    /// Bytes lost: pushed while the ring was full, or overrun in the UART.
    dropped: AtomicU32,
}

// SAFETY: the producer writes only the slot at `head` before publishing it with a Release store, the
// consumer reads only slots below `head` (Acquire) and frees them with a Release store of `tail`;
// so no slot is written and read at once, provided there is one producer and one consumer.
unsafe impl<const N: usize> Sync for Ring<N> {}

impl<const N: usize> Default for Ring<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Ring<N> {
    const MASK: usize = {
        assert!(N.is_power_of_two(), "the ring size must be a power of two");
        N - 1
    };

    /// An empty ring.
    pub const fn new() -> Self {
        Ring {
            buf: UnsafeCell::new([0; N]),
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
            dropped: AtomicU32::new(0),
        }
    }

    /// Producer only. Appends `b`, or counts it dropped when the ring is full.
    pub fn push(&self, b: u8) {
        let head = self.head.load(Ordering::Relaxed);
        if head.wrapping_sub(self.tail.load(Ordering::Acquire)) >= N {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        // SAFETY: the slot at `head` is free (see the Sync impl) and only the producer writes it.
        unsafe { (*self.buf.get())[head & Self::MASK] = b };
        self.head.store(head.wrapping_add(1), Ordering::Release);
    }

    /// Producer only. Counts a byte lost before it reached the ring (a UART overrun).
    pub fn push_lost(&self) {
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }

    /// Consumer only. The oldest byte, if any.
    pub fn pop(&self) -> Option<u8> {
        let tail = self.tail.load(Ordering::Relaxed);
        if tail == self.head.load(Ordering::Acquire) {
            return None;
        }
        // SAFETY: the slot at `tail` was published by the producer's Release store of `head`.
        let b = unsafe { (*self.buf.get())[tail & Self::MASK] };
        self.tail.store(tail.wrapping_add(1), Ordering::Release);
        Some(b)
    }

    /// Consumer only. Nothing to pop.
    pub fn is_empty(&self) -> bool {
        self.tail.load(Ordering::Relaxed) == self.head.load(Ordering::Acquire)
    }

    /// Consumer only. Drops every byte received so far.
    pub fn clear(&self) {
        self.tail.store(self.head.load(Ordering::Acquire), Ordering::Release);
    }

    /// Bytes lost since boot: the ring was full, or the UART overran.
    pub fn dropped(&self) -> u32 {
        self.dropped.load(Ordering::Relaxed)
    }
}
