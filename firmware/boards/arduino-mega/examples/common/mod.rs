//! Helpers shared by the bring-up examples: decimal output on the host link without core::fmt.

use cdpr_firmware::Board;

/// Writes `n` in decimal (core::fmt would cost kilobytes of flash and RAM-resident tables).
pub fn put_u32<B: Board>(board: &mut B, mut n: u32) {
    let mut buf = [0u8; 10];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    board.host_write(&buf[i..]);
}

/// Writes `key=value ` (the examples print one space-separated line per report).
pub fn put_kv<B: Board>(board: &mut B, key: &[u8], value: u32) {
    board.host_write(key);
    board.host_write(b"=");
    put_u32(board, value);
    board.host_write(b" ");
}

/// Ends a benchmark: writes `key=value` pairs and the line's end, then spins (the harness reads the
/// line and stops the simulation).
#[allow(dead_code, reason = "the tick check reports as it goes and never ends")]
pub fn report<B: Board>(board: &mut B, pairs: &[(&[u8], u32)]) -> ! {
    for (key, value) in pairs {
        put_kv(board, key, *value);
    }
    board.host_write(b"\n");
    loop {
        core::hint::spin_loop();
    }
}
