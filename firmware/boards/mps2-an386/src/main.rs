//! cdpr firmware for the MPS2 AN386 (Cortex-M4F, 25 MHz) as QEMU emulates it: `-M mps2-an386`.
#![no_std]
#![no_main]

mod board;
mod clock;
mod fault;
mod heartbeat;
#[cfg(feature = "link-check")]
mod link_check;
mod mmio;
mod tick;
#[cfg(feature = "tick-check")]
mod tick_check;
mod uart;
mod vectors;

use cdpr_fw_cortex_m::{ring, stack};
use cortex_m_rt::entry;

/// SYSCLK, which clocks the core, SysTick and the APB peripherals (hw/arm/mps2.c: SYSCLK_FRQ).
pub const SYSCLK_HZ: u32 = 25_000_000;

#[entry]
fn main() -> ! {
    let Some(mut board) = board::Mps2::take() else { unreachable!("main runs once") };
    #[cfg(feature = "link-check")]
    link_check::run(&mut board);
    #[cfg(feature = "tick-check")]
    tick_check::run(&mut board);
    #[cfg(not(any(feature = "link-check", feature = "tick-check")))]
    cdpr_firmware::run(&mut board)
}
