//! cdpr firmware for an STM32F411 (Cortex-M4F at 100 MHz): WeAct's "Black Pill" or ST's Nucleo-F411RE.
#![no_std]
#![no_main]

mod board;
mod clock;
mod fault;
mod tick;
mod uart;

use cdpr_fw_cortex_m::{ring, stack};
use cortex_m_rt::entry;
use stm32f4::stm32f411 as pac;

#[entry]
fn main() -> ! {
    let Some(mut board) = board::Stm32f411::take() else { unreachable!("main runs once") };
    cdpr_firmware::run(&mut board)
}
