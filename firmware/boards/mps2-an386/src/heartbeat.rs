//! Keeps QEMU's main loop turning, without which its CMSDK UART model never receives a byte.
//!
//! QEMU (hw/char/cmsdk-apb-uart.c) asks whether the UART can take a byte only when its main loop
//! runs: enabling RX or reading DATA does not tell it (no qemu_chr_fe_accept_input). With no QEMU
//! timer armed and the core asleep in WFI, the main loop sleeps for good and no byte ever arrives
//! (seen when the time base stopped using a 1 kHz SysTick). So the dual timer's second counter runs
//! periodic every millisecond with its interrupt off: it turns QEMU's main loop at 1 kHz and costs
//! the guest nothing. (Re-arming a timer after each received byte, to wake the loop at once, was
//! tried and measured no faster.) On real hardware it is an idle counter.

use crate::SYSCLK_HZ;
use crate::mmio::Block;

/// The dual timer's second counter (0x40002020); the first is the time base (clock.rs).
const DUAL2: Block = Block::at(0x4000_2020);
const LOAD: usize = 0x00;
const CONTROL: usize = 0x08;
/// 32-bit, periodic, enabled, no interrupt.
const CONTROL_HEARTBEAT: u32 = (1 << 1) | (1 << 6) | (1 << 7);

/// Starts the heartbeat.
pub fn start() {
    DUAL2.write(CONTROL, 0);
    DUAL2.write(LOAD, SYSCLK_HZ / 1000 - 1);
    DUAL2.write(CONTROL, CONTROL_HEARTBEAT);
}
