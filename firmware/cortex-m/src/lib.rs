//! What the Cortex-M boards share: the byte ring their RX interrupts fill, the stack's high-water
//! mark, the periodic tick's counting and the fault reporter. Each board's memory.x defines
//! `_stack_start`/`_stack_end`, and each enables cortex-m-rt's `paint-stack`.
// On the host for `cargo test` (of the tick's arithmetic, which touches no hardware).
#![cfg_attr(not(test), no_std)]

pub mod fault;
pub mod ring;
pub mod stack;
pub mod tick;
