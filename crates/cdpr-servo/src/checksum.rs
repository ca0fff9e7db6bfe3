//! The frame checksum: bitwise NOT of the low byte of ID + LEN + INSTR/ERROR + Σ params (ref §1).

/// Checksum over the bytes between the `FF FF` header and the checksum byte itself
/// (ID, LEN, INSTR/ERROR, params).
pub fn checksum(body: &[u8]) -> u8 {
    !body.iter().fold(0u8, |sum, &b| sum.wrapping_add(b))
}

/// Running checksum, for encoders that produce the body piecewise.
#[derive(Clone, Copy, Debug, Default)]
pub struct Checksum(u8);

impl Checksum {
    /// Adds one body byte.
    pub fn push(&mut self, byte: u8) {
        self.0 = self.0.wrapping_add(byte);
    }

    /// The checksum byte of everything pushed so far.
    pub fn finish(self) -> u8 {
        !self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ping_id1_checksum_is_fb() {
        // FT-PROTO ex. 1: FF FF 01 02 01 FB (ref §5 vector 1).
        assert_eq!(checksum(&[0x01, 0x02, 0x01]), 0xFB);
    }

    #[test]
    fn checksum_uses_low_byte_of_sum() {
        // 0xFE + 0x10 + 0x83 + ... overflows a byte; only the low byte counts (ref §1).
        let body = [0xFE, 0x04, 0x03, 0x05, 0x01];
        assert_eq!(checksum(&body), 0xF4); // ref §5 vector 11
        let mut c = Checksum::default();
        body.iter().for_each(|&b| c.push(b));
        assert_eq!(c.finish(), 0xF4);
    }
}
