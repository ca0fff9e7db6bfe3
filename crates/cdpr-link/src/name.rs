//! Short fixed-size names on the wire (a board's name, a field's name): up to 24 bytes of UTF-8,
//! padded with zeros, so a message stays a fixed-size value with no allocation.

use core::fmt;

use serde::{Deserialize, Serialize};

/// Longest name, bytes.
pub const NAME_LEN: usize = 24;

/// A name of at most [`NAME_LEN`] bytes of UTF-8, zero-padded. Built from a `&str`; read back with
/// [`Name::as_str`], which never fails on bytes from the wire (it stops at invalid UTF-8).
#[derive(Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Name([u8; NAME_LEN]);

impl Name {
    /// The empty name.
    pub const EMPTY: Name = Name([0; NAME_LEN]);

    /// `s` as a name, or `None` if it is longer than [`NAME_LEN`] bytes or contains a NUL.
    pub fn new(s: &str) -> Option<Name> {
        if s.len() > NAME_LEN || s.bytes().any(|b| b == 0) {
            return None;
        }
        let mut bytes = [0u8; NAME_LEN];
        bytes[..s.len()].copy_from_slice(s.as_bytes());
        Some(Name(bytes))
    }

    /// `s` cut to at most [`NAME_LEN`] bytes at a character boundary, and at its first NUL.
    pub fn truncated(s: &str) -> Name {
        let s = s.split('\0').next().unwrap_or("");
        let mut end = s.len().min(NAME_LEN);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; NAME_LEN];
        bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        Name(bytes)
    }

    /// The raw bytes, padding included.
    pub fn as_bytes(&self) -> &[u8; NAME_LEN] {
        &self.0
    }

    /// The name up to its first zero byte; from bytes that are not UTF-8 (only a buggy peer sends
    /// them), the valid prefix.
    pub fn as_str(&self) -> &str {
        let end = self.0.iter().position(|&b| b == 0).unwrap_or(NAME_LEN);
        let bytes = &self.0[..end];
        match core::str::from_utf8(bytes) {
            Ok(s) => s,
            // `valid_up_to` is a char boundary by definition, so this second conversion succeeds.
            Err(e) => core::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or(""),
        }
    }

    /// True for the empty name.
    pub fn is_empty(&self) -> bool {
        self.0[0] == 0
    }
}

impl fmt::Debug for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_refuse_what_does_not_fit() {
        assert_eq!(Name::new("arduino-mega").unwrap().as_str(), "arduino-mega");
        assert_eq!(Name::new("max_length_correction").unwrap().as_str(), "max_length_correction");
        assert!(Name::new("a name of more than 24 bytes").is_none());
        assert!(Name::new("nul\0inside").is_none());
        assert!(Name::EMPTY.is_empty() && Name::EMPTY.as_str().is_empty());
    }

    #[test]
    fn truncation_keeps_whole_characters() {
        // 23 ASCII bytes then a 2-byte character: the character does not fit and is dropped whole.
        let s = "abcdefghijklmnopqrstuvwé";
        assert_eq!(s.len(), 25);
        assert_eq!(Name::truncated(s).as_str(), "abcdefghijklmnopqrstuvw");
        assert_eq!(Name::truncated("ab\0cd").as_str(), "ab");
    }

    #[test]
    fn bytes_from_the_wire_that_are_not_utf8_give_the_valid_prefix() {
        let mut raw = [0u8; NAME_LEN];
        raw[..4].copy_from_slice(&[b'o', b'k', 0xFF, b'x']);
        assert_eq!(Name(raw).as_str(), "ok");
    }
}
