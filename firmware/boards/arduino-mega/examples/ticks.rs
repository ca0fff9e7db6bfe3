//! Bring-up firmware: checks the tick, `micros`, `cycles`, missed-tick counting and stack painting.
//!
//! Ticks at 50 Hz and prints one line per 50 ticks on the host link:
//! `ticks=N missed=M us=MICROS edge=CYCLES dus=.. dedge=.. lat=.. stack_free=.. overrun=..`.
//! `edge` is the cycle count of the Timer1 compare match that made the tick (cycles() minus the
//! Timer1 count since the match), so `dedge`, its increment since the previous line, is 16 000 000
//! (± the 8-cycle prescaler step) when the tick is exact, whatever the wake-up latency; `dus` is the
//! `micros()` increment; `lat` the cycles from the match to the return of `wait_tick` on this tick.
//! Every fourth line, the loop then stalls until 90 ms after that tick, so the next line must report
//! 3 more missed.
#![no_std]
#![no_main]

mod common;

use avr_device::atmega2560 as pac;
use cdpr_firmware::Board;
use cdpr_fw_mega::Mega;
use common::put_kv;

const PERIOD_US: u32 = 20_000;

#[avr_device::entry]
fn main() -> ! {
    let mut board = Mega::take();
    board.host_write(b"ticks: start\n");
    board.set_period_us(PERIOD_US);
    let tc1 = unsafe { pac::TC1::steal() };
    let (mut ticks, mut missed_total) = (0u32, 0u32);
    let (mut last_us, mut last_edge) = (0u32, 0u32);
    let mut line = 0u32;
    loop {
        let missed = board.wait_tick();
        // read together, before any computation LLVM might schedule ahead of them
        let (us, cyc, t1) =
            avr_device::interrupt::free(|_| (board.micros(), board.cycles(), tc1.tcnt1().read().bits()));
        let since_match = 8 * t1 as u32; // Timer1 runs at clk/8 for a 20 ms period
        let edge = cyc.wrapping_sub(since_match);
        ticks += 1 + missed;
        missed_total += missed;
        if ticks % 50 < 1 + missed {
            put_kv(&mut board, b"ticks", ticks);
            put_kv(&mut board, b"missed", missed_total);
            put_kv(&mut board, b"us", us);
            put_kv(&mut board, b"edge", edge);
            put_kv(&mut board, b"dus", us.wrapping_sub(last_us));
            put_kv(&mut board, b"dedge", edge.wrapping_sub(last_edge));
            put_kv(&mut board, b"lat", since_match);
            let (free, overrun) = (cdpr_fw_mega::stack::free(), board.host_rx_overruns());
            put_kv(&mut board, b"stack_free", free);
            put_kv(&mut board, b"overrun", overrun as u32);
            board.host_write(b"\n");
            last_us = us;
            last_edge = edge;
            line += 1;
            if line.is_multiple_of(4) {
                // stall until 4.5 periods after this tick (counted from the tick, not from the end of
                // the line, whose printing time depends on the UART's speed): 4 more ticks pass, so
                // the next wait_tick must return at once with 3 missed
                while board.micros().wrapping_sub(us) < 4 * PERIOD_US + PERIOD_US / 2 {}
            }
        }
    }
}
