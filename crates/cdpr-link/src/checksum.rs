//! The frame checksum: CRC-16/IBM-3740 (also called CRC-16/CCITT-FALSE), computed bit by bit.
//!
//! Poly 0x1021, init 0xFFFF, not reflected, no final XOR; check value 0x29B1 over `"123456789"`. It is
//! appended little-endian after the postcard bytes, inside the COBS encoding. The non-zero initial value
//! matters here: with CRC-16/KERMIT (init 0) a run of zero bytes has CRC 0, so a burst of zeros on a noisy
//! line would pass as a valid frame of a message whose bytes are all zero.
//!
//! `crc`'s `NoTable` implementation computes the CRC without a lookup table: LLVM's AVR backend keeps
//! constant tables in RAM, and a 512-byte CRC-16 table would take a sixteenth of the Mega's 8 KB. A
//! bitwise CRC over a 128-byte frame is a few thousand cycles, well inside one control period.

use crc::{CRC_16_IBM_3740, Crc, NoTable};

/// The CRC engine: an algorithm descriptor and no table (a few bytes of RAM).
static CRC16: Crc<u16, NoTable> = Crc::<u16, NoTable>::new(&CRC_16_IBM_3740);

/// Bytes the checksum takes in a frame.
pub const CRC_LEN: usize = 2;

/// CRC-16/IBM-3740 of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

/// A running CRC-16/IBM-3740, for checksumming bytes as they are produced.
pub(crate) struct Crc16(crc::Digest<'static, u16, NoTable>);

impl Crc16 {
    pub(crate) fn new() -> Self {
        Crc16(CRC16.digest())
    }

    pub(crate) fn update(&mut self, bytes: &[u8]) {
        self.0.update(bytes);
    }

    pub(crate) fn finish(self) -> u16 {
        self.0.finalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn zero_runs_do_not_checksum_to_zero() {
        // Why not KERMIT: a frame of zeros must not carry a zero CRC.
        for n in 1..8 {
            assert_ne!(crc16(&[0u8; 8][..n]), 0, "{n} zero bytes");
        }
    }
}
