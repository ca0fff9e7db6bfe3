//! Feature `tick-check`: instead of the application, measures the tick (`poll_tick`) against the clocks and
//! reports on the host link once a second, for scripts/qemu-mps2-tick-check.py to compare with wall time.

use core::fmt::Write;

use cdpr_firmware::Board;

use crate::board::Mps2;
use crate::stack;

/// Tick period, µs: the 1 kHz the application's control cycle runs at.
const PERIOD_US: u32 = 1000;

struct Host<'a>(&'a mut Mps2);

impl Write for Host<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        self.0.host_write(s.as_bytes());
        Ok(())
    }
}

/// The next tick, sleeping in between: `Some(missed)` of `poll_tick`.
fn wait_tick(board: &mut Mps2) -> u32 {
    loop {
        if let Some(missed) = board.poll_tick() {
            return missed;
        }
        board.idle();
    }
}

/// One line a second: `tick n=<ticks> missed=<missed> us=<micros elapsed> cyc=<cycles elapsed>
/// stack_free=<bytes>/<size> lost=<host>,<bus> stack_free_cyc=<cycles>`: the elapsed values over
/// the same 1000 ticks, the lost RX bytes, and what one `stack_free` call took.
pub fn run(board: &mut Mps2) -> ! {
    let ticks_per_line = 1_000_000 / PERIOD_US;
    board.set_period_us(PERIOD_US);
    wait_tick(board);
    let (mut us0, mut cyc0) = (board.micros(), board.cycles());
    loop {
        let (mut n, mut missed) = (0u32, 0u32);
        while n < ticks_per_line {
            let m = wait_tick(board);
            missed += m;
            n += 1 + m;
        }
        let (us, cyc) = (board.micros(), board.cycles());
        let c0 = board.cycles();
        let free = board.stack_free().unwrap_or(0);
        let free_cycles = board.cycles().wrapping_sub(c0);
        let lost = (board.host_rx_lost(), board.bus_rx_lost());
        let _ = writeln!(
            Host(board),
            "tick n={n} missed={missed} us={} cyc={} stack_free={free}/{} lost={},{} stack_free_cyc={free_cycles}",
            us.wrapping_sub(us0),
            cyc.wrapping_sub(cyc0),
            stack::size_bytes(),
            lost.0,
            lost.1
        );
        (us0, cyc0) = (us, cyc);
    }
}
