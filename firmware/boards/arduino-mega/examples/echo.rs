//! Bring-up firmware: echoes host bytes back and onto the servo bus, and bus bytes to the host.
#![no_std]
#![no_main]

use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    board.set_period_us(20_000);
    loop {
        while let Ok(Some(b)) = board.host_read() {
            board.host_write(&[b]);
            board.bus_send(&[b]);
        }
        while let Ok(Some(b)) = board.bus_read() {
            board.host_write(&[b]);
        }
    }
}
