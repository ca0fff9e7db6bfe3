//! Bring-up firmware: panics 10 ms after boot, to check the panic handler (marker on USART0, then halt).
#![no_std]
#![no_main]

use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    board.host_write(b"boot\n");
    let t0 = board.micros();
    while board.micros().wrapping_sub(t0) < 10_000 {}
    // an index the compiler cannot prove in range: a real bounds-check panic
    let table = [1u8, 2, 3];
    let i = core::hint::black_box(7usize);
    board.host_write(&[table[i]]);
    loop {
        core::hint::spin_loop();
    }
}
