//! Volatile access to a memory-mapped peripheral's 32-bit registers by byte offset.

/// A peripheral's register block at a fixed base address.
#[derive(Clone, Copy)]
pub struct Block(usize);

impl Block {
    /// The block at `base`. Only the peripherals of the AN386 map (constants in this crate) are used.
    pub const fn at(base: usize) -> Self {
        Block(base)
    }

    /// Reads the register at `offset`.
    #[inline(always)]
    pub fn read(self, offset: usize) -> u32 {
        // SAFETY: `base + offset` is a register of a peripheral that exists on the AN386 map;
        // volatile because the hardware changes it.
        unsafe { core::ptr::read_volatile((self.0 + offset) as *const u32) }
    }

    /// Writes the register at `offset`.
    #[inline(always)]
    pub fn write(self, offset: usize, value: u32) {
        // SAFETY: as for `read`; a register write has no effect on Rust-visible memory.
        unsafe { core::ptr::write_volatile((self.0 + offset) as *mut u32, value) }
    }
}
