//! Feature `link-check`: instead of the application, echoes host bytes back and onto the bus, and
//! bus bytes to the host, so that scripts/qemu-mps2-echo-test.py can check both UARTs end to end.

use cdpr_firmware::Board;

use crate::board::Mps2;

/// Bus bytes go to the host once the bus has been quiet this long, µs: so that, as in the
/// application, nothing is transmitted while a burst is received, and the burst's time on the host
/// side is the receive time plus this.
const QUIET_US: u32 = 2000;

/// Forwards bytes until reset. Each host byte is sent on the bus as a frame of its own, so the
/// echo drop of `bus_send` is exercised too: nothing sent may come back from the bus. Sleeps
/// while nothing is to be done (`Mps2::idle`), as an emulated core should.
pub fn run(board: &mut Mps2) -> ! {
    // The tick wakes `idle` every millisecond, to notice the quiet that ends a bus burst.
    board.set_period_us(1000);
    let mut burst = [0u8; 1024];
    let (mut len, mut last_us) = (0usize, 0u32);
    loop {
        while let Ok(Some(b)) = board.host_read() {
            board.host_write(&[b]);
            board.bus_send(&[b]);
        }
        while len < burst.len() {
            let Ok(Some(b)) = board.bus_read() else { break };
            burst[len] = b;
            len += 1;
            last_us = board.micros();
        }
        if len > 0 && (len == burst.len() || board.micros().wrapping_sub(last_us) > QUIET_US) {
            board.host_write(&burst[..len]);
            len = 0;
        }
        let _ = board.poll_tick();
        board.idle();
    }
}
