//! The frame checksum: CRC-16/IBM-3740 (also called CRC-16/CCITT-FALSE), computed a byte at a time.
//!
//! Poly 0x1021, init 0xFFFF, not reflected, no final XOR; check value 0x29B1 over `"123456789"`. It is
//! appended little-endian after the postcard bytes, inside the COBS encoding. The non-zero initial value
//! matters here: with CRC-16/KERMIT (init 0) a run of zero bytes has CRC 0, so a burst of zeros on a noisy
//! line would pass as a valid frame of a message whose bytes are all zero.
//!
//! Computed a byte at a time without a table, in the shift-and-xor form of the polynomial's byte step.
//! LLVM's AVR backend keeps constant tables in RAM, so a 512-byte CRC-16 table would take a sixteenth
//! of the Mega's 8 KB; the `crc` crate's table-free (bitwise) form took 99 cycles a byte there, this one
//! 39 (`firmware/boards/arduino-mega/examples/link_bench.rs`: 10 797 against 4 277 cycles for a
//! 109-byte telemetry frame). The tests hold it to the `crc` crate and to the bitwise definition.

/// Bytes the checksum takes in a frame.
pub const CRC_LEN: usize = 2;

/// CRC-16/IBM-3740 of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc = Crc16::new();
    crc.update(bytes);
    crc.finish()
}

/// A running CRC-16/IBM-3740, for checksumming bytes as they are produced.
pub(crate) struct Crc16(u16);

impl Crc16 {
    pub(crate) fn new() -> Self {
        Crc16(0xFFFF)
    }

    pub(crate) fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = step(self.0, b);
        }
    }

    pub(crate) fn finish(self) -> u16 {
        self.0
    }
}

/// One byte through the CRC: the byte meets the register's high byte (`x`), the register shifts up
/// a byte, and `x` times the polynomial (x^12 + x^5 + 1) is added back; the second nibble fold makes
/// that product exact, because 0x1021's x^12 term carries x's high nibble past the byte.
#[inline(always)]
fn step(crc: u16, byte: u8) -> u16 {
    let mut x = (crc >> 8) as u8 ^ byte;
    x ^= x >> 4;
    let x = x as u16;
    (crc << 8) ^ (x << 12) ^ (x << 5) ^ x
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// The `crc` crate's CRC-16/IBM-3740, as the reference.
    fn reference(bytes: &[u8]) -> u16 {
        crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740).checksum(bytes)
    }

    /// The definition, MSB first, written out independently of the `crc` crate.
    fn bitwise(bytes: &[u8]) -> u16 {
        let mut crc: u16 = 0xFFFF;
        for &b in bytes {
            crc ^= (b as u16) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x1021 } else { crc << 1 };
            }
        }
        crc
    }

    #[test]
    fn check_value_is_the_catalogue_one() {
        // The catalogue's check value for CRC-16/IBM-3740 (reveng.sourceforge.io, crc-catalogue).
        assert_eq!(crc16(b"123456789"), 0x29B1);
        assert_eq!(bitwise(b"123456789"), 0x29B1);
    }

    #[test]
    fn running_digest_equals_one_shot() {
        let data = [0u8, 1, 2, 0xFF, 0x80, 7, 0, 0, 42];
        let mut d = Crc16::new();
        d.update(&data[..4]);
        d.update(&data[4..]);
        assert_eq!(d.finish(), crc16(&data));
        assert_eq!(crc16(&data), bitwise(&data));
    }

    #[test]
    fn every_single_byte_matches_the_crate() {
        // The byte step is the whole algorithm: each of the 256 byte values, from the initial register
        // and from one that has all bits set after it.
        for b in 0..=255u8 {
            assert_eq!(crc16(&[b]), reference(&[b]), "byte {b:#04x}");
            assert_eq!(crc16(&[0x5A, b, 0xA5]), reference(&[0x5A, b, 0xA5]), "byte {b:#04x} inside");
        }
    }

    proptest! {
        #[test]
        fn any_bytes_match_the_crate_and_the_definition(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            prop_assert_eq!(crc16(&bytes), reference(&bytes));
            prop_assert_eq!(crc16(&bytes), bitwise(&bytes));
        }
    }

    #[test]
    fn zero_runs_do_not_checksum_to_zero() {
        // Why not KERMIT: a frame of zeros must not carry a zero CRC.
        for n in 1..8 {
            assert_ne!(crc16(&[0u8; 8][..n]), 0, "{n} zero bytes");
        }
    }
}
