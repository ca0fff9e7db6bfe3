//! Firmware entry for the Arduino Mega 2560: bring the board up and hand it to the application.
#![no_std]
#![no_main]

use cdpr_fw_mega::Mega;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    cdpr_firmware::run(&mut board)
}
