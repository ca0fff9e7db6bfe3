//! What the Cortex-M boards share: the byte ring their RX interrupts fill, and the stack's
//! high-water mark. Each board's memory.x defines `_stack_start`/`_stack_end`, and each enables
//! cortex-m-rt's `paint-stack`.
#![no_std]

pub mod ring;
pub mod stack;
