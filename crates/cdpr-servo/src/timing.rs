//! Wire time of bytes on the 8N1 bus: 10 bit times per byte (ref §1, §7).

use core::time::Duration;

/// Bits on the wire per byte: start + 8 data + stop, no parity (ref §1).
pub const BITS_PER_BYTE: u64 = 10;

/// Time `bytes` bytes occupy the wire at `baud` bit/s (0 baud is treated as 1 to avoid a division by zero).
pub const fn transfer_time(bytes: usize, baud: u32) -> Duration {
    let baud = if baud == 0 { 1 } else { baud as u64 };
    Duration::from_nanos((bytes as u64) * BITS_PER_BYTE * 1_000_000_000 / baud)
}

/// Bytes of one control cycle for `n` servos: SYNC_WRITE of `lw` bytes each, SYNC_READ request, and
/// `n` replies of `lr` bytes each: B = 16 + n·(lw + lr + 8) (ref §7).
pub const fn cycle_bytes(n: usize, lw: usize, lr: usize) -> usize {
    16 + n * (lw + lr + 8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_servo_cycle_is_116_bytes_and_1_16_ms_at_1_mbaud() {
        // ref §7: n = 4, L_w = 2, L_r = 15 gives B = 116 bytes, 1.16 ms at 1 Mbit/s (862 Hz).
        assert_eq!(cycle_bytes(4, 2, 15), 116);
        assert_eq!(transfer_time(116, 1_000_000), Duration::from_micros(1160));
        // 115 200 bit/s: 86.8 µs per byte (ref §7 table).
        assert_eq!(transfer_time(1, 115_200).as_nanos(), 86_805);
    }
}
