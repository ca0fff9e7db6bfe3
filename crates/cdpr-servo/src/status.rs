//! The status (ERROR) byte of a reply and of register 65, as typed flags (ref §2).

use core::fmt;

/// Alarm bits a servo reports in byte 4 of every status packet (and in register 65).
///
/// Bits 4, 6 and 7 are unused; bit 7 is never set by a servo, and the decoder rejects a status byte
/// above 0x7F (ref §1 rule 4, §2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct StatusFlags(u8);

impl StatusFlags {
    /// Input voltage out of range (bit 0).
    pub const VOLTAGE: StatusFlags = StatusFlags(0x01);
    /// Magnetic encoder / angle sensor fault (bit 1).
    pub const ANGLE: StatusFlags = StatusFlags(0x02);
    /// Over-temperature (bit 2).
    pub const OVERHEAT: StatusFlags = StatusFlags(0x04);
    /// Over-current (bit 3).
    pub const OVERCURRENT: StatusFlags = StatusFlags(0x08);
    /// Overload (bit 5).
    pub const OVERLOAD: StatusFlags = StatusFlags(0x20);
    /// No alarm.
    pub const NONE: StatusFlags = StatusFlags(0);
    const NAMED: [(StatusFlags, &'static str); 5] = [
        (Self::VOLTAGE, "voltage"),
        (Self::ANGLE, "angle sensor"),
        (Self::OVERHEAT, "overheat"),
        (Self::OVERCURRENT, "over-current"),
        (Self::OVERLOAD, "overload"),
    ];

    /// Wraps a raw byte as it came off the wire (unused bits are kept so nothing is hidden).
    pub const fn from_bits(bits: u8) -> StatusFlags {
        StatusFlags(bits)
    }

    /// The raw byte.
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// True if no bit is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True if every bit of `other` is set.
    pub const fn contains(self, other: StatusFlags) -> bool {
        self.0 & other.0 == other.0
    }

    /// Union.
    pub const fn union(self, other: StatusFlags) -> StatusFlags {
        StatusFlags(self.0 | other.0)
    }
}

impl core::ops::BitOr for StatusFlags {
    type Output = StatusFlags;
    fn bitor(self, rhs: StatusFlags) -> StatusFlags {
        self.union(rhs)
    }
}

impl fmt::Display for StatusFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("no alarm");
        }
        let mut first = true;
        let mut rest = self.0;
        for (flag, name) in Self::NAMED {
            if self.contains(flag) {
                if !first {
                    f.write_str(", ")?;
                }
                f.write_str(name)?;
                first = false;
                rest &= !flag.0;
            }
        }
        if rest != 0 {
            if !first {
                f.write_str(", ")?;
            }
            write!(f, "unknown bits 0x{rest:02X}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_follow_feetech_table_not_feetech_cli() {
        // ref §2: overload is bit 5 (0x20), over-current bit 3 (0x08); FC's 0x10/0x40 are wrong.
        assert_eq!(StatusFlags::OVERLOAD.bits(), 0x20);
        assert_eq!(StatusFlags::OVERCURRENT.bits(), 0x08);
        let f = StatusFlags::from_bits(0x24);
        assert!(f.contains(StatusFlags::OVERHEAT) && f.contains(StatusFlags::OVERLOAD));
        assert!(!f.contains(StatusFlags::VOLTAGE));
    }
}
