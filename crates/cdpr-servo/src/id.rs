//! Servo IDs: a newtype over the wire byte, with the broadcast ID as a named constant (ref §1).

use core::fmt;

/// A servo ID as it appears in byte 2 of every frame.
///
/// Unicast IDs are 0–253 (0x00–0xFD); 0xFE is broadcast; 0xFF can never be an ID because it would be
/// taken for a header byte (ref §1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct ServoId(u8);

impl ServoId {
    /// The broadcast ID 0xFE: every servo executes, none replies except to PING (ref §1).
    pub const BROADCAST: ServoId = ServoId(0xFE);
    /// The highest unicast ID, 0xFD.
    pub const MAX_UNICAST: u8 = 0xFD;

    /// `Some` for 0x00–0xFE, `None` for 0xFF.
    pub const fn new(raw: u8) -> Option<ServoId> {
        if raw == 0xFF { None } else { Some(ServoId(raw)) }
    }

    /// `Some` for a unicast ID 0x00–0xFD.
    pub const fn unicast(raw: u8) -> Option<ServoId> {
        if raw <= Self::MAX_UNICAST { Some(ServoId(raw)) } else { None }
    }

    /// The wire byte.
    pub const fn get(self) -> u8 {
        self.0
    }

    /// True for 0xFE.
    pub const fn is_broadcast(self) -> bool {
        self.0 == 0xFE
    }

    /// The IDs of a robot's `M` cables as `setup` numbers them: servo ID i drives cable i, from 1
    /// (at most 253 cables).
    pub const fn of_cables<const M: usize>() -> [ServoId; M] {
        let mut ids = [ServoId(1); M];
        let mut i = 0;
        while i < M {
            ids[i] = ServoId(if i < 253 { i as u8 + 1 } else { 253 });
            i += 1;
        }
        ids
    }
}

impl fmt::Display for ServoId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_broadcast() { f.write_str("broadcast") } else { write!(f, "{}", self.0) }
    }
}

impl From<ServoId> for u8 {
    fn from(id: ServoId) -> u8 {
        id.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ff_is_not_an_id_and_fe_is_broadcast() {
        assert_eq!(ServoId::new(0xFF), None);
        assert!(ServoId::new(0xFE).is_some_and(|id| id == ServoId::BROADCAST));
        assert_eq!(ServoId::unicast(0xFE), None);
        assert_eq!(ServoId::unicast(0xFD).map(ServoId::get), Some(0xFD));
    }
}
